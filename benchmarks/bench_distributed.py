"""Benchmark: synthesis + exact controller checks on 1 and 2 Dask workers.

A finite network of N heterogeneous rooms is generated here (seeded):
rooms on corridors (rings) of 3 to 60 rooms, each room reading its two
corridor neighbours, with the affine room model

    T⁺ = (1 − 2a − b)·T + a·(w₁ + w₂) + b·T_e + c·u,   u ∈ {0, 1/4, …, 1},

a, b, c drawn per room from small grids (so some rooms share a class and
the planner's deduplication has work to do), T_e = 10, state set
[15, 27], safe set [18, 24] or [18.5, 23.5], and η^x = 1/10 or 1/20 per
room. The quotient is built directly (no certificate: the check reads
only η^x per node), then `certify.synthesis.distributed` plans the tasks
and runs them (synthesis, file bytes, the kernel's read-back and exact
check) in this process, on a LocalCluster of 1 worker and of 2 workers.
Cluster start-up (and the workers' first import of certify) is timed
apart; all three runs use one batch size. ``speedup`` is the 1-worker time over
the 2-worker time, both measured in this run.

``worker_cpu_*_s`` are the CPU seconds the workers spent in the tasks and
``cores_used_2`` their ratio to the 2-worker wall time: on a machine shared
with other jobs (``load_average_1min``) two workers cannot get two cores,
and the speedup is bounded by it. ``client_cpu_s`` is this process's CPU
time per run (for the Dask runs: planning batches, pickling, receiving).

Run ``python benchmarks/bench_distributed.py --rooms 5000 [--seed 1]``;
prints JSON.
"""

from __future__ import annotations

import argparse
import json
import logging
import os
import platform
import random
import sys
import time
from dataclasses import replace
from fractions import Fraction as F
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from certify.check.network import Edge, Node, Quotient  # noqa: E402
from certify.spec import load_spec  # noqa: E402
from certify.synthesis.distributed import chunk_size, plan, run_tasks  # noqa: E402


def _num(v):
    return ("num", F(v))


def _term(c, name):
    return ("mul", _num(c), ("var", name))


def _sum(*terms):
    out = terms[0]
    for t in terms[1:]:
        out = ("add", out, t)
    return out


def building(rooms, seed):
    """Return (quotient, parameters, grids) of a generated building."""
    rng = random.Random(seed)
    # A two-input class of the case study as the template (names, V, gains).
    template = load_spec(ROOT / "examples" / "road_traffic" / "network.toml") \
        .quotient().nodes["G1.odd"].cls
    classes, nodes, edges, params, grids = {}, {}, [], {}, {}
    names = [f"r{k:06d}" for k in range(rooms)]
    start = 0
    while start < rooms:
        length = min(rng.randint(3, 60), rooms - start)
        ring = names[start:start + length]
        for k, name in enumerate(ring):
            a = F(rng.randint(5, 15), 100)
            b = F(rng.choice((1, 2, 3)), 100)
            c = F(rng.choice((40, 50, 60)), 100)
            key = (a, b, c)
            if key not in classes:
                dyn = _sum(_term(1 - 2 * a - b, "x"), _term(a, "w1"), _term(a, "w2"),
                           _num(b * 10), _term(c, "u"))
                classes[key] = replace(
                    template, name=f"room_{a.numerator}_{b.numerator}_{c.numerator}",
                    dynamics=(dyn,), state_set=((F(15), F(27)),),
                    input_set=(("set", tuple(F(j, 4) for j in range(5))),))
            safe = rng.choice((((F(18), F(24)),), ((F(37, 2), F(47, 2)),)))
            nodes[name] = Node(name, classes[key], safe, ("node", name))
            # The last corridor may be shorter than 3: a room then reads itself.
            edges.append(Edge(name, ring[k - 1], 0))
            edges.append(Edge(name, ring[(k + 1) % length], 1))
            eta = F(1, rng.choice((10, 20)))
            params[name] = {"eta_x": str(eta), "eta_u": "0"}
            grids[name] = (eta, F(0))
        start += length
    return Quotient(nodes, tuple(edges)), params, grids


CLIENT_CPU = {}


def _timed(fn, name=None):
    start, cpu = time.perf_counter(), time.process_time()
    out = fn()
    if name:
        CLIENT_CPU[name] = round(time.process_time() - cpu, 3)
    return out, time.perf_counter() - start


def timed_solve(batch, payload_sha256):
    """Run `solve` and return its results with the worker's CPU seconds."""
    from certify.synthesis.distributed import solve

    start = time.process_time()
    out = solve(batch, payload_sha256)
    return [replace(out[0], pairs=(out[0].pairs, time.process_time() - start))] + out[1:]


def _cpu(results):
    # The first result of each batch carries the batch's CPU seconds (timed_solve).
    return sum(r.pairs[1] for r in results if isinstance(r.pairs, tuple))


def _on(tasks, sha, workers, size):
    (local, client), boot = _timed(lambda: _boot(workers))
    try:
        results, seconds = _timed(lambda: list(run_tasks(tasks, sha, client, size=size,
                                                          solver=timed_solve)),
                                  f"workers_{workers}")
    finally:
        client.close()
        local.close()
    return results, seconds, boot


def _boot(workers):
    from distributed import Client, LocalCluster

    local = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                         dashboard_address=None, silence_logs=logging.ERROR)
    client = Client(local)
    client.wait_for_workers(workers)
    # Warm the workers: import certify and numpy before the clock starts.
    client.run(lambda: __import__("certify.synthesis.distributed"))
    return local, client


def main(argv=None):
    """Run the benchmark and print JSON."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rooms", type=int, default=5000)
    parser.add_argument("--seed", type=int, default=1)
    args = parser.parse_args(argv)
    (quotient, params, grids), t_gen = _timed(lambda: building(args.rooms, args.seed))
    tasks, t_plan = _timed(lambda: plan(quotient, params, grids))
    sha = "0" * 64
    size = chunk_size(tasks, 2)    # one batch size for both, so that only workers differ
    local, t_local = _timed(lambda: list(run_tasks(tasks, sha, None, size=size)), "in_process")
    one, t_one, boot_one = _on(tasks, sha, 1, size)
    two, t_two, boot_two = _on(tasks, sha, 2, size)
    digest = lambda rs: sorted((r.node, r.sha256, r.error) for r in rs)  # noqa: E731
    report = {
        "benchmark": "distributed synthesis + exact controller checks",
        "python": platform.python_version(), "cpus": os.cpu_count(),
        "rooms": args.rooms, "seed": args.seed, "edges": len(quotient.edges),
        "distinct_problems": len(tasks), "batch_size": size,
        "cells": sum(r.cells for r in local), "failed": sum(r.error is not None for r in local),
        "generate_s": round(t_gen, 3), "plan_s": round(t_plan, 3),
        "in_process_s": round(t_local, 3),
        "workers_1_s": round(t_one, 3), "workers_2_s": round(t_two, 3),
        "cluster_start_1_s": round(boot_one, 3), "cluster_start_2_s": round(boot_two, 3),
        "speedup_1_to_2": round(t_one / t_two, 3),
        "worker_cpu_1_s": round(_cpu(one), 3), "worker_cpu_2_s": round(_cpu(two), 3),
        # CPU seconds the workers got per wall second: 2 only on 2 otherwise idle cores.
        "cores_used_2": round(_cpu(two) / t_two, 3),
        "client_cpu_s": CLIENT_CPU,      # this process's CPU seconds per run
        "load_average_1min": os.getloadavg()[0],
        "same_controllers": digest(local) == digest(one) == digest(two),
    }
    print(json.dumps(report, indent=1))
    return 0 if report["same_controllers"] and not report["failed"] else 1


if __name__ == "__main__":
    sys.exit(main())

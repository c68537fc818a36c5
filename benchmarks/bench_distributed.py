"""Benchmark: synthesis + exact controller checks on 1 and 2 Dask workers.

The network is the building of ``examples/building/generate.py``, run
through its command line (``--rooms N --seed S --out DIR``, the CSV table
format), loaded with `certify.spec.load_spec` and designed by Algorithm 1
(the sparse method, ``--precision``, default 1): the benchmark
synthesizes the controllers that design's η^x and η^u ask for, on the
design's quotient. `certify.synthesis.distributed` plans the tasks and
runs them (synthesis, file bytes, the kernel's read-back and exact
check) in this process, on a LocalCluster of 1 worker and of 2 workers.
Cluster start-up (and the workers' first import of certify) is timed
apart; all three runs use one batch size. ``speedup`` is the 1-worker time over
the 2-worker time, both measured in this run.

``worker_cpu_*_s`` are the CPU seconds the workers spent in the tasks and
``cores_used_2`` their ratio to the 2-worker wall time: on a machine shared
with other jobs (``load_average_1min``) two workers cannot get two cores,
and the speedup is bounded by it. ``client_cpu_s`` is this process's CPU
time per run (for the Dask runs: planning batches, pickling, receiving).

Run ``python benchmarks/bench_distributed.py --rooms 5000 [--seed 1]
[--precision 1]``; prints JSON.
"""

from __future__ import annotations

import argparse
import json
import logging
import os
import platform
import subprocess
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from certify.check.rational import read_rational  # noqa: E402
from certify.parameters.algorithm1 import design  # noqa: E402
from certify.spec import load_spec  # noqa: E402
from certify.synthesis.distributed import chunk_size, plan, run_tasks  # noqa: E402
from certify.synthesis.payload import node_grid  # noqa: E402

GENERATOR = ROOT / "examples" / "building" / "generate.py"


def generate(rooms, seed, out):
    """Write the building with the example's generator; return its spec."""
    subprocess.run([sys.executable, str(GENERATOR), "--rooms", str(rooms), "--seed", str(seed),
                    "--out", str(out)], check=True, capture_output=True, text=True)
    specs = sorted(Path(out).glob("*.toml"))
    if len(specs) != 1:
        raise SystemExit(f"{GENERATOR.name} wrote {len(specs)} specs to {out}, expected one")
    return specs[0]


def building(rooms, seed, precision=1):
    """Return (quotient, parameters, grids, seconds) of a designed building.

    ``seconds`` holds the generator's, the loader's and the design's wall
    times.
    """
    with tempfile.TemporaryDirectory() as tmp:
        spec, t_gen = _timed(lambda: generate(rooms, seed, tmp))
        network, t_load = _timed(lambda: load_spec(spec))
    d, t_design = _timed(lambda: design(network, read_rational(str(precision))))
    payload = d.payload()
    quotient = d.prepared.quotient
    params = {n: payload["parameters"][n] for n in quotient.nodes}
    grids = {n: node_grid(payload, n) for n in quotient.nodes}
    return quotient, params, grids, {"generate_s": round(t_gen, 3), "load_s": round(t_load, 3),
                                     "design_s": round(t_design, 3)}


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
    parser.add_argument("--precision", default="1", help="the design's ϖ (default 1)")
    args = parser.parse_args(argv)
    quotient, params, grids, stages = building(args.rooms, args.seed, args.precision)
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
        "precision": args.precision, **stages, "plan_s": round(t_plan, 3),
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

"""Benchmark: the exact ``check-controller`` against a Fraction baseline.

For each grid the case-study certificate (ϖ = 4/5) is designed at that
η^x and signed with a fresh key in a temporary directory, the
maximally permissive controller of G1:3 (node G1.odd, safe set [5, 15])
is synthesized and written in certify's format, and, in the same run:

* the kernel's check (`certify.check.controller.check_controller`) is
  timed in-process, per (cell, input) pair;
* the baseline, the check of every pair alone (per pair: the image hull
  in Fractions, its cover, one query of the winning segments),
  is timed on an even sample of at most ``--sample`` pairs, per pair;
* ``python -m certify check-controller CERT CTRL --pub PUB`` is timed
  wall-clock, start-up included, beside ``python -c pass``.

Run: ``.venv/bin/python benchmarks/bench_check_controller.py [--repeat N]``
(``--quick`` drops the 10^6-cell grid).
"""

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from fractions import Fraction
from pathlib import Path

CASE = Path(__file__).parent.parent / "examples" / "road_traffic" / "network.toml"
CELL = "G1:3"


def baseline(network, node, controller, sample):
    """Check up to `sample` pairs the plain way; return (pairs, seconds)."""
    from certify.check.controller import _cover, _Image, _runs, _Winning, internal_box

    quotient = network.quotient()
    cls, grid = quotient.nodes[node].cls, controller.grid
    image_of = _Image(cls.dynamics, cls.states + cls.inputs + cls.internal,
                      internal_box(quotient, node))
    winning = _Winning(grid, _runs(grid, controller.winning))
    cells = sorted(controller.winning)
    pairs = [(i, j) for i in cells for j in controller.winning[i]]
    pairs = pairs[::max(1, len(pairs) // sample)]
    start = time.perf_counter()
    for i, j in pairs:
        point = [(v, v) for v in controller.inputs[j]]
        box = _cover(image_of(grid.cell(i), point), grid.eta)
        assert grid.holds(box) and winning.losing(box) is None
    return len(pairs), time.perf_counter() - start


def controller_text(ctrl, states, inputs):
    """Return certify's JSON of a controller, its runs found in the kernel's view."""
    from certify.check.controller import _runs
    from certify.rationals import write_rational
    from certify.commands.synthesize import _checkable

    view = _checkable(ctrl)
    g = ctrl.grid
    return json.dumps({
        "format": "certify-controller/1", "node": ctrl.node, "class": ctrl.cls,
        "payload_sha256": ctrl.payload_sha256 or "", "states": list(states),
        "inputs": list(inputs),
        "grid": {"eta": [write_rational(e) for e in g.eta], "first": list(g.first),
                 "count": list(g.count)},
        "input_values": [[write_rational(v) for v in u] for u in view.inputs],
        "winning": [[lo, hi, list(js)] for lo, hi, js in _runs(g, view.winning)]})


def wall(cmd, repeat):
    subprocess.run(cmd, capture_output=True)     # warm the bytecode cache
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        proc = subprocess.run(cmd, capture_output=True)
        times.append(time.perf_counter() - t0)
        if proc.returncode != 0:
            raise SystemExit(f"{cmd} exited {proc.returncode}: {proc.stdout.decode()[-400:]}")
    return statistics.median(times)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--sample", type=int, default=20000)
    parser.add_argument("--quick", action="store_true")
    args = parser.parse_args()
    from certify.parameters.algorithm1 import design_payload
    from certify.check.controller import check_controller, read_controller
    from certify.check.envelope import read_envelope, sha256_hex
    from certify.check.network import load_network, node_name
    from certify.synthesis.payload import controller_for
    from certify.signing import keygen, sign_payload
    from certify.spec import load_spec

    spec = load_spec(CASE)
    # (certificate's η^x, controller's η): 10^6 cells on a grid ten times finer than
    # the 1/10000 certificate's (sound, (19) is monotone; designing at 1/100000 is slow).
    etas = [(Fraction(1, n), Fraction(1, n)) for n in (100, 1000, 10000)]
    etas += [] if args.quick else [(Fraction(1, 10000), Fraction(1, 100000))]
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        key, pub = keygen(tmp)
        python_pass = wall([sys.executable, "-c", "pass"], args.repeat)
        for cert_eta, eta in etas:
            payload = design_payload(spec, Fraction(4, 5), eta_x=cert_eta, eta_u=Fraction(0))
            envelope = sign_payload(payload, key)
            cert = Path(tmp) / f"cert-{cert_eta.denominator}"
            cert.write_bytes(envelope)
            network = load_network(payload["network"])
            node = node_name(network.node_key(CELL))
            sha = sha256_hex(read_envelope(envelope).payload)
            ctrl = controller_for(network.quotient(), node, payload, sha, eta)[1]
            cls = network.quotient().nodes[node].cls
            path = Path(tmp) / f"ctrl-{eta.denominator}.json"
            path.write_text(controller_text(ctrl, cls.states, cls.inputs))
            start = time.perf_counter()
            parsed = read_controller(path.read_bytes(), str(path))
            verdict = check_controller(network, node, payload["parameters"], parsed)
            seconds = time.perf_counter() - start
            assert verdict.safe, verdict.offence
            sampled, base_s = baseline(network, node, parsed, args.sample)
            cli = wall([sys.executable, "-m", "certify", "check-controller", str(cert),
                        str(path), "--pub", str(pub)], args.repeat)
            rows.append({
                "eta": str(eta), "certificate_eta_x": str(cert_eta), "cells": parsed.grid.size, "winning": verdict.cells,
                "pairs": verdict.pairs,
                "check_s": round(seconds, 4),
                "check_per_pair_us": round(1e6 * seconds / verdict.pairs, 3),
                "baseline_sampled_pairs": sampled,
                "baseline_per_pair_us": round(1e6 * base_s / sampled, 3),
                "speedup": round(base_s / sampled / (seconds / verdict.pairs), 1),
                "check_controller_wall_s": round(cli, 4),
            })
    print(json.dumps({
        "benchmark": "certify check-controller, case study node G1.odd",
        "repeat": args.repeat, "load_average_1min": round(os.getloadavg()[0], 2),
        "python_pass_wall_s": round(python_pass, 4),
        "targets": {"check_controller_wall_s_at_1/10000": 0.3,
                    "check_controller_wall_s_at_10^6_cells": 3.0},
        "grids": rows}, indent=1))


if __name__ == "__main__":
    main()

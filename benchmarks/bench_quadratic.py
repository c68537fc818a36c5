"""Benchmark: quadratic V, derivation and proof, per class.

For the platoon's follower (2 states) and a 4-state affine chain class,
times ``certify.parameters.quadratic.derive`` (bisection with SDPs) and
``certify.check.quadratic.prove`` (exact LDLᵀ and vertex maxima) in the
same run, against the baseline of one SDP feasibility solve (the unit of
the derivation's cost) and of one exact 4 × 4 Fraction product (the
unit of the proof's). Targets (issue 12): derivation under 1 s for a
4-state class, its proof under 1 s. Prints JSON (medians).

Run: ``.venv/bin/python benchmarks/bench_quadratic.py [--repeat N]``
"""

import argparse
import json
import statistics
import sys
import time
from fractions import Fraction
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from certify.check.gains import Coefficients   # noqa: E402
from certify.check.network import load_network   # noqa: E402
from certify.check.quadratic import prove   # noqa: E402
from certify.parameters import quadratic   # noqa: E402

TARGET_S = 1.0
ONE = {g: "r" for g in ("psi_lower", "psi_upper", "kappa", "rho_w", "rho_u", "gamma_hat", "ell")}


def make_class(dynamics, inputs=(), internal=()):
    states = list(dynamics)
    box = {s: [-1, 1] for s in states}
    raw = {"states": states, "inputs": list(inputs), "internal": list(internal), "outputs": ["y"],
           "dynamics": dynamics, "output_map": {"y": states[0]}, "state_set": box,
           "input_set": {u: [-1, 1] for u in inputs}, "safe_set": box, "lyapunov": "inf_norm",
           "gains": ONE}
    src = {**raw, "states": ["s"], "inputs": [], "internal": [], "dynamics": {"s": "s/2"},
           "output_map": {"y": "s"}, "state_set": {"s": [-1, 1]}, "input_set": {},
           "safe_set": {"s": [-1, 1]}}
    nodes = {f"s{k}": {"class": "src", "neighbours": []} for k in range(len(internal))}
    nodes["n"] = {"class": "c", "neighbours": sorted(nodes)}
    return load_network({"classes": {"c": raw, "src": src}, "nodes": nodes}).classes["c"]


CLASSES = {
    "platoon_follower_2": ({"p": "p + 1/10*v", "v": "-17/40*p + 7/10*v + 1/40*w + 1/10*u"},
                           ["u"], ["w"]),
    "chain_4": ({"x1": "x1 + 1/10*x2", "x2": "-1/5*x1 + 7/10*x2 + 1/10*x3",
                 "x3": "1/10*x2 + 3/5*x3 + 1/10*x4", "x4": "1/10*x3 + 1/2*x4 + 1/20*w + u"},
                ["u"], ["w"]),
}


def median(f, repeat):
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        f()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=3)
    repeat = ap.parse_args().repeat
    A4 = np.diag([0.5, 0.6, 0.7, 0.8])
    M = [[Fraction(i + j, 7) for j in range(4)] for i in range(4)]
    out = {"target_s": TARGET_S,
           "baseline_one_sdp_s": median(lambda: quadratic._sdp(A4, 0.9, False), repeat),
           "baseline_fraction_matmul_4_s": median(lambda: quadratic._gram(M, M), repeat),
           "classes": {}}
    for name, (dyn, inputs, internal) in CLASSES.items():
        cls = make_class(dyn, inputs, internal)
        r = quadratic.derive(cls)
        c = Coefficients(**r.gains)
        out["classes"][name] = {
            "derive_s": median(lambda: quadratic.derive(cls), repeat),
            "prove_s": median(lambda: prove(cls, r.P, c), repeat),
            "kappa": float(r.gains["kappa"]), "proven": all(o.holds for o in prove(cls, r.P, c))}
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()

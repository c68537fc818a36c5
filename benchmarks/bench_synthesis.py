"""Benchmark: abstraction + safety synthesis for the case-study cell.

The G1 odd cell, x⁺ = 17/30·x + 3/20·w₁ + 3/20·w₂ + 5·u on [5, 15],
at η = 1/10, 1/100, 1/1000, 1/10000 and 10⁻⁶ (10⁷ cells). certify's
index-box abstraction and array fixed point are timed beside baselines
measured in the same run on the same boxes:

* ``explicit_numpy``: certify's index boxes written out as an explicit
  successor list (CSR arrays, one int32 per transition, as a
  transition-list tool holds them) and the fixed point over that list;
* ``explicit_python``: a straightforward pure-Python implementation that
  computes each cell's image itself and keeps lists of successors.

SCOTS v0.2's published figures for this cell (from issue 4) are
printed beside them. Run ``python benchmarks/bench_synthesis.py
[--quick] [-o FILE]``; it prints JSON.
"""

from __future__ import annotations

import argparse
import json
import platform
import sys
import time
import tracemalloc
from fractions import Fraction
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from certify.abstraction import abstract  # noqa: E402
from certify.spec import load_spec  # noqa: E402
from certify.synthesis import synthesize_safety  # noqa: E402

SCOTS = {  # SCOTS v0.2 (C++, -O3), this cell on [5, 15], as reported in issue 4
    "1/10": {"abstraction_s": 45e-6, "synthesis_s": 1e-6, "points": 101},
    "1/100": {"total_s": 3.9e-3},
    "1/1000": {"total_s": [0.74, 0.92], "transitions": 40_600_000, "memory_MB": 162},
    "1/10000": {"total_s": None, "note": "did not finish within 24 GB"},
    "1/1000000": {"total_s": None, "note": "not attempted"},
}


def best(fn, repeat):
    """Return (best wall time, last result) of a call."""
    times, out = [], None
    for _ in range(repeat):
        start = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - start)
    return min(times), out


def explicit_numpy(model):
    """Baseline: an explicit successor list (CSR) and its fixed point."""
    start = time.perf_counter()
    count = model.grid.count[0]
    lo, hi = model.lo[..., 0].astype(np.int64), model.hi[..., 0].astype(np.int64)
    inside = (lo >= 0) & (hi <= count - 1)
    lo, hi = lo[inside], hi[inside]
    width = hi - lo + 1
    offsets = np.concatenate([[0], np.cumsum(width)])
    succ = (np.arange(offsets[-1], dtype=np.int64) - np.repeat(offsets[:-1] - lo, width)).astype(np.int32)
    pair_cell = np.nonzero(inside)[0]
    pair_input = np.nonzero(inside)[1]
    abstraction_s = time.perf_counter() - start
    start = time.perf_counter()
    win = model.safe.copy()
    while True:
        ok = np.logical_and.reduceat(win[succ], offsets[:-1]) & win[pair_cell]
        new = np.zeros_like(win)
        new[pair_cell[ok]] = True
        if np.array_equal(new, win):
            break
        win = new
    synthesis_s = time.perf_counter() - start
    allowed = np.zeros((model.grid.size, len(model.inputs)), dtype=bool)
    allowed[pair_cell[ok], pair_input[ok]] = True
    return {"abstraction_s": abstraction_s, "synthesis_s": synthesis_s,
            "total_s": abstraction_s + synthesis_s, "transitions": int(len(succ)),
            "memory_MB": (succ.nbytes + offsets.nbytes) / 1e6}, allowed


def explicit_python(model):
    """Baseline: straightforward pure Python, images and successor lists per cell.

    The image of each cell is computed here, in floats, for this cell's
    dynamics (17/30·x + [3/2, 9/2] + 5·u), as a transition-list tool
    would; no index boxes are reused.
    """
    start = time.perf_counter()
    eta = float(model.grid.eta[0])
    first, count = model.grid.first[0], model.grid.count[0]
    succ = {}
    for i in range(model.grid.size):
        x = (first + i) * eta
        for j, (u,) in enumerate(model.inputs):
            lo = 17 / 30 * (x - eta / 2) + 1.5 + 5 * float(u)
            hi = 17 / 30 * (x + eta / 2) + 4.5 + 5 * float(u)
            a = int(np.floor(lo / eta + 0.5)) - first
            b = int(np.ceil(hi / eta - 0.5)) - first
            if a >= 0 and b <= count - 1:
                succ[i, j] = list(range(a, b + 1))
    abstraction_s = time.perf_counter() - start
    start = time.perf_counter()
    win = {i for i in range(model.grid.size) if model.safe[i]}
    while True:
        valid = {(i, j) for (i, j), s in succ.items() if i in win and all(k in win for k in s)}
        new = {i for i, _ in valid}
        if new == win:
            break
        win = new
    synthesis_s = time.perf_counter() - start
    return {"abstraction_s": abstraction_s, "synthesis_s": synthesis_s,
            "total_s": abstraction_s + synthesis_s,
            "transitions": sum(len(s) for s in succ.values())}, valid


def run(quick=False):
    """Run every size; return the JSON-ready report."""
    quotient = load_spec(ROOT / "examples" / "road_traffic" / "network.toml").quotient()
    sizes = [10, 100, 1000, 10_000] + ([] if quick else [1_000_000])
    rows = []
    for n in sizes:
        eta = Fraction(1, n)
        repeat = 20 if n <= 100 else 5 if n <= 10_000 else 1
        t_abs, model = best(lambda: abstract(quotient, "G1.odd", eta), repeat)
        t_syn, ctrl = best(lambda: synthesize_safety(model), repeat)
        tracemalloc.start()
        synthesize_safety(abstract(quotient, "G1.odd", eta))
        peak = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
        total = t_abs + t_syn
        row = {"eta": f"1/{n}", "cells": model.grid.size, "inputs": len(model.inputs),
               "winning": int(ctrl.winning.sum()), "transitions_represented": model.transitions,
               "certify": {"abstraction_s": t_abs, "synthesis_s": t_syn, "total_s": total,
                           "index_box_MB": (model.lo.nbytes + model.hi.nbytes) / 1e6,
                           "peak_MB": peak / 1e6,
                           "bytes_per_cell_input": peak / (model.grid.size * len(model.inputs))},
               "scots_v0.2": SCOTS[f"1/{n}"]}
        if n <= 1000:
            base, allowed = explicit_numpy(model)
            assert np.array_equal(allowed, ctrl.allowed), "baseline disagrees"
            row["explicit_numpy"] = dict(base, speedup=base["total_s"] / total)
        if n <= 100:
            base, valid = explicit_python(model)
            ours = {(int(i), int(j)) for i, j in zip(*np.nonzero(ctrl.allowed))}
            row["explicit_python"] = dict(base, speedup=base["total_s"] / total,
                                          same_controller=valid == ours)
        scots = SCOTS[f"1/{n}"]
        ref = scots.get("total_s") or (scots.get("abstraction_s", 0) + scots.get("synthesis_s", 0)
                                       if "abstraction_s" in scots else None)
        if isinstance(ref, list):
            ref = ref[0]
        if ref:
            row["speedup_vs_scots"] = ref / total
        rows.append(row)
        print(f"eta 1/{n}: {model.grid.size} cells, {total * 1e3:.2f} ms", file=sys.stderr)
    goals = {"eta_1/1000_100x_scots": rows[2].get("speedup_vs_scots", 0) >= 100,
             "eta_1/10000_under_0.1s": rows[3]["certify"]["total_s"] < 0.1}
    if not quick:
        goals["1e7_cells_under_10s"] = rows[4]["certify"]["total_s"] < 10
    return {"benchmark": "abstraction+synthesis, road-traffic G1 odd cell on [5, 15]",
            "machine": {"python": platform.python_version(), "numpy": np.__version__,
                        "processor": platform.processor() or platform.machine()},
            "rows": rows, "goals": goals}


def main():
    """Parse the options, run, print JSON."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="skip the 10^7-cell size")
    parser.add_argument("-o", "--output", help="also write the JSON here")
    args = parser.parse_args()
    report = run(args.quick)
    text = json.dumps(report, indent=1)
    print(text)
    if args.output:
        Path(args.output).write_text(text + "\n")


if __name__ == "__main__":
    main()

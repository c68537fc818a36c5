"""Benchmark: design wall time is independent of the number of cells.

Prints JSON: the wall time of ``design`` on the case study (the infinite
network), and on its truncations to 10 and 10^6 cells per sub-network,
beside a baseline measured in the same run: a naive design step that
enumerates every cell of the truncation to collect its edges (what a
cell-level tool has to do), at 10, 10^4 and 10^5 cells.

Run: ``.venv/bin/python benchmarks/bench_design.py``
"""

import json
import time
from fractions import Fraction
from pathlib import Path

from certify.check.network import node_name
from certify.parameters.algorithm1 import design
from certify.spec import load_spec

CASE = Path(__file__).parent.parent / "examples" / "road_traffic" / "network.toml"


def best_of(fn, repeat=5):
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def naive_edges(net, cells):
    """Baseline: enumerate every cell and its in-neighbours."""
    edges = set()
    for subnet in net.subnetworks:
        for n in range(1, cells + 1):
            i = node_name(net.node_key((subnet, n)))
            for ref in net.neighbours_of(subnet, n):
                if ref[1] <= cells:
                    edges.add((i, node_name(net.node_key(ref))))
    return edges


def main():
    net = load_spec(CASE)
    design(net, Fraction(4, 5))   # warm up imports and caches
    out = {"network": "road_traffic", "precision": "4/5", "seconds": {}, "baseline_seconds": {}}
    out["seconds"]["infinite"] = best_of(lambda: design(net, Fraction(4, 5), Fraction(1, 10)))
    for cells in (10, 10 ** 6):
        out["seconds"][f"cells={cells}"] = best_of(
            lambda: design(net, Fraction(4, 5), Fraction(1, 10), cells=cells))
    for cells in (10, 10 ** 4, 10 ** 5):
        out["baseline_seconds"][f"cells={cells}"] = best_of(lambda: naive_edges(net, cells), 3)
    s = out["seconds"]
    out["ratio_1e6_over_10"] = s["cells=1000000"] / s["cells=10"]
    out["baseline_ratio_1e5_over_10"] = (out["baseline_seconds"]["cells=100000"]
                                         / out["baseline_seconds"]["cells=10"])
    print(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()

"""Benchmark: the design LP, Clarabel and the exact crossover.

Prints JSON per network: the quotient's size, the Clarabel solve time,
the exact crossover time (Fraction simplex started from Clarabel's
point), the whole `optimize` call, and baselines measured in the same
run: Algorithm 1 (``design``) on the same question, and the exact
simplex started cold (big-M, no Clarabel hint) on the same LP. Networks:
the case study, the heterogeneous example, and chains of K copies of
the case study's sub-network (K = 8, 16) to show growth with the
quotient, never with the cells.

Run: ``.venv/bin/python benchmarks/bench_optimize.py``
"""

import json
import time
from fractions import Fraction
from pathlib import Path

from certify.check.network import load_network
from certify.check.optimality import build_lp
from certify.parameters.algorithm1 import design
from certify.parameters.optimal import _matrix, solve
from certify.parameters.simplex import exact_simplex
from certify.spec import load_spec
from certify.spec import normalize

ROOT = Path(__file__).resolve().parent.parent


def best_of(fn, repeat=3):
    times, result = [], None
    for _ in range(repeat):
        t0 = time.perf_counter()
        result = fn()
        times.append(time.perf_counter() - t0)
    return min(times), result


def chain(k):
    """K case-study sub-networks in a line, G1 -> G2 -> ... -> Gk."""
    base = normalize(load_spec(ROOT / "examples" / "road_traffic" / "network.toml"))
    sub = base["subnetworks"]["G3"]
    subnets = {f"G{i}": dict(sub) for i in range(1, k + 1)}
    links = [{"source": f"G{i - 1}:1", "target": f"G{i}", "cell": 0} for i in range(2, k + 1)]
    links.append({"source": f"G{k}:3", "target": "G1", "cell": 0})   # close the loop
    return load_network({"classes": {c: base["classes"][c] for c in ("odd", "even")},
                         "subnetworks": subnets, "nodes": {}, "links": links})


def measure(name, net, precision, eta_x):
    q = net.quotient()
    out = {"network": name, "nodes": len(q.nodes),
           "edges": len({(e.target, e.source) for e in q.edges})}
    for objective, kw in (("precision", {"eta_x": eta_x}), ("grid", {"precision": precision})):
        total, sol = best_of(lambda: solve(net, objective, **kw))
        lp = build_lp(q, objective, eta_x=kw.get("eta_x"), precision=kw.get("precision"))
        A, b, c = _matrix(lp)
        cold, _ = best_of(lambda: exact_simplex(A, b, c), 1)
        a1, _ = best_of(lambda: design(net, precision))
        out[objective] = {"value": str(sol.value), "rows": len(lp.rows),
                          "variables": len(lp.variables),
                          "clarabel_seconds": round(sol.lp_seconds, 4),
                          "exact_crossover_seconds": round(sol.exact_seconds, 4),
                          "crossover_warm_start": sol.crossover.get("warm"),
                          "bland_basis_changes_after_start": sol.crossover.get("changed"),
                          "optimize_seconds": round(total, 4),
                          "baseline_cold_exact_simplex_seconds": round(cold, 4),
                          "baseline_algorithm1_seconds": round(a1, 4)}
    return out


def main():
    case = load_spec(ROOT / "examples" / "road_traffic" / "network.toml")
    solve(case, "precision", eta_x=Fraction(1, 10))    # warm up cvxpy and imports
    nets = [("road_traffic", case, Fraction(4, 5), Fraction(1, 10)),
            ("heterogeneous", load_spec(ROOT / "examples" / "heterogeneous" / "network.toml"),
             Fraction(1), Fraction(1, 10))]
    nets += [(f"chain{k}", chain(k), Fraction(4, 5), Fraction(1, 10)) for k in (8, 16)]
    print(json.dumps([measure(*n) for n in nets], indent=2))


if __name__ == "__main__":
    main()

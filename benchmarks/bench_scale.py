"""Benchmark: the building at 10^3 … 10^6 rooms, by stage.

For each N, every stage runs in a fresh child process, so its time (wall
and CPU, user + system, its descendants' included) and peak memory (the
largest resident set of the child or a descendant, from ``os.wait4``, and
the sampled sum of PSS over its process tree, `run`) are its own; each
result also gives the load average
at its end (the machine is shared: CPU time is the fairer figure):

- ``generate``: ``examples/building/generate.py`` writing the tables;
- ``design_sparse``: `certify.parameters.sparse.design_sparse` on the
  building read from its CSV tables, in memory, with its exact integer
  proof of (26) edge by edge and Algorithm 1 (time of the design alone
  beside that of reading the tables);
- ``scc_scipy`` / ``scc_networkx``: the strongly connected components of
  the same graph, both ways (the sparse design uses the faster);
- ``design_cli``: ``certify design building.toml --key ... -o b.cert``
  through the tables, including its own exact check of what it signs;
  with ``--jobs`` at its default (search and self-check side by side, the
  check in one part per core, `certify.beside`);
- ``design_cli_jobs1``: the same with ``--jobs 1``, all in one process:
  the baseline of the two-core design, measured in the same run;
- ``check``: ``certify check b.cert --pub ...`` through the tables.

Stages that cannot run are reported ``"measured": false`` with the
reason, never estimated. The baseline, measured in the same run, is the
dense method (``certify design --method dense``) on the plain-node form
of the smallest N. Each stage's log-log slope of time against N is
fitted over the sizes it ran at: of the child's CPU time, or for the
in-memory stages of the stage's own CPU time (``design_s``, ``scc_s``:
no interpreter start-up). Prints JSON; ``--plot`` writes the log-log
figure.

Run: ``.venv/bin/python benchmarks/bench_scale.py [--sizes 1000 10000 100000 1000000]
[--plot scale.png] [--timeout 1800] [--baseline-timeout 1800] [--skip design_cli scc_networkx ...]``
"""

from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
GENERATE = ROOT / "examples" / "building" / "generate.py"
INLINE_MAX = 4096          # plain [nodes.NAME] specs stop here (certify/check/limits.py)


def tree_pss_mb(pid):
    """Return the proportional set size of a process and its descendants, in MB.

    PSS counts a page shared by k processes as 1/k in each, so the sum is
    the memory the tree holds (a forked child's shared pages once), where
    summing RSS would count them in every process. None if unreadable.
    """
    children, total, todo = {}, 0, [pid]
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        children.setdefault(int(fields[1]), []).append(int(stat.parent.name))
    while todo:
        p = todo.pop()
        todo += children.get(p, [])
        try:
            text = Path(f"/proc/{p}/smaps_rollup").read_text()
        except OSError:
            if p == pid:
                return None
            continue
        total += sum(int(line.split()[1]) for line in text.splitlines()
                     if line.startswith("Pss:"))
    return total / 1024


def run(cmd, timeout, cwd=None):
    """Run a child; return its times, peak memory and output.

    ``peak_rss_mb`` is the largest resident set of the child or of one
    of its descendants (``os.wait4``); ``peak_tree_pss_mb`` is the largest
    sum of PSS over the child and its descendants, sampled every 0.5 s
    (`tree_pss_mb`): the figure for a command that runs several
    processes at once.
    """
    t0 = time.perf_counter()
    peak, sampled = 0.0, 0.0
    with tempfile.TemporaryFile() as out:
        proc = subprocess.Popen(cmd, stdout=out, stderr=subprocess.STDOUT, cwd=cwd)
        deadline = t0 + timeout
        while True:
            pid, status, usage = os.wait4(proc.pid, os.WNOHANG)
            if pid:
                break
            if time.perf_counter() > deadline:
                proc.kill()
                os.wait4(proc.pid, 0)
                return {"measured": False, "reason": f"over the {timeout} s timeout"}
            if time.perf_counter() - sampled >= 0.5:
                sampled = time.perf_counter()
                peak = max(peak, tree_pss_mb(proc.pid) or 0.0)
            time.sleep(0.05)
        wall = time.perf_counter() - t0
        out.seek(0)
        text = out.read().decode(errors="replace")
    code = os.waitstatus_to_exitcode(status)
    if code != 0:
        return {"measured": False, "reason": f"exit {code}: {text[-400:]}",
                "wall_s": round(wall, 3), "cpu_s": round(usage.ru_utime + usage.ru_stime, 3)}
    return {"measured": True, "wall_s": round(wall, 3),
            "load_average": [round(x, 2) for x in os.getloadavg()],
            "cpu_s": round(usage.ru_utime + usage.ru_stime, 3),
            "peak_rss_mb": round(usage.ru_maxrss / 1024, 1),
            "peak_tree_pss_mb": round(peak, 1), "output": text}


def child_design(directory):
    """Child: read the tables, run design_sparse; print JSON timings."""
    import csv
    from fractions import Fraction

    from certify.check.gains import Coefficients
    from certify.parameters.sparse import design_sparse

    t0 = time.process_time()
    one = Fraction(1)
    coef, nodes, edges = {}, [], []
    with open(Path(directory) / "rooms.csv", newline="") as fh:
        for row in csv.DictReader(fh):
            a = sum(Fraction(row[f"a{j}"]) for j in range(1, 7) if row[f"a{j}"])
            b, c = Fraction(row["b"]), Fraction(row["c"])
            coef[row["name"]] = Coefficients(one, one, 1 - a - b, a, c, one, one)
            nodes.append(row["name"])
    with open(Path(directory) / "links.csv", newline="") as fh:
        edges = [(r["target"], int(r["slot"]), r["source"]) for r in csv.DictReader(fh)]
    t1 = time.process_time()
    d = design_sparse(nodes, edges, coef, precision=Fraction(1))
    t2 = time.process_time()
    print(json.dumps({"read_s": round(t1 - t0, 3), "design_s": round(t2 - t1, 3),
                      "nodes": len(nodes), "edges": len(edges), "sccs": len(d.lam),
                      "howard_rounds": d.rounds, "fixed_point_sweeps": d.sweeps,
                      "max_lambda": str(max(d.lam.values()))}))


def child_scc(directory, how):
    """Child: the SCCs of the building's graph, by scipy or networkx."""
    import csv

    import numpy as np

    with open(Path(directory) / "rooms.csv", newline="") as fh:
        index = {r["name"]: k for k, r in enumerate(csv.DictReader(fh))}
    with open(Path(directory) / "links.csv", newline="") as fh:
        pairs = [(index[r["source"]], index[r["target"]]) for r in csv.DictReader(fh)]
    import networkx as nx
    from scipy.sparse import csr_matrix
    from scipy.sparse.csgraph import connected_components

    t0 = time.process_time()
    if how == "scipy":
        src, tgt = np.array(pairs).T
        g = csr_matrix((np.ones(len(src), dtype=np.int8), (src, tgt)), shape=(len(index),) * 2)
        count = connected_components(g, directed=True, connection="strong")[0]
    else:
        g = nx.DiGraph()
        g.add_nodes_from(range(len(index)))
        g.add_edges_from(pairs)
        count = sum(1 for _ in nx.strongly_connected_components(g))
    print(json.dumps({"scc_s": round(time.process_time() - t0, 3), "sccs": count}))


def measure(n, work, timeout, stages):
    """Return {stage: result} for a building of n rooms."""
    py = sys.executable
    out, res = work / f"n{n}", {}
    res["generate"] = run([py, str(GENERATE), "--rooms", str(n), "--seed", "0",
                           "--out", str(out)], timeout)
    if "design_sparse" in stages:
        r = run([py, __file__, "--child", "design", str(out)], timeout)
        if r["measured"]:
            r.update(json.loads(r.pop("output").strip().splitlines()[-1]))
        res["design_sparse"] = r
    for how in ("scipy", "networkx"):
        if f"scc_{how}" in stages:
            r = run([py, __file__, "--child", how, str(out)], timeout)
            if r["measured"]:
                r.update(json.loads(r.pop("output").strip().splitlines()[-1]))
            res[f"scc_{how}"] = r
    cli = [py, "-m", "certify"]
    if "design_cli" in stages:
        run(cli + ["keygen", str(out / "keys")], timeout)
        cert, pub = out / "b.cert", out / "keys/certify.pub"
        res["design_cli"] = run(cli + ["design", str(out / "building.toml"), "--precision", "1",
                                       "--key", str(out / "keys/certify.key"), "-o", str(cert)],
                                timeout)
        res["check"] = run(cli + ["check", str(cert), "--pub", str(pub)], timeout) \
            if res["design_cli"]["measured"] else {"measured": False, "reason": "no certificate"}
    if "design_cli_jobs1" in stages:   # the same design in one process: the baseline of --jobs
        run(cli + ["keygen", str(out / "keys")], timeout)
        res["design_cli_jobs1"] = run(cli + [
            "design", str(out / "building.toml"), "--precision", "1", "--jobs", "1", "--key",
            str(out / "keys/certify.key"), "-o", str(out / "b1.cert")], timeout)
    if n <= INLINE_MAX and n == stages.get("smallest"):
        run([py, str(GENERATE), "--rooms", str(n), "--seed", "0", "--out",
             str(work / f"n{n}-inline"), "--inline"], timeout)
    return res


def stage_time(result):
    """Return a stage's own CPU seconds, else its child's."""
    return result.get("design_s", result.get("scc_s", result["cpu_s"]))


def slope(points):
    """Return the least-squares slope of log(time) against log(N)."""
    pts = [(math.log(n), math.log(t)) for n, t in points if t > 0]
    if len(pts) < 2:
        return None
    mx = sum(x for x, _ in pts) / len(pts)
    my = sum(y for _, y in pts) / len(pts)
    sxx = sum((x - mx) ** 2 for x, _ in pts)
    return round(sum((x - mx) * (y - my) for x, y in pts) / sxx, 3) if sxx else None


def plot(results, path):
    """Write the log-log figure of every measured stage."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 5))
    stages = sorted({s for r in results.values() for s in r})
    for s in stages:
        pts = [(n, stage_time(r[s])) for n, r in sorted(results.items())
               if s in r and r[s].get("measured") and stage_time(r[s]) > 0]
        if pts:
            ax.loglog(*zip(*pts), marker="o", label=s)
    ax.set_xlabel("rooms N")
    ax.set_ylabel("CPU seconds (the stage's own where measured in-process)")
    ax.set_title("certify on the building example")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)


def main():
    """Measure every size and print the JSON report."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[10 ** 3, 10 ** 4, 10 ** 5,
                                                                  10 ** 6])
    parser.add_argument("--timeout", type=float, default=1800, help="seconds per stage")
    parser.add_argument("--baseline-timeout", type=float,
                        help="seconds for the dense baseline (default: --timeout)")
    parser.add_argument("--plot", help="write the log-log figure (PNG) here")
    parser.add_argument("--work", help="keep the generated files here")
    parser.add_argument("--skip", nargs="*", default=[],
                        help="stages to skip (e.g. scc_networkx synthesize)")
    parser.add_argument("--child", nargs=2, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        how, directory = args.child
        child_design(directory) if how == "design" else child_scc(directory, how)
        return 0
    stages = dict.fromkeys({"design_sparse", "scc_scipy", "scc_networkx", "design_cli",
                            "design_cli_jobs1"}
                           - set(args.skip))
    stages["smallest"] = min(args.sizes)
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(args.work or tmp)
        work.mkdir(parents=True, exist_ok=True)
        results = {n: measure(n, work, args.timeout, stages) for n in sorted(args.sizes)}
        small = min(args.sizes)
        baseline = None
        if small <= INLINE_MAX:
            spec = work / f"n{small}-inline" / "building.toml"
            baseline = run([sys.executable, "-m", "certify", "design", str(spec), "--precision",
                            "1", "--method", "dense"], args.baseline_timeout or args.timeout)
            baseline.pop("output", None)
            baseline["rooms"] = small
    for r in results.values():
        for v in r.values():
            v.pop("output", None)
    names = sorted({s for r in results.values() for s in r})
    slopes = {s: slope([(n, stage_time(r[s])) for n, r in results.items()
                        if s in r and r[s].get("measured")]) for s in names}
    report = {"rooms": sorted(results), "stages": {str(n): r for n, r in sorted(results.items())},
              "slope_vs_n": slopes, "baseline_dense_design_cli": baseline,
              "cores": os.cpu_count()}
    if baseline and baseline.get("measured"):
        mine = results[small].get("design_cli", {})
        if mine.get("measured"):
            report["sparse_over_dense_cpu"] = round(mine["cpu_s"] / baseline["cpu_s"], 3)
    if args.plot:
        plot(results, args.plot)
        report["plot"] = args.plot
    json.dump(report, sys.stdout, indent=2)
    print()
    return 0


if __name__ == "__main__":
    sys.exit(main())

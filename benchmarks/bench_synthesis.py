"""Benchmark: certify's synthesis beside SCOTS v0.2, both run here.

Two problems, each solved by certify and by SCOTS v0.2 (through our own
driver, ``benchmarks/scots_driver/driver.cc``, compiled against the SCOTS
checkout named by the environment variable ``SCOTS_DIR``) in the same run:

* ``traffic``: the road-traffic G1 odd cell, x⁺ = 17/30·x + 3/20·w₁ +
  3/20·w₂ + 5·u, u ∈ {0, 1}, w ∈ [5, 15]² (for SCOTS a disturbance
  3/20·(w₁ + w₂) with centre 3 and radius 3/2), grid η on [5, 15], safe set
  the cells wholly inside [5, 15]; η = 1/10 … 1/10000;
* ``affine3``: a 3-state discrete-time affine class (below) at about 10⁴,
  10⁵ and 10⁶ cells.

certify is timed three ways: ``certify_s`` one node (abstraction +
synthesis, `synthesize_design` on that node), ``certify_batch_per_node_s``
all 16 quotient nodes of the case study in one batch, divided by 16
(``certify_batch_models`` says how many distinct symbolic models they make:
nodes with the same dynamics, sets, grid and internal-input box share one),
and ``certify_abstract_then_synthesize_s`` the per-node path (`abstract`
then `synthesize_safety`, cell by cell, the reference the others must equal). Times are the best of N runs (the
machine may be shared). The controllers of the two tools are compared pair
by pair (cell, input) on absolute grid coordinates (so SCOTS's grid, which
drops x = 5.0 at η ≤ 1/1000 through its rounding of the lower-left corner,
lines up); every difference is listed with the distance of the exact image
bound to the nearest cell face. ``same_controller`` is true when every
difference is such a tie (certify's cover rule excludes a cell an image only
touches; SCOTS widens by η/10¹⁰ and counts it), ``identical_pairs`` when
there is none. ``certify_peak_MB`` is tracemalloc's peak of the call;
``scots_peak_rss_MB`` the driver's peak resident set (VmHWM).

Run ``SCOTS_DIR=/path/to/scots-v0.2 python benchmarks/bench_synthesis.py
--json``. Without ``SCOTS_DIR`` SCOTS is not measured and every ``scots_*``
field is null. SCOTS at η = 1/10000 needs about 16 GB: it runs only with
``--max-eta-scots 1/10000``, and then only if the machine has at least
``--scots-min-free-gb`` (default 19) GiB available when it starts; the
driver runs under an address-space limit (``RLIMIT_AS``, 1 GiB below what is
available, at most ``--scots-max-gb``), so it fails rather than take the
machine down. A SCOTS run that is skipped or fails says why in
``scots_not_measured``.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import resource
import subprocess
import sys
import tempfile
import time
import tracemalloc
from fractions import Fraction
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from certify.synthesis.abstraction import abstract  # noqa: E402
from certify.check.network import load_network  # noqa: E402
from certify.spec import load_spec  # noqa: E402
from certify.synthesis.safety import synthesize_design, synthesize_safety  # noqa: E402

F = Fraction
DRIVER = Path(__file__).resolve().parent / "scots_driver" / "driver.cc"
TRAFFIC_ETAS = [F(1, 10), F(1, 100), F(1, 1000), F(1, 10000)]
AFFINE3_COUNTS = [22, 47, 100]         # points per dimension: 10 648, 103 823, 10^6 cells
DEFAULT_MAX_ETA_SCOTS = F(1, 1000)


# -- the problems, exact; SCOTS gets them as doubles -----------------------

def traffic_problem(eta):
    """Return the G1 odd cell as an affine map with a box disturbance."""
    return {"A": [[F(17, 30)]], "B": [[F(5)]], "c": [F(0)], "wc": [F(3)], "wr": [F(3, 2)],
            "lb": [F(5)], "ub": [F(15)], "eta": [eta], "slo": [F(5)], "shi": [F(15)],
            "inputs": [F(0), F(1)]}


# x⁺ = A x + B u + c + d·w with w = y of the next cell (y = x1) in [0, 1].
A3 = [[F(1, 2), F(1, 10), F(0)], [F(1, 10), F(1, 2), F(1, 10)], [F(0), F(1, 10), F(1, 2)]]
B3 = [F(1, 5), F(0), F(1, 5)]
C3 = [F(1, 10)] * 3
D3 = [F(1, 10), F(0), F(0)]


def affine3_network():
    """Return a one-class network with the 3-state affine class."""
    names = ["x1", "x2", "x3"]
    dyn = {}
    for i, n in enumerate(names):
        terms = [f"{a}*{m}" for a, m in zip(A3[i], names) if a] + \
            ([f"{B3[i]}*u"] if B3[i] else []) + ([f"{D3[i]}*w"] if D3[i] else []) + [str(C3[i])]
        dyn[n] = " + ".join(terms)
    box = {n: ["0", "1"] for n in names}
    cls = {"states": names, "inputs": ["u"], "internal": ["w"], "outputs": ["y"],
           "dynamics": dyn, "output_map": {"y": "x1"}, "state_set": box,
           "input_set": {"u": {"set": ["0", "1"]}}, "safe_set": box, "lyapunov": "inf_norm",
           "gains": {g: "r" for g in ("psi_lower", "psi_upper", "kappa", "rho_w", "rho_u",
                                      "gamma_hat", "ell")}}
    return load_network({"classes": {"c": cls},
                         "subnetworks": {"G": {"period": 1, "residues": ["c"],
                                               "offsets": {"c": [1]}}}})


def affine3_problem(points):
    """Return the 3-state class for SCOTS: w ∈ [0, 1] as a disturbance."""
    eta = F(1, points - 1)
    return {"A": A3, "B": [[b] for b in B3], "c": C3, "wc": [d / 2 for d in D3],
            "wr": [abs(d) / 2 for d in D3], "lb": [F(0)] * 3, "ub": [F(1)] * 3,
            "eta": [eta] * 3, "slo": [F(0)] * 3, "shi": [F(1)] * 3, "inputs": [F(0), F(1)]}


# -- SCOTS -------------------------------------------------------------------

def build_driver(scots_dir, work):
    """Compile the driver against SCOTS_DIR; return its path or raise."""
    exe = Path(work) / "scots_driver"
    cmd = ["g++", "-O3", "-std=c++11", "-I", str(Path(scots_dir) / "src"),
           "-I", str(Path(scots_dir) / "utils"), str(DRIVER), "-o", str(exe)]
    done = subprocess.run(cmd, capture_output=True, text=True)
    if done.returncode:
        raise RuntimeError(f"cannot compile the SCOTS driver: {done.stderr[-400:]}")
    return exe


def available_bytes():
    """Return the memory available now (MemAvailable), or None if unknown."""
    try:
        for line in Path("/proc/meminfo").read_text().splitlines():
            if line.startswith("MemAvailable:"):
                return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    return None


def run_scots(exe, prob, repeat, work, limit_bytes=None):
    """Run SCOTS on a problem; return its report and winning (k, u) pairs.

    ``limit_bytes`` caps the driver's address space (RLIMIT_AS): past it an
    allocation fails and the driver exits, instead of exhausting the machine.
    """
    dim = len(prob["lb"])
    nums = [dim, 1]
    nums += [a for row in prob["A"] for a in row] + [b for row in prob["B"] for b in row]
    for key in ("c", "wc", "wr", "lb", "ub", "eta", "slo", "shi"):
        nums += prob[key]
    u = prob["inputs"]
    nums += [u[0], u[-1], u[1] - u[0], repeat]
    text = " ".join(repr(float(v)) if isinstance(v, Fraction) else str(v) for v in nums)
    win_path = Path(work) / "scots_winning.txt"
    def limit():
        if limit_bytes:
            resource.setrlimit(resource.RLIMIT_AS, (limit_bytes, limit_bytes))

    done = subprocess.run([str(exe), str(win_path)], input=text, capture_output=True, text=True,
                          preexec_fn=limit)
    if done.returncode:
        raise RuntimeError(f"SCOTS driver failed: {done.stderr[-400:]}")
    report = json.loads(done.stdout)
    # SCOTS's first grid point, as an integer coordinate k·η.
    first = [round(F(x) / e) for x, e in zip(report["first"], prob["eta"])]
    pairs = set()
    with open(win_path) as fh:
        for line in fh:
            i, *js = (int(v) for v in line.split())
            ks = []
            for f, c in zip(first, report["count"]):
                i, r = divmod(i, c)
                ks.append(f + r)
            pairs.update((tuple(ks), u[j]) for j in js)
    win_path.unlink()
    report["first_k"] = first
    return report, pairs


# -- certify -----------------------------------------------------------------

def best(fn, repeat):
    """Return (best wall time, last result) of a call."""
    times, out = [], None
    for _ in range(repeat):
        start = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - start)
    return min(times), out


def pairs_of(ctrl):
    """Return a controller's allowed (absolute grid coordinates, input) pairs."""
    out = set()
    for i, j in zip(*np.nonzero(ctrl.allowed)):
        out.add((ctrl.grid.unravel(int(i)), ctrl.inputs[j][0]))
    return out


def transitions_inside(model):
    """Return the (cell, input, successor) triples of pairs whose image stays on the grid."""
    count = np.asarray(model.grid.count)
    inside = ((model.lo >= 0) & (model.hi <= count - 1)).all(axis=-1)
    width = np.prod((model.hi.astype(np.int64) - model.lo + 1).clip(0), axis=-1)
    return int(width[inside].sum())


def peak_bytes(fn):
    """Return the peak traced allocation of a call, in bytes."""
    tracemalloc.start()
    fn()
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    return peak


def face_distance(prob, ks, u):
    """Return the smallest distance, in cells, of the exact image bounds to a cell face."""
    out = None
    for d, eta in enumerate(prob["eta"]):
        centre = [k * e for k, e in zip(ks, prob["eta"])]
        mid = sum(a * x for a, x in zip(prob["A"][d], centre)) + prob["B"][d][0] * u + \
            prob["c"][d] + prob["wc"][d]
        rad = sum(abs(a) * e / 2 for a, e in zip(prob["A"][d], prob["eta"])) + prob["wr"][d]
        for bound in (mid - rad, mid + rad):
            t = bound / eta + F(1, 2)              # faces are at integers of t
            dist = min(t - (t.numerator // t.denominator), -(-t.numerator // t.denominator) - t)
            out = dist if out is None else min(out, dist)
    return out


def compare(prob, ours, theirs):
    """Compare the two controllers; explain every difference."""
    only_ours, only_theirs = sorted(ours - theirs), sorted(theirs - ours)
    diffs = []
    for side, items in (("certify only", only_ours), ("scots only", only_theirs)):
        for ks, u in items:
            dist = face_distance(prob, ks, u)
            diffs.append({"side": side, "k": list(ks), "u": str(u),
                          "image_bound_to_face_cells": float(dist),
                          "why": "float tie at a cell face (SCOTS's eta/1e10 margin)"
                          if dist < F(1, 10**6) else "unexplained"})
    unexplained = sum(d["why"] == "unexplained" for d in diffs)
    return {"same_controller": not unexplained, "identical_pairs": not diffs,
            "differences": len(diffs),
            "unexplained": unexplained,
            "difference_list": diffs[:20]}


def repeats(cells):
    """Return how often to repeat a run of this size."""
    return 200 if cells <= 2_000 else 30 if cells <= 20_000 else 7 if cells <= 200_000 else 3


def traffic_rows(exe, max_eta_scots, work, memory):
    """Run the traffic cell at every η."""
    quotient = load_spec(ROOT / "examples" / "road_traffic" / "network.toml").quotient()
    rows = []
    for eta in TRAFFIC_ETAS:
        one = {"G1.odd": (eta, 0)}
        every = {n: (eta, 0) for n in quotient.nodes}
        model = abstract(quotient, "G1.odd", eta)
        n = repeats(model.grid.size)
        t_one, ctrl = best(lambda: synthesize_design(quotient, one)["G1.odd"], n)
        t_all, batch = best(lambda: synthesize_design(quotient, every), n)
        for name in every:
            assert np.array_equal(batch[name].allowed, synthesize_safety(
                abstract(quotient, name, eta)).allowed), f"batch disagrees at {name}"
        t_old, old = best(lambda: synthesize_safety(abstract(quotient, "G1.odd", eta)), n)
        assert np.array_equal(old.allowed, ctrl.allowed), "single node path disagrees"
        row = {"problem": "traffic G1 odd", "eta": str(eta), "cells": model.grid.size,
               "inputs": len(model.inputs), "winning": int(ctrl.winning.sum()),
               "certify_s": t_one, "certify_batch_per_node_s": t_all / len(every),
               "certify_batch_nodes": len(every),
               "certify_batch_models": len({id(c.allowed) for c in batch.values()}),
               "certify_abstract_then_synthesize_s": t_old,
               "certify_transitions_inside": transitions_inside(model),
               "certify_peak_MB": peak_bytes(
                   lambda: synthesize_design(quotient, one)) / 1e6,
               "repeats": n}
        # One SCOTS run at 1/10000 takes minutes: no repeats there.
        row.update(scots_fields(exe, traffic_problem(eta), eta, max_eta_scots,
                                n if model.grid.size <= 50_000 else 1, ctrl, work, memory))
        if row["scots_abstraction_s"] is not None:
            scots = row["scots_abstraction_s"] + row["scots_synthesis_s"]
            row["speedup_single_node"] = scots / t_one
            row["speedup_batch_per_node"] = scots / row["certify_batch_per_node_s"]
        rows.append(row)
        print(f"traffic eta {eta}: certify {t_one * 1e3:.3f} ms, batch/node "
              f"{row['certify_batch_per_node_s'] * 1e3:.3f} ms, scots "
              f"{row.get('scots_abstraction_s')}", file=sys.stderr)
    return rows


def scots_fields(exe, prob, eta, max_eta_scots, n, ctrl, work, memory):
    """Return the scots_* fields of a row (null when not measured)."""
    fields = {"scots_abstraction_s": None, "scots_synthesis_s": None,
              "scots_transitions": None, "scots_peak_rss_MB": None, "same_controller": None}
    if exe is None:
        fields["scots_not_measured"] = "SCOTS_DIR is not set"
        return fields
    if eta < max_eta_scots:
        fields["scots_not_measured"] = (f"eta {eta} is finer than --max-eta-scots "
                                        f"{max_eta_scots} (SCOTS needs about 16 GB at 1/10000)")
        return fields
    free, limit = available_bytes(), None
    if eta < DEFAULT_MAX_ETA_SCOTS:          # the runs that need many GB: guarded
        if free is None or free < memory["min_free"]:
            fields["scots_not_measured"] = (
                f"{(free or 0) / 2**30:.1f} GiB available, fewer than --scots-min-free-gb "
                f"{memory['min_free'] / 2**30:.0f}")
            return fields
        limit = min(memory["max"], free - 2**30)
    fields["scots_available_GiB_at_start"] = None if free is None else round(free / 2**30, 1)
    fields["scots_address_limit_GiB"] = None if limit is None else round(limit / 2**30, 1)
    try:
        report, theirs = run_scots(exe, prob, max(1, min(n, 200)), work, limit)
    except RuntimeError as err:
        fields["scots_not_measured"] = f"the driver failed (memory limit?): {err}"
        return fields
    fields.update({"scots_abstraction_s": report["abstraction_s"],
                   "scots_synthesis_s": report["synthesis_s"],
                   "scots_transitions": report["transitions"],
                   "scots_peak_rss_MB": report["peak_rss_kb"] / 1e3,
                   "scots_cells": report["cells"], "scots_first_k": report["first_k"]})
    fields.update(compare(prob, pairs_of(ctrl), theirs))
    return fields


def affine3_rows(exe, work, memory):
    """Run the 3-state class at 10^4, 10^5, 10^6 cells."""
    quotient = affine3_network().quotient()
    rows = []
    for points in AFFINE3_COUNTS:
        eta = F(1, points - 1)
        model = abstract(quotient, "G.c", eta)
        n = max(1, repeats(model.grid.size) // 3)
        t_abs, model = best(lambda: abstract(quotient, "G.c", eta), n)
        t_syn, ctrl = best(lambda: synthesize_safety(model), n)
        row = {"problem": "affine3", "eta": str(eta), "cells": model.grid.size,
               "inputs": len(model.inputs), "winning": int(ctrl.winning.sum()),
               "certify_s": t_abs + t_syn, "certify_abstraction_s": t_abs,
               "certify_synthesis_s": t_syn,
               "certify_transitions_inside": transitions_inside(model),
               "certify_peak_MB": peak_bytes(
                   lambda: synthesize_safety(abstract(quotient, "G.c", eta))) / 1e6,
               "repeats": n}
        del model
        row.update(scots_fields(exe, affine3_problem(points), eta, F(0), n, ctrl, work,
                                memory))
        if row["scots_abstraction_s"] is not None:
            row["speedup_single_node"] = (row["scots_abstraction_s"] + row["scots_synthesis_s"]) \
                / row["certify_s"]
        row["certify_bytes_per_cell_input"] = row["certify_peak_MB"] * 1e6 / (
            row["cells"] * row["inputs"])
        rows.append(row)
        print(f"affine3 {row['cells']} cells: certify {row['certify_s']:.3f} s, scots "
              f"{row.get('scots_abstraction_s')}", file=sys.stderr)
    return rows


def machine():
    """Return what the figures were measured on."""
    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return {"cpu": cpu, "cores": os.cpu_count(), "python": platform.python_version(),
            "numpy": np.__version__, "load_average_at_start": os.getloadavg()[0],
            "memory_GB": round(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES") / 1e9, 1)}


def main():
    """Parse the options, run, print JSON."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true",
                        help="print only the JSON array of rows (one object per eta)")
    parser.add_argument("--max-eta-scots", default=str(DEFAULT_MAX_ETA_SCOTS),
                        help="the finest eta at which SCOTS runs (default 1/1000)")
    parser.add_argument("--scots-min-free-gb", type=float, default=19,
                        help="run SCOTS finer than 1/1000 only with this many GiB available")
    parser.add_argument("--scots-max-gb", type=float, default=19,
                        help="the driver's address-space limit there, in GiB")
    parser.add_argument("--no-affine3", action="store_true", help="skip the 3-state class")
    parser.add_argument("-o", "--output", help="also write the JSON here")
    args = parser.parse_args()
    scots_dir = os.environ.get("SCOTS_DIR")
    with tempfile.TemporaryDirectory() as work:
        exe = build_driver(scots_dir, work) if scots_dir else None
        if exe is None:
            print("SCOTS was not measured: set SCOTS_DIR to a SCOTS v0.2 checkout",
                  file=sys.stderr)
        memory = {"min_free": int(args.scots_min_free_gb * 2**30),
                  "max": int(args.scots_max_gb * 2**30)}
        rows = traffic_rows(exe, F(args.max_eta_scots), work, memory)
        if not args.no_affine3:
            rows += affine3_rows(exe, work, memory)
    where = machine()
    for row in rows:
        row["machine"] = where
    if args.json:
        text = json.dumps(rows, indent=1)
    else:
        text = json.dumps({"machine": machine(), "rows": rows}, indent=1)
    print(text)
    if args.output:
        Path(args.output).write_text(json.dumps({"machine": machine(), "rows": rows}, indent=1)
                                     + "\n")


if __name__ == "__main__":
    main()

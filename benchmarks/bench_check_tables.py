"""Time and peak memory of ``certify check`` on table networks of N rooms.

Usage: ``python benchmarks/bench_check_tables.py [N ...] [--dir DIR]``
(default N = 10^4 and 10^5). Prints JSON: per N, the wall and CPU
seconds and the peak RSS of the ``certify check`` process, and the fitted
slope of CPU time against N between consecutive sizes (1 is linear).

Each building is rooms on rings of 3, 4 and 5, every room with its own
wall coupling a ∈ [0.1, 0.12), loss b ∈ [0.05, 0.1] and heater gain c:
T⁺ = (1 − 2a − b)T + a(w1 + w2) + 10b + cu. So that the benchmark times
the checker, not a design, the certificate is written directly with a
design that is exact by hand: ϖ_i = ϑ_i = 1, φ = 0, η^u = 0,
η^x = b (then (19) holds with equality: 1 − κ − ρ_w = b), σ = 1 and λ
the largest γ = 2a/(2a + b) of the ring. ``certify check`` recomputes
every obligation of every room from the tables; nothing here is trusted.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import math
import resource
import subprocess
import sys
import time
from fractions import Fraction
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from certify.check.envelope import canonical_json  # noqa: E402
from certify.check.rational import write_rational  # noqa: E402
from certify.check.tables import PARAMETER_COLUMNS  # noqa: E402
from certify.check.verify import FORMAT  # noqa: E402
from certify.signing import sign_payload  # noqa: E402
from certify.spec import load_spec, normalize  # noqa: E402
from tests.test_tables_spec import ROOM, write_building  # noqa: E402


def room(k):
    """Return the exact (a, b, c) of room k, as decimals and Fractions."""
    text = (f"0.{10000 + (k % 997) * 2:05d}", f"0.{500 + (k % 101) * 5:04d}", f"0.{50 + k % 7}")
    return text, tuple(Fraction(t) for t in text)


def write(path, n):
    """Write building.toml, the tables and the signed certificate for n rooms."""
    nodes, edges, params = ["name,class,a,b,c"], ["target,slot,source"], [",".join(PARAMETER_COLUMNS)]
    k = 0
    while k < n:
        length = min(3 + (k // 3) % 3, n - k) if n - k >= 3 else n - k
        ring = range(k, k + length)
        lam = max(2 * room(j)[1][0] / (2 * room(j)[1][0] + room(j)[1][1]) for j in ring)
        for j in ring:
            (ta, tb, tc), (a, b, c) = room(j)
            nodes.append(f"r{j},room,{ta},{tb},{tc}")
            nxt, prv = k + (j - k + 1) % length, k + (j - k - 1) % length
            edges += [f"r{j},1,r{nxt}", f"r{j},2,r{prv}"]
            params.append(f"r{j},1,1,{write_rational(b)},{write_rational(b)},0,0 0,"
                          f"{write_rational(lam)},1")
        k += length
    files = {}
    for name, rows in (("rooms.csv", nodes), ("links.csv", edges), ("b.parameters.csv", params)):
        files[name] = ("\n".join(rows) + "\n").encode()
        (path / name).write_bytes(files[name])
    small = path / "small"
    small.mkdir(exist_ok=True)
    network = normalize(load_spec(write_building(small, 12)))   # the class, normalized
    (path / "building.toml").write_text(ROOM + '\n[tables]\nnodes = "rooms.csv"\n'
                                        'edges = "links.csv"\n')

    def ref(name, rows):
        return {"path": name, "sha256": hashlib.sha256(files[name]).hexdigest(), "rows": rows}
    network["tables"] = {"nodes": ref("rooms.csv", n), "edges": ref("links.csv", 2 * n)}
    payload = {"format": FORMAT, "network": network,
               "network_sha256": hashlib.sha256(canonical_json(network)).hexdigest(),
               "precision": "1", "epsilon": "1", "parameters": {}, "small_gain": [],
               "obligations": [], "design": {"method": "by hand (benchmarks/bench_check_tables.py)"},
               "parameters_table": ref("b.parameters.csv", n)}
    if not (path / "keys").exists():
        subprocess.run([sys.executable, "-m", "certify", "keygen", str(path / "keys")],
                       check=True, capture_output=True)
    (path / "b.cert").write_bytes(sign_payload(payload, path / "keys/certify.key"))


def measure(path):
    """Run certify check once; return its wall, CPU seconds and peak RSS."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    proc = subprocess.run([sys.executable, "-m", "certify", "check", str(path / "b.cert"),
                           "--pub", str(path / "keys/certify.pub")], capture_output=True, text=True)
    wall = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    last = proc.stdout.strip().splitlines()[-1] if proc.stdout.strip() else proc.stderr[-300:]
    return {"exit": proc.returncode, "verdict": last, "wall_s": round(wall, 2),
            "cpu_s": round(after.ru_utime + after.ru_stime - before.ru_utime - before.ru_stime, 2),
            "peak_rss_mb": round(after.ru_maxrss / 1024)}


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("sizes", nargs="*", type=int, default=[10_000, 100_000])
    parser.add_argument("--dir", default="/tmp/certify-bench-check-tables")
    args = parser.parse_args()
    out, prev = {}, None
    for n in args.sizes:
        path = Path(args.dir, str(n))
        path.mkdir(parents=True, exist_ok=True)
        t = time.perf_counter()
        write(path, n)
        out[n] = {"write_s": round(time.perf_counter() - t, 2), **measure(path)}
        if prev:
            out[n]["slope_cpu"] = round(math.log(out[n]["cpu_s"] / out[prev]["cpu_s"])
                                        / math.log(n / prev), 3)
        prev = n
        print(json.dumps({n: out[n]}), file=sys.stderr, flush=True)
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()

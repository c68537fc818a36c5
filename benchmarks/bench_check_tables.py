"""Time and peak memory of ``certify check`` on table networks of N rooms.

Usage: ``python benchmarks/bench_check_tables.py [N ...] [--dir DIR]``
(default N = 10^4 and 10^5). Prints JSON: per N, the wall and CPU
seconds and the peak RSS of the ``certify check`` process, how many
obligations it checked, and the fitted slope of CPU time against N
between consecutive sizes (1 is linear).

The building is ``examples/building/generate.py --rooms N --seed 0``:
floors of rooms in a grid, up to six neighbours, every room with its
own couplings a_j, loss b and heater gain c. So that the benchmark times
the checker, not a design, the certificate is written directly with a
design that is exact by hand: ϖ_i = ϑ_i = 1, φ = 0, η^u = 0, η^x = b
(then (19) holds with equality: 1 − κ − ρ_w = b), σ = 1 and λ the
largest γ = Σa/(Σa + b) of the building. ``certify check`` recomputes
every obligation of every room from the tables; nothing here is trusted.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import math
import os
import re
import resource
import subprocess
import sys
import time
from fractions import Fraction
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from certify.check.envelope import canonical_json  # noqa: E402
from certify.rationals import write_rational  # noqa: E402
from certify.check.tables import PARAMETER_COLUMNS  # noqa: E402
from certify.check.verify import FORMAT  # noqa: E402
from certify.signing import sign_payload  # noqa: E402
from certify.spec import load_spec, normalize  # noqa: E402

GENERATE = ROOT / "examples" / "building" / "generate.py"


def write(path, n):
    """Write the building's tables, its parameters table and the signed certificate."""
    subprocess.run([sys.executable, str(GENERATE), "--rooms", str(n), "--seed", "0", "--out",
                    str(path)], check=True)
    rows = (path / "rooms.csv").read_text().splitlines()[1:]
    lam, params = Fraction(0), [",".join(PARAMETER_COLUMNS)]
    for row in rows:
        name, _, *cells = row.split(",")
        a = sum(Fraction(x) for x in cells[:6] if x)
        b, k = Fraction(cells[6]), sum(1 for x in cells[:6] if x)
        lam = max(lam, a / (a + b))
        eta = write_rational(b)
        params.append(f"{name},1,1,{eta},{eta},0,{' '.join(['0'] * k)},LAMBDA,1")
    lam = write_rational(lam if lam > 0 else Fraction(1, 2))
    text = ("\n".join(params) + "\n").replace("LAMBDA", lam).encode()
    (path / "b.parameters.csv").write_bytes(text)
    network = normalize(load_spec(path / "building.toml"))   # the tables, hashed
    payload = {"format": FORMAT, "network": network,
               "network_sha256": hashlib.sha256(canonical_json(network)).hexdigest(),
               "precision": "1", "epsilon": "1", "parameters": {}, "small_gain": [],
               "obligations": [], "design": {"method": "by hand (benchmarks/bench_check_tables.py)"},
               "parameters_table": {"path": "b.parameters.csv", "rows": n,
                                    "sha256": hashlib.sha256(text).hexdigest()}}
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
    checked = re.search(r"all (\d+) obligations", last)
    return {"exit": proc.returncode, "verdict": last[:200], "wall_s": round(wall, 2),
            "obligations": int(checked.group(1)) if checked else None,
            "load_average": [round(x, 2) for x in os.getloadavg()],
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

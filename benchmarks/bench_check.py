"""Benchmark: ``certify check`` wall time, start to verdict.

Designs and signs the case-study certificate (ϖ = 4/5, η^x = 1/10) with a
fresh key in a temporary directory, then times, in the same run,
``python -m certify check CERT --pub PUB`` (a new interpreter each time,
as a user runs it) against the baseline ``python -c pass``. Prints JSON
with the median of each and the target (< 0.3 s for the check).

Two regimes: with bytecode caching (an installed package: the cache
goes to a temporary PYTHONPYCACHEPREFIX and is warmed by one untimed
run), and without it (PYTHONDONTWRITEBYTECODE=1, every module compiled
from source on each run, as in some sandboxes). CPU seconds of the
child (user + system) are printed beside the wall times: other work on
the machine disturbs them less.

Run: ``.venv/bin/python benchmarks/bench_check.py [--repeat N]``
"""

import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from fractions import Fraction
from pathlib import Path

CASE = Path(__file__).parent.parent / "examples" / "road_traffic" / "network.toml"
TARGET_S = 0.3


def wall(cmd, repeat, env):
    subprocess.run(cmd, capture_output=True, env=env)   # warm the bytecode cache
    times, cpu = [], []
    for _ in range(repeat):
        r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
        t0 = time.perf_counter()
        proc = subprocess.run(cmd, capture_output=True, env=env)
        times.append(time.perf_counter() - t0)
        r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
        cpu.append(r1.ru_utime + r1.ru_stime - r0.ru_utime - r0.ru_stime)
        if proc.returncode != 0:
            raise SystemExit(f"{cmd} exited {proc.returncode}: {proc.stderr.decode()[-400:]}")
    return times, cpu


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=15)
    args = parser.parse_args()
    from certify.parameters.algorithm1 import design_payload
    from certify.signing import keygen, sign_payload
    from certify.spec import load_spec

    with tempfile.TemporaryDirectory() as tmp:
        key, pub = keygen(tmp)
        payload = design_payload(load_spec(CASE), Fraction(4, 5), eta_x=Fraction(1, 10),
                                 eta_u=Fraction(0))
        cert = Path(tmp) / "road_traffic.cert"
        cert.write_bytes(sign_payload(payload, key))
        cmd = [sys.executable, "-m", "certify", "check", str(cert), "--pub", str(pub)]
        cached = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
        cached["PYTHONPYCACHEPREFIX"] = str(Path(tmp) / "pycache")
        uncached = {**os.environ, "PYTHONDONTWRITEBYTECODE": "1"}
        (check, check_cpu), (base, base_cpu) = (wall(cmd, args.repeat, cached),
                                                wall([sys.executable, "-c", "pass"], args.repeat, cached))
        check_src, _ = wall(cmd, args.repeat, uncached)
        size = cert.stat().st_size
    med_check, med_base = statistics.median(check), statistics.median(base)
    print(json.dumps({
        "benchmark": "certify check, case study, start to verdict",
        "repeat": args.repeat,
        "certificate_bytes": size,
        "check_wall_s_median": round(med_check, 4),
        "check_wall_s_min": round(min(check), 4),
        "baseline_python_pass_s_median": round(med_base, 4),
        "check_minus_baseline_s": round(med_check - med_base, 4),
        "check_cpu_s_median": round(statistics.median(check_cpu), 4),
        "baseline_cpu_s_median": round(statistics.median(base_cpu), 4),
        "load_average_1min": round(os.getloadavg()[0], 2),
        "check_wall_s_median_no_bytecode_cache": round(statistics.median(check_src), 4),
        "target_s": TARGET_S,
        "meets_target": med_check < TARGET_S,
    }, indent=1))


if __name__ == "__main__":
    main()

"""Benchmark: ``certify check`` wall time, start to verdict.

Designs and signs the case-study certificate (ϖ = 4/5, η^x = 1/10) with a
fresh key in a temporary directory, then times, in the same run,
``python -m certify check CERT --pub PUB`` (a new interpreter each time,
as a user runs it) against the baseline ``python -c pass``. Prints JSON
with the median of each and the target (< 0.3 s for the check).

Run: ``.venv/bin/python benchmarks/bench_check.py [--repeat N]``
"""

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
import time
from fractions import Fraction
from pathlib import Path

CASE = Path(__file__).parent.parent / "examples" / "road_traffic" / "network.toml"
TARGET_S = 0.3


def wall(cmd, repeat):
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        proc = subprocess.run(cmd, capture_output=True)
        times.append(time.perf_counter() - t0)
        if proc.returncode != 0:
            raise SystemExit(f"{cmd} exited {proc.returncode}: {proc.stderr.decode()[-400:]}")
    return times


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=15)
    args = parser.parse_args()
    from certify.design import design_payload
    from certify.signing import keygen, sign_payload
    from certify.spec import load_spec

    with tempfile.TemporaryDirectory() as tmp:
        key, pub = keygen(tmp)
        payload = design_payload(load_spec(CASE), Fraction(4, 5), eta_x=Fraction(1, 10),
                                 eta_u=Fraction(0))
        cert = Path(tmp) / "road_traffic.cert"
        cert.write_bytes(sign_payload(payload, key))
        check = wall([sys.executable, "-m", "certify", "check", str(cert), "--pub", str(pub)],
                     args.repeat)
        base = wall([sys.executable, "-c", "pass"], args.repeat)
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
        "target_s": TARGET_S,
        "meets_target": med_check < TARGET_S,
    }, indent=1))


if __name__ == "__main__":
    main()

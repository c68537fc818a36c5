"""Benchmark: hostile input files at the documented limits (issue 10).

Families 1 and 3 (and 8): the worst input of each at the limits of
``docs/limits.md``, run as a user runs certify (a new interpreter each
time). For every input it prints the exit code, wall seconds and the
child's peak resident memory (``wait4``), beside the baseline measured
in the same run: ``certify check`` of the good case-study certificate.
Goal (issue 10): under 2 s and 500 MB each.

Run: ``.venv/bin/python benchmarks/bench_hostile_input.py``
"""

import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CERTS = ROOT / "tests" / "data" / "certificates"
SCOTS = ROOT / "tests" / "data" / "controllers" / "traffic_g1_odd_eta0.1.scs"
GOAL_S, GOAL_MB = 2.0, 500


def measure(args, timeout=120):
    """Run ``certify ARGS``; return (exit code, seconds, peak MB)."""
    start = time.perf_counter()
    proc = subprocess.Popen([sys.executable, "-m", "certify", *map(str, args)], cwd=ROOT,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = start + timeout
    while True:
        pid, status, usage = os.wait4(proc.pid, os.WNOHANG)
        if pid:
            break
        if time.perf_counter() > deadline:
            proc.kill()
            pid, status, usage = os.wait4(proc.pid, 0)
            break
        time.sleep(0.01)
    seconds = time.perf_counter() - start
    return os.waitstatus_to_exitcode(status), round(seconds, 3), round(usage.ru_maxrss / 1024, 1)


def inputs(tmp):
    """Write the hostile files; return name -> certify arguments."""
    pub, good = CERTS / "signer.pub", CERTS / "good.cert"
    escapes = tmp / "escapes.cert"       # family 1: 4 MiB, an unterminated string of \"
    escapes.write_bytes(b'{"payloadType":"' + b'\\"' * ((4 << 20) // 2 - 16))
    quotes = tmp / "quotes.cert"         # family 1: 4 MiB of empty strings
    quotes.write_bytes(b'"' * (4 << 20))
    ctrl = {"format": "certify-controller/1", "node": "G1.odd", "class": "odd",
            "payload_sha256": "", "states": ["x"], "inputs": ["u"],
            "grid": {"eta": ["1/10"], "first": [50], "count": [10 ** 7]},
            "input_values": [["0"], ["1"]], "winning": [[0, 10 ** 7 - 1, [0]]]}
    claim = tmp / "claim.json"           # family 3: 260 bytes claiming 10^7 cells
    claim.write_text(json.dumps(ctrl))
    ctrl["grid"]["count"], ctrl["winning"] = [101], "RUNS"
    head, tail = json.dumps(ctrl).split('"RUNS"')
    from certify.check.controller import MAX_JSON_BYTES
    runs = MAX_JSON_BYTES // 10 - 40     # family 3: a controller JSON at its limit, parsed
    big = tmp / "big.json"
    with open(big, "w") as fh:          # in chunks: a big parent would inflate the peaks
        fh.write(head + "[[0,0,[0]]")
        for _ in range(runs // 10_000):
            fh.write(",[1,0,[0]]" * 10_000)
        fh.write("]" + tail)
    text = SCOTS.read_text()
    end = text.rindex("#END")
    blank = tmp / "blank.scs"            # family 3: 256 MiB of SCOTS, mostly blank lines
    with open(blank, "w") as fh:
        fh.write(text[:end])
        for _ in range(256):
            fh.write("\n" * (1 << 20))
        fh.write(text[end:])
    fifo = tmp / "cert.fifo"             # family 3: a FIFO nobody writes
    os.mkfifo(fifo)
    off = tmp / "off.scs"                # family 8: a corner 4e-8 off the grid
    off.write_text(text.replace("#VECTOR:LOWER_LEFT\n#BEGIN:1\n5\n",
                                "#VECTOR:LOWER_LEFT\n#BEGIN:1\n5.00000004\n"))
    return {
        "baseline: check good.cert": ["check", good, "--pub", pub],
        "f1 check, 4 MiB of escaped quotes": ["check", escapes, "--pub", pub],
        "f1 show, 4 MiB of escaped quotes": ["show", escapes],
        "f1 check, 4 MiB of quotes": ["check", quotes, "--pub", pub],
        "f3 controller claiming 10^7 cells": ["check-controller", good, claim, "--pub", pub],
        "f3 controller JSON at its limit (8 MiB)": ["check-controller", good, big, "--pub", pub],
        "f3 SCOTS file of 256 MiB": ["check-controller", good, blank, "--cell", "G1:3",
                                     "--pub", pub],
        "f3 design /dev/zero": ["design", "/dev/zero", "--precision", "4/5"],
        "f3 FIFO as certificate": ["check", fifo, "--pub", pub],
        "f8 SCOTS corner off the grid": ["check-controller", good, off, "--cell", "G1:3",
                                         "--pub", pub],
    }


def main():
    with tempfile.TemporaryDirectory() as tmp:
        runs = {}
        for name, args in inputs(Path(tmp)).items():
            code, seconds, mb = measure(args)
            runs[name] = {"exit": code, "seconds": seconds, "peak_mb": mb,
                          "within_goal": seconds < GOAL_S and mb < GOAL_MB}
    print(json.dumps({"benchmark": "hostile input files at the documented limits",
                      "goal": {"seconds": GOAL_S, "peak_mb": GOAL_MB}, "runs": runs}, indent=1))


if __name__ == "__main__":
    main()

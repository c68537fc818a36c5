"""Benchmark: the building with its gains derived, against written by hand.

For each N the table building is generated twice, with its gains written
(the baseline, measured in the same run) and with ``--derive-gains``;
then, each in a fresh child process (`bench_scale.run`: wall and CPU
time, peak resident memory):

- ``load``: `certify.spec.load_spec` alone (the derivation of the gains
  as formulas in the parameters is the difference);
- ``design``: ``certify design building.toml --precision 1 --key ... -o
  b.cert`` (which checks what it signs);
- ``check``: ``certify check b.cert --pub ...``.

``same_network`` tells whether the two certificates embed the same
network hash (the derived formulas are the hand-written ones, so the
kernel's per-class parametric path proves both alike). Prints JSON.

Run: ``.venv/bin/python benchmarks/bench_derive_parametric.py [--sizes 10000 100000]
[--stages load design check]``
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
GENERATE = ROOT / "examples" / "building" / "generate.py"
_SPEC = importlib.util.spec_from_file_location("bench_scale", ROOT / "benchmarks/bench_scale.py")
bench_scale = importlib.util.module_from_spec(_SPEC)
_SPEC.loader.exec_module(bench_scale)


def _hash(cert):
    import base64
    envelope = json.loads(Path(cert).read_bytes())
    return json.loads(base64.b64decode(envelope["payload"]))["network_sha256"]


def measure(n, work, timeout, stages=("load", "design", "check")):
    """Return {form: {stage: result}} for a building of n rooms."""
    py, out = sys.executable, {}
    keys = work / "keys"
    if not keys.exists():
        bench_scale.run([py, "-m", "certify", "keygen", str(keys)], timeout)
    for form, extra in (("written", []), ("derived", ["--derive-gains"])):
        d = work / f"n{n}-{form}"
        res = out[form] = {}
        res["generate"] = bench_scale.run([py, str(GENERATE), "--rooms", str(n), "--seed", "0",
                                           "--out", str(d), *extra], timeout)
        if "load" in stages:
            load = "import sys; from certify.spec import load_spec; load_spec(sys.argv[1])"
            res["load"] = bench_scale.run([py, "-c", load, str(d / "building.toml")], timeout)
        if "design" in stages:
            res["design"] = bench_scale.run([py, "-m", "certify", "design",
                                             str(d / "building.toml"), "--precision", "1", "--key",
                                             str(keys / "certify.key"), "-o", str(d / "b.cert")],
                                            timeout)
        if "check" in stages:
            res["check"] = bench_scale.run([py, "-m", "certify", "check", str(d / "b.cert"),
                                            "--pub", str(keys / "certify.pub")], timeout)
        for r in res.values():
            r.pop("output", None)
    both = [work / f"n{n}-{f}" / "b.cert" for f in ("written", "derived")]
    out["same_network"] = None if "design" not in stages else \
        all(p.exists() for p in both) and _hash(both[0]) == _hash(both[1])
    return out


def main():
    """Parse the options, measure, print JSON."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[10000, 100000])
    parser.add_argument("--timeout", type=float, default=1800)
    parser.add_argument("--stages", nargs="+", default=["load", "design", "check"],
                        choices=["load", "design", "check"], help="check needs design")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        results = {n: measure(n, Path(tmp), args.timeout, args.stages) for n in args.sizes}
    print(json.dumps({"benchmark": "derive_parametric", "results": results}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())

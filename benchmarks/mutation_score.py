"""Mutation score of the trusted checker, from a mutmut 3 run.

``python benchmarks/mutation_score.py sample --fraction 1/5 --seed 5``
prints a stratified random sample of mutant names (the same share of
every file of certify/check/), to run with ``mutmut run $(...)`` when
the whole set is too slow for the machine. ``python
benchmarks/mutation_score.py score [--names FILE]`` reads mutmut's
result files under ``mutants/`` and prints, as JSON, killed, survived,
timed-out and untested mutants per file and the score, the share of
the mutants run that the tests detect: (killed + timeout) / (killed +
timeout + survived + no tests), over all mutants or over the names
listed in FILE. Run both from the repository root after
``mutmut run`` (configuration in pyproject.toml).
"""

from __future__ import annotations

import argparse
import json
import random
import sys
from collections import Counter, defaultdict
from fractions import Fraction
from pathlib import Path

__all__ = ["results", "sample", "score"]

def results(root=Path("mutants")):
    """Return {mutant name: status} from mutmut's ``.meta`` files."""
    from mutmut.stats import status_by_exit_code   # the meaning of each exit code
    out = {}
    for meta in sorted((root / "certify" / "check").glob("*.py.meta")):
        data = json.loads(meta.read_text())
        for name, code in data["exit_code_by_key"].items():
            out[name] = status_by_exit_code[code]
    return out


def _file_of(name):
    return name.split(".x")[0].split(".xǁ")[0]


def sample(names, fraction, seed):
    """Return a stratified random sample: `fraction` of every file."""
    rng = random.Random(seed)
    by_file = defaultdict(list)
    for n in sorted(names):
        by_file[_file_of(n)].append(n)
    picked = []
    for f in sorted(by_file):
        k = max(1, round(len(by_file[f]) * fraction))
        picked += rng.sample(by_file[f], k)
    return sorted(picked)


def score(statuses):
    """Return per-file counts and the overall score as a JSON-ready dict."""
    per = defaultdict(Counter)
    for name, status in statuses.items():
        per[_file_of(name)][status] += 1
    total = sum(per.values(), Counter())

    def summary(c):
        detected = c["killed"] + c["timeout"]
        tried = detected + c["survived"] + c["no tests"]
        s = {k: c[k] for k in ("killed", "survived", "timeout", "no tests", "not checked")}
        s["score"] = round(detected / tried, 4) if tried else None
        return s
    return {"files": {f: summary(c) for f, c in sorted(per.items())},
            "total": summary(total), "mutants": len(statuses)}


def main(argv=None):
    """Run the ``sample`` or ``score`` command."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    sp = sub.add_parser("sample")
    sp.add_argument("--fraction", type=Fraction, default=Fraction(1, 5))
    sp.add_argument("--seed", type=int, default=5)
    sc = sub.add_parser("score")
    sc.add_argument("--names", type=Path, help="score only the mutants listed here")
    args = ap.parse_args(argv)
    statuses = results()
    if not statuses:
        print("no mutmut results under mutants/: run `mutmut run` first", file=sys.stderr)
        return 2
    if args.cmd == "sample":
        print("\n".join(sample(statuses, args.fraction, args.seed)))
        return 0
    if args.names:
        wanted = set(args.names.read_text().split())
        statuses = {n: s for n, s in statuses.items() if n in wanted}
    print(json.dumps(score(statuses), indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""Mutation score of the trusted checker, from a mutmut 3 run.

``python benchmarks/mutation_score.py generate`` writes every mutant
under ``mutants/`` (mutmut's own generation step) and runs no test, so
that a sample can be drawn before the first ``mutmut run``.
``python benchmarks/mutation_score.py sample --fraction 1/20 --seed 5``
prints a stratified random sample of mutant names (the same share of
every file of certify/check/), to run with ``mutmut run $(...)`` when
the whole set is too slow for the machine; it reports its seed and
sample size on stderr. ``python benchmarks/mutation_score.py score
--fraction 1/20 --seed 5`` reads mutmut's result files under
``mutants/``, draws the same sample again, and prints as JSON the seed,
the fraction, the sample size, killed, survived, timed-out and
untested mutants per file, the survivors by name, and the score: the
share of the mutants run that the tests detect, (killed + timeout) /
(killed + timeout + survived + no tests). Without ``--fraction`` it
scores every mutant, or those listed in ``--names FILE``. Run both from
the repository root after ``mutmut run`` (configuration in
pyproject.toml).
"""

from __future__ import annotations

import argparse
import json
import random
import sys
from collections import Counter, defaultdict
from fractions import Fraction
from pathlib import Path

__all__ = ["generate", "results", "sample", "score"]


def generate():
    """Write mutmut's mutants under ``mutants/`` without running a test.

    The steps ``mutmut run`` takes before its stats run (mutmut 3's own
    functions); the run that follows finds the mutants there.
    """
    from mutmut import __main__ as mm
    mm.set_mutant_under_test("mutant_generation")
    mm.config()
    mm.makedirs(mm.get_mutants_dir(), exist_ok=True)
    mm.copy_src_dir()
    mm.copy_also_copy_files()
    mm.setup_source_paths()
    mm.store_lines_covered_by_tests()
    return mm.create_mutants(2)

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
    sub.add_parser("generate")
    sp = sub.add_parser("sample")
    sp.add_argument("--fraction", type=Fraction, default=Fraction(1, 5))
    sp.add_argument("--seed", type=int, default=5)
    sc = sub.add_parser("score")
    sc.add_argument("--names", type=Path, help="score only the mutants listed here")
    sc.add_argument("--fraction", type=Fraction, help="score only this stratified sample")
    sc.add_argument("--seed", type=int, default=5)
    args = ap.parse_args(argv)
    if args.cmd == "generate":
        stats = generate()
        print(f"mutants written for {stats.mutated} files", file=sys.stderr)
        return 0
    statuses = results()
    if not statuses:
        print("no mutmut results under mutants/: run `mutmut run` first", file=sys.stderr)
        return 2
    if args.cmd == "sample":
        picked = sample(statuses, args.fraction, args.seed)
        print(f"seed {args.seed}, fraction {args.fraction}: {len(picked)} of "
              f"{len(statuses)} mutants", file=sys.stderr)
        print("\n".join(picked))
        return 0
    drawn = {}
    if args.fraction is not None:
        picked = sample(statuses, args.fraction, args.seed)
        drawn = {"seed": args.seed, "fraction": str(args.fraction), "sample": len(picked),
                 "of": len(statuses)}
        statuses = {n: statuses[n] for n in picked}
    elif args.names:
        wanted = set(args.names.read_text().split())
        statuses = {n: s for n, s in statuses.items() if n in wanted}
    out = {**drawn, **score(statuses),
           "survivors": sorted(n for n, s in statuses.items() if s in ("survived", "no tests"))}
    print(json.dumps(out, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())

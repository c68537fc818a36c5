"""``python -m certify.check CERT --pub PUB [--data DIR]``: the kernel's verdict.

The command a sceptic runs: the trusted checker alone, no search code.
It prints VALID, or INVALID with each failing obligation's id and paper
equation (``certify check`` explains them in words). Exit 0 valid, 1 not
valid (an unverified obligation is not valid), 2 unreadable input.
"""

from __future__ import annotations

import sys

from .errors import CertifyError
from .verify import check_files

USAGE = "usage: python -m certify.check CERT --pub PUB [--data DIR]"


def main(argv=None):
    """Check one certificate; print the verdict and return the exit code."""
    argv = sys.argv[1:] if argv is None else list(argv)
    if len(argv) not in (3, 5) or argv[1] != "--pub" or argv[3:4] not in ([], ["--data"]):
        print(USAGE, file=sys.stderr)
        return 2
    try:
        verdict = check_files(argv[0], argv[2], argv[4] if len(argv) == 5 else None)
    except CertifyError as err:
        print(f"UNREADABLE: {err.render()}", file=sys.stderr)
        return 2
    if verdict.valid:
        print(f"VALID: {sum(verdict.counts.values())} obligations hold")   # listed or not
        return 0
    print("INVALID", *(f"  {problem}" for problem in verdict.problems), sep="\n")
    for ob in verdict.obligations:
        if ob.holds is not True:
            print(f"  {ob.id} {ob.equation} {'fails' if ob.holds is False else 'unverified'}")
    return 1


if __name__ == "__main__":
    sys.exit(main())

"""Run every derivation: ``python -m proofs``; exit 0 iff all hold."""

from __future__ import annotations

import sys

from . import RESULTS, run


def main():
    """Print one line per result and return the exit code."""
    verdicts = run(RESULTS)
    width = max(len(v.name) for v in verdicts)
    for v in verdicts:
        print(f"{v.name:<{width}}  {'holds' if v.holds else 'FAILS'}  ({v.detail})")
    failed = sum(not v.holds for v in verdicts)
    print(f"{len(verdicts) - failed} of {len(verdicts)} results hold.")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())

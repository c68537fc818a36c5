"""Progress bars that stay quiet when no one is watching."""

from __future__ import annotations

import sys

__all__ = ["bar", "shown"]


def shown(quiet=False):
    """Return whether a bar should be drawn: not quiet, stdout a terminal."""
    return not quiet and sys.stdout.isatty()


def bar(iterable=None, *, total=None, desc="", unit="it", quiet=False):
    """Return a tqdm bar on stderr, disabled under --json or a pipe.

    Parameters
    ----------
    iterable : iterable, optional
    total : int, optional
    desc, unit : str
    quiet : bool
        True under ``--json``.
    """
    from tqdm import tqdm

    return tqdm(iterable, total=total, desc=desc, unit=unit, leave=False, file=sys.stderr,
                disable=not shown(quiet))

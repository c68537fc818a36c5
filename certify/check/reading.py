"""Shared readers for untrusted JSON: tables, keys and integers.

Every kernel loader (network, parameters, controllers, optimality)
checks shapes through these, so one refusal reads alike everywhere.
"""

from __future__ import annotations

import re

from .errors import SpecError

__all__ = ["table", "exact_keys", "integer", "listing", "known", "NAME"]

NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_]{0,63}")   # a class, sub-network, node or variable


def table(value, key, error=SpecError, cls=None):
    """Return `value` if it is a JSON object, else raise `error`."""
    if not isinstance(value, dict):
        raise error("expected a table", key=key, cls=cls, value=repr(value))
    return value


def listing(value, key, most, what="entries", error=SpecError, cls=None):
    """Return `value` if it is a list of at most `most` entries."""
    if not isinstance(value, list) or len(value) > most:
        raise error(f"expected a list of at most {most} {what}", key=key, cls=cls,
                    value=repr(value))
    return value


def exact_keys(value, key, required, optional=(), *, what=None, error=SpecError,
               cls=None, fix=None, equation=None, noun="key"):
    """Return a table whose keys are `required` and some of `optional`.

    Raises `error`: with `what`, that sentence and the keys found;
    otherwise naming the first unknown key (with `fix`; `noun` says what
    a key is, its name cut to 40 characters), else the first missing one.
    """
    value = table(value, key, error, cls)
    extra, missing = sorted(set(value) - {*required, *optional}), sorted(set(required) - set(value))
    if what and (extra or missing):
        raise error(what, key=key, cls=cls, value=sorted(value)[:12], fix=fix, equation=equation)
    if extra or missing:
        raise error(f"unknown {noun} {str(extra[0])[:40]!r}" if extra else
                    f"missing {noun} {missing[0]!r}",
                    key=key, cls=cls, fix=fix if extra else None, equation=equation)
    return value


def known(value, names, key, what, error=SpecError, cls=None):
    """Return `value` if it is one of `names` (a str), else raise naming some of them."""
    if not isinstance(value, str) or value not in names:
        raise error(f"unknown {what} {repr(value)[:40]}", key=key, cls=cls,
                    fix=f"use one of {sorted(names)[:8]}")
    return value


def integer(value, key, lo, hi, error=SpecError):
    """Return `value` if it is an integer (not a bool) in [lo, hi]."""
    if isinstance(value, bool) or not isinstance(value, int) or not lo <= value <= hi:
        raise error(f"expected an integer in [{lo}, {hi}]", key=key, value=repr(value))
    return value

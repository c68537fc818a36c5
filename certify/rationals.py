"""Exact rationals written for files: integers and ``"p/q"`` strings.

Search side: every number certify writes into a payload, a spec or a
controller file goes through `write_rational`, which the kernel's
reader (`certify.check.rational.read_rational`) reads back exactly.
"""

from __future__ import annotations

from fractions import Fraction

from .check.errors import FormatError
from .check.rational import MAX_DIGITS

__all__ = ["write_rational"]


def write_rational(value):
    """Write a rational as an integer or ``"p/q"`` string.

    Raises
    ------
    FormatError
        For more than `MAX_DIGITS` digits: the reader would refuse it,
        and str() fails past 4300 digits.
    """
    value = Fraction(value)
    if max(abs(value.numerator), value.denominator) >= 10 ** MAX_DIGITS:
        raise FormatError(f"number with more than {MAX_DIGITS} digits",
                          fix="use a smaller numerator and denominator")
    return str(value.numerator) if value.denominator == 1 else f"{value.numerator}/{value.denominator}"

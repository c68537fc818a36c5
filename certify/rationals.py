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

_TOO_BIG = 10 ** MAX_DIGITS   # the least number with one digit too many


def write_rational(value):
    """Write a rational as an integer or ``"p/q"`` string.

    Raises
    ------
    FormatError
        For more than `MAX_DIGITS` digits: the reader would refuse it,
        and str() fails past 4300 digits.
    """
    if type(value) is not Fraction:
        value = Fraction(value)
    num, den = value.numerator, value.denominator
    if num >= _TOO_BIG or -num >= _TOO_BIG or den >= _TOO_BIG:
        raise FormatError(f"number with more than {MAX_DIGITS} digits",
                          fix="use a smaller numerator and denominator")
    return str(num) if den == 1 else f"{num}/{den}"

"""Exact rationals as they travel in files: ``"p/q"`` strings.

Certificates carry every number as an integer or ``"p/q"`` string. Specs
may also write decimals, which are read exactly (``"0.1"`` is 1/10).
"""

from __future__ import annotations

import re
from fractions import Fraction

from .errors import FormatError
from .limits import LIMITS

__all__ = ["read_rational", "write_rational", "MAX_DIGITS"]

MAX_DIGITS = LIMITS["digits"]   # digits in a numerator or denominator
_TOO_BIG = 10 ** (MAX_DIGITS + 1)
# ASCII digits only: \d and int() also take every other script's digits.
_RATIONAL = re.compile(r"-?[0-9]+(?:/[0-9]+)?")
_DECIMAL = re.compile(r"-?(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][-+]?[0-9]{1,3})?")


def read_rational(value, *, key=None, decimals=False, error=FormatError):
    """Read an exact rational from a file value.

    Parameters
    ----------
    value : str or int
        ``"p/q"`` or an integer; with `decimals`, also ``"0.1"``.
    key : str, optional
        Where the value sits, for the error message.
    decimals : bool
        Accept decimal notation (specs), not only ``p/q`` (certificates).
    error : type
        The `CertifyError` subclass to raise.

    Returns
    -------
    Fraction
    """
    if isinstance(value, bool) or not isinstance(value, (str, int)):
        raise error("expected an exact number as a \"p/q\" string", key=key,
                    value=repr(value)[:40],
                    fix='write rationals as strings such as "4/5"')
    # No strip: a number with spaces is refused. str() of a huge int is slow
    # and refused past 4300 digits: test its size first.
    text = str(value if not isinstance(value, int) or abs(value) < _TOO_BIG else _TOO_BIG)
    if len(text) > 2 * MAX_DIGITS + 2:
        raise error(f"number with more than {MAX_DIGITS} digits", key=key,
                    value=text[:24] + "...", fix="use a smaller numerator and denominator")
    if _RATIONAL.fullmatch(text):
        num, _, den = text.partition("/")
        if max(len(num), len(den)) > MAX_DIGITS + 1:
            raise error(f"number with more than {MAX_DIGITS} digits", key=key,
                        value=text[:24] + "...", fix="use a smaller numerator and denominator")
        if den and int(den) == 0:
            raise error("zero denominator", key=key, value=text)
        return Fraction(int(num), int(den) if den else 1)
    if decimals and _DECIMAL.fullmatch(text):   # 1e999 is short text but 1000 digits
        value = Fraction(text)
        if max(abs(value.numerator), value.denominator) < _TOO_BIG // 10:
            return value
        raise error(f"number with more than {MAX_DIGITS} digits", key=key,
                    value=text[:24] + "...", fix="use a smaller numerator and denominator")
    raise error("not an exact number", key=key, value=text[:40],
                fix='write "p/q" or an integer' + (' or a decimal' if decimals else ''))


def write_rational(value):
    """Write a rational as an integer or ``"p/q"`` string.

    Raises FormatError for more than `MAX_DIGITS` digits: the reader
    would refuse it, and str() fails past 4300.
    """
    value = Fraction(value)
    if max(abs(value.numerator), value.denominator) >= _TOO_BIG // 10:
        raise FormatError(f"number with more than {MAX_DIGITS} digits",
                          fix="use a smaller numerator and denominator")
    return str(value.numerator) if value.denominator == 1 else f"{value.numerator}/{value.denominator}"

"""Exact rationals as they travel in files: ``"p/q"`` strings.

Certificates carry every number as an integer or ``"p/q"`` string. Specs
may also write decimals, which are read exactly (``"0.1"`` is 1/10).
"""

from __future__ import annotations

import re
from fractions import Fraction

from .errors import FormatError, SpecError
from .limits import LIMITS

__all__ = ["read_rational", "read_decimal", "MAX_DIGITS"]

MAX_DIGITS = LIMITS["digits"]   # digits in a numerator or denominator
_TOO_BIG = 10 ** MAX_DIGITS      # the least number with one digit too many
# ASCII digits only: \d and int() also take every other script's digits.
_RATIONAL = re.compile(r"-?([0-9]+)(?:/([0-9]+))?")
_DECIMAL = re.compile(r"-?(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][-+]?[0-9]{1,3})?")


def _too_big(error, key, value):
    return error(f"number with more than {MAX_DIGITS} digits", key=key, value=value,
                 fix="use a smaller numerator and denominator")


def read_rational(value, *, key=None, decimals=False, error=FormatError):
    """Read an exact rational from a file value.

    Parameters
    ----------
    value : str or int
        ``"p/q"`` or an integer; with `decimals`, also ``"0.1"``. A
        numerator or denominator may have at most `MAX_DIGITS` digits,
        as `certify.rationals.write_rational` writes.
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
                    value=repr(value), fix='write rationals as strings such as "4/5"')
    if isinstance(value, int):   # str() of a huge int is slow, and refused past 4300 digits
        if abs(value) >= _TOO_BIG:
            raise _too_big(error, key, None)
        return Fraction(value)
    if len(value) > 2 * MAX_DIGITS + 2:
        raise _too_big(error, key, value)
    if m := _RATIONAL.fullmatch(value):   # no strip: a number with spaces is refused
        if max(len(m[1]), len(m[2] or "")) > MAX_DIGITS:
            raise _too_big(error, key, value)
        if m[2] is not None and int(m[2]) == 0:
            raise error("zero denominator", key=key, value=value)
        return Fraction(int(m[1]) * (-1 if value[0] == "-" else 1), int(m[2] or 1))
    if decimals and _DECIMAL.fullmatch(value):   # 1e999 is short text but 1000 digits
        out = Fraction(value)
        if max(abs(out.numerator), out.denominator) < _TOO_BIG:
            return out
        raise _too_big(error, key, value)
    raise error("not an exact number", key=key, value=value,
                fix='write "p/q" or an integer' + (' or a decimal' if decimals else ''))


def read_decimal(value, key):
    """Read a spec's exact number: ``p/q``, an integer or a decimal."""
    return read_rational(value, key=key, decimals=True, error=SpecError)

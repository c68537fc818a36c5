"""Exact rationals: reading "p/q" and decimals, bounds, writing."""

from fractions import Fraction as F

import pytest
from hypothesis import given, strategies as st

from certify.check.errors import FormatError, SpecError
from certify.check.rational import MAX_DIGITS, read_rational
from certify.rationals import write_rational
from tests.helpers import refused


# ------------------------------------------------------ family 7: ASCII digits only

@pytest.mark.parametrize("text", ["\u09ea/5", "4/\u0665", "\uff14/5", " 4/5", "4/5 ", "4 /5",
                                  "\u0664", "4/5\n"])
def test_a_number_is_ascii_digits_without_spaces(text):
    """Before: precision "৪/5" (Bengali four) checked as 4/5; " 4/5" was stripped."""
    for decimals in (False, True):
        with pytest.raises(FormatError) as info:
            read_rational(text, decimals=decimals)
        assert (info.value.key, info.value.value) == (None, text)


# --------------------------------------------------------------- rationals

@pytest.mark.parametrize("value, want", [
    ("4/5", F(4, 5)), ("9/13", F(9, 13)), ("-2/6", F(-1, 3)), (7, F(7)), (-3, F(-3)),
    ("0/5", F(0)), ("12", F(12)), ("-0", F(0)), ("8/75", F(8, 75)),
])
def test_read_rational_reads_exactly(value, want):
    got = read_rational(value)
    assert got == want and type(got) is F


@pytest.mark.parametrize("value", [True, False, 0.5, None, [1], b"1"])
def test_read_rational_refuses_non_numbers(value):
    err = refused(read_rational, value, key="eta", error=FormatError)
    assert err.message == 'expected an exact number as a "p/q" string'
    assert err.key == "eta" and err.value == repr(value)[:40]
    assert err.fix == 'write rationals as strings such as "4/5"'


def test_read_rational_cuts_a_long_repr_at_forty():
    # The error keeps the whole value; its message shows the first 40 characters.
    err = refused(read_rational, list(range(100)), error=FormatError)
    assert err.value == repr(list(range(100)))
    assert f"(value: {repr(list(range(100)))[:40]})" in str(err)


def test_read_rational_uses_the_error_class_given():
    err = refused(lambda: read_rational("x", key="k", error=SpecError), error=SpecError)
    assert type(err) is SpecError and err.key == "k"


def test_the_text_bound_is_inclusive():
    ok = "-" + "1" * MAX_DIGITS + "/" + "1" * MAX_DIGITS             # 802 characters
    assert len(ok) == 2 * MAX_DIGITS + 2
    assert read_rational(ok) == -F(int("1" * MAX_DIGITS), int("1" * MAX_DIGITS))
    long = "1" * (MAX_DIGITS + 1) + "/" + "1" * (MAX_DIGITS + 1)   # 803: only the length check
    err = refused(read_rational, long, key="k", error=FormatError)
    assert err.message == "number with more than 400 digits"
    assert err.value == long and str(err).endswith(f"(value: {long[:40]}). Fix: use a "
                                                   "smaller numerator and denominator")
    assert err.fix == "use a smaller numerator and denominator" and err.key == "k"
    decimal = "0." + "5" * MAX_DIGITS                                # its value has 400 digits
    assert read_rational(decimal, decimals=True) == F(decimal)
    err = refused(read_rational, decimal + "5", decimals=True, error=FormatError)
    assert err.message == "number with more than 400 digits"
    # Short text, long value: 1e999 has 1000 digits, as the issue's --precision did.
    assert refused(read_rational, "1e999", decimals=True, error=FormatError).message == \
        "number with more than 400 digits"


def test_the_reader_and_the_writer_agree_at_exactly_400_digits():
    # The reader once took 401 digits while its message said "more than 400".
    assert read_rational("-" + "9" * MAX_DIGITS) == -F(10 ** MAX_DIGITS - 1)
    assert read_rational("1/" + "9" * MAX_DIGITS) == F(1, 10 ** MAX_DIGITS - 1)
    assert read_rational(10 ** MAX_DIGITS - 1) == 10 ** MAX_DIGITS - 1
    assert write_rational(F(1, 10 ** MAX_DIGITS - 1)) == "1/" + "9" * MAX_DIGITS
    for text in ["9" * (MAX_DIGITS + 1), "1/" + "9" * (MAX_DIGITS + 1), "-1" + "0" * MAX_DIGITS]:
        err = refused(read_rational, text, key="k", error=FormatError)
        assert err.message == "number with more than 400 digits"
        assert err.value == text and err.key == "k"
        assert err.fix == "use a smaller numerator and denominator"
    assert refused(read_rational, 10 ** MAX_DIGITS, error=FormatError).message == \
        "number with more than 400 digits"
    assert refused(write_rational, F(10 ** MAX_DIGITS), error=FormatError).message == \
        "number with more than 400 digits"


@pytest.mark.parametrize("text", ["1/0", "-3/000"])
def test_a_zero_denominator_is_refused(text):
    err = refused(read_rational, text, key="k", error=FormatError)
    assert str(err) == f"key 'k': zero denominator (value: {text})"


@pytest.mark.parametrize("text, want", [
    ("0.1", F(1, 10)), ("-.5", F(-1, 2)), ("1e3", F(1000)), ("1.5E-2", F(3, 200)), ("2.", F(2)),
])
def test_decimals_are_read_only_where_allowed(text, want):
    assert read_rational(text, decimals=True) == want
    err = refused(read_rational, text, key="k", error=FormatError)
    assert err.message == "not an exact number" and err.value == text
    assert err.fix == 'write "p/q" or an integer'


def test_not_a_number_names_value_and_fix():
    err = refused(read_rational, "x" * 50, decimals=True, key="k", error=FormatError)
    assert err.message == "not an exact number" and err.value == "x" * 50
    assert f"(value: {'x' * 40}). Fix" in str(err)
    assert err.fix == 'write "p/q" or an integer or a decimal'
    assert refused(read_rational, "1/2/3", error=FormatError).message == "not an exact number"


@pytest.mark.parametrize("value, text", [
    (F(4, 5), "4/5"), (F(-2, 6), "-1/3"), (3, "3"), (F(0), "0"), (F(-7), "-7"), ("9/13", "9/13"),
])
def test_write_rational(value, text):
    assert write_rational(value) == text


@given(st.fractions(max_denominator=10 ** 6))
def test_rationals_round_trip(value):
    assert read_rational(write_rational(value)) == value

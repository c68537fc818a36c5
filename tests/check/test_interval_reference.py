"""The kernel's sin and cos enclosures against a reference of many more terms.

The kernel sums each Taylor series until a term falls below 2^-66 and adds
that term, a bound on the rest of the series, to the error before rounding
outward to multiples of 2^-64. The bound is a quarter of the rounding step,
so leaving it out (or subtracting it) is not hidden by the rounding: at
about one grid point in twenty the true value then falls outside.
"""

from fractions import Fraction

import pytest
from hypothesis import example, given
from hypothesis import strategies as st

from certify.check import interval

GRID = 1 << 64   # the kernel rounds enclosures outward to multiples of 2^-64


def _reference(x, odd, terms=80):
    """Return (value, bound on the error) of sin (odd) or cos at x, |x| < 1."""
    total, term = Fraction(0), (x if odd else Fraction(1))
    for n in range(terms):
        total += term
        term = -term * x * x / ((2 * n + 1 + odd) * (2 * n + 2 + odd))
    return total, abs(term)   # an alternating series: the rest is below its next term


def _encloses(f, x):
    lo, hi = interval.enclose(("call", f, (("var", "x"),)), {"x": (x, x)})
    value, err = _reference(x, f == "sin")
    return lo <= value - err and value + err <= hi


@given(f=st.sampled_from(["sin", "cos"]), n=st.integers(-3 * GRID // 4, 3 * GRID // 4))
@example(f="cos", n=7 * GRID // 64)   # the cosine's tail subtracted (mutant _sincos_pt 58)
@example(f="sin", n=3 * GRID // 32)   # misses cos(7/64) and sin(3/32) by the rounding step
@example(f="cos", n=6834936842587758009)
def test_sin_and_cos_at_grid_points_enclose_the_reference_value(f, n):
    # A grid point of [-3/4, 3/4] is its own reduced argument, so the enclosure's width
    # is the Taylor tails alone: the case where a tail's sign decides the rounding.
    assert _encloses(f, Fraction(n, GRID))


def test_the_pinned_points_are_tight_not_merely_enclosed():
    # The enclosure at 7/64 is one or two grid steps wide: the reference bound above
    # tests the tail, not a wide interval that would contain anything.
    for f, x in (("cos", Fraction(7, 64)), ("sin", Fraction(3, 32))):
        lo, hi = interval.enclose(("call", f, (("var", "x"),)), {"x": (x, x)})
        assert 0 < (hi - lo) * GRID <= 2
        assert _encloses(f, x)


def test_tanh_at_and_beyond_40_is_one_to_the_rounding_step():
    # The code takes tanh beyond ±40 as ±1 (within 2^-100 of it); at exactly 40 its
    # series bound, 1 - 2/(e^80 + 1), rounds outward to 1 as well, and the lower
    # bound is one rounding step below. At -40 the upper bound of exp(-80) is one
    # step, 2^-64, so the bound above -1 is 1 - 2/(1 + 2^-64) rounded up: two steps.
    step = Fraction(1, GRID)

    def tanh(a, b):
        return interval.enclose(("call", "tanh", (("var", "x"),)), {"x": (Fraction(a), Fraction(b))})
    assert tanh(40, 40) == tanh(40, 41) == (1 - step, 1)
    assert tanh(39, 40)[1] == tanh(39, 41)[1] == 1
    for a, b in ((-40, -40), (-41, -40)):
        lo, hi = tanh(a, b)
        assert lo == -1 and 0 < hi + 1 <= 2 * step


def _ln2(terms=80):
    """Return ln 2 = 2 atanh(1/3) and a bound on the error of the partial sum."""
    total = sum(Fraction(2, (2 * n + 1) * 3 ** (2 * n + 1)) for n in range(terms))
    return total, Fraction(1, 9 ** terms)


@pytest.mark.parametrize("k", [-1, -10, -64, 1, 10, 64, 1000])
def test_log_of_a_power_of_two_encloses_k_ln2(k):
    # log(2^k) = k ln 2 comes from k copies of the kernel's ln 2 enclosure alone;
    # for k < 0 its two bounds swap, and each is needed: the width of ln 2 (about
    # a tenth of the 2^-64 rounding step) times |k| outgrows the step from |k| = 10.
    # (Below 2^-64, enclose rounds the argument outward to 0 first, so the point
    # enclosure _log_pt is tested there directly.)
    ln2, err = _ln2()
    lo, hi = interval.enclose(("call", "log", (("var", "x"),)), {"x": (Fraction(2) ** k,) * 2})
    assert lo <= k * ln2 - abs(k) * err and k * ln2 + abs(k) * err <= hi
    assert hi - lo <= Fraction(abs(k) // 8 + 4, GRID)
    for j in (-100, -1000):
        lo, hi = interval._log_pt(Fraction(2) ** j)
        assert lo <= j * ln2 - abs(j) * err and j * ln2 + abs(j) * err <= hi

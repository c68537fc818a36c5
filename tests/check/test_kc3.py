"""Kernel cuts of kc3 (issue 11): each merged or moved piece still decides as before."""

import io
from fractions import Fraction as F

import pytest
from hypothesis import example, given, strategies as st

from certify.check import quadratic, scots
from certify.check.errors import FormatError
from tests.check.test_quadratic import coef, make_class

_frac = st.fractions(min_value=-3, max_value=3, max_denominator=8)


def test_every_name_expr_exports_exists():
    # __all__ listed "interval", which expr does not define: `import *` raised.
    namespace = {}
    exec("from certify.check.expr import *", namespace)
    from certify.check import expr
    assert all(hasattr(expr, name) for name in expr.__all__)
    assert "parse" in namespace and "interval" not in namespace


@given(a=_frac, b=_frac, p=_frac, q=_frac, g=_frac, k=_frac)
@example(a=F(1, 2), b=F(1), p=F(0), q=F(2), g=F(1), k=F(1, 2))
def test_quadratic_gains_come_in_their_fixed_order(a, b, p, q, g, k):
    cls = make_class({"x": f"{a}*x + {b}*z", "z": "z/2 + u"}, inputs=("u",))
    P = ((q, p), (p, q))
    obs = quadratic.prove(cls, P, coef(psi_lower=g, psi_upper=g, gamma_hat=g, kappa=k))
    # the reference: the order the old code sorted the obligations into
    assert [o.id.rsplit(".", 1)[1] for o in obs] == list(quadratic._GAINS)
    assert obs == sorted(obs, key=lambda o: quadratic._GAINS.index(o.id.rsplit(".", 1)[1]))


def test_a_scots_file_that_ends_early_names_what_was_expected():
    lines = scots.Lines(io.BytesIO(b"a\n\n"))
    assert lines.read("x") == (1, "a")
    with pytest.raises(FormatError) as info:
        lines.read("#END")
    assert info.value.message == "unexpected end of file, expected #END"
    assert scots.Lines(io.BytesIO(b"")).read() is None


def test_a_negative_definite_p_is_refused_not_a_traceback():
    # root_up(m) of a negative vertex maximum raised ValueError out of the kernel.
    cls = make_class({"x": "x/2 + z", "z": "z/2"})
    obs = {o.id.rsplit(".", 1)[1]: o for o in quadratic.prove(cls, ((F(-1), F(0)), (F(0), F(-2))),
                                                             coef())}
    assert obs["psi_lower"].holds is False
    assert obs["psi_upper"].values["psi_upper needs"] == 0 and obs["psi_upper"].holds is True


def _floor_log_before(q, base):
    """scots._floor_log before kc3: correct the length estimate both ways, stepwise."""
    e = q.numerator.bit_length() - q.denominator.bit_length() if base == 2 else \
        len(str(q.numerator)) - len(str(q.denominator))
    while F(base) ** e > q:
        e -= 1
    while F(base) ** (e + 1) <= q:
        e += 1
    return e


_positive = st.builds(F, st.integers(1, 10 ** 40), st.integers(1, 10 ** 40)) | st.builds(
    lambda n, k: F(n) * F(2) ** k, st.integers(1, 2 ** 60), st.integers(-1100, 1100))


@given(q=_positive, base=st.sampled_from((2, 10)))
@example(q=F(1), base=2)
@example(q=F(1), base=10)
@example(q=F(999, 1000), base=10)
@example(q=F(10 ** 9), base=10)
@example(q=F(2 ** 53 - 1, 2 ** 1074), base=2)
@example(q=F(1, 3), base=2)
def test_floor_log_reads_the_estimate_once_as_the_stepwise_version_did(q, base):
    e = scots._floor_log(q, base)
    assert e == _floor_log_before(q, base)
    assert F(base) ** e <= q < F(base) ** (e + 1)



@given(st.floats(allow_nan=False, allow_infinity=False) | st.builds(
    lambda k, sign: sign * 2.0 ** k, st.integers(-1074, 1023), st.sampled_from((1, -1))))
@example(2.0 ** -24)   # 5.9604644775390625e-08: repr ...063; the nearest 16 digits ...062 fail
@example(0.1)
def test_the_shortest_decimal_is_reprs_also_at_a_power_of_two(x):
    # Before: round() to the nearest candidate only, so for 2^-24 no 16-digit
    # decimal was found and the double itself (17 digits) came back.
    assert scots.shortest_decimal(format(x, ".17g")) == F(repr(x))
    assert scots.shortest_decimal(repr(x)) == F(repr(x))

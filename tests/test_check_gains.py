"""Exact gain analysis: K∞, linearity, slope bounds, the cost guard."""

from fractions import Fraction as F

import pytest
from hypothesis import example, given, strategies as st

from certify.check.errors import SpecError
from certify.check import expr, gains


def tree(text):
    return expr.parse(text)


def nested_pow(base, depth):
    """Build (((base)^16)^16)... by hand: the parser itself refuses it."""
    for _ in range(depth):
        base = ("pow", base, 16)
    return base


R_4096 = nested_pow(("var", "r"), 3)


@pytest.mark.parametrize("text", ["r", "17/30*r", "r^2 + r", "max(r, 2*r)", "min(r, r^3)",
                                  "abs(r)", "2*(r + r^2)", "r/3", "(r + 1)^2 - 1",
                                  "max(r, r^2)*3 + min(r, 1/2*r)", "(max(r, r^3))^2"])
def test_kinf_accepts_provable_gains(text):
    d = gains.kinf(tree(text))
    assert d.holds, d.reason


@pytest.mark.parametrize("text,reason", [
    ("r + 1", "its value at 0 is 1"),
    ("r - r^2", "leading coefficient is negative"),
    ("1/r", "division by zero"),
    ("-r", "leading coefficient is negative"),
    ("0*r", "the zero gain is not K_inf"),
    ("r^3 - r^2 + r", "cannot decide"),
    ("max(r, 1) - 1", "cannot decide"),
    (R_4096, "degree bound 4096 exceeds 64"),
])
def test_kinf_refuses_with_the_reason(text, reason):
    d = gains.kinf(tree(text) if isinstance(text, str) else text)
    assert not d.holds
    assert reason in d.reason


def test_zero_gain_only_where_allowed():
    assert gains.kinf(tree("0"), zero_ok=True).holds
    assert not gains.kinf(tree("0")).holds


@pytest.mark.parametrize("text,coeff", [("17/30*r", F(17, 30)), ("max(r/2, r/3)", F(1, 2)),
                                        ("abs(-2*r)", F(2)), ("min(r, 2*r) + r", F(2)),
                                        ("r*3/4 - r/4", F(1, 2)), ("0", F(0)),
                                        ("(2 + 1)^2*r", F(9))])
def test_linear_coefficient(text, coeff):
    assert gains.linear(tree(text)) == coeff


@pytest.mark.parametrize("text", ["r + 1", "r^2", "max(r, 1)", "abs(r - 1)", "1/r", "r*r"])
def test_not_linear(text):
    assert gains.linear(tree(text)) is None


@pytest.mark.parametrize("text,low,up", [("r + r^2", F(1), None), ("r - r^2", None, F(1)),
                                         ("max(r, r^2)", F(1), None), ("min(r/2, r^2)", F(0), F(1, 2)),
                                         ("abs(r - 3*r)", F(2), F(2)), ("2*r + 1", F(2), None),
                                         ("-(r + r^2)", None, F(-1)), ("(r + r^2)/2", F(1, 2), None)])
def test_slopes_known(text, low, up):
    assert gains.slopes(tree(text)) == (low, up)


def test_value_exact_and_guarded():
    assert gains.value(tree("17/30*r"), F(4, 5)) == (F(34, 75), "")
    v, why = gains.value(tree("1/(r - 1/2)"), F(1, 2))
    assert v is None and "division by zero" in why
    v, why = gains.value(R_4096, F(2))
    assert v is None and "exceeds" in why


def test_affine_refuses_a_costly_expansion_without_expanding():
    # (x+y+...)^16 would expand to millions of monomials; the guard refuses first.
    names = [f"x{k}" for k in range(20)]
    with pytest.raises(SpecError, match="monomial products"):
        tree("(" + " + ".join(names) + ")^16")
    big = ("pow", ("add", ("var", "x0"), ("add", ("var", "x1"), ("var", "x2"))), 16)
    assert expr.affine(("mul", ("num", F(0)), ("pow", big, 2)), names) is None
    coeffs, const = expr.affine(tree("17/30*x0 + 3/20*x1 + 5"), names)
    assert coeffs["x0"] == F(17, 30) and coeffs["x1"] == F(3, 20) and const == 5


def test_zero_terms_of_higher_degree_leave_an_affine_map():
    # The false kappa hid behind "+ 0*x*x": exact expansion drops it.
    coeffs, const = expr.affine(tree("x + 0*x*x + 1/2*w"), ["x", "w"])
    assert coeffs == {"x": 1, "w": F(1, 2)} and const == 0


# Random gain texts over r: the analyses must be sound at sampled points.
_leaf = st.sampled_from(["r", "1", "2", "1/3", "3*r", "r/2", "r^2", "0"])


def _combine(children):
    return st.one_of(
        st.tuples(children, children).map(lambda t: f"({t[0]} + {t[1]})"),
        st.tuples(children, children).map(lambda t: f"({t[0]} - {t[1]})"),
        st.tuples(st.sampled_from(["2", "1/2", "-1", "0"]), children).map(lambda t: f"{t[0]}*({t[1]})"),
        st.tuples(children, children).map(lambda t: f"max({t[0]}, {t[1]})"),
        st.tuples(children, children).map(lambda t: f"min({t[0]}, {t[1]})"),
        children.map(lambda c: f"abs({c})"),
        children.map(lambda c: f"({c})^2"),
        st.tuples(children, children).map(lambda t: f"({t[0]})*({t[1]})"),
    )


gain_texts = st.recursive(_leaf, _combine, max_leaves=6)
points = st.lists(st.fractions(min_value=0, max_value=50, max_denominator=20), min_size=2,
                  max_size=6, unique=True)


@given(gain_texts, points)
@example("r - r^2", [F(0), F(2)])
@example("abs(r - 3*r)", [F(1), F(5)])
@example("(0*((r)^2))^2", [F(0), F(1)])
def test_slopes_linear_kinf_are_sound(text, rs):
    t = tree(text)
    low, up = gains.slopes(t)
    values = [(r, expr.evaluate(t, {"r": r})) for r in sorted(rs)]
    for r, v in values:
        if low is not None:
            assert low * r <= v, (text, r)
        if up is not None:
            assert v <= up * r, (text, r)
    c = gains.linear(t)
    if c is not None:
        assert all(v == c * r for r, v in values)
    if gains.kinf(t).holds:
        assert expr.evaluate(t, {"r": F(0)}) == 0
        assert all(a[1] < b[1] for a, b in zip(values, values[1:])), text


def test_nested_constant_powers_are_refused_not_computed():
    g = nested_pow(("num", F(9)), 7)
    t = ("mul", g, ("var", "r"))
    with pytest.raises(SpecError):
        tree("(((((((9)^16)^16)^16)^16)^16)^16)^16*r")   # the parser refuses it first
    assert expr.guard(t).startswith("coefficients of up to")
    assert not gains.kinf(t).holds and "coefficients of up to" in gains.kinf(t).reason
    assert gains.linear(t) is None and gains.slopes(t) == (None, None)
    assert gains.value(t, F(1))[0] is None
    assert expr.affine(("mul", g, ("var", "x")), ["x"]) is None


def test_weight_allows_ordinary_gains():
    t = tree(" + ".join(f"{k}/7*r^{k}" for k in range(1, 17)))
    assert expr.guard(t) is None and gains.kinf(t).holds

"""Linear gains c*r: reading the slope exactly, refusing the rest, the cost guard."""

import dataclasses
from fractions import Fraction as F

import pytest
from hypothesis import example, given, strategies as st

from certify.check.errors import SpecError
from certify.check.network import load_network
from certify.check import expr, gains
from certify.spec import evaluate
from tests.helpers import build


@pytest.fixture
def case():
    return (build.case_study_payload(),)


def tree(text):
    return expr.parse(text)


def nested_pow(base, depth):
    """Build (((base)^16)^16)... by hand: the parser itself refuses it."""
    for _ in range(depth):
        base = ("pow", base, 16)
    return base


R_4096 = nested_pow(("var", "r"), 3)


@pytest.mark.parametrize("text,coeff", [("17/30*r", F(17, 30)), ("r", F(1)), ("r/3", F(1, 3)),
                                        ("(r + r)*17/60", F(17, 30)), ("0*r", F(0)),
                                        ("-2*r", F(-2)), ("r + 0*r^2", F(1)), ("0", F(0))])
def test_linear_coefficient(text, coeff):
    assert gains.linear(tree(text)) == coeff


@pytest.mark.parametrize("text", ["r + 1", "r^2", "max(r, 1)", "max(r/2, r/3)", "abs(r)",
                                  "1/r", "r*r", "min(r, r^3)", "2*(r + r^2)"])
def test_not_linear(text):
    """Only c*r is read: max, abs and powers are refused, even where linear on r >= 0."""
    assert gains.linear(tree(text)) is None


def test_coefficients_of_a_class_or_the_first_gain_not_linear(case):
    net = load_network(case[0]["network"])
    cls = net.classes["odd"]
    coef, bad = gains.coefficients(cls)
    assert bad is None and coef == gains.Coefficients(F(1), F(1), F(17, 30), F(3, 10), F(5),
                                                      F(1), F(1))
    assert coef.alpha_inv == 1
    odd = dataclasses.replace(cls, gains={**cls.gains, "kappa": tree("r^2"), "ell": tree("r+1")})
    assert gains.coefficients(odd) == (None, "kappa")


def test_affine_refuses_a_costly_tree_without_computing_it():
    # (x+y+...)^80 is past the degree bound; the guard refuses it before any work.
    names = [f"x{k}" for k in range(20)]
    with pytest.raises(SpecError, match="degree bound 80 exceeds 64"):
        tree("((" + " + ".join(names) + ")^16)^5")
    big = ("pow", ("add", ("var", "x0"), ("add", ("var", "x1"), ("var", "x2"))), 16)
    assert expr.affine(("mul", ("num", F(0)), ("pow", big, 5)), names) is None
    # Nothing is expanded: a zero factor within the bound makes the zero form.
    assert expr.affine(("mul", ("num", F(0)), ("pow", big, 2)), names)[1] == 0
    coeffs, const = expr.affine(tree("17/30*x0 + 3/20*x1 + 5"), names)
    assert coeffs["x0"] == F(17, 30) and coeffs["x1"] == F(3, 20) and const == 5


def test_zero_terms_of_higher_degree_leave_an_affine_map():
    # The false kappa hid behind "+ 0*x*x": exact expansion drops it.
    coeffs, const = expr.affine(tree("x + 0*x*x + 1/2*w"), ["x", "w"])
    assert coeffs == {"x": 1, "w": F(1, 2)} and const == 0


# Random gain texts over r: a slope read must be the gain's value everywhere.
_leaf = st.sampled_from(["r", "1", "2", "1/3", "3*r", "r/2", "r^2", "0"])


def _combine(children):
    return st.one_of(
        st.tuples(children, children).map(lambda t: f"({t[0]} + {t[1]})"),
        st.tuples(children, children).map(lambda t: f"({t[0]} - {t[1]})"),
        st.tuples(st.sampled_from(["2", "1/2", "-1", "0"]), children).map(lambda t: f"{t[0]}*({t[1]})"),
        st.tuples(children, children).map(lambda t: f"max({t[0]}, {t[1]})"),
        children.map(lambda c: f"abs({c})"),
        children.map(lambda c: f"({c})^2"),
        st.tuples(children, children).map(lambda t: f"({t[0]})*({t[1]})"),
    )


gain_texts = st.recursive(_leaf, _combine, max_leaves=6)
points = st.lists(st.fractions(min_value=0, max_value=50, max_denominator=20), min_size=2,
                  max_size=6, unique=True)


@given(gain_texts, points)
@example("r - r^2 + r^2", [F(0), F(2)])   # not affine without expansion: refused
@example("(0*((r)^2))^2", [F(0), F(1)])
def test_a_linear_slope_is_the_gain_everywhere(text, rs):
    t = tree(text)
    c = gains.linear(t)
    if c is not None:
        assert all(evaluate(t, {"r": r}) == c * r for r in rs), text


def test_nested_constant_powers_are_refused_not_computed():
    g = nested_pow(("num", F(9)), 7)
    t = ("mul", g, ("var", "r"))
    with pytest.raises(SpecError):
        tree("(((((((9)^16)^16)^16)^16)^16)^16)^16*r")   # the parser refuses it first
    assert expr.guard(t).startswith("coefficients of up to")
    assert gains.linear(t) is None
    assert expr.affine(("mul", g, ("var", "x")), ["x"]) is None


# --- gains -----------------------------------------------------------


def test_a_product_with_a_zero_factor_is_not_read_as_linear():
    # max(r, 1)*(r - r) is 0 on r >= 0, but max is outside the gain language.
    assert gains.linear(expr.parse("max(r, 1)*(r - r)")) is None
    assert gains.linear(expr.parse("(r + 1)*(r - r)")) == 0


def test_max_of_constants_is_outside_the_gain_language():
    assert gains.linear(expr.parse("max(1, 2)*r")) is None
    assert gains.linear(expr.parse("(1 + 1)*r")) == 2


def test_the_cost_guard_is_inclusive():
    at = ("pow", ("pow", ("var", "r"), 16), 4)     # degree 64, the limit
    zero_times = lambda t: ("add", ("mul", ("num", F(0)), t), ("var", "r"))   # noqa: E731
    assert expr.guard(at) is None and gains.linear(zero_times(at)) == 1
    past = ("mul", at, ("var", "r"))
    assert expr.guard(past) == "degree bound 65 exceeds 64"
    assert gains.linear(zero_times(past)) is None

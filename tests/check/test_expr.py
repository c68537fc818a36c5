"""The expression language: parser bounds, affine forms, intervals.

Every test pins an exact answer a mutant of certify/check/expr.py
changes: a rendered message, a bound at its limit and one past it, an
exact interval, polynomial or printed text. Interval arithmetic is
checked against brute force at the corners of the box and at points
inside it.
"""

import itertools
from fractions import Fraction as F

import pytest
from hypothesis import example, given, strategies as st

from certify.check.errors import SpecError
from certify.check.interval import enclose
from certify.check import expr
from certify.spec import evaluate, to_text
from tests.helpers import refused


PARSER_FIX = "write e.g. '17/30*x + 3/20*w1 + 5*u'"
DEEP = "nesting deeper than 64 in expression "


def parse_error(text):
    """Return the SpecError that parsing `text` raises."""
    return refused(expr.parse, text, error=SpecError)


def x(name="x"):
    return ("var", name)


def n(value):
    return ("num", F(value))


# ------------------------------------------------------------------ tokens

@pytest.mark.parametrize("text, tree", [
    ("1.5e3", n(1500)), (".5", n(F(1, 2))), ("2e-3", n(F(1, 500))), ("1.", n(1)),
    ("x'", x("x'")), ("_a1", x("_a1")), ("  x  ", x()), ("x**2", ("pow", x(), 2)),
    ("17/30", n(F(17, 30))), ("1/2/3", n(F(1, 6))), ("(1/2)", n(F(1, 2))),
    ("2*3", ("mul", n(2), n(3))), ("x/0", ("div", x(), n(0))), ("2/0", ("div", n(2), n(0))),
    ("x/2", ("div", x(), n(2))), ("2/x", ("div", n(2), x())), ("-1/2", ("div", ("neg", n(1)), n(2))),
    ("(1/2)/x", ("div", n(F(1, 2)), x())),
    ("-x^2", ("neg", ("pow", x(), 2))), ("+x", x()), ("- +x", ("neg", x())),
    ("x - y + z", ("add", ("sub", x(), x("y")), x("z"))),
    ("x*y/z", ("div", ("mul", x(), x("y")), x("z"))),
    ("x + y*z", ("add", x(), ("mul", x("y"), x("z")))),
    ("x - y*z", ("sub", x(), ("mul", x("y"), x("z")))),
    ("x^0", ("pow", x(), 0)), ("x^16", ("pow", x(), 16)), ("x^2.0", ("pow", x(), 2)),
    ("x^1e1", ("pow", x(), 10)),
    ("abs(x)", ("call", "abs", (x(),))), ("max(x)", ("call", "max", (x(),))),
    ("min(x, 1, y)", ("call", "min", (x(), n(1), x("y")))),
    ("17/30*x + 3/20*w1 + 3/20*w2 + 5*u",
     ("add", ("add", ("add", ("mul", n(F(17, 30)), x()), ("mul", n(F(3, 20)), x("w1"))),
                     ("mul", n(F(3, 20)), x("w2"))), ("mul", n(5), x("u")))),
])
def test_parse_builds_the_tree(text, tree):
    assert expr.parse(text) == tree


def test_unexpected_character_names_it_and_its_position():
    # The position is the character's, not the space's before it (it once said 1).
    err = parse_error("x $ ")
    assert err.message == "unexpected character '$' at position 2 in expression 'x $'"
    assert parse_error("x +   ;").message == \
        "unexpected character ';' at position 6 in expression 'x +   ;'"
    assert err.fix == ("use numbers, names, + - * / ^ and the functions abs, max, min, sin, "
                       "cos, exp, log, sqrt, tanh")
    assert parse_error("ab;c").message == "unexpected character ';' at position 2 in expression 'ab;c'"
    assert parse_error("'x").message == "unexpected character \"'\" at position 0 in expression \"'x\""


def test_division_by_zero_is_a_clear_refusal_not_a_bare_zerodivisionerror():
    with pytest.raises(expr.Undefined) as info:
        evaluate(expr.parse("1/(x - 1)"), {"x": F(1)})
    assert isinstance(info.value, SpecError) and isinstance(info.value, ZeroDivisionError)
    assert str(info.value) == "division by zero in expression"
    with pytest.raises(expr.Undefined) as info:
        enclose(expr.parse("x/(x - 1)"), {"x": (F(0), F(2))})
    assert str(info.value) == "divisor interval contains zero" and info.value.exit_code == 2
    assert enclose(expr.parse("x/(x - 1)"), {"x": (F(2), F(3))}) == (F(1), F(3))


def test_number_literal_length_bound():
    assert expr.parse("1" * 200) == n(int("1" * 200))
    err = parse_error("1" * 201)
    assert err.message == "number literal longer than 200 characters"
    assert err.value == "1" * 20 + "..."
    assert expr.parse("0." + "0" * 197 + "1") == n(F(1, 10 ** 198))


# ------------------------------------------------------------------ parser

def test_parse_refuses_a_non_string():
    err = refused(expr.parse, ["x"] * 20, error=SpecError)
    assert err.message == "an expression must be a string"
    assert err.value == repr(["x"] * 20)[:40]


def test_text_length_bound():
    assert expr.parse("x" + " " * (expr.MAX_TEXT - 1)) == x()
    text = "x" + " " * expr.MAX_TEXT
    err = parse_error(text)
    assert err.message == "expression longer than 4000 characters"
    assert err.value == text[:30] + "..."


@pytest.mark.parametrize("text, what", [
    ("(x", "expected ')'"), ("abs(x", "expected ')'"), ("max(x, y", "expected ')'"),
    ("x^-1", "negative exponents are not supported"),
    ("x^17", "exponent must be an integer 0..16"), ("x^1.5", "exponent must be an integer 0..16"),
    ("x^y", "exponent must be an integer 0..16"), ("x^(2)", "exponent must be an integer 0..16"),
    ("x^", "exponent must be an integer 0..16"),
    ("foo(x)", "unknown function 'foo' (allowed: abs, max, min, sin, cos, exp, log, sqrt, "
               "tanh)"),
    ("abs(x, y)", "abs takes 1 argument"),
    ("abs", "function 'abs' needs arguments"), ("max + 1", "function 'max' needs arguments"),
    (")", "expected a number, a name or '('"), ("x * ,", "expected a number, a name or '('"),
    ("", "unexpected end"), ("x +", "unexpected end"), ("-", "unexpected end"),
    ("x y", "unexpected 'y'"), ("x 3", "unexpected '3'"), ("x )", "unexpected ')'"),
    ("x^2^3", "unexpected '^'"), ("x, y", "unexpected ','"),
])
def test_parser_errors_say_what_and_where(text, what):
    err = parse_error(text)
    assert err.message == f"{what} in expression {text!r}"
    assert err.fix == PARSER_FIX
    assert str(err) == f"{what} in expression {text!r}. Fix: {PARSER_FIX}"


def test_parenthesis_depth_bound():
    ok = "(" * 12 + "x" + ")" * 12        # innermost atom at depth 64
    assert expr.parse(ok) == x()
    deep = "(" * 13 + "x" + ")" * 13
    assert parse_error(deep).message == DEEP + repr(deep)
    calls = "abs(" * 12 + "x" + ")" * 12
    assert expr.parse(calls)[0] == "call"
    assert parse_error("abs(" * 13 + "x" + ")" * 13).message.startswith(DEEP)


def test_sign_depth_bound():
    ok = "-" * 60 + "x"                   # atom at depth 64
    tree = expr.parse(ok)
    for _ in range(60):
        assert tree[0] == "neg"
        tree = tree[1]
    assert tree == x()
    for k in (61, 62, 63, 200, 3000):      # 3000 signs: a clear error, not a RecursionError
        text = "-" * k + "x"
        assert parse_error(text).message == DEEP + repr(text)
    assert expr.parse("+" * 60 + "x") == x()
    assert parse_error("+" * 61 + "x").message.startswith(DEEP)
    assert parse_error("+" * 300 + "x").message.startswith(DEEP)


def test_depth_bound_with_signs_and_parentheses():
    # Each "-(" costs 6 levels: expr, term, unary, unary, power, atom.
    ok = "-(" * 10 + "x" + ")" * 10
    assert expr.parse(ok) is not None
    deep = "-(" * 11 + "x" + ")" * 11
    assert parse_error(deep).message == DEEP + repr(deep)


@pytest.mark.parametrize("before, after, room", [
    ("", "", 60), ("x + ", "", 60), ("x - ", "", 60), ("x - y + ", "", 60), ("x*", "", 60),
    ("x/", "", 60), ("x*y/", "", 60), ("", "*x", 60), ("", " + x", 60), ("", "^2", 60),
    ("(", ")", 55), ("abs(", ")", 55), ("max(", ", y)", 55), ("max(y, ", ")", 55),
    ("min(y, z, ", ")", 55), ("(x + ", ")", 55), ("(x*", ")", 55),
])
def test_every_operand_has_the_same_depth_room(before, after, room):
    """A chain of signs has the same room wherever it stands."""
    assert expr.parse(before + "-" * room + "x" + after) is not None
    deep = before + "-" * (room + 1) + "x" + after
    assert parse_error(deep).message == DEEP + repr(deep)


def test_height_bound():
    ok = "+".join(["x"] * 200)            # 199 additions and a leaf: height 200
    assert expr.parse(ok)[0] == "add"
    tall = "+".join(["x"] * 201)
    err = parse_error(tall)
    assert err.message == f"tree deeper than 200 (split a long sum or product) in expression {tall!r}"
    assert err.fix == PARSER_FIX
    # A call adds one level above its arguments.
    assert expr.parse("abs(" + "+".join(["x"] * 199) + ")")[0] == "call"
    assert parse_error("abs(" + "+".join(["x"] * 200) + ")").message.startswith("tree deeper than 200")
    assert expr.parse("max(1, " + "+".join(["x"] * 199) + ")")[0] == "call"
    assert parse_error("max(" + "+".join(["x"] * 200) + ", 1)").message.startswith("tree deeper")
    # Signs and powers are levels too; a power's exponent is not.
    assert expr.parse("-(" + "+".join(["x"] * 199) + ")")[0] == "neg"
    assert parse_error("-(" + "+".join(["x"] * 200) + ")").message.startswith("tree deeper")
    assert expr.parse("x^2+" + "+".join(["x"] * 198))[0] == "add"
    assert parse_error("x^2+" + "+".join(["x"] * 199)).message.startswith("tree deeper")
    assert expr.parse("*".join(["x"] * 64)) is not None
    assert parse_error("x" + "+1" * 200).message.startswith("tree deeper")


COST_FIX = "use a lower power or fewer terms (docs/limits.md lists the limits)"
X65 = "x^16*x^16*x^16*x^16*x"
NINES = "9" * 200   # 10^200 - 1: its square has 400 digits, the bound counts 401


@pytest.mark.parametrize("text, why", [
    (X65, "degree bound 65 exceeds 64"),
    ("-(" + X65 + ")", "degree bound 65 exceeds 64"),
    ("max(" + X65 + ", 3)", "degree bound 65 exceeds 64"),
    ("(x^13)^5", "degree bound 65 exceeds 64"),
    ("x^16*x^16*x^16*x^16/x", "degree bound 65 exceeds 64"),
    (f"{NINES}^2*x", "coefficients of up to 401 digits, more than 400"),
    (f"x/{NINES}^2", "coefficients of up to 401 digits, more than 400"),
    ("((9^16)^16)^16", "coefficients of up to 6329 digits, more than 400"),
])
def test_the_cost_guard_names_the_bound_it_breaks(text, why):
    err = parse_error(text)
    assert err.message == f"expression too costly to expand ({why}) in expression {text!r}"
    assert err.fix == COST_FIX


@pytest.mark.parametrize("text", [
    "x^16*x^16*x^16*x^16", "(x^8)^8", "max(x^16*x^16*x^16*x^16, x)", "x^16*x^16*x^16*x^16/3",
    "9" * 190 + "^2*x", "(x + y + z)^16", "(x + y)^16*(x + y)^16",
])
def test_the_cost_guard_admits_what_is_within_it(text):
    assert expr.parse(text) is not None


def test_the_cost_guard_bounds_the_affine_form_it_admits():
    # The bounds hold for the coefficients affine() then builds.
    for text in ["(1/3 + 2/7)^7*x - y/5", "(2/9)^3*(x + 1/4)*5 - 1/11", "(x + 1/7)/(3/13)"]:
        tree = expr.parse(text)
        _, h, b = expr._cost(tree)
        form = expr._affine(tree)
        den = 1
        for c in form.values():
            den = den * c.denominator // __import__("math").gcd(den, c.denominator)
        assert den.bit_length() <= b and max(abs(c * den).numerator for c in form.values()).bit_length() <= h


def test_affine_refuses_a_tree_the_guard_rejects():
    # A tree built without parse (as the search side may) is never computed past the guard.
    tree = ("pow", ("add", ("var", "x"), ("add", ("var", "y"), ("var", "z"))), 16)
    zero = ("mul", ("num", F(0)), ("pow", tree, 16))
    assert expr.affine(zero, ["x", "y", "z"]) is None
    assert expr.guard(("pow", tree, 16)) == "degree bound 256 exceeds 64"
    assert expr.affine(("mul", ("num", F(0)), tree), ["x"]) == ({"x": F(0)}, F(0))


# ----------------------------------------------------------------- to_text

@pytest.mark.parametrize("tree, text", [
    (n(3), "3"), (n(0), "0"), (n(-3), "(-3)"), (n(F(1, 3)), "(1/3)"), (n(F(-1, 3)), "(-1/3)"),
    (x("x'"), "x'"),
    (("call", "max", (x(), n(1), x("y"))), "max(x, 1, y)"),
    (("call", "abs", (("add", x(), n(1)),)), "abs(x + 1)"),
    (("neg", x()), "-x"), (("neg", n(3)), "-3"), (("neg", ("neg", x())), "-(-x)"),
    (("neg", ("pow", x(), 2)), "-x^2"), (("neg", ("mul", x(), x("y"))), "-(x*y)"),
    (("neg", ("add", x(), x("y"))), "-(x + y)"), (("neg", ("call", "abs", (x(),))), "-abs(x)"),
    (("pow", x(), 2), "x^2"), (("pow", n(2), 3), "2^3"), (("pow", n(-2), 3), "(-2)^3"),
    (("pow", n(F(1, 2)), 3), "(1/2)^3"), (("pow", ("pow", x(), 2), 3), "(x^2)^3"),
    (("pow", ("neg", x()), 2), "(-x)^2"), (("pow", ("mul", x(), x("y")), 2), "(x*y)^2"),
    (("pow", ("call", "abs", (x(),)), 2), "abs(x)^2"),
    (("add", x(), x("y")), "x + y"), (("sub", x(), x("y")), "x - y"),
    (("mul", x(), x("y")), "x*y"), (("div", x(), x("y")), "x/y"),
    (("sub", ("sub", x(), x("y")), x("z")), "x - y - z"),
    (("sub", x(), ("sub", x("y"), x("z"))), "x - (y - z)"),
    (("add", x(), ("add", x("y"), x("z"))), "x + (y + z)"),
    (("mul", ("add", x(), x("y")), x("z")), "(x + y)*z"),
    (("mul", x("z"), ("add", x(), x("y"))), "z*(x + y)"),
    (("add", ("mul", x(), x("y")), x("z")), "x*y + z"),
    (("add", x("z"), ("mul", x(), x("y"))), "z + x*y"),
    (("mul", x(), ("div", x("y"), x("z"))), "x*(y/z)"),
    (("div", ("mul", x(), x("y")), x("z")), "x*y/z"),
    (("mul", ("neg", x()), x("y")), "-x*y"), (("mul", x("y"), ("neg", x())), "y*-x"),
    (("add", x(), ("neg", x("y"))), "x + -y"),
    (("mul", ("pow", x(), 2), x("y")), "x^2*y"), (("mul", x("y"), ("pow", x(), 2)), "y*x^2"),
    (("mul", n(F(1, 2)), x()), "(1/2)*x"),
    (("div", n(1), n(2)), "1/2"),
])
def test_to_text_is_canonical(tree, text):
    assert to_text(tree) == text


# ------------------------------------------------------- evaluate and names

@pytest.mark.parametrize("text, names", [
    ("x*y + abs(z) + 3 + w^2", {"x", "y", "z", "w"}), ("3", set()), ("max(a, b, 1)", {"a", "b"}),
    ("-x'", {"x'"}), ("x/y - x", {"x", "y"}), ("min(2)", set()),
])
def test_free_names(text, names):
    assert expr.free_names(expr.parse(text)) == names


ENV = {"x": F(2), "y": F(-3), "z": F(1, 2)}


@pytest.mark.parametrize("text, value", [
    ("x - y", F(5)), ("y - x", F(-5)), ("x/y", F(-2, 3)), ("y/x", F(-3, 2)), ("x*y", F(-6)),
    ("x + y", F(-1)), ("-y", F(3)), ("y^3", F(-27)), ("z^0", F(1)), ("abs(y)", F(3)),
    ("abs(x)", F(2)), ("max(x, y, z)", F(2)), ("min(x, y, z)", F(-3)), ("max(y)", F(-3)),
    ("17/30*x + 3/20*y + 3/20*z + 5*z", F(17, 15) - F(9, 20) + F(3, 40) + F(5, 2)),
    ("(x + y)*z - x/z", F(-1, 2) - 4),
])
def test_evaluate_exactly(text, value):
    got = evaluate(expr.parse(text), ENV)
    assert got == value and type(got) is F


def test_evaluate_refuses_a_zero_divisor():
    with pytest.raises(ZeroDivisionError, match="^division by zero in expression$"):
        evaluate(expr.parse("x/(y + 3)"), ENV)


# ----------------------------------------------------------- affine forms

@pytest.mark.parametrize("text, form", [
    ("0", {}), ("3", {None: F(3)}), ("x", {"x": F(1)}), ("-x", {"x": F(-1)}),
    ("x - x", {}), ("x + 1 - 1", {"x": F(1)}), ("x - 1 + 1", {"x": F(1)}),
    ("1 - x", {None: F(1), "x": F(-1)}), ("x^0", {None: F(1)}), ("(x - x)^0", {None: F(1)}),
    ("(x*y)^0", {None: F(1)}), ("x^1", {"x": F(1)}), ("x*0", {}), ("0*x + 2", {None: F(2)}),
    ("0*x*x", {}), ("0*(x*y)", {}), ("(x*y)*0 + y", {"y": F(1)}), ("x*(y - y)", {}),
    ("x/2", {"x": F(1, 2)}), ("(x + 2)/(1 + 3)", {"x": F(1, 4), None: F(1, 2)}),
    ("3/(2 - 4)", {None: F(-3, 2)}), ("(2 - 4)^3*x", {"x": F(-8)}), ("2*x*3", {"x": F(6)}),
    ("-(x*y)*0", {}), ("(1/2)^2*(x + 4)", {"x": F(1, 4), None: F(1)}),
])
def test_the_affine_form_exactly(text, form):
    got = expr._affine(expr.parse(text))
    assert got == form
    assert all(type(c) is F for c in got.values())


@pytest.mark.parametrize("text", [
    "x/y", "abs(x)", "x + abs(x)", "abs(x) + x", "max(x, 1)*2", "2*min(x)", "x/0", "x/(y - y)",
    "x/(1 + x)", "-abs(x)", "abs(x)^2", "x - max(x)", "max(x) - x", "(x + 1)/max(2)",
    "0*abs(x)", "abs(x)*0", "x*y/0", "abs(x)^0",
])
def test_not_a_polynomial(text):
    assert expr._affine(expr.parse(text)) is None


@pytest.mark.parametrize("text", [
    "x*y", "x^2", "x*x*y", "(x + 1)^2", "x*y - y*x", "x^2 - x^2", "(x*y)/2", "-(x*x)",
    "x*y + 1", "(x*y)^1",
])
def test_polynomial_but_not_affine(text):
    # No expansion: a nonlinear term that would cancel is still nonlinear.
    assert expr._affine(expr.parse(text)) is False
    assert expr.affine(expr.parse(text), ["x", "y"]) is None


@pytest.mark.parametrize("text, names, result", [
    ("17/30*x + 3/20*w1 + 3/20*w2 + 5*u", ["x", "w1", "w2", "u"],
     ({"x": F(17, 30), "w1": F(3, 20), "w2": F(3, 20), "u": F(5)}, F(0))),
    ("2*x - 3*y + 5", ["x", "y", "z"], ({"x": F(2), "y": F(-3), "z": F(0)}, F(5))),
    ("7", ["x"], ({"x": F(0)}, F(7))), ("0", [], ({}, F(0))),
    ("x + 1/2", ["x"], ({"x": F(1)}, F(1, 2))),
])
def test_affine_exactly(text, names, result):
    got = expr.affine(expr.parse(text), names)
    assert got == result
    assert type(got[1]) is F and all(type(c) is F for c in got[0].values())


@pytest.mark.parametrize("text, names", [
    ("x*y", ["x", "y"]), ("x^2", ["x"]), ("w", ["x"]), ("abs(x)", ["x"]), ("x + w", ["x"]),
    ("x^2 - x^2 + y^3", ["y"]),
])
def test_not_affine(text, names):
    assert expr.affine(expr.parse(text), names) is None


# ---------------------------------------------------------------- intervals

@pytest.mark.parametrize("den", [(F(0), F(1)), (F(-1), F(0)), (F(-1), F(1)), (F(0), F(0))])
def test_a_divisor_interval_with_zero_is_refused(den):
    with pytest.raises(ZeroDivisionError, match="^divisor interval contains zero$"):
        enclose(expr.parse("x/y"), {"x": (F(1), F(2)), "y": den})


@pytest.mark.parametrize("text, box, want", [
    ("x/y", {"x": (F(1), F(2)), "y": (F(1, 10), F(1))}, (F(1), F(20))),
    ("x/y", {"x": (F(-1), F(2)), "y": (F(-4), F(-2))}, (F(-1), F(1, 2))),
    ("x^2", {"x": (F(-1), F(3))}, (F(0), F(9))),
    ("x^3", {"x": (F(-2), F(1))}, (F(-8), F(1))),
    ("x^0", {"x": (F(-2), F(1))}, (F(1), F(1))),
    ("abs(x)", {"x": (F(-3), F(1))}, (F(0), F(3))),
    ("abs(x)", {"x": (F(-3), F(-1))}, (F(1), F(3))),
    ("abs(x)", {"x": (F(1, 2), F(3))}, (F(1, 2), F(3))),
    ("abs(x)", {"x": (F(-3), F(-1, 2))}, (F(1, 2), F(3))),
    ("abs(x)", {"x": (F(-1, 2), F(1, 3))}, (F(0), F(1, 2))),
    ("x^2", {"x": (F(1, 2), F(3))}, (F(1, 4), F(9))),
    ("x^2", {"x": (F(-1, 2), F(1, 3))}, (F(0), F(1, 4))),
    ("max(x, y)", {"x": (F(0), F(5)), "y": (F(1), F(2))}, (F(1), F(5))),
    ("min(x, y)", {"x": (F(0), F(5)), "y": (F(1), F(2))}, (F(0), F(2))),
    ("max(x, y, z)", {"x": (F(0), F(5)), "y": (F(1), F(2)), "z": (F(-1), F(7))}, (F(1), F(7))),
    ("min(x, y, z)", {"x": (F(0), F(5)), "y": (F(1), F(2)), "z": (F(-1), F(7))}, (F(-1), F(2))),
    ("-x", {"x": (F(-1), F(3))}, (F(-3), F(1))),
    ("x*y", {"x": (F(-1), F(3)), "y": (F(-2), F(5))}, (F(-6), F(15))),
    ("x - y", {"x": (F(-1), F(3)), "y": (F(-2), F(5))}, (F(-6), F(5))),
    ("x + y", {"x": (F(-1), F(3)), "y": (F(-2), F(5))}, (F(-3), F(8))),
    ("7/2", {}, (F(7, 2), F(7, 2))),
    ("x - x", {"x": (F(0), F(1))}, (F(-1), F(1))),      # dependency: an enclosure, not the range
    ("17/30*x + 3/20*w1 + 3/20*w2 + 5*u",
     {"x": (F(0), F(100)), "w1": (F(0), F(100)), "w2": (F(0), F(100)), "u": (F(0), F(1))},
     (F(0), F(260, 3) + 5)),
])
def test_interval_known_answers(text, box, want):
    assert enclose(expr.parse(text), box) == want


SMALL = st.fractions(min_value=-6, max_value=6, max_denominator=6)


@st.composite
def boxes(draw, names=("x", "y", "z")):
    box = {}
    for name in names:
        a, b = draw(SMALL), draw(SMALL)
        box[name] = (min(a, b), max(a, b))
    return box


def corners(box):
    names = sorted(box)
    for picks in itertools.product((0, 1), repeat=len(names)):
        yield {v: box[v][p] for v, p in zip(names, picks)}


def inside(box, ts):
    """Points of the box at fractions ts in [0, 1] of each side."""
    names = sorted(box)
    for t in ts:
        yield {v: box[v][0] + t * (box[v][1] - box[v][0]) for v in names}


def hull(values):
    values = list(values)
    return min(values), max(values)


UNITS = st.lists(st.fractions(min_value=0, max_value=1, max_denominator=9), max_size=4)


@example("x*y", {"x": (F(-2), F(1)), "y": (F(-3), F(2))})
@example("x/y", {"x": (F(-2), F(1)), "y": (F(1, 2), F(2))})
@example("x/y", {"x": (F(-2), F(1)), "y": (F(-2), F(-1, 2))})
@given(st.sampled_from(["x + y", "x - y", "y - x", "x*y", "-x", "max(x, y, z)", "min(x, y, z)",
                        "max(x, y)", "min(y, x)", "x", "3", "2*x - 3*y + 1/2*z + 1",
                        "x/y", "y/x", "x*y*z"]), boxes())
@example("2*x - 3*y + 1/2*z + 1", {v: (F(0), F(0)) for v in "xyz"})
def test_interval_is_the_exact_range_at_the_corners(text, box):
    """For one occurrence of each name the range is taken at a corner."""
    tree = expr.parse(text)
    want = None
    if text in ("x/y", "y/x"):   # a divisor that is a name (1/2 is a literal)
        den = box[text[-1]]
        if den[0] <= 0 <= den[1]:
            with pytest.raises(ZeroDivisionError, match="^divisor interval contains zero$"):
                enclose(tree, box)
            return
    want = hull(evaluate(tree, env) for env in corners(box))
    got = enclose(tree, box)
    assert got == want and all(type(v) is F for v in got)


@example(3, (F(-2), F(1)))
@example(2, (F(-2), F(1)))
@example(2, (F(-1), F(3)))
@example(2, (F(1), F(3)))
@example(2, (F(-3), F(-1)))
@example(3, (F(-3), F(-1)))
@example(0, (F(-3), F(1)))
@example(1, (F(-3), F(1)))
@given(st.integers(0, 16), st.tuples(SMALL, SMALL).map(sorted))
def test_interval_of_a_power_is_exact(k, side):
    """x^k ranges over its endpoints, and 0 when k is even and 0 is inside."""
    lo, hi = side
    points = [lo, hi] + ([F(0)] if lo <= 0 <= hi else [])
    want = hull(p ** k for p in points)
    assert enclose(("pow", x(), k), {"x": (lo, hi)}) == want


@example((F(-2), F(1)))
@example((F(-1), F(3)))
@example((F(1), F(3)))
@example((F(-3), F(-1)))
@example((F(0), F(2)))
@example((F(-2), F(0)))
@example((F(1, 2), F(2)))
@example((F(-2), F(-1, 2)))
@given(st.tuples(SMALL, SMALL).map(sorted))
def test_interval_of_abs_is_exact(side):
    lo, hi = side
    points = [lo, hi] + ([F(0)] if lo <= 0 <= hi else [])
    want = hull(abs(p) for p in points)
    got = enclose(expr.parse("abs(x)"), {"x": (lo, hi)})
    assert got == want and got[0] >= 0


LEAVES = st.one_of(st.sampled_from([x(), x("y"), x("z")]),
                   st.fractions(min_value=0, max_value=4, max_denominator=3).map(lambda v: ("num", v)))


def _grow(kids):
    positive = st.builds(lambda c, t: ("add", ("num", c), ("call", "abs", (t,))),
                         st.fractions(min_value=F(1, 3), max_value=3, max_denominator=3), kids)
    return st.one_of(
        st.builds(lambda a: ("neg", a), kids),
        st.builds(lambda op, a, b: (op, a, b), st.sampled_from(["add", "sub", "mul"]), kids, kids),
        st.builds(lambda a, d: ("div", a, d), kids, positive),
        st.builds(lambda a, k: ("pow", a, k), kids, st.integers(0, 4)),
        st.builds(lambda a: ("call", "abs", (a,)), kids),
        st.builds(lambda f, args: ("call", f, tuple(args)), st.sampled_from(["max", "min"]),
                  st.lists(kids, min_size=1, max_size=3)),
    )


TREES = st.recursive(LEAVES, _grow, max_leaves=8)


@example(("pow", ("sub", x(), x("y")), 3), {"x": (F(-1), F(1)), "y": (F(0), F(2))}, [F(1, 2)])
@example(("call", "max", (("neg", x()), x("y"))), {"x": (F(-1), F(2)), "y": (F(-3), F(0))}, [])
@given(TREES, boxes(), UNITS)
def test_interval_encloses_every_value(tree, box, ts):
    lo, hi = enclose(tree, box)
    assert lo <= hi
    for env in itertools.chain(corners(box), inside(box, ts)):
        assert lo <= evaluate(tree, env) <= hi


POLY_TREES = st.recursive(
    LEAVES,
    lambda kids: st.one_of(
        st.builds(lambda a: ("neg", a), kids),
        st.builds(lambda op, a, b: (op, a, b), st.sampled_from(["add", "sub", "mul"]), kids, kids),
        st.builds(lambda a, c: ("div", a, ("num", c)),
                  kids, st.fractions(min_value=F(1, 3), max_value=3, max_denominator=3)),
        st.builds(lambda a, k: ("pow", a, k), kids, st.integers(0, 3))),
    max_leaves=8)
POINT = st.fixed_dictionaries({v: SMALL for v in ("x", "y", "z")})


@example(("sub", ("mul", x(), x("y")), ("mul", x("y"), x())), {"x": F(1), "y": F(2), "z": F(0)})
@example(("mul", ("num", F(0)), ("mul", x(), x())), {"x": F(1), "y": F(2), "z": F(0)})
@given(POLY_TREES, POINT)
def test_an_affine_form_has_the_value_of_its_tree(tree, env):
    form = expr._affine(tree)
    assert form is not None and (form is False or all(c != 0 for c in form.values()))
    fit = expr.affine(tree, ["x", "y", "z"])
    assert (fit is None) == (form is False)
    if fit is not None:
        coeffs, const = fit
        assert sum(coeffs[v] * env[v] for v in coeffs) + const == evaluate(tree, env)


@given(TREES, POINT)
def test_to_text_reads_back_with_its_value(tree, env):
    text = to_text(tree)
    again = expr.parse(text)
    assert to_text(again) == text
    assert evaluate(again, env) == evaluate(tree, env)
    assert expr.free_names(again) == expr.free_names(tree)


@pytest.mark.parametrize("text,cost", [
    ("x + 1", (1, 3, 1)), ("x - 1", (1, 3, 1)), ("x + y", (1, 2, 0)),
    ("2*x", (1, 4, 1)), ("x^3", (3, 7, 0)), ("-x", (1, 1, 0)),
    # over the common denominator 1024: 1 + 1024^2 needs 22 bits, one more for the sum
    ("1/1024 + 1024", (0, 23, 12)), ("1024 + 1/1024", (0, 23, 12)),
    ("x - y", (1, 2, 0)), ("x*y", (2, 3, 0)),      # a difference costs as a sum, not a product
    ("x/1024", (1, 3, 11)),                        # dividing by p/q multiplies by q/p
])
def test_the_cost_of_a_tree_exactly(text, cost):
    """A sum needs one more bit than its larger term over the common denominator."""
    assert expr._cost(expr.parse(text)) == cost


# ------------------------------------------------------------------ exports

def test_every_name_expr_exports_exists():
    # __all__ listed "interval", which expr does not define: `import *` raised.
    namespace = {}
    exec("from certify.check.expr import *", namespace)
    assert all(hasattr(expr, name) for name in expr.__all__)
    assert "parse" in namespace and "interval" not in namespace

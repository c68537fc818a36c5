"""The kernel's interval method: enclosures, derivatives, covers."""

import math
from fractions import Fraction

import pytest
from hypothesis import example, given
from hypothesis import strategies as st

from certify.parameters import boxes
from certify.check import interval
from certify.check.errors import SpecError
from certify.check.expr import Undefined
from certify.check.network import load_network

X, Y = ("var", "x"), ("var", "y")
FLOATS = {"sin": math.sin, "cos": math.cos, "exp": math.exp, "log": math.log,
          "sqrt": math.sqrt, "tanh": math.tanh}
DOMAIN = {"exp": (-60, 60), "log": (Fraction(1, 1000), 10 ** 6), "sqrt": (0, 10 ** 6)}


def call(f, arg=X):
    return ("call", f, (arg,))


def _tol(v):
    return 1e-9 * max(1.0, abs(v))


def rationals(lo=-200, hi=200):
    return st.fractions(min_value=lo, max_value=hi, max_denominator=10 ** 6)


@pytest.mark.parametrize("f", sorted(FLOATS))
@given(data=st.data())
def test_point_enclosures_contain_the_value_and_are_narrow(f, data):
    x = data.draw(rationals(*DOMAIN.get(f, (-200, 200))))
    lo, hi = interval.enclose(call(f), {"x": (x, x)})
    v = FLOATS[f](float(x))
    assert lo - _tol(v) <= v <= hi + _tol(v)
    assert hi - lo <= _tol(v)


@given(a=rationals(-20, 20), w=rationals(0, 10), t=st.floats(0, 1))
@example(a=Fraction(0), w=Fraction(4), t=0.5)   # sin's maximum pi/2 inside
def test_sin_and_cos_over_intervals_contain_every_sampled_value(a, w, t):
    x = float(a + w * Fraction(t))
    for f in ("sin", "cos"):
        lo, hi = interval.enclose(call(f), {"x": (a, a + w)})
        assert lo - 1e-12 <= FLOATS[f](x) <= hi + 1e-12


def test_sin_over_0_4_reaches_its_maximum_exactly():
    lo, hi = interval.enclose(call("sin"), {"x": (Fraction(0), Fraction(4))})
    assert hi == 1 and abs(float(lo) - math.sin(4)) < 1e-15


def test_pi_enclosure_brackets_pi():
    assert interval.PI[0] < Fraction(math.pi) + Fraction(1, 10 ** 15)
    assert float(interval.PI[0]) <= math.pi <= float(interval.PI[1])


EXPRS = [("mul", X, call("sin", Y)), call("tanh", ("sub", X, Y)), ("call", "max", (X, Y)),
         call("abs", ("sub", X, ("num", Fraction(1)))), ("div", X, ("add", Y, ("num", Fraction(3)))),
         ("pow", ("sub", X, Y), 3), call("exp", ("mul", ("num", Fraction(1, 4)), X)),
         call("cos", ("mul", X, Y)), call("sqrt", ("add", X, ("num", Fraction(3)))),
         call("log", ("add", Y, ("num", Fraction(3))))]


def _f(tree, x, y):
    kind = tree[0]
    if kind == "num":
        return float(tree[1])
    if kind == "var":
        return {"x": x, "y": y}[tree[1]]
    if kind == "call":
        args = [_f(a, x, y) for a in tree[2]]
        return {"max": max, "abs": abs}.get(tree[1], FLOATS.get(tree[1]))(*args)
    if kind == "pow":
        return _f(tree[1], x, y) ** tree[2]
    a, b = _f(tree[1], x, y), _f(tree[2], x, y)
    return {"add": a + b, "sub": a - b, "mul": a * b, "div": a / b if b else math.nan}[kind]


@pytest.mark.parametrize("k", range(len(EXPRS)))
@given(p=st.tuples(*[st.floats(-2, 2)] * 4))
def test_sampled_difference_quotients_stay_inside_the_derivative_bound(k, p):
    tree, box = EXPRS[k], {"x": (Fraction(-2), Fraction(2)), "y": (Fraction(-2), Fraction(2))}
    (lo, hi), grad = interval.jet(tree, box, ("x", "y"))
    x1, y1, x2, y2 = p
    a, b = _f(tree, x1, y1), _f(tree, x2, y2)
    assert lo - 1e-9 <= a <= hi + 1e-9
    # Lebourg: |f(p) - f(q)| <= sum over names of sup|df/dz| |p_z - q_z|
    sup = {n: float(max(-g[0], g[1])) for n, g in grad.items()}
    bound = sup.get("x", 0) * abs(x1 - x2) + sup.get("y", 0) * abs(y1 - y2)
    assert abs(a - b) <= bound + 1e-9


def test_the_derivative_of_an_affine_tree_is_its_coefficient_exactly():
    tree = ("add", ("mul", ("num", Fraction(17, 30)), X), ("mul", ("num", Fraction(-3, 20)), Y))
    _, grad = interval.jet(tree, {"x": (Fraction(0), Fraction(50)), "y": (Fraction(1), Fraction(2))},
                           ("x", "y"))
    assert grad == {"x": (Fraction(17, 30),) * 2, "y": (Fraction(-3, 20),) * 2}


def test_abs_at_zero_encloses_clarkes_gradient():
    _, grad = interval.jet(call("abs"), {"x": (Fraction(-1), Fraction(1))}, ("x",))
    assert grad["x"] == (-1, 1)
    _, grad = interval.jet(call("abs"), {"x": (Fraction(0), Fraction(1))}, ("x",))
    assert grad["x"] == (1, 1)


@pytest.mark.parametrize("tree, box, why", [
    (call("sqrt"), (0, 4), "unbounded derivative"),
    (call("log"), (0, 4), "log of an interval reaching 0"),
    (("div", ("num", Fraction(1)), X), (-1, 1), "divisor"),
])
def test_unbounded_or_undefined_derivatives_are_refused(tree, box, why):
    with pytest.raises(Undefined, match=why):
        interval.jet(tree, {"x": tuple(map(Fraction, box))}, ("x",))


def test_sqrt_of_a_constant_needs_no_derivative():
    tree = ("mul", call("sqrt", ("num", Fraction(2))), X)
    _, grad = interval.jet(tree, {"x": (Fraction(0), Fraction(1))}, ("x",))
    assert 1.41421356 <= float(grad["x"][0]) <= float(grad["x"][1]) <= 1.41421357


def test_exp_of_a_huge_argument_is_refused_not_approximated():
    with pytest.raises(Undefined, match="exp of an argument above"):
        interval.enclose(call("exp"), {"x": (Fraction(0), Fraction(5000))})


def test_log_at_a_point_encloses_the_true_value_both_ways():
    # ln 2 = 0.69314718055994530941723212145817656807...; log(2^k m) adds k ln 2,
    # so at 2^100 an error of 2^-68 in a bound of ln 2 outgrows the 2^-64
    # rounding. Each bound of the atanh series is needed (a mutant once
    # returned the lower bound twice).
    ln2 = Fraction(6931471805599453094172321214581765681, 10 ** 37)
    for k in (1, -1, 3, 100, -100):
        x, true = Fraction(2) ** k, k * ln2
        lo, hi = interval.enclose(call("log"), {"x": (x, x)})
        assert lo < true - Fraction(1, 10 ** 34) and true + Fraction(1, 10 ** 34) < hi, k
        if k > 0:   # below 2^-64 the argument itself is rounded outward, to 0 and 2^-64
            assert hi - lo < Fraction(1, 10 ** 15)


def test_the_slope_of_cos_is_minus_sin_both_bounds():
    _, grad = interval.jet(call("cos"), {"x": (Fraction(0), Fraction(1))}, ("x",))
    lo, hi = grad["x"]
    # -sin over [0, 1] is [-sin 1, 0]; sin 1 = 0.8414709848...
    assert lo <= Fraction(-8414709848, 10 ** 10) and hi >= 0 and hi - lo < 1


def test_exp_far_below_its_range_is_zero_to_the_rounding_step():
    for x in (Fraction(-1025), Fraction(-2000), Fraction(-10 ** 9)):
        assert interval.enclose(call("exp"), {"x": (x, x)}) == (0, Fraction(1, 2 ** 64))


def test_a_gap_in_the_cover_names_the_box_to_cover():
    from certify.check.network import load_network
    from tests.helpers import build
    cls = load_network(build.case_study_payload()["network"]).classes["odd"]
    with pytest.raises(SpecError) as info:
        interval.sub_boxes(cls, {"x": (Fraction(0), Fraction(50))}, {"x": [Fraction(0),
                                                                          Fraction(20)]})
    assert (info.value.key, info.value.cls, info.value.value, info.value.fix) == (
        "classes.odd.proof.splits.x", "odd", ["0", "20"], "cover [0, 50]")
    # Two breakpoints, the box's own ends, are one piece: no gap.
    whole = {"x": (Fraction(0), Fraction(50))}
    assert interval.sub_boxes(cls, whole, {"x": [Fraction(0), Fraction(50)]}) == [whole]


def test_a_class_w_is_the_hull_over_all_its_nodes():
    # Two nodes of class c read a source on [0, 1] and one on [2, 3]: W_c = [0, 3].
    def cls(lo, hi, internal=()):
        return {"states": ["s"], "inputs": [], "internal": list(internal), "outputs": ["y"],
                "dynamics": {"s": "s/2" + "".join(f" + {w}/4" for w in internal)},
                "output_map": {"y": "s"}, "state_set": {"s": [lo, hi]},
                "input_set": {}, "safe_set": {"s": [lo, hi]}, "lyapunov": "inf_norm",
                "gains": {g: "1/2*r" for g in ("psi_lower", "psi_upper", "kappa", "rho_w",
                                                 "rho_u", "gamma_hat", "ell")}}
    nodes = {"A": {"class": "a", "neighbours": []}, "B": {"class": "b", "neighbours": []},
             "N1": {"class": "c", "neighbours": ["A"]}, "N2": {"class": "c", "neighbours": ["B"]}}
    q = load_network({"classes": {"a": cls(0, 1), "b": cls(2, 3), "c": cls(0, 9, ["w"])},
                      "nodes": nodes}).quotient()
    assert boxes.internal_boxes(q)["c"] == ((Fraction(0), Fraction(3)),)
    # With the sources swapped between N1 and N2, the hull is the same.
    swapped = {**nodes, "N1": {"class": "c", "neighbours": ["B"]},
               "N2": {"class": "c", "neighbours": ["A"]}}
    q2 = load_network({"classes": {"a": cls(0, 1), "b": cls(2, 3), "c": cls(0, 9, ["w"])},
                       "nodes": swapped}).quotient()
    assert boxes.internal_boxes(q2)["c"] == ((Fraction(0), Fraction(3)),)


def _cls(lo, hi, h="s", internal=()):
    return {"states": ["s"], "inputs": [], "internal": list(internal), "outputs": ["y"],
            "dynamics": {"s": "s/2" + "".join(f" + {w}/4" for w in internal)},
            "output_map": {"y": h}, "state_set": {"s": [lo, hi]},
            "input_set": {}, "safe_set": {"s": [lo, hi]}, "lyapunov": "inf_norm",
            "gains": {g: "1/2*r" for g in ("psi_lower", "psi_upper", "kappa", "rho_w",
                                             "rho_u", "gamma_hat", "ell")}}


@pytest.mark.parametrize("first", ["A", "B"])
def test_a_class_w_stays_undefined_once_one_source_h_is(first):
    # Source A's h = 1/s is undefined on s in [-1, 1]; B's is fine. Whether the
    # class's first node (N1) reads A or B, W_c is the ZeroDivisionError, and
    # internal_box raises it; a class whose node reads B alone gets its box.
    second = "B" if first == "A" else "A"
    nodes = {"A": {"class": "a", "neighbours": []}, "B": {"class": "b", "neighbours": []},
             "N1": {"class": "c", "neighbours": [first]},
             "N2": {"class": "c", "neighbours": [second]},
             "M": {"class": "d", "neighbours": ["B"]}}
    net = load_network({"classes": {"a": _cls(-1, 1, h="1/s"), "b": _cls(2, 3),
                                    "c": _cls(0, 9, internal=["w"]),
                                    "d": _cls(0, 9, internal=["w"])}, "nodes": nodes})
    q = net.quotient()
    assert [n for n in q.nodes if q.nodes[n].cls.name == "c"] == ["N1", "N2"]
    found = boxes.internal_boxes(q)
    assert isinstance(found["c"], ZeroDivisionError)
    assert found["d"] == ((Fraction(2), Fraction(3)),)
    with pytest.raises(ZeroDivisionError):
        boxes.internal_box(net, "c", q)


@pytest.mark.parametrize("k", range(-30, 30))
def test_sin_and_cos_reach_their_extrema_inside_a_unit_interval(k):
    """Over [k, k + 1] an odd multiple of pi/2 in it (0 at an end) makes the bound exactly +-1."""
    a = (Fraction(k), Fraction(k + 1))
    for shift in (0, 1):   # sin(x + shift*pi/2): sin, then cos
        lo, hi = interval._sincos(a, shift)
        inside = [j for j in range(-40, 40) if k - 1e-9 < j * math.pi / 2 < k + 1 + 1e-9]
        peaks = {(j + shift) % 4 for j in inside if (j + shift) % 2}
        assert (lo == -1) == (3 in peaks) and (hi == 1) == (1 in peaks)
        v = math.sin(k + shift * math.pi / 2)   # a float: within 1e-12 of the left end's value
        assert -1 <= lo <= v + 1e-12 and v - 1e-12 <= hi <= 1


@pytest.mark.parametrize("q", [Fraction(0), Fraction(1), Fraction(2), Fraction(7, 4), Fraction(1000)])
def test_sqrt_of_an_exact_square_is_within_one_rounding_step(q):
    lo, hi = interval._sqrt((q * q, q * q))
    assert lo == q and hi == q + Fraction(1, interval._SCALE)

"""Derived gains (issue 12): exact on known answers, never violated."""

import math
from fractions import Fraction
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from certify.check.errors import SpecError
from certify.check.interval import lipschitz
from certify.check.network import SubsystemClass
from certify.parameters import derive
from certify.spec import load_spec

ROOT = Path(__file__).resolve().parents[1]
F = Fraction


def num(v):
    return ("num", F(v))


def var(n):
    return ("var", n)


def call(f, *args):
    return ("call", f, tuple(args))


def linear(coeffs, const=0):
    tree = num(const)
    for n, c in coeffs.items():
        tree = ("add", tree, ("mul", num(c), var(n)))
    return tree


def make(dynamics, outputs, states, inputs=(), internal=(), box=(-1, 1), ubox=(0, 1)):
    states, inputs, internal = tuple(states), tuple(inputs), tuple(internal)
    return SubsystemClass(
        "c", states, inputs, internal, tuple(f"y{k}" for k in range(len(outputs))),
        tuple(dynamics), tuple(outputs), tuple((F(box[0]), F(box[1])) for _ in states),
        tuple(("box", F(ubox[0]), F(ubox[1])) for _ in inputs),
        tuple((F(box[0]), F(box[1])) for _ in states), "inf_norm", {}, "inf_norm")


def test_case_study_gains_are_the_hand_derived_ones_exactly():
    net = load_spec(ROOT / "examples/road_traffic/network.toml")
    for name in net.classes:
        for kind in ("inf_norm", "weighted_inf_norm", "auto"):
            d = derive.derive_gains(net, name, kind)
            assert d.gains == {"psi_lower": 1, "psi_upper": 1, "kappa": F(17, 30),
                               "rho_w": F(3, 10), "rho_u": 5, "gamma_hat": 1, "ell": 1}
            assert d.proof is None
        assert "chose inf_norm" in derive.derive_gains(net, name, "auto").reason


def test_heterogeneous_gains_are_the_hand_written_ones():
    from certify.check.gains import linear as slope
    net = load_spec(ROOT / "examples/heterogeneous/network.toml")
    for name, cls in net.classes.items():
        want = {g: slope(t) for g, t in cls.gains.items()}
        assert derive.derive_gains(net, name, "auto").gains == want


matrices = st.integers(1, 3).flatmap(lambda n: st.tuples(
    st.just(n), *[st.lists(st.lists(st.fractions(-2, 2, max_denominator=12), min_size=k,
                                    max_size=k), min_size=rows, max_size=rows)
                  for k, rows in ((n, n), (1, n), (2, n), (n, 1))]))


@settings(max_examples=40)
@given(matrices)
def test_random_affine_classes_get_exactly_the_matrix_norms(m):
    n, A, B, E, C = m
    xs, us, ws = [f"x{k}" for k in range(n)], ["u0"], ["w0", "w1"]
    dyn = [linear({**dict(zip(xs, A[k])), **dict(zip(us, B[k])), **dict(zip(ws, E[k]))}, 1)
           for k in range(n)]
    cls = make(dyn, [linear(dict(zip(xs, C[0])))], xs, us, ws)
    g = derive.gains_for(cls, lipschitz(cls, [(F(-3), F(2)), (F(0), F(1))]), [F(1)] * n)

    def norm(rows):
        return max(sum(abs(v) for v in r) for r in rows)
    assert (g["kappa"], g["rho_u"], g["rho_w"], g["ell"]) == (norm(A), norm(B), norm(E), norm(C))


def test_a_product_in_each_variable_once_gives_the_exact_supremum():
    # rooms: dT+/du = c (T_h - T) over T in [T_e, T_h]: sup = c (T_h - T_e), exactly
    net = load_spec(ROOT / "examples/rooms/network.toml")
    cls = net.classes["room"]
    d = derive.derive_gains(net, "room", "auto")
    assert d.gains["rho_u"] == F(5, 100) * 51 and d.gains["kappa"] == F(289, 500)
    assert d.gains["rho_w"] == F(2, 5) and 1 - d.gains["kappa"] - d.gains["rho_w"] == F(22, 1000)
    assert cls.gains is not None   # the spec omits them; load_spec derived them


def _weighted(cls, W):
    bounds = lipschitz(cls, W)
    w, _ = derive._weights(cls, bounds)
    return bounds, w


def test_perron_weights_make_kappa_the_spectral_radius():
    # M = [[1/2, 1/2], [1/7, 3/10]]: inf-norm kappa 1, Perron root about 0.69
    cls = make([linear({"x0": F(1, 2), "x1": F(1, 2)}), linear({"x0": F(1, 7), "x1": F(3, 10)})],
               [var("x0")], ["x0", "x1"])
    bounds, w = _weighted(cls, [])
    g = derive.gains_for(cls, bounds, w)
    rho = max(abs(np.linalg.eigvals([[0.5, 0.5], [1 / 7, 0.3]])))
    assert derive.gains_for(cls, bounds, [F(1), F(1)])["kappa"] == 1
    assert min(w) == 1 and rho <= g["kappa"] <= rho * 1.01
    assert g["psi_upper"] == g["gamma_hat"] == max(w) and g["psi_lower"] == 1


def test_reducible_m_gets_weights_from_the_lp():
    cls = make([linear({"x0": F(1, 2), "x1": F(9, 10)}), linear({"x1": F(2, 5)})],
               [var("x0")], ["x0", "x1"])
    bounds, w = _weighted(cls, [])
    kappa = derive.gains_for(cls, bounds, w)["kappa"]
    assert derive.gains_for(cls, bounds, [F(1), F(1)])["kappa"] == F(7, 5)
    assert kappa < F(51, 100)   # the infimum over weights is max(1/2, 2/5) = 1/2


leaves = st.sampled_from([var("x0"), var("x1"), var("u0"), var("w0"), num(F(1, 2))])
trees = st.recursive(leaves, lambda t: st.one_of(
    st.tuples(st.sampled_from(["add", "sub", "mul"]), t, t),
    st.builds(lambda f, a: call(f, a), st.sampled_from(["sin", "cos", "tanh", "abs", "exp"]), t),
    st.builds(lambda a, b: call("max", a, b), t, t)), max_leaves=5)


def _val(tree, env):
    kind = tree[0]
    if kind == "num":
        return float(tree[1])
    if kind == "var":
        return env[tree[1]]
    if kind == "call":
        args = [_val(a, env) for a in tree[2]]
        return {"max": max, "abs": abs, "sin": math.sin, "cos": math.cos, "tanh": math.tanh,
                "exp": math.exp}[tree[1]](*args)
    a, b = _val(tree[1], env), _val(tree[2], env)
    return {"add": a + b, "sub": a - b, "mul": a * b}[kind]


@settings(max_examples=60, deadline=None)
@given(dyn=st.lists(trees, min_size=2, max_size=2), pts=st.lists(st.floats(-1, 1), min_size=8,
                                                                 max_size=8),
       weighted=st.booleans())
def test_sampled_pairs_never_violate_the_decrease_17(dyn, pts, weighted):
    cls = make([("mul", num(F(1, 3)), t) for t in dyn], [var("x0")], ["x0", "x1"], ["u0"], ["w0"],
               ubox=(-1, 1))
    W = [(F(-1), F(1))]
    bounds = lipschitz(cls, W)
    w = derive._weights(cls, bounds)[0] if weighted else [F(1), F(1)]
    g = {k: float(v) for k, v in derive.gains_for(cls, bounds, w).items()}
    c = [float(v) for v in w]
    names = ("x0", "x1", "u0", "w0")
    p, q = dict(zip(names, pts[:4])), dict(zip(names, pts[4:]))
    fp, fq = [_val(t, p) for t in cls.dynamics], [_val(t, q) for t in cls.dynamics]
    lhs = max(ck * abs(a - b) for ck, a, b in zip(c, fp, fq))
    rhs = g["kappa"] * max(ck * abs(p[n] - q[n]) for ck, n in zip(c, ("x0", "x1"))) \
        + g["rho_u"] * abs(p["u0"] - q["u0"]) + g["rho_w"] * abs(p["w0"] - q["w0"])
    assert lhs <= rhs + 1e-9


def test_nonlinear_splits_tighten_the_bound_and_stay_sound():
    # d/dx sin(x) cos(x) = cos(2x), sup 1 on [-1, 1]; unsplit, intervals give 1.71
    cls = make([("mul", call("sin", var("x0")), call("cos", var("x0")))], [var("x0")], ["x0"])
    loose = lipschitz(cls, [])["x0"]["x0"]
    splits, bounds = derive._search_splits(cls, [])
    assert loose > F(17, 10) and splits["x0"][0] == -1 and splits["x0"][-1] == 1
    assert 1 <= bounds["x0"]["x0"] < F(105, 100)
    assert bounds == lipschitz(cls, [], splits)   # what check recomputes from the hint


def test_affine_classes_are_never_split():
    cls = make([linear({"x0": F(1, 2)})], [var("x0")], ["x0"])
    assert derive._search_splits(cls, [])[0] == {}


def test_unbounded_derivative_is_refused_naming_class_expression_and_point():
    cls = make([call("sqrt", var("x0"))], [var("x0")], ["x0"], box=(0, 4))
    with pytest.raises(SpecError) as err:
        lipschitz(cls, [])
    e = err.value
    assert (e.key, e.cls, e.equation) == ("classes.c.dynamics.x0", "c", "(17)")
    assert "sqrt" in e.message and "x0 = 0" in e.message    # the function and the point
    cls = make([("div", num(1), var("x0"))], [var("x0")], ["x0"], box=(-1, 1))
    with pytest.raises(SpecError) as err:
        lipschitz(cls, [])
    e = err.value
    assert (e.key, e.cls, e.equation) == ("classes.c.dynamics.x0", "c", "(17)")
    assert "x0 = 0" in e.message                            # the point

"""The per-class forms of a parametric class give what binding gives.

`obligations._forms` evaluates a table row's coefficients without
binding its class; every obligation must come out exactly as the bound
class's interval proof makes it, for holding and failing designs alike.
"""

import subprocess
import sys
from fractions import Fraction as F
from pathlib import Path

import pytest

from certify.check import network, obligations
from certify.check.verify import check_payload
from certify.parameters.algorithm1 import design
from certify.spec import load_spec

ROOT = Path(__file__).resolve().parents[2]
GENERATE = ROOT / "examples" / "building" / "generate.py"


@pytest.fixture(scope="module")
def building(tmp_path_factory):
    out = tmp_path_factory.mktemp("forms")
    subprocess.run([sys.executable, str(GENERATE), "--rooms", "60", "--seed", "7", "--out",
                    str(out)], check=True)
    net = load_spec(out / "building.toml")
    return net, design(net, 1).payload()


def _all(payload, quotient):
    return {o.id: (o.holds, o.reason, o.values) for o in obligations.discharge(payload, quotient)}


def test_forms_exist_for_the_building_classes(building):
    net, _ = building
    assert all(obligations._forms(c, {}) for c in net.classes.values())


@pytest.mark.parametrize("edit", [None, "kappa", "rho_w"])
def test_forms_and_binding_agree(building, monkeypatch, edit):
    net, payload = building
    q = net.quotient()
    cls = net.classes["room6"]
    kept = cls.gains
    if edit:   # a gain that no longer dominates: the same failures both ways
        gains = dict(cls.gains, **{edit: ("mul", ("num", F(1, 100)), ("var", "r"))})
        object.__setattr__(cls, "gains", gains)
        network._BOUND.clear()
    try:
        fast = _all(payload, q)
        monkeypatch.setattr(obligations, "_forms", lambda cls, cache: None)
        slow = _all(payload, q)
    finally:   # the network is the module's: leave it as it was
        object.__setattr__(cls, "gains", kept)
        network._BOUND.clear()
    assert fast == slow
    holds = {h for h, _, _ in fast.values()}
    assert holds == ({True} if edit is None else {True, False})
    assert len(fast) > 10 * 60 // 2


@pytest.mark.parametrize("edit", ["thirds", "output"])
def test_forms_with_fractional_coefficients_agree_with_binding(building, monkeypatch, edit):
    """Coefficients over several denominators: the integer sums match binding's."""
    net, payload = building
    q = net.quotient()
    cls = net.classes["room6"]
    kept = cls.dynamics, cls.output_map
    if edit == "thirds":   # each coefficient over 3, and u's over 21: lcm 21, not 1
        (f,) = cls.dynamics
        f = ("add", ("div", f, ("num", F(3))), ("mul", ("num", F(2, 7)), ("var", "u")))
        object.__setattr__(cls, "dynamics", (f,))
    else:                  # a coefficient without parameters, 3/4 (the (c, None) form)
        object.__setattr__(cls, "output_map", (("mul", ("num", F(3, 4)), ("var", "T")),))
    network._BOUND.clear()
    try:
        assert obligations._forms(cls, {})[2] == (21 if edit == "thirds" else 4)
        fast = _all(payload, q)
        monkeypatch.setattr(obligations, "_forms", lambda cls, cache: None)
        assert fast == _all(payload, q)
    finally:
        object.__setattr__(cls, "dynamics", kept[0])
        object.__setattr__(cls, "output_map", kept[1])
        network._BOUND.clear()
    dom = [v for k, (h, _, v) in fast.items() if k.startswith("gains_dominate_dynamics:room6")]
    assert dom and all((v["kappa needs"] < v["kappa"]) == (edit == "thirds") for v in dom)
    assert all((v["ell needs"] == F(3, 4)) == (edit == "output") for v in dom)


def test_form_refuses_what_it_cannot_evaluate():
    x, a, b = ("var", "x"), ("var", "a"), ("var", "b")
    assert obligations._form(("mul", a, x), ("x",), ("a",)) == {("x", "a"): 1}
    assert obligations._form(("mul", x, x), ("x",), ()) is None          # not affine
    # a*b*x: its coefficient is not affine in the parameters; a*b alone is a constant
    assert obligations._form(("mul", ("mul", a, b), x), ("x",), ("a", "b")) is None
    assert obligations._form(("mul", x, ("mul", a, b)), ("x",), ("a", "b")) is None
    assert obligations._form(("mul", ("mul", a, x), b), ("x",), ("a", "b")) is None
    assert obligations._form(("mul", a, b), ("x",), ("a", "b")) == {(None, "?"): 1}
    assert obligations._form(("add", ("mul", a, b), x), ("x",), ("a", "b")) == {
        (None, "?"): 1, ("x", None): 1}
    assert obligations._form(("div", x, a), ("x",), ("a",)) is None     # by a parameter
    assert obligations._form(("div", x, ("num", F(2))), ("x",), ()) == {("x", None): F(1, 2)}
    assert obligations._form(("call", "abs", (x,)), ("x",), ()) is None


def test_form_negates_and_adds_like_terms():
    x, a = ("var", "x"), ("var", "a")
    assert obligations._form(("neg", ("mul", a, x)), ("x",), ("a",)) == {("x", "a"): -1}
    ax = ("mul", a, x)
    assert obligations._form(("add", ax, ("mul", ("num", F(2)), ax)), ("x",), ("a",)) == {
        ("x", "a"): 3}
    assert obligations._form(("sub", x, ("neg", x)), ("x",), ()) == {("x", None): 2}
    assert obligations._form(("sub", ax, ax), ("x",), ("a",)) == {("x", "a"): 0}

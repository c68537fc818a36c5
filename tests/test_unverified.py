"""Unverified is not valid: the issue's three exit-0 lies now fail."""

import importlib.util
from pathlib import Path

import pytest

from certify.check import verify
from certify.check.errors import DesignError
from certify.check.network import load_network
from certify.parameters.algorithm1 import design
from certify.explain import detail

ROOT = Path(__file__).resolve().parents[1]
_spec = importlib.util.spec_from_file_location("certbuild", ROOT / "tests/data/certificates/build.py")
build = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(build)
PUB = build.public_pem("signer")


def _verdict(edit):
    p = build.case_study_payload()
    edit(p["network"]["classes"]["odd"])
    p["network_sha256"] = build.network_sha256(p["network"])
    return verify.check_certificate(build.sign(p), PUB)


def _obligation(verdict, oid):
    return next(o for o in verdict.obligations if o.id == oid)


def test_a_false_kappa_behind_zero_times_x_squared_fails():
    def edit(cls):
        cls["dynamics"]["x"] += " + 0*x*x"
        cls["gains"]["kappa"] = "1/100*r"
    v = _verdict(edit)
    ob = _obligation(v, "gains_dominate_dynamics:odd")
    assert not v.valid and ob.holds is False
    assert "kappa = 1/100*r but 17/30*r (|A|_inf) is needed" in detail(ob)


def test_false_gains_behind_abs_of_the_difference_fail():
    def edit(cls):
        cls["lyapunov"] = "abs(x - x')"
        cls["gains"]["rho_u"] = "r"
    v = _verdict(edit)
    ob = _obligation(v, "gains_dominate_dynamics:odd")
    assert not v.valid and ob.holds is False and "rho_u = 1*r but 5*r (|B|_inf) is needed" in detail(ob)


@pytest.mark.parametrize("where, text, named", [
    ("dynamics", "17/30*x + 3/20*w1 + 3/20*w2 + 5*u + x/0", "x+ is "),
    ("dynamics", "17/30*x + 3/20*w1 + 3/20*w2 + 5*u + 1/(x - 1)", "x+ is "),   # 1 is in X = [0, 50]
    ("output_map", "x/(x - 20)", "y is "),
])
def test_dynamics_undefined_on_the_sets_fail_in_check_and_design(where, text, named):
    def edit(cls):
        cls[where][next(iter(cls[where]))] = text
    v = _verdict(edit)
    bad = [o for o in v.obligations if o.holds is False]
    # issue 12: the proof of (16)-(18) needs the derivatives there too, and fails with them
    assert not v.valid and bad and {o.kind for o in bad} <= {"grid_span", "gains_dominate_dynamics"}
    assert any(detail(o).startswith(named) and "undefined on X x U x W" in detail(o) for o in bad)
    net = build.case_study_payload()["network"]
    edit(net["classes"]["odd"])
    with pytest.raises(DesignError) as info:
        design(load_network(net), "4/5")
    assert info.value.cls == "odd" and info.value.equation == "(1)"
    assert info.value.message.startswith(named) or "in-neighbour" in info.value.message


def test_a_divisor_away_from_zero_is_defined():
    def edit(cls):
        cls["dynamics"]["x"] = "17/30*x + 3/20*w1 + 3/20*w2 + 5*u + 0*x/(x + 1)"
    v = _verdict(edit)
    assert all(o.holds is not False for o in v.obligations if o.kind == "grid_span")

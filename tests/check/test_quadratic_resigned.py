"""Re-signed lies against a quadratic V are refused, naming (16)–(18)."""

import copy
from fractions import Fraction as F
from functools import lru_cache
from pathlib import Path

import pytest

from certify import api
from certify.check import verify
from certify.explain import describe
from certify.spec import load_spec
from tests.helpers import build

ROOT = Path(__file__).resolve().parents[2]
PUB = build.public_pem("signer")
GD = "gains_dominate_dynamics"


@lru_cache(maxsize=1)
def _platoon():
    return api.design(load_spec(ROOT / "examples/platoon/network.toml"), "1/2").payload()


def _resigned(edit):
    """Edit the follower class, re-hash, sign with the test key, check."""
    p = copy.deepcopy(_platoon())
    edit(p["network"]["classes"]["follower"])
    p["network_sha256"] = build.network_sha256(p["network"])
    return verify.check_certificate(build.sign(p), PUB)


def _failed(verdict):
    return {o.id: o for o in verdict.obligations if o.holds is not True}


def test_the_untampered_platoon_certificate_is_valid_with_a_quadratic_v():
    v = _resigned(lambda c: None)
    assert v.valid
    assert v.network.classes["follower"].lyapunov["kind"] == "quadratic"


def _set_p(i, j, value):
    def edit(cls):
        cls["lyapunov"]["P"][i][j] = value
        cls["lyapunov"]["P"][j][i] = value
    return edit


@pytest.mark.parametrize("edit, failed, equations", [
    # a changed diagonal entry of P: κ²P − AᵀPA and P − ψ̲²I lose their LDLᵀ
    (_set_p(0, 0, "10"), {"kappa", "psi_lower"}, {"(16)–(18)"}),
    # a changed off-diagonal entry (kept symmetric): κ²P − AᵀPA has a zero pivot
    (_set_p(0, 1, "3"), {"kappa"}, {"(16)–(18)"}),
    # κ below what P proves
    (lambda c: c["gains"].__setitem__("kappa", "(43/50)*r"), {"kappa"}, {"(16)–(18)"}),
    # ρ_w below the vertex maximum of EᵀPE
    (lambda c: c["gains"].__setitem__("rho_w", "(3/100)*r"), {"rho_w"}, {"(16)–(18)"}),
])
def test_a_resigned_lie_names_the_gain_and_its_equation(edit, failed, equations):
    v = _resigned(edit)
    bad = _failed(v)
    assert not v.valid
    assert set(bad) == {f"{GD}:follower.{g}" for g in failed}
    assert {o.kind for o in bad.values()} == {GD}
    assert {o.equation for o in bad.values()} == equations
    assert all(o.holds is False for o in bad.values())
    for o in bad.values():
        assert o.equation in describe(o)


def test_a_smaller_rho_w_carries_the_bound_p_proves():
    o = _failed(_resigned(lambda c: c["gains"].__setitem__("rho_w", "(3/100)*r")))[
        f"{GD}:follower.rho_w"]
    assert o.values["rho_w"] == F(3, 100) and o.values["rho_w needs"] > F(3, 100)
    assert o.values["rho_w needs"] <= F(7751, 200000)   # the derived ρ_w is proven


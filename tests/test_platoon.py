"""The platoon example: no ∞-norm V works, the spec's quadratic V does."""

import dataclasses
import importlib.util
from fractions import Fraction as F
from pathlib import Path

from certify.check.gains import coefficients
from certify.check.quadratic import prove
from certify.parameters.quadratic import derive

ROOT = Path(__file__).resolve().parents[1]
_spec = importlib.util.spec_from_file_location("platoon_kappa", ROOT / "examples/platoon/kappa.py")
kappa = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(kappa)


def test_figures_every_inf_norm_kappa_exceeds_one_and_the_quadratic_is_below():
    figs = kappa.figures()
    assert set(figs) == {"follower", "leader"}
    assert figs["follower"]["inf_norm"] == "9/8" and figs["leader"]["inf_norm"] == "11/10"
    for f in figs.values():
        assert f["perron_above_1"] and f["weighted_inf_norm"] > 1
        assert f["quadratic_proven"] and F(f["quadratic"]) < 1
        assert f["spectral_radius"] <= f["quadratic_float"] <= f["spectral_radius"] + 0.001
    assert abs(figs["follower"]["weighted_inf_norm"] - (1.7 + 0.26 ** 0.5) / 2) < 1e-12
    assert figs["follower"]["edge_gain_22"] < 0.3


def test_the_spec_gains_are_proven_and_a_changed_P_or_smaller_kappa_is_refused():
    network, Ps = kappa.load()
    cls = network.classes["follower"]
    c, _ = coefficients(cls)
    assert all(o.holds for o in prove(cls, Ps["follower"], c))
    lie = dataclasses.replace(c, kappa=c.kappa - F(1, 1000))
    assert [o.id for o in prove(cls, Ps["follower"], lie) if not o.holds] == \
        ["gains_dominate_dynamics:follower.kappa"]
    P = [list(r) for r in Ps["follower"]]
    P[1][1] -= F(1, 10)
    bad = [o.id for o in prove(cls, tuple(map(tuple, P)), c) if not o.holds]
    assert "gains_dominate_dynamics:follower.kappa" in bad


def test_the_spec_holds_what_the_deriver_gives():
    network, Ps = kappa.load()
    for name, cls in network.classes.items():
        r = derive(cls)
        c, _ = coefficients(cls)
        assert r.reason is None
        # the same P and gains up to solver noise; the spec's are proven above
        assert abs(r.gains["kappa"] - c.kappa) < F(1, 10 ** 4)
        assert all(abs(a - b) < F(1, 100) for ra, rb in zip(r.P, Ps[name]) for a, b in zip(ra, rb))

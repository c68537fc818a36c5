"""`lyapunov.prove` with bounds the caller proved, and a subject of its own.

A parametric class's derivatives are its coefficients (certify.check.
obligations), so the caller passes the slopes they need (sums of their
absolute values) and the node's label; the comparison of each gain with
the slope it needs is then the one `prove` makes for every ∞-norm class.
"""

from pathlib import Path

import pytest

from certify.check import interval, lyapunov
from certify.check.gains import coefficients
from certify.parameters.boxes import internal_box
from certify.spec import load_spec

CASE = Path(__file__).resolve().parents[2] / "examples" / "road_traffic" / "network.toml"


@pytest.fixture(scope="module")
def odd():
    net = load_spec(CASE)
    cls = net.classes["odd"]
    return cls, coefficients(cls)[0], internal_box(net, "odd")


def test_given_needs_are_the_ones_compared(odd):
    cls, coef, W = odd
    needs = lyapunov._needs(cls, interval.lipschitz(cls, W))
    (own,), (given,) = lyapunov.prove(cls, coef, W), lyapunov.prove(cls, coef, W, needs)
    assert own.holds is True and given == own
    doubled = {g: 2 * v for g, v in needs.items()}
    (ob,) = lyapunov.prove(cls, coef, W, doubled)
    assert ob.holds is False
    assert ob.values["kappa needs"] == 2 * own.values["kappa needs"] > coef.kappa


def test_the_subject_defaults_to_the_class_name(odd):
    cls, coef, W = odd
    assert lyapunov.prove(cls, coef, W)[0].id == "gains_dominate_dynamics:odd"
    assert lyapunov.prove(cls, coef, W, name="odd[r1]")[0].id == "gains_dominate_dynamics:odd[r1]"

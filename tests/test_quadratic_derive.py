"""The search side's quadratic V: bisection, SDP, rounding, exact gains."""

import math
from fractions import Fraction as F

import numpy as np
from hypothesis import example, given, settings, strategies as st

from certify.check.gains import Coefficients
from certify.check.quadratic import prove
from certify.parameters.quadratic import affine_matrices, derive
from tests.check.test_quadratic import make_class

PLATOON = {"p": "p + 1/10*v", "v": "-17/40*p + 7/10*v + 1/40*w + 1/10*u"}


def test_scalar_case_study_class_gets_the_hand_derived_gains_exactly():
    cls = make_class({"x": "17/30*x + 3/20*w1 + 3/20*w2 + 5*u"}, inputs=["u"],
                     internal=["w1", "w2"])
    r = derive(cls)
    assert r.reason is None and r.P == ((F(1),),)
    assert r.gains == {"psi_lower": 1, "psi_upper": 1, "kappa": F(17, 30), "rho_w": F(3, 10),
                       "rho_u": 5, "gamma_hat": 1, "ell": 1}


def test_platoon_class_kappa_below_one_where_every_inf_norm_exceeds_one():
    cls = make_class(PLATOON, inputs=["u"], internal=["w"])
    (A, *_), _ = affine_matrices(cls)
    Af = np.array(A, float)
    perron = max(abs(np.linalg.eigvals(abs(Af))))
    radius = max(abs(np.linalg.eigvals(Af)))
    assert perron > 1.1 and radius < 0.87
    r = derive(cls)
    assert r.reason is None
    assert all(o.holds for o in prove(cls, r.P, Coefficients(**r.gains)))
    # no P can prove less than the spectral radius; the margin costs little
    assert radius - 1e-9 <= r.gains["kappa"] <= radius + 0.01
    assert abs(r.kappa_float - radius) < 1e-3
    # the small-gain ratio of the chain (22) is well below 1
    gamma = r.gains["rho_w"] * r.gains["ell"] / r.gains["psi_lower"] / (1 - r.gains["kappa"])
    assert gamma < F(3, 10)


def test_no_quadratic_V_reasons():
    r = derive(make_class({"x": "11/10*x"}))
    assert r.P is None and r.gains is None and r.reason == "best kappa 1.1 >= 1"
    assert abs(r.kappa_float - 1.1) < 1e-6
    r = derive(make_class({"x": "x*x/2 + w"}, internal=["w"]))
    assert (r.P, r.reason, r.kappa_float) == (None, "dynamics not affine in (x, u, w)", None)
    r = derive(make_class({"x": "x/2"}, outputs={"y": "abs(x)"}))
    assert r.reason == "output map not affine in x"


entries = st.fractions(min_value=-1, max_value=1, max_denominator=8)


@settings(max_examples=8)
@given(st.lists(entries, min_size=4, max_size=4), st.lists(entries, min_size=2, max_size=2),
       st.randoms(use_true_random=False))
@example([F(1), F(1, 8), F(-1, 2), F(1, 2)], [F(0), F(1, 4)], None)
def test_derived_gains_bound_sampled_pairs(a, e, rnd):
    dyn = {"x1": f"{a[0]}*x1 + {a[1]}*x2 + {e[0]}*w", "x2": f"{a[2]}*x1 + {a[3]}*x2 + {e[1]}*w"}
    cls = make_class(dyn, internal=["w"])
    r = derive(cls)
    radius = max(abs(np.linalg.eigvals(np.array([[a[0], a[1]], [a[2], a[3]]], float))))
    if r.P is None:
        assert radius > 0.99 and "kappa" in r.reason
        return
    P, g = np.array(r.P, float), {k: float(v) for k, v in r.gains.items()}
    A, E = np.array([[a[0], a[1]], [a[2], a[3]]], float), np.array([[e[0]], [e[1]]], float)

    def V(d):
        return math.sqrt(d @ P @ d)
    rng = np.random.default_rng(0 if rnd is None else rnd.randrange(9999))
    for _ in range(50):
        d, dw = rng.uniform(-1, 1, 2), rng.uniform(-1, 1, 1)
        lhs = V(A @ d + E @ dw)
        assert lhs <= g["kappa"] * V(d) + g["rho_w"] * abs(dw[0]) + 1e-9   # (17)
        assert g["psi_lower"] * max(abs(d)) <= V(d) + 1e-9 <= g["psi_upper"] * max(abs(d)) + 2e-9


def test_gains_for_a_given_P_are_the_tightest_the_kernel_accepts():
    from certify.parameters.quadratic import gains_for
    cls = make_class({"x1": "x2", "x2": "0*x1"})   # k^2 P - A^T P A = diag(k^2, 4k^2 - 1)
    P = ((F(1), F(0)), (F(0), F(4)))
    g, why = gains_for(cls, P)
    assert why is None and g["kappa"] == F(1, 2) and g["psi_lower"] == 1
    assert g["psi_upper"] == g["gamma_hat"] and g["psi_upper"] ** 2 >= 5
    assert g["psi_upper"] - F(1, 10 ** 6) < 5 ** 0.5   # rounded up by one step at most
    lower = Coefficients(**{**g, "kappa": g["kappa"] - F(1, 10 ** 6)})
    assert not [o for o in prove(cls, P, lower) if o.id.endswith("kappa")][0].holds
    assert gains_for(cls, ((F(1), F(0)), (F(0), F(-1))))[1] == "P is not positive definite"

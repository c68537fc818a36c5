"""explain names what a gain must dominate for the class's V and dynamics."""

from certify.explain import describe, detail
from tests.helpers import example_verdict

GD = "gains_dominate_dynamics"
_verdict = example_verdict


def _gd(v, ident):
    return next(o for o in v.obligations if o.id == f"{GD}:{ident}")


def test_affine_inf_norm_keeps_the_matrix_norms():
    v = _verdict("road_traffic", "4/5", "1/10")
    text = detail(_gd(v, "odd"), v.quotient)
    assert "kappa = 17/30*r >= 17/30*r (|A|_inf)" in text and "(|D|_inf)" in text


def test_a_bilinear_class_names_the_derivative_bounds():
    v = _verdict("rooms", 1, "1/200", "1/200")
    text = detail(_gd(v, "room"), v.quotient)
    assert "kappa = 289/500*r >= 289/500*r (sup |∂f/∂x|_inf on X×U×W)" in text
    assert "rho_u = 51/20*r >= 51/20*r (sup |∂f/∂u|_inf on X×U×W)" in text
    assert "|A|_inf" not in text and "|B|_inf" not in text
    # without the quotient the class is unknown: the affine names stay
    assert "(|A|_inf)" in detail(_gd(v, "room"))


def test_a_quadratic_v_names_the_vertex_maxima():
    v = _verdict("platoon", "1/2")
    text = describe(_gd(v, "follower.rho_w"), v.quotient)
    assert "(√ of the vertex max of DᵀPD)" in text and text.startswith("(16)–(18) holds")
    assert "√ of the vertex max of P" in detail(_gd(v, "follower.psi_upper"), v.quotient)


def test_a_weighted_v_names_the_weights():
    v = _verdict("oscillators", "1/2", "1/100", "1/100")
    text = detail(_gd(v, "cell"), v.quotient)
    assert "(max_k c_k Σ_j sup|∂f_k/∂x_j|/c_j)" in text and "(the largest weight)" in text

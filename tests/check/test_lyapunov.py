"""The kernel proves (16)–(18) for the inf-norm kinds; re-signed lies fail."""

import copy
import sys
from fractions import Fraction as F
from pathlib import Path

import pytest

from certify.check import interval, lyapunov, verify
from certify.check.errors import FormatError, SpecError
from certify.check.gains import coefficients
from certify.check.network import GAIN_NAMES, load_network
from certify.parameters.boxes import internal_box
from certify.spec import load_spec
from tests.helpers import build
from tests.test_fuzz_spec import CASE as CASE_SPEC

ROOT = Path(__file__).resolve().parents[2]
PUB = build.public_pem("signer")
GD = "gains_dominate_dynamics:odd"
ODD = ("odd", "even")


def _check(only=("odd", "even", "single"), **edits):
    """Check the re-signed case study after setting keys of its classes."""
    p = build.case_study_payload()
    for cls in (p["network"]["classes"][c] for c in only):
        for key, value in edits.items():
            if key in GAIN_NAMES:
                cls["gains"][key] = value
            else:
                cls[key] = value
    p["network_sha256"] = build.network_sha256(p["network"])
    return {o.id: o for o in verify.check_certificate(build.sign(p), PUB).obligations}


def test_the_case_study_gains_are_proven_with_the_bound_each_needs():
    ob = _check()[GD]
    assert ob.holds is True and ob.equation == "(16)–(18)"
    assert (ob.values["kappa needs"], ob.values["rho_w needs"], ob.values["rho_u needs"]) == \
        (F(17, 30), F(3, 10), 5)


@pytest.mark.parametrize("gain, value, need", [("kappa", "1/2*r", F(17, 30)),
                                               ("rho_w", "1/4*r", F(3, 10))])
def test_a_smaller_kappa_or_rho_w_is_refused_with_the_proven_bound(gain, value, need):
    ob = _check(**{gain: value})[GD]
    assert ob.holds is False and ob.values[f"{gain} needs"] == need


def test_a_weighted_v_needs_psi_upper_and_gamma_hat_at_least_the_largest_weight():
    lyap = {"kind": "weighted_inf_norm", "weights": {"x": "2"}}
    ob = _check(lyapunov=lyap)[GD]
    assert ob.holds is False and ob.values["psi_upper needs"] == 2
    ob = _check(lyapunov=lyap, psi_upper="2*r", gamma_hat="2*r")[GD]
    assert ob.holds is False and ob.values["rho_w needs"] == F(3, 5)   # c_k times the row
    ob = _check(lyapunov=lyap, psi_upper="2*r", gamma_hat="2*r", rho_w="3/5*r", rho_u="10*r")[GD]
    assert ob.holds is True and ob.values["kappa needs"] == F(17, 30)


@pytest.mark.parametrize("points", [["0", "20", "40"], ["10", "50"], ["0", "30", "20", "50"]])
def test_a_cover_with_a_gap_is_refused(points):
    ob = _check(proof={"splits": {"x": points}})[GD]
    assert ob.holds is False and ob.reason.startswith("the cover has a gap")


def test_a_cover_that_covers_is_proven():
    assert _check(proof={"splits": {"x": ["0", "25", "50"], "u": ["0", "1/2", "1"]}})[GD].holds


def test_nonlinear_dynamics_are_proven_not_left_unverified():
    dyn = {"x": "17/30*x + 3/20*w1 + 3/20*w2 + 5*u + 1/100*sin(x)"}
    assert _check(ODD, dynamics=dyn)[GD].holds is False           # kappa 17/30 < 17/30 + 1/100
    ob = _check(ODD, dynamics=dyn, kappa="577/1000*r")[GD]
    assert ob.holds is True and F(17, 30) < ob.values["kappa needs"] <= F(577, 1000)


def test_an_unbounded_derivative_fails_naming_the_map_and_a_point():
    ob = _check(ODD, dynamics={"x": "17/30*x + 3/20*w1 + 3/20*w2 + 5*u + sqrt(x)"})[GD]
    assert ob.holds is False
    assert ob.reason == ("sqrt has an unbounded derivative where its argument reaches 0 in "
                         "dynamics.x, near x = 0, u = 0, w1 = 0, w2 = 0")
    # At the other end of X = [0, 50] the bisection finds the other end.
    ob = _check(ODD, dynamics={"x": "17/30*x + 3/20*w1 + 3/20*w2 + 5*u + sqrt(50 - x)"})[GD]
    assert ob.holds is False and ob.reason.endswith(", near x = 50, u = 0, w1 = 0, w2 = 0")
    # Inside X: bisection closes in on x = 40 (1275/32 = 39.84...), not an end of X.
    ob = _check(ODD, dynamics={"x": "17/30*x + 3/20*w1 + 3/20*w2 + 5*u + "
                                    "1/100*sqrt(abs(x - 40))"})[GD]
    assert ob.holds is False and ", near x = 1275/32, u = 0," in ob.reason


def test_a_quadratic_v_goes_to_its_prover():
    # P = [[1]] is the case study's |x - x'|: every gain proven, one obligation each.
    obs = _check(lyapunov={"kind": "quadratic", "P": [["1"]]})
    mine = {k: o for k, o in obs.items() if k.startswith(GD + ".")}
    assert set(mine) == {f"{GD}.{g}" for g in ("psi_lower", "psi_upper", "kappa", "rho_w",
                                               "rho_u", "gamma_hat", "ell")}
    assert all(o.holds is True for o in mine.values())
    assert _check(lyapunov={"kind": "quadratic", "P": [["1"]]}, kappa="1/2*r")[
        f"{GD}.kappa"].holds is False


def _class(**changes):
    net = build.case_study_payload()["network"]
    net["classes"]["odd"].update(changes)
    return net


@pytest.mark.parametrize("changes, key, value", [
    ({"lyapunov": {"kind": "euclid"}}, "lyapunov.kind", None),
    ({"lyapunov": {"kind": "weighted_inf_norm", "weights": {"x": "0"}}}, "lyapunov.weights",
     ["0"]),
    ({"lyapunov": {"kind": "weighted_inf_norm", "weights": {"y": "1"}}}, "lyapunov.weights",
     ["y"]),
    ({"lyapunov": {"kind": "quadratic", "P": [["1", "2"]]}}, "lyapunov.P", "['1', '2']"),
    ({"lyapunov": {"kind": "quadratic", "P": [["1"], ["1"]]}}, "lyapunov.P", "[['1'], ['1']]"),
    ({"lyapunov": {"kind": "quadratic", "P": [[]]}}, "lyapunov.P", None),
    # kind auto with gains: refused by certify.spec, and by the proof in a certificate
    # (tests/test_spec.py, tests/test_kernel_loaders.py)
    ({"proof": {"splits": {"z": ["0", "1"]}}}, "proof.splits", None),
    ({"lyapunov": {"kind": "quadratic", "P": [["1"]]}, "proof": {"splits": {}}}, "proof", None),
])
def test_bad_lyapunov_tables_and_proofs_are_refused_by_name(changes, key, value):
    with pytest.raises(SpecError) as err:
        load_network(_class(**changes))
    assert (err.value.cls, err.value.key, err.value.value) == ("odd", f"classes.odd.{key}", value)
    named = {"lyapunov.kind": "'euclid'", "proof.splits": "'z'"}.get(key)
    assert named is None or named in err.value.message   # an unknown name is quoted
def test_a_class_without_gains_loads_for_the_spec_side_to_derive():
    net = _class()
    del net["classes"]["odd"]["gains"]
    cls = load_network(net).classes["odd"]
    assert cls.gains is None and cls.lyapunov == "inf_norm"
    del net["classes"]["odd"]["lyapunov"]
    assert load_network(net).classes["odd"].lyapunov == {"kind": "auto"}


def test_a_certificate_without_gains_is_refused_before_any_obligation():
    p = build.case_study_payload()
    del p["network"]["classes"]["odd"]["gains"]
    p["network_sha256"] = build.network_sha256(p["network"])
    with pytest.raises(FormatError, match="must carry every class's gains") as err:
        verify.check_certificate(build.sign(p), PUB)
    assert (err.value.key, err.value.fix) == ("classes.odd.gains", "design it again")


def test_lyapunov_tables_are_read_with_their_class_and_written_back_as_given():
    # An extra key in a lyapunov table is blamed on the class too.
    with pytest.raises(SpecError) as err:
        load_network(_class(lyapunov={"kind": "auto", "extra": 1}))
    assert (err.value.key, err.value.cls) == ("classes.odd.lyapunov", "odd")
    # A P that is not symmetric breaks (16), whose V it is.
    with pytest.raises(SpecError) as err:
        load_network(_class(lyapunov={"kind": "quadratic", "P": [[]]}))
    assert (err.value.key, err.value.equation) == ("classes.odd.lyapunov.P", "(16)")
    # The written form keeps the kind (spec.normalize writes it back).
    net = _class(lyapunov={"kind": "quadratic", "P": [["1"]]})
    del net["classes"]["odd"]["gains"]
    cls = load_network(net).classes["odd"]
    assert cls.lyapunov_given == {"kind": "quadratic", "P": ((1,),)} == cls.lyapunov
    # An unknown split variable: the fix lists the names a split may use.
    with pytest.raises(SpecError) as err:
        load_network(_class(proof={"splits": {"z": ["0", "1"]}}))
    assert err.value.fix == f"split only {['x', 'u', 'w1', 'w2']}"   # states, inputs, internal


def test_a_negative_derivative_counts_by_its_size():
    # x+ = -17/30 x + ... + sin(x)/100: |df/dx| <= 17/30 + 1/100 though df/dx < 0.
    dyn = {"x": "-17/30*x + 3/20*w1 + 3/20*w2 + 5*u + 1/100*sin(x)"}
    assert _check(ODD, dynamics=dyn)[GD].holds is False
    ob = _check(ODD, dynamics=dyn, kappa="577/1000*r")[GD]
    assert ob.holds is True and F(17, 30) < ob.values["kappa needs"] <= F(577, 1000)


def test_a_class_of_kind_auto_is_not_proven_in_a_certificate():
    from certify.check import lyapunov
    from certify.check.gains import Coefficients
    net = _class(lyapunov={"kind": "auto"})
    del net["classes"]["odd"]["gains"]
    cls = load_network(net).classes["odd"]
    one = dict.fromkeys(("psi_lower", "psi_upper", "kappa", "rho_w", "rho_u", "gamma_hat",
                         "ell"), F(1))
    (ob,) = lyapunov.prove(cls, Coefficients(**one), ((F(0), F(50)), (F(0), F(50))))
    assert (ob.id, ob.holds) == (GD, False)
    assert ob.reason == "lyapunov kind auto is for specs; a certificate names the kind"


@pytest.mark.parametrize("v", ["abs(2*x - x')", "abs(x^2 - x')", "abs(x - 2*x')"])
def test_an_abs_of_a_difference_of_other_terms_is_not_the_inf_norm(v):
    # Only abs(s - s') of a state and its primed copy is the inf-norm; a scaled
    # term on either side is another V, which the kernel refuses (it was unverified).
    with pytest.raises(FormatError) as info:
        _check(lyapunov=v)
    assert info.value.key.endswith(".lyapunov") and info.value.value == v


# `lyapunov.prove` with bounds the caller proved, and a subject of its own. A
# parametric class's derivatives are its coefficients (certify.check.
# obligations), so the caller passes the slopes they need (sums of their
# absolute values) and the node's label; the comparison of each gain with the
# slope it needs is then the one `prove` makes for every ∞-norm class.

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


def test_the_inf_norm_written_as_a_kind_table_reads_as_inf_norm():
    """``{kind = "inf_norm"}`` is the kind "inf_norm" itself, as written and as parsed.

    The parsed form decides the parametric fast path (`_make_forms` wants
    ``"inf_norm"``) and whether proof splits are allowed.
    """
    assert lyapunov.read_lyapunov({"kind": "inf_norm"}, "classes.c.lyapunov", "c", ("x",)) == \
        ("inf_norm", {"kind": "inf_norm"})
    assert lyapunov.read_lyapunov({"kind": "weighted_inf_norm", "weights": {"x": "2"}},
                                  "classes.c.lyapunov", "c", ("x",)) == \
        ({"kind": "weighted_inf_norm", "weights": (F(2),)},
         {"kind": "weighted_inf_norm", "weights": {"x": F(2)}})


def test_a_class_with_gains_and_no_v_is_the_inf_norm_and_without_gains_auto():
    spec = copy.deepcopy(CASE_SPEC)
    del spec["classes"]["odd"]["lyapunov"]
    assert load_network(spec).classes["odd"].lyapunov == "inf_norm"
    del spec["classes"]["odd"]["gains"]
    assert load_network(spec).classes["odd"].lyapunov == {"kind": "auto"}

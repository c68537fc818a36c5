"""check_certificate: known-bad files, round trip, mutation property."""

import hashlib
import importlib.util
import json
import sys
from fractions import Fraction as F
from pathlib import Path

import pytest
import rfc8785
from hypothesis import example, given, strategies as st

from certify.explain import describe, detail
from certify.check.errors import FormatError
from certify.check.verify import Verdict, check_certificate, read_file

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "tests/data/certificates"
_spec = importlib.util.spec_from_file_location("certbuild", DATA / "build.py")
build = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(build)
MANIFEST = json.loads((DATA / "expected.json").read_text(encoding="utf-8"))
SIGNER_PUB = build.public_pem("signer")


def outcome(cert, pub):
    """Return (exit code, text) as `certify check` would decide them."""
    try:
        v = check_certificate(cert, pub)
    except FormatError as err:
        return 2, str(err)
    text = "VALID" if v.valid else "\n".join([*v.problems, *(describe(o, v.quotient) for o in v.failed)])
    return (0 if v.valid else 1), text


def test_committed_files_are_a_fresh_build():
    for name, data in build.build().items():
        assert (DATA / name).read_bytes() == data, f"{name} is stale: rerun build.py"


@pytest.mark.parametrize("case", sorted(MANIFEST))
def test_known_certificates(case):
    e = MANIFEST[case]
    code, text = outcome((DATA / e["file"]).read_bytes(), (DATA / e["pub"]).read_bytes())
    assert code == e["exit"], text
    assert e["says"] in text


def test_every_lie_is_rejected_for_exactly_its_equation():
    lies = {"eta_x_one_fifth.cert": {"(19)"}, "varpi_too_small.cert": {"(19)"},
            "vartheta_too_small.cert": {"(14)"}, "lambda_too_small.cert": {"(26)"},
            "epsilon_too_small.cert": {"(8)"}, "kappa_below_dynamics.cert": {"(16)–(18)"}}
    for name, equations in lies.items():
        v = check_certificate((DATA / name).read_bytes(), build.public_pem("liar"))
        assert {o.equation for o in v.failed} == equations, name


def test_verdict_of_the_good_certificate():
    v = check_certificate((DATA / "good.cert").read_bytes(), SIGNER_PUB)
    assert isinstance(v, Verdict) and v.valid and not v.unverified and not v.problems
    body = rfc8785.dumps(build.case_study_payload())
    assert v.payload_sha256 == hashlib.sha256(body).hexdigest()
    assert v.payload == build.case_study_payload()
    assert len(v.obligations) == 103


def test_bad_signature_gives_no_payload():
    v = check_certificate((DATA / "tampered.cert").read_bytes(), SIGNER_PUB)
    assert not v.valid and v.payload is None and v.obligations == ()


def test_unverified_claim_is_reported_and_is_not_valid():
    p = build.case_study_payload()
    p["network"]["classes"]["single"]["lyapunov"] = "2*abs(x - x')"
    p["network_sha256"] = build.network_sha256(p["network"])
    v = check_certificate(build.sign(p), SIGNER_PUB)
    assert not v.valid and v.unverified == ("gains_dominate_dynamics:single",) and not v.failed


def test_optimality_obligations_are_counted(monkeypatch):
    from types import ModuleType
    from certify.check.obligations import Obligation
    fake = ModuleType("certify.check.optimality")
    fake.check_optimality = lambda payload, quotient, params=None: [
        Obligation("optimality:precision", "optimality", "LP dual", False, "bound 1/2 < 3/4")]
    monkeypatch.setattr("certify.check.verify.optimality", fake)
    p = build.case_study_payload()
    p["optimality"] = {"objective": "precision"}
    v = check_certificate(build.sign(p), SIGNER_PUB)
    assert not v.valid and v.failed[-1].id == "optimality:precision"


def test_read_file_bounds_and_names_the_file(tmp_path):
    f = tmp_path / "c.cert"
    f.write_bytes(b"x" * 11)
    assert read_file(f, 11) == b"x" * 11
    with pytest.raises(FormatError, match="larger than 10 bytes"):
        read_file(f, 10)
    with pytest.raises(FormatError, match="cannot read"):
        read_file(tmp_path / "missing", 10)


def test_round_trip_design_sign_check(tmp_path):
    from certify.parameters.algorithm1 import design_payload
    from certify.signing import keygen, sign_payload
    from certify.spec import load_spec

    net = load_spec(ROOT / "examples/road_traffic/network.toml")
    payload = design_payload(net, F(4, 5), eta_x=F(1, 10), eta_u=F(0))
    key, pub = keygen(tmp_path)
    cert = sign_payload(payload, key)
    assert sign_payload(design_payload(net, F(4, 5), eta_x=F(1, 10), eta_u=F(0)), key) == cert
    v = check_certificate(cert, pub.read_bytes())
    assert v.valid, [describe(o) for o in v.failed] + list(v.problems)
    assert v.payload == json.loads(rfc8785.dumps(payload))
    by_id = {o.id: o for o in v.obligations}
    assert "1/10 <= 8/75" in detail(by_id["quantization:G3.odd"])
    assert "epsilon = 4/5 >= 4/5" in detail(by_id["accuracy:network"])
    # design's own claim of the same network, and another key, are both refused.
    assert not check_certificate(cert, build.public_pem("liar")).valid


# --- Mutate one rational, re-sign, compare with an independent recomputation.

def _paths(p):
    out = [("precision",), ("epsilon",)]
    for n, c in p["parameters"].items():
        out += [("parameters", n, k) for k in ("varpi", "vartheta", "eta_x", "eta_x_max", "eta_u")]
        out += [("parameters", n, "phi", j) for j in c["phi"]]
    for k, e in enumerate(p["small_gain"]):
        out += [("small_gain", k, "lambda")] + [("small_gain", k, "sigma", n) for n in e["sigma"]]
    return out


PATHS = _paths(build.case_study_payload())


def _get(p, path):
    for k in path:
        p = p[k]
    return p


def _recompute(p):
    """Decide validity of a case-study payload from the paper's formulas.

    Every class has κ = 17/30 r, ρ_w = 3/10 r, ρ_u = 5 r, ψ̲ = ψ̄ = γ̂ = ℓ = r,
    X = [0, 50], U = {0, 1}, so α̲⁻¹ = id and γ_ij = 9/13.
    """
    q = {n: {k: F(v) for k, v in c.items() if k != "phi"} | {"phi": {j: F(v) for j, v in c["phi"].items()}}
         for n, c in p["parameters"].items()}
    prec, eps = F(p["precision"]), F(p["epsilon"])
    ok = eps >= prec
    for n, c in q.items():
        rhs = F(13, 30) * c["varpi"] - F(3, 10) * c["vartheta"] - 5 * c["eta_u"]
        ok &= 0 < c["varpi"] <= prec and c["vartheta"] >= 0
        ok &= c["eta_x"] <= rhs and c["eta_x_max"] <= rhs
        ok &= 0 < c["eta_x"] <= 50 and 0 <= c["eta_u"] <= 1
        for j, phi in c["phi"].items():
            ok &= phi >= 0 and q[j]["varpi"] + phi <= c["vartheta"]
    for e in p["small_gain"]:
        lam, sigma = F(e["lambda"]), {n: F(v) for n, v in e["sigma"].items()}
        ok &= 0 < lam < 1 and all(s > 0 for s in sigma.values())
        for i in e["scc"]:
            for j in build.IN_NEIGHBOURS[i]:
                if j in sigma:
                    ok &= F(9, 13) * sigma[j] <= lam * sigma[i]
    return ok


def _text(x):
    return str(x.numerator) if x.denominator == 1 else f"{x.numerator}/{x.denominator}"


new_values = st.one_of(
    st.fractions(min_value=-1, max_value=60, max_denominator=100),
    st.sampled_from([F(1, 2), F(2), F(99, 100), F(101, 100), F(0), F(-1)]))


@given(st.sampled_from(PATHS), new_values, st.booleans())
@example(("parameters", "G3.odd", "eta_x"), F(1, 20), False)       # a smaller grid: valid
@example(("parameters", "G3.odd", "eta_x"), F(1, 5), False)        # (19) fails
@example(("parameters", "G3.odd", "varpi"), F(1, 2), False)        # below what (19) needs
@example(("epsilon",), F(1), False)                             # a looser ε: valid
@example(("small_gain", 0, "lambda"), F(10, 13), False)         # a looser λ: valid
@example(("small_gain", 0, "sigma", "G4.odd"), F(2), False)     # 9/13·1 ≤ 9/13·2 but not back
@example(("parameters", "G1.odd", "phi", "G1.even"), F(1, 100), False)  # (14) fails
@example(("parameters", "G1.odd", "phi", "G1.even"), F(-1, 100), False)  # only grid_span fails
@example(("parameters", "G2.even", "eta_x"), F(0), False)              # η^x must be > 0
@example(("parameters", "G2.even", "eta_x_max"), F(1, 9), False)       # a false claimed maximum
@example(("parameters", "G2.even", "eta_x_max"), F(1, 20), False)      # a smaller one is true
@example(("small_gain", 2, "lambda"), F(1), False)                  # λ must be < 1
@example(("small_gain", 2, "sigma", "G2:2"), F(0), False)       # σ must be > 0
@example(("precision",), F(3, 4), False)                            # ϖ_i = 4/5 > ϖ
@example(("precision",), F(9, 10), False)                           # a looser ϖ: valid
def test_mutated_certificate_verdict_equals_recomputation(path, factor, scale):
    p = build.case_study_payload()
    holder = _get(p, path[:-1])
    old = F(holder[path[-1]])
    holder[path[-1]] = _text(old * factor if scale else factor)
    v = check_certificate(build.sign(p), SIGNER_PUB)
    assert v.valid == _recompute(p), (path, holder[path[-1]], [describe(o) for o in v.failed])


def test_scaling_every_sigma_by_two_stays_valid():
    p = build.case_study_payload()
    for e in p["small_gain"]:
        e["sigma"] = {n: "2" for n in e["sigma"]}
    assert _recompute(p) and check_certificate(build.sign(p), SIGNER_PUB).valid


def test_recomputation_is_not_vacuous():
    # The independent recomputation agrees with the paper on both sides of (19).
    p = build.case_study_payload()
    assert _recompute(p)
    p["parameters"]["G4.odd"]["eta_x"] = "1/5"
    assert not _recompute(p)


def test_a_network_too_costly_to_fold_is_refused_before_folding():
    p = build.case_study_payload()
    for k in range(3):
        p["network"]["subnetworks"]["G1"]["exceptions"][str(999_990 + k)] = {
            "class": "single", "offsets": [-1]}
    p["network_sha256"] = build.network_sha256(p["network"])
    code, text = outcome(build.sign(p), SIGNER_PUB)
    assert code == 2 and "cells to fold, more than 100000" in text


def test_the_verdict_carries_the_parsed_network_quotient_and_parameters():
    from pathlib import Path

    from certify.check.verify import check_certificate
    data = Path(__file__).parent / "data" / "certificates"
    v = check_certificate((data / "good.cert").read_bytes(), (data / "signer.pub").read_bytes())
    assert set(v.quotient.nodes) == set(v.payload["parameters"]) == set(v.parameters.nodes)
    assert v.network.quotient().nodes.keys() == v.quotient.nodes.keys()
    assert v.parameters.precision == F(v.payload["precision"])

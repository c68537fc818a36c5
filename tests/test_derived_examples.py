"""The examples without gains run end to end (issue 12, items 1 and 7)."""

import copy
from fractions import Fraction as F
from pathlib import Path

import pytest
from cryptography.hazmat.primitives.asymmetric.ed25519 import Ed25519PrivateKey
from cryptography.hazmat.primitives.serialization import Encoding, PublicFormat

from certify import api
from certify.check.errors import SpecError
from certify.spec import load_spec, normalize

ROOT = Path(__file__).resolve().parents[1]
KEY = Ed25519PrivateKey.generate()
PUB = KEY.public_key().public_bytes(Encoding.PEM, PublicFormat.SubjectPublicKeyInfo)


def _designed(spec, precision, eta_x, eta_u):
    net = load_spec(spec)
    payload = api.design(net, precision, eta_x, eta_u).payload()
    return net, payload, api.check_certificate(api.sign(payload, KEY), PUB)


def test_the_case_study_without_gains_gives_the_identical_design(tmp_path):
    text = (ROOT / "examples/road_traffic/network.toml").read_text()
    bare = "\n".join(line for line in text.splitlines()
                     if not line.startswith(("gains =", "lyapunov =")))
    (tmp_path / "bare.toml").write_text(bare)
    hand = api.design(load_spec(ROOT / "examples/road_traffic/network.toml"), "4/5", "1/10").payload()
    derived = api.design(load_spec(tmp_path / "bare.toml"), "4/5", "1/10").payload()
    assert derived["network"] == hand["network"]   # the gains and V as written by hand
    assert derived["design"].pop("lyapunov")["odd"]["kind"] == "inf_norm"   # auto's choice, why
    assert {k: v for k, v in derived.items() if k != "created"} == \
        {k: v for k, v in hand.items() if k != "created"}


def test_rooms_design_is_proven_and_its_controllers_are_safe():
    net, payload, verdict = _designed(ROOT / "examples/rooms/network.toml", 1, "1/200", "1/200")
    assert verdict.valid
    room = payload["network"]["classes"]["room"]
    assert room["gains"]["kappa"] == "(289/500)*r" and room["gains"]["rho_u"] == "(51/20)*r"
    assert payload["parameters"]["corridor.room"]["eta_x_max"] == "37/4000"   # b*varpi - rho_u*eta_u
    controllers = api.synthesize(verdict)
    assert all(c.allowed.any(axis=1).sum() == 399 for c in controllers.values())   # of 401 cells


def test_oscillators_get_a_weighted_v_with_a_proven_cover():
    net, payload, verdict = _designed(ROOT / "examples/oscillators/network.toml", "1/2", "1/100",
                                      "1/100")
    cls = payload["network"]["classes"]["cell"]
    assert verdict.valid and cls["lyapunov"]["kind"] == "weighted_inf_norm"
    assert cls["proof"]["splits"]["x"][0] == "-1" and cls["proof"]["splits"]["x"][-1] == "1"
    assert normalize(net) == payload["network"]   # synthesize and simulate match it


def test_a_partial_gains_table_is_an_error(tmp_path):
    text = (ROOT / "examples/road_traffic/network.toml").read_text()
    (tmp_path / "partial.toml").write_text(text.replace('kappa = "17/30*r", ', "", 1))
    with pytest.raises(SpecError) as err:
        load_spec(tmp_path / "partial.toml")
    e = err.value
    assert (e.key, e.cls, e.equation) == ("classes.odd.gains", "odd", "(16)–(18)")
    assert "'kappa'" in e.message


def test_a_class_that_contracts_for_no_kind_names_the_best_kappa_per_kind(tmp_path):
    text = (ROOT / "examples/oscillators/network.toml").read_text()
    (tmp_path / "loose.toml").write_text(text.replace("3/10*v", "11/10*v"))
    with pytest.raises(SpecError) as err:
        load_spec(tmp_path / "loose.toml")
    e = err.value
    assert (e.key, e.cls, e.equation) == ("classes.cell.dynamics", "cell", "(17)")
    # the best kappa of each inf-norm kind is named only in the message
    assert "inf_norm: kappa 1.192" in e.message and "weighted_inf_norm: kappa 1.169" in e.message

"""The one certificate builder (certify.certificate) and its hash."""

import argparse
import hashlib
from fractions import Fraction
from pathlib import Path

import pytest
import rfc8785
from hypothesis import example, given
from hypothesis import strategies as st

import certify
from certify import certificate
from certify.check.errors import SpecError
from certify.errors import DesignError
from certify.check.verify import FORMAT, check_payload
from certify.commands import design as design_command
from certify.spec import load_spec

ROOT = Path(__file__).parent.parent
CASE = ROOT / "examples" / "road_traffic" / "network.toml"
F = Fraction

_json = st.recursive(
    st.none() | st.booleans() | st.integers(-10 ** 30, 10 ** 30) | st.text(max_size=8),
    lambda inner: st.lists(inner, max_size=4)
    | st.dictionaries(st.text(st.characters(max_codepoint=127), max_size=6), inner, max_size=4),
    max_leaves=20)


@given(_json)
@example({"b": "\u00e9\n\x7f", "a": [1, None, True], "\x1f": -0})
def test_hash_is_rfc8785(value):
    # The kernel's canonical JSON is RFC 8785 on float-free, ASCII-keyed values.
    assert certificate.canonical_sha256(value) == hashlib.sha256(rfc8785.dumps(value)).hexdigest()


@pytest.fixture(scope="module")
def case():
    return load_spec(CASE)


def test_algorithm1_payload_is_the_designs(case):
    d = certify.design(case, "4/5", eta_x="1/10")
    p = certificate.algorithm1(case, F(4, 5), F(1, 10))
    assert p == d.payload() == certificate.of_design(d)
    assert p["format"] == FORMAT
    assert p["network_sha256"] == hashlib.sha256(rfc8785.dumps(p["network"])).hexdigest()
    assert p["parameters"]["G1.odd"]["phi"] == {"G1.even": "0", "G1.odd": "0", "G1:4": "0"}
    assert list(p["parameters"]) == list(case.quotient().nodes)
    obs, problems = check_payload(p)
    assert not problems and obs and all(o.holds is True for o in obs)


def test_optimal_payload_is_checked_and_keeps_the_algorithm1_sections(case):
    p = certify.optimize(case, "precision", eta_x="1/10")
    assert p == certificate.optimal(case, "precision", eta_x=F(1, 10))
    assert list(p)[-2:] == ["design", "optimality"]
    assert p["design"]["method"] == "optimal" and "order" in p["design"]
    assert F(p["optimality"]["value"]) == F(p["precision"])
    obs, problems = check_payload(p)
    assert not problems and all(o.holds is True for o in obs)


@pytest.mark.parametrize("objective, kwargs, key", [("precision", {}, "--eta-x"),
                                                     ("grid", {}, "--precision")])
def test_optimal_needs_its_fixed_quantity(case, objective, kwargs, key):
    with pytest.raises(DesignError) as err:
        certificate.optimal(case, objective, **kwargs)
    assert err.value.key == key


def test_design_refuses_what_check_would_refuse(case):
    # Before the fix, a refusal here raised NameError (DesignError not imported).
    p = certificate.algorithm1(case, F(4, 5), F(1, 10))
    p["parameters"]["G1.odd"]["vartheta"] = "0"
    with pytest.raises(DesignError) as err:
        design_command._as_check_would(p, False)
    # (the error names the equation and the edge only in its message: no fields)
    assert (err.value.equation, err.value.key) == ("(14)", "compositional:G1.odd<-G1.even")
    assert "G1.odd<-G1.even" in err.value.message


def test_design_command_builds_the_same_payload(case):
    parser = argparse.ArgumentParser()
    design_command.add_arguments(parser)
    args = parser.parse_args([str(CASE), "--precision", "0.8", "--eta-x", "1/10"])
    assert design_command.build_payload(args) == certificate.algorithm1(case, F(4, 5), F(1, 10))


def test_a_huge_spec_integer_is_named_by_its_key(tmp_path):
    text = CASE.read_text()
    spec = tmp_path / "huge.toml"
    spec.write_text(text + "\n[extra]\nvalues = [1, " + "9" * 401 + "]\n")
    with pytest.raises(SpecError) as err:
        load_spec(spec)
    assert (err.value.key, err.value.file) == ("extra.values[1]", str(spec))
    assert "400" in err.value.message          # the limit

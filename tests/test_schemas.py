"""Every --json output validates against its schema in docs/schemas/."""

import copy
import json
from pathlib import Path

import pytest
from jsonschema import Draft202012Validator
from referencing import Registry, Resource

from certify.cli import main

ROOT = Path(__file__).parent.parent
SCHEMAS = ROOT / "docs" / "schemas"
CASE = ROOT / "examples" / "road_traffic" / "network.toml"
CERTS = ROOT / "tests" / "data" / "certificates"
CONTROLLERS = ROOT / "tests" / "data" / "controllers"
GOOD, PUB = str(CERTS / "good.cert"), str(CERTS / "signer.pub")


def _registry():
    resources = []
    for path in SCHEMAS.glob("*.schema.json"):
        schema = json.loads(path.read_text())
        Draft202012Validator.check_schema(schema)
        resources.append((schema["$id"], Resource.from_contents(schema)))
    return Registry().with_resources(resources)


REGISTRY = _registry()


def validator(name):
    schema = json.loads((SCHEMAS / f"{name}.schema.json").read_text())
    return Draft202012Validator(schema, registry=REGISTRY)


def output(capsys, *argv):
    code = main(list(argv))
    return code, json.loads(capsys.readouterr().out)


def valid(name, data):
    errors = [e.message for e in validator(name).iter_errors(data)]
    assert not errors, errors
    return True


@pytest.fixture(scope="module")
def controllers(tmp_path_factory):
    out = tmp_path_factory.mktemp("ctrl")
    assert main(["synthesize", str(CASE), "--cert", GOOD, "--out", str(out)]) == 0
    return out


def test_every_schema_is_tested():
    tested = {"design", "check", "check-controller", "check-controller-directory", "simulate"}
    assert {p.name.removesuffix(".schema.json") for p in SCHEMAS.glob("*.schema.json")} == tested


@pytest.mark.parametrize("argv", [
    ["--precision", "4/5", "--eta-x", "1/10"],
    ["--precision", "4/5", "--eta-u", "1/10"],
    ["--optimize", "precision", "--eta-x", "1/10"],
    ["--optimize", "grid", "--precision", "4/5", "--cost", "cells"],
])
def test_design(capsys, argv):
    code, data = output(capsys, "design", str(CASE), "--json", *argv)
    assert code == 0 and valid("design", data)


@pytest.mark.parametrize("cert, pub, code", [
    ("good.cert", "signer.pub", 0), ("eta_x_one_fifth.cert", "liar.pub", 1),
    ("good.cert", "liar.pub", 1), ("not_json.cert", "signer.pub", 2),
    ("huge_number.cert", "signer.pub", 2)])
def test_check(capsys, cert, pub, code):
    got, data = output(capsys, "check", str(CERTS / cert), "--pub", str(CERTS / pub), "--json")
    assert got == code and valid("check", data)
    assert ("error" in data) == (code == 2)


def test_check_controller_one_file(capsys, controllers):
    cases = [((str(controllers / "G1.odd.json"),), 0),
             ((str(CONTROLLERS / "cell_sticks_out.scs"), "--cell", "G1:3"), 1),
             ((str(CONTROLLERS / "float.json"),), 2),
             ((str(CONTROLLERS / "hole.scs"),), 2)]           # a SCOTS file without --cell
    for args, code in cases:
        got, data = output(capsys, "check-controller", GOOD, *args, "--pub", PUB, "--json")
        assert got == code and valid("check-controller", data)
        assert ("offence" in data) == (code == 1)
    got, data = output(capsys, "check-controller", str(CERTS / "tampered.cert"),
                       str(controllers / "G1.odd.json"), "--pub", PUB, "--json")
    assert got == 1 and data["reasons"] and valid("check-controller", data)


def test_check_controller_directory(capsys, controllers, tmp_path):
    got, data = output(capsys, "check-controller", GOOD, str(controllers), "--pub", PUB, "--json")
    assert got == 0 and valid("check-controller-directory", data)
    assert len(data["controllers"]) == 16 and data["duplicate_nodes"] == {}
    mixed = tmp_path / "mixed"
    mixed.mkdir()
    (mixed / "a.json").write_bytes((controllers / "G1.odd.json").read_bytes())
    (mixed / "b.json").write_bytes((controllers / "G1.odd.json").read_bytes())
    got, data = output(capsys, "check-controller", GOOD, str(mixed), "--pub", PUB, "--json")
    assert got == 0 and data["duplicate_nodes"] == {"G1.odd": ["a.json", "b.json"]}
    assert valid("check-controller-directory", data)
    for cert, code in (("tampered.cert", 1), ("not_json.cert", 2)):
        got, data = output(capsys, "check-controller", str(CERTS / cert), str(controllers),
                           "--pub", PUB, "--json")
        assert got == code and valid("check-controller-directory", data)


def test_simulate(capsys, controllers, tmp_path):
    got, data = output(capsys, "simulate", str(CASE), "--cert", GOOD, "--controllers",
                       str(controllers), "--cells", "5", "--steps", "4", "--json",
                       "--trajectories", str(tmp_path / "t.json"))
    assert got == 0 and valid("simulate", data)


def test_the_schemas_reject_a_renamed_or_missing_key(capsys):
    # A schema that accepts anything would pass every test above.
    _, data = output(capsys, "check", GOOD, "--pub", PUB, "--json")
    bad = copy.deepcopy(data)
    bad["obligations"][0]["XXidXX"] = bad["obligations"][0].pop("id")
    assert not validator("check").is_valid(bad)
    _, payload = output(capsys, "design", str(CASE), "--precision", "4/5", "--json")
    for change in (lambda p: p.pop("epsilon"), lambda p: p.update(precision="0.8"),
                   lambda p: p["parameters"]["G1.odd"].update(extra="1")):
        bad = copy.deepcopy(payload)
        change(bad)
        assert not validator("design").is_valid(bad)

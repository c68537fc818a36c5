"""The public Python API: its surface, exactness and the docs walk-through."""

import re
from fractions import Fraction
from pathlib import Path

import pytest
from cryptography.hazmat.primitives.asymmetric.ed25519 import Ed25519PrivateKey
from cryptography.hazmat.primitives.serialization import (Encoding, NoEncryption,
                                                          PrivateFormat, PublicFormat)

import certify

ROOT = Path(__file__).resolve().parent.parent
SPEC = ROOT / "examples" / "road_traffic" / "network.toml"
PUBLIC = {"load_spec", "design", "optimize", "sign", "check_certificate", "synthesize",
          "check_controller", "simulate", "exact", "CertifyError", "SpecError",
          "FormatError", "DesignError", "__version__"}


def _keys(seed=7):
    key = Ed25519PrivateKey.from_private_bytes(bytes([seed]) * 32)
    pub = key.public_key().public_bytes(Encoding.PEM, PublicFormat.SubjectPublicKeyInfo)
    return key, pub


@pytest.fixture(scope="module")
def verdict():
    key, pub = _keys()
    d = certify.design(certify.load_spec(SPEC), "4/5", eta_x="1/10")
    return certify.check_certificate(certify.sign(d.payload(), key), pub)


def test_all_is_the_public_surface_and_every_name_exists():
    assert set(certify.__all__) == PUBLIC
    for name in certify.__all__:
        assert getattr(certify, name) is not None
    import types
    public = {n for n, v in vars(certify).items()
              if not n.startswith("_") and not isinstance(v, types.ModuleType)}
    assert public <= set(certify.__all__), public - set(certify.__all__)


def test_the_version_is_the_package_metadata_version():
    from importlib.metadata import version
    assert certify.__version__ == version("certify")


def test_cli_prints_the_version(capsys):
    from certify.cli import main
    assert main(["--version"]) == 0
    assert capsys.readouterr().out.strip() == f"certify {certify.__version__}"


def test_import_certify_loads_no_numerical_stack():
    import subprocess
    import sys
    code = ("import sys, certify; bad = [m for m in ('numpy', 'sympy', 'cvxpy', 'networkx') "
            "if m in sys.modules]; print(','.join(bad))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == ""


@pytest.mark.parametrize("value, expected", [
    ("4/5", Fraction(4, 5)), ("0.1", Fraction(1, 10)), (3, Fraction(3)),
    (Fraction(2, 7), Fraction(2, 7)), ("1e-2", Fraction(1, 100)),
])
def test_exact_reads_exact_numbers(value, expected):
    assert certify.exact(value) == expected


@pytest.mark.parametrize("value", [0.1, 0.8, float("nan"), float("inf")])
def test_a_float_is_refused_with_a_hint(value):
    with pytest.raises(certify.DesignError) as err:
        certify.exact(value, "precision")
    assert (err.value.key, err.value.value) == ("precision", repr(value))
    assert "Fraction" in err.value.fix


def test_design_refuses_a_float_precision():
    network = certify.load_spec(SPEC)
    with pytest.raises(certify.DesignError) as err:
        certify.design(network, 0.8)
    assert err.value.key == "precision"
    with pytest.raises(certify.DesignError) as err:
        certify.design(network, "4/5", eta_x=0.1)
    assert err.value.key == "eta_x"


def test_design_reproduces_the_case_study(verdict):
    assert verdict.valid
    params = verdict.payload["parameters"]
    assert {c["varpi"] for c in params.values()} == {"4/5"}
    assert {c["eta_x"] for c in params.values()} == {"1/10"}
    assert verdict.payload["epsilon"] == "4/5"


def test_sign_takes_a_key_object_pem_bytes_or_a_path(tmp_path):
    key, pub = _keys(9)
    payload = certify.design(certify.load_spec(SPEC), "4/5").payload()
    pem = key.private_bytes(Encoding.PEM, PrivateFormat.PKCS8, NoEncryption())
    path = tmp_path / "k.key"
    path.write_bytes(pem)
    envelopes = {certify.sign(payload, k) for k in (key, pem, path, str(path))}
    assert len(envelopes) == 1          # Ed25519 is deterministic
    assert certify.check_certificate(envelopes.pop(), pub).valid


def test_sign_refuses_bytes_that_are_not_a_key():
    with pytest.raises(certify.CertifyError) as err:
        certify.sign({"format": "x"}, b"-----BEGIN PRIVATE KEY-----\nAAAA\n")
    assert (err.value.key, err.value.value) == ("private_key", None)


def test_synthesize_refuses_an_invalid_verdict(verdict):
    key, _ = _keys()
    _, other_pub = _keys(8)
    d = certify.design(certify.load_spec(SPEC), "4/5", eta_x="1/10")
    bad = certify.check_certificate(certify.sign(d.payload(), key), other_pub)
    assert not bad.valid
    with pytest.raises(certify.DesignError):
        certify.synthesize(bad)
    with pytest.raises(certify.DesignError):
        certify.check_controller(bad, "G1:3", b"{}")


def test_check_controller_takes_bytes_and_objects_and_finds_unsafe_ones(verdict):
    ctrl = certify.synthesize(verdict, ["G1:3"])["G1.odd"]
    assert certify.check_controller(verdict, "G1.odd", ctrl).safe
    scots = (ROOT / "tests" / "data" / "controllers" / "traffic_g1_odd_eta0.1.scs").read_bytes()
    assert certify.check_controller(verdict, "G1:3", scots).safe
    unsafe = (ROOT / "tests" / "data" / "controllers" / "input_leaves_safe.scs").read_bytes()
    result = certify.check_controller(verdict, "G1:3", unsafe)
    assert not result.safe and result.offence is not None
    with pytest.raises(certify.FormatError):
        certify.check_controller(verdict, "G1:3", object())


def test_the_docs_walk_through_runs():
    text = (ROOT / "docs" / "api.md").read_text(encoding="utf-8")
    blocks = re.findall(r"```python\n(.*?)```", text, re.S)
    assert len(blocks) == 1
    code = blocks[0]
    assert 12 <= len([ln for ln in code.splitlines() if ln.strip()]) <= 22
    import os
    cwd = os.getcwd()
    os.chdir(ROOT)
    try:
        exec(compile(code, "docs/api.md", "exec"), {})   # our own docs, not a stranger's text
    finally:
        os.chdir(cwd)

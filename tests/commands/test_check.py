"""certify check, as a user runs it: verdicts, exits, files and keys."""

import copy
import json
import os

import pytest
import rfc8785

from certify.check import verify
from certify.cli import main
from certify.spec import normalize
from tests.helpers import (CERTS, CERTS as DATA, GOOD_CERT as CERT, ROOT, SCOTS, SEARCH_STACK, certify, run)
from tests.test_fuzz_check import PAYLOAD, PUB, WORK, sign, sign_bytes
from tests.test_fuzz_spec import no_hang


def test_check_accepts_the_case_study():
    proc = certify("check", DATA / "good.cert", "--pub", DATA / "signer.pub")
    assert proc.returncode == 0, proc.stdout
    lines = proc.stdout.splitlines()
    assert sum(line.startswith("  ok ") for line in lines) == 103
    assert lines[-1] == "VALID: the signature verifies and all 103 obligations hold"
    assert any("(19)" in line and "quantization:G3.odd" in line and "1/10 <= 8/75" in line
               for line in lines)


def test_check_names_the_failing_obligation():
    proc = certify("check", DATA / "eta_x_one_fifth.cert", "--pub", DATA / "liar.pub")
    assert proc.returncode == 1
    verdict = proc.stdout[proc.stdout.index("INVALID:"):]
    assert verdict.splitlines()[1].strip().startswith(
        "(19) fails for node G3.odd (class odd): gamma_hat(eta_x) = 1/5 > 8/75")
    assert len(verdict.splitlines()) == 2   # only that one obligation fails


def test_check_wrong_key_is_invalid():
    proc = certify("check", DATA / "good.cert", "--pub", DATA / "liar.pub")
    assert proc.returncode == 1 and "signature does not verify" in proc.stdout


@pytest.mark.parametrize("name,says", [("truncated.cert", "not JSON"),
                                       ("unknown_format.cert", "unknown format version"),
                                       ("huge_number.cert", "more than 400 digits")])
def test_check_unreadable_exits_2_with_a_message(name, says):
    proc = certify("check", DATA / name, "--pub", DATA / "signer.pub")
    assert proc.returncode == 2 and says in proc.stderr and str(DATA / name) in proc.stderr


def test_check_missing_files_exit_2(tmp_path):
    assert certify("check", tmp_path / "none.cert", "--pub", DATA / "signer.pub").returncode == 2
    proc = certify("check", DATA / "good.cert", "--pub", DATA / "good.cert")
    assert proc.returncode == 2 and "not an Ed25519 PEM public key" in proc.stderr


def test_check_json():
    proc = certify("check", DATA / "vartheta_too_small.cert", "--pub", DATA / "liar.pub", "--json")
    assert proc.returncode == 1
    out = json.loads(proc.stdout)
    assert out["valid"] is False and out["unverified"] == [] and out["problems"] == []
    assert all(set(o) == {"id", "kind", "equation", "holds", "detail", "subject", "values"}
               for o in out["obligations"])
    failed = [o["id"] for o in out["obligations"] if o["holds"] is False]
    assert failed == ["compositional:G3.even<-G3.even", "compositional:G3.even<-G3.odd",
                      "compositional:G3.even<-G3:2"]
    bad = certify("check", DATA / "not_json.cert", "--pub", DATA / "liar.pub", "--json")
    assert bad.returncode == 2 and json.loads(bad.stdout)["valid"] is False


def test_check_imports_none_of_the_search_stack():
    proc = certify("check", DATA / "good.cert", "--pub", DATA / "signer.pub", flags=("-X", "importtime"))
    assert proc.returncode == 0
    modules = {line.split("|")[-1].strip().split(".")[0] for line in proc.stderr.splitlines()
               if line.startswith("import time:")}
    assert "cryptography" in modules and "certify" in modules   # the probe sees imports
    assert not modules & set(SEARCH_STACK), sorted(modules & set(SEARCH_STACK))


def test_an_unverified_claim_fails_unless_allowed_loudly(tmp_path):
    from certify.check.network import load_network
    from certify.parameters.algorithm1 import design_payload
    from certify.signing import keygen, sign_payload
    from certify.spec import load_spec

    data = normalize(load_spec(ROOT / "examples/road_traffic/network.toml"))
    data = json.loads(json.dumps(data))
    data["classes"]["odd"]["lyapunov"] = "2*abs(x - x')"     # a V certify cannot verify
    payload = design_payload(load_network(data), "4/5", "1/10")
    key, pub = keygen(tmp_path / "keys")
    cert = tmp_path / "claim.cert"
    cert.write_bytes(sign_payload(payload, key))
    default = certify("check", cert, "--pub", pub)
    assert default.returncode == 1 and "INVALID:" in default.stdout
    assert "is unverified for subsystem class odd" in default.stdout
    assert certify("check", cert, "--pub", pub, "--strict").returncode == 1   # a no-op alias
    lenient = certify("check", cert, "--pub", pub, "--allow-unverified")
    assert lenient.returncode == 0
    assert lenient.stdout.splitlines()[-1].startswith("VALID ONLY BY --allow-unverified:")
    as_json = json.loads(certify("check", cert, "--pub", pub, "--json").stdout)
    assert as_json["valid"] is False and as_json["unverified"] == ["gains_dominate_dynamics:odd"]
    as_json = json.loads(certify("check", cert, "--pub", pub, "--allow-unverified", "--json").stdout)
    assert as_json["valid"] is True and as_json["allow_unverified"] is True
    assert as_json["warning"].startswith("valid only by --allow-unverified: 1 claim is unverified")


# --- the command lines, in process (mutmut leaves the subprocess tests out) ---


def test_check_json_in_process(capsys):
    from certify.cli import main
    code = main(["check", str(CERTS / "good.cert"), "--pub", str(CERTS / "signer.pub"),
                 "--json"])
    report = json.loads(capsys.readouterr().out)
    assert code == 0 and report["valid"] is True and len(report["obligations"]) == 103
    assert report["certificate"] == str(CERTS / "good.cert") and report["problems"] == []
    assert report["payload_sha256"] == verify.check_certificate(
        (CERTS / "good.cert").read_bytes(), (CERTS / "signer.pub").read_bytes()).payload_sha256


@pytest.fixture()
def bad_pub(tmp_path):
    path = tmp_path / "not_a_key.pub"
    path.write_text("-----BEGIN PUBLIC KEY-----\nAAAA\n-----END PUBLIC KEY-----\n")
    return path


@pytest.mark.parametrize("argv", [
    ["check", "{cert}", "--pub", "{pub}"],
    ["check-controller", "{cert}", "--cell", "G1:3", "{scots}", "--pub", "{pub}"],
    ["check-controller", "{cert}", "{dir}", "--pub", "{pub}"],
    ["export", "{scots}", "--cert", "{cert}", "--pub", "{pub}", "--format", "csv",
     "-o", "{out}"],
    ["report", "{cert}", "--pub", "{pub}", "-o", "{out}"],
])
def test_a_bad_public_key_is_blamed_on_the_key_file(argv, bad_pub, tmp_path, capsys):
    (tmp_path / "ctrls").mkdir()
    subs = {"cert": CERT, "pub": bad_pub, "scots": SCOTS, "dir": tmp_path / "ctrls",
            "out": tmp_path / "out.file"}
    code = main([a.format(**subs) for a in argv])
    err = capsys.readouterr().err
    assert code == 2
    assert "not_a_key.pub" in err and "Ed25519" in err
    assert "good.cert" not in err.split("not_a_key.pub")[0]   # the key is named, not the certificate


def test_the_good_inputs_pass():
    assert run("check", CERT, "--pub", PUB)[0] == 0
    assert run("show", CERT)[0] == 0
    assert run("check-controller", CERT, SCOTS, "--cell", "G1:3", "--pub", PUB)[0] == 0


# -------------------------- family 3: streamed reads, regular files, bounded grids

def test_a_fifo_or_a_device_is_refused_not_read(tmp_path):
    """Before: a FIFO as certificate blocked forever; design /dev/zero took 7.7 GB."""
    fifo = tmp_path / "cert.fifo"
    os.mkfifo(fifo)
    with no_hang(10):
        code, _, err = run("check", fifo, "--pub", PUB)
        assert code == 2 and "not a regular file" in err and str(fifo) in err
        code, _, err = run("check", CERT, "--pub", fifo)
        assert code == 2 and "cannot read the public key" in err
        code, _, err = run("check-controller", CERT, fifo, "--cell", "G1:3", "--pub", PUB)
        assert code == 2 and "not a regular file" in err
        code, _, err = run("design", "/dev/zero", "--precision", "4/5")
        assert code == 2 and "/dev/zero: not a regular file" in err
        code, _, err = run("show", tmp_path)
        assert code == 2 and "not a regular file" in err


def test_a_signed_certificate_with_other_digits_is_refused():
    lie = copy.deepcopy(PAYLOAD)
    lie["precision"] = "\u09ea/5"
    code, _, err = _check_bytes(sign(lie))
    assert code == 2 and "not an exact number" in err


def _check_bytes(data):
    path = WORK / "hardening.cert"
    path.write_bytes(data)
    return run("check", path, "--pub", PUB)


def test_only_the_canonical_payload_is_accepted():
    """docs/certificate.md: the payload bytes must be their own RFC 8785 form."""
    assert _check_bytes(sign_bytes(rfc8785.dumps(PAYLOAD)))[0] == 0
    for body in (json.dumps(PAYLOAD).encode(), rfc8785.dumps(PAYLOAD) + b"\n",
                 json.dumps(dict(reversed(PAYLOAD.items())), separators=(",", ":")).encode(),
                 rfc8785.dumps(PAYLOAD).replace(b'"4/5"', b'"\\u0034/5"')):
        code, _, err = _check_bytes(sign_bytes(body))
        assert code == 2 and "the payload is not canonical JSON (RFC 8785)" in err


# ------------------------------------------- family 9: the right file, the right exit

def _pems():
    from cryptography.hazmat.primitives import serialization as s
    from cryptography.hazmat.primitives.asymmetric import ec, ed25519, rsa
    pub = lambda k: k.public_key().public_bytes(s.Encoding.PEM,  # noqa: E731
                                                 s.PublicFormat.SubjectPublicKeyInfo)
    return {"rsa": pub(rsa.generate_private_key(65537, 1024)),
            "p256": pub(ec.generate_private_key(ec.SECP256R1())),
            "truncated": PUB.read_bytes()[:60],
            "private": ed25519.Ed25519PrivateKey.generate().private_bytes(
                s.Encoding.PEM, s.PrivateFormat.PKCS8, s.NoEncryption())}


def test_each_bad_key_form_is_blamed_on_the_key_file(tmp_path):
    """Before: every bad --pub read "cannot read the certificate: good.cert"."""
    for name, pem in _pems().items():
        pub = tmp_path / f"{name}.pub"
        pub.write_bytes(pem)
        code, _, err = run("check", CERT, "--pub", pub)
        assert code == 2 and err.startswith(f"certify check: cannot read the public key: {pub}: "
                                            "not an Ed25519 PEM public key"), err
        code, _, err = run("check-controller", CERT, SCOTS, "--cell", "G1:3", "--pub", pub)
        assert code == 2 and f"cannot read: {pub}: not an Ed25519" in err


def test_command_line_mistakes_name_the_argument_and_exit_2(tmp_path):
    code, _, err = run("check-controller", CERT, SCOTS, "--cell", "G1:0", "--pub", PUB)
    assert code == 2 and ("cannot read: argument --cell: key 'subnetworks.G1': cell 0 of "
                          "sub-network G1 does not exist") in err
    assert str(SCOTS) not in err
    spec = ROOT / "examples" / "road_traffic" / "network.toml"
    code, _, err = run("design", spec, "--precision", "abc")
    assert code == 2 and "argument --precision: not an exact number (value: abc)" in err
    assert "key 'argument'" not in err and str(spec) not in err
    code, _, err = run("design", spec)
    assert code == 2 and "argument --precision: --precision is required" in err
    code, _, err = run("design", spec, "--precision", "4/5", "--key", tmp_path / "k", "-o",
                       tmp_path)
    assert code == 2 and f"argument -o: {tmp_path} is a directory" in err
    regular = tmp_path / "file"
    regular.write_text("")
    code, _, err = run("keygen", regular)
    assert code == 2 and f"{regular}: not a directory" in err and "overwrite" not in err

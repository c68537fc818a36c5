"""certify check, as a user runs it: verdicts, exits, files and keys."""

import copy
import json
import os

import pytest
import rfc8785

from certify.check import verify
from certify.check.errors import CertifyError, FormatError, SpecError
from certify.cli import main
from certify.explain import describe
from certify.spec import normalize
from tests.helpers import (CERTS, CERTS as DATA, GOOD_CERT as CERT, ROOT, SCOTS, SEARCH_STACK, certify,
                           fields, refused, run, run_error)
from tests.test_fuzz_check import PAYLOAD, PUB, WORK, sign, sign_bytes
from tests.test_fuzz_spec import no_hang


def test_check_accepts_the_case_study():
    proc = certify("check", DATA / "good.cert", "--pub", DATA / "signer.pub")
    assert proc.returncode == 0, proc.stdout
    lines = proc.stdout.splitlines()
    assert sum(line.startswith("  ok ") for line in lines) == 103
    assert lines[-1] == "VALID: the signature verifies and all 103 obligations hold"
    # One row per obligation: mark, equation, id, then its detail.
    row = next(line for line in lines if " quantization:G3.odd: " in line)
    assert row.split()[:3] == ["ok", "(19)", "quantization:G3.odd:"]
    assert row.split(": ", 1)[1].startswith("gamma_hat(eta_x) = 1/10 <= 8/75 = ")


def test_check_names_the_failing_obligation():
    proc = certify("check", DATA / "eta_x_one_fifth.cert", "--pub", DATA / "liar.pub")
    assert proc.returncode == 1
    verdict = proc.stdout[proc.stdout.index("INVALID:"):]
    assert verdict.splitlines()[1].strip().startswith(
        "(19) fails for node G3.odd (class odd): gamma_hat(eta_x) = 1/5 > 8/75")
    assert len(verdict.splitlines()) == 2   # only that one obligation fails


def test_check_wrong_key_is_invalid():
    proc = certify("check", DATA / "good.cert", "--pub", DATA / "liar.pub")
    verdict = verify.check_files(str(DATA / "good.cert"), str(DATA / "liar.pub"))
    assert verdict.valid is False and verdict.obligations == () and len(verdict.problems) == 1
    lines = proc.stdout.splitlines()
    assert proc.returncode == 1 and lines[-2:] == ["INVALID:", f"  {verdict.problems[0]}"]
    assert f"  FAIL {verdict.problems[0]}" in lines


@pytest.mark.parametrize("name,key,value", [("truncated.cert", None, None),
                                             ("unknown_format.cert", "format", "'certify/3'"),
                                             ("huge_number.cert", "parameters.G1.odd.eta_x",
                                              "1/" + "9" * 1000)])
def test_check_unreadable_exits_2_with_a_message(name, key, value):
    cert, pub = str(DATA / name), str(DATA / "signer.pub")
    err = refused(verify.check_files, cert, pub, error=FormatError)
    assert fields(err, "file", "key", "value") == {"kind": "FormatError", "file": cert,
                                                   "key": key, "value": value}
    proc = certify("check", cert, "--pub", pub)
    assert proc.returncode == 2
    assert proc.stderr == f"certify check: cannot read the certificate: {err}\n"


def test_check_missing_files_exit_2(tmp_path):
    assert certify("check", tmp_path / "none.cert", "--pub", DATA / "signer.pub").returncode == 2
    proc = certify("check", DATA / "good.cert", "--pub", DATA / "good.cert")
    err = refused(verify.check_files, str(CERT), str(CERT), error=FormatError)
    assert fields(err, "file", "key", "value") == {"kind": "FormatError", "file": str(CERT),
                                                   "key": None, "value": None}
    assert proc.returncode == 2
    # The file given as --pub is blamed as the key, although it is a certificate.
    assert proc.stderr == f"certify check: cannot read the public key: {err}\n"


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


def test_an_expression_v_is_unreadable_even_when_unverified_claims_are_allowed(tmp_path):
    # It was the one unverified claim (valid only by --allow-unverified); now refused.
    from tests.helpers import build

    payload = build.case_study_payload()
    payload["network"]["classes"]["odd"]["lyapunov"] = "2*abs(x - x')"
    payload["network_sha256"] = build.network_sha256(payload["network"])
    cert = tmp_path / "claim.cert"
    cert.write_bytes(sign(payload))
    for flags in ((), ("--allow-unverified",), ("--allow-unverified", "--json")):
        proc = certify("check", cert, "--pub", PUB, *flags)
        assert proc.returncode == 2 and "classes.odd.lyapunov" in proc.stdout + proc.stderr
        assert "VALID" not in proc.stdout and "Traceback" not in proc.stderr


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
    code, _, err, error = run_error(*[a.format(**subs) for a in argv])
    assert code == 2 and fields(error, "file", "key", "value") == {
        "kind": "FormatError", "file": str(bad_pub), "key": None, "value": None}
    assert err.endswith(f": {error}\n")
    assert "good.cert" not in err   # the key is named, not the certificate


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
        for argv, kind, blamed, says in [
                (("check", fifo, "--pub", PUB), FormatError, fifo,
                 "certify check: cannot read the certificate: "),
                (("check", CERT, "--pub", fifo), FormatError, fifo,
                 "certify check: cannot read the public key: "),
                (("check-controller", CERT, fifo, "--cell", "G1:3", "--pub", PUB), FormatError,
                 fifo, "certify check-controller: cannot read: "),
                (("design", "/dev/zero", "--precision", "4/5"), SpecError, "/dev/zero",
                 "certify design: error: "),
                (("show", tmp_path), FormatError, tmp_path, "certify show: error: ")]:
            code, _, err, error = run_error(*argv)
            assert code == 2 and type(error) is kind and error.file == str(blamed), argv
            assert (error.key, error.value) == (None, None) and error.fix is not None
            assert err.startswith(says + f"{error}")
        # All five are the same refusal, worded once.
        assert len({(e.message, e.fix) for e in [run_error(*a)[3] for a in (
            ("check", fifo, "--pub", PUB), ("show", tmp_path))]}) == 1


def test_a_signed_certificate_with_other_digits_is_refused():
    lie = copy.deepcopy(PAYLOAD)
    lie["precision"] = "\u09ea/5"
    code, _, err, error = _check_bytes(sign(lie))
    assert code == 2 and fields(error, "file", "key", "value") == {
        "kind": "FormatError", "file": str(WORK / "hardening.cert"), "key": "precision",
        "value": "\u09ea/5"}
    assert err == f"certify check: cannot read the certificate: {error}\n"


def _check_bytes(data):
    path = WORK / "hardening.cert"
    path.write_bytes(data)
    return run_error("check", path, "--pub", PUB)


def test_only_the_canonical_payload_is_accepted():
    """docs/certificate.md: the payload bytes must be their own RFC 8785 form."""
    assert _check_bytes(sign_bytes(rfc8785.dumps(PAYLOAD)))[0] == 0
    for body in (json.dumps(PAYLOAD).encode(), rfc8785.dumps(PAYLOAD) + b"\n",
                 json.dumps(dict(reversed(PAYLOAD.items())), separators=(",", ":")).encode(),
                 rfc8785.dumps(PAYLOAD).replace(b'"4/5"', b'"\\u0034/5"')):
        code, _, err, error = _check_bytes(sign_bytes(body))
        assert code == 2 and fields(error, "key", "value") == {
            "kind": "FormatError", "key": "payload", "value": None}
        assert err.endswith(f": {error}\n")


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
        code, _, err, error = run_error("check", CERT, "--pub", pub)
        assert code == 2 and fields(error, "file", "key") == {
            "kind": "FormatError", "file": str(pub), "key": None}
        assert err == f"certify check: cannot read the public key: {error}\n", err
        code, _, err, other = run_error("check-controller", CERT, SCOTS, "--cell", "G1:3",
                                        "--pub", pub)
        assert code == 2 and fields(other, "file", "key", "message") == fields(
            error, "file", "key", "message")
        assert err == f"certify check-controller: cannot read: {other}\n"


def test_command_line_mistakes_name_the_argument_and_exit_2(tmp_path):
    code, _, err, error = run_error("check-controller", CERT, SCOTS, "--cell", "G1:0",
                                    "--pub", PUB)
    assert code == 2 and fields(error, "file", "key", "value") == {
        "kind": "SpecError", "file": "argument --cell", "key": "subnetworks.G1", "value": 0}
    assert err == f"certify check-controller: cannot read: {error}\n"   # not the SCOTS file
    spec = ROOT / "examples" / "road_traffic" / "network.toml"
    code, _, err, error = run_error("design", spec, "--precision", "abc")
    assert code == 2 and fields(error, "file", "key", "value") == {
        "kind": "CertifyError", "file": "argument --precision", "key": None, "value": "abc"}
    assert err == f"certify design: error: {error}\n"   # neither the spec nor a key
    code, _, err, required = run_error("design", spec)
    assert code == 2 and fields(required, "file", "key", "value") == {
        "kind": "CertifyError", "file": "argument --precision", "key": None, "value": None}
    assert required.message != error.message and err == f"certify design: error: {required}\n"
    code, _, err, error = run_error("design", spec, "--precision", "4/5", "--key",
                                    tmp_path / "k", "-o", tmp_path)
    assert code == 2 and fields(error, "file", "key") == {
        "kind": "CertifyError", "file": "argument -o", "key": None}
    assert str(tmp_path) in error.message and err == f"certify design: error: {error}\n"
    regular = tmp_path / "file"
    regular.write_text("")
    code, _, err, error = run_error("keygen", regular)
    assert code == 2 and fields(error, "file", "key") == {
        "kind": "CertifyError", "file": str(regular), "key": None}
    assert err == f"certify keygen: error: {error}\n" and "overwrite" not in err


def test_the_console_ends_a_check_at_once_after_its_output(capsys):
    """`certify check` flushes its verdict, then exits without freeing the heap."""
    from certify import cli
    from certify.commands import check
    ended = []
    code = cli.console(["check", str(DATA / "eta_x_one_fifth.cert"), "--pub",
                        str(DATA / "liar.pub")], end=ended.append)
    assert code == 1 and ended == [1]   # the command's own exit code, passed to the exit
    out = capsys.readouterr().out   # printed before the exit, in full
    assert out.startswith("certificate ") and "\nINVALID" in out and "FAIL (19)" in out
    assert check.KEPT[0].valid is False   # kept alive, so the exit frees nothing


def test_the_console_returns_the_code_of_other_commands(capsys):
    """Commands that may start clusters or write files end through sys.exit, as usual."""
    from certify import cli
    ended = []
    assert cli.console(["--version"], end=ended.append) == 0
    assert cli.console(["nonsense"], end=ended.append) == 2
    assert ended == [] and cli.READ_ONLY == ("check",)
    assert capsys.readouterr().out.startswith("certify ")

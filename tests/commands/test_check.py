"""The command line: certify check, show and keygen, as a user runs them."""

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from certify.spec import normalize

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "tests/data/certificates"
SEARCH_STACK = ("numpy", "sympy", "networkx", "cvxpy", "scipy", "clarabel")


def certify(*args, flags=()):
    proc = subprocess.run([sys.executable, *flags, "-m", "certify", *map(str, args)],
                          capture_output=True, text=True, encoding="utf-8", cwd=ROOT,
                          env={**os.environ, "PYTHONIOENCODING": "utf-8"}, timeout=60)
    assert "Traceback" not in proc.stderr, proc.stderr
    return proc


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


def test_show_says_it_did_not_check():
    proc = certify("show", DATA / "eta_x_one_fifth.cert")
    assert proc.returncode == 0
    assert proc.stdout.startswith("NOT CHECKED")
    assert re.search(r"^G3\.odd\s+4/5\s+4/5\s+1/5\s+8/75\s+0\s+G3\.even: 0, G3\.odd: 0, G3:2: 0$",
                     proc.stdout, flags=re.M)
    bad = certify("show", DATA / "not_json.cert")
    assert bad.returncode == 2 and "not JSON" in bad.stderr


def test_keygen_cli_refuses_to_overwrite(tmp_path):
    first = certify("keygen", tmp_path / "keys")
    assert first.returncode == 0 and (tmp_path / "keys/certify.key").exists()
    before = (tmp_path / "keys/certify.key").read_bytes()
    second = certify("keygen", tmp_path / "keys")
    assert second.returncode == 2 and "refusing to overwrite" in second.stderr
    assert (tmp_path / "keys/certify.key").read_bytes() == before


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


def _build():
    import importlib.util
    spec = importlib.util.spec_from_file_location("certbuild", DATA / "build.py")
    build = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(build)
    return build


def test_show_refuses_a_non_canonical_payload_as_check_does(tmp_path):
    build = _build()
    cert = tmp_path / "loose.cert"
    cert.write_bytes(build.sign_bytes(json.dumps(build.case_study_payload()).encode(), "signer"))
    for args in (("show", cert), ("check", cert, "--pub", DATA / "signer.pub")):
        proc = certify(*args)
        assert proc.returncode == 2 and "not canonical JSON (RFC 8785)" in proc.stderr, args


def kernel(*args):
    return subprocess.run([sys.executable, "-m", "certify.check", *map(str, args)],
                          capture_output=True, text=True, encoding="utf-8", cwd=ROOT, timeout=60)


def test_the_kernel_front_end_says_valid_or_names_the_failing_obligations():
    ok = kernel(DATA / "good.cert", "--pub", DATA / "signer.pub")
    assert (ok.returncode, ok.stdout) == (0, "VALID: 103 obligations hold\n")
    bad = kernel(DATA / "vartheta_too_small.cert", "--pub", DATA / "liar.pub")
    lines = bad.stdout.splitlines()
    assert bad.returncode == 1 and lines[0] == "INVALID"
    assert "  compositional:G3.even<-G3.even (14) fails" in lines
    assert all(line.startswith("  compositional:") for line in lines[1:])
    lie = kernel(DATA / "good.cert", "--pub", DATA / "liar.pub")
    assert lie.returncode == 1 and "signature does not verify" in lie.stdout
    for args in ((DATA / "not_json.cert", "--pub", DATA / "signer.pub"), (DATA / "good.cert",)):
        proc = kernel(*args)
        assert proc.returncode == 2 and proc.stdout == "" and "Traceback" not in proc.stderr


def test_the_kernel_front_end_imports_no_search_code():
    proc = subprocess.run([sys.executable, "-X", "importtime", "-m", "certify.check",
                           DATA / "good.cert", "--pub", DATA / "signer.pub"],
                          capture_output=True, text=True, cwd=ROOT, timeout=60)
    modules = {line.split("|")[-1].strip() for line in proc.stderr.splitlines()
               if line.startswith("import time:")}
    search = {m for m in modules if m.startswith("certify.") and not m.startswith("certify.check")}
    assert proc.returncode == 0 and "certify.check.verify" in modules
    assert not modules & set(SEARCH_STACK) and search <= {"certify.api"}, sorted(search)

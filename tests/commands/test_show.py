"""certify show: the payload, unchecked and said so."""

import json
import re

from tests.helpers import CERTS as DATA, certify, fields, run_error


def test_show_says_it_did_not_check():
    proc = certify("show", DATA / "eta_x_one_fifth.cert")
    assert proc.returncode == 0
    assert proc.stdout.startswith("NOT CHECKED")
    assert re.search(r"^G3\.odd\s+4/5\s+4/5\s+1/5\s+8/75\s+0\s+G3\.even: 0, G3\.odd: 0, G3:2: 0$",
                     proc.stdout, flags=re.M)
    bad = certify("show", DATA / "not_json.cert")
    code, _, err, error = run_error("show", DATA / "not_json.cert")
    assert code == bad.returncode == 2 and bad.stderr == err == f"certify show: error: {error}\n"
    assert fields(error, "file", "key", "value") == {
        "kind": "FormatError", "file": str(DATA / "not_json.cert"), "key": None, "value": None}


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
    shown = []
    for args in (("show", cert), ("check", cert, "--pub", DATA / "signer.pub")):
        proc = certify(*args)
        code, _, err, error = run_error(*args)
        assert proc.returncode == code == 2 and proc.stderr == err, args
        assert fields(error, "file", "key") == {"kind": "FormatError", "file": str(cert),
                                                "key": "payload"}
        shown.append((error.message, error.fix))
    assert shown[0] == shown[1]   # the same refusal

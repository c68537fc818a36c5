"""Every command that checks a certificate blames a bad public key on the key file."""

from pathlib import Path

import pytest

from certify.cli import main

ROOT = Path(__file__).resolve().parent.parent
DATA = ROOT / "tests" / "data"
CERT = DATA / "certificates" / "good.cert"
SCOTS = DATA / "controllers" / "traffic_g1_odd_eta0.1.scs"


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

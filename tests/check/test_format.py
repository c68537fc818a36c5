"""The certificate format certify/2: `parameters` per quotient node."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from certify.check.errors import FormatError
from certify.check import verify
from certify.explain import describe
from tests.helpers import build

ROOT = Path(__file__).resolve().parents[2]
DATA = ROOT / "tests" / "data" / "certificates"
SIGNER_PUB = (DATA / "signer.pub").read_bytes()
REGENERATE = "certify design SPEC --key KEY -o CERT"


def _format_one():
    p = build.case_study_payload()
    p["format"], p["classes"] = "certify/1", p.pop("parameters")
    return p


def test_the_format_is_certify_2_with_parameters():
    assert verify.FORMAT == "certify/2"
    assert "parameters" in verify.PAYLOAD_KEYS and "classes" not in verify.PAYLOAD_KEYS
    v = verify.check_certificate((DATA / "good.cert").read_bytes(), SIGNER_PUB)
    assert v.valid and set(v.parameters.nodes) == set(v.quotient.nodes)


@pytest.mark.parametrize("rename", [True, False])
def test_a_certify_1_certificate_is_refused_with_how_to_regenerate(rename):
    p = _format_one()
    if not rename:   # certify/1 with the new key is still certify/1
        p["parameters"] = p.pop("classes")
    with pytest.raises(FormatError) as info:
        verify.check_certificate(build.sign(p), SIGNER_PUB)
    err = info.value
    assert err.key == "format" and "certify/1" in err.message
    assert REGENERATE in err.fix and err.exit_code == 2


def test_the_cli_refuses_a_certify_1_certificate_with_exit_2():
    proc = subprocess.run([sys.executable, "-m", "certify", "check", str(DATA / "format_one.cert"),
                           "--pub", str(DATA / "signer.pub")], capture_output=True, text=True,
                          encoding="utf-8", cwd=ROOT, env={**os.environ, "PYTHONIOENCODING": "utf-8"},
                          timeout=60)
    assert "Traceback" not in proc.stderr, proc.stderr
    assert proc.returncode == 2, proc.stdout + proc.stderr
    assert "certify/1" in proc.stderr + proc.stdout
    assert REGENERATE in proc.stderr + proc.stdout


def test_a_node_is_named_with_its_class():
    p = build.case_study_payload()
    p["parameters"]["G1.odd"]["eta_x"] = "1/5"   # (19) fails on G1.odd only
    v = verify.check_certificate(build.sign(p), SIGNER_PUB)
    (bad,) = [o for o in v.failed if o.kind == "quantization"]
    assert describe(bad, v.quotient).startswith("(19) fails for node G1.odd (class odd): ")
    # An exceptional cell's class is its own: G1:2 is class single.
    ok = next(o for o in v.obligations if o.id == "uniform_varpi:G1:2")
    assert describe(ok, v.quotient).startswith("(13) holds for node G1:2 (class single): ")

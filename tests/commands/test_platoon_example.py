"""The platoon example runs end to end from its README (issue 12, item 7)."""

import base64
import json
from pathlib import Path

from tests.helpers import run

ROOT = Path(__file__).resolve().parents[2]
SPEC = ROOT / "examples/platoon/network.toml"


def test_the_platoon_runs_design_check_synthesize_check_controller_simulate(tmp_path):
    keys, cert, store = tmp_path / "keys", tmp_path / "platoon.cert", tmp_path / "controllers"
    assert run("keygen", keys)[0] == 0
    code, out, err = run("design", SPEC, "--precision", "1/2", "--key", keys / "certify.key",
                         "-o", cert)
    assert code == 0, err
    payload = json.loads(base64.b64decode(json.loads(cert.read_text())["payload"]))
    assert payload["network"]["classes"]["follower"]["lyapunov"]["kind"] == "quadratic"
    code, out, _ = run("check", cert, "--pub", keys / "certify.pub", "--json")
    report = json.loads(out)
    assert code == 0 and report["valid"] and len(report["obligations"]) == 36
    assert {o["kind"] for o in report["obligations"]} >= {"gains_dominate_dynamics", "small_gain"}
    code, _, err = run("synthesize", cert, "--pub", keys / "certify.pub", "--workers", "0",
                       "--out", store)
    assert code == 0, err
    manifest = json.loads((store / "manifest.json").read_text())
    code, out, err = run("check-controller", cert, "--pub", keys / "certify.pub", store)
    assert code == 0, err
    assert out.count("SAFE") >= 3 and "UNSAFE" not in out
    code, out, err = run("simulate", SPEC, "--cert", cert, "--controllers", store, "--cells", 12,
                         "--steps", 30, "--seed", 1, "--json")
    assert code == 0, err
    result = json.loads(out)
    assert manifest and result["violations"] == 0

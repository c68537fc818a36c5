"""The rooms example runs end to end from its README (issue 12, item 7)."""

import json
from pathlib import Path

from tests.helpers import run

ROOT = Path(__file__).resolve().parents[2]
SPEC = ROOT / "examples/rooms/network.toml"


def test_the_rooms_run_design_check_synthesize_check_controller_simulate(tmp_path):
    keys, cert, store = tmp_path / "keys", tmp_path / "rooms.cert", tmp_path / "ctl"
    assert run("keygen", keys)[0] == 0
    code, _, err = run("design", SPEC, "--precision", 1, "--eta-x", "1/200", "--eta-u", "1/200",
                       "--key", keys / "certify.key", "-o", cert)
    assert code == 0, err
    code, out, _ = run("check", cert, "--pub", keys / "certify.pub", "--json")
    report = json.loads(out)
    assert code == 0 and report["valid"] and len(report["obligations"]) == 24
    # synthesis and the exact check of 3 x 399 cells take 20-25 s of CPU each (the bilinear
    # c*u*(T_h - T) splits inputs); the alarm guards against a hang, not a speed
    code, _, err = run("synthesize", SPEC, "--cert", cert, "--workers", "0", "--out", store,
                       seconds=300)
    assert code == 0, err
    code, out, err = run("check-controller", cert, store, "--pub", keys / "certify.pub",
                         seconds=300)
    assert code == 0, err
    assert "3 of 3 controllers SAFE" in out and "UNSAFE" not in out
    assert out.count(" 399 cells ") == 3   # of the 401 cells of the safe set [19, 21]
    code, out, err = run("simulate", SPEC, "--cert", cert, "--controllers", store, "--cells", 20,
                         "--steps", 60, "--seed", 1, "--json")
    assert code == 0, err
    result = json.loads(out)
    assert (result["violations"], result["domain_exits"], result["cells"]) == (0, 0, 20)

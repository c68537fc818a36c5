"""Known-bad specs get a clear error (exit 2), never a traceback."""

import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).parent.parent
BAD = ROOT / "tests" / "data" / "specs"

# file -> fragments the message must contain (key, class, value, equation, fix)
EXPECTED = {
    "kappa_ge_1": ["classes.odd.gains.kappa", "class odd", "(17)", "c < 1"],
    "not_kinf": ["classes.odd.gains.rho_w", "not K∞", "g(0) = 1", "(16)–(18)"],
    "unknown_name": ["classes.odd.dynamics.x", "unknown name 'v'", "Fix"],
    "offset_to_missing_class": ["subnetworks.G1.offsets", "evn", "Fix"],
    "unknown_residue_class": ["subnetworks.G1.residues", "unknown class 'evn'"],
    "malformed_number": ["classes.odd.safe_set.x", "1.5.0", "not an exact number"],
    "rho_u_paper_slip": ["classes.odd.gains.rho_u", "5*r", "(17)"],
    "missing_link": ["subnetworks.G3", "cell 0", "[[links]]"],
    "eval_injection": ["classes.odd.output_map.y", "unexpected character"],
    "not_toml": ["not valid TOML"],
    "expression_v": ["classes.even.lyapunov", "class even", "2*abs(x - x')", "(16)–(18)",
                     '"inf_norm"'],
}


def run(*args):
    return subprocess.run([sys.executable, "-m", "certify", *args], capture_output=True,
                          text=True, cwd=ROOT, timeout=120)


def test_every_bad_spec_is_listed():
    assert {p.stem for p in BAD.glob("*.toml")} == set(EXPECTED)


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_bad_spec_gets_clear_error(name):
    path = BAD / f"{name}.toml"
    res = run("design", str(path), "--precision", "4/5")
    assert res.returncode == 2, res.stderr
    assert "Traceback" not in res.stderr and res.stdout == ""
    assert str(path) in res.stderr
    for fragment in EXPECTED[name]:
        assert fragment in res.stderr, (fragment, res.stderr)


def test_case_study_cli_json():
    import json
    res = run("design", "examples/road_traffic/network.toml", "--precision", "4/5",
              "--eta-x", "1/10", "--json")
    assert res.returncode == 0, res.stderr
    p = json.loads(res.stdout)
    assert p["epsilon"] == "4/5"
    assert {c["eta_x_max"] for c in p["parameters"].values()} == {"8/75"}
    assert {sg["lambda"] for sg in p["small_gain"]} == {"9/13"}


def test_decimal_precision_is_exact():
    res = run("design", "examples/road_traffic/network.toml", "--precision", "0.8", "--json")
    assert res.returncode == 0 and '"precision": "4/5"' in res.stdout


def test_coarse_grid_exit_1_names_19():
    res = run("design", "examples/road_traffic/network.toml", "--precision", "4/5",
              "--eta-x", "1/5")
    assert res.returncode == 1 and "(19)" in res.stderr and "8/75" in res.stderr


def test_readme_test_command_is_what_ci_runs():
    readme = (ROOT / "README.md").read_text().splitlines()
    commands = [l.strip() for l in readme[:12] if l.startswith("    ")]
    ci = (ROOT / ".ci" / "run").read_text()
    assert len(commands) == 2 and commands[1] in ci

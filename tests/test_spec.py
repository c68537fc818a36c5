"""Known-bad specs get a clear error (exit 2), never a traceback.

`certify.spec` also names a V spelled as the ∞-norm distance "inf_norm"
before the kernel loads a spec, and refuses any other expression V (the
kernel's side: tests/test_kernel_loaders.py).
"""

import subprocess
import sys
from pathlib import Path

import pytest
from hypothesis import example, given, strategies as st

from certify.check.errors import SpecError
from certify.check.network import INF_NORM
from certify.spec import load_spec, name_inf_norm, normalize
from tests.helpers import fields, refused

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


# --- the Lyapunov V of a spec: the ∞-norm spelled out is named inf_norm ------

CASE = (ROOT / "examples" / "road_traffic" / "network.toml").read_text()
ROAD = ROOT / "examples" / "road_traffic" / "network.toml"


def _spec(tmp_path, old, new):
    """Write the road-traffic spec with one text replaced; return its path."""
    assert old in CASE
    path = Path(tmp_path, "network.toml")
    path.write_text(CASE.replace(old, new))
    return path


@pytest.mark.parametrize("v", ["abs(x - x')", "abs(x' - x)", "max(abs(x - x'), abs(x' - x))"])
def test_a_spec_whose_v_spells_the_inf_norm_is_named_inf_norm(tmp_path, v):
    net = load_spec(_spec(tmp_path, 'lyapunov = "inf_norm"', f'lyapunov = "{v}"'))
    assert {c.lyapunov for c in net.classes.values()} == {INF_NORM}
    assert {c["lyapunov"] for c in normalize(net)["classes"].values()} == {INF_NORM}


@pytest.mark.parametrize("v", ["2*abs(x - x')", "abs(2*x - x')", "abs(x - 2*x')", "abs(x)",
                               "max(abs(x - x'), 1)", "min(abs(x - x'))"])
def test_a_spec_whose_v_is_another_expression_is_refused(tmp_path, v):
    err = refused(load_spec, _spec(tmp_path, 'lyapunov = "inf_norm"', f'lyapunov = "{v}"'),
                  error=SpecError)
    assert err.key == f"classes.{err.cls}.lyapunov" and err.value == v


@given(st.sampled_from(["abs(x - x')", "abs(y - y')", "max(abs(x - x'), abs(y - y'))",
                        "max(abs(x - x'), abs(x - x'))", "abs(x - y')", "abs(x - x') +",
                        "abs(z - z')", "inf_norm"]),
       st.sampled_from([["x"], ["x", "y"], ["y"], [], ["x", 1], "x", None]),
       st.booleans())
@example("max(abs(x - x'), abs(y - y'))", ["x", "y"], True)
@example("abs(x - x')", ["x", "y"], True)
@example("abs(x - x')", ["x"], False)
def test_only_the_inf_norm_over_exactly_the_states_is_renamed(v, states, gains):
    cls = {"states": states, "lyapunov": v, **({"gains": {}} if gains else {})}
    data = {"classes": {"c": cls}, "nodes": {}}
    out = name_inf_norm(data)
    named = out["classes"]["c"]["lyapunov"] == INF_NORM and v != INF_NORM
    used = {s for s in ("x", "y", "z") if f"abs({s} - {s}')" in v}
    expect = v in ("abs(x - x')", "abs(y - y')", "max(abs(x - x'), abs(y - y'))",
                             "max(abs(x - x'), abs(x - x'))") and states == sorted(used)
    assert named == expect
    assert out["nodes"] is data["nodes"] and cls["lyapunov"] == v   # the input is not changed
    if not named:
        assert out["classes"]["c"] == cls


@pytest.mark.parametrize("data", [{}, {"classes": []}, {"classes": {"c": 3}},
                                  {"classes": {"c": {"gains": {}, "lyapunov": "abs(x - x')"}}},
                                  {"classes": {"c": {"gains": {}, "states": ["x"],
                                                     "lyapunov": ["abs(x - x')"]}}}])
def test_a_malformed_class_is_left_for_the_kernel(data):
    assert name_inf_norm(data) == data


def test_a_spec_of_kind_auto_that_gives_gains_is_refused(tmp_path):
    # Moved from the kernel's loader to certify.spec: auto derives the gains.
    path = _spec(tmp_path, 'lyapunov = "inf_norm"', 'lyapunov = { kind = "auto" }')
    error = refused(load_spec, path, error=SpecError)
    assert fields(error, "file", "key", "cls") == {
        "kind": "SpecError", "file": str(path), "key": "classes.odd.gains", "cls": "odd"}
    assert "auto" in error.message and error.fix          # the kind that derives them


def test_a_spec_that_spells_the_inf_norm_and_omits_its_gains_gets_them_derived(tmp_path):
    # The spelling is named "inf_norm" before the kernel loads the spec, with or
    # without gains; without, certify derives them for inf_norm (it refused before).
    lines = ROAD.read_text().replace('lyapunov = "inf_norm"', "lyapunov = \"abs(x' - x)\"")
    path = tmp_path / "network.toml"
    path.write_text("\n".join(t for t in lines.splitlines() if not t.startswith("gains = ")))
    net = load_spec(path)
    assert {c.lyapunov for c in net.classes.values()} == {INF_NORM}
    assert all(c.gains is not None for c in net.classes.values())
    assert normalize(net)["classes"]["odd"]["lyapunov"] == INF_NORM

"""Simulation: truncation wiring, the runtime monitor, the CLI."""

import json
from fractions import Fraction
from pathlib import Path

import numpy as np
import pytest

from certify.synthesis.abstraction import abstract
from certify.cli import main
from certify.errors import DesignError
from certify.simulation import plot_run, simulate, truncate
from certify.spec import load_spec
from certify.synthesis.safety import LocalController, synthesize_safety
from tests.helpers import run_error

ROOT = Path(__file__).parent.parent
CASE = ROOT / "examples" / "road_traffic" / "network.toml"
CERT = ROOT / "tests" / "data" / "certificates" / "good.cert"
F = Fraction


@pytest.fixture(scope="module")
def case():
    net = load_spec(CASE)
    q = net.quotient()
    return net, {n: synthesize_safety(abstract(q, n, F(1, 10))) for n in q.nodes}


def test_truncation_wiring(case):
    net, _ = case
    t = truncate(net, 4)
    at = {label: k for k, label in enumerate(t.cells)}
    assert len(t.cells) == 16 and t.node[at["G1:2"]] == "G1:2"
    assert t.sources[at["G1:1"]] == (("cell", at["G1:2"]), ("cell", at["G1:3"]))
    assert t.sources[at["G1:2"]] == (("cell", at["G1:1"]),)
    # G1:3 reads G1:4 and G1:5, which is cut off: free in G1.odd's safe set.
    assert t.sources[at["G1:3"]] == (("cell", at["G1:4"]), ("free", "G1.odd"))
    # G3:2 reads y_0 = G2:1 through the link, and G3:1.
    assert t.sources[at["G3:2"]] == (("cell", at["G2:1"]), ("cell", at["G3:1"]))
    assert t.sources[at["G4:4"]] == (("cell", at["G4:2"]), ("cell", at["G4:3"]))


def test_certified_controllers_never_violate(case):
    net, ctrls = case
    for seed in range(3):
        run = simulate(net, ctrls, 12, 60, seed=seed)
        assert run.violations == 0 and run.domain_exits == 0
        x = run.states[..., 0]
        assert np.isfinite(x).all()
        g1 = [k for k, s in enumerate(run.truncation.subnet) if s == "G1"]
        assert (x[:, g1] > 5).all() and (x[:, g1] < 15).all()
        # random valid inputs: both lights occur
        assert set(np.unique(run.inputs[..., 0])) == {0.0, 1.0}


def test_a_node_without_a_controller_is_refused_naming_it(case):
    net, ctrls = case
    some = {n: c for n, c in ctrls.items() if n != "G1.odd"}
    with pytest.raises(DesignError) as err:
        simulate(net, some, 4, 2)
    assert (err.value.key, err.value.value) == ("--controllers", ["G1.odd"])
    assert "G1.odd" not in err.value.message   # the node is the value, said once


def test_the_monitor_counts_an_unsafe_controller(case):
    net, ctrls = case
    reckless = {}
    for name, c in ctrls.items():
        allowed = np.zeros_like(c.allowed)
        allowed[c.winning, 1] = True          # always green
        reckless[name] = LocalController(name, c.cls, c.grid, c.inputs, allowed)
    run = simulate(net, reckless, 6, 30, seed=0)
    assert run.violations > 0 and run.domain_exits > 0


def test_seeds_are_reproducible(case):
    net, ctrls = case
    a, b = simulate(net, ctrls, 5, 20, seed=7), simulate(net, ctrls, 5, 20, seed=7)
    assert np.array_equal(a.states, b.states)
    assert not np.array_equal(a.states, simulate(net, ctrls, 5, 20, seed=8).states)


def test_plot_writes_a_png(case, tmp_path):
    net, ctrls = case
    path = tmp_path / "fig.png"
    plot_run(simulate(net, ctrls, 4, 10, seed=1), path)
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_simulate_command(tmp_path, capsys):
    out = tmp_path / "ctrl"
    assert main(["synthesize", str(CASE), "--cert", str(CERT), "--out", str(out)]) == 0
    capsys.readouterr()
    names = sorted(p.name for p in out.iterdir())   # portable names; the node is inside
    assert "G1-2.json" in names and not any(":" in n for n in names)
    assert json.loads((out / "G1-2.json").read_text())["node"] == "G1:2"
    code = main(["simulate", str(CASE), "--cert", str(CERT), "--controllers", str(out),
                 "--cells", "8", "--steps", "25", "--seed", "3", "--json",
                 "--plot", str(tmp_path / "f.png")])
    report = json.loads(capsys.readouterr().out)
    assert code == 0 and report["violations"] == 0 and report["cells"] == 32
    assert (tmp_path / "f.png").exists()
    (out / "G1.odd.json").unlink()
    code, _, _, shown = run_error("simulate", str(CASE), "--cert", str(CERT), "--controllers",
                                  str(out), "--cells", "3", "--steps", "2")
    assert code != 0 and shown.file == str(out / "G1.odd.json")
    # the nodes left without a controller, and the option that named the store
    assert (shown.key, shown.value) == ("--controllers", ["G1.odd", "G2.odd"])   # one file

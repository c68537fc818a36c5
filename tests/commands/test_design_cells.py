"""``certify design --cells N`` certifies the finite network it designs (issue 11).

The certificate used to embed the infinite network while the design was
made on the truncated quotient, so ``certify check`` refused it. Now it
embeds the truncation's finite network, and design, check, synthesize,
check-controller and simulate all work on it.
"""

import json
from fractions import Fraction as F

import pytest

from certify.errors import DesignError
from certify.parameters.truncation import finite_network, truncated
from certify.spec import load_spec, normalize, to_toml
from tests.helpers import ROOT, run

CASE = ROOT / "examples/road_traffic/network.toml"


@pytest.fixture(scope="module")
def designed(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("cells")
    assert run("keygen", tmp / "keys")[0] == 0
    code, out, err = run("design", CASE, "--precision", "4/5", "--eta-x", "1/10", "--cells", "7",
                         "--key", tmp / "keys/certify.key", "-o", tmp / "t7.cert")
    assert code == 0, err
    return tmp, out


def _payload(tmp):
    from certify.synthesis.payload import read_payload
    return read_payload(tmp / "t7.cert")[0]


def test_the_certificate_embeds_the_seven_cells_of_every_subnetwork(designed):
    tmp, out = designed
    net = _payload(tmp)["network"]
    assert net["subnetworks"] == {} and net["links"] == []
    kept = {f"G{g}_{n}" for g in range(1, 5) for n in range(1, 8)}
    free = {n for n, e in net["nodes"].items() if e["class"].endswith("_free")}
    assert set(net["nodes"]) == kept | free
    # cell 7 is odd and reads cells 8 and 9: free nodes stand for them
    assert free == {f"G{g}_{n}" for g in range(1, 5) for n in (8, 9)}
    assert net["nodes"]["G1_7"]["neighbours"] == ["G1_8", "G1_9"]
    # links followed: G3's cell 2 reads y_0 = G2's cell 1
    assert net["nodes"]["G3_2"]["neighbours"] == ["G2_1", "G3_1"]
    assert net["nodes"]["G3_8"]["safe_set"] == {"x": ["10", "25"]}
    assert _payload(tmp)["design"]["cells"] == 7
    assert "the truncated network it certifies" in out


def test_check_folds_exactly_what_was_designed(designed):
    tmp, _ = designed
    code, out, _ = run("check", tmp / "t7.cert", "--pub", tmp / "keys/certify.pub")
    assert code == 0 and "VALID" in out
    p = _payload(tmp)
    # one parameters entry per plain node: the kernel's quotient of the finite network
    assert set(p["parameters"]) == set(p["network"]["nodes"])


def test_synthesize_check_controller_and_simulate_run_on_it(designed, monkeypatch):
    tmp, _ = designed
    monkeypatch.setenv("CERTIFY_WORKERS", "0")
    cert, pub = tmp / "t7.cert", tmp / "keys/certify.pub"
    assert run("synthesize", cert, "--pub", pub, "--out", tmp / "ctl")[0] == 0
    code, out, _ = run("check-controller", cert, tmp / "ctl", "--pub", pub)
    assert code == 0 and "36 of 36 controllers SAFE" in out
    code, out, _ = run("simulate", tmp / "t7.network.toml", "--cert", cert, "--controllers",
                       tmp / "ctl", "--steps", "20", "--json")
    got = json.loads(out)
    assert code == 0 and got["violations"] == 0 and got["cells"] == 36


def test_the_written_spec_loads_to_the_certified_network(designed):
    tmp, _ = designed
    assert normalize(load_spec(tmp / "t7.network.toml")) == _payload(tmp)["network"]


def test_a_free_node_may_go_anywhere_in_its_safe_set():
    net = finite_network(load_spec(CASE), 3)
    free = net.classes["odd_free"]
    assert free.internal == () and free.lyapunov == "inf_norm" and free.gains is None
    # x+ = (x + u)/2, u at every corner value of the free nodes' safe sets
    assert free.input_set == (("set", (F(5), F(10), F(15), F(25))),)
    assert {n: e["neighbours"] for n, e in net.nodes.items() if n.startswith("G4_")} == {
        "G4_1": ["G4_2", "G4_3"], "G4_2": ["G3_1", "G4_1"], "G4_3": ["G4_4", "G4_5"],
        "G4_4": [], "G4_5": []}
    assert truncated(load_spec(CASE), 3).classes["odd_free"].gains is not None


@pytest.mark.parametrize("example", ["road_traffic", "rooms", "platoon", "heterogeneous"])
def test_to_toml_reads_back_the_same_network(example, tmp_path):
    net = load_spec(ROOT / "examples" / example / "network.toml")
    for form in (normalize(net), normalize(truncated(net, 2))):
        (tmp_path / "n.toml").write_text(to_toml(form, "a comment\nover two lines"))
        assert normalize(load_spec(tmp_path / "n.toml")) == form


def test_a_truncation_too_large_for_a_certificate_is_refused():
    with pytest.raises(DesignError, match="more than the 4096 a certificate may carry") as err:
        finite_network(load_spec(CASE), 2000)
    assert err.value.key == "--cells"

"""Quotient node identity and exact in-neighbour sets (issue 10, families 6, 10).

A node is a structural key, (subnet, "class", name), (subnet, "cell", n)
or ("node", name); its printed name cannot be spelled by a class name. A
cell whose in-neighbours (per slot, over the unrefined nodes) differ from
the rest of its class gets its own node, so internal inputs are exact per
cell; and every cell's in-neighbours must bring its class's internal inputs.
"""

import copy
from fractions import Fraction as F
from pathlib import Path

import pytest

from certify.synthesis.abstraction import abstract
from certify.check.controller import _range, internal_box
from certify.check.errors import SpecError
from certify.check.network import load_network
from certify.spec import load_spec
from certify.synthesis.safety import synthesize_safety
from certify.spec import normalize

ROOT = Path(__file__).resolve().parents[1]
CASE = load_spec(ROOT / "examples" / "road_traffic" / "network.toml")
BASE = normalize(CASE)


def _cell2(exc_class, offsets):
    """The case study with class odd renamed cell2 and G1's cell 2 edited."""
    d = copy.deepcopy(BASE)
    d["classes"]["cell2"] = d["classes"].pop("odd")
    for s in d["subnetworks"].values():
        s["residues"][0] = "cell2"
        s["offsets"]["cell2"] = s["offsets"].pop("odd")
    d["subnetworks"]["G1"]["exceptions"]["2"] = {"class": exc_class, "offsets": offsets}
    return d


def test_a_class_named_cell2_and_the_exceptional_cell_2_are_two_nodes():
    q = load_network(_cell2("single", [-1])).quotient()
    assert q.nodes["G1.cell2"].cls.name == "cell2"
    assert q.nodes["G1.cell2"].key == ("G1", "class", "cell2")
    assert q.nodes["G1:2"].cls.name == "single"
    assert q.nodes["G1:2"].key == ("G1", "cell", 2)


def test_a_cell_short_of_in_neighbours_is_refused_though_its_class_node_has_enough():
    # Class cell2 needs two internal inputs; the exceptional cell 2 of that
    # class has one in-neighbour. Merged into the regular node, it was hidden.
    with pytest.raises(SpecError) as info:
        load_network(_cell2("cell2", [-1])).quotient()
    assert str(info.value) == (
        "key 'classes.cell2.internal': class cell2: cell G1:2 has 2 internal inputs but "
        "its in-neighbours provide 1 outputs (value: 2); breaks (2). Fix: give one internal "
        "input per in-neighbour output")


def test_an_exceptional_cell_of_a_class_with_too_few_offsets_is_refused():
    # G1's regular odd cells read cells n+1, n+2; let cell 1 of class single
    # (one internal input) sit at a regular odd residue of a period-1 net.
    d = copy.deepcopy(BASE)
    d["subnetworks"]["G1"]["exceptions"]["4"] = {"class": "odd", "offsets": [-1]}
    with pytest.raises(SpecError, match="^key 'classes.odd.internal': class odd: cell G1:4 has 2"):
        load_network(d).quotient()


def _image(node):
    box = dict(zip(node.cls.states, node.safe_set))
    return [_range(t, node.cls.states, box) for t in node.cls.output_map]


def test_every_case_study_cell_has_its_exact_internal_box():
    q = CASE.quotient()
    for subnet in CASE.subnetworks:
        for n in range(1, 21):
            exact = []
            for ref in CASE.neighbours_of(subnet, n):
                exact += _image(q.nodes[CASE.node_of(ref)])
            assert internal_box(q, CASE.node_of((subnet, n))) == tuple(exact), (subnet, n)


def test_g3_cell_2_reads_g2_cell_1_exactly():
    assert CASE.node_of("G3:2") == "G3:2"
    q = CASE.quotient()
    assert q.slot_sources("G3:2") == [["G2:1"], ["G3.odd"]]
    assert internal_box(q, "G3:2") == ((F(5), F(15)), (F(10), F(25)))
    # With G3's cell 2 apart, G3.even keeps what G3.odd keeps (same safe set).
    pairs = {n: int(synthesize_safety(abstract(q, n, F(1, 10))).allowed.sum())
             for n in ("G3.even", "G3.odd", "G3:2")}
    assert pairs["G3.even"] == pairs["G3.odd"] == 244 and pairs["G3:2"] >= 244

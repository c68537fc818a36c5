"""Tests that kill mutants of the network model and the LP dual check.

Every refusal of ``certify/check/network.py`` is pinned by its whole
rendered message (file, key, class, value, equation, fix), every size
bound at the bound and one past it, and the fold by exact node names,
edges and boundaries. Every refusal path of
``certify/check/optimality.py`` is exercised by a certificate tampered
in one field, and each numeric comparison at its boundary, on small
networks whose LP optimum and dual are known by hand.
"""

import copy
import dataclasses
from fractions import Fraction as F

import pytest
from hypothesis import example, given, strategies as st

from certify import api
from certify.check.controller import _Image, internal_box
from certify.check.errors import FormatError, SpecError
from certify.check.network import Edge, Quotient, load_network, node_name
from certify.check.scots import parse_scots
from certify.check import expr, optimality as opt, verify
from certify.explain import detail
from certify.spec import load_spec, normalize
from certify.synthesis.abstraction import abstract
from certify.synthesis.safety import synthesize_safety
from tests.helpers import ROOT, SCOTS_TEXT, SIGNER_PUB, build, fields, refused
from tests.test_fuzz_spec import CASE as CASE_SPEC

CASE = load_spec(ROOT / "examples" / "road_traffic" / "network.toml")
BASE = normalize(CASE)
LONG = "x" * 50


def S(path, value):
    """Return an edit that sets one key of a nested dict."""
    def edit(d):
        *head, last = path
        for k in head:
            d = d[k]
        d[last] = value
    return edit


def D(path):
    """Return an edit that deletes one key of a nested dict."""
    def edit(d):
        *head, last = path
        for k in head:
            d = d[k]
        del d[last]
    return edit


def edited(edit):
    """Return a deep copy of the case study after `edit` (or its result)."""
    d = copy.deepcopy(BASE)
    out = edit(d)
    return d if out is None else out


def refusal(data, file="net.json"):
    """Return the SpecError that loading and folding `data` raises."""
    with pytest.raises(SpecError) as info:
        load_network(data, file=file).quotient()
    return info.value


C = ["classes", "single"]
G = ["subnetworks", "G1"]


def _two_outputs(d):
    c = copy.deepcopy(d["classes"]["single"])
    c["outputs"], c["output_map"] = ["y", "z"], {"y": "x", "z": "x"}
    d["classes"]["two"] = c


def _other_states(d):
    c = copy.deepcopy(d["classes"]["odd"])
    c.update(states=["z"], dynamics={"z": "z"}, output_map={"y": "z"},
             state_set={"z": ["0", "1"]}, safe_set={"z": ["0", "1"]})
    d["classes"]["two"] = c
    g3 = d["subnetworks"]["G3"]
    g3["residues"][0] = "two"
    g3["offsets"]["two"] = g3["offsets"].pop("odd")


def _mixed_slot(d):
    # A.a reads n+1 and n+3: (b, c) at odd residues, (c, b) at the others,
    # so slot 0 brings 2 outputs in one cell and 1 in another (3 in both).
    leaf = copy.deepcopy(d["classes"]["single"])
    leaf.update(internal=[], dynamics={"x": "17/30*x + 5*u"})
    two = copy.deepcopy(leaf)
    two["outputs"], two["output_map"] = ["y", "z"], {"y": "x", "z": "x"}
    a = copy.deepcopy(d["classes"]["single"])
    a.update(internal=["w1", "w2", "w3"], dynamics={"x": "17/30*x + 1/10*w1 + 1/10*w2 + 5*u"})
    return {"classes": {"a": a, "b": two, "c": leaf},
            "subnetworks": {"A": {"period": 4, "residues": ["a", "b", "a", "c"],
                                  "offsets": {"a": [1, 3], "b": [], "c": []}}}}


REFUSALS = [
    pytest.param(lambda d: ["n"] * 30,
                 "net.json: key 'network': expected a table (value: ['n', 'n', 'n', 'n', 'n', 'n', 'n', 'n',)", id="net_not_table"),
    pytest.param(S(["zzz"], 1),
                 "net.json: key 'network': unknown key 'zzz'. Fix: use classes, subnetworks, nodes, links and tables", id="net_extra"),
    pytest.param(S(["classes"], [LONG]),
                 "net.json: key 'classes': expected a table (value: ['xxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxx)", id="classes_not_table"),
    pytest.param(S(["classes"], {}),
                 "net.json: key 'classes': a network needs 1 to 256 classes (value: 0)", id="classes_empty"),
    pytest.param(lambda d: d["classes"].update({"9bad": d["classes"]["single"]}),
                 "net.json: key 'classes': not a valid class name (value: 9bad)", id="class_name"),
    pytest.param(S(C, LONG),
                 "net.json: key 'classes.single': class single: expected a table (value: 'xxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxx)", id="class_not_table"),
    pytest.param(S(C + ["zz"], 1),
                 "net.json: key 'classes.single': class single: unknown key 'zz'. Fix: use only ['dynamics', 'gains', 'input_set', 'inputs', 'internal', 'lyapunov', 'output_map', 'outputs', 'parameters', 'proof', 'safe_set', 'state_set', 'states']", id="class_extra"),
    pytest.param(D(C + ["safe_set"]),
                 "net.json: key 'classes.single': class single: missing key 'safe_set'", id="class_missing"),
    pytest.param(S(C + ["states"], LONG),
                 "net.json: key 'classes.single.states': class single: expected a list of at most 32 names (value: 'xxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxx)", id="names_not_list"),
    pytest.param(S(C + ["states"], [f"s{i}" for i in range(33)]),
                 "net.json: key 'classes.single.states': class single: expected a list of at most 32 names (value: ['s0', 's1', 's2', 's3', 's4', 's5', 's6)", id="names_too_many"),
    pytest.param(S(C + ["inputs"], ["u", "9" + LONG]),
                 "net.json: key 'classes.single.inputs': class single: not a valid variable name (value: '9xxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxx). Fix: use letters, digits and _ ('r' is reserved for gains)", id="names_bad"),
    pytest.param(S(C + ["inputs"], ["r"]),
                 "net.json: key 'classes.single.inputs': class single: not a valid variable name (value: 'r'). Fix: use letters, digits and _ ('r' is reserved for gains)", id="names_r"),
    pytest.param(S(C + ["outputs"], [3]),
                 "net.json: key 'classes.single.outputs': class single: not a valid variable name (value: 3). Fix: use letters, digits and _ ('r' is reserved for gains)", id="names_nonstr"),
    pytest.param(S(C + ["internal"], ["w", "w"]),
                 "net.json: key 'classes.single.internal': class single: duplicate name (value: ['w', 'w'])", id="names_dup"),
    pytest.param(S(C + ["states"], []),
                 "net.json: key 'classes.single': class single: state, input, internal and parameter names must be distinct and states non-empty", id="states_empty"),
    pytest.param(S(C + ["internal"], ["x"]),
                 "net.json: key 'classes.single': class single: state, input, internal and parameter names must be distinct and states non-empty", id="names_clash"),
    pytest.param(S(C + ["dynamics"], "x"),
                 "net.json: key 'classes.single.dynamics': class single: expected a table (value: 'x')", id="dyn_not_table"),
    pytest.param(S(C + ["dynamics"], {"z": "x"}),
                 "net.json: key 'classes.single.dynamics': class single: dynamics must give exactly ['x'] (value: ['z'])", id="dyn_keys"),
    pytest.param(S(C + ["dynamics", "x"], "x +"),
                 "net.json: key 'classes.single.dynamics.x': class single: unexpected end in expression 'x +'. Fix: write e.g. '17/30*x + 3/20*w1 + 5*u'", id="dyn_parse"),
    pytest.param(S(C + ["dynamics", "x"], "x + y"),
                 "net.json: key 'classes.single.dynamics.x': class single: unknown name 'y' (value: x + y). Fix: use only ['u', 'w', 'x']", id="dyn_unknown"),
    pytest.param(S(C + ["output_map"], {}),
                 "net.json: key 'classes.single.output_map': class single: output_map must give exactly ['y'] (value: [])", id="out_keys"),
    pytest.param(S(C + ["output_map", "y"], "u"),
                 "net.json: key 'classes.single.output_map.y': class single: unknown name 'u' (value: u). Fix: use only ['x']", id="out_unknown"),
    pytest.param(S(C + ["state_set"], {"z": ["0", "1"]}),
                 "net.json: key 'classes.single.state_set': class single: expected bounds for exactly ['x'] (value: ['z'])", id="box_keys"),
    pytest.param(S(C + ["state_set", "x"], ["0", "1", "2" * 40]),
                 "net.json: key 'classes.single.state_set.x': class single: an interval is [lo, hi] (value: ['0', '1', '2222222222222222222222222222)", id="box_shape"),
    pytest.param(S(C + ["safe_set", "x"], ["3", "2.5"]),
                 "net.json: key 'classes.single.safe_set.x': class single: empty interval (lo > hi) (value: [3, 5/2]). Fix: swap the bounds", id="box_empty"),
    pytest.param(S(C + ["safe_set", "x"], ["3", "x"]),
                 'net.json: key \'classes.single.safe_set.x\': not an exact number (value: x). Fix: write "p/q" or an integer or a decimal', id="box_bad_number"),
    pytest.param(S(C + ["input_set", "u"], {"set": []}),
                 "net.json: key 'classes.single.input_set.u': class single: a finite set is {set = [v1, v2, ...]}", id="set_shape"),
    pytest.param(S(C + ["input_set", "u"], {"set": ["1"], "z": 1}),
                 "net.json: key 'classes.single.input_set.u': class single: a finite set is {set = [v1, v2, ...]}", id="set_extra"),
    pytest.param(S(C + ["input_set", "u"], {"set": [str(i) for i in range(4097)]}),
                 "net.json: key 'classes.single.input_set.u': class single: a finite set is {set = [v1, v2, ...]}", id="set_too_big"),
    pytest.param(S(C + ["input_set", "u"], {"set": "1"}),
                 "net.json: key 'classes.single.input_set.u': class single: a finite set is {set = [v1, v2, ...]}", id="set_not_list"),
    pytest.param(S(C + ["state_set", "x"], {"set": ["1"]}),
                 "net.json: key 'classes.single.state_set.x': class single: an interval is [lo, hi] (value: {'set': ['1']})", id="state_set_finite"),
    pytest.param(S(C + ["lyapunov"], "abs(x - z')"),
                 "net.json: key 'classes.single.lyapunov': class single: V is an expression, which certify cannot prove: name a kind of V (value: abs(x - z')); breaks (16)–(18). Fix: write \"inf_norm\" (also for max(abs(x - x'), ...)), {kind = \"weighted_inf_norm\", weights = {x = \"2\", ...}}, {kind = \"quadratic\", P = [[...], ...]}, or omit it", id="lyap_expression"),
    pytest.param(D(C + ["gains", "ell"]),
                 "net.json: key 'classes.single.gains': class single: missing gain 'ell'; breaks (16)–(18)", id="gains_keys"),
    pytest.param(S(C + ["gains", "aaa"], "r"),
                 "net.json: key 'classes.single.gains': class single: unknown gain 'aaa'; breaks (16)–(18). Fix: give exactly ['psi_lower', 'psi_upper', 'kappa', 'rho_w', 'rho_u', 'gamma_hat', 'ell']", id="gains_extra"),
    pytest.param(S(C + ["gains", "kappa"], "x*r"),
                 "net.json: key 'classes.single.gains.kappa': class single: unknown name 'x' (value: x*r). Fix: use only ['r']", id="gain_unknown"),
    pytest.param(S(["subnetworks"], 5),
                 "net.json: key 'subnetworks': expected a table (value: 5)", id="subnets_not_table"),
    pytest.param(lambda d: d["subnetworks"].update({"9G": d["subnetworks"]["G1"]}),
                 "net.json: key 'subnetworks': not a valid sub-network name (value: 9G)", id="subnet_name"),
    pytest.param(S(G, [1]),
                 "net.json: key 'subnetworks.G1': expected a table (value: [1])", id="subnet_not_table"),
    pytest.param(S(G + ["zz"], 1),
                 "net.json: key 'subnetworks.G1': unknown key 'zz'. Fix: use period, residues, offsets, exceptions, safe_set", id="subnet_extra"),
    pytest.param(D(G + ["period"]),
                 "net.json: key 'subnetworks.G1.period': expected an integer in [1, 256] (value: None)", id="period_missing"),
    pytest.param(S(G + ["period"], 0),
                 "net.json: key 'subnetworks.G1.period': expected an integer in [1, 256] (value: 0)", id="period_zero"),
    pytest.param(S(G + ["period"], 257),
                 "net.json: key 'subnetworks.G1.period': expected an integer in [1, 256] (value: 257)", id="period_257"),
    pytest.param(S(G + ["period"], True),
                 "net.json: key 'subnetworks.G1.period': expected an integer in [1, 256] (value: True)", id="period_bool"),
    pytest.param(S(G + ["period"], "2" * 50),
                 "net.json: key 'subnetworks.G1.period': expected an integer in [1, 256] (value: '222222222222222222222222222222222222222)", id="period_str"),
    pytest.param(S(G + ["residues"], ["odd"] * 30),
                 "net.json: key 'subnetworks.G1.residues': residues must list the class of each of the 2 residues (value: ['odd', 'odd', 'odd', 'odd', 'odd', 'odd)", id="residues_len"),
    pytest.param(S(G + ["residues"], ["odd", "z" * 50]),
                 "net.json: key 'subnetworks.G1.residues': unknown class 'zzzzzzzzzzzzzzzzzzzzzzzzzzzzzzzzzzzzzzz. Fix: use one of ['even', 'odd', 'single']", id="residues_class"),
    pytest.param(S(G + ["residues"], ["odd", 3]),
                 "net.json: key 'subnetworks.G1.residues': unknown class 3. Fix: use one of ['even', 'odd', 'single']", id="residues_nonstr"),
    pytest.param(S(G + ["offsets"], {"odd": [1]}),
                 "net.json: key 'subnetworks.G1.offsets': offsets must give the in-neighbour offsets of each class in residues (value: ['odd']). Fix: give offsets for exactly ['even', 'odd']", id="offsets_keys"),
    pytest.param(S(G + ["offsets", "odd"], "1" * 50),
                 "net.json: key 'subnetworks.G1.offsets.odd': expected a list of at most 32 integer offsets (value: '111111111111111111111111111111111111111)", id="offsets_not_list"),
    pytest.param(S(G + ["offsets", "odd"], list(range(1, 34))),
                 "net.json: key 'subnetworks.G1.offsets.odd': expected a list of at most 32 integer offsets (value: [1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, )", id="offsets_too_many"),
    pytest.param(S(G + ["offsets", "odd"], [1, 0]),
                 "net.json: key 'subnetworks.G1.offsets.odd': offset 0 would make a cell its own in-neighbour (value: 0). Fix: N_i excludes i: remove the 0", id="offset_zero"),
    pytest.param(S(G + ["offsets", "odd"], [10001]),
                 "net.json: key 'subnetworks.G1.offsets.odd': expected an integer in [-10000, 10000] (value: 10001)", id="offset_big"),
    pytest.param(S(G + ["offsets", "odd"], [-10001]),
                 "net.json: key 'subnetworks.G1.offsets.odd': expected an integer in [-10000, 10000] (value: -10001)", id="offset_small"),
    pytest.param(S(G + ["exceptions"], []),
                 "net.json: key 'subnetworks.G1.exceptions': expected a table (value: [])", id="exc_not_table"),
    pytest.param(S(G + ["exceptions"], {str(i): {"class": "single", "offsets": [-1]} for i in range(1, 258)}),
                 "net.json: key 'subnetworks.G1.exceptions': too many exceptional cells (value: 257)", id="exc_too_many"),
    pytest.param(S(G + ["exceptions"], {"0": {"class": "single", "offsets": [1]}}),
                 "net.json: key 'subnetworks.G1.exceptions.0': an exceptional cell is a positive integer index (value: 0)", id="exc_cell_zero"),
    pytest.param(S(G + ["exceptions"], {"12345678": {"class": "single", "offsets": [1]}}),
                 "net.json: key 'subnetworks.G1.exceptions.12345678': an exceptional cell is a positive integer index (value: 12345678)", id="exc_cell_big"),
    pytest.param(S(G + ["exceptions", "2"], {"class": "single"}),
                 "net.json: key 'subnetworks.G1.exceptions.2': an exceptional cell has exactly class and offsets (value: ['class'])", id="exc_keys"),
    pytest.param(S(G + ["exceptions", "2", "class"], "nope"),
                 "net.json: key 'subnetworks.G1.exceptions.2.class': unknown class 'nope'. Fix: use one of ['even', 'odd', 'single']", id="exc_class"),
    pytest.param(S(G + ["exceptions", "2", "offsets"], [0]),
                 "net.json: key 'subnetworks.G1.exceptions.2.offsets': offset 0 would make a cell its own in-neighbour (value: 0). Fix: N_i excludes i: remove the 0", id="exc_offsets"),
    pytest.param(S(["nodes"], []),
                 "net.json: key 'nodes': expected a table (value: [])", id="nodes_not_table"),
    pytest.param(S(["nodes", "9n"], {"class": "single"}),
                 "net.json: key 'nodes': not a valid node name (or it clashes with a sub-network) (value: 9n)", id="node_name"),
    pytest.param(S(["nodes", "G1"], {"class": "single"}),
                 "net.json: key 'nodes': not a valid node name (or it clashes with a sub-network) (value: G1)", id="node_clash"),
    pytest.param(S(["nodes", "n"], 3),
                 "net.json: key 'nodes.n': expected a table (value: 3)", id="node_not_table"),
    pytest.param(S(["nodes", "n"], {"class": "single", "zz": 1}),
                 "net.json: key 'nodes.n': a node has class, neighbours and optionally safe_set (value: ['class', 'zz'])", id="node_keys"),
    pytest.param(S(["nodes", "n"], {"neighbours": []}),
                 "net.json: key 'nodes.n': a node has class, neighbours and optionally safe_set (value: ['neighbours'])", id="node_no_class"),
    pytest.param(S(["nodes", "n"], {"class": "single", "neighbours": "G1:1"}),
                 "net.json: key 'nodes.n.neighbours': expected a list of at most 32 node names or SUBNET:INDEX cells (value: 'G1:1')", id="node_neigh_not_list"),
    pytest.param(S(["nodes", "n"], {"class": "single", "neighbours": ["G" * 80]}),
                 "net.json: key 'nodes.n.neighbours': a neighbour is a node name or a SUBNET:INDEX cell (value: ['GGGGGGGGGGGGGGGGGGGGGGGGGGGGGGGGGGGGGG)", id="node_neigh_long"),
    pytest.param(S(["nodes", "n"], {"class": "single", "neighbours": [1]}),
                 "net.json: key 'nodes.n.neighbours': a neighbour is a node name or a SUBNET:INDEX cell (value: [1])", id="node_neigh_nonstr"),
    pytest.param(S(["nodes", "n"], {"class": "single", "neighbours": ["G1:1"] * 33}),
                 "net.json: key 'nodes.n.neighbours': expected a list of at most 32 node names or SUBNET:INDEX cells (value: ['G1:1', 'G1:1', 'G1:1', 'G1:1', 'G1:1',)", id="node_neigh_many"),
    pytest.param(S(["nodes", "n"], {"class": "nope", "neighbours": ["G1:1"]}),
                 "net.json: key 'nodes.n.class': unknown class 'nope'. Fix: use one of ['even', 'odd', 'single']", id="node_class"),
    pytest.param(S(["nodes", "n"], {"class": "single", "neighbours": ["n"]}),
                 "net.json: key 'nodes.n.neighbours': node n lists itself as an in-neighbour (value: n). Fix: N_i excludes i: remove it", id="node_self"),
    pytest.param(S(["nodes", "n"], {"class": "single", "neighbours": ["G9:1"]}),
                 "net.json: unknown cell reference 'G9:1'. Fix: write SUBNET:INDEX (e.g. G1:3) or a node name", id="node_unknown_ref"),
    pytest.param(S(["nodes", "n"], {"class": "single", "neighbours": ["G1:1"], "safe_set": {"x": ["2", "1"]}}),
                 "net.json: key 'nodes.n.safe_set.x': class single: empty interval (lo > hi) (value: [2, 1]). Fix: swap the bounds", id="node_safe"),
    pytest.param(S(["links"], {}),
                 "net.json: key 'links': expected a list of at most 1024 links (value: {})", id="links_not_list"),
    pytest.param(S(["links"], [{"source": "G1:1", "target": "G3", "cell": -i} for i in range(1025)]),
                 "net.json: key 'links': expected a list of at most 1024 links (value: [{'source': 'G1:1', 'target': 'G3', 'cel)", id="links_too_many"),
    pytest.param(S(["links", 0], "G"),
                 "net.json: key 'links[0]': expected a table (value: 'G')", id="link_not_table"),
    pytest.param(S(["links", 0], {"source": "G2:1", "target": "G3"}),
                 'net.json: key \'links[0]\': a link has exactly source, target and cell (value: [\'source\', \'target\']). Fix: e.g. {source = "G2:7", target = "G3", cell = 0}', id="link_keys"),
    pytest.param(S(["links", 0, "target"], "G9" * 30),
                 "net.json: key 'links[0].target': unknown sub-network 'G9G9G9G9G9G9G9G9G9G9G9G9G9G9G9G9G9G9G9G. Fix: use one of ['G1', 'G2', 'G3', 'G4']", id="link_target"),
    pytest.param(S(["links", 0, "target"], 3),
                 "net.json: key 'links[0].target': unknown sub-network 3. Fix: use one of ['G1', 'G2', 'G3', 'G4']", id="link_target_nonstr"),
    pytest.param(S(["links", 0, "cell"], 1),
                 "net.json: key 'links[0].cell': expected an integer in [-10000, 0] (value: 1)", id="link_cell_pos"),
    pytest.param(S(["links", 0, "cell"], -10001),
                 "net.json: key 'links[0].cell': expected an integer in [-10000, 0] (value: -10001)", id="link_cell_low"),
    pytest.param(S(["links", 0, "source"], 1),
                 "net.json: key 'links[0].source': source is SUBNET:INDEX or a node name", id="link_source_nonstr"),
    pytest.param(S(["links", 0, "source"], "G" * 81),
                 "net.json: key 'links[0].source': source is SUBNET:INDEX or a node name", id="link_source_long"),
    pytest.param(lambda d: d["links"].append({"source": "G1:1", "target": "G3", "cell": 0}),
                 "net.json: key 'links[2]': two links feed the same virtual cell (value: 0)", id="link_dup"),
    pytest.param(lambda d: d["links"].append({"source": "G3:0", "target": "G4", "cell": -1}),
                 "net.json: key 'links': a link's source must be a real cell (index >= 1) (value: G3:0)", id="link_source_virtual"),
    pytest.param(S(["links", 0, "source"], "G9:1"),
                 "net.json: unknown cell reference 'G9:1'. Fix: write SUBNET:INDEX (e.g. G1:3) or a node name", id="link_source_unknown"),
    pytest.param(lambda d: d.update(subnetworks={}, nodes={}, links=[]),
                 "net.json: key 'network': a network needs at least one sub-network or node", id="empty_net"),
    pytest.param(S(C + ["state_set"], "x"),
                 "net.json: key 'classes.single.state_set': class single: expected a table "
                 "(value: 'x')", id="box_not_table"),
    pytest.param(S(C + ["output_map"], "y"),
                 "net.json: key 'classes.single.output_map': class single: expected a table "
                 "(value: 'y')", id="out_not_table"),
    pytest.param(_other_states,
                 "net.json: key 'subnetworks.G3.safe_set': a sub-network safe_set needs all its "
                 "classes to share state names", id="subnet_safe_states"),
    pytest.param(S(G + ["exceptions", "2", "offsets"], [-1, 1]),
                 "key 'classes.single.internal': class single: cell G1:2 has 1 internal inputs "
                 "but its in-neighbours provide 2 outputs (value: 1); breaks (2). Fix: give one "
                 "internal input per in-neighbour output", id="slots_total"),
    pytest.param(_mixed_slot,
                 "key 'A.a': class a: slot 0 of A.a is fed by nodes with different "
                 "output dimensions (value: ['A.b', 'A.c'])", id="slots_dims"),
]


@pytest.mark.parametrize("edit, message", REFUSALS)
def test_every_refusal_of_the_network_names_key_class_value_and_fix(edit, message):
    assert str(refusal(edited(edit))) == message


def test_a_refusal_without_a_file_names_none():
    err = refusal(edited(S(["zzz"], 1)), file=None)
    assert (err.file, err.key, err.value) == (None, "network", None)
    assert str(err) == "key 'network': unknown key 'zzz'. Fix: use classes, subnetworks, nodes, links and tables"


# --- size bounds: accepted at the bound, refused one past it -------------


def _many_classes(n):
    return {"classes": {f"c{k}": copy.deepcopy(BASE["classes"]["single"]) for k in range(n)},
            "nodes": {"n": {"class": "c0"}}}


def _many_subnets(n):
    sub = {"period": 1, "residues": ["single"], "offsets": {"single": [-1]}}
    return {"classes": {"single": BASE["classes"]["single"]},
            "subnetworks": {f"S{k}": copy.deepcopy(sub) for k in range(n)}}


def _many_nodes(n):
    return {"classes": {"single": BASE["classes"]["single"]},
            "nodes": {f"n{k}": {"class": "single"} for k in range(n)}}


def _many_links(n):
    d = copy.deepcopy(BASE)
    d["links"] = [{"source": "G1:1", "target": "G3", "cell": -k} for k in range(n)]
    return d


@pytest.mark.parametrize("make, n, field, message", [
    (_many_classes, 256, "classes", "key 'classes': a network needs 1 to 256 classes (value: 257)"),
    (_many_subnets, 256, "subnetworks", "key 'subnetworks': too many sub-networks (value: 257)"),
    (_many_nodes, 4096, "nodes", "key 'nodes': too many finite nodes (value: 4097)"),
    (_many_links, 1024, "links", "key 'links': expected a list of at most 1024 links (value: [{'source': 'G1:1', 'target': 'G3', 'cel)"),
])
def test_collection_sizes_are_bounded_exactly(make, n, field, message):
    assert len(getattr(load_network(make(n)), field)) == n
    assert str(refusal(make(n + 1), file=None)) == message


def _period(n):
    def edit(d):
        g1 = d["subnetworks"]["G1"]
        g1.update(period=n, residues=["odd", "even"] * (n // 2) + ["odd"] * (n % 2))
        if n == 1:
            del g1["offsets"]["even"]
    return edit


@pytest.mark.parametrize("edit, ok", [
    (S(C + ["internal"], ["w"] + [f"w{k}" for k in range(31)]), True),
    (S(C + ["internal"], ["w"] + [f"w{k}" for k in range(32)]), False),
    (S(C + ["internal"], ["w", "w" * 64]), True),
    (S(C + ["internal"], ["w", "w" * 65]), False),
    (S(C + ["input_set", "u"], {"set": [str(k) for k in range(4096)]}), True),
    (S(C + ["input_set", "u"], {"set": [str(k) for k in range(4097)]}), False),
    (S(C + ["input_set", "u"], {"set": ["1/2"]}), True),
    (S(C + ["input_set", "u"], {"set": []}), False),
    (_period(1), True),
    (S(G + ["period"], 0), False),
    (_period(256), True),
    (_period(257), False),
    (S(G + ["offsets", "odd"], list(range(1, 33))), True),
    (S(G + ["offsets", "odd"], list(range(1, 34))), False),
    (S(G + ["offsets", "odd"], [10000, -10000]), True),
    (S(G + ["offsets", "odd"], [10001]), False),
    (S(G + ["offsets", "odd"], [-10001]), False),
    (S(G + ["exceptions"], {str(k): {"class": "single", "offsets": [-1]}
                            for k in range(1, 257)}), True),
    (S(G + ["exceptions"], {str(k): {"class": "single", "offsets": [-1]}
                            for k in range(1, 258)}), False),
    # 9,999,999 is a well-formed index, but the fold bound refuses it (36 s to fold).
    (S(G + ["exceptions"], {"9999999": {"class": "single", "offsets": [-1]}}), False),
    (S(G + ["exceptions"], {"99000": {"class": "single", "offsets": [-1]}}), True),
    (S(G + ["exceptions"], {"12345678": {"class": "single", "offsets": [-1]}}), False),
    (S(G + ["exceptions"], {"1": {"class": "single", "offsets": [-1]}}), True),
    (S(G + ["exceptions"], {"01": {"class": "single", "offsets": [-1]}}), False),
    (S(["nodes", "n"], {"class": "odd", "neighbours": ["G1:1"] * 32}), True),
    (S(["nodes", "n"], {"class": "odd", "neighbours": ["G1:1"] * 33}), False),
    (S(["links", 0, "cell"], -10000), True),
    (S(["links", 0, "cell"], -10001), False),
    (S(["links", 0, "cell"], 1), False),
])
def test_item_bounds_are_exact(edit, ok):
    data = edited(edit)
    if ok:
        assert normalize(load_network(data)) == normalize(load_network(normalize(load_network(data))))
    else:
        with pytest.raises(SpecError):
            load_network(data)


@pytest.mark.parametrize("length, message", [
    (79, "key 'nodes.n': unknown cell reference 'GGG"),
    (80, "key 'nodes.n.neighbours': a neighbour is a node name or a SUBNET:INDEX cell"),
])
def test_a_neighbour_reference_is_bounded_at_80_characters(length, message):
    ref = "G" * length
    data = edited(S(["nodes", "n"], {"class": "single", "neighbours": [ref]}))
    with pytest.raises(SpecError) as info:
        load_network(data)
    assert str(info.value).replace("net.json: ", "").startswith(message.replace("key 'nodes.n': ", "")) \
        if length == 79 else str(info.value).startswith(message)


@pytest.mark.parametrize("length, message", [
    (80, "unknown cell reference 'GGGG"),
    (81, "key 'links[0].source': source is SUBNET:INDEX or a node name"),
])
def test_a_link_source_is_bounded_at_80_characters(length, message):
    with pytest.raises(SpecError) as info:
        load_network(edited(S(["links", 0, "source"], "G" * length)))
    assert str(info.value).startswith(message)


# --- the normalized form -------------------------------------------------


def test_the_normalized_form_sorts_and_writes_exact_numbers():
    d = copy.deepcopy(BASE)
    d["classes"]["single"]["input_set"] = {"u": {"set": ["1", "0.5", "1", "2/4"]}}
    d["classes"]["single"]["state_set"] = {"x": ["0.0", "100/2"]}
    d["classes"]["single"]["lyapunov"] = {"kind": "weighted_inf_norm", "weights": {"x": "0.50"}}
    d["classes"]["single"]["dynamics"] = {"x": "17/30*x+3/10*w+5*u"}
    d["subnetworks"]["G1"]["exceptions"] = {
        "10": {"class": "single", "offsets": [-1]}, "9": {"class": "single", "offsets": [-1]},
        "2": {"class": "single", "offsets": [-1]}}
    d["links"] = [{"source": "G3:1", "target": "G4", "cell": 0},
                  {"source": "G1:1", "target": "G3", "cell": -1},
                  {"source": "G2:1", "target": "G3", "cell": 0}]
    d["nodes"] = {"n": {"class": "single", "neighbours": ["G1:1"], "safe_set": {"x": ["1", "2"]}},
                  "m": {"class": "single", "neighbours": ["n"]}}
    net = load_network(d)
    out = normalize(net)
    single = out["classes"]["single"]
    assert single["input_set"] == {"u": {"set": ["1/2", "1"]}}
    assert single["state_set"] == {"x": ["0", "50"]}
    assert single["lyapunov"] == {"kind": "weighted_inf_norm", "weights": {"x": "1/2"}}
    assert single["dynamics"] == {"x": "(17/30)*x + (3/10)*w + 5*u"}
    assert list(out["subnetworks"]["G1"]["exceptions"]) == ["2", "9", "10"]
    assert "safe_set" not in out["subnetworks"]["G1"]
    assert out["subnetworks"]["G3"]["safe_set"] == {"x": ["10", "25"]}
    assert out["links"] == [{"source": "G1:1", "target": "G3", "cell": -1},
                            {"source": "G2:1", "target": "G3", "cell": 0},
                            {"source": "G3:1", "target": "G4", "cell": 0}]
    assert out["nodes"] == {"n": {"class": "single", "neighbours": ["G1:1"],
                                  "safe_set": {"x": ["1", "2"]}},
                            "m": {"class": "single", "neighbours": ["n"]}}
    assert net.nodes["n"]["safe_set"] == ((F(1), F(2)),)
    assert net.nodes["m"] == {"class": "single", "neighbours": ["n"], "safe_set": None}
    assert net.classes["single"].input_set == (("set", (F(1, 2), F(1))),)
    assert net.classes["odd"].input_set == (("set", (F(0), F(1))),)
    assert net.classes["single"].state_set == ((F(0), F(50)),)
    assert net.subnetworks["G1"]["exceptions"][9] == {"class": "single", "offsets": [-1]}
    assert net.subnetworks["G1"]["safe_set"] is None
    assert net.subnetworks["G3"]["safe_set"] == ((F(10), F(25)),)
    assert net.links == (("G4", 0, "G3:1"), ("G3", -1, "G1:1"), ("G3", 0, "G2:1"))
    assert normalize(load_network(out)) == out


def test_a_class_is_read_field_by_field():
    c = CASE.classes["odd"]
    assert (c.name, c.states, c.inputs, c.internal, c.outputs) == \
        ("odd", ("x",), ("u",), ("w1", "w2"), ("y",))
    assert c.safe_set == ((F(5), F(15)),) and c.lyapunov == "inf_norm"
    assert sorted(c.gains) == sorted(["psi_lower", "psi_upper", "kappa", "rho_w", "rho_u",
                                      "gamma_hat", "ell"])
    box = load_network(edited(S(C + ["input_set"], {"u": ["-1", "1/3"]}))).classes["single"]
    assert box.input_set == (("box", F(-1), F(1, 3)),)
    assert normalize(load_network(edited(S(C + ["input_set"], {"u": ["-1", "1/3"]}))))[
        "classes"]["single"]["input_set"] == {"u": ["-1", "1/3"]}
    err = refused(load_network, edited(S(C + ["lyapunov"], "2*abs(x - x')")), error=SpecError)
    assert (err.key, err.cls, err.value) == ("classes.single.lyapunov", "single", "2*abs(x - x')")


def test_a_link_may_come_from_a_finite_node():
    d = edited(S(["nodes", "n"], {"class": "single", "neighbours": ["G1:1"]}))
    d["links"][0]["source"] = "n"
    net = load_network(d)
    assert node_name(net.node_key("G3:0")) == "n"
    assert ("G3:2", "n", 0) in {(e.target, e.source, e.slot) for e in net.quotient().edges}


# --- cell references -----------------------------------------------------


def _period3():
    """A period-3 sub-network A (classes a, b, c) with exceptional cell 5."""
    cls = copy.deepcopy(BASE["classes"]["single"])
    return {"classes": {"a": cls, "b": cls, "c": cls, "e": cls},
            "subnetworks": {"A": {"period": 3, "residues": ["a", "b", "c"],
                                  "offsets": {"a": [1], "b": [-1], "c": [-2]},
                                  "exceptions": {"5": {"class": "e", "offsets": [-4]}}}},
            "links": [{"source": "A:2", "target": "A", "cell": 0},
                      {"source": "A:3", "target": "A", "cell": -1}]}


@pytest.mark.parametrize("ref, node", [
    ("G1:1", "G1:1"), ("G1:2", "G1:2"), ("G1:3", "G1.odd"), ("G1:4", "G1:4"),
    ("G1:6", "G1.even"), ("G1:1234567", "G1.odd"), (("G1", 1234568), "G1.even"),
    ("G3:2", "G3:2"), ("G3:4", "G3.even"), ("G3:0", "G2:1"), ("G4:0", "G3.odd"),
    ("G3:-0", "G2:1"), (("G4", 0), "G3.odd"), ("G4:2", "G4:2"),
])
def test_node_of_maps_a_cell_to_its_quotient_node(ref, node):
    assert node_name(CASE.node_key(ref)) == node


@pytest.mark.parametrize("cell, node", [
    (1, "A.a"), (2, "A.b"), (3, "A.c"), (4, "A:4"), (5, "A:5"), (6, "A.c"), (7, "A.a"),
    (0, "A.b"), (-1, "A.c"),
])
def test_node_of_follows_the_residue_of_a_period_three_network(cell, node):
    net = load_network(_period3())
    assert node_name(net.node_key(("A", cell))) == node_name(net.node_key(f"A:{cell}")) == node


@pytest.mark.parametrize("ref", ["G1", "G1:", "G1:x", "G9:1", "G1:12345678", "G1:1.5",
                                 ":1", "G1:+1", "G1:1:2"])
def test_a_bad_cell_reference_is_refused(ref):
    with pytest.raises(SpecError) as info:
        node_name(CASE.node_key(ref))
    assert str(info.value) == (f"unknown cell reference {ref!r}. Fix: write SUBNET:INDEX "
                               "(e.g. G1:3) or a node name")


def test_a_cell_no_link_feeds_is_refused_naming_the_link_to_add():
    with pytest.raises(SpecError) as info:
        node_name(CASE.node_key("G3:-1"))
    err = info.value
    assert (err.key, err.value) == ("subnetworks.G3", -1)
    assert str(err) == ("key 'subnetworks.G3': cell -1 of sub-network G3 does not exist and no "
                        "link feeds it (value: -1). Fix: add a [[links]] entry with target = "
                        "\"G3\" and cell = -1, or change the offsets")
    with pytest.raises(SpecError) as info:
        node_name(CASE.node_key(("G1", 0)))
    assert (info.value.key, info.value.value) == ("subnetworks.G1", 0)
    assert info.value.message == err.message.replace("G3", "G1").replace("-1", "0")


def test_a_finite_node_name_is_its_own_reference():
    net = load_network(edited(S(["nodes", "n"], {"class": "single", "neighbours": ["G1:1"]})))
    assert node_name(net.node_key("n")) == "n"
    assert net.quotient().nodes["n"].key == ("node", "n")


def test_links_are_followed_at_most_four_deep():
    # load_network refuses a link from a virtual cell, so build the chain
    # A:0 <- A:-1 <- A:-2 <- A:-3 <- A:-4 <- A:1 on the validated network.
    net = load_network(_period3())
    chain = tuple(("A", -k, f"A:{-k - 1}") for k in range(4)) + (("A", -4, "A:1"),)
    deep = dataclasses.replace(net, links=chain)
    assert node_name(deep.node_key("A:-1")) == "A.a"
    with pytest.raises(SpecError) as info:
        node_name(deep.node_key("A:0"))
    assert (info.value.key, info.value.value) == ("subnetworks.A", -4)   # four links followed


def test_neighbours_of_lists_one_reference_per_slot():
    assert CASE.neighbours_of("G1", 3) == [("G1", 4), ("G1", 5)]
    assert CASE.neighbours_of("G1", 4) == [("G1", 2), ("G1", 3)]
    assert CASE.neighbours_of("G1", 2) == [("G1", 1)]
    net = load_network(_period3())
    assert [net.neighbours_of("A", n) for n in (1, 2, 3, 4, 5, 6)] == [
        [("A", 2)], [("A", 1)], [("A", 1)], [("A", 5)], [("A", 1)], [("A", 4)]]


# --- the fold --------------------------------------------------------------


def test_fold_size_counts_exceptions_offsets_and_one_period():
    # G1, G2: last exception 2 + twice the span 2 + period 2; G3, G4: 0 + 4 + 2.
    assert CASE.fold_size() == 28
    # 5 (exception) + 2 * 4 (its offset -4) + 3 (period).
    assert load_network(_period3()).fold_size() == 16
    d = _period3()
    d["subnetworks"]["A"]["exceptions"] = {}
    d["subnetworks"]["A"]["offsets"]["c"] = [-2, 7]
    assert load_network(d).fold_size() == 17
    alone = {"classes": {"z": dict(copy.deepcopy(BASE["classes"]["single"]), internal=[],
                                   dynamics={"x": "x"})},
             "subnetworks": {"Z": {"period": 1, "residues": ["z"], "offsets": {"z": []}}}}
    assert load_network(alone).fold_size() == 1
    q = load_network(alone).quotient()
    assert list(q.nodes) == ["Z.z"] and q.edges == ()


def test_the_case_study_folds_to_16_nodes_and_38_edges():
    # The exceptional cells 2 of G1 and G2, the cells 1 and 4 that read them,
    # and the cells 2 of G3 and G4 that a link feeds are nodes of their own.
    q = CASE.quotient()
    assert list(q.nodes) == ["G1.even", "G1.odd", "G1:1", "G1:2", "G1:4", "G2.even", "G2.odd",
                             "G2:1", "G2:2", "G2:4", "G3.even", "G3.odd", "G3:2", "G4.even",
                             "G4.odd", "G4:2"]
    assert len(q.edges) == 38 and list(q.edges) == sorted(q.edges)
    assert {n: q.slot_sources(n) for n in ("G1:2", "G1.even", "G3.even", "G3:2", "G4.odd")} == {
        "G1:2": [["G1:1"]], "G1.even": [["G1.even", "G1:4"], ["G1.odd"]],
        "G3.even": [["G3.even", "G3:2"], ["G3.odd"]], "G3:2": [["G2:1"], ["G3.odd"]],
        "G4.odd": [["G4.even", "G4:2"], ["G4.odd"]]}
    assert q.in_neighbours()["G1.even"] == ["G1.even", "G1.odd", "G1:4"]
    assert q.in_neighbours()["G1:2"] == ["G1:1"]
    assert q.in_neighbours() == {n: sorted({e.source for e in q.edges if e.target == n})
                                 for n in q.nodes}
    key = {n: node.key for n, node in q.nodes.items()}
    assert key["G1:2"] == ("G1", "cell", 2) and key["G1.even"] == ("G1", "class", "even")
    assert q.nodes["G3.odd"].safe_set == ((F(10), F(25)),)
    assert q.nodes["G1.odd"].safe_set == ((F(5), F(15)),)
    assert q.nodes["G1.odd"].cls is CASE.classes["odd"]
    assert q.nodes["G1:2"].cls is CASE.classes["single"]
    assert q.nodes["G3:2"].cls is CASE.classes["even"]
    assert q.nodes["G3:2"].key == ("G3", "cell", 2) and q.nodes["G3.odd"].key == ("G3", "class", "odd")


def test_a_period_three_fold_names_each_residue():
    q = load_network(_period3()).quotient()
    assert {n: node.key for n, node in q.nodes.items()} == {
        "A.a": ("A", "class", "a"), "A.b": ("A", "class", "b"), "A.c": ("A", "class", "c"),
        "A:4": ("A", "cell", 4), "A:5": ("A", "cell", 5)}
    assert [(e.target, e.source, e.slot) for e in q.edges] == [
        ("A.a", "A.b", 0), ("A.b", "A.a", 0), ("A.c", "A.a", 0), ("A.c", "A:4", 0),
        ("A:4", "A:5", 0), ("A:5", "A.a", 0)]


def test_a_node_safe_set_overrides_its_class():
    d = edited(S(["nodes", "n"], {"class": "single", "neighbours": ["G1:1"],
                                  "safe_set": {"x": ["1", "2"]}}))
    d["nodes"]["m"] = {"class": "single", "neighbours": ["n"]}
    q = load_network(d).quotient()
    assert q.nodes["n"].safe_set == ((F(1), F(2)),)
    assert q.nodes["m"].safe_set == ((F(5), F(15)),)
    assert [(e.target, e.source, e.slot) for e in q.edges if e.target in "mn"] == [
        ("m", "n", 0), ("n", "G1:1", 0)]


@given(st.integers(1, 40), st.integers(0, 6))
@example(1, 6)
@example(7, 0)
def test_cells_past_the_fold_repeat_with_the_period(cell, periods):
    net = load_network(_period3())
    far, near = ("A", cell + 12 + 3 * periods), ("A", (cell - 1) % 3 + 7)
    assert node_name(net.node_key(far)) == node_name(net.node_key(near))


@given(st.lists(st.tuples(st.sampled_from("abc"), st.sampled_from("abc"), st.integers(0, 2)),
                max_size=12))
def test_quotient_edges_sort_by_target_source_slot(raw):
    edges = [Edge(*e) for e in raw]
    q = Quotient({}, tuple(edges))
    assert list(q.edges) == sorted(edges, key=lambda e: (e.target, e.source, e.slot))


def test_a_folded_network_lists_each_edge_once_in_order(tmp_path):
    net = load_network({
        "classes": {"c": {"states": ["x"], "inputs": [], "internal": ["w1", "w2"],
                          "outputs": ["y"], "dynamics": {"x": "x/4 + w1/4 + w2/4"},
                          "output_map": {"y": "x"}, "state_set": {"x": [-1, 1]},
                          "input_set": {}, "safe_set": {"x": [-1, 1]}, "lyapunov": "inf_norm",
                          "gains": {g: "r" for g in ("psi_lower", "psi_upper", "kappa",
                                                     "rho_w", "rho_u", "gamma_hat", "ell")}}},
        "subnetworks": {"G": {"period": 1, "residues": ["c"], "offsets": {"c": [-1, 1]},
                              "exceptions": {}}},
        "links": [{"source": "G:1", "target": "G", "cell": 0}]})
    q = net.quotient()
    # every cell it visits feeds the one node through both slots: two edges, not one per cell
    assert q.edges == (Edge("G.c", "G.c", 0), Edge("G.c", "G.c", 1))


# --- optimality: small LPs solved by hand -----------------------------------


def _lin(states=("x",), box=None, kappa="1/2", rho_w="1/8", rho_u="1", gamma="2", psi="1",
         ell="2", state_set=None):
    """Return a class with linear gains c·r (the dynamics do not matter here)."""
    states = list(states)
    box_set = state_set or {s: ["0", "50"] for s in states}
    return {"states": states, "inputs": ["u"], "internal": ["w"], "outputs": ["y"],
            "dynamics": {s: s for s in states}, "output_map": {"y": states[0]},
            "state_set": box_set, "input_set": {"u": box or {"set": ["0", "1"]}},
            "safe_set": box_set, "lyapunov": "inf_norm",
            "gains": {"psi_lower": f"{psi}*r", "psi_upper": "r", "kappa": f"{kappa}*r",
                      "rho_w": f"{rho_w}*r", "rho_u": f"{rho_u}*r", "gamma_hat": f"{gamma}*r",
                      "ell": f"{ell}*r"}}


# S.c reads itself (κ = 1/2, ρ_w = 1/8, ρ_u = 1, γ̂ = 2, α̲⁻¹ = 2, box input);
# node n (κ = 1/2, ρ_w = 1/8, ρ_u = 5, γ̂ = 1, α̲⁻¹ = 1, finite input) reads S.c.
# At η^x = η^u = 1/10 the least ϖ of S.c solves −ϖ/2 + 2ϖ/8 = −3/10: ϖ = 6/5,
# ϑ = 2ϖ = 12/5; y = (1/2, 4, 1) on S.c's rows proves it: −yᵀb = 4·3/10.
TWO_NET = load_network({
    "classes": {"c": _lin(box=["0", "1"]), "f": _lin(gamma="1", ell="1", rho_u="5")},
    "subnetworks": {"S": {"period": 1, "residues": ["c"], "offsets": {"c": [1]}}},
    "nodes": {"n": {"class": "f", "neighbours": ["S:1"]}}})
TWO = TWO_NET.quotient()


def _entry(varpi, vartheta, eta_x, eta_u, source="S.c"):
    return {"varpi": varpi, "vartheta": vartheta, "eta_x": eta_x, "eta_u": eta_u,
            "phi": {source: "0"}}


PRECISION = {
    "network": normalize(TWO_NET), "precision": "6/5",
    "parameters": {"S.c": _entry("6/5", "12/5", "1/10", "1/10"),
                "n": _entry("6/5", "12/5", "1/10", "0")},
    "optimality": {"objective": "precision", "eta_x": "1/10", "eta_u": "1/10", "value": "6/5",
                   "multipliers": {"compositional:S.c<-S.c": "1/2", "quantization:S.c": "4",
                                   "uniform_varpi:S.c": "1"}}}

# The same network at ϖ ≤ 6/5: S.c's grid is at most (6/5·1/4 − 1/10)/2 = 1/10;
# y(min_grid) = 1, y(quantization) = 1/2, y(compositional) = 1/16,
# y(uniform_varpi) = 1/8 give yᵀb = 1/10.
GRID = copy.deepcopy(PRECISION)
GRID["parameters"]["n"]["eta_x"] = "3/10"
GRID["optimality"] = {"objective": "grid", "precision": "6/5", "eta_u": "1/10", "value": "1/10",
                      "multipliers": {"compositional:S.c<-S.c": "1/16",
                                      "quantization:S.c": "1/2", "uniform_varpi:S.c": "1/8",
                                      "min_grid:S.c": "1"}}

# Cells: P.p is two-dimensional (box 2 × 3, two residues: a = 12), n one-
# dimensional (width 4: a = 4). At ϖ ≤ 1 both grids are 1/4: 12·16 + 4·4 = 208.
# The multipliers leave reduced costs r = 3 on η^x of P.p and 1 on η^x of n,
# so q = 3 (3³ = 12·(3/2)²) and q = 2 (2² = 4·1) are exact roots; the bound is
# −(1/2 + 1/2) + 3·3 + 2·2 = 12.
CELLS_NET = load_network({
    "classes": {"p": _lin(states=("x1", "x2"), rho_w="1/4", gamma="1", ell="1",
                          state_set={"x1": ["0", "2"], "x2": ["0", "3"]}),
                "c1": _lin(rho_w="1/4", gamma="1", ell="1", state_set={"x": ["0", "4"]})},
    "subnetworks": {"P": {"period": 2, "residues": ["p", "p"], "offsets": {"p": [1]}}},
    "nodes": {"n": {"class": "c1", "neighbours": ["P:1"]}}})
CELLSQ = CELLS_NET.quotient()
CELLS = {
    "network": normalize(CELLS_NET), "precision": "1",
    "parameters": {"P.p": _entry("1", "1", "1/4", "0", "P.p"), "n": _entry("1", "1", "1/4", "0", "P.p")},
    "optimality": {"objective": "cells", "precision": "1", "eta_u": "0", "value": "208",
                   "multipliers": {"quantization:P.p": "3", "compositional:P.p<-P.p": "3/4",
                                   "quantization:n": "1", "uniform_varpi:n": "1/2",
                                   "compositional:n<-P.p": "1/4", "uniform_varpi:P.p": "1/2"},
                   "roots": {"P.p": "3", "n": "2"}}}


def _check(payload, change=None, quotient=None):
    p = copy.deepcopy(payload)
    if change:
        change(p)
    if quotient is None:
        quotient = CELLSQ if payload is CELLS else TWO
    return {o.id: (o.holds, detail(o)) for o in opt.check_optimality(p, quotient)}


def test_the_hand_solved_precision_lp_is_certified_optimal():
    obs = opt.check_optimality(copy.deepcopy(PRECISION), TWO)
    assert [(o.id, o.kind, o.equation, o.holds) for o in obs] == [
        ("optimality:design", "optimality", "LP duality", True),
        ("optimality:dual", "optimality", "LP duality", True),
        ("optimality:bound", "optimality", "LP duality", True)]
    assert [o.reason for o in obs] == ["", "", ""]   # the numbers say why
    assert [detail(o) for o in obs] == [
        "the design is feasible with η^x = 1/10, η^u = 1/10; its ϖ is 6/5",
        "y ≥ 0 and c + Aᵀy ≥ 0 (weak duality applies)",
        "optimal among class-uniform parameters: no class-uniform design with η^x = 1/10, "
        "η^u = 1/10 has ϖ below 6/5"]


def test_the_hand_solved_grid_lp_is_certified_optimal():
    assert _check(GRID) == {
        "optimality:design": (True, "the design is feasible with ϖ ≤ 6/5, η^u = 1/10; its "
                                    "min η^x_i is 1/10"),
        "optimality:dual": (True, "y ≥ 0 and c + Aᵀy ≥ 0 (weak duality applies)"),
        "optimality:bound": (True, "optimal among class-uniform parameters: no class-uniform "
                                   "design with ϖ ≤ 6/5, η^u = 1/10 has min η^x_i above 1/10")}


def test_the_hand_solved_cells_bound_is_twelve():
    assert _check(CELLS) == {
        "optimality:design": (True, "the design is feasible with ϖ ≤ 1, η^u = 0; its cells "
                                    "per period is 208"),
        "optimality:dual": (True, "y ≥ 0 and every reduced cost of a non-grid variable ≥ 0"),
        "optimality:bound": (True, "no class-uniform design with ϖ ≤ 1, η^u = 0 has fewer "
                                   "than 12 cells per period (this one: 208, gap 196)")}
    obs = opt.check_optimality(copy.deepcopy(CELLS), CELLSQ)
    assert [o.reason for o in obs] == ["", "", ""] and obs[-1].values["bound"] == 12


def test_the_lp_is_written_row_by_row():
    lp = opt.build_lp(TWO, "precision", eta_x=F(1, 10), eta_u=F(1, 10))
    assert lp.variables == ("varpi", "varpi:S.c", "vartheta:S.c", "varpi:n", "vartheta:n",
                            "phi:S.c<-S.c", "phi:n<-S.c")
    assert [(r.id, r.coeffs, r.rhs, r.equation) for r in lp.rows] == [
        ("compositional:S.c<-S.c", (("phi:S.c<-S.c", 1), ("varpi:S.c", 2), ("vartheta:S.c", -1)),
         0, "(14)"),
        ("compositional:n<-S.c", (("phi:n<-S.c", 1), ("varpi:S.c", 2), ("vartheta:n", -1)),
         0, "(14)"),
        ("quantization:S.c", (("varpi:S.c", F(-1, 2)), ("vartheta:S.c", F(1, 8))), F(-3, 10),
         "(19)"),
        ("uniform_varpi:S.c", (("varpi", -1), ("varpi:S.c", 1)), 0, "(13)"),
        ("quantization:n", (("varpi:n", F(-1, 2)), ("vartheta:n", F(1, 8))), F(-1, 10), "(19)"),
        ("uniform_varpi:n", (("varpi", -1), ("varpi:n", 1)), 0, "(13)")]
    assert lp.objective == {"varpi": 1}
    assert lp.eta_x == {"S.c": F(1, 10), "n": F(1, 10)}
    assert lp.eta_u == {"S.c": F(1, 10), "n": 0}
    grid = opt.build_lp(TWO, "grid", eta_u=F(1, 10), precision=F(6, 5))
    assert grid.variables == ("varpi:S.c", "vartheta:S.c", "eta_x:S.c", "varpi:n", "vartheta:n",
                              "eta_x:n", "phi:S.c<-S.c", "phi:n<-S.c", "t")
    assert [(r.id, r.coeffs, r.rhs, r.equation) for r in grid.rows][2:7] == [
        ("quantization:S.c", (("eta_x:S.c", 2), ("varpi:S.c", F(-1, 2)), ("vartheta:S.c", F(1, 8))),
         F(-1, 10), "(19)"),
        ("uniform_varpi:S.c", (("varpi:S.c", 1),), F(6, 5), "(13)"),
        ("grid_span:S.c", (("eta_x:S.c", 1),), 50, "Def. symbolic model"),
        ("min_grid:S.c", (("eta_x:S.c", -1), ("t", 1)), 0, "t ≤ η^x_i"),
        ("quantization:n", (("eta_x:n", 1), ("varpi:n", F(-1, 2)), ("vartheta:n", F(1, 8))),
         0, "(19)")]
    assert grid.objective == {"t": -1} and grid.eta_x == {}   # precision: the (13) rows above
    cells = opt.build_lp(CELLSQ, "cells", precision=F(1))
    assert cells.objective == {} and "t" not in cells.variables
    assert [r.id for r in cells.rows] == [
        "compositional:P.p<-P.p", "compositional:n<-P.p", "quantization:P.p",
        "uniform_varpi:P.p", "grid_span:P.p", "quantization:n", "uniform_varpi:n", "grid_span:n"]
    assert [r.rhs for r in cells.rows if r.id.startswith("grid_span")] == [2, 4]


def test_one_phi_and_one_row_per_pair_of_several_slots():
    d = copy.deepcopy(BASE)
    lp = opt.build_lp(load_network(d).quotient(), "precision", eta_x=F(1, 10))
    rows = [r.id for r in lp.rows if r.id.startswith("compositional:G1.even")]
    assert rows == ["compositional:G1.even<-G1.even", "compositional:G1.even<-G1.odd",
                    "compositional:G1.even<-G1:4"]
    assert len(lp.variables) == 1 + 2 * 16 + 38 and len(lp.rows) == 38 + 32


@pytest.mark.parametrize("gains, slopes", [
    ({}, (F(1, 2), F(1, 8), F(1), F(2), F(2))),
    ({"kappa": "0*r"}, (F(0), F(1, 8), F(1), F(2), F(2))),
    ({"kappa": "1*r"}, None),
    ({"kappa": "r^2"}, None),
    ({"rho_w": "0"}, (F(1, 2), F(0), F(1), F(2), F(2))),
    ({"rho_w": "-1/8*r"}, None),
    ({"rho_u": "0"}, (F(1, 2), F(1, 8), F(0), F(2), F(2))),
    ({"rho_u": "-1*r"}, None),
    ({"gamma_hat": "0"}, None),
    ({"psi_lower": "0"}, None),
    ({"ell": "0"}, None),
    ({"psi_lower": "4*r", "ell": "3*r"}, (F(1, 2), F(1, 8), F(1), F(2), F(3, 4))),
    ({"gamma_hat": "r + 1"}, None),
])
def test_coefficients_are_the_slopes_of_linear_gains(gains, slopes):
    spec = _lin()
    spec["gains"].update(gains)
    got = opt.coefficients(load_network({"classes": {"c": spec},
                                         "nodes": {"n": {"class": "c"}}}).classes["c"])
    assert (got if got is None else (got.kappa, got.rho_w, got.rho_u, got.gamma_hat,
                                     got.alpha_inv)) == slopes


def test_state_span_counts_and_factors():
    assert opt.state_span(CELLS_NET.classes["p"]) == 2
    off = load_network({"classes": {"c": _lin(states=("a", "b"), state_set={
        "a": ["1", "4"], "b": ["-1", "5"]})}, "nodes": {"n": {"class": "c"}}})
    assert opt.state_span(off.classes["c"]) == 3
    assert opt.cell_counts(CELLSQ, normalize(CELLS_NET)) == {"P.p": 2, "n": 1}
    assert opt.cell_counts(CELLSQ, None) == {"P.p": 1, "n": 1}
    assert opt.cell_factors(CELLSQ, {"P.p": 2, "n": 1}) == {"P.p": 12, "n": 4}
    q = load_network(_period3()).quotient()
    d = _period3()
    d["subnetworks"]["A"]["residues"] = ["a", "a", "c"]
    d["subnetworks"]["A"]["offsets"] = {"a": [1], "c": [-2]}
    assert opt.cell_counts(load_network(d).quotient(), d) == {"A.a": 2, "A.c": 1, "A:4": 1, "A:5": 1}
    assert opt.cell_counts(q, _period3()) == {"A.a": 1, "A.b": 1, "A.c": 1, "A:4": 1,
                                                  "A:5": 1}
    assert opt.cell_counts(CASE.quotient(), BASE)["G1.odd"] == 1


def test_cells_cost_divides_by_the_grid_to_the_dimension():
    counts = {"P.p": 2, "n": 1}
    assert opt.cells_cost(CELLSQ, counts, {"P.p": F(1, 4), "n": F(1, 4)}) == 208
    assert opt.cells_cost(CELLSQ, counts, {"P.p": F(1, 2), "n": F(2)}) == 50
    empty = opt.cells_cost(Quotient({}, ()), {}, {})
    assert empty == 0 and isinstance(empty, F)


def test_reduced_costs_and_the_dual_bound_are_exact():
    lp = opt.build_lp(TWO, "precision", eta_x=F(1, 10), eta_u=F(1, 10))
    y = {"compositional:S.c<-S.c": F(1, 2), "quantization:S.c": F(4), "uniform_varpi:S.c": F(1)}
    assert opt.reduced_costs(lp, y) == {"varpi": 0, "varpi:S.c": 0, "vartheta:S.c": 0,
                                        "varpi:n": 0, "vartheta:n": 0,
                                        "phi:S.c<-S.c": F(1, 2), "phi:n<-S.c": 0}
    assert opt.dual_bound(lp, y) == F(6, 5)
    assert opt.reduced_costs(lp, {})["varpi"] == 1
    empty = opt.dual_bound(lp, {})
    assert empty == 0 and isinstance(empty, F)
    y["uniform_varpi:n"] = F(1, 3)
    assert opt.reduced_costs(lp, y)["varpi"] == F(-1, 3)
    assert opt.reduced_costs(lp, y)["varpi:n"] == F(1, 3)


# Refusals of check_optimality: each a tampered copy of a valid certificate.

O, M = ["optimality"], ["optimality", "multipliers"]


@pytest.mark.parametrize("base, change, design", [
    (PRECISION, S(["parameters", "n", "eta_u"], "1/10"),
     "eta_u of n is 1/10, the LP fixes 0"),
    (PRECISION, S(["parameters", "S.c", "eta_u"], "0"),
     "eta_u of S.c is 0, the LP fixes 1/10"),
    (PRECISION, S(["parameters", "n", "eta_x"], "1/20"),
     "eta_x of n is 1/20, the LP fixes 1/10"),
    (PRECISION, S(["parameters", "n", "phi", "S.c"], "-1/2"),
     "phi:n<-S.c = -1/2 < 0"),
    (PRECISION, S(["parameters", "S.c", "vartheta"], "-1"),
     "vartheta:S.c = -1 < 0"),
    (PRECISION, S(["parameters", "S.c", "vartheta"], "23/10"),
     "compositional:S.c<-S.c (14): 1/10 > 0"),
    (PRECISION, S(["parameters", "n", "varpi"], "13/10"),
     "uniform_varpi:n (13): 1/10 > 0"),
    (PRECISION, S(["parameters", "n", "vartheta"], "23/10"),
     "compositional:n<-S.c (14): 1/10 > 0"),
    (PRECISION, S(["parameters", "S.c", "vartheta"], "5/2"),
     "quantization:S.c (19): -23/80 > -3/10"),
    (PRECISION, S(["optimality", "value"], "5/4"),
     "the design's ϖ is 6/5, the certificate claims 5/4"),
    (GRID, S(["optimality", "value"], "3/10"),
     "the design's min η^x_i is 1/10, the certificate claims 3/10"),
    (GRID, S(["precision"], "1"),
     "the payload's precision is not the optimality's 6/5"),
    (GRID, S(["parameters", "S.c", "eta_x"], "11/100"),
     "quantization:S.c (19): -2/25 > -1/10"),
    (GRID, lambda p: (p.update(precision="1000"), p["optimality"].update(precision="1000"),
                      p["parameters"]["n"].update(varpi="1000", eta_x="51")),
     "grid_span:n Def. symbolic model: 51 > 50"),
    (CELLS, S(["parameters", "n", "eta_x"], "0"),
     "the design's cells per period is None, the certificate claims 208"),
    (CELLS, S(["optimality", "value"], "209"),
     "the design's cells per period is 208, the certificate claims 209"),
])
def test_a_tampered_design_is_refused_with_its_reason(base, change, design):
    verdicts = _check(base, change)
    assert verdicts["optimality:design"] == (False, design)
    if base is not CELLS:
        assert verdicts["optimality:bound"] == (False, "not certified: " + design)


@pytest.mark.parametrize("eta_x, span_ok", [("50", True), ("0", False), ("51", False)])
def test_the_fixed_grid_must_lie_in_the_state_box(eta_x, span_ok):
    def change(p):
        p["optimality"]["eta_x"] = eta_x
        for c in p["parameters"].values():
            c["eta_x"] = eta_x
    design = _check(PRECISION, change)["optimality:design"]
    if span_ok:   # feasible but ϖ = 6/5 is now too small for η^x = 50
        assert design == (False, "quantization:S.c (19): -3/10 > -1001/10")
    else:
        assert design == (False, "eta_x of S.c is outside (0, span(X)]")


def test_a_design_exactly_on_its_constraints_is_feasible():
    # Every S.c row is tight at the optimum; n's ϑ = 12/5 is tight in (14).
    assert _check(PRECISION)["optimality:design"][0] is True
    lp = opt.build_lp(TWO, "precision", eta_x=F(1, 10), eta_u=F(1, 10))
    classes = opt.read_nodes(copy.deepcopy(PRECISION)["parameters"], TWO, ("eta_x_max",))
    x = opt._design_point(classes, F(6, 5))
    assert [sum((a * x.get(v, 0) for v, a in r.coeffs), F(0)) - r.rhs for r in lp.rows] == [
        0, 0, 0, 0, F(-1, 5), 0]


@pytest.mark.parametrize("base, change, dual, bound", [
    (PRECISION, S(M + ["made_up"], "1"), "unknown row 'made_up'", None),
    (PRECISION, S(M + ["quantization:n"], "-1"), "multiplier of quantization:n is -1 < 0",
     None),
    (PRECISION, lambda p: p["optimality"].update(multipliers={"made_up": "-1", "zz": "1"}),
     "unknown row 'made_up'", None),
    (PRECISION, lambda p: p["optimality"].update(multipliers={
        "quantization:n": "-1", "made_up": "1"}), "multiplier of quantization:n is -1 < 0", None),
    (PRECISION, S(M + ["uniform_varpi:S.c"], "2"), "reduced cost of varpi is -1 < 0", None),
    (PRECISION, S(M + ["uniform_varpi:S.c"], "1/2"),
     "reduced cost of varpi:S.c is -1/2 < 0", None),
    (PRECISION, S(M + ["compositional:S.c<-S.c"], "1"),
     "reduced cost of vartheta:S.c is -1/2 < 0", None),
    (PRECISION, S(M, {}), "", "the dual bound is 0, the claimed value 6/5"),
    (PRECISION, S(M, {"compositional:S.c<-S.c": "1/4", "quantization:S.c": "2",
                         "uniform_varpi:S.c": "1/2"}),
     "", "the dual bound is 3/5, the claimed value 6/5"),
    (GRID, S(M + ["min_grid:S.c"], "1/2"), "reduced cost of t is -1/2 < 0", None),
    (GRID, S(M, {k: str(2 * F(v)) for k, v in GRID["optimality"]["multipliers"].items()}),
     "", "the dual bound is 1/5, the claimed value 1/10"),
])
def test_a_tampered_dual_is_refused_with_its_reason(base, change, dual, bound):
    verdicts = _check(base, change)
    assert verdicts["optimality:design"][0] is True
    if dual:
        assert verdicts["optimality:dual"] == (False, dual)
        assert verdicts["optimality:bound"] == (False, "not certified: " + dual)
    else:
        assert verdicts["optimality:dual"] == (True, "y ≥ 0 and c + Aᵀy ≥ 0 (weak duality applies)")
        assert verdicts["optimality:bound"] == (False, bound)


def test_an_absent_phi_is_refused_as_check_refuses_it():
    # φ_ij is read as obligations.read_parameters reads it: one per in-neighbour.
    with pytest.raises(FormatError) as info:
        _check(PRECISION, S(["parameters", "n", "phi"], {}))
    assert (info.value.key, info.value.value) == ("parameters.n.phi", None)
    assert "'S.c'" in info.value.message   # the missing in-neighbour, named


def test_a_zero_multiplier_is_allowed_and_an_absent_row_is_zero():
    extra = _check(PRECISION, S(M + ["quantization:n"], "0"))
    assert all(v[0] is True for v in extra.values())


@pytest.mark.parametrize("rows", [6, 7])
def test_multipliers_are_bounded_by_the_number_of_rows(rows):
    ids = [r.id for r in opt.build_lp(TWO, "precision", eta_x=F(1, 10)).rows]
    y = dict(PRECISION["optimality"]["multipliers"])
    y.update({i: "0" for i in ids if i not in y})
    if rows == 7:
        y["extra"] = "0"
    change = S(M, y)
    if rows == 6:
        assert all(v[0] is True for v in _check(PRECISION, change).values())
    else:
        with pytest.raises(FormatError) as info:
            _check(PRECISION, change)
        assert str(info.value) == ("key 'optimality.multipliers': multipliers maps LP row ids "
                                   "to \"p/q\" values (value: dict)")


@pytest.mark.parametrize("base, change, message", [
    (PRECISION, S(O, None),
     "key 'optimality.objective': optimality needs an objective in ['precision', 'grid', "
     "'cells']"),
    (PRECISION, S(O + ["objective"], "fast"),
     "key 'optimality.objective': optimality needs an objective in ['precision', 'grid', "
     "'cells'] (value: fast)"),
    (PRECISION, D(O + ["objective"]),
     "key 'optimality.objective': optimality needs an objective in ['precision', 'grid', "
     "'cells']"),
    (PRECISION, S(O + ["eta_u"], 0.1), "key 'optimality.eta_u': "),
    (PRECISION, S(O + ["eta_x"], None), "key 'optimality.eta_x': "),
    (GRID, S(O + ["precision"], None), "key 'optimality.precision': "),
    (PRECISION, S(O + ["value"], None), "key 'optimality.value': "),
    (PRECISION, S(M, ["1"]),
     "key 'optimality.multipliers': multipliers maps LP row ids to \"p/q\" values (value: list)"),
    (PRECISION, D(M),
     "key 'optimality.multipliers': multipliers maps LP row ids to \"p/q\" values (value: "
     "NoneType)"),
    (PRECISION, S(M + ["quantization:n"], "x"), "key 'optimality.multipliers.quantization:n': "),
    # The node parameters are read as obligations.read_parameters reads them.
    (PRECISION, S(["parameters"], []), "key 'parameters': expected a table"),
    (PRECISION, D(["parameters", "n"]), "key 'parameters': missing key 'n'"),
    (PRECISION, S(["parameters", "m"], {}), "key 'parameters': unknown key 'm'"),
    (PRECISION, S(["parameters", "n"], "x"), "key 'parameters.n': expected a table"),
    (PRECISION, S(["parameters", "n", "phi"], ["S.c"]), "key 'parameters.n.phi': expected a table"),
    (PRECISION, S(["parameters", "S.c", "phi", "n"], "0"), "key 'parameters.S.c.phi': unknown key 'n'"),
    (PRECISION, D(["parameters", "n", "varpi"]), "key 'parameters.n': missing key 'varpi'"),
    (PRECISION, D(["parameters", "n", "vartheta"]), "key 'parameters.n': missing key 'vartheta'"),
    (PRECISION, D(["parameters", "n", "eta_x"]), "key 'parameters.n': missing key 'eta_x'"),
    (GRID, D(["parameters", "n", "eta_x"]), "key 'parameters.n': missing key 'eta_x'"),
    (PRECISION, D(["parameters", "n", "eta_u"]), "key 'parameters.n': missing key 'eta_u'"),
    (PRECISION, S(["parameters", "n", "phi", "S.c"], "1/0"), "key 'parameters.n.phi.S.c': "),
    (PRECISION, D(["precision"]), "key 'precision': "),
    (GRID, S(["precision"], "0.5"), "key 'precision': "),
    (CELLS, D(O + ["roots"]),
     "key 'optimality.roots': roots maps node names to \"p/q\" values"),
    (CELLS, S(O + ["roots"], ["3"]),
     "key 'optimality.roots': roots maps node names to \"p/q\" values"),
    (CELLS, S(O + ["roots", "m"], "0"),
     "key 'optimality.roots': roots maps node names to \"p/q\" values"),
    (CELLS, S(O + ["roots", "n"], "2.0"), "key 'optimality.roots.n': "),
])
def test_a_malformed_optimality_object_is_a_format_error(base, change, message):
    with pytest.raises(FormatError) as info:
        _check(base, change)
    assert str(info.value).startswith(message)


def test_the_eta_u_defaults_to_zero_and_eta_x_is_ignored_for_grid():
    def no_eta_u(p):
        del p["optimality"]["eta_u"]
        p["parameters"]["S.c"]["eta_u"] = "0"
    v = _check(PRECISION, no_eta_u)
    assert v["optimality:design"] == (
        True, "the design is feasible with η^x = 1/10, η^u = 0; its ϖ is 6/5")
    assert v["optimality:bound"] == (False, "the dual bound is 4/5, the claimed value 6/5")
    assert all(h for h, _ in _check(GRID, S(O + ["eta_x"], "not a number")).values())


def test_nonlinear_gains_leave_no_lp():
    spec = _lin()
    spec.update(internal=[], dynamics={"x": "x"})
    spec["gains"]["kappa"] = "1/2*r + r^2"
    net = load_network({"classes": {"c": spec}, "nodes": {"n": {"class": "c"}}})
    p = {"network": normalize(net), "precision": "1", "parameters": {},
         "optimality": {"objective": "precision", "eta_x": "1/10", "value": "x"}}
    obs = opt.check_optimality(p, net.quotient())
    assert [(o.id, o.holds, o.reason) for o in obs] == [
        ("optimality:design", False, "some class has a gain that is not c·r: no LP")]


# The cells bound at its boundaries.

@pytest.mark.parametrize("roots, holds, detail", [
    ({"P.p": "3", "n": "2"}, True, "12"),
    ({"P.p": "3"}, True, "8"),
    ({}, True, "-1"),
    ({"P.p": "0", "n": "0"}, True, "-1"),
    ({"P.p": "1/2", "n": "1/2"}, True, "3/2"),
    ({"P.p": "3001/1000", "n": "2"}, False, "root for P.p is too large: 3001/1000^3 > a·(r/d)^d"),
    ({"P.p": "3", "n": "2001/1000"}, False, "root for n is too large: 2001/1000^2 > a·(r/d)^d"),
    ({"P.p": "-1", "n": "2"}, False, "root for P.p is too large: -1^3 > a·(r/d)^d"),
])
def test_each_root_is_checked_against_its_reduced_cost(roots, holds, detail):
    v = _check(CELLS, S(O + ["roots"], roots))
    if holds:
        assert v["optimality:dual"] == (True, "y ≥ 0 and every reduced cost of a non-grid "
                                              "variable ≥ 0")
        assert v["optimality:bound"][0] is True
        assert v["optimality:bound"][1].startswith(
            f"no class-uniform design with ϖ ≤ 1, η^u = 0 has fewer than {detail} cells")
    else:
        assert v["optimality:dual"] == (False, detail)
        assert v["optimality:bound"] == (
            False, "no lower bound: the multipliers do not form a dual certificate")


@pytest.mark.parametrize("value, holds", [("12", True), ("11", False)])
def test_the_cells_bound_may_equal_the_value_but_not_exceed_it(value, holds):
    v = _check(CELLS, S(O + ["value"], value))
    assert v["optimality:design"][0] is False
    assert v["optimality:bound"][0] is holds


@pytest.mark.parametrize("change, dual", [
    (S(M + ["made_up"], "1"), "unknown row 'made_up'"),
    (S(M + ["quantization:n"], "-1"), "multiplier of quantization:n is -1 < 0"),
    (S(M + ["uniform_varpi:n"], "1/4"), "reduced cost of varpi:n is -1/4 < 0"),
    (S(M + ["compositional:n<-P.p"], "1/2"), "reduced cost of vartheta:n is -1/4 < 0"),
])
def test_a_tampered_cells_dual_is_refused(change, dual):
    v = _check(CELLS, change)
    assert v["optimality:dual"] == (False, dual)
    assert v["optimality:bound"] == (
        False, "no lower bound: the multipliers do not form a dual certificate")


def test_a_zero_reduced_cost_on_a_grid_column_allows_only_a_zero_root():
    # Without n's (19) multiplier, η^x of n has reduced cost 0: q_n = 0 only,
    # and n's other columns need their multipliers gone too.
    y = {"quantization:P.p": "3", "compositional:P.p<-P.p": "3/4", "uniform_varpi:P.p": "3/4"}
    v = _check(CELLS, lambda p: p["optimality"].update(multipliers=y, roots={"P.p": "3"}))
    assert v["optimality:bound"][1].startswith("no class-uniform design with ϖ ≤ 1, η^u = 0 "
                                                "has fewer than 33/4 cells")
    lp = opt.build_lp(CELLSQ, "cells", precision=F(1))
    ys = {k: F(w) for k, w in y.items()}
    assert opt.reduced_costs(lp, ys)["eta_x:n"] == 0
    assert opt.cells_bound(CELLSQ, {"P.p": 2, "n": 1}, lp, ys, {"P.p": F(3), "n": F(0)}) == \
        (F(33, 4), "")
    assert opt.cells_bound(CELLSQ, {"P.p": 2, "n": 1}, lp, ys, {"P.p": F(3), "n": F(1, 100)}) \
        == (None, "root for n is too large: 1/100^2 > a·(r/d)^d")
    half = dict(ys, **{"quantization:n": F(1, 2), "uniform_varpi:n": F(1, 4),
                       "compositional:n<-P.p": F(1, 8)})
    assert opt.reduced_costs(lp, half)["eta_x:n"] == F(1, 2)
    assert opt.cells_bound(CELLSQ, {"P.p": 2, "n": 1}, lp, half,
                           {"P.p": F(3), "n": F(1)})[1] == ""


def test_a_negative_grid_reduced_cost_is_refused_after_the_other_columns():
    # Outside check_optimality y may be negative: η^x of P.p then has reduced
    # cost −1, and the non-grid columns are reported first.
    lp = opt.build_lp(CELLSQ, "cells", precision=F(1))
    counts = {"P.p": 2, "n": 1}
    y = {"quantization:P.p": F(-1)}
    assert opt.cells_bound(CELLSQ, counts, lp, y, {}) == (
        None, "reduced cost of vartheta:P.p is -1/4 < 0")
    y = {"grid_span:P.p": F(-1)}
    assert opt.cells_bound(CELLSQ, counts, lp, y, {}) == (
        None, "reduced cost of eta_x:P.p is -1 < 0")
    # η^x of P.p (−1) comes before ϑ of n (−1) in the LP, yet ϑ is named.
    y = {"grid_span:P.p": F(-1), "compositional:n<-P.p": F(1)}
    assert opt.reduced_costs(lp, y)["eta_x:P.p"] == -1
    assert opt.cells_bound(CELLSQ, counts, lp, y, {}) == (
        None, "reduced cost of vartheta:n is -1 < 0")


# The optimality obligations in a whole verdict: listed and counted with the others.

@pytest.fixture(scope="module")
def optimal_payload():
    net = api.load_spec(ROOT / "examples" / "road_traffic" / "network.toml")
    return api.optimize(net, "precision", eta_x="1/10")


def test_optimality_obligations_are_listed_and_counted_with_the_others(optimal_payload):
    v = verify.check_certificate(build.sign(optimal_payload), SIGNER_PUB)
    assert v.valid
    assert [o.id for o in v.obligations][-3:] == [
        "optimality:design", "optimality:dual", "optimality:bound"]
    assert v.counts["optimality"] == 3 and v.counts["small_gain"] >= 1
    assert sum(v.counts.values()) == len(v.obligations)


def test_a_claimed_value_below_the_optimum_makes_the_verdict_invalid(optimal_payload):
    p = copy.deepcopy(optimal_payload)
    p["optimality"]["value"] = "1/2"
    v = verify.check_certificate(build.sign(p), SIGNER_PUB)
    assert not v.valid and {o.id for o in v.failed} >= {"optimality:design"}
    assert v.counts["optimality"] == 3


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
    with pytest.raises(SpecError) as info:
        load_network(d).quotient()
    assert fields(info.value, "key", "cls", "value", "equation") == {
        "kind": "SpecError", "key": "classes.odd.internal", "cls": "odd", "value": 2,
        "equation": "(2)"}
    assert info.value.message.startswith("cell G1:4 ")


def _image(node):
    return list(_Image(node.cls.output_map, node.cls.states)(node.safe_set))


def test_every_case_study_cell_has_its_exact_internal_box():
    q = CASE.quotient()
    for subnet in CASE.subnetworks:
        for n in range(1, 21):
            exact = []
            for ref in CASE.neighbours_of(subnet, n):
                exact += _image(q.nodes[node_name(CASE.node_key(ref))])
            assert internal_box(q, node_name(CASE.node_key((subnet, n)))) == tuple(exact), (subnet, n)


def test_g3_cell_2_reads_g2_cell_1_exactly():
    assert node_name(CASE.node_key("G3:2")) == "G3:2"
    q = CASE.quotient()
    assert q.slot_sources("G3:2") == [["G2:1"], ["G3.odd"]]
    assert internal_box(q, "G3:2") == ((F(5), F(15)), (F(10), F(25)))
    # With G3's cell 2 apart, G3.even keeps what G3.odd keeps (same safe set).
    pairs = {n: int(synthesize_safety(abstract(q, n, F(1, 10))).allowed.sum())
             for n in ("G3.even", "G3.odd", "G3:2")}
    assert pairs["G3.even"] == pairs["G3.odd"] == 244 and pairs["G3:2"] >= 244


def test_other_digits_name_no_cell_and_no_number():
    spec = copy.deepcopy(CASE_SPEC)
    spec["subnetworks"]["G1"]["exceptions"]["3\u0663"] = spec["subnetworks"]["G1"][
        "exceptions"]["2"]
    with pytest.raises(SpecError) as info:
        load_network(spec)
    assert (info.value.key, info.value.value) == ("subnetworks.G1.exceptions.3\u0663", "3\u0663")
    net = load_network(CASE_SPEC)
    for ref in ("G1:\u0663", "G1:\uff13", "G1: 3"):
        with pytest.raises(SpecError) as info:
            node_name(net.node_key(ref))
        assert repr(ref) in info.value.message and info.value.key is None
    for text, at in (("\u09ea*x", 0), ("x^\u0662", 2), ("1e\u0663", 2)):
        with pytest.raises(SpecError) as info:
            expr.parse(text)
        assert f"{text[at]!r} at position {at} " in info.value.message
    with pytest.raises(FormatError) as info:
        parse_scots(SCOTS_TEXT.replace("\n50 0 \n", "\n5\u0660 0 \n"))
    assert info.value.message.startswith("line 88: ")   # the line of the digit


def test_a_sub_network_safe_set_covers_its_exceptional_cells_too():
    spec = copy.deepcopy(CASE_SPEC)
    spec["subnetworks"]["G1"]["safe_set"] = {"x": ["10", "25"]}   # G1 has an exception, cell 2
    q = load_network(spec).quotient()
    assert q.nodes["G1:2"].safe_set == q.nodes["G1.odd"].safe_set == ((F(10), F(25)),)
    assert q.nodes["G2.odd"].safe_set == ((F(5), F(15)),)          # other sub-networks keep theirs

"""Safety synthesis: the case study's known answer, maximality, (32)."""

import math
from fractions import Fraction
from itertools import product
from pathlib import Path

import numpy as np
from hypothesis import example, given
from hypothesis import strategies as st

from certify.synthesis.abstraction import abstract
from certify.check.controller import check_controller
from certify.check.network import load_network
from certify.spec import load_spec, evaluate
from certify.synthesis.safety import ComposedController, synthesize_safety

CASE = Path(__file__).parent.parent / "examples" / "road_traffic" / "network.toml"
F = Fraction
NODE = "G.c"


def affine_network(a, d, b, c0, safe, dims=1):
    """Return a one-class network: x⁺ = a·x + d·w + b·u + c0, w = y of the next cell.

    With ``dims=2`` the class has states x, z with z⁺ = a·z + d·x/2 + c0
    (the output is x): a two-dimensional class with a coupling.
    """
    lo, hi = safe
    dyn = {"x": f"{a}*x + {d}*w + {b}*u + {c0}"}
    states = ["x"]
    box = {"x": [str(lo), str(hi)]}
    if dims == 2:
        states = ["x", "z"]
        dyn["z"] = f"{a}*z + {d}/2*x + {c0}"
        box["z"] = [str(lo), str(hi)]
    cls = {"states": states, "inputs": ["u"], "internal": ["w"], "outputs": ["y"],
           "dynamics": dyn, "output_map": {"y": "x"},
           "state_set": box, "input_set": {"u": {"set": ["0", "1"]}}, "safe_set": box,
           "lyapunov": "inf_norm",
           "gains": {g: "r" for g in ("psi_lower", "psi_upper", "kappa", "rho_w", "rho_u",
                                      "gamma_hat", "ell")}}
    return load_network({"classes": {"c": cls},
                         "subnetworks": {"G": {"period": 1, "residues": ["c"],
                                               "offsets": {"c": [1]}}}})


def brute_force(net, eta):
    """Greatest fixed point with explicit successor lists, in Fractions (1-D)."""
    q = net.quotient()
    node = q.nodes[NODE]
    (lo, hi), = node.safe_set
    k0, k1 = math.ceil(lo / eta), math.floor(hi / eta)
    # w ranges over the safe set (y = x of the in-neighbour).
    tree = node.cls.dynamics[0]
    cells = list(range(k0, k1 + 1))
    succ = {}
    for k in cells:
        for u in (F(0), F(1)):
            corners = [evaluate(tree, {"x": x, "w": w, "u": u})
                       for x in (k * eta - eta / 2, k * eta + eta / 2) for w in (lo, hi)]
            a, b = min(corners), max(corners)
            first, last = math.floor(a / eta + F(1, 2)), math.ceil(b / eta - F(1, 2))
            first, last = min(first, last), max(first, last)
            succ[k, u] = list(range(first, last + 1))
    win = {k for k in cells if k * eta - eta / 2 >= lo and k * eta + eta / 2 <= hi}
    while True:
        valid = {(k, u) for k in win for u in (F(0), F(1)) if set(succ[k, u]) <= win}
        new = {k for k, _ in valid}
        if new == win:
            return k0, valid
        win = new


@st.composite
def affine_classes(draw):
    """Draw x⁺ = a·x + d·w + b·u + c0 on a safe set, mostly with a non-trivial answer."""
    a = draw(st.fractions(F(-9, 10), F(9, 10), max_denominator=10))
    d = draw(st.fractions(F(-1, 2), F(1, 2), max_denominator=10))
    lo = draw(st.integers(-5, 5))
    width = draw(st.integers(1, 12))
    b = draw(st.fractions(-F(width, 2), F(width, 2), max_denominator=4))
    jitter = draw(st.fractions(-F(width, 4), F(width, 4), max_denominator=8))
    # Put a fixed point near the middle of the safe set, then shift it.
    c0 = (1 - a - d) * (lo + F(width, 2)) - b / 2 + jitter
    return a, d, b, c0, (lo, lo + width)


ETAS = st.sampled_from([F(1, 2), F(1, 3), F(1, 4), F(2, 5), F(1, 10)])


def test_case_study_g1_odd_known_answer():
    net = load_spec(CASE)
    ctrl = synthesize_safety(abstract(net.quotient(), "G1.odd", F(1, 10)))
    rows = {i: tuple(np.flatnonzero(ctrl.allowed[i])) for i in np.flatnonzero(ctrl.winning)}
    # x = 5 + i/10; x = 5.0 and 15.0 stick out of [5, 15]; green (u=1) only up to 6.3,
    # red (u=0) only from 9.6 on: 17/30·(x + 1/20) + 3/2·3 + 5 ≤ 14.95 needs x ≤ 9.5676...
    assert sorted(rows) == list(range(1, 100))
    assert all(rows[i] == (1,) for i in range(1, 14))
    assert all(rows[i] == (0, 1) for i in range(14, 46))
    assert all(rows[i] == (0,) for i in range(46, 100))


def test_every_case_study_node_is_accepted_by_the_checker():
    net = load_spec(CASE)
    q = net.quotient()
    for node in q.nodes:
        ctrl = synthesize_safety(abstract(q, node, F(1, 10)))
        verdict = check_controller(net, node, {node: {"eta_x": "1/10"}}, ctrl.to_check())
        assert verdict.safe, (node, verdict.offence)
        assert verdict.cells == int(ctrl.winning.sum()) > 0


@given(affine_classes(), ETAS)
@example((F(17, 30), F(3, 10), F(5), F(0), (5, 15)), F(1, 10))
@example((F(0), F(0), F(1), F(1, 4), (0, 1)), F(1, 2))    # image flat on a cell face
def test_synthesis_equals_brute_force_fixed_point(params, eta):
    net = affine_network(*params)
    ctrl = synthesize_safety(abstract(net.quotient(), NODE, eta))
    k0, valid = brute_force(net, eta)
    ours = {(ctrl.grid.first[0] + int(i), ctrl.inputs[j][0])
            for i, j in zip(*np.nonzero(ctrl.allowed))}
    assert ours == valid


@given(affine_classes(), ETAS, st.booleans())
def test_synthesized_controllers_pass_the_exact_check(params, eta, two_d):
    a, d, b, c0, safe = params
    net = affine_network(a, d, b, c0, safe, dims=2 if two_d else 1)
    ctrl = synthesize_safety(abstract(net.quotient(), NODE, eta))
    verdict = check_controller(net, NODE, {NODE: {"eta_x": str(eta)}}, ctrl.to_check())
    assert verdict.safe, verdict.offence
    # Maximal: every (cell, input) pair left out fails the exact check when added.
    winning = np.flatnonzero(ctrl.winning)
    for i in winning[:5]:
        for j in np.flatnonzero(~ctrl.allowed[i]):
            more = ctrl.allowed.copy()
            more[i, j] = True
            bigger = type(ctrl)(ctrl.node, ctrl.cls, ctrl.grid, ctrl.inputs, more)
            assert not check_controller(net, NODE, {NODE: {"eta_x": str(eta)}},
                                        bigger.to_check()).safe


def test_composed_controller_is_the_product_of_local_ones():
    net = load_spec(CASE)
    q = net.quotient()
    local = {n: synthesize_safety(abstract(q, n, F(1, 10))) for n in q.nodes}
    composed = ComposedController(net, local)
    states = {"G1:1": [6.0], "G1:2": [10.0], "G1:3": [14.0], "G1:5": [8.0], "G3:1": [20.0]}
    allowed = composed(states)
    assert allowed["G1:1"] == [(F(1),)]                     # low density: green only
    assert allowed["G1:5"] == [(F(0),), (F(1),)]
    assert allowed["G1:3"] == [(F(0),)]                     # high density: red only
    # G1:2 (one in-neighbour of weight 3/10): 17/30·10.05 + 3/10·15 + 5 > 14.95.
    assert allowed["G1:2"] == [(F(0),)]
    u = {"G1:1": [1], "G1:2": [0], "G1:3": [0], "G1:5": [1], "G3:1": [0]}
    assert composed.contains(states, u)
    assert not composed.contains(states, dict(u, **{"G1:1": [0]}))
    # C(Out) = ∅: one cell outside its domain empties the whole controller.
    assert composed(dict(states, **{"G1:4": [15.0]})) is None
    assert composed({"G1:5": [4.0]}) is None


def test_refinement_u_equals_u_hat_on_cell_faces():
    net = load_spec(CASE)
    ctrl = synthesize_safety(abstract(net.quotient(), "G1.odd", F(1, 10)))
    # 6.35 is the face between the cells of 6.3 (green only) and 6.4 (both).
    assert ctrl.inputs_at([6.35]) in ([1], [0, 1])
    assert ctrl.inputs_at([6.3]) == [1] and ctrl.inputs_at([6.4]) == [0, 1]
    assert ctrl.inputs_at([4.0]) == [] and ctrl.inputs_at([15.0]) == []
    for x, u in product([5.06, 9.5, 14.94], [0, 1]):
        assert (u in ctrl.inputs_at([x])) == bool(ctrl.allowed[ctrl.cell_of([x]), u])


def _same(a, b):
    return (a.grid == b.grid and a.inputs == b.inputs and a.node == b.node and a.cls == b.cls
            and np.array_equal(a.allowed, b.allowed))


def test_design_batch_equals_per_node_on_the_case_study():
    from certify.synthesis.safety import synthesize_design
    q = load_spec(CASE).quotient()
    for eta in (F(1, 10), F(1, 100), F(1, 1000)):
        batch = synthesize_design(q, {n: (eta, 0) for n in q.nodes}, "sha")
        assert sorted(batch) == sorted(q.nodes)
        for n in q.nodes:
            assert _same(batch[n], synthesize_safety(abstract(q, n, eta), "sha")), (n, eta)
    g1 = synthesize_design(q, {"G1.odd": (F(1, 10), 0)})["G1.odd"]
    rows = {i: tuple(np.flatnonzero(g1.allowed[i])) for i in np.flatnonzero(g1.winning)}
    assert sorted(rows) == list(range(1, 100)) and rows[13] == (1,) and rows[14] == (0, 1) \
        and rows[45] == (0, 1) and rows[46] == (0,)


@given(affine_classes(), ETAS, st.booleans())
@example((F(0), F(0), F(1), F(1, 4), (0, 1)), F(1, 2), False)   # image flat on a cell face
def test_design_batch_equals_per_node(params, eta, two_d):
    from certify.synthesis.safety import synthesize_design
    # Random affine classes: 1-D ones take the batch, 2-D ones the per-node path.
    q = affine_network(*params, dims=2 if two_d else 1).quotient()
    batch = synthesize_design(q, {NODE: (eta, 0)})
    assert _same(batch[NODE], synthesize_safety(abstract(q, NODE, eta)))

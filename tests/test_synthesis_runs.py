"""Tests of the run-level 1-D solver and the design batch's preparation.

Every fast path is compared with the plain per-node path
(`abstract` then `synthesize_safety`, cell by cell), on random affine
classes that are contracting, expanding, decreasing, constant or flat,
with up to four inputs, alone and two classes to a network.
"""

from contextlib import contextmanager
from fractions import Fraction as F
from pathlib import Path

import numpy as np
import pytest
from hypothesis import example, given, strategies as st

from certify.check.controller import internal_box
from certify.check.network import load_network
from certify.spec import load_spec
from certify.synthesis import abstraction, runs, safety
from certify.synthesis.abstraction import abstract
from certify.synthesis.safety import synthesize_design, synthesize_safety

CASE = Path(__file__).resolve().parents[1] / "examples" / "road_traffic" / "network.toml"
GAINS = {g: "r" for g in ("psi_lower", "psi_upper", "kappa", "rho_w", "rho_u", "gamma_hat",
                          "ell")}
ETAS = st.sampled_from([F(1, 2), F(1, 3), F(1, 4), F(2, 5), F(1, 10), F(3, 7)])


def one_d_class(a, d, b, c0, safe, inputs, state=None):
    """Return a class x⁺ = a·x + d·w + b·u + c0 with u in a finite set."""
    box = {"x": [str(safe[0]), str(safe[1])]}
    return {"states": ["x"], "inputs": ["u"], "internal": ["w"], "outputs": ["y"],
            "dynamics": {"x": f"{a}*x + {d}*w + {b}*u + {c0}"}, "output_map": {"y": "x"},
            "state_set": {"x": [str(v) for v in state]} if state else box,
            "input_set": {"u": {"set": [str(u) for u in inputs]}}, "safe_set": box,
            "lyapunov": "inf_norm", "gains": GAINS}


def network(*classes):
    """Return a network of period len(classes), each class reading the next cell."""
    names = [f"c{k}" for k in range(len(classes))]
    return load_network({"classes": dict(zip(names, classes)),
                         "subnetworks": {"G": {"period": len(names), "residues": names,
                                               "offsets": {n: [1] for n in names}}}})


@st.composite
def classes(draw):
    """Draw a 1-D affine class: any slope sign, sometimes 0, up to four inputs."""
    slope = st.fractions(F(-3), F(3), max_denominator=6).filter(bool)
    a = draw(st.one_of(slope, slope, slope, st.just(F(0))))
    d = draw(st.one_of(st.just(F(0)), st.fractions(F(-1, 2), F(1, 2), max_denominator=10)))
    lo = draw(st.integers(-5, 5))
    width = draw(st.integers(1, 12))
    inputs = draw(st.lists(st.fractions(F(-2), F(2), max_denominator=4), min_size=1,
                           max_size=4, unique=True))
    b = draw(st.fractions(-F(width), F(width), max_denominator=4))
    # A fixed point near the middle for some input, shifted: mostly a non-trivial answer.
    u = draw(st.sampled_from(inputs))
    jitter = draw(st.fractions(-F(width, 2), F(width, 2), max_denominator=8))
    c0 = (1 - a - d) * (lo + F(width, 2)) - b * u + jitter
    state = draw(st.one_of(st.none(), st.just((lo - 1, lo + width - 1))))
    return one_d_class(a, d, b, c0, (lo, lo + width), inputs, state)


@st.composite
def two_basins(draw):
    """Draw x⁺ = a·x + b·u + c0 on [0, w]: u = 0 sends [0, p] up, u = 1 [w − p, w] down."""
    w = draw(st.integers(2, 12))
    a = draw(st.fractions(F(1, 10), F(9, 10), max_denominator=10))
    p = draw(st.fractions(F(w, 10), F(w, 2), max_denominator=20))
    c0 = w - a * p + draw(st.fractions(F(-1, 4), F(1, 4), max_denominator=8))
    b = -c0 - a * (w - p) + draw(st.fractions(F(-1, 4), F(1, 4), max_denominator=8))
    return one_d_class(a, 0, b, c0, (0, w), [0, 1])


def _same(a, b):
    return (a.grid == b.grid and a.inputs == b.inputs and a.node == b.node and a.cls == b.cls
            and np.array_equal(a.allowed, b.allowed))


@contextmanager
def max_runs(value):
    """Set runs.MAX_RUNS for a block (None keeps the default)."""
    old = runs.MAX_RUNS
    if value is not None:
        runs.MAX_RUNS = value
    try:
        yield
    finally:
        runs.MAX_RUNS = old


def _runs_of(mask):
    return int(mask[0]) + int(np.sum(mask[1:] & ~mask[:-1]))


# Two runs: u = 0 keeps [0, 3] in [8.5, 10], u = 1 sends [7, 10] to [0, 1.5].
TWO_RUNS = one_d_class(F(1, 2), 0, -12, F(17, 2), (0, 10), [0, 1])


def test_a_winning_set_of_two_runs_is_found_on_runs():
    q = network(TWO_RUNS).quotient()
    ctrl = synthesize_design(q, {"G.c0": (F(1, 10), 0)})["G.c0"]
    ref = synthesize_safety(abstract(q, "G.c0", F(1, 10)))
    assert _same(ctrl, ref)
    assert _runs_of(ref.winning) == 2
    # Cell k is x = k/10 ± 1/20. u = 0: x/2 + 17/2 ± 1/40 ends at or below the face
    # 199/20 of cell 99 iff x <= 57/20, so k <= 28; u = 1: x/2 − 7/2 − 1/40 >= 1/20,
    # the face of cell 1, iff x >= 143/20, so k >= 72. Nothing in between wins.
    assert ref.allowed[:, 0].tolist() == [1 <= k <= 28 for k in range(101)]
    assert ref.allowed[:, 1].tolist() == [72 <= k <= 99 for k in range(101)]


@given(st.lists(st.one_of(classes(), two_basins()), min_size=1, max_size=2), ETAS,
       st.sampled_from([None, 0, 1]))
@example([TWO_RUNS], F(1, 10), None)
@example([TWO_RUNS], F(1, 10), 1)                                   # runs give up: arrays
@example([one_d_class(0, 0, 1, F(1, 2), (0, 2), [0, F(1, 2)])], F(1, 2), None)   # on a face
@example([one_d_class(F(-2), F(1, 4), 3, 1, (-3, 3), [-1, 0, 1])], F(1, 4), None)
def test_design_equals_the_per_node_path(cls_list, eta, cap):
    q = network(*cls_list).quotient()
    with max_runs(cap):
        batch = synthesize_design(q, {n: (eta, 0) for n in q.nodes}, "sha")
    for n in q.nodes:
        assert _same(batch[n], synthesize_safety(abstract(q, n, eta), "sha")), n


@given(st.one_of(classes(), two_basins()), ETAS)
def test_solve_runs_equals_the_array_batch(cls, eta):
    q = network(cls).quotient()
    node = q.nodes["G.c0"]
    member = safety._prepare(node, eta, 0, internal_box(q, "G.c0"))
    if member is None:
        return
    by_runs = safety._solve_1d(member)
    (by_arrays,) = safety._batch_1d([member])
    if by_runs is not None:
        assert np.array_equal(by_runs, by_arrays)


@given(classes(), ETAS)
def test_the_one_state_rows_equal_affine_rows(cls, eta):
    q = network(cls).quotient()
    node = q.nodes["G.c0"]
    grid = safety._grid_1d(node.safe_set[0], eta)
    assert grid == abstraction.state_grid(node.safe_set, eta)
    dyn = abstraction.compiled(node.cls)
    inputs = abstraction.input_alphabet(node.cls)
    wbox = internal_box(q, "G.c0")
    assert safety._rows_1d(dyn, grid, inputs, wbox) == abstraction.affine_rows(
        dyn, grid, inputs, wbox)


def test_the_internal_boxes_equal_the_kernels():
    q = load_spec(CASE).quotient()
    boxes = safety._internal_boxes(q, list(q.nodes))
    for n in q.nodes:
        assert boxes[n] == internal_box(q, n), n
    # A non-trivial output map takes the arithmetic path.
    cls = one_d_class(F(1, 2), F(1, 4), 1, 0, (0, 4), [0, 1])
    cls["output_map"] = {"y": "2*x - 1"}
    q = network(cls, one_d_class(F(1, 3), F(1, 8), 1, 1, (1, 5), [0])).quotient()
    boxes = safety._internal_boxes(q, list(q.nodes))
    for n in q.nodes:
        assert boxes[n] == internal_box(q, n), n


def test_nodes_of_one_model_share_a_read_only_matrix():
    q = load_spec(CASE).quotient()
    out = synthesize_design(q, {n: (F(1, 10), 0) for n in q.nodes})
    assert out["G1.odd"].allowed is out["G2.odd"].allowed
    assert out["G1.odd"].node == "G1.odd" and out["G2.odd"].node == "G2.odd"
    # odd and even are two names for one dynamics on the same sets: one model.
    assert out["G1.odd"].allowed is out["G1.even"].allowed
    assert (out["G1.odd"].cls, out["G1.even"].cls) == ("odd", "even")
    # G3:2 reads G2's exit cell: another internal-input box, another model.
    assert out["G3:2"].allowed is not out["G3.even"].allowed
    assert len({id(c.allowed) for c in out.values()}) == 4
    with pytest.raises(ValueError):
        out["G1.odd"].allowed[0, 0] = True


def test_one_dynamics_with_other_inputs_is_another_model():
    # Same dynamics and sets, but c1 has the input set {0, 1/2}: not one model.
    c0 = one_d_class(F(1, 2), 0, 1, 1, (0, 4), [0, 1])
    c1 = one_d_class(F(1, 2), 0, 1, 1, (0, 4), [0, F(1, 2)])
    q = network(c0, c1).quotient()
    out = synthesize_design(q, {n: (F(1, 4), 0) for n in q.nodes})
    assert out["G.c0"].allowed is not out["G.c1"].allowed
    for n in q.nodes:
        assert _same(out[n], synthesize_safety(abstract(q, n, F(1, 4)))), n


def test_the_run_helpers():
    assert runs._union([[(0, 2), (6, 7)], [(3, 4), (9, 9)]]) == [(0, 4), (6, 7), (9, 9)]
    assert runs._intersect([(0, 5), (8, 9)], [(3, 8)]) == [(3, 5), (8, 8)]
    assert runs.fill(5, [[(1, 2)], []]).tolist() == [[False, False], [True, False],
                                                     [True, False], [False, False],
                                                     [False, False]]
    # x⁺ = r + 1 (ip = L = 1): from [0, 9] every cell but the last stays; it unravels.
    assert runs.solve_runs([(1, 1, 1, 1, False)], 0, 9) == [[]]
    # A constant box [4, 4] inside [0, 9]: every safe cell, for that input.
    assert runs.solve_runs([(0, 4, 4, 1, False), (0, 12, 12, 1, False)], 0, 9) == [[(0, 9)], []]
    # A moving flat image is not handled here.
    assert runs.solve_runs([(1, 0, 0, 1, True)], 0, 9) is None

"""The run-level integer check decides as a plain per-pair Fraction check."""

import random
from fractions import Fraction as F
from itertools import product

from hypothesis import example, given, settings
from hypothesis import strategies as st

from certify.explain import offence as offence_text
from certify.synthesis.abstraction import abstract
from certify.check import expr
from certify.spec import evaluate
from certify.check.controller import Controller, Grid, check_controller, internal_box
from certify.synthesis.safety import synthesize_safety
from tests.test_synthesis import ETAS, NODE, affine_classes, affine_network


def floor(q):
    return q.numerator // q.denominator


def reference(net, ctrl):
    """Return (kind, cell, input, cells missed) of the first offence, or None."""
    q = net.quotient()
    node, grid = q.nodes[NODE], ctrl.grid
    for i in sorted(ctrl.winning):
        if any(lo < a or hi > b for (lo, hi), (a, b) in zip(grid.cell(i), node.safe_set)):
            return "safe_set", i, None, None
    cls = node.cls
    w = dict(zip(cls.internal, internal_box(q, NODE)))
    for i in sorted(ctrl.winning):
        for j in ctrl.winning[i]:
            # The hull of an affine map over a box is spanned by its corners.
            corners = [dict(zip(cls.states, xs), **dict(zip(cls.internal, ws)),
                            **dict(zip(cls.inputs, ctrl.inputs[j])))
                       for xs in product(*grid.cell(i)) for ws in product(*w.values())]
            ranges = []
            for d, tree in enumerate(cls.dynamics):
                ys = [evaluate(tree, c) for c in corners]
                e = grid.eta[d]
                a, b = floor(min(ys) / e + F(1, 2)), -floor(-(max(ys) / e - F(1, 2)))
                ranges.append(range(min(a, b), max(a, b) + 1))
            hit = [grid.ravel(ks) for ks in product(*ranges)]
            if None in hit:
                return "image", i, j, "outside the grid"
            missed = [k for k in hit if k not in ctrl.winning]
            if missed:
                return "image", i, j, missed
    return None


@settings(max_examples=60, deadline=None)
@given(affine_classes(), ETAS, st.booleans(), st.booleans(), st.integers(0, 2 ** 32))
@example((F(17, 30), F(3, 10), F(5), F(0), (5, 15)), F(1, 10), False, False, 1)
@example((F(1, 2), F(0), F(1), F(1, 4), (0, 2)), F(1, 2), True, True, 7)   # one cover moves
def test_the_fast_check_agrees_with_a_plain_exact_check(params, eta, two_d, flip, seed):
    a, d, b, c0, safe = params
    net = affine_network(a, d, b, c0, safe, dims=2 if two_d else 1)
    full = synthesize_safety(abstract(net.quotient(), NODE, eta)).to_check()
    rnd = random.Random(seed)
    winning = dict(full.winning)
    # Perturb the maximal controller a little: drop cells and inputs, add others.
    for i in rnd.sample(range(full.grid.size), min(3, full.grid.size)):
        if i in winning and rnd.random() < 0.5:
            del winning[i]
        elif flip:
            winning[i] = tuple(sorted(rnd.sample(range(len(full.inputs)),
                                                 rnd.randint(1, len(full.inputs)))))
    ctrl = Controller("certify", None, None, None, full.grid, full.inputs, winning)
    verdict = check_controller(net, NODE, {NODE: {"eta_x": str(eta)}}, ctrl)
    want = reference(net, ctrl)
    if want is None:
        assert verdict.safe, verdict.offence
        assert verdict.pairs == sum(len(js) for js in winning.values())
        return
    o = verdict.offence
    assert o is not None and (o.kind, o.cell) == want[:2]
    if o.kind == "image":
        assert o.input == ctrl.inputs[want[2]]
        assert o.reaches == want[3] if want[3] == "outside the grid" else o.reaches in want[3]


def test_an_internal_box_that_cannot_be_enclosed_is_a_clear_refusal():
    # y = 1/x over a safe set that holds 0: the neighbour's output is unbounded.
    import json

    from certify.check.network import load_network
    net = affine_network(F(1, 2), F(1, 10), F(1), F(0), (-1, 1))
    from certify.spec import normalize
    data = json.loads(json.dumps(normalize(net)))
    data["classes"]["c"]["output_map"] = {"y": "1/x"}
    net = load_network(data)
    grid = Grid((F(1, 2),), (-2,), (5,))
    ctrl = Controller("certify", None, None, None, grid, ((F(0),), (F(1),)), {2: (0,)})
    verdict = check_controller(net, NODE, {NODE: {"eta_x": "1/2"}}, ctrl)
    assert verdict.offence.kind == "image" and "cannot be enclosed" in offence_text(verdict.offence)

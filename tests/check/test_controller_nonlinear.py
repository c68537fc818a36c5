"""The kernel's controller check for nonlinear f (sin, tanh, products).

The oscillator class of ``examples/oscillators/`` at a coarse grid: the
maximally permissive controller is accepted, and controllers made unsafe
on purpose (an input whose image leaves the winning cells, a winning
cell outside the safe set) are refused naming the cell and the input.
The image enclosure is checked against samples of the cell, the inputs
and the internal inputs, and against ``interval.enclose`` of the whole tree.
"""

from fractions import Fraction as F
from pathlib import Path

import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from certify.check import controller as ctl
from certify.check.interval import enclose
from certify.check import expr
from certify.check.controller import Controller, _Image, _enclosure, check_controller, internal_box
from certify.spec import load_spec
from certify.synthesis.abstraction import abstract
from certify.synthesis.safety import synthesize_safety
from tests.check.images import image_box, image_of, ravel

OSC = Path(__file__).resolve().parents[2] / "examples" / "oscillators" / "network.toml"
ETA = F(1, 20)
NODE = "chain.cell"


def _spec(tmp_path, dynamics):
    """Return the oscillators' quotient with other dynamics written in."""
    text = OSC.read_text()
    head, tail = text.split("dynamics = ", 1)
    path = tmp_path / "network.toml"
    path.write_text(head + "dynamics = " + dynamics + "\n" + tail.split("\n", 1)[1])
    return load_spec(path)


@pytest.fixture(scope="module")
def oscillators():
    """Return (network, quotient, the maximally permissive controller)."""
    net = load_spec(OSC)
    q = net.quotient()
    ctrl = synthesize_safety(abstract(q, NODE, ETA, F(1, 10))).to_check()
    return net, q, ctrl


def _with(ctrl, winning):
    return Controller(ctrl.source, ctrl.node, ctrl.cls, ctrl.payload_sha256, ctrl.grid,
                      ctrl.inputs, winning)


def test_the_oscillator_controller_is_accepted(oscillators):
    net, q, ctrl = oscillators
    assert q.nodes[NODE].cls.name == "cell" and any(q.nodes[NODE].cls.dynamics)
    v = check_controller(net, NODE, {NODE: {"eta_x": str(ETA)}}, ctrl, q)
    assert v.safe, v.offence
    # Inputs u in {-1/2, -2/5, ..., 1/2}: most cells allow several of them.
    assert v.cells == len(ctrl.winning) > 100 and v.pairs > 2 * v.cells


@pytest.mark.parametrize("dim, top", [(0, None), (1, 1)], ids=["x-lowest", "v-above-1"])
def test_an_input_whose_image_leaves_the_winning_cells_is_named(oscillators, dim, top):
    net, q, ctrl = oscillators
    cls, wbox, grid = q.nodes[NODE].cls, internal_box(q, NODE), ctrl.grid
    # Every winning cell allows every input (the winning set is invariant).
    # Drop the column x = -9/20 of winning cells, or the rows v > 1/20, and
    # some images fall out (x+ does not depend on u; v+ grows with u).
    low = min(grid.unravel(i)[0] for i in ctrl.winning)
    dropped = (lambda k: k == low) if top is None else (lambda k: k > top)
    kept = {i: a for i, a in ctrl.winning.items() if not dropped(grid.unravel(i)[dim])}
    v = check_controller(net, NODE, {NODE: {"eta_x": str(ETA)}}, _with(ctrl, kept), q)
    o = v.offence
    assert not v.safe and (o.kind, o.reason) == ("image", "not_winning")
    assert o.cell in kept and o.input in [ctrl.inputs[j] for j in kept[o.cell]]
    # The witness, recomputed: the input's image of the cell meets a cell
    # of the dropped column, which is not winning.
    assert o.image == image_box(cls, grid.cell(o.cell), o.input, wbox)
    reaches = grid.unravel(o.reaches)
    assert o.reaches not in kept and dropped(reaches[dim])
    if dim == 1:   # the largest input, not the first the cell allows: decided input by input
        assert o.input == max(ctrl.inputs) != ctrl.inputs[kept[o.cell][0]]
    for k, (lo, hi), e in zip(reaches, o.image, grid.eta):
        assert lo <= (k + F(1, 2)) * e and (k - F(1, 2)) * e <= hi
    # Cells are checked in order: without that pair, the next offence is no earlier.
    fewer = {**kept, o.cell: tuple(j for j in kept[o.cell] if ctrl.inputs[j] != o.input)}
    v = check_controller(net, NODE, {NODE: {"eta_x": str(ETA)}}, _with(ctrl, fewer), q)
    assert v.offence.cell >= o.cell and (v.offence.cell, v.offence.input) != (o.cell, o.input)


def test_a_winning_cell_outside_the_safe_set_is_named(oscillators):
    net, q, ctrl = oscillators
    # Cell 0 is the corner (-1, -1) of the state set, outside S = [-1/2, 1/2]^2.
    assert 0 not in ctrl.winning
    v = check_controller(net, NODE, {NODE: {"eta_x": str(ETA)}},
                         _with(ctrl, {0: (0,), **ctrl.winning}), q)
    o = v.offence
    assert (o.kind, o.reason, o.cell, o.image) == ("safe_set", "safe_set", 0, ctrl.grid.cell(0))


def test_an_input_outside_the_input_set_is_named(oscillators):
    net, q, ctrl = oscillators
    i = min(ctrl.winning)
    inputs = ctrl.inputs + ((F(1),),)
    bad = Controller("certify", NODE, "cell", None, ctrl.grid, inputs,
                     {**ctrl.winning, i: ctrl.winning[i] + (len(inputs) - 1,)})
    o = check_controller(net, NODE, {NODE: {"eta_x": str(ETA)}}, bad, q).offence
    assert (o.kind, o.reason, o.cell, o.input) == ("input", "input_set", i, (F(1),))


# -- the enclosure -----------------------------------------------------------

# Signed summands (sub, neg), products, a repeated name, an input inside sin.
DYNAMICS = [
    None,   # the oscillators as written
    '{ x = "1/2*x - 1/2*sin(v) - (x - x/2)", v = "-(3/10*v) + tanh(x)/10 - sin(w - x)/10 + u/10" }',
    '{ x = "x*v/2 + u/4", v = "-(-(v/3)) - (tanh(x*w) - u)/10" }',
    '{ x = "sin(u + x)/2", v = "cos(v)/4 - exp(x/4)/8 + u*v/8" }',
]


@pytest.fixture(scope="module", params=range(len(DYNAMICS)))
def classes(request, tmp_path_factory):
    net = load_spec(OSC) if DYNAMICS[request.param] is None else \
        _spec(tmp_path_factory.mktemp("osc"), DYNAMICS[request.param])
    q = net.quotient()
    return q.nodes[NODE].cls, internal_box(q, NODE)


_k = st.integers(-20, 19)
_frac = st.fractions(0, 1, max_denominator=16)


@settings(max_examples=40, deadline=None)
@given(kx=_k, kv=_k, u=st.lists(st.fractions(F(-1, 2), F(1, 2), max_denominator=10),
                                min_size=1, max_size=3),
       tx=_frac, tv=_frac, tw=_frac)
@example(kx=-20, kv=19, u=[F(-1, 2), F(1, 2)], tx=F(0), tv=F(1), tw=F(1))
def test_samples_lie_in_the_image_of_their_cell(classes, kx, kv, u, tx, tv, tw):
    cls, wbox = classes
    cell = ((kx * ETA, (kx + 1) * ETA), (kv * ETA, (kv + 1) * ETA))
    ubox = [(min(u), max(u))]
    image = image_of(cls, wbox)(cell, ubox)
    names = cls.states + cls.inputs + cls.internal
    full = dict(zip(names, (*cell, *ubox, *wbox)))
    for tree, (lo, hi) in zip(cls.dynamics, image):
        # No wider than the enclosure of the whole tree (the slow path).
        slo, shi = enclose(tree, full)
        assert slo <= lo <= hi <= shi
    point = [a + t * (b - a) for (a, b), t in zip(cell, (tx, tv))]
    w = wbox[0][0] + tw * (wbox[0][1] - wbox[0][0])
    for v in u:
        # Each input's image lies in the image for the hull of the inputs,
        for one, whole in zip(image_box(cls, cell, (v,), wbox), image):
            assert whole[0] <= one[0] <= one[1] <= whole[1]
        # and a sample's value (enclosed over its point box) lies in it.
        at = {n: (x, x) for n, x in zip(names, (*point, v, w))}
        for tree, (lo, hi) in zip(cls.dynamics, image):
            a, b = enclose(tree, at)
            assert lo <= a <= b <= hi


@settings(max_examples=20, deadline=None)
@given(cells=st.lists(st.tuples(_k, _k, st.fractions(F(-1, 2), F(1, 2), max_denominator=4)),
                      min_size=2, max_size=12))
def test_kept_enclosures_equal_fresh_ones(classes, cells):
    cls, wbox = classes
    shared = image_of(cls, wbox)
    for kx, kv, v in cells:
        cell = ((kx * ETA, (kx + 1) * ETA), (kv * ETA, (kv + 1) * ETA))
        _enclosure.cache_clear()
        assert shared(cell, [(v, v)]) == image_of(cls, wbox)(cell, [(v, v)])


def test_the_memo_is_bounded_and_answers_alike(classes):
    cls, wbox = classes
    cells = [((k * ETA, (k + 1) * ETA), (-k * ETA, (1 - k) * ETA)) for k in range(-5, 5)]
    _enclosure.cache_clear()
    kept = [image_of(cls, wbox)(c, [(F(1, 4), F(1, 4))]) for c in cells]
    info = _enclosure.cache_info()
    assert info.maxsize == ctl.MAX_MEMO and 0 < info.currsize <= info.maxsize
    _enclosure.cache_clear()
    assert [image_of(cls, wbox)(c, [(F(1, 4), F(1, 4))]) for c in reversed(cells)] == kept[::-1]


def test_affine_summands_are_hulled_exactly():
    # x - x/2 read as two summands would be [a - b/2, b - a/2]; as one form, x/2.
    x = expr.parse("x - x/2 + sin(y) - sin(y)")
    (lo, hi), = _Image([x], ("x", "y"))([(F(0), F(1)), (F(0), F(0))])
    assert (lo, hi) == (F(0), F(1, 2))


NO_INPUT = """
[classes.cell]
states = ["x"]
inputs = []
internal = ["w"]
outputs = ["y"]
dynamics = { x = "sin(x)/2 + w/4" }
output_map = { y = "x" }
state_set = { x = [-1, 1] }
input_set = {}
safe_set = { x = [-0.5, 0.5] }
lyapunov = { kind = "auto" }

[subnetworks.chain]
period = 1
residues = ["cell"]
offsets = { cell = [1] }
"""


def test_a_nonlinear_class_without_inputs_is_checked(tmp_path):
    path = tmp_path / "n.toml"
    path.write_text(NO_INPUT)
    net = load_spec(path)
    q = net.quotient()
    ctrl = synthesize_safety(abstract(q, NODE, ETA)).to_check()
    v = check_controller(net, NODE, {NODE: {"eta_x": str(ETA)}}, ctrl, q)
    # |sin(x)/2 + w/4| <= sin(1/2)/2 + 1/8 < 0.37 on S: the 19 cells inside S win.
    assert ctrl.inputs == ((),) and v.safe and (v.cells, v.pairs) == (19, 19)
    # Without the cell at x = 0, into which the images contract, some do not fit.
    zero = ravel(ctrl.grid, (0,))
    kept = {i: a for i, a in ctrl.winning.items() if i != zero}
    o = check_controller(net, NODE, {NODE: {"eta_x": str(ETA)}}, _with(ctrl, kept), q).offence
    assert (o.kind, o.reason, o.input, o.reaches) == ("image", "not_winning", (), zero)
    assert o.cell in kept

"""The controller check's run halving against the check of every pair alone.

`check_controller` first tries one image of a whole run over the hull of
the inputs it allows, then halves the run and splits the inputs. Per pair
it must agree with checking each (cell, input) alone (`_pair_fails`, built
from the kernel's own image, cover and winning segments): when every pair
passes alone the controller is accepted (halving loses nothing), and an
offence names a pair that fails alone, with the image of that pair. Two
fixed cases: a 2-D affine run whose whole image leaves the winning cells
while every cell's image stays (the halving accepts it), and one bad pair in
the middle of a long run (it is the one named).
"""

from fractions import Fraction as F

from hypothesis import example, given, settings
from hypothesis import strategies as st

from certify.check.controller import (Controller, _cover, _runs, _Winning, check_controller,
                                      internal_box)
from tests.check.images import image_of, ravel
from tests.check.test_controller_reference import NODE, _case, _class, _grid, _run, _text


def _pair_fails(q, ctrl, i, j):
    """Return whether the image of cell i under input j alone leaves the winning cells."""
    image = image_of(q.nodes[NODE].cls, internal_box(q, NODE))
    try:
        box = _cover(image(ctrl.grid.cell(i), [(v, v) for v in ctrl.inputs[j]]), ctrl.grid.eta)
    except ZeroDivisionError:
        return True
    winning = _Winning(ctrl.grid, _runs(ctrl.grid, ctrl.winning))
    return not ctrl.grid.holds(box) or winning.losing(box) is not None


def _check(q, ctrl, eta):
    return check_controller(None, NODE, {NODE: {"eta_x": str(eta)}}, ctrl, q)


@settings(max_examples=120, deadline=None)
@given(_case())
@example((2, F(1, 4), [[(F(1, 2), ("u", "x")), (F(-1, 4), ("v",))],
                       [(F(-1, 2), ("x",)), (F(1, 8), ("w",))]], [0, 0],
          (F(-1), F(1)), (F(-1, 2), F(0), F(1, 2)), ("set", (F(-1, 2), F(0), F(1, 2))),
          [(7, 1), (40, 3)]))
def test_halving_agrees_with_every_pair_alone(case):
    n, eta, comps, styles, safe_x, values, spec, mutate = case
    verdict, _, win = _run(*case)
    q = _class(n, [_text(t, s) for t, s in zip(comps, styles)], spec,
               [safe_x] + [(F(-1), F(1))] * (n - 1))
    ctrl = Controller("certify", NODE, "c", None, _grid(n, eta), tuple((v,) for v in values), win)
    o = verdict.offence
    if o is None or o.kind != "image":
        # Accepted, or refused before (ii): (i) or an input outside U.
        assert o is not None or not any(_pair_fails(q, ctrl, i, j)
                                        for i, allowed in win.items() for j in allowed)
        return
    j = ctrl.inputs.index(o.input)
    assert j in win[o.cell] and _pair_fails(q, ctrl, o.cell, j)


def test_a_run_whose_whole_image_leaves_is_halved_and_accepted():
    # x+ = (x - v)/2, v+ = (x + v)/2: a rotation by 45 degrees, shrunk to
    # 0.71, on the cells of a disk. Every cell's own image stays in the disk,
    # while some rows' images are slanted segments whose boxes leave it: the
    # halving accepts.
    q = _class(2, ["x/2 - v/2", "x/2 + v/2"], ("box", F(0), F(0)), [(F(-1), F(1))] * 2)
    eta = F(1, 10)
    grid = _grid(2, eta)
    ctrl = Controller("certify", NODE, "c", None, grid, ((F(0),),),
                      {i: (0,) for i in range(grid.size)
                       if sum(k * k for k in grid.unravel(i)) <= 64})
    assert len(ctrl.winning) == 197 and not any(_pair_fails(q, ctrl, i, 0) for i in ctrl.winning)
    verdict = _check(q, ctrl, eta)
    assert verdict.safe and verdict.pairs == 197, verdict.offence
    image, counts, left = image_of(q.nodes[NODE].cls, internal_box(q, NODE)), \
        _Winning(grid, _runs(grid, ctrl.winning)), 0
    for lo, hi, _ in _runs(grid, ctrl.winning):
        first, last = grid.cell(lo), grid.cell(hi)
        whole = image([(first[0][0], last[0][1]), first[1]], [(F(0), F(0))])
        box = _cover(whole, grid.eta)
        left += not grid.holds(box) or counts.losing(box) is not None
    assert left > 0


def test_the_one_bad_pair_in_a_long_run_is_the_one_named():
    # x+ = x, v+ = v + u: u = 1/100 moves a cell half a cell up. The row v = 0
    # (cells kx = -40 .. 40) allows u = 0 and 1/100, the row above u = 0 only,
    # and the cell (5, 1) is not winning: only (5, 0) with u = 1/100 fails.
    q = _class(2, ["x", "v + u"], ("set", (F(0), F(1, 100))), [(F(-1), F(1))] * 2)
    eta = F(1, 50)
    grid = _grid(2, eta)
    win = {ravel(grid, (k, 0)): (0, 1) for k in range(-40, 41)}
    win.update({ravel(grid, (k, 1)): (0,) for k in range(-40, 41) if k != 5})
    ctrl = Controller("certify", NODE, "c", None, grid, ((F(0),), (F(1, 100),)), win)
    bad = [(i, j) for i, a in sorted(win.items()) for j in a if _pair_fails(q, ctrl, i, j)]
    assert bad == [(ravel(grid, (5, 0)), 1)]
    o = _check(q, ctrl, eta).offence
    assert (o.kind, o.reason, o.cell, o.input, o.reaches) == \
        ("image", "not_winning", ravel(grid, (5, 0)), (F(1, 100),), ravel(grid, (5, 1)))

"""The controller check's nonlinear path against brute-force exact references.

The kernel's verdict on small random classes whose f is multilinear in
(x, v, u, w) (written with nested ``-``, unary minus and parentheses,
mixing affine and nonlinear summands) is compared with a brute-force
reference: the exact image hull of a multilinear map over a box is the
hull of its values at the box's vertices, and a box lies in the union of
the closed winning cells when every piece of it (cut along the cell
faces) lies in one winning cell. Whenever the kernel accepts, the
reference must accept. The per-run check (i) is compared with a per-cell
one, the summand memo with fresh enclosures (one summand object shared
by two components, boxes that differ in names a summand does not read),
and the elementary functions' enclosures with mpmath at 100 digits.
"""

from fractions import Fraction as F
from itertools import product
from math import floor
from types import SimpleNamespace

import mpmath
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from certify.check import expr
from certify.check.interval import enclose
from certify.check.controller import Controller, Grid, _summands, check_controller
from certify.check.network import Node, SubsystemClass
from tests.check.images import image_of, ravel

NODE = "n"
NAMES = ("x", "v", "u", "w")


def _class(n, terms, input_set, safe, state=None, h="x"):
    """Return a quotient of one node whose class has f (and h) given as text."""
    states = ("x", "v")[:n]
    cls = SubsystemClass(
        name="c", states=states, inputs=("u",), internal=("w",), outputs=("y",),
        dynamics=tuple(expr.parse(t) for t in terms), output_map=(expr.parse(h),),
        state_set=tuple(state or [(F(-1), F(1))] * n), input_set=(input_set,),
        safe_set=tuple(safe), lyapunov=None, gains=None)
    node = Node(NODE, cls, tuple(safe))
    # w is the node's own output x: W = S_x (internal_box of the kernel).
    return SimpleNamespace(nodes={NODE: node}, slot_sources=lambda name: [[NODE]])


def _grid(n, eta):
    k = floor(1 / eta) + 1
    return Grid((eta,) * n, (-k,) * n, (2 * k + 1,) * n)


# -- the exact reference ----------------------------------------------------

def _value(term_list, point):
    return sum((c * _prod(point[m] for m in mons) for c, mons in term_list), F(0))


def _prod(xs):
    out = F(1)
    for x in xs:
        out *= x
    return out


def _hull(term_list, box):
    """Exact hull of a multilinear map over a box: its vertices' values."""
    names = sorted(box)
    vals = [_value(term_list, dict(zip(names, p))) for p in product(*(box[m] for m in names))]
    return min(vals), max(vals)


def _pieces(lo, hi, eta):
    """Cut [lo, hi] along the faces: ("seg", k) open in cell k, ("face", k, k+1)."""
    a, b = lo / eta, hi / eta
    faces = [j for j in range(floor(a - F(1, 2)) - 1, floor(b + F(1, 2)) + 2)
             if a <= j + F(1, 2) <= b]
    cuts = sorted({a, b, *(j + F(1, 2) for j in faces)})
    out = [(j, j + 1) for j in faces]
    out += [(floor((p + q) / 2 + F(1, 2)),) for p, q in zip(cuts, cuts[1:]) if p < q]
    if a == b and not faces:
        out.append((floor(a + F(1, 2)),))
    return out


def _inside_union(box, eta, grid, winning):
    """Return whether a box lies in the union of the closed winning cells."""
    for piece in product(*(_pieces(lo, hi, e) for (lo, hi), e in zip(box, eta))):
        if not any(ravel(grid, ks) in winning for ks in product(*piece)):
            return False
    return True


def _pair_ok(q, terms_lists, grid, inputs, winning, i, j):
    """Return whether input j keeps cell i's exact image in the winning cells."""
    node = q.nodes[NODE]
    cls, wbox = node.cls, node.safe_set[0]
    u = inputs[j][0]
    spec = cls.input_set[0]
    if not (u in spec[1] if spec[0] == "set" else spec[1] <= u <= spec[2]):
        return False
    box = {**dict(zip(cls.states, grid.cell(i))), "u": (u, u), "w": wbox}
    image = [_hull(t, box) for t in terms_lists]
    return _inside_union(image, grid.eta, grid, winning)


def _reference(q, terms_lists, grid, inputs, winning):
    """Return whether the controller is safe, by brute force per cell and input."""
    node = q.nodes[NODE]
    for i, allowed in winning.items():
        if any(not (s[0] <= a and b <= s[1] and x[0] <= a and b <= x[1])
               for (a, b), s, x in zip(grid.cell(i), node.safe_set, node.cls.state_set)):
            return False
        if not all(_pair_ok(q, terms_lists, grid, inputs, winning, i, j) for j in allowed):
            return False
    return True


def _fixpoint(q, terms_lists, grid, inputs):
    """Return the largest safe controller (exact reference), every input tried."""
    node = q.nodes[NODE]
    win = {i: tuple(range(len(inputs))) for i in range(grid.size)
           if all(s[0] <= a and b <= s[1] and x[0] <= a and b <= x[1]
                  for (a, b), s, x in zip(grid.cell(i), node.safe_set, node.cls.state_set))}
    while True:
        new = {}
        for i, allowed in win.items():
            keep = tuple(j for j in allowed if _pair_ok(q, terms_lists, grid, inputs, win, i, j))
            if keep:
                new[i] = keep
        if new == win:
            return win
        win = new


# -- random multilinear classes ---------------------------------------------

_coef = st.sampled_from([F(0), F(1, 2), F(-1, 2), F(1, 4), F(-1, 4), F(3, 8), F(-3, 8),
                         F(1, 8), F(-1, 8)])


@st.composite
def _terms(draw, n):
    """One component of f: signed multilinear terms, and text with nesting."""
    names = ("x", "v")[:n] + ("u", "w")
    out = []
    for _ in range(draw(st.integers(1, 4))):
        mons = draw(st.lists(st.sampled_from(names), unique=True, max_size=3))
        out.append((draw(_coef), tuple(sorted(mons))))
    return out


def _text(term_list, style):
    """Write terms as text: a + b - c, -(-a - b + c), or a - (-b - (c ...))."""
    def signed(c, mons, flip=False):
        body = "*".join([f"({abs(c)})", *mons])
        return body if (c >= 0) != flip else "-" + body

    if style == 0:
        return " + ".join(signed(c, m) for c, m in term_list)
    if style == 1:   # every sign flipped twice
        return "-(" + " + ".join("(" + signed(c, m, True) + ")" for c, m in term_list) + ")"
    (c, m), rest = term_list[0], term_list[1:]
    if not rest:
        return signed(c, m)
    return f"{signed(c, m)} - ({_text([(-d, n) for d, n in rest], 2)})"


@st.composite
def _case(draw):
    n = draw(st.integers(1, 2))
    eta = draw(st.sampled_from([F(1, 4), F(1, 5), F(1, 3)]))
    comps = [draw(_terms(n)) for _ in range(n)]
    styles = [draw(st.integers(0, 2)) for _ in range(n)]
    lo = draw(st.sampled_from([F(-1), F(-3, 4), F(-1, 2), F(-1, 4)]))
    hi = draw(st.sampled_from([F(1), F(3, 4), F(1, 2)]))
    discrete = draw(st.booleans())
    # Asymmetric inputs: a summand whose sign is lost is not the same map at -u.
    values = (F(0), F(1, 4), F(1, 2)) if discrete else (F(-1, 4), F(1, 8), F(1, 2))
    spec = ("set", values) if discrete else ("box", F(-1, 4), F(1, 2))
    mutate = draw(st.lists(st.tuples(st.integers(0, 10 ** 6), st.integers(0, 3)), max_size=3))
    return n, eta, comps, styles, (lo, hi), values, spec, mutate


def _run(n, eta, comps, styles, safe_x, values, spec, mutate):
    terms = [_text(t, s) for t, s in zip(comps, styles)]
    safe = [safe_x] + [(F(-1), F(1))] * (n - 1)
    q = _class(n, terms, spec, safe)
    grid, inputs = _grid(n, eta), tuple((v,) for v in values)
    win = _fixpoint(q, comps, grid, inputs)
    node = q.nodes[NODE]
    cells = [i for i in range(grid.size) if all(
        s[0] <= a and b <= s[1] for (a, b), s in zip(grid.cell(i), node.safe_set))]
    for pick, j in mutate:   # add a pair the fixpoint dropped, or drop a cell
        i = (cells or [pick % grid.size])[pick % max(len(cells), 1)]
        if j == 3:
            win.pop(i, None)
        else:
            win[i] = tuple(sorted(set(win.get(i, ())) | {j}))
    ctrl = Controller("certify", NODE, "c", None, grid, inputs, win)
    verdict = check_controller(None, NODE, {NODE: {"eta_x": str(eta)}}, ctrl, q)
    return verdict, _reference(q, comps, grid, inputs, win), win


@settings(max_examples=150, deadline=None)
@given(_case())
@example((1, F(1, 4), [[(F(1, 2), ("u", "x")), (F(1, 8), ())]], [1], (F(-1), F(1)),
          (F(-1, 2), F(0), F(1, 2)), ("set", (F(-1, 2), F(0), F(1, 2))), []))
@example((2, F(1, 4), [[(F(1, 2), ("v", "x")), (F(-1, 4), ("u",))],
                       [(F(-1, 2), ("u", "v")), (F(1, 8), ("w",))]], [2, 1],
          (F(-1, 2), F(1, 2)), (F(-1, 2), F(0), F(1, 2)), ("set", (F(-1, 2), F(0), F(1, 2))),
          [(3, 1)]))
def test_an_accepted_controller_is_safe_by_brute_force(case):
    verdict, safe, win = _run(*case)
    assert safe or not verdict.safe, (verdict, win)


def test_the_reference_can_refuse_and_the_kernel_accept():
    # Both sides of the comparison are live: the kernel accepts the
    # fixpoint of a contracting bilinear map, and refuses it with a cell dropped.
    comps = [[(F(1, 2), ("u", "x")), (F(1, 4), ("v", "w"))], [(F(-1, 2), ("v", "x"))]]
    case = (2, F(1, 4), comps, [1, 2], (F(-1), F(1)), (F(-1, 2), F(0), F(1, 2)),
            ("set", (F(-1, 2), F(0), F(1, 2))), [])
    verdict, safe, win = _run(*case)
    assert safe and verdict.safe and len(win) > 20
    q = _class(2, [_text(t, s) for t, s in zip(comps, [1, 2])],
               ("set", (F(-1, 2), F(0), F(1, 2))), [(F(-1), F(1))] * 2)
    grid = _grid(2, F(1, 4))
    centre = ravel(grid, (0, 0))
    fewer = {i: a for i, a in win.items() if i != centre}
    ctrl = Controller("certify", NODE, "c", None, grid, ((F(-1, 2),), (F(0),), (F(1, 2),)), fewer)
    assert not _reference(q, comps, grid, ctrl.inputs, fewer)
    assert not check_controller(None, NODE, {NODE: {"eta_x": "1/4"}}, ctrl, q).safe


# a sum of terms c * m (m a product of at most two names), written in one of three styles
_TERM_LISTS = st.lists(st.tuples(_coef, st.lists(st.sampled_from(NAMES), unique=True, max_size=2)),
                       min_size=1, max_size=5)
_POINT = {"x": F(1, 3), "v": F(-2, 7), "u": F(5, 11), "w": F(-3, 13)}


@given(_TERM_LISTS, st.integers(0, 2))
def test_text_styles_spell_the_terms(term_list, style):
    # The generator's own check: each style's text has the terms' value.
    terms = [(c, tuple(m)) for c, m in term_list]
    tree = expr.parse(_text(terms, style))
    lo, hi = enclose(tree, {k: (p, p) for k, p in _POINT.items()})
    assert lo == hi == _value(terms, _POINT)


@given(_TERM_LISTS, st.integers(0, 2))
def test_summands_and_signs_add_up_to_the_tree(term_list, style):
    terms = [(c, tuple(m)) for c, m in term_list]
    tree = expr.parse(_text(terms, style))
    at = {k: (p, p) for k, p in _POINT.items()}
    total = sum(sign * enclose(t, at)[0] for sign, t in _summands(tree))
    assert total == _value(terms, _POINT)
    assert all(t[0] not in ("add", "sub", "neg") for _, t in _summands(tree))


# -- (i): the per-run check against a per-cell one --------------------------

@settings(max_examples=100, deadline=None)
@given(st.integers(1, 2), st.sampled_from([F(1, 4), F(1, 3), F(2, 7)]),
       st.lists(st.tuples(st.sampled_from([F(-1), F(-5, 7), F(-1, 2), F(-1, 8)]),
                          st.sampled_from([F(1), F(5, 7), F(1, 2), F(1, 8)])),
                min_size=2, max_size=2),
       st.sampled_from([F(-1), F(-3, 4)]), st.sets(st.integers(0, 400), max_size=30))
@example(1, F(1, 4), [(F(-1, 2), F(1, 2))] * 2, F(-1), {0, 1, 2, 3, 4, 5, 6, 7, 8})
def test_every_winning_cell_in_s_and_x_as_per_cell(n, eta, safe, x_lo, picks):
    # S may stick out of X (the spec's promise broken): a cell outside X is refused too.
    state = [(x_lo, F(3, 4))] + [(F(-1), F(1))] * (n - 1)
    q = _class(n, ["x/2"] * n, ("box", F(0), F(0)), safe[:n], state)
    grid = _grid(n, eta)
    win = {i % grid.size: (0,) for i in picks}
    node = q.nodes[NODE]
    bad = [i for i in sorted(win) if any(
        not (s[0] <= a and b <= s[1] and x[0] <= a and b <= x[1])
        for (a, b), s, x in zip(grid.cell(i), node.safe_set, state))]
    ctrl = Controller("certify", NODE, "c", None, grid, ((F(0),),), win)
    o = check_controller(None, NODE, {NODE: {"eta_x": str(eta)}}, ctrl, q).offence
    if not bad:
        assert o is None or o.kind != "safe_set"
        return
    cell = grid.cell(bad[0])
    in_s = all(s[0] <= a and b <= s[1] for (a, b), s in zip(cell, node.safe_set))
    assert (o.kind, o.cell, o.reason, o.image) == \
        ("safe_set", bad[0], "state_set" if in_s else "safe_set", cell)


# -- the hull of the inputs: a discrete set whose hull is not defined -------

def test_a_hull_of_inputs_where_f_is_undefined_falls_back_per_input():
    # 1/u on the hull [-1, 1] of U = {-1, 1} divides by an interval around 0:
    # each input alone is fine, so the controller is safe.
    q = _class(1, ["x/2 + 1/(16*u)"], ("set", (F(-1), F(1))), [(F(-1, 2), F(1, 2))])
    grid = _grid(1, F(1, 4))
    win = {ravel(grid, (k,)): (0, 1) for k in (-1, 0, 1)}
    ctrl = Controller("certify", NODE, "c", None, grid, ((F(-1),), (F(1),)), win)
    v = check_controller(None, NODE, {NODE: {"eta_x": "1/4"}}, ctrl, q)
    assert v.safe and v.pairs == 6, v.offence
    # One input too many: 1/(16*u) = 1/8 for u = 1/2 keeps the images, u = 1/16 does not.
    q = _class(1, ["x/2 + 1/(16*u)"], ("set", (F(1, 16), F(1))), [(F(-1, 2), F(1, 2))])
    ctrl = Controller("certify", NODE, "c", None, grid, ((F(1, 16),), (F(1),)),
                      {i: (0, 1) for i in win})
    o = check_controller(None, NODE, {NODE: {"eta_x": "1/4"}}, ctrl, q).offence
    assert (o.kind, o.input) == ("image", (F(1, 16),))


def test_a_flat_image_on_a_face_needs_a_winning_side():
    # u = 0 maps every cell onto the point 1/5, the face between cells
    # k = 0 and k = 1 of [2k/5 - 1/5, 2k/5 + 1/5]: the kernel asks for both.
    q = _class(1, ["u*x/4 + 1/5"], ("set", (F(0),)), [(F(-1), F(1))])
    grid = _grid(1, F(2, 5))
    for keep in [(0,), (1,), (0, 1), ()]:
        win = {ravel(grid, (k,)): (0,) for k in keep}
        ctrl = Controller("certify", NODE, "c", None, grid, ((F(0),),), win)
        v = check_controller(None, NODE, {NODE: {"eta_x": "2/5"}}, ctrl, q)
        # Images are the point 1/5: in a closed winning cell iff k = 0 or 1 wins.
        assert not v.safe or _reference(q, [[(F(1, 4), ("u", "x")), (F(1, 5), ())]], grid,
                                        ctrl.inputs, win)
        assert v.safe == (keep in [(0, 1), ()])


def test_a_hull_of_inputs_may_decide_a_point_image_on_a_face():
    # u = 0 maps every cell onto the face point 1/5 (cells k = 0 and 1 meet
    # there); u = 1/2 onto [1/5, ...]. With cells k = 1, 2 winning, the point
    # is in the closed cell k = 1: safe. Alone, u = 0 is refused (a flat image
    # must be covered on both sides); with u = 1/2 beside it, the hull
    # [1/5, ...] decides the cell and it is accepted: sound, if not monotone.
    comps = [[(F(1, 5), ()), (F(1, 5), ("u", "x")), (F(1, 5), ("u",))]]
    q = _class(1, ["1/5 + u*(x + 1)/5"], ("set", (F(0), F(1, 2))), [(F(-1), F(1))])
    grid = _grid(1, F(2, 5))
    for allowed, accepted in [((0,), False), ((0, 1), True)]:
        win = {ravel(grid, (k,)): allowed for k in (1, 2)}
        ctrl = Controller("certify", NODE, "c", None, grid, ((F(0),), (F(1, 2),)), win)
        v = check_controller(None, NODE, {NODE: {"eta_x": "2/5"}}, ctrl, q)
        assert v.safe == accepted and _reference(q, comps, grid, ctrl.inputs, win)


@settings(max_examples=60, deadline=None)
@given(st.tuples(_terms(2), st.integers(0, 2)),
       st.lists(st.tuples(st.sampled_from([F(-1), F(-1, 2), F(-1, 8)]),
                          st.sampled_from([F(1), F(1, 3), F(1, 8)])), min_size=2, max_size=2))
def test_internal_box_holds_the_output_maps_range(h, safe):
    # w = h(x, v) of the node's own safe set: h with signed nonlinear summands
    # (u and w read as 0: the generator's names beyond the states).
    terms = [(c, m) for c, m in h[0] if not set(m) & {"u", "w"}] or [(F(1), ())]
    q = _class(2, ["x/2", "v/2"], ("box", F(0), F(0)), safe, h=_text(terms, h[1]))
    from certify.check.controller import internal_box
    (lo, hi), = internal_box(q, NODE)
    a, b = _hull(terms, {"x": safe[0], "v": safe[1]})
    assert lo <= a <= b <= hi


# -- the memo ---------------------------------------------------------------

@settings(max_examples=30, deadline=None)
@given(st.lists(st.tuples(st.integers(-6, 5), st.integers(-6, 5),
                          st.sampled_from([F(-1, 2), F(0), F(1, 3), F(1, 2)]),
                          st.sampled_from([F(0), F(1, 7)])), min_size=1, max_size=10))
def test_the_memo_answers_per_box_of_the_names_read(boxes):
    # One summand object in both components with opposite signs, summands
    # reading x only (two of them), v and u, all names, none: a shared
    # _Image against fresh enclosures.
    shared = expr.parse("sin(x)*v")
    cls = SubsystemClass(
        name="c", states=("x", "v"), inputs=("u",), internal=("w",), outputs=("y",),
        dynamics=(("sub", expr.parse("tanh(x) - cos(x)/2"), shared),
                  ("add", ("neg", shared), ("add", expr.parse("exp(u*v)"),
                                            expr.parse("cos(x*v*u*w) + sin(1)")))),
        output_map=(("var", "x"),), state_set=((F(-1), F(1)),) * 2,
        input_set=(("box", F(-1), F(1)),), safe_set=((F(-1), F(1)),) * 2,
        lyapunov=None, gains=None)
    e = F(1, 6)
    image = image_of(cls, ((F(-1, 4), F(1, 4)),))
    for kx, kv, u, du in boxes:
        cell = ((kx * e, (kx + 1) * e), (kv * e, (kv + 1) * e))
        ubox = [(u, u + du)]
        got = image(cell, ubox)
        box = {"x": cell[0], "v": cell[1], "u": ubox[0], "w": (F(-1, 4), F(1, 4))}
        want = []
        for tree in cls.dynamics:
            lo = hi = F(0)
            for sign, t in _summands(tree):
                a, b = enclose(t, box)
                lo, hi = (lo + a, hi + b) if sign > 0 else (lo - b, hi - a)
            want.append((lo, hi))
        assert list(got) == want
        # and the samples at the box's corners lie inside
        for p in product(*cell, *ubox):
            at = {"x": (p[0], p[0]), "v": (p[1], p[1]), "u": (p[2], p[2]), "w": (F(0), F(0))}
            for tree, (lo, hi) in zip(cls.dynamics, got):
                a, b = enclose(tree, at)
                assert lo <= a and b <= hi


@given(st.integers(1, 3).flatmap(lambda n: st.tuples(
    st.lists(st.integers(-5, 5), min_size=n, max_size=n),
    st.lists(st.integers(1, 6), min_size=n, max_size=n),
    st.lists(st.integers(-8, 8), min_size=n, max_size=n))))
def test_ravel_inverts_unravel(args):
    first, count, ks = args
    grid = Grid((F(1),) * len(first), tuple(first), tuple(count))
    i = ravel(grid, ks)
    inside = all(f <= k < f + c for k, f, c in zip(ks, first, count))
    assert (i is not None) == inside
    if inside:
        assert 0 <= i < grid.size and grid.unravel(i) == tuple(ks)


# -- the elementary functions, against mpmath -------------------------------

mpmath.mp.dps = 100
_MP = {"sin": mpmath.sin, "cos": mpmath.cos, "exp": mpmath.exp, "log": mpmath.log,
       "sqrt": mpmath.sqrt, "tanh": mpmath.tanh}
_x = st.fractions(F(-30), F(30), max_denominator=1000)


def _mp(q):
    return mpmath.mpf(q.numerator) / q.denominator


@settings(max_examples=300, deadline=None)
@given(st.sampled_from(sorted(_MP)), _x, _x, st.fractions(0, 1, max_denominator=97))
@example("sin", F(-1), F(1), F(1, 2))
@example("cos", F(0), F(0), F(0))
@example("exp", F(-30), F(30), F(1))
@example("tanh", F(20), F(30), F(0))
def test_elementary_enclosures_contain_the_values(f, a, b, t):
    a, b = min(a, b), max(a, b)
    if f in ("log", "sqrt"):
        a, b = abs(a) + F(1, 10 ** 6) if f == "log" else abs(a), abs(b) + abs(a) + F(1, 10 ** 6)
    lo, hi = enclose(("call", f, (("var", "x"),)), {"x": (a, b)})
    for p in (a, b, a + t * (b - a)):
        val = _MP[f](_mp(p))
        assert _mp(lo) <= val <= _mp(hi), (f, a, b, p, lo, hi)
    if f == "sqrt" and a == 0:   # sqrt' is unbounded at 0: refused (Undefined)
        return
    # and derivatives (the jet) of the same functions
    from certify.check.interval import jet
    _, grad = jet(("call", f, (("var", "x"),)), {"x": (a, b)}, ("x",))
    glo, ghi = grad["x"]
    for p in (a, b, a + t * (b - a)):
        d = mpmath.diff(_MP[f], _mp(p))
        assert _mp(glo) - mpmath.mpf(10) ** -60 <= d <= _mp(ghi) + mpmath.mpf(10) ** -60

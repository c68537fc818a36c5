"""Rational interval arithmetic with derivatives, for (16)–(18).

An interval is a pair ``(lo, hi)`` of `Fraction`. `jet` encloses a tree
of `certify.check.expr` and every partial derivative of it over a box
(forward mode). At ``abs``, ``max`` and ``min`` the derivative enclosure
contains Clarke's generalized gradient, so Lebourg's mean value theorem
turns a bound on every sub-box of a cover into a Lipschitz bound along
every segment. ``sin``, ``cos``, ``exp``, ``log``, ``sqrt`` and ``tanh``
are enclosed by Taylor sums with an explicit remainder (the next term's
Lagrange bound), rounded outward to denominators 2^bits.
"""

from __future__ import annotations

import functools
import itertools
import math
from fractions import Fraction

from .errors import SpecError
from .expr import Undefined, free_names
from .limits import LIMITS

__all__ = ["jet", "enclose", "lipschitz", "class_box", "input_hull", "sub_boxes", "hull", "PI"]

_SCALE = 1 << LIMITS["enclosure_bits"]
_EPS = Fraction(1, _SCALE * 4)
_ONE, _ZERO = Fraction(1), Fraction(0)
# pi to 37 decimals, from below and above
PI = (Fraction(31415926535897932384626433832795028841, 10 ** 37),
      Fraction(31415926535897932384626433832795028842, 10 ** 37))
_HALF_PI = (PI[0] / 2, PI[1] / 2)
_TRIG_MAX, _EXP_MAX = 1 << 20, 1 << 10   # beyond: [-1, 1] for sin, refused for exp


def _out(lo, hi):
    return Fraction(math.floor(lo * _SCALE), _SCALE), Fraction(math.ceil(hi * _SCALE), _SCALE)


def _mul(a, b):
    p = (a[0] * b[0], a[0] * b[1], a[1] * b[0], a[1] * b[1])
    return min(p), max(p)


def _pow(a, k):
    lo, hi = sorted((a[0] ** k, a[1] ** k))
    return (_ZERO if k % 2 == 0 < k and a[0] <= 0 <= a[1] else lo), hi


def _taylor(step, x):
    """Sum a series whose n-th term is the last one times step(n, x)."""
    total, term, n = _ZERO, _ONE, 0
    while n < LIMITS["taylor_terms"] and (n < 2 or abs(term) > _EPS):
        total, term, n = total + term, term * step(n, x), n + 1
    return total, abs(term)   # the tail is bounded by (a multiple of) the next term


def _exp_pt(x):
    if x > _EXP_MAX:
        raise Undefined(f"exp of an argument above {_EXP_MAX} is not enclosed")
    if x < -_EXP_MAX:
        return _ZERO, _out(_ZERO, Fraction(1, _SCALE))[1]
    s = max(0, x.numerator.bit_length() - x.denominator.bit_length() + 2)
    total, tail = _taylor(lambda n, y: y / (n + 1), x / 2 ** s)   # |y| <= 1/2: tail <= 2 next
    lo, hi = _out(total - 2 * tail, total + 2 * tail)
    for _ in range(s):
        lo, hi = _out(lo * lo, hi * hi)
    return max(lo, _ZERO), hi


def _atanh(t):   # |t| <= 1/3: the tail is at most 9/8 of the next term
    total, tail = _taylor(lambda n, y: y * y * (2 * n + 1) / (2 * n + 3), t)
    return total * t - 2 * tail * abs(t), total * t + 2 * tail * abs(t)


def _log_pt(x):
    k = x.numerator.bit_length() - x.denominator.bit_length()
    m = x / Fraction(2) ** k   # in (1/2, 2), so |t| < 1/3
    a, l2 = _atanh((m - 1) / (m + 1)), _atanh(Fraction(1, 3))
    ln2 = (2 * l2[0], 2 * l2[1]) if k >= 0 else (2 * l2[1], 2 * l2[0])
    return _out(2 * a[0] + k * ln2[0], 2 * a[1] + k * ln2[1])


def _sincos_pt(x, shift):
    """Enclose sin(x + shift*pi/2) at a rational point."""
    k = round(x / _HALF_PI[0])
    r = sorted((x - k * _HALF_PI[0], x - k * _HALF_PI[1]))
    rg = _out(r[0], r[1])[0]
    sin, ts = _taylor(lambda n, y: -y * y / ((2 * n + 2) * (2 * n + 3)), rg)
    cos, tc = _taylor(lambda n, y: -y * y / ((2 * n + 1) * (2 * n + 2)), rg)
    err = r[1] - rg + abs(rg) * ts + tc   # Lipschitz 1 from rg to r, plus both tails
    v = (sin * rg, cos, -sin * rg, -cos)[(k + shift) % 4]
    return _out(v - err, v + err)


def _sincos(a, shift):
    """Enclose sin(x + shift*pi/2) over the interval a."""
    lo, hi = a
    if hi - lo >= 2 * PI[0] or max(-lo, hi) > _TRIG_MAX:
        return -_ONE, _ONE
    out = list(hull(_sincos_pt(lo, shift), _sincos_pt(hi, shift)))
    for j in range(math.floor(lo / _HALF_PI[1]) - 2, math.ceil(hi / _HALF_PI[0]) + 3):
        c = sorted((j * _HALF_PI[0], j * _HALF_PI[1]))   # an extremum of sin(x + shift*pi/2) at j*pi/2
        if (j + shift) % 2 and c[1] >= lo and c[0] <= hi:
            out[(j + shift) % 4 == 1] = _ONE if (j + shift) % 4 == 1 else -_ONE
    return max(out[0], -_ONE), min(out[1], _ONE)


def _sqrt(a):
    if a[0] < 0:
        raise Undefined("sqrt of an interval reaching below 0")
    lo = math.isqrt(math.floor(a[0] * _SCALE ** 2))
    return Fraction(lo, _SCALE), Fraction(math.isqrt(math.ceil(a[1] * _SCALE ** 2)) + 1, _SCALE)


def _tanh(a):   # tanh = 1 - 2/(e^2x + 1), increasing; beyond ±40 within 2^-100 of ±1
    lo = -_ONE if a[0] < -40 else _ONE - 2 / (_exp_pt(2 * min(a[0], Fraction(40)))[0] + 1)
    return _out(lo, _ONE if a[1] > 40 else _ONE - 2 / (_exp_pt(2 * max(a[1], Fraction(-40)))[1] + 1))


def _log(a):
    if a[0] <= 0:
        raise Undefined("log of an interval reaching 0")
    lo, hi = _out(*a)   # log is increasing: round the argument outward first
    return _log_pt(lo if lo > 0 else a[0])[0], _log_pt(hi)[1]


def _dsqrt(a, v):
    if v[0] <= 0:
        raise Undefined("sqrt has an unbounded derivative where its argument reaches 0")
    return 1 / (2 * v[1]), 1 / (2 * v[0])


# f -> (its enclosure over a, an enclosure of f' over a given f's enclosure v there;
# for abs, the hull of its one-sided slopes: Clarke's gradient at 0);
# sin(x + k·pi/2) is cos for k = 1 and −sin for k = 2.
_FUNCTIONS = {
    "abs": (lambda a: (max(a[0], -a[1], _ZERO), max(-a[0], a[1])), lambda a, v: (
        (_ONE, _ONE) if a[0] >= 0 else (-_ONE, -_ONE) if a[1] <= 0 else (-_ONE, _ONE))),
    "sin": (lambda a: _sincos(a, 0), lambda a, v: _sincos(a, 1)),
    "cos": (lambda a: _sincos(a, 1), lambda a, v: _sincos(a, 2)),
    "exp": (lambda a: (_exp_pt(_out(*a)[0])[0], _exp_pt(_out(*a)[1])[1]), lambda a, v: v),
    "log": (_log, lambda a, v: (1 / a[1], 1 / a[0])),   # a[0] > 0 here
    "sqrt": (_sqrt, _dsqrt),
    "tanh": (_tanh, lambda a, v: (_ONE - _pow(v, 2)[1], _ONE - _pow(v, 2)[0])),
}


def _scale(grad, d):
    return {n: _mul(g, d) for n, g in grad.items()}


def _merge(op, ga, gb):
    return {n: op(ga.get(n, (_ZERO, _ZERO)), gb.get(n, (_ZERO, _ZERO))) for n in {*ga, *gb}}


def _add(a, b):
    return a[0] + b[0], a[1] + b[1]


def hull(a, b):
    """Return the hull of two intervals."""
    return min(a[0], b[0]), max(a[1], b[1])


def jet(node, box, names=()):
    """Enclose a tree and its partial derivatives over a box.

    Parameters
    ----------
    node : tuple
        An expression tree.
    box : dict of str to (Fraction, Fraction)
        A closed interval for every free name.
    names : collection of str
        The names to differentiate by.

    Returns
    -------
    ((Fraction, Fraction), dict of str to (Fraction, Fraction))
        The value's enclosure, and per name in `names` that the tree
        depends on, an enclosure of the (generalized) partial derivative.

    Raises
    ------
    Undefined
        A division by an interval around 0, log or sqrt outside their
        domain, a derivative that is unbounded on the box.
    """
    kind = node[0]
    if kind == "num":
        return (node[1], node[1]), {}
    if kind == "var":
        return box[node[1]], ({node[1]: (_ONE, _ONE)} if node[1] in names else {})
    if kind == "neg":   # as 0 − a: the same intervals
        return jet(("sub", ("num", _ZERO), node[1]), box, names)
    if kind == "pow":
        (a, g), k = jet(node[1], box, names), node[2]
        return _pow(a, k), _scale(g, _mul((k, k), _pow(a, k - 1))) if k else {}
    if kind == "call":
        args, f = [jet(a, box, names) for a in node[2]], node[1]
        if f in ("max", "min"):
            pick = max if f == "max" else min
            v = pick(a[0] for a, _ in args), pick(a[1] for a, _ in args)
            # The hull of the gradients of every argument that may be active (one is).
            active = [g for a, g in args if ((a[1] >= v[0]) if f == "max" else (a[0] <= v[1]))]
            return v, functools.reduce(functools.partial(_merge, hull), active)
        (a, g), (value, slope) = args[0], _FUNCTIONS[f]
        v = value(a)
        return v, _scale(g, slope(a, v)) if g else {}
    (a, ga), (b, gb) = jet(node[1], box, names), jet(node[2], box, names)
    if kind in ("add", "sub"):
        if kind == "sub":
            b, gb = (-b[1], -b[0]), _scale(gb, (-_ONE, -_ONE))
        return _add(a, b), _merge(_add, ga, gb)
    if kind == "div":
        if b[0] <= 0 <= b[1]:
            raise Undefined("divisor interval contains zero")
        inv = (1 / b[1], 1 / b[0])
        q = _mul(a, inv)   # (a/b)' = a'/b - (a/b) b'/b
        return q, _merge(_add, _scale(ga, inv), _scale(gb, _mul((-q[1], -q[0]), inv)))
    return _mul(a, b), _merge(_add, _scale(ga, b), _scale(gb, a))


def enclose(node, box):
    """Enclose the range of a tree over a box."""
    return jet(node, box)[0]


def input_hull(cls):
    """Return the hull of U of a class, one interval per input."""
    return [s[1:] if s[0] == "box" else (s[1][0], s[1][-1]) for s in cls.input_set]


def slot_hulls(q, name, image):
    """Return per internal-input slot the hull of image(source)."""
    return tuple(functools.reduce(hull, col) for sources in q.slot_sources(name)
                 for col in zip(*(image(s) for s in sources)))


def class_box(cls, W):
    """Return X × hull(U) × W of a class as a dict of intervals."""
    return dict(zip(cls.states + cls.inputs + cls.internal,
                    list(cls.state_set) + input_hull(cls) + list(W)))


def sub_boxes(cls, box, splits):
    """Return the cover of a box by the sub-boxes that splits make.

    Raises
    ------
    SpecError
        If a breakpoint list leaves a gap (it must start at the box's
        lower bound, strictly increase and end at its upper bound), or
        the cover has more sub-boxes than the limit.
    """
    key, pieces = f"classes.{cls.name}.proof.splits", []
    for n, points in splits.items():
        lo, hi = box.get(n, (None, None))
        if lo is None or len(points) < 2 or points[0] != lo or points[-1] != hi or \
                any(a >= b for a, b in zip(points, points[1:])):
            raise SpecError("the cover has a gap: breakpoints must start at the box's lower "
                            "bound, strictly increase and end at its upper bound",
                            key=f"{key}.{n}", cls=cls.name, value=[str(p) for p in points],
                            equation="(16)–(18)", fix=f"cover [{lo}, {hi}]")
        pieces.append([(n, ab) for ab in zip(points, points[1:])])
    if math.prod(len(p) for p in pieces) > LIMITS["sub_boxes"]:
        raise SpecError(f"more than {LIMITS['sub_boxes']} sub-boxes", key=key, cls=cls.name,
                        fix="use fewer breakpoints")
    return [{**box, **dict(c)} for c in itertools.product(*pieces)]


def _locate(tree, box, names):
    """Return a corner of a small sub-box on which `jet` still fails."""
    free = sorted(free_names(tree)) or sorted(box)
    for _ in range(24):
        n = max(free, key=lambda v: box[v][1] - box[v][0])
        lo, hi = box[n]
        for half in ((lo, (lo + hi) / 2), ((lo + hi) / 2, hi)):
            try:
                jet(tree, {**box, n: half}, names)
            except Undefined:
                box = {**box, n: half}
                break
        else:
            break
    return {v: min(ab, key=lambda x: x.denominator) for v, ab in box.items()}


def lipschitz(cls, W, splits=None):
    """Return sup |∂f_k/∂z| and sup |∂h_o/∂x| over a cover of X × U × W.

    Returns
    -------
    dict of str to dict of str to Fraction
        Row (a state, then an output) -> variable -> the largest
        |derivative| bound over the sub-boxes (0 where it does not depend).

    Raises
    ------
    SpecError
        On a gap in the cover, too many sub-boxes, or a derivative that
        is unbounded (or a map undefined) on a sub-box, naming the row,
        the failure and a point near it.
    """
    names = cls.states + cls.inputs + cls.internal
    rows = list(zip(cls.states, cls.dynamics, itertools.repeat("dynamics"))) + \
        list(zip(cls.outputs, cls.output_map, itertools.repeat("output_map")))
    out = {r: dict.fromkeys(names, _ZERO) for r, _, _ in rows}
    for box in sub_boxes(cls, class_box(cls, W), splits or {}):
        for row, tree, part in rows:
            try:
                grad = jet(tree, box, names)[1]
            except Undefined as err:
                at = ", ".join(f"{v} = {p}" for v, p in _locate(tree, box, names).items())
                raise SpecError(f"{err.message} in {part}.{row}, near {at}",
                                key=f"classes.{cls.name}.{part}.{row}", cls=cls.name,
                                equation="(17)", fix="shrink the state or input set so "
                                "the map stays smooth and defined") from None
            out[row].update({n: max(out[row][n], -lo, hi) for n, (lo, hi) in grad.items()})
    return out

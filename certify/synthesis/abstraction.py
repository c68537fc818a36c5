"""Local symbolic models: grids and index-box successors per node.

The symbolic model of a quotient node (Definition of the symbolic model
before Theorem 2) has the state grid [X]_η over the node's safe-set box,
the input alphabet [U]_{η^u} (η^u = 0 keeps a finite set as it is), and
internal inputs over the hull of the in-neighbours' output images of
their safe sets (assume-guarantee). The successors of a (cell, input)
pair are stored as one index box: the grid coordinates of every cell that
the image of the whole cell, for all internal inputs, meets. That box has
the semantics of ``certify.check.controller`` (same cells, same cover
rule), so what synthesis keeps the checker accepts.

Two paths, both sound:

* affine f: the image bounds divided by η are ``(p·k + q) / L`` with
  integers p, q, L, so the box is computed exactly in int64 arithmetic
  (overflow is ruled out before, else the float path is used);
* otherwise: numpy interval arithmetic over the expression tree, every
  rounded result widened outward, then the cover widened once more.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from fractions import Fraction
from itertools import product

import numpy as np

from ..check import expr
from ..check.controller import Grid, internal_box
from ..errors import DesignError

__all__ = ["Abstraction", "state_grid", "input_alphabet", "abstract", "MAX_CELLS"]

MAX_CELLS = 200_000_000
MAX_INPUTS = 4096
_REL = 2.0 ** -50          # outward widening per rounded float operation
_TINY = 2.0 ** -1070


@dataclass(frozen=True)
class Abstraction:
    """A local symbolic model with index-box successors.

    Attributes
    ----------
    node : str
        The quotient node.
    grid : Grid
        The state grid (cells indexed with the first dimension fastest).
    inputs : tuple
        The input alphabet, tuples of Fraction.
    wbox : tuple
        The internal-input box, (lo, hi) per internal input.
    safe : ndarray of bool, shape (cells,)
        Cells that lie inside the node's safe set.
    lo, hi : ndarray of int32, shape (cells, inputs, dims)
        The successor box in grid coordinates relative to ``grid.first``,
        clipped to [-1, count]: -1 or count means the image leaves the grid.
    exact : bool
        True when the boxes were computed in exact integer arithmetic.
    """

    node: str
    cls: object
    grid: Grid
    inputs: tuple
    wbox: tuple
    safe: np.ndarray
    lo: np.ndarray
    hi: np.ndarray
    exact: bool

    @property
    def transitions(self):
        """Return the number of (cell, input, successor) triples the boxes hold."""
        width = np.prod((self.hi.astype(np.int64) - self.lo + 1).clip(0), axis=-1)
        return int(width.sum())


def _ceil(q):
    return -((-q.numerator) // q.denominator)


def _floor(q):
    return q.numerator // q.denominator


def state_grid(box, eta):
    """Return the grid of multiples of η inside a box.

    Parameters
    ----------
    box : tuple of (Fraction, Fraction)
        The safe set, one interval per state.
    eta : Fraction or sequence of Fraction
        The spacing (one for all dimensions, or one per dimension).
    """
    etas = tuple(Fraction(e) for e in (eta if isinstance(eta, (tuple, list)) else [eta] * len(box)))
    if any(e <= 0 for e in etas):
        raise DesignError("the state grid needs eta_x > 0", value=[str(e) for e in etas],
                          equation="Def. symbolic model")
    first = tuple(_ceil(lo / e) for (lo, _), e in zip(box, etas))
    last = tuple(_floor(hi / e) for (_, hi), e in zip(box, etas))
    count = tuple(max(b - a + 1, 0) for a, b in zip(first, last))
    if 0 in count:
        raise DesignError("the safe set contains no grid point", value=[str(e) for e in etas],
                          fix="choose a smaller eta_x")
    grid = Grid(etas, first, count)
    if grid.size > MAX_CELLS:
        raise DesignError(f"a grid of {grid.size} cells is more than {MAX_CELLS}",
                          fix="choose a larger eta_x")
    return grid


def input_alphabet(cls, eta_u=0, key="eta_u"):
    """Return the finite input alphabet [U]_{η^u} of a class.

    `key` names where η^u was set, for the error of a box input at η^u = 0
    (e.g. ``parameters.G1.odd.eta_u`` of a certificate).
    """
    eta_u = Fraction(eta_u)
    axes = []
    for name, spec in zip(cls.inputs, cls.input_set):
        if spec[0] == "set":
            axes.append(spec[1])
        elif spec[1] == spec[2]:
            axes.append((spec[1],))
        elif eta_u <= 0:
            raise DesignError(f"input {name} ranges over a box, so eta_u must be > 0",
                              key=key, cls=cls.name, value=str(eta_u),
                              fix="design with --eta-u > 0, or give the input a finite input "
                              "set {set = [...]}")
        else:
            ks = range(_ceil(spec[1] / eta_u), _floor(spec[2] / eta_u) + 1)
            axes.append(tuple(k * eta_u for k in ks) or (spec[1],))
    alphabet = tuple(product(*axes)) if axes else ((),)
    if len(alphabet) > MAX_INPUTS:
        raise DesignError(f"{len(alphabet)} inputs is more than {MAX_INPUTS}", cls=cls.name,
                          fix="choose a larger eta_u")
    return alphabet


def _coords(grid):
    """Return grid coordinates relative to first, one int64 array per dim."""
    index = np.arange(grid.size, dtype=np.int64)
    out, stride = [], 1
    for c in grid.count:
        out.append((index // stride) % c if len(grid.count) > 1 else index)
        stride *= c
    return out


def _safe_mask(grid, box, rel):
    mask = np.ones(grid.size, dtype=bool)
    for d, ((lo, hi), e, f) in enumerate(zip(box, grid.eta, grid.first)):
        k_min = _ceil(lo / e + Fraction(1, 2)) - f
        k_max = _floor(hi / e - Fraction(1, 2)) - f
        mask &= (rel[d] >= k_min) & (rel[d] <= k_max)
    return mask


def _lcm(values):
    out = 1
    for v in values:
        out = out * v.denominator // math.gcd(out, v.denominator)
    return out


class _Dynamics:
    """A class's dynamics translated once: affine forms and interval closures."""

    def __init__(self, cls):
        names = cls.states + cls.inputs + cls.internal
        self.forms = []
        for tree in cls.dynamics:
            aff = expr.affine(tree, names)
            if aff is None:
                self.forms = None
                break
            coeffs, const = aff
            # Internal inputs enter with a sign: pick the bound each end needs once.
            self.forms.append((tuple(coeffs[s] for s in cls.states),
                               tuple(coeffs[m] for m in cls.inputs),
                               tuple(coeffs[w] for w in cls.internal), const))
        self.intervals = tuple(_compile_iv(tree) for tree in cls.dynamics)
        if self.forms is not None:
            # The same forms as integers on one denominator, for `affine_rows`.
            self.denominator = _lcm(v for xs, us, ws, c in self.forms for v in xs + us + ws + (c,))
            self.int_forms = tuple(
                tuple(tuple(int(v * self.denominator) for v in part) for part in (xs, us, ws))
                + (int(c * self.denominator),) for xs, us, ws, c in self.forms)
        self.outputs = tuple(expr.affine(t, cls.states) for t in cls.output_map)
        # An output that is one state (y = x): its hull is that state's interval, no arithmetic.
        self.output_states = tuple(_single_state(form, cls.states) for form in self.outputs)


def _single_state(form, states):
    """Return the index of the state an affine output equals, or None."""
    if form is None or form[1] != 0:
        return None
    picked = [k for k, s in enumerate(states) if form[0][s] != 0]
    return picked[0] if len(picked) == 1 and form[0][states[picked[0]]] == 1 else None


_COMPILED = {}


def compiled(cls):
    """Return the translation of a class's dynamics, made once per dynamics."""
    seen = _COMPILED.get(id(cls))       # the class object itself first: no hashing
    if seen is not None and seen[0] is cls:
        return seen[1]
    key = (cls.states, cls.inputs, cls.internal, cls.dynamics, cls.output_map)
    hit = _COMPILED.get(key)
    if hit is None:
        if len(_COMPILED) >= 512:
            _COMPILED.clear()
        hit = _COMPILED[key] = _Dynamics(cls)
    _COMPILED[id(cls)] = (cls, hit)
    return hit


def affine_rows(dyn, grid, inputs, wbox):
    """Return the exact integer constants of the affine successor boxes.

    Per state dimension d, relative grid coordinates r give
    ``k_lo = (Σ ip·r + lo[t]) // scale`` and ``k_hi = (Σ ip·r + hi[t]) // scale``
    (relative to ``grid.first``) for input t. Computed in Python integers
    on one common denominator G (no Fraction in the loop).

    Returns
    -------
    list of (ip, lo, hi, scale, flat) or None
        None if f is not affine or int64 could overflow.
    """
    if dyn.forms is None:
        return None
    dc = dyn.denominator
    m_s = [e.denominator for e in grid.eta]
    n_s = [e.numerator for e in grid.eta]
    w_den = math.lcm(*(v.denominator for ab in wbox for v in ab),
                     *(v.denominator for u in inputs for v in u))
    g_all = 2 * dc * math.lcm(*m_s) * w_den      # every value below is an integer times 1/G
    per_dc = g_all // dc
    gx = [per_dc // m for m in m_s]
    wbox_g = [(a.numerator * (per_dc // a.denominator), b.numerator * (per_dc // b.denominator))
              for a, b in wbox]
    inputs_g = [[v.numerator * (per_dc // v.denominator) for v in u] for u in inputs]
    rows = []
    for d, (alpha, beta, gamma, kappa) in enumerate(dyn.int_forms):
        a_g = [a * n * g for a, n, g in zip(alpha, n_s, gx)]      # a_s·η_s·G
        half = sum(map(abs, a_g)) // 2                              # Σ|a_s|·η_s/2·G
        base = kappa * per_dc + sum(a * f for a, f in zip(a_g, grid.first))
        w_lo = w_hi = base
        for c, (a, b) in zip(gamma, wbox_g):
            w_lo, w_hi = (w_lo + c * a, w_hi + c * b) if c >= 0 else (w_lo + c * b, w_hi + c * a)
        # k = floor(V·m_d/(G·n_d) + 1/2) − first_d, times 2·G·n_d throughout.
        m_d, n_d, f_d = m_s[d], n_s[d], grid.first[d]
        scale = 2 * g_all * n_d
        off = g_all * n_d
        ip = [2 * m_d * a for a in a_g]
        lo, hi = [], []
        for u in inputs_g:
            bu = sum(b * v for b, v in zip(beta, u))
            lo.append(2 * m_d * (w_lo - half + bu) + off - 2 * f_d * off)
            hi.append(2 * m_d * (w_hi + half + bu) - off - 2 * f_d * off)
        g = math.gcd(scale, *ip, *lo, *hi)
        scale //= g
        ip = [a // g for a in ip]
        lo = [v // g for v in lo]
        hi = [v // g + scale - 1 for v in hi]          # ceil(n / L) = (n + L − 1) // L
        bound = sum(abs(a) * c for a, c in zip(ip, grid.count)) + max(map(abs, lo + hi)) + scale
        if bound >= 1 << 62:
            return None
        # The image width does not depend on the cell: flat only if it is 0.
        rows.append((ip, lo, hi, scale, half == 0 and w_hi == w_lo))
    return rows


def _affine_boxes(dyn, grid, inputs, wbox, rel):
    """Return exact (lo, hi) int boxes for affine f, or None if not affine."""
    rows = affine_rows(dyn, grid, inputs, wbox)
    if rows is None:
        return None
    cells, n_in, dims = grid.size, len(inputs), len(grid.count)
    lo = np.empty((cells, n_in, dims), dtype=np.int32)
    hi = np.empty((cells, n_in, dims), dtype=np.int32)
    for d, (ip, q_lo, q_hi, scale, flat) in enumerate(rows):
        num = np.zeros(cells, dtype=np.int64)
        for a, r in zip(ip, rel):
            if a:
                num += a * r
        c_d = grid.count[d]
        for t in range(n_in):
            k_lo = (num + q_lo[t]) // scale
            k_hi = (num + q_hi[t]) // scale
            if flat:
                k_lo, k_hi = np.minimum(k_lo, k_hi), np.maximum(k_lo, k_hi)
            np.clip(k_lo, -1, c_d, out=lo[:, t, d], casting="unsafe")
            np.clip(k_hi, -1, c_d, out=hi[:, t, d], casting="unsafe")
    return lo, hi


# -- sound float enclosure for non-affine f ---------------------------------

def _down(v):
    return v - (np.abs(v) * _REL + _TINY)


def _up(v):
    return v + (np.abs(v) * _REL + _TINY)


def _compile_iv(node):
    """Translate a tree once into a closure: env of intervals -> interval.

    Every rounded float result is widened outward (`_down`, `_up`).
    """
    kind = node[0]
    if kind == "num":
        v = float(node[1])
        const = (_down(np.float64(v)), _up(np.float64(v)))
        return lambda env: const
    if kind == "var":
        name = node[1]
        return lambda env: env[name]
    if kind == "neg":
        inner = _compile_iv(node[1])

        def neg(env):
            lo, hi = inner(env)
            return -hi, -lo
        return neg
    if kind == "call" and node[1] in _ELEMENTARY:
        arg, f = _compile_iv(node[2][0]), node[1]
        return lambda env: _elementary(f, *arg(env))
    if kind == "call":
        args = [_compile_iv(a) for a in node[2]]
        if node[1] == "abs":
            def absolute(env):
                lo, hi = args[0](env)
                low = np.where(lo >= 0, lo, np.where(hi <= 0, -hi, 0.0))
                return low, np.maximum(np.abs(lo), np.abs(hi))
            return absolute
        pick = np.maximum if node[1] == "max" else np.minimum

        def extreme(env):
            lo, hi = args[0](env)
            for f in args[1:]:
                a, b = f(env)
                lo, hi = pick(lo, a), pick(hi, b)
            return lo, hi
        return extreme
    if kind == "pow":
        base_of, k = _compile_iv(node[1]), node[2]

        def power(env):
            base = base_of(env)
            if k == 0:
                return np.float64(1.0), np.float64(1.0)
            lo, hi = base
            for _ in range(k - 1):
                lo, hi = _mul((lo, hi), base)
            if k % 2 == 0:
                b_lo, b_hi = base
                lo = np.where((b_lo <= 0) & (b_hi >= 0), 0.0, np.maximum(lo, 0.0))
            return lo, hi
        return power
    left, right = _compile_iv(node[1]), _compile_iv(node[2])
    if kind == "add":
        def add(env):
            a, b = left(env), right(env)
            return _down(a[0] + b[0]), _up(a[1] + b[1])
        return add
    if kind == "sub":
        def sub(env):
            a, b = left(env), right(env)
            return _down(a[0] - b[1]), _up(a[1] - b[0])
        return sub
    if kind == "mul":
        return lambda env: _mul(left(env), right(env))

    def div(env):
        a, b = left(env), right(env)
        zero = (b[0] <= 0) & (b[1] >= 0)
        with np.errstate(divide="ignore", invalid="ignore"):
            inv = (_down(1.0 / b[1]), _up(1.0 / b[0]))
        lo, hi = _mul(a, inv)
        return np.where(zero, -np.inf, lo), np.where(zero, np.inf, hi)
    return div


_ELEMENTARY = ("sin", "cos", "exp", "log", "sqrt", "tanh")
_PAD = 4e-16   # numpy's sin, cos, exp, log, tanh are within a few ulps: pad 4 of them, relative


def _elementary(f, lo, hi):
    """Enclose an elementary function of [lo, hi], rounded outward.

    exp, log, sqrt, tanh are increasing; sin and cos take the hull of the
    endpoint values and of every extremum k*pi/2 (+-1) that may lie inside
    (tested with a margin, so a rounding can only widen the result).
    """
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        if f != "sin" and f != "cos":
            fn = getattr(np, f)
            a, b = fn(np.maximum(lo, 0.0) if f in ("log", "sqrt") else lo), fn(hi)
            a = np.where(lo < 0, np.nan if f == "sqrt" else -np.inf, a) if f in ("log", "sqrt") \
                else a
            return a - np.abs(a) * _PAD - 1e-300, b + np.abs(b) * _PAD + 1e-300
        shift = 0.5 if f == "cos" else 0.0   # cos x = sin(x + pi/2)
        a, b = np.sin(lo + shift * np.pi), np.sin(hi + shift * np.pi)
        out_lo = np.minimum(a, b) - 1e-15 - np.abs(lo) * 1e-15
        out_hi = np.maximum(a, b) + 1e-15 + np.abs(hi) * 1e-15
        t_lo, t_hi = lo / np.pi + shift - 1e-9, hi / np.pi + shift + 1e-9
        # maxima of sin at 2k + 1/2 (in units of pi), minima at 2k + 3/2
        top = np.floor((t_hi - 0.5) / 2) >= np.ceil((t_lo - 0.5) / 2)
        bottom = np.floor((t_hi - 1.5) / 2) >= np.ceil((t_lo - 1.5) / 2)
        return np.where(bottom, -1.0, out_lo), np.where(top, 1.0, out_hi)


def _mul(a, b):
    with np.errstate(invalid="ignore", over="ignore"):
        ps = [a[0] * b[0], a[0] * b[1], a[1] * b[0], a[1] * b[1]]
    lo = np.minimum.reduce(np.broadcast_arrays(*ps))
    hi = np.maximum.reduce(np.broadcast_arrays(*ps))
    return _down(lo), _up(hi)


def _float_boxes(cls, dyn, grid, inputs, wbox, rel):
    cells, n_in, dims = grid.size, len(inputs), len(cls.states)
    lo = np.empty((cells, n_in, dims), dtype=np.int32)
    hi = np.empty((cells, n_in, dims), dtype=np.int32)
    env = {}
    for s, e, f, r in zip(cls.states, grid.eta, grid.first, rel):
        k = (r + f).astype(np.float64)
        e_f = float(e)
        env[s] = (_down(_down(k - 0.5) * e_f), _up(_up(k + 0.5) * e_f))
    for w, (a, b) in zip(cls.internal, wbox):
        env[w] = (_down(np.float64(float(a))), _up(np.float64(float(b))))
    for t, u in enumerate(inputs):
        for m, v in zip(cls.inputs, u):
            env[m] = (_down(np.float64(float(v))), _up(np.float64(float(v))))
        for d, iv in enumerate(dyn.intervals):
            with np.errstate(all="ignore"):
                i_lo, i_hi = (np.broadcast_to(v, (cells,)) for v in iv(env))
                inv = 1.0 / float(grid.eta[d])
                t_lo = np.minimum(i_lo * inv * (1 - _REL), i_lo * inv * (1 + _REL)) + 0.5
                t_hi = np.maximum(i_hi * inv * (1 - _REL), i_hi * inv * (1 + _REL)) - 0.5
                t_lo = t_lo - (np.abs(t_lo) + 1) * 2.0 ** -46
                t_hi = t_hi + (np.abs(t_hi) + 1) * 2.0 ** -46
                f_d, c_d = grid.first[d], grid.count[d]
                k_lo = np.floor(np.nan_to_num(t_lo, nan=-np.inf)).clip(f_d - 1, f_d + c_d) - f_d
                k_hi = np.ceil(np.nan_to_num(t_hi, nan=np.inf)).clip(f_d - 1, f_d + c_d) - f_d
            a, b = np.minimum(k_lo, k_hi), np.maximum(k_lo, k_hi)
            lo[:, t, d] = a
            hi[:, t, d] = b
    return lo, hi


def abstract(quotient, node, eta_x, eta_u=0, exact=True):
    """Build the local symbolic model of one quotient node.

    Parameters
    ----------
    quotient : Quotient
        The network's quotient graph.
    node : str
        The quotient node name (e.g. ``"G1.odd"``).
    eta_x : Fraction or sequence of Fraction
        State grid spacing.
    eta_u : Fraction
        Input grid spacing (0 for finite input sets).
    exact : bool
        Use the exact integer path when f is affine (else the float path).

    Returns
    -------
    Abstraction
    """
    n = quotient.nodes[node]
    cls = n.cls
    grid = state_grid(n.safe_set, eta_x)
    inputs = input_alphabet(cls, eta_u, f"parameters.{node}.eta_u")
    wbox = internal_box(quotient, node)
    rel = _coords(grid)
    dyn = compiled(cls)
    boxes = _affine_boxes(dyn, grid, inputs, wbox, rel) if exact else None
    is_exact = boxes is not None
    if boxes is None:
        boxes = _float_boxes(cls, dyn, grid, inputs, wbox, rel)
    # A winning cell must lie in S_i and in X_i (the checker refuses either).
    safe = _safe_mask(grid, n.safe_set, rel) & _safe_mask(grid, cls.state_set, rel)
    return Abstraction(node, cls, grid, inputs, wbox, safe, boxes[0], boxes[1], is_exact)

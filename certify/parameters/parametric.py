"""Derive a parametric class's gains as formulas in its parameters (search side).

A class with ``parameters`` (bound per row of a CSV node table) that
omits its gains gets them here, for V = |x − x′|∞, as trees in ``r`` and
the parameters, exactly as a user would write them (issues 12 and 14):

    κ = max_i Σ_j |∂f_i/∂x_j| r,  ρ_w = max_i Σ_j |∂f_i/∂w_j| r,
    ρ_u = max_i Σ_j |∂f_i/∂u_j| r,  ℓ = max_o Σ_j |∂h_o/∂x_j| r,
    ψ̲ = ψ̄ = γ̂ = r.

The dynamics must be affine in the states, inputs and internal inputs,
with coefficients that are expressions in the parameters: each partial
derivative is then that coefficient, built from the parsed tree
(`certify.check.expr`), never from user text. The kernel reads a gain
only as c·r with c rational once a row is bound (`certify.check.gains`),
so neither ``abs`` nor ``max`` may appear in what is written: the rows
of the table (read here, untrusted) must give every coefficient one
sign, written as the coefficient or its negation, and one row of each
max must dominate on every row. Otherwise the class is refused, naming
the coefficient and two rows that disagree. Whatever is written, the
kernel proves it per row, as it proves formulas a user wrote.
"""

from __future__ import annotations

from dataclasses import dataclass
from fractions import Fraction

import numpy as np

from ..check import expr
from ..check.errors import SpecError
from ..check.network import INF_NORM

__all__ = ["Formulas", "Rows", "affine_parts", "derive_class", "derive_tables", "rows_of",
           "signs", "table_rows"]

_ONE, _ZERO = ("num", Fraction(1)), ("num", Fraction(0))
_R = ("var", "r")
_CLOSE = 1e-9   # a float this close to 0 (relative to its magnitude) is decided exactly
_FIX = ("write the gains by hand as formulas in the parameters (c*r, c >= every |∂f/∂v| "
        "on the box, per row), or bind the parameters per node ([nodes.NAME] parameters "
        "= {...}), whose classes certify derives one by one")


@dataclass(frozen=True)
class Formulas:
    """The derived gains of one parametric class and why V is the ∞-norm."""

    gains: dict    # gain name -> tree in r and the parameters
    reason: str


@dataclass(frozen=True)
class Rows:
    """The distinct parameter rows a node table binds for one class."""

    params: tuple    # the class's parameter names
    values: list     # one tuple of Fraction per distinct row
    where: list      # (node name, table row number) of its first node
    floats: np.ndarray   # len(values) x len(params)


def _num(v):
    return ("num", Fraction(v))


def _add(a, b):
    if a[0] == b[0] == "num":
        return _num(a[1] + b[1])
    return b if a == _ZERO else a if b == _ZERO else ("add", a, b)


def _sub(a, b):
    if a[0] == b[0] == "num":
        return _num(a[1] - b[1])
    return a if b == _ZERO else _neg(b) if a == _ZERO else ("sub", a, b)


def _neg(a):
    return _num(-a[1]) if a[0] == "num" else a[1] if a[0] == "neg" else ("neg", a)


def _mul(a, b):
    if a[0] == b[0] == "num":
        return _num(a[1] * b[1])
    if _ZERO in (a, b):
        return _ZERO
    return b if a == _ONE else a if b == _ONE else ("mul", a, b)


def _div(a, b):
    if a[0] == b[0] == "num":
        return _num(a[1] / b[1])
    return a if b == _ONE else ("div", a, b)


def affine_parts(tree, names):
    """Split a tree that is affine in `names` into coefficient trees.

    Parameters
    ----------
    tree : tuple
        A parsed expression (`certify.check.expr`).
    names : collection of str
        The variables (states, inputs, internal inputs); every other
        name is a parameter.

    Returns
    -------
    dict or None
        Name -> the tree of its coefficient (names absent: 0), and None
        -> the constant term; None if the tree is not affine in `names`
        (a product of two of them, a power, a function of one).
    """
    names = set(names)
    if not expr.free_names(tree) & names:
        return {None: tree}
    kind = tree[0]
    if kind == "var":
        return {tree[1]: _ONE}
    if kind == "call" or kind == "pow" and tree[2] != 1:
        return None
    if kind == "pow":
        return affine_parts(tree[1], names)
    if kind == "neg":
        a = affine_parts(tree[1], names)
        return None if a is None else {v: _neg(c) for v, c in a.items()}
    free = [not expr.free_names(t) & names for t in tree[1:3]]
    if kind == "mul" and free[0]:   # a coefficient times an affine tree
        b = affine_parts(tree[2], names)
        return None if b is None else {v: _mul(tree[1], c) for v, c in b.items()}
    if kind in ("mul", "div") and free[1]:
        a = affine_parts(tree[1], names)
        op = _mul if kind == "mul" else _div
        return None if a is None else {v: op(c, tree[2]) for v, c in a.items()}
    if kind in ("mul", "div"):   # a product of two variables, or a division by one
        return None
    a, b = affine_parts(tree[1], names), affine_parts(tree[2], names)
    if a is None or b is None:
        return None
    out = dict(a)
    for v, c in b.items():
        out[v] = (_add if kind == "add" else _sub)(out.get(v, _ZERO), c)
    return out


def _calls(tree):
    """Return the first function a tree calls, or None."""
    if tree[0] == "call":
        return tree[1]
    kids = [a for a in tree[1:] if isinstance(a, tuple)]
    return next((f for f in map(_calls, kids) if f), None)


def table_rows(network, classes=None):
    """Return {class: `Rows`} of the parametric classes a node table binds.

    Parameters
    ----------
    network : certify.check.network.Network
    classes : collection of str, optional
        Only these classes (default: all).
    """
    out, seen = {}, set()
    for name, node in network.nodes.items():
        bound = node.get("bound") if "row" in node else None
        if not bound or id(bound) in seen or classes is not None and node["class"] not in classes:
            continue   # nodes with equal values share one bound tuple
        seen.add(id(bound))
        rows = out.setdefault(node["class"], ([], []))
        rows[0].append(bound[0])
        rows[1].append((name, node["row"]))
    floats = {}   # by identity: a million rows share a few thousand numbers
    return {c: rows_of(network.classes[c].parameters, values, where, floats)
            for c, (values, where) in out.items()}


def rows_of(params, values, where=None, floats=None):
    """Return the `Rows` of distinct parameter tuples (in `params` order).

    Parameters
    ----------
    params : tuple of str
    values : list of tuple of Fraction
    where : list of (str, int), optional
        Each row's first node and its table row number, for errors.
    floats : dict, optional
        A cache id(Fraction) -> float shared between classes.
    """
    floats = {} if floats is None else floats

    def to_float(v):
        hit = floats.get(id(v))
        if hit is None:
            hit = floats[id(v)] = float(v)
        return hit
    where = where or [("", k + 1) for k in range(len(values))]
    arr = np.array([[to_float(v) for v in row] for row in values], dtype=float)
    return Rows(tuple(params), list(values), where, arr.reshape(len(values), len(params)))


def _floats(tree, rows):
    """Return (value, magnitude) of a parameter tree on every row, in floats.

    The magnitude is the tree evaluated with every operation on absolute
    values: without divisions by parameters, the rounding error of the
    value is below n·2⁻⁵³ times it for a tree of n operations, so far
    below `_CLOSE` for any tree the expression limits allow (infinities
    and NaN fall to the exact evaluation).
    """
    kind = tree[0]
    if kind == "num":
        v = np.full(len(rows.values), float(tree[1]))
        return v, np.abs(v)
    if kind == "var":
        v = rows.floats[:, rows.params.index(tree[1])]
        return v, np.abs(v)
    a, ma = _floats(tree[1], rows)
    if kind == "neg":
        return -a, ma
    if kind == "pow":
        return a ** tree[2], ma ** tree[2]
    b, mb = _floats(tree[2], rows)
    if kind == "add":
        return a + b, ma + mb
    if kind == "sub":
        return a - b, ma + mb
    if kind == "mul":
        return a * b, ma * mb
    with np.errstate(divide="ignore", invalid="ignore"):
        return a / b, ma / np.abs(b)


def _divides(tree):
    """Tell whether a tree divides by something that depends on a parameter."""
    if tree[0] in ("num", "var"):
        return False
    if tree[0] == "div" and tree[2][0] != "num":
        return True
    return any(_divides(a) for a in tree[1:] if isinstance(a, tuple))


def signs(tree, rows):
    """Return the exact sign (-1, 0 or 1) of a parameter tree on every row.

    Floats decide where they are far from 0; every other row (and every
    row of a tree that divides by a parameter) is evaluated exactly.
    """
    from ..spec import evaluate

    if tree[0] == "num":
        return np.full(len(rows.values), (tree[1] > 0) - (tree[1] < 0), dtype=int)
    if _divides(tree):
        close = np.ones(len(rows.values), dtype=bool)
        val = np.zeros(len(rows.values))
    else:
        val, mag = _floats(tree, rows)
        close = ~(np.abs(val) > _CLOSE * mag)
    out = np.sign(val).astype(int)
    for k in np.flatnonzero(close):
        v = evaluate(tree, dict(zip(rows.params, rows.values[k])))
        out[k] = (v > 0) - (v < 0)
    return out


def _row(rows, k):
    name, line = rows.where[k]
    return f"{name} (row {line}: ".lstrip() + ", ".join(
        f"{p} = {v}" for p, v in zip(rows.params, rows.values[k])) + ")"


class _Class:
    """One class's derivation: its rows, and where its errors point."""

    def __init__(self, cls, rows):
        self.cls, self.rows = cls, rows

    def fail(self, message, key, fix=_FIX, equation="(16)–(18)"):
        raise SpecError(message[:300], key=f"classes.{self.cls.name}.{key}", cls=self.cls.name,
                        equation=equation, fix=fix)

    def magnitude(self, coef, where, key):
        """Return |coef| as a tree without abs: coef or -coef on every row."""
        if coef[0] == "num":
            return _num(abs(coef[1]))
        bad = _calls(coef)
        if bad:
            self.fail(f"the coefficient {expr_text(coef)} of {where} calls {bad}: bound to a "
                      "row it is not a rational number, and gains are c*r with c rational", key)
        s = signs(coef, self.rows)
        if (s >= 0).all():
            return coef
        if (s <= 0).all():
            return _neg(coef)
        self.fail(f"the coefficient {expr_text(coef)} of {where} is positive for "
                  f"{_row(self.rows, int(np.flatnonzero(s > 0)[0]))} and negative for "
                  f"{_row(self.rows, int(np.flatnonzero(s < 0)[0]))}: its gain needs abs(...), "
                  "which the kernel does not read in a gain (c*r, c rational per row)", key)

    def largest(self, sums, gain, what):
        """Return the one sum that is at least every other on every row."""
        first = None
        for s in sums:
            below = next(((t, d) for t in sums if t is not s
                          for d in [signs(_sub(s, t), self.rows)] if (d < 0).any()), None)
            if below is None:
                return s
            first = first or (s, *below)
        a, b, d = first
        self.fail(f"{gain} is the max over {what} of Σ|coefficient|, and no {what[:-1]} is the "
                  f"largest on every row ({expr_text(a)} is below {expr_text(b)} for "
                  f"{_row(self.rows, int(np.flatnonzero(d < 0)[0]))}): max(...) is not read in a "
                  "gain", "gains")


def expr_text(tree):
    """Return a tree's canonical text (`certify.spec.to_text`)."""
    from ..spec import to_text
    return to_text(tree)


def _gain(c):
    return _R if c == _ONE else ("mul", c, _R)


def derive_class(cls, rows):
    """Derive one parametric class's gains as formulas (V = ∞-norm).

    Parameters
    ----------
    cls : certify.check.network.SubsystemClass
        A class with parameters and without gains.
    rows : Rows or None
        The distinct rows the node tables bind for it.

    Returns
    -------
    Formulas

    Raises
    ------
    SpecError
        Naming the class, key, equation and what to write: V is not the
        ∞-norm, no table row uses the class, the dynamics or output map
        are not affine, or a gain would need abs or max.
    """
    given = cls.lyapunov_given
    kind = given["kind"] if isinstance(given, dict) else INF_NORM if given == INF_NORM else None
    if kind not in (INF_NORM, "auto"):
        raise SpecError(f"a class with parameters gets derived gains for V = inf_norm only, "
                        f"not {kind or 'a V written as an expression'} (its weights or P would "
                        "differ per row)", key=f"classes.{cls.name}.lyapunov", cls=cls.name,
                        equation="(16)–(18)", fix='use lyapunov = "inf_norm" (or omit it), or '
                        "write the gains as formulas in the parameters")
    if rows is None:
        raise SpecError("no node table row has this class, so the signs of its coefficients "
                        "are unknown", key=f"classes.{cls.name}.gains", cls=cls.name,
                        equation="(16)–(18)", fix="give the class's gains, or remove it")
    one = _Class(cls, rows)
    names = cls.states + cls.inputs + cls.internal
    jac = []
    for x, t in zip(cls.states, cls.dynamics):
        parts = affine_parts(t, names)
        if parts is None:
            one.fail(f"f_{x} = {expr_text(t)} is not affine in the states, inputs and internal "
                     "inputs (a product or function of them), so its derivatives are not "
                     "formulas in the parameters", f"dynamics.{x}", equation="(17)")
        jac.append({v: one.magnitude(parts.get(v, _ZERO), f"{v} in f_{x}", f"dynamics.{x}")
                    for v in names})
    out_rows = []
    for y, t in zip(cls.outputs, cls.output_map):
        parts = affine_parts(t, cls.states)
        if parts is None:
            one.fail(f"h_{y} = {expr_text(t)} is not affine in the states", f"output_map.{y}",
                     equation="(16)")
        out_rows.append({x: one.magnitude(parts.get(x, _ZERO), f"{x} in h_{y}",
                                          f"output_map.{y}") for x in cls.states})

    def total(row, over):
        s = _ZERO
        for v in over:
            s = _add(s, row[v])
        return s

    def gain(g, table, over, what):
        sums = [total(row, over) for row in table]
        return _gain(_ZERO if not sums else sums[0] if len(sums) == 1 else
                     one.largest(sums, g, what))
    gains = {"psi_lower": _R, "psi_upper": _R,
             "kappa": gain("kappa", jac, cls.states, "states"),
             "rho_w": gain("rho_w", jac, cls.internal, "states"),
             "rho_u": gain("rho_u", jac, cls.inputs, "states"),
             "gamma_hat": _R, "ell": gain("ell", out_rows, cls.states, "outputs")}
    why = ("inf_norm: a class with parameters gets its gains derived as formulas in them for "
           "V = inf_norm only (a weighted or quadratic V would need its weights or P per row)")
    return Formulas(gains, why)


def derive_tables(network, names):
    """Derive the gains of the parametric classes `names` of a network.

    Parameters
    ----------
    network : certify.check.network.Network
    names : list of str
        Classes with parameters that omit their gains.

    Returns
    -------
    dict
        Class name -> `Formulas`.
    """
    if not names:   # no pass over a million table rows for nothing
        return {}
    rows = table_rows(network, set(names))
    return {n: derive_class(network.classes[n], rows.get(n)) for n in names}

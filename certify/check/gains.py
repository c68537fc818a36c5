"""Exact analysis of gain trees in ``r``: K∞, slopes, values.

Gains are trees from `certify.check.expr` over the one name ``r`` and
are read on r ≥ 0. Every test here is sound and only sufficient: a gain
it cannot decide gets ``holds=False`` with a reason that says so, never
a pass. Before expanding or evaluating a tree, `certify.check.expr.guard`
bounds its growth, so a hostile ``((r^16)^16)^16`` is refused instead of
computed.
"""

from __future__ import annotations

from dataclasses import dataclass
from fractions import Fraction

from . import expr

__all__ = ["Decision", "value", "kinf", "linear", "slopes"]

_guard = expr.guard
_ZERO, _ONE = Fraction(0), Fraction(1)


@dataclass(frozen=True)
class Decision:
    """A yes/no answer with the reason a human reads."""

    holds: bool
    reason: str


def value(tree, r):
    """Evaluate a gain exactly at ``r``, or say why it cannot be.

    Parameters
    ----------
    tree : tuple
        A gain tree in ``r``.
    r : Fraction
        The argument.

    Returns
    -------
    (Fraction or None, str)
        The value, or None and the reason.
    """
    # Sizes grow with the argument's too: a costly gain at a 400-digit
    # argument, once per quotient edge, is a hang.
    why = _guard(tree) or _guard(tree, (r.numerator.bit_length(), r.denominator.bit_length()))
    if why:
        return None, why
    try:
        return expr.evaluate(tree, {"r": r}), ""
    except ZeroDivisionError:
        return None, f"division by zero at r = {r}"


def _const(tree):
    """Return the constant a tree equals everywhere, or None."""
    p = expr.polynomial(tree)
    if p is None or set(p) - {()}:
        return None
    return p.get((), _ZERO)


def _sufficient_kinf(tree):
    """Structural K∞ test on r ≥ 0: True only when provably K∞."""
    p = expr.polynomial(tree)
    if p is not None:
        # Zero constant, nonnegative coefficients, some positive one of
        # degree >= 1: 0 at 0, strictly increasing and unbounded.
        return () not in p and bool(p) and all(c > 0 for c in p.values())
    kind = tree[0]
    if kind == "call":
        # max/min of K∞ are K∞; abs of a K∞ (nonnegative) is itself.
        return all(_sufficient_kinf(a) for a in tree[2])
    if kind == "add":
        return _sufficient_kinf(tree[1]) and _sufficient_kinf(tree[2])
    if kind == "mul":
        left, right = _const(tree[1]), _const(tree[2])
        if left is not None:
            return left > 0 and _sufficient_kinf(tree[2])
        if right is not None:
            return right > 0 and _sufficient_kinf(tree[1])
        return _sufficient_kinf(tree[1]) and _sufficient_kinf(tree[2])
    if kind == "div":
        c = _const(tree[2])
        return c is not None and c > 0 and _sufficient_kinf(tree[1])
    if kind == "pow":
        return tree[2] >= 1 and _sufficient_kinf(tree[1])
    return False


def kinf(tree, zero_ok=False):
    """Decide soundly that a gain is of class K∞ on r ≥ 0.

    Parameters
    ----------
    tree : tuple
        A gain tree in ``r``.
    zero_ok : bool
        Also accept the zero function (ρ_w without internal inputs,
        ρ_u without inputs).

    Returns
    -------
    Decision
    """
    why = _guard(tree)
    if why:
        return Decision(False, f"cannot decide: {why}")
    text = expr.to_text(tree)
    p = expr.polynomial(tree)
    if p == {} or linear(tree) == 0:
        return Decision(zero_ok, "the zero gain" + (" (allowed here)" if zero_ok else " is not K_inf"))
    if _sufficient_kinf(tree):
        return Decision(True, f"{text} is K_inf")
    at0, err = value(tree, _ZERO)
    if at0 is None:
        return Decision(False, f"{text} is not K_inf: {err}")
    if at0 != 0:
        return Decision(False, f"{text} is not K_inf: its value at 0 is {at0}")
    if p is not None:
        top = max(p, key=lambda m: m[0][1] if m else 0)
        if p[top] < 0:
            return Decision(False, f"{text} is not K_inf: its leading coefficient is negative")
    return Decision(False, f"cannot decide exactly that {text} is K_inf (certify decides "
                    "polynomials with nonnegative coefficients and zero constant, "
                    "positive scalings, sums, products, powers, max, min, abs of those)")


def _affine_r(tree):
    """Return (c0, c1) with tree(r) = c0 + c1·r on r ≥ 0, or None."""
    kind = tree[0]
    if kind == "num":
        return tree[1], _ZERO
    if kind == "var":
        return _ZERO, _ONE
    if kind == "neg":
        a = _affine_r(tree[1])
        return None if a is None else (-a[0], -a[1])
    if kind == "pow":
        a = _affine_r(tree[1])
        if a is None or tree[2] == 1:
            return a
        if tree[2] == 0:
            return _ONE, _ZERO
        return (a[0] ** tree[2], _ZERO) if a[1] == 0 else None
    if kind == "call":
        args = [_affine_r(t) for t in tree[2]]
        if None in args:
            return None
        if tree[1] == "abs":
            c0, c1 = args[0]
            return (abs(c0), _ZERO) if c1 == 0 else (_ZERO, abs(c1)) if c0 == 0 else None
        pick = max if tree[1] == "max" else min
        if all(c0 == 0 for c0, _ in args):   # max(a r, b r) = max(a, b) r for r >= 0
            return _ZERO, pick(c1 for _, c1 in args)
        if all(c1 == 0 for _, c1 in args):
            return pick(c0 for c0, _ in args), _ZERO
        return None
    a, b = _affine_r(tree[1]), _affine_r(tree[2])
    if a is None or b is None:
        return None
    if kind == "add":
        return a[0] + b[0], a[1] + b[1]
    if kind == "sub":
        return a[0] - b[0], a[1] - b[1]
    if kind == "mul":
        if a[1] == 0:
            return a[0] * b[0], a[0] * b[1]
        return (a[0] * b[0], a[1] * b[0]) if b[1] == 0 else None
    if b[1] != 0 or b[0] == 0:
        return None
    return a[0] / b[0], a[1] / b[0]


def linear(tree):
    """Return c if a gain is exactly c·r on r ≥ 0, else None."""
    if _guard(tree):
        return None
    a = _affine_r(tree)
    return a[1] if a is not None and a[0] == 0 else None


def slopes(tree):
    """Bound a gain between two lines through 0, soundly, on r ≥ 0.

    Parameters
    ----------
    tree : tuple
        A gain tree in ``r``.

    Returns
    -------
    (Fraction or None, Fraction or None)
        ``(L, U)`` with L·r ≤ tree(r) ≤ U·r for every r ≥ 0 where the
        tree is defined (``abs(1/(r-1))`` has L = 0, yet no value at 1:
        callers also require `kinf`, which holds only for trees defined
        everywhere); None where certify finds no such line. For linear
        c·r both are c.
    """
    if _guard(tree):
        return None, None
    return _slopes(tree)


def _slopes(tree):
    a = _affine_r(tree)
    if a is not None:
        return (a[1] if a[0] >= 0 else None), (a[1] if a[0] <= 0 else None)
    p = expr.polynomial(tree)
    if p is not None:
        c1 = p.get((("r", 1),), _ZERO)
        rest = [c for m, c in p.items() if m != (("r", 1),)]
        # Terms of degree 0 and >= 2 all >= 0 (<= 0) only push up (down).
        return (c1 if all(c >= 0 for c in rest) else None,
                c1 if all(c <= 0 for c in rest) else None)
    kind = tree[0]
    if kind == "call":
        bounds = [_slopes(t) for t in tree[2]]
        lows, ups = [b[0] for b in bounds], [b[1] for b in bounds]
        if tree[1] == "abs":
            (lo, up), = bounds
            low = max([_ZERO] + [x for x in (lo, None if up is None else -up) if x is not None])
            return low, (None if lo is None or up is None else max(up, -lo))
        known_lo, known_up = [x for x in lows if x is not None], [x for x in ups if x is not None]
        if tree[1] == "max":   # max >= each argument; <= needs every argument
            return (max(known_lo) if known_lo else None), (None if None in ups else max(ups))
        return (None if None in lows else min(lows)), (min(known_up) if known_up else None)
    if kind == "neg":
        lo, up = _slopes(tree[1])
        return (None if up is None else -up), (None if lo is None else -lo)
    if kind in ("add", "sub"):
        (alo, aup), (blo, bup) = _slopes(tree[1]), _slopes(tree[2])
        if kind == "sub":
            blo, bup = (None if bup is None else -bup), (None if blo is None else -blo)
        return (None if None in (alo, blo) else alo + blo), (None if None in (aup, bup) else aup + bup)
    if kind in ("mul", "div"):
        c, other = _const(tree[2]), tree[1]
        if kind == "mul" and c is None:
            c, other = _const(tree[1]), tree[2]
        if c is None or (kind == "div" and c == 0):
            return None, None
        c = 1 / c if kind == "div" else c
        lo, up = _slopes(other)
        if c < 0:
            lo, up = up, lo
        return (None if lo is None else c * lo), (None if up is None else c * up)
    return None, None

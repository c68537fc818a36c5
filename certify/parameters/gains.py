"""Symbolic δ-ISS gains: validation as K∞ and against the dynamics.

Search side: sympy decides what it can (K∞, κ < id, a gain dominating
the affine dynamics) and refuses what is wrong with an error that names
the class, the gain, the value and (16)–(18). The checker decides the
same questions again on its own, more conservatively.
"""

from __future__ import annotations

from dataclasses import dataclass
from fractions import Fraction

import sympy

from ..check import expr
from ..check.errors import DesignError, SpecError
from ..check.network import INF_NORM

__all__ = ["R", "to_sympy", "LinearGains", "linear_gains", "validate_class",
           "ClassReport", "affine_norms"]

R = sympy.Symbol("r", nonnegative=True)
_EQ = "(16)–(18)"
_LABEL = {"psi_lower": "ψ̲", "psi_upper": "ψ̄", "kappa": "κ", "rho_w": "ρ_w",
          "rho_u": "ρ_u", "gamma_hat": "γ̂", "ell": "ℓ"}


def to_sympy(tree, symbols=None):
    """Convert a whitelist tree into a sympy expression.

    Parameters
    ----------
    tree : tuple
        A tree from `certify.check.expr.parse`.
    symbols : dict of str to sympy.Symbol, optional
        Symbols to use for names; ``r`` maps to the gain variable `R`.

    Returns
    -------
    sympy.Expr
    """
    symbols = symbols or {}
    kind = tree[0]
    if kind == "num":
        return sympy.Rational(tree[1].numerator, tree[1].denominator)
    if kind == "var":
        if tree[1] == "r":
            return R
        return symbols.setdefault(tree[1], sympy.Symbol(tree[1], real=True))
    if kind == "neg":
        return -to_sympy(tree[1], symbols)
    if kind == "pow":
        return to_sympy(tree[1], symbols) ** tree[2]
    if kind == "call":
        args = [to_sympy(a, symbols) for a in tree[2]]
        return {"abs": sympy.Abs, "max": sympy.Max, "min": sympy.Min}[tree[1]](*args)
    a, b = to_sympy(tree[1], symbols), to_sympy(tree[2], symbols)
    return {"add": a + b, "sub": a - b, "mul": a * b}.get(kind) if kind != "div" else a / b


def _probes(poly):
    """One point in each open interval between 0 and the positive roots."""
    roots = sorted({rt for rt in sympy.real_roots(poly) if rt > 0})
    edges = [sympy.Integer(0)] + roots
    return roots, [(a + b) / 2 for a, b in zip(edges, edges[1:])] + [edges[-1] + 1]


def _positive_on_halfline(poly_expr):
    """Decide exactly whether a polynomial in r is > 0 for every r > 0."""
    poly = sympy.Poly(sympy.expand(poly_expr), R)
    if poly.is_zero:
        return False
    roots, probes = _probes(poly)
    return not roots and all(poly(p) > 0 for p in probes)


def _nonneg_on_halfline(poly_expr):
    """Decide exactly whether a polynomial in r is >= 0 for every r >= 0."""
    poly = sympy.Poly(sympy.expand(poly_expr), R)
    if poly.is_zero:
        return True
    _, probes = _probes(poly)
    return poly(0) >= 0 and all(poly(p) >= 0 for p in probes)


def _is_kinf(tree):
    """Return True, or a reason why a gain tree is not (decidably) K∞."""
    if tree[0] == "call":
        args = tree[2]
        for a in args:
            sub = _is_kinf(a)
            if sub is not True:
                return sub
        return True   # max, min and abs (on r >= 0) of K∞ functions are K∞
    if tree[0] == "mul":
        for const, other in ((tree[1], tree[2]), (tree[2], tree[1])):
            if expr.free_names(const) == set():
                c = expr.evaluate(const, {})
                return _is_kinf(other) if c > 0 else f"it is scaled by {c} <= 0"
    poly = expr.polynomial(tree)
    if poly is None:
        return "certify can decide K∞ only for polynomials in r and max, min, abs of them"
    g = to_sympy(tree)
    if g.subs(R, 0) != 0:
        return f"g(0) = {g.subs(R, 0)} is not 0"
    if sympy.Poly(g, R).degree() < 1:
        return "it is constant"
    if not _increasing(g):
        return "it is not strictly increasing on r >= 0"
    if sympy.Poly(g, R).LC() <= 0:
        return "it is not unbounded"
    return True


def _increasing(g):
    # g' >= 0 with only isolated zeros (e.g. r^3 at 0) still gives a strictly
    # increasing g; g' is a nonzero polynomial, so its zeros are isolated.
    d = sympy.diff(g, R)
    return d != 0 and _nonneg_on_halfline(d)


def _below_id(tree):
    """Sound test of κ < id on r > 0."""
    if tree[0] == "call" and tree[1] in ("max", "abs"):
        return all(_below_id(a) for a in tree[2])
    if tree[0] == "call" and tree[1] == "min":
        return any(_below_id(a) for a in tree[2])
    if expr.polynomial(tree) is None:
        return False
    return _positive_on_halfline(R - to_sympy(tree))


def _dominates(tree, slope):
    """Sound test of g(r) >= slope*r for every r >= 0."""
    if slope == 0:
        return True
    if tree[0] == "call" and tree[1] in ("max",):
        return any(_dominates(a, slope) for a in tree[2])
    if tree[0] == "call" and tree[1] in ("min", "abs"):
        return all(_dominates(a, slope) for a in tree[2])
    if expr.polynomial(tree) is None:
        return False
    return _nonneg_on_halfline(to_sympy(tree) - sympy.Rational(slope.numerator, slope.denominator) * R)


def _dominated(tree, slope):
    """Sound test of g(r) <= slope*r for every r >= 0."""
    if tree[0] == "call" and tree[1] in ("max", "abs"):
        return all(_dominated(a, slope) for a in tree[2])
    if tree[0] == "call" and tree[1] == "min":
        return any(_dominated(a, slope) for a in tree[2])
    if expr.polynomial(tree) is None:
        return False
    return _nonneg_on_halfline(sympy.Rational(slope.numerator, slope.denominator) * R - to_sympy(tree))


def affine_norms(cls):
    """Return the ∞-norms of A, D, B and C of an affine class, or None.

    Parameters
    ----------
    cls : certify.check.network.SubsystemClass

    Returns
    -------
    dict or None
        ``{"kappa": ‖A‖∞, "rho_w": ‖D‖∞, "rho_u": ‖B‖∞, "ell": ‖C‖∞}`` when
        x⁺ = Ax + Dw + Bu + c and y = Cx + c' are affine, else None.
    """
    names = cls.states + cls.internal + cls.inputs
    rows = [expr.affine(t, names) for t in cls.dynamics]
    outs = [expr.affine(t, cls.states) for t in cls.output_map]
    if any(r is None for r in rows + outs):
        return None

    def norm(table, cols):
        return max((sum(abs(row[0][c]) for c in cols) for row in table), default=Fraction(0))
    return {"kappa": norm(rows, cls.states), "rho_w": norm(rows, cls.internal),
            "rho_u": norm(rows, cls.inputs), "ell": norm(outs, cls.states)}


@dataclass(frozen=True)
class ClassReport:
    """What certify verified about one class's gains."""

    name: str
    verified: bool
    note: str


def validate_class(cls):
    """Validate a class's gains; raise on a wrong claim.

    Every gain must be K∞ (ρ_w may be 0 without internal inputs and ρ_u
    0 without inputs) and κ < id. For affine dynamics with V = ∞-norm
    distance, the gains must dominate the dynamics: κ ≥ ‖A‖∞·r,
    ρ_w ≥ ‖D‖∞·r, ρ_u ≥ ‖B‖∞·r, γ̂ ≥ r, ψ̲ ≤ r ≤ ψ̄ and ℓ ≥ ‖C‖∞·r.

    Parameters
    ----------
    cls : certify.check.network.SubsystemClass

    Returns
    -------
    ClassReport

    Raises
    ------
    SpecError
        Naming the class, the gain, its value and (16)–(18).
    """
    for g, tree in cls.gains.items():
        text = expr.to_text(tree)
        if tree == ("num", Fraction(0)) and (g == "rho_w" and not cls.internal
                                             or g == "rho_u" and not cls.inputs):
            continue
        verdict = _is_kinf(tree)
        if verdict is not True:
            raise SpecError(f"gain {_LABEL[g]} = {text} is not K∞: {verdict}",
                            key=f"classes.{cls.name}.gains.{g}", cls=cls.name, value=text,
                            equation=_EQ, fix="give a continuous, strictly increasing, "
                            "unbounded gain with g(0) = 0, e.g. c*r with c > 0")
    kappa = expr.to_text(cls.gains["kappa"])
    if not _below_id(cls.gains["kappa"]):
        raise SpecError(f"κ = {kappa} is not below id", key=f"classes.{cls.name}.gains.kappa",
                        cls=cls.name, value=kappa, equation="(17)",
                        fix="δ-ISS needs κ < id, e.g. κ = c*r with c < 1")
    norms = affine_norms(cls)
    if cls.lyapunov != INF_NORM or norms is None:
        why = ("V is not the ∞-norm distance" if cls.lyapunov != INF_NORM
               else "the dynamics are not affine")
        return ClassReport(cls.name, False, f"gains of class {cls.name} are claims certify "
                           f"cannot verify ({why}); the certificate rests on them")
    needs = {"kappa": norms["kappa"], "rho_w": norms["rho_w"], "rho_u": norms["rho_u"],
             "gamma_hat": Fraction(1), "psi_upper": Fraction(1), "ell": norms["ell"]}
    for g, slope in needs.items():
        if not _dominates(cls.gains[g], slope):
            text = expr.to_text(cls.gains[g])
            raise SpecError(f"gain {_LABEL[g]} = {text} is smaller than the dynamics need "
                            f"({slope}*r)", key=f"classes.{cls.name}.gains.{g}", cls=cls.name,
                            value=text, equation="(17)" if g in ("kappa", "rho_w", "rho_u")
                            else _EQ, fix=f"use {_LABEL[g]} >= {slope}*r")
    if not _dominated(cls.gains["psi_lower"], Fraction(1)):
        text = expr.to_text(cls.gains["psi_lower"])
        raise SpecError(f"ψ̲ = {text} exceeds r, but V = |x - x'| needs ψ̲ <= r",
                        key=f"classes.{cls.name}.gains.psi_lower", cls=cls.name, value=text,
                        equation="(16)", fix="use psi_lower = \"r\"")
    return ClassReport(cls.name, True, f"gains of class {cls.name} verified against its "
                       "affine dynamics (V = ∞-norm distance)")


@dataclass(frozen=True)
class LinearGains:
    """The coefficients of a class's linear gains (Section 4)."""

    kappa: Fraction
    rho_w: Fraction
    rho_u: Fraction
    gamma_hat: Fraction
    alpha_inv: Fraction    # α̲⁻¹(v) = alpha_inv * v, α̲ = ψ̲ ∘ ℓ⁻¹


def _linear(cls, g):
    tree = cls.gains[g]
    poly = expr.polynomial(tree)
    if poly is not None and set(poly) <= {(("r", 1),)}:
        return poly.get((("r", 1),), Fraction(0))
    raise DesignError(f"Section 4 needs linear gains, but {_LABEL[g]} = "
                      f"{expr.to_text(tree)} is not c*r", key=f"classes.{cls.name}.gains.{g}",
                      cls=cls.name, value=expr.to_text(tree), equation="(22)",
                      fix=f"give {_LABEL[g]} as c*r (a linear upper bound is also a valid gain)")


def linear_gains(cls):
    """Return the exact coefficients of a class's linear gains.

    Raises
    ------
    DesignError
        If a gain that Section 4 needs is not linear.
    """
    c = {g: _linear(cls, g) for g in ("kappa", "rho_w", "rho_u", "gamma_hat", "psi_lower", "ell")}
    return LinearGains(c["kappa"], c["rho_w"], c["rho_u"], c["gamma_hat"],
                       c["ell"] / c["psi_lower"])

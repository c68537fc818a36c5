"""Theorem 3: (12)–(14) make Ṽ of (15) a ϖ-ASF (8)–(9).

Ṽ(x, x̂) = sup_i (ϖ/ϖ_i) V_i(x_i, x̂_i). The derivation works at an
arbitrary cell i and an arbitrary in-neighbour j ∈ N_i; the supremum
enters only through its two defining properties, each member is below
it and it is below every common upper bound, stated as hypotheses.

(8): α̲(|h_i − ĥ_i|) ≤ α̲_i(|h_i − ĥ_i|) ≤ V_i ≤ (ϖ/ϖ_i) V_i ≤ Ṽ by (12),
(10) and (13), then the supremum over i. (9): Ṽ ≤ ϖ gives V_j ≤ ϖ_j,
so |w_ij − ŵ_ij| ≤ |y_ji − ŷ_ji| + φ_ij ≤ α̲_j⁻¹(ϖ_j) + φ_ij ≤ ϑ_i by
(6), (7), (10) and (14); the local step (11) gives V_i⁺ ≤ ϖ_i, hence
Ṽ⁺ ≤ ϖ. Linear gains take α̲_i = a_i r; K∞ gains use monotonicity of
α̲_j⁻¹ and the pointwise order (12). A third result bounds every member
of (15) uniformly in i by (12)–(13), so the supremum is finite.
"""

from __future__ import annotations

import sympy as sp

from .derivation import Hypothesis as H
from .derivation import Result, apply, combine, le, lt, reciprocal

__all__ = ["LINEAR", "KINF", "WELL_DEFINED", "RESULTS"]

a, a_i, a_j = sp.symbols("alpha alpha_i alpha_j", real=True)
varpi, varpi_i, varpi_j, vartheta_i, phi = sp.symbols(
    "varpi varpi_i varpi_j vartheta_i phi_ij", real=True)
V_i, V_j, e_i, e_j, E, Vt, Vtp, Vp_i, dw_ij, dw_i = sp.symbols(
    "V_i V_j e_i e_j E Vt Vt^+ V_i^+ dw_ij dw_i", real=True)

_SUP = "(15)"


def _common(alpha_i_of, alpha_of, alpha_inv_j_of, alpha_ok=sp.true):
    """Hypotheses shared by both gain classes."""
    return (
        H("0<varpi_i", lt(0, varpi_i), "(13)", "uniform_varpi", "ϖ_i > 0"),
        H("0<varpi_j", lt(0, varpi_j), "(13)", "uniform_varpi", "ϖ_j > 0"),
        H("varpi_i<=varpi", le(varpi_i, varpi), "(13)", "uniform_varpi", "ϖ_i ≤ ϖ"),
        H("(14)", le(alpha_inv_j_of(varpi_j) + phi, vartheta_i), "(14)", "compositional",
          "α̲_j⁻¹(ϖ_j) + φ_ij ≤ ϑ_i for the edge j → i"),
        H("(10)i", le(alpha_i_of(e_i), V_i), "(10)", None, "local ASF (10) at i"),
        H("0<=V_i", le(0, V_i), "(10)", None, "V_i ≥ 0"),
        H("0<=e_i", le(0, e_i), "(5)", None, "a norm is nonnegative"),
        H("(6)-(7)", le(dw_ij, e_j + phi), "(6)–(7)", None,
          "|w_ij − ŵ_ij| ≤ |y_ji − ŷ_ji| + |ŷ_ji − ŵ_ij| ≤ |h_j − ĥ_j| + φ_ij"),
        H("sup i", le(varpi / varpi_i * V_i, Vt), _SUP, None, "each member is ≤ Ṽ"),
        H("sup j", le(varpi / varpi_j * V_j, Vt), _SUP, None, "each member is ≤ Ṽ"),
        H("(9) premise", le(Vt, varpi), "(9)", None, "Ṽ(x, x̂) ≤ ϖ"),
        H("max j", sp.Implies(le(dw_ij, vartheta_i), le(dw_i, vartheta_i)), "(2)", None,
          "|w_i − ŵ_i| is the max over the finitely many j ∈ N_i"),
        H("(11)", sp.Implies(sp.And(le(V_i, varpi_i), le(dw_i, vartheta_i)), le(Vp_i, varpi_i)),
          "(11)", None, "local ASF step (11) at i (Theorem 2)"),
        H("sup+", sp.Implies(le(varpi / varpi_i * Vp_i, varpi), le(Vtp, varpi)), _SUP, None,
          "Ṽ⁺ is the least upper bound of its members"),
        H("sup e", sp.Implies(sp.And(alpha_ok, le(alpha_of(e_i), Vt)),
                                     le(alpha_of(E), Vt)), "(5)", None,
          "‖h − ĥ‖ = sup_i |h_i − ĥ_i| and α̲ is continuous and increasing"),
    )


def _tail():
    """Steps from V_j ≤ ϖ_j to Ṽ⁺ ≤ ϖ, shared by both gain classes."""
    return (
        combine("0<varpi", lt(0, varpi), (1, "0<varpi_i"), (1, "varpi_i<=varpi")),
        reciprocal("1/varpi", lt(0, 1 / varpi), "0<varpi"),
        reciprocal("1/varpi_i", lt(0, 1 / varpi_i), "0<varpi_i"),
        combine("V_i<=varpi_i", le(V_i, varpi_i), (1, "0<varpi_i", "1/varpi", "sup i"),
                (1, "0<varpi_i", "1/varpi", "(9) premise")),
        combine("V_j<=varpi_j", le(V_j, varpi_j), (1, "0<varpi_j", "1/varpi", "sup j"),
                (1, "0<varpi_j", "1/varpi", "(9) premise")),
    )


def _finish():
    return (
        apply("dw_i", le(dw_i, vartheta_i), "max j"),
        apply("V_i^+", le(Vp_i, varpi_i), "(11)"),
        combine("member+", le(varpi / varpi_i * Vp_i, varpi),
                (1, "0<varpi", "1/varpi_i", "V_i^+")),
        apply("(9)", le(Vtp, varpi), "sup+"),
    )


_CONCLUSIONS = lambda alpha_of: (("(8)", le(alpha_of(E), Vt)), ("(9)", le(Vtp, varpi)))

LINEAR = Result(
    "Theorem 3 (linear gains)",
    "(12)–(14) ⇒ Ṽ of (15) is a ϖ-ASF (8)–(9), α̲_i = α_i r",
    (
        H("0<alpha", lt(0, a), "(12)", "uniform_alpha", "α̲ = α r with α > 0"),
        H("alpha<=alpha_i", le(a, a_i), "(12)", "uniform_alpha", "α̲ ≤ α̲_i"),
        H("0<alpha_j", lt(0, a_j), "(12)", "uniform_alpha", "α̲_j = α_j r with α_j > 0"),
        H("(10)j", le(a_j * e_j, V_j), "(10)", None, "local ASF (10) at j"),
    ) + _common(lambda r: a_i * r, lambda r: a * r, lambda r: r / a_j, lt(0, a)),
    _CONCLUSIONS(lambda r: a * r),
    _tail() + (
        combine("member", le(a * e_i, Vt), (1, "sup i"), (1, "0<=V_i", "varpi_i<=varpi", "1/varpi_i"),
                (1, "(10)i"), (1, "0<=e_i", "alpha<=alpha_i")),
        apply("(8)", le(a * E, Vt), "sup e"),
        reciprocal("1/alpha_j", lt(0, 1 / a_j), "0<alpha_j"),
        combine("dw_ij", le(dw_ij, vartheta_i), (1, "(6)-(7)"), (1, "1/alpha_j", "(10)j"),
                (1, "1/alpha_j", "V_j<=varpi_j"), (1, "(14)")),
    ) + _finish(),
)

_r, _s = sp.symbols("r s", real=True)
al, ali, alj_inv = (sp.Function(n) for n in ("alpha", "alpha_i", "alpha_j^-1"))

KINF = Result(
    "Theorem 3 (K∞ gains)",
    "(12)–(14) ⇒ Ṽ of (15) is a ϖ-ASF (8)–(9), α̲, α̲_i ∈ K∞, by monotonicity",
    (
        H("(12)", sp.Implies(le(0, _r), le(al(_r), ali(_r))), "(12)", "uniform_alpha",
          "α̲ ≤ α̲_i pointwise", (_r,)),
        H("inv mono", sp.Implies(sp.And(le(0, _r), le(_r, _s)), le(alj_inv(_r), alj_inv(_s))),
          "(12)", "uniform_alpha", "α̲_j⁻¹ ∈ K∞ is increasing", (_r, _s)),
        H("(10)j", le(e_j, alj_inv(V_j)), "(10)", None, "local ASF (10) at j, inverted"),
        H("0<=V_j", le(0, V_j), "(10)", None, "V_j ≥ 0"),
    ) + _common(ali, al, alj_inv),
    _CONCLUSIONS(al),
    _tail() + (
        apply("(12)i", le(al(e_i), ali(e_i)), "(12)", {_r: e_i}),
        combine("member", le(al(e_i), Vt), (1, "sup i"), (1, "0<=V_i", "varpi_i<=varpi", "1/varpi_i"),
                (1, "(10)i"), (1, "(12)i")),
        apply("(8)", le(al(E), Vt), "sup e"),
        apply("inv", le(alj_inv(V_j), alj_inv(varpi_j)), "inv mono", {_r: V_j, _s: varpi_j}),
        combine("dw_ij", le(dw_ij, vartheta_i), (1, "(6)-(7)"), (1, "(10)j"), (1, "inv"), (1, "(14)")),
    ) + _finish(),
)

abar_i, abar, vlow, d_i, B = sp.symbols("alphabar_i alphabar varpi_low d_i B", real=True)
_bound = varpi / vlow * abar * B

WELL_DEFINED = Result(
    "Theorem 3 (Ṽ well-defined)",
    "(12)–(13) upper and lower bounds ⇒ every member of (15) is ≤ (ϖ/ϖ̲) ᾱ (‖x‖ + ‖x̂‖)",
    (
        H("(10)u", le(V_i, abar_i * d_i), "(10)", None, "V_i ≤ ᾱ_i |x_i − x̂_i|"),
        H("(12)u", le(abar_i, abar), "(12)", "uniform_alpha", "ᾱ_i ≤ ᾱ"),
        H("0<=abar", le(0, abar), "(12)", "uniform_alpha", "ᾱ ∈ K∞"),
        H("0<vlow", lt(0, vlow), "(13)", "uniform_varpi", "ϖ̲ > 0"),
        H("(13)l", le(vlow, varpi_i), "(13)", "uniform_varpi", "ϖ̲ ≤ ϖ_i"),
        H("(13)u", le(varpi_i, varpi), "(13)", "uniform_varpi", "ϖ_i ≤ ϖ"),
        H("0<=d", le(0, d_i), "(5)", None, "a norm is nonnegative"),
        H("d<=B", le(d_i, B), "(5)", None, "|x_i − x̂_i| ≤ ‖x‖ + ‖x̂‖ = B < ∞ in ℓ∞"),
    ),
    (("bounded", le(varpi / varpi_i * V_i, _bound)),),
    (
        combine("0<varpi_i", lt(0, varpi_i), (1, "0<vlow"), (1, "(13)l")),
        combine("0<varpi", lt(0, varpi), (1, "0<varpi_i"), (1, "(13)u")),
        combine("0<=B", le(0, B), (1, "0<=d"), (1, "d<=B")),
        reciprocal("1/varpi_i", lt(0, 1 / varpi_i), "0<varpi_i"),
        reciprocal("1/vlow", lt(0, 1 / vlow), "0<vlow"),
        combine("bounded", le(varpi / varpi_i * V_i, _bound),
                (1, "0<varpi", "1/varpi_i", "(10)u"),
                (1, "0<varpi", "1/varpi_i", "0<=d", "(12)u"),
                (1, "0<varpi", "1/varpi_i", "0<=abar", "d<=B"),
                (1, "0<varpi", "0<=abar", "0<=B", "1/vlow", "1/varpi_i", "(13)l")),
    ),
)

RESULTS = (LINEAR, KINF, WELL_DEFINED)

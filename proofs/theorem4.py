"""Theorem 4 with Algorithm 1: (26) ⇒ (14) and (19) for every ϖ > 0.

Linear gains. Algorithm 1 processes the SCCs of the quotient downstream
first (README slip: the SCCs whose outputs feed no unprocessed SCC go
first), and inside an SCC sets ϖ_i = σ_i r, picks φ_ij by (29) (with
(1 − κ_i), not κ_i: README slip) and ϑ_i = max_j (α̲_j⁻¹ ϖ_j + φ_ij).
Three results, each for an arbitrary cell i of the SCC, an arbitrary
in-neighbour j inside it and an arbitrary downstream out-neighbour l:

* inside an SCC: for any r > 0, (26) makes (29) feasible (φ = 0
  works), gives (14) inside the SCC, and leaves a positive slack in
  (19), so a grid η^x_i > 0 with η^u_i = 0 satisfies it;
* the first SCCs (line 5): r = ϖ / max_i σ_i is positive and gives
  0 < ϖ_i ≤ ϖ (13);
* each later SCC (line 7): r = min(ϖ / max σ, min_{i,l} α̲_i (ϑ_l − φ_li) / σ_i)
  is positive when the downstream SCC kept φ_li < ϑ_l (line 10) and
  gives (14) on the edge i → l and (13). The cap ϖ / max σ is not in
  line 7 of the paper; without it ϖ_i may exceed ϖ when α̲_i > 1.

Each min and max runs over finitely many values (the quotient is
finite), which is what makes the r of line 7 positive.
"""

from __future__ import annotations

import sympy as sp

from .derivation import Hypothesis as H
from .derivation import Result, apply, combine, eq, le, lt, reciprocal

__all__ = ["INSIDE", "FIRST", "UPSTREAM", "RESULTS"]

k, pw, pu, g, a_i, a_j = sp.symbols("kappa_i rho_wi rho_ui gammahat_i alpha_i alpha_j", real=True)
sig_i, sig_j, smax, lam, r, varpi = sp.symbols("sigma_i sigma_j sigma_max lambda_k r varpi",
                                                real=True)
varpi_i, varpi_j, phi, Phi, M, vartheta, eta_x, eta_u = sp.symbols(
    "varpi_i varpi_j phi_ij Phi_i M_i vartheta_i eta^x_i eta^u_i", real=True)
vartheta_l, phi_li = sp.symbols("vartheta_l phi_li", real=True)

_ALG = "Alg. 1"
_gamma = pw / ((1 - k) * a_j)       # (22)
_slack19 = (1 - k) * varpi_i - pw * vartheta - pu * eta_u

INSIDE = Result(
    "Theorem 4 (inside an SCC)",
    "(26) ⇒ (29) feasible, (14) inside the SCC and (19) with η^x_i > 0, for any r > 0",
    (
        H("(26)", le(_gamma * sig_j, lam * sig_i), "(26)", "small_gain",
          "γ_ij σ_j ≤ λ_k σ_i on the edge j → i, γ_ij = ρ_wi / ((1 − κ_i) α̲_j) (22)"),
        H("lambda<1", lt(lam, 1), "(26)", "small_gain", "λ_k < 1"),
        H("0<sigma_i", lt(0, sig_i), "(26)", "small_gain", "σ_k > 0"),
        H("kappa<1", lt(k, 1), "(17)", "kappa_below_id", "κ_i < id"),
        H("0<=rho_w", le(0, pw), "(16)–(18)", "gain_kinf", "ρ_wi ≥ 0"),
        H("0<gamma", lt(0, g), "(16)–(18)", "gain_kinf", "γ̂_i > 0"),
        H("0<alpha_j", lt(0, a_j), "(12)", "uniform_alpha", "α̲_j > 0"),
        H("0<r", lt(0, r), _ALG, None, "r > 0 (lines 5 and 7)"),
        H("varpi_i", eq(varpi_i, sig_i * r), _ALG, None, "line 9: ϖ_i = σ_i r"),
        H("varpi_j", eq(varpi_j, sig_j * r), _ALG, None, "line 9: ϖ_j = σ_j r"),
        H("M member", le(varpi_j / a_j, M), _ALG, None, "M_i = max_j α̲_j⁻¹ ϖ_j"),
        H("M attained", sp.Implies(lt(pw * varpi_j / a_j, (1 - k) * varpi_i),
                                   lt(pw * M, (1 - k) * varpi_i)), _ALG, None,
          "the finite max M_i is attained at some j ∈ N_ki"),
        H("(29)", lt(pw * Phi, (1 - k) * varpi_i - pw * M), "(29)", None,
          "the chosen φ: ρ_wi max_j φ_ij < (1 − κ_i) ϖ_i − ρ_wi M_i"),
        H("Phi member", le(phi, Phi), _ALG, None, "Φ_i = max_j φ_ij"),
        H("theta member", le(varpi_j / a_j + phi, vartheta), _ALG, None,
          "line 9: ϑ_i = max_j (α̲_j⁻¹ ϖ_j + φ_ij) is an upper bound"),
        H("theta lub", sp.Implies(le(varpi_j / a_j + phi, M + Phi), le(vartheta, M + Phi)),
          _ALG, None, "ϑ_i is the least upper bound"),
        H("eta_u", eq(eta_u, 0), _ALG, None, "line 13: η^u_i = 0"),
        H("eta_x", eq(g * eta_x, _slack19), _ALG, None,
          "line 13: η^x_i = γ̂_i⁻¹ of the slack (then min with span(X_i))"),
    ),
    (
        ("(29) feasible", lt(pw * M, (1 - k) * varpi_i)),
        ("(14)", le(varpi_j / a_j + phi, vartheta)),
        ("(19)", le(g * eta_x, varpi_i - k * varpi_i - pw * vartheta - pu * eta_u)),
        ("eta_x>0", lt(0, eta_x)),
    ),
    (
        combine("gain", le(pw * sig_j, lam * (1 - k) * a_j * sig_i),
                (1, "kappa<1", "0<alpha_j", "(26)")),
        reciprocal("1/alpha_j", lt(0, 1 / a_j), "0<alpha_j"),
        combine("edge", lt(pw * varpi_j / a_j, (1 - k) * varpi_i),
                (1, "0<r", "1/alpha_j", "gain"), (1, "lambda<1", "kappa<1", "0<sigma_i", "0<r"),
                (pw / a_j, "varpi_j"), (-(1 - k), "varpi_i")),
        apply("(29) feasible", lt(pw * M, (1 - k) * varpi_i), "M attained"),
        combine("member", le(varpi_j / a_j + phi, M + Phi), (1, "M member"), (1, "Phi member")),
        apply("theta", le(vartheta, M + Phi), "theta lub"),
        combine("slack", lt(0, _slack19), (1, "(29)"), (1, "0<=rho_w", "theta"),
                (pu, "eta_u")),
        combine("(19)", le(g * eta_x, varpi_i - k * varpi_i - pw * vartheta - pu * eta_u),
                (1, "eta_x")),
        reciprocal("1/gamma", lt(0, 1 / g), "0<gamma"),
        combine("eta_x>0", lt(0, eta_x), (-1 / g, "eta_x"), (1, "1/gamma", "slack")),
    ),
)

FIRST = Result(
    "Theorem 4 (first SCCs, line 5)",
    "ϖ > 0, r max σ = ϖ ⇒ r > 0 and 0 < ϖ_i ≤ ϖ (13)",
    (
        H("0<varpi", lt(0, varpi), "(13)", None, "the desired precision ϖ > 0"),
        H("0<sigma_i", lt(0, sig_i), "(26)", "small_gain", "σ_k > 0"),
        H("sigma max", le(sig_i, smax), _ALG, None, "max_i σ_i over the finite SCC"),
        H("r", eq(smax * r, varpi), _ALG, None, "line 5: r max_i σ_i = ϖ"),
        H("varpi_i", eq(varpi_i, sig_i * r), _ALG, None, "line 9: ϖ_i = σ_i r"),
    ),
    (("0<r", lt(0, r)), ("0<varpi_i", lt(0, varpi_i)), ("(13)", le(varpi_i, varpi))),
    (
        combine("0<smax", lt(0, smax), (1, "0<sigma_i"), (1, "sigma max")),
        reciprocal("1/smax", lt(0, 1 / smax), "0<smax"),
        combine("0<r", lt(0, r), (-1 / smax, "r"), (1, "1/smax", "0<varpi")),
        combine("0<varpi_i", lt(0, varpi_i), (1, "0<sigma_i", "0<r"), (-1, "varpi_i")),
        combine("(13)", le(varpi_i, varpi), (1, "r"), (1, "0<r", "sigma max"), (1, "varpi_i")),
    ),
)

_cap = a_i * (vartheta_l - phi_li) / sig_i

UPSTREAM = Result(
    "Theorem 4 (later SCCs, line 7)",
    "φ_li < ϑ_l downstream ⇒ r > 0, (14) on the edge i → l and (13)",
    (
        H("0<varpi", lt(0, varpi), "(13)", None, "the desired precision ϖ > 0"),
        H("0<sigma_i", lt(0, sig_i), "(26)", "small_gain", "σ_k > 0"),
        H("0<alpha_i", lt(0, a_i), "(12)", "uniform_alpha", "α̲_i > 0"),
        H("sigma max", le(sig_i, smax), _ALG, None, "max_i σ_i over the finite SCC"),
        H("line 10", lt(phi_li, vartheta_l), _ALG, None,
          "line 10 when l's SCC was processed: φ_li < ϑ_l"),
        H("r<=cap", le(r, _cap), _ALG, None, "line 7: σ_i r ≤ α̲_i (ϑ_l − φ_li)"),
        H("r<=first", le(r * smax, varpi), _ALG, None, "cap r max σ ≤ ϖ (13)"),
        H("min>0", sp.Implies(sp.And(lt(0, varpi / smax), lt(0, _cap)), lt(0, r)), _ALG, None,
          "r is the min of finitely many such bounds, each positive"),
        H("varpi_i", eq(varpi_i, sig_i * r), _ALG, None, "line 9: ϖ_i = σ_i r"),
    ),
    (("0<r", lt(0, r)), ("(14) i->l", le(varpi_i / a_i + phi_li, vartheta_l)),
     ("(13)", le(varpi_i, varpi))),
    (
        combine("0<smax", lt(0, smax), (1, "0<sigma_i"), (1, "sigma max")),
        reciprocal("1/smax", lt(0, 1 / smax), "0<smax"),
        combine("first>0", lt(0, varpi / smax), (1, "1/smax", "0<varpi")),
        reciprocal("1/sigma_i", lt(0, 1 / sig_i), "0<sigma_i"),
        combine("cap>0", lt(0, _cap), (1, "0<alpha_i", "1/sigma_i", "line 10")),
        apply("0<r", lt(0, r), "min>0"),
        reciprocal("1/alpha_i", lt(0, 1 / a_i), "0<alpha_i"),
        combine("(14) i->l", le(varpi_i / a_i + phi_li, vartheta_l),
                (1, "1/alpha_i", "0<sigma_i", "r<=cap"), (1 / a_i, "varpi_i")),
        combine("(13)", le(varpi_i, varpi), (1, "r<=first"), (1, "0<r", "sigma max"),
                (1, "varpi_i")),
    ),
)

RESULTS = (INSIDE, FIRST, UPSTREAM)

"""Theorem 2: (16)–(19) make V_i a local ϖ_i-ASF (10)–(11).

The proof bounds one step of the error, (20)–(21),

    V_i(x⁺, x̂⁺) ≤ κ_i(V_i(x, x̂)) + ρ_wi(|w − ŵ|) + ρ_ui(|u − û|) + γ̂_i(η^x_i),

by the triangle-type bound (18) and the decrease condition (17), and
then uses V_i ≤ ϖ_i, |w − ŵ| ≤ ϑ_i, the grids and (19) in its forward
form γ̂_i(η^x_i) ≤ ϖ_i − κ_i(ϖ_i) − ρ_wi(ϑ_i) − ρ_ui(η^u_i), which is
(19) with γ̂_i applied to both sides. For linear gains each bound is a
product of a gain coefficient and a slack; for K∞ gains it is
monotonicity. The sandwich (10) follows from (16) and the output bound
with α̲_i = ψ̲_i ∘ ℓ_i⁻¹ (linear: ψ̲_i / ℓ_i). A third result shows
that the forward form the checker tests gives (19) as the paper writes
it, η^x_i ≤ γ̂_i⁻¹[...], so nothing is lost by never inverting γ̂_i.
"""

from __future__ import annotations

import sympy as sp

from .derivation import Hypothesis as H
from .derivation import Result, apply, combine, le, lt, reciprocal

__all__ = ["LINEAR", "KINF", "FORWARD", "RESULTS"]

# V = V_i(x, x̂), Vp = V_i(x⁺, x̂⁺), Vm = V_i(x⁺, f(x̂, û, ŵ)),
# dw = |w − ŵ|, du = |u − û|, dx = |x̂⁺ − f(x̂, û, ŵ)|,
# d = |x − x̂|, e = |h(x) − ĥ(x̂)|.
V, Vp, Vm, dw, du, dx, d, e = sp.symbols("V V^+ V_m d_w d_u d_x d e", real=True)
varpi, vartheta, eta_x, eta_u = sp.symbols("varpi_i vartheta_i eta^x_i eta^u_i", real=True)
k, pw, pu, g, psl, psu, ell = sp.symbols(
    "kappa_i rho_wi rho_ui gammahat_i psi_lower_i psi_upper_i ell_i", real=True)

_GD = "gains_dominate_dynamics"
_ASF = "premise of (11)"

LINEAR = Result(
    "Theorem 2 (linear gains)",
    "(16)–(19) ⇒ local ASF (10)–(11), gains κ_i r, ρ_wi r, ρ_ui r, γ̂_i r",
    (
        H("0<=kappa", le(0, k), "(16)–(18)", "gain_kinf", "κ_i ≥ 0"),
        H("0<=rho_w", le(0, pw), "(16)–(18)", "gain_kinf", "ρ_wi ≥ 0"),
        H("0<=rho_u", le(0, pu), "(16)–(18)", "gain_kinf", "ρ_ui ≥ 0"),
        H("0<=gamma", le(0, g), "(16)–(18)", "gain_kinf", "γ̂_i ≥ 0"),
        H("0<psi", lt(0, psl), "(16)–(18)", "gain_kinf", "ψ̲_i > 0"),
        H("0<ell", lt(0, ell), "(16)–(18)", "gain_kinf", "ℓ_i > 0"),
        H("(16)l", le(psl * d, V), "(16)–(18)", _GD, "ψ̲_i |x − x̂| ≤ V_i"),
        H("(16)u", le(V, psu * d), "(16)–(18)", _GD, "V_i ≤ ψ̄_i |x − x̂|"),
        H("ell", le(e, ell * d), "(16)–(18)", _GD, "|h(x) − h(x̂)| ≤ ℓ_i |x − x̂|"),
        H("(17)", le(Vm, k * V + pw * dw + pu * du), "(16)–(18)", _GD,
          "decrease (17) at (x, u, w), (x̂, û, ŵ)"),
        H("(18)", le(Vp, Vm + g * dx), "(16)–(18)", _GD, "triangle-type bound (18)"),
        H("grid x", le(dx, eta_x), "Def. symbolic model", "grid_span",
          "x̂⁺ ∈ f̂(x̂, û, ŵ) iff |x̂⁺ − f(x̂, û, ŵ)| ≤ η^x_i, and such x̂⁺ exist in [X_i]_η"),
        H("grid u", le(du, eta_u), "Def. symbolic model", "grid_span",
          "u = û, or a grid point û within η^u_i of u"),
        H("(19)", le(g * eta_x, varpi - k * varpi - pw * vartheta - pu * eta_u), "(19)",
          "quantization", "forward form of (19)"),
        H("V<=varpi", le(V, varpi), _ASF, None, "V_i(x, x̂) ≤ ϖ_i"),
        H("dw<=vartheta", le(dw, vartheta), _ASF, None, "|w − ŵ| ≤ ϑ_i"),
    ),
    (
        ("(10) lower", le(psl / ell * e, V)),
        ("(10) upper", le(V, psu * d)),
        ("alpha K∞", lt(0, psl / ell)),
        ("(21)", le(Vp, k * V + pw * dw + pu * du + g * dx)),
        ("(11)", le(Vp, varpi)),
    ),
    (
        reciprocal("1/ell", lt(0, 1 / ell), "0<ell"),
        combine("alpha>0", lt(0, psl / ell), (1, "0<psi", "1/ell")),
        combine("(10)", le(psl / ell * e, V), (1, "(16)l"), (1, "0<psi", "1/ell", "ell")),
        combine("(21)", le(Vp, k * V + pw * dw + pu * du + g * dx), (1, "(18)"), (1, "(17)")),
        combine("(11)", le(Vp, varpi), (1, "(21)"), (1, "0<=kappa", "V<=varpi"),
                (1, "0<=rho_w", "dw<=vartheta"), (1, "0<=rho_u", "grid u"),
                (1, "0<=gamma", "grid x"), (1, "(19)")),
    ),
)

_a, _b = sp.symbols("a b", real=True)
kf, pwf, puf, gf = (sp.Function(n) for n in ("kappa_i", "rho_wi", "rho_ui", "gammahat_i"))
psf, psuf, ellf, ellinv = (sp.Function(n) for n in
                           ("psi_lower_i", "psi_upper_i", "ell_i", "ell_i^-1"))


def _monotone(label, f, name):
    return H(label, sp.Implies(sp.And(le(0, _a), le(_a, _b)), le(f(_a), f(_b))),
             "(16)–(18)", "gain_kinf", f"{name} ∈ K∞ is increasing on R≥0", (_a, _b))


KINF = Result(
    "Theorem 2 (K∞ gains)",
    "(16)–(19) ⇒ local ASF (10)–(11) for K∞ gains, α̲_i = ψ̲_i ∘ ℓ_i⁻¹, by monotonicity",
    (
        _monotone("kappa mono", kf, "κ_i"),
        _monotone("rho_w mono", pwf, "ρ_wi"),
        _monotone("rho_u mono", puf, "ρ_ui"),
        _monotone("gamma mono", gf, "γ̂_i"),
        _monotone("psi mono", psf, "ψ̲_i"),
        _monotone("ell^-1 mono", ellinv, "ℓ_i⁻¹"),
        H("ell^-1 >= 0", sp.Implies(le(0, _a), le(0, ellinv(_a))), "(16)–(18)", "gain_kinf",
          "ℓ_i⁻¹ ∈ K∞ maps R≥0 into R≥0", (_a,)),
        H("ell^-1 ell", sp.Implies(le(0, _a), le(ellinv(ellf(_a)), _a)), "(12)", None,
          "ℓ_i⁻¹ is the inverse of ℓ_i ∈ K∞", (_a,)),
        H("(16)l", le(psf(d), V), "(16)–(18)", _GD, "ψ̲_i(|x − x̂|) ≤ V_i"),
        H("(16)u", le(V, psuf(d)), "(16)–(18)", _GD, "V_i ≤ ψ̄_i(|x − x̂|)"),
        H("ell", le(e, ellf(d)), "(16)–(18)", _GD, "|h(x) − h(x̂)| ≤ ℓ_i(|x − x̂|)"),
        H("(17)", le(Vm, kf(V) + pwf(dw) + puf(du)), "(16)–(18)", _GD, "decrease (17)"),
        H("(18)", le(Vp, Vm + gf(dx)), "(16)–(18)", _GD, "triangle-type bound (18)"),
        H("grid x", le(dx, eta_x), "Def. symbolic model", "grid_span", "x̂⁺ within η^x_i"),
        H("grid u", le(du, eta_u), "Def. symbolic model", "grid_span", "û within η^u_i"),
        H("(19)", le(gf(eta_x), varpi - kf(varpi) - pwf(vartheta) - puf(eta_u)), "(19)",
          "quantization", "forward form of (19)"),
        H("V<=varpi", le(V, varpi), _ASF, None, "V_i(x, x̂) ≤ ϖ_i"),
        H("dw<=vartheta", le(dw, vartheta), _ASF, None, "|w − ŵ| ≤ ϑ_i"),
        H("0<=V", le(0, V), "(16)–(18)", None, "V_i maps into R≥0"),
        H("0<=dw", le(0, dw), "(5)", None, "a norm is nonnegative"),
        H("0<=du", le(0, du), "(5)", None, "a norm is nonnegative"),
        H("0<=dx", le(0, dx), "(5)", None, "a norm is nonnegative"),
        H("0<=d", le(0, d), "(5)", None, "a norm is nonnegative"),
        H("0<=e", le(0, e), "(5)", None, "a norm is nonnegative"),
    ),
    (
        ("(10) lower", le(psf(ellinv(e)), V)),
        ("(10) upper", le(V, psuf(d))),
        ("(21)", le(Vp, kf(V) + pwf(dw) + puf(du) + gf(dx))),
        ("(11)", le(Vp, varpi)),
    ),
    (
        # (10) with α̲_i = ψ̲_i ∘ ℓ_i⁻¹: |h − ĥ| ≤ ℓ_i(d) gives ℓ_i⁻¹(|h − ĥ|) ≤ d.
        apply("l1", le(ellinv(e), ellinv(ellf(d))), "ell^-1 mono", {_a: e, _b: ellf(d)}),
        apply("l2", le(ellinv(ellf(d)), d), "ell^-1 ell", {_a: d}),
        combine("l", le(ellinv(e), d), (1, "l1"), (1, "l2")),
        apply("l0", le(0, ellinv(e)), "ell^-1 >= 0", {_a: e}),
        apply("ps", le(psf(ellinv(e)), psf(d)), "psi mono", {_a: ellinv(e), _b: d}),
        combine("(10) lower", le(psf(ellinv(e)), V), (1, "ps"), (1, "(16)l")),
        combine("(10) upper", le(V, psuf(d)), (1, "(16)u")),
        combine("(21)", le(Vp, kf(V) + pwf(dw) + puf(du) + gf(dx)), (1, "(18)"), (1, "(17)")),
        apply("kV", le(kf(V), kf(varpi)), "kappa mono", {_a: V, _b: varpi}),
        apply("pw", le(pwf(dw), pwf(vartheta)), "rho_w mono", {_a: dw, _b: vartheta}),
        apply("pu", le(puf(du), puf(eta_u)), "rho_u mono", {_a: du, _b: eta_u}),
        apply("gx", le(gf(dx), gf(eta_x)), "gamma mono", {_a: dx, _b: eta_x}),
        combine("(11)", le(Vp, varpi), (1, "(21)"), (1, "kV"), (1, "pw"), (1, "pu"),
                (1, "gx"), (1, "(19)")),
    ),
)

_S = varpi - k * varpi - pw * vartheta - pu * eta_u
_Sf = varpi - kf(varpi) - pwf(vartheta) - puf(eta_u)
gi = sp.Function("gammahat_i^-1")

FORWARD = Result(
    "Theorem 2 (forward form of (19))",
    "γ̂_i(η^x_i) ≤ (id − κ_i)(ϖ_i) − ρ_wi(ϑ_i) − ρ_ui(η^u_i) ⇒ (19) as the paper writes it",
    (
        H("0<gamma", lt(0, g), "(16)–(18)", "gain_kinf", "γ̂_i = γ̂ r with γ̂ > 0"),
        H("(19)", le(g * eta_x, _S), "(19)", "quantization", "forward form of (19)"),
        H("inv mono", sp.Implies(sp.And(le(0, _a), le(_a, _b)), le(gi(_a), gi(_b))),
          "(16)–(18)", "gain_kinf", "γ̂_i⁻¹ ∈ K∞ is increasing", (_a, _b)),
        H("inverse", sp.Implies(le(0, _a), sp.Eq(gi(gf(_a)), _a)), "(16)–(18)", "gain_kinf",
          "γ̂_i⁻¹ ∘ γ̂_i = id on R≥0", (_a,)),
        H("0<eta_x", lt(0, eta_x), "Def. symbolic model", "grid_span", "η^x_i > 0"),
        H("0<=gamma(eta)", le(0, gf(eta_x)), "(16)–(18)", None, "γ̂_i maps into R≥0"),
        H("(19)f", le(gf(eta_x), _Sf), "(19)", "quantization", "forward form of (19), K∞"),
    ),
    (("(19) linear", le(eta_x, _S / g)), ("(19) K∞", le(eta_x, gi(_Sf)))),
    (
        reciprocal("1/gamma", lt(0, 1 / g), "0<gamma"),
        combine("(19) linear", le(eta_x, _S / g), (1, "1/gamma", "(19)")),
        apply("mono", le(gi(gf(eta_x)), gi(_Sf)), "inv mono", {_a: gf(eta_x), _b: _Sf}),
        apply("id", sp.Eq(gi(gf(eta_x)), eta_x), "inverse", {_a: eta_x}),
        combine("(19) K∞", le(eta_x, gi(_Sf)), (1, "mono"), (-1, "id")),
    ),
)

RESULTS = (LINEAR, KINF, FORWARD)

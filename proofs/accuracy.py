"""Remark (accuracy): an ϖ-ASF bounds the output mismatch by ε.

Related states satisfy Ṽ(x, x̂) ≤ ϖ (the relation R of the Remark), and
(8) gives α̲(‖h(x) − ĥ(x̂)‖) ≤ Ṽ(x, x̂). So ‖h(x) − ĥ(x̂)‖ ≤ α̲⁻¹(ϖ) ≤ ε
for any claimed ε ≥ α̲⁻¹(ϖ). For linear α̲ = α r this is ε ≥ ϖ / α;
for a K∞ α̲ it is monotonicity of α̲⁻¹.
"""

from __future__ import annotations

import sympy as sp

from .derivation import Hypothesis as H
from .derivation import Result, apply, combine, le, lt, reciprocal

__all__ = ["LINEAR", "KINF", "RESULTS"]

a, varpi, eps, E, Vt = sp.symbols("alpha varpi epsilon E Vt", real=True)
_r, _s = sp.symbols("r s", real=True)
al, al_inv = sp.Function("alpha"), sp.Function("alpha^-1")

LINEAR = Result(
    "Remark accuracy (linear gains)",
    "(8), Ṽ ≤ ϖ and ε ≥ ϖ/α ⇒ ‖h(x) − ĥ(x̂)‖ ≤ ε",
    (
        H("0<alpha", lt(0, a), "(12)", "uniform_alpha", "α̲ = α r, α > 0"),
        H("(8)", le(a * E, Vt), "(8)", None, "ASF (i), Theorem 3"),
        H("R", le(Vt, varpi), "(9)", None, "(x, x̂) ∈ R: Ṽ(x, x̂) ≤ ϖ"),
        H("epsilon", le(varpi / a, eps), "(8)", "accuracy", "ε ≥ α̲⁻¹(ϖ)"),
    ),
    (("mismatch", le(E, eps)),),
    (
        reciprocal("1/alpha", lt(0, 1 / a), "0<alpha"),
        combine("mismatch", le(E, eps), (1, "1/alpha", "(8)"), (1, "1/alpha", "R"), (1, "epsilon")),
    ),
)

KINF = Result(
    "Remark accuracy (K∞ gains)",
    "(8), Ṽ ≤ ϖ and ε ≥ α̲⁻¹(ϖ) ⇒ ‖h(x) − ĥ(x̂)‖ ≤ ε, α̲ ∈ K∞",
    (
        H("inv mono", sp.Implies(sp.And(le(0, _r), le(_r, _s)), le(al_inv(_r), al_inv(_s))),
          "(12)", "uniform_alpha", "α̲⁻¹ ∈ K∞ is increasing", (_r, _s)),
        H("inverse", sp.Implies(le(0, _r), sp.Eq(al_inv(al(_r)), _r)), "(12)", "uniform_alpha",
          "α̲⁻¹ ∘ α̲ = id on R≥0", (_r,)),
        H("0<=E", le(0, E), "(5)", None, "a norm is nonnegative"),
        H("0<=alpha(E)", le(0, al(E)), "(12)", None, "α̲ maps into R≥0"),
        H("(8)", le(al(E), Vt), "(8)", None, "ASF (i), Theorem 3"),
        H("R", le(Vt, varpi), "(9)", None, "(x, x̂) ∈ R: Ṽ(x, x̂) ≤ ϖ"),
        H("epsilon", le(al_inv(varpi), eps), "(8)", "accuracy", "ε ≥ α̲⁻¹(ϖ)"),
    ),
    (("mismatch", le(E, eps)),),
    (
        combine("alpha(E)<=varpi", le(al(E), varpi), (1, "(8)"), (1, "R")),
        apply("mono", le(al_inv(al(E)), al_inv(varpi)), "inv mono", {_r: al(E), _s: varpi}),
        apply("id", sp.Eq(al_inv(al(E)), E), "inverse", {_r: E}),
        combine("mismatch", le(E, eps), (1, "mono"), (-1, "id"), (1, "epsilon")),
    ),
)

RESULTS = (LINEAR, KINF)

"""Proposition: local safety controllers compose (30)–(32).

The argument is propositional at an arbitrary cell i with in-neighbours
j_1, ..., j_m. Atoms, for a state x ∈ dom(C), u ∈ C(x), x' ∈ f(x, u):
``D_c`` x_c ∈ dom(C_c), ``S_c`` x_c ∈ S_c, ``U_i`` u_i ∈ C_i(x_i),
``W_i`` w_i ∈ W_i = Π_j h_ji(S_j) (the assume-guarantee restriction),
``P_i`` x'_i ∈ f_i(x_i, u_i, w_i), ``Dn_i`` x'_i ∈ dom(C_i) and ``Sn_i``
x'_i ∈ S_i. sympy's SAT solver shows the hypotheses with the negated
conclusion unsatisfiable, for m = 0..4 in-neighbours. The cell is
arbitrary, so the conclusion holds at every cell, which by (31)–(32)
is x ∈ S, x' ∈ S and x' ∈ dom(C) for the network.
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp
from sympy.logic.inference import satisfiable

from .derivation import Hypothesis as H
from .derivation import Verdict

__all__ = ["Propositional", "CONTROLLER", "RESULTS", "MAX_NEIGHBOURS"]

MAX_NEIGHBOURS = 4
# The local hypotheses (i) and (ii) are what `certify check-controller`
# discharges, one offence kind each (certify.check.controller.KINDS).
_CHECKER = "check-controller"


@dataclass(frozen=True)
class Propositional:
    """A result whose derivation is propositional entailment."""

    name: str
    title: str
    hypotheses: tuple
    conclusions: tuple

    def hypothesis(self, label):
        """Return the hypothesis with a label."""
        return next(h for h in self.hypotheses if h.label == label)

    def check(self, replace=None, drop=()):
        """Return whether hypotheses entail every conclusion, by SAT."""
        replace = dict(replace or {})
        premises = [replace.get(h.label, h.statement) for h in self.hypotheses
                    if h.label not in set(drop)]
        for label, goal in self.conclusions:
            model = satisfiable(sp.And(*premises, sp.Not(goal)))
            if model:
                shown = ", ".join(f"{k}={v}" for k, v in sorted(model.items(), key=str))
                return Verdict(self.name, False, f"{label} fails in the model {shown}")
        return Verdict(self.name, True, f"{len(self.conclusions)} conclusions entailed")


def _controller(m):
    D = {c: sp.Symbol(f"D_{c}") for c in ["i"] + [f"j{n}" for n in range(m)]}
    S = {c: sp.Symbol(f"S_{c}") for c in D}
    U, W, P, Dn, Sn = sp.symbols("U_i W_i P_i Dn_i Sn_i")
    DC, UC, X1 = (sp.Symbol(n) for n in ("x_in_domC", "u_in_Cx", "xn_in_fxu"))
    hyps = (
        H("(i) local", sp.And(*(sp.Implies(D[c], S[c]) for c in D)), "Def. safety controller",
          "safe_set", "dom(C_c) ⊆ S_c for every cell", checker=_CHECKER),
        H("(i) local x'", sp.Implies(Dn, Sn), "Def. safety controller", "safe_set",
          "dom(C_i) ⊆ S_i at the successor", checker=_CHECKER),
        H("(ii) local", sp.Implies(sp.And(D["i"], U, W, P), Dn), "Def. safety controller",
          "image", "f_i(x_i, u_i, w_i) ⊆ dom(C_i) for all w_i ∈ W_i", checker=_CHECKER),
        H("W_i", sp.Implies(sp.And(*(S[c] for c in D if c != "i")), W), "(6)", None,
          "w_ij = h_ji(x_j) ∈ h_ji(S_j) when x_j ∈ S_j (assume-guarantee)"),
        H("(30)", sp.Implies(X1, P), "(30)", None,
          "x' ∈ f(x, u) gives x'_i ∈ f_i(x_i, u_i, w_i), w_ij = h_ji(x_j)"),
        H("(32) dom", sp.Implies(DC, sp.And(*D.values())), "(32)", None,
          "C(x) ≠ ∅ needs C_c(x_c) ≠ ∅ for every cell"),
        H("(32) u", sp.Implies(UC, U), "(32)", None, "u ∈ C(x) gives u_i ∈ C_i(x_i)"),
    )
    concl = (
        ("(i) x ∈ S", sp.Implies(DC, S["i"])),
        ("(31) x' ∈ S", sp.Implies(sp.And(DC, UC, X1), Sn)),
        ("(ii) x' ∈ dom(C)", sp.Implies(sp.And(DC, UC, X1), Dn)),
    )
    return Propositional(f"Proposition controllers (m = {m})",
                         f"local safety controllers compose (30)–(32), {m} in-neighbours",
                         hyps, concl)


CONTROLLER = tuple(_controller(m) for m in range(MAX_NEIGHBOURS + 1))
RESULTS = CONTROLLER

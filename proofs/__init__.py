"""The paper's results as machine-checked obligations.

One module per result: `theorem2` (local abstraction), `theorem3`
(composition), `theorem4` (small gain and Algorithm 1), `controller`
(composed safety controllers), `accuracy` (ε = α̲⁻¹(ϖ)) and `quotient`
(the finite quotient checks the infinite network). Each states its
hypotheses and conclusions as sympy relations with the paper's equation
numbers; `derivation` checks the derivations. A hypothesis with a
``kind`` is an obligation a checker discharges: `obligation_pairs` is
the set the drift test compares with ``certify.check.obligations.KINDS``
(``certify check``) or ``certify.check.controller.KINDS``
(``certify check-controller``).
"""

from __future__ import annotations

from . import accuracy, controller, derivation, quotient, theorem2, theorem3, theorem4
from .derivation import Hypothesis, Result, Verdict

__all__ = ["MODULES", "RESULTS", "Hypothesis", "Result", "Verdict", "run",
           "obligation_pairs", "derivation", "theorem2", "theorem3", "theorem4",
           "controller", "accuracy", "quotient"]

MODULES = (theorem2, theorem3, theorem4, controller, accuracy, quotient)
RESULTS = tuple(r for m in MODULES for r in m.RESULTS)


def obligation_pairs(results=RESULTS, checker="check"):
    """Return the (kind, equation) pairs one checker discharges."""
    return {(h.kind, h.equation) for r in results for h in r.hypotheses
            if h.kind and h.checker == checker}


def run(results=RESULTS):
    """Check every derivation and return the verdicts."""
    return [r.check() for r in results]

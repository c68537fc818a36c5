"""A small checker for derivations over sympy relations.

A result states hypotheses and conclusions as sympy relations and
carries a derivation: a list of steps, each deriving one relation from
hypotheses and earlier steps by one of three rules.

``combine``
    A Positivstellensatz-style linear combination: the claim's slack
    (``rhs - lhs``) minus a sum of terms ``c * s1 * s2 * ...`` over the
    slacks of known facts (``c`` a positive rational) must cancel to
    zero (or to a nonnegative rational). An equation may appear alone in
    a term with any coefficient that divides only by facts ``0 < s``. A
    strict claim needs one term whose facts are all strict, or a
    positive remainder.
``apply``
    Instantiate a universally quantified hypothesis (a relation, or an
    ``Implies(antecedent, consequent)``) at given values; every conjunct
    of the antecedent must be a known fact. This is how monotonicity of a
    K∞ gain, a conditional step such as (11), and the least-upper-bound
    property of a supremum are used.
``reciprocal``
    From ``0 < s`` derive ``0 < 1/s``.
``subst``
    From a fact and equations ``a = b`` (``a`` a symbol), derive the fact
    with every ``a`` replaced by ``b``.

Symbols carry no sign assumptions, so every sign a step needs comes
from a stated hypothesis: weakening one makes the derivation fail.
A symbol that names an arbitrary index (an arbitrary cell ``i`` or
in-neighbour ``j``) stands for all of them, because no hypothesis
singles it out.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import sympy as sp

__all__ = ["Hypothesis", "Step", "Verdict", "Result", "combine", "apply",
           "reciprocal", "subst", "le", "lt", "eq"]


def le(a, b):
    """Return the unevaluated relation ``a <= b``."""
    return sp.Le(a, b, evaluate=False)


def lt(a, b):
    """Return the unevaluated relation ``a < b``."""
    return sp.Lt(a, b, evaluate=False)


def eq(a, b):
    """Return the unevaluated equation ``a = b``."""
    return sp.Eq(a, b, evaluate=False)


@dataclass(frozen=True)
class Hypothesis:
    """One hypothesis of a result, tied to a paper equation.

    Parameters
    ----------
    label : str
        Unique within its result; steps cite it.
    statement : sympy relation or Implies
        Universally quantified over `bound`.
    equation : str
        The paper's equation (``"(19)"``), as in docs/certificate.md.
    kind : str or None
        The obligation kind a checker discharges for it, or None for a
        definition or a premise no checker obligation covers.
    text : str
        The hypothesis in words.
    bound : tuple of Symbol
        The universally quantified symbols.
    checker : str
        The command that discharges `kind`: ``"check"`` (certificates)
        or ``"check-controller"`` (local controllers).
    """

    label: str
    statement: object
    equation: str
    kind: str | None = None
    text: str = ""
    bound: tuple = ()
    checker: str = "check"


@dataclass(frozen=True)
class Step:
    """One derivation step: a claim, the rule and what it uses."""

    label: str
    rule: str
    claim: object
    uses: tuple


def combine(label, claim, *terms):
    """Return a `combine` step; a term is ``(coef, label, ...)``."""
    return Step(label, "combine", claim, tuple(terms))


def apply(label, claim, hypothesis, subs=()):
    """Return an `apply` step instantiating `hypothesis` at `subs`."""
    return Step(label, "apply", claim, (hypothesis, tuple(dict(subs).items())))


def reciprocal(label, claim, fact):
    """Return a `reciprocal` step from ``0 < s`` to ``0 < 1/s``."""
    return Step(label, "reciprocal", claim, (fact,))


def subst(label, claim, fact, *equations):
    """Return a `subst` step rewriting `fact` by `equations`."""
    return Step(label, "subst", claim, (fact,) + equations)


@dataclass(frozen=True)
class Verdict:
    """Whether a result's derivation holds, and why not."""

    name: str
    holds: bool
    detail: str


class _Failure(Exception):
    pass


def _norm(rel):
    """Return (kind, slack) with kind in {"le", "lt", "eq"}."""
    if isinstance(rel, sp.Equality):
        return "eq", rel.rhs - rel.lhs
    if isinstance(rel, (sp.StrictLessThan, sp.StrictGreaterThan)):
        return "lt", rel.gts - rel.lts
    if isinstance(rel, (sp.LessThan, sp.GreaterThan)):
        return "le", rel.gts - rel.lts
    raise _Failure(f"not a relation: {rel}")


def _zero(expr):
    return sp.cancel(sp.together(sp.expand(expr))) == 0


def _satisfies(fact, needed):
    """Return True if `fact` gives `needed` (a strict fact gives <=)."""
    fk, fs = _norm(fact)
    nk, ns = _norm(needed)
    if nk == "eq":
        return fk == "eq" and (_zero(fs - ns) or _zero(fs + ns))
    if fk == "eq":
        return False
    return (fk == "lt" or nk == "le") and _zero(fs - ns)


def _conjuncts(expr):
    return list(expr.args) if isinstance(expr, sp.And) else [expr]


@dataclass(frozen=True)
class Result:
    """A result of the paper: hypotheses, conclusions, derivation.

    Parameters
    ----------
    name : str
        Short name printed by ``python -m proofs``.
    title : str
        What it says, with equation numbers.
    hypotheses : tuple of Hypothesis
    conclusions : tuple of (str, relation)
        Labelled conclusions the derivation must reach.
    steps : tuple of Step
    """

    name: str
    title: str
    hypotheses: tuple
    conclusions: tuple
    steps: tuple = field(repr=False)

    def hypothesis(self, label):
        """Return the hypothesis with a label."""
        for h in self.hypotheses:
            if h.label == label:
                return h
        raise KeyError(label)

    def check(self, replace=None, drop=()):
        """Run the derivation and return its verdict.

        Parameters
        ----------
        replace : dict of str to relation, optional
            Hypothesis label -> a different statement, to show that a
            broken hypothesis breaks the derivation.
        drop : iterable of str
            Hypothesis labels to remove.

        Returns
        -------
        Verdict
        """
        replace = dict(replace or {})
        hyps = {h.label: h for h in self.hypotheses if h.label not in set(drop)}
        for label, statement in replace.items():
            hyps[label] = Hypothesis(label, statement, hyps[label].equation,
                                     hyps[label].kind, bound=hyps[label].bound)
        facts = {k: h.statement for k, h in hyps.items()
                 if not h.bound and not isinstance(h.statement, sp.Implies)}
        try:
            for step in self.steps:
                if step.label in facts:
                    raise _Failure(f"label {step.label} used twice")
                facts[step.label] = self._step(step, facts, hyps)
            for label, goal in self.conclusions:
                if not any(_satisfies(f, goal) for f in facts.values()):
                    raise _Failure(f"conclusion {label} not derived: {goal}")
        except _Failure as err:
            return Verdict(self.name, False, str(err))
        return Verdict(self.name, True, f"{len(self.steps)} steps checked")

    @staticmethod
    def _defined(step, coef, facts):
        """Refuse c·(b − a) for a = b unless every factor c divides by is > 0.

        Otherwise S/(b − a) · (b − a) would "derive" any S from a = b.
        """
        _, den = sp.fraction(sp.together(coef))
        for factor, _ in sp.factor_list(den)[1]:
            if not any(_norm(f)[0] == "lt" and f.lts == 0 and _zero(_norm(f)[1] - factor)
                       for f in facts.values()):
                raise _Failure(f"step {step.label}: coefficient {coef} divides by {factor}, "
                               "which no fact shows positive")

    def _step(self, step, facts, hyps):
        claim = step.claim
        kind, slack = _norm(claim)
        if step.rule == "combine":
            total, strict = sp.Integer(0), False
            for term in step.uses:
                coef, labels = sp.sympify(term[0]), term[1:]
                missing = [l for l in labels if l not in facts]
                if missing:
                    raise _Failure(f"step {step.label}: unknown fact {missing[0]}")
                kinds = [_norm(facts[l])[0] for l in labels]
                if "eq" in kinds:
                    if len(labels) != 1:
                        raise _Failure(f"step {step.label}: an equation must stand alone")
                    self._defined(step, coef, facts)
                elif kind == "eq":
                    raise _Failure(f"step {step.label}: an equation from an inequality")
                elif not (coef.is_Rational and coef > 0):
                    raise _Failure(f"step {step.label}: coefficient {coef} is not a positive rational")
                else:
                    strict = strict or all(k == "lt" for k in kinds)
                prod = coef
                for l in labels:
                    prod *= _norm(facts[l])[1]
                total += prod
            rest = sp.cancel(sp.together(sp.expand(slack - total)))
            if rest != 0 and not (kind != "eq" and rest.is_Rational and rest > 0):
                raise _Failure(f"step {step.label}: {claim} does not follow; remainder {rest}")
            if kind == "lt" and not (strict or (rest.is_Rational and rest > 0)):
                raise _Failure(f"step {step.label}: strict claim from non-strict facts")
            return claim
        if step.rule == "apply":
            label, subs = step.uses
            if label not in hyps:
                raise _Failure(f"step {step.label}: unknown hypothesis {label}")
            hyp = hyps[label]
            subs = dict(subs)
            if set(subs) != set(hyp.bound):
                raise _Failure(f"step {step.label}: instantiate exactly {hyp.bound}")
            stmt = hyp.statement.xreplace(subs)
            if isinstance(stmt, sp.Implies):
                antecedent, consequent = stmt.args
                for need in _conjuncts(antecedent):
                    if need is sp.true:
                        continue
                    if not any(_satisfies(f, need) for f in facts.values()):
                        raise _Failure(f"step {step.label}: premise {need} of {label} not known")
            else:
                consequent = stmt
            if not any(_satisfies(c, claim) for c in _conjuncts(consequent)
                       if isinstance(c, sp.core.relational.Relational)):
                raise _Failure(f"step {step.label}: {label} does not give {claim}")
            return claim
        if step.rule == "reciprocal":
            (label,) = step.uses
            fk, fs = _norm(facts.get(label, sp.Eq(0, 1, evaluate=False)))
            if fk != "lt" or kind != "lt" or not _zero(slack - 1 / fs):
                raise _Failure(f"step {step.label}: {claim} is not the reciprocal of {label}")
            return claim
        if step.rule == "subst":
            fact, *eqs = step.uses
            if fact not in facts or any(l not in facts for l in eqs):
                raise _Failure(f"step {step.label}: unknown fact in {step.uses}")
            mapping = {}
            for l in eqs:
                rel = facts[l]
                if not isinstance(rel, sp.Equality) or not rel.lhs.is_Symbol:
                    raise _Failure(f"step {step.label}: {l} is not an equation symbol = value")
                mapping[rel.lhs] = rel.rhs
            if not _satisfies(facts[fact].xreplace(mapping), claim):
                raise _Failure(f"step {step.label}: rewriting {fact} does not give {claim}")
            return claim
        raise _Failure(f"step {step.label}: unknown rule {step.rule}")

"""The V of a class, its proof hints, and the proof of (16)–(18).

``lyapunov`` is ``"inf_norm"`` or a table: ``{kind = "inf_norm"}``,
``{kind = "weighted_inf_norm", weights = {x = "3/2", ...}}``, ``{kind =
"quadratic", P = [[...], ...]}`` or, in a spec only, ``{kind = "auto"}``;
an expression V is refused (it could never be proven).
``proof = {splits = {x = [...]}}`` lists the breakpoints of the cover
of X × U × W for the ∞-norm kinds.

For V = max_k c_k |x_k − x′_k| and M the sup of |∂f_k/∂z_j| over every
sub-box of the cover (Lebourg's mean value theorem along each segment,
piece by piece), (17) holds with κ = max_k c_k Σ_j M_kj / c_j,
ρ_w = max_k c_k Σ_j M^w_kj, ρ_u = max_k c_k Σ_j M^u_kj; (16) with
ψ̲ ≤ min c, ψ̄ ≥ max c; (18) with γ̂ ≥ max c (V is a norm); and
|h(x) − h(x′)| ≤ ℓ |x − x′| with ℓ ≥ max_o Σ_j |∂h_o/∂x_j|.
"""

from __future__ import annotations

from fractions import Fraction
from functools import partial

from . import interval
from .errors import SpecError
from .rational import read_decimal
from .reading import exact_keys, known, listing, table

__all__ = ["read_lyapunov", "read_proof", "prove", "KIND_NAMES"]

KIND_NAMES = ("inf_norm", "weighted_inf_norm", "quadratic", "auto")


def read_lyapunov(raw, key, cls, states):
    """Read a class's V: (parsed, as written).

    The parsed form is ``"inf_norm"`` for that kind, else ``{"kind": k}``
    plus ``weights`` (a tuple in state order) or ``P`` (a tuple of
    tuples); the written form keeps the weights by state name, for the
    certificate. Any other text is refused: no expression V is proven.
    """
    if raw == "inf_norm":
        return raw, raw
    if isinstance(raw, str):
        raise SpecError("V is an expression, which certify cannot prove: name a kind of V",
                        key=key, cls=cls, value=raw, equation="(16)–(18)", fix='write "inf_norm" '
                        '(also for max(abs(x - x\'), ...)), {kind = "weighted_inf_norm", weights = '
                        '{x = "2", ...}}, {kind = "quadratic", P = [[...], ...]}, or omit it')
    # known before any lookup by kind: a list is no dict key
    kind = known(table(raw, key, cls=cls).get("kind"), KIND_NAMES, f"{key}.kind", "lyapunov kind",
                 cls=cls)
    extra = {"weighted_inf_norm": ("weights",), "quadratic": ("P",)}.get(kind, ())
    exact_keys(raw, key, ("kind",) + extra, cls=cls)
    if kind == "weighted_inf_norm":
        w = exact_keys(raw["weights"], f"{key}.weights", states, cls=cls,
                       what=f"weights must give exactly {list(states)}")
        w = {x: read_decimal(w[x], f"{key}.weights.{x}") for x in states}
        if min(w.values()) <= 0:
            raise SpecError("weights must be positive", key=f"{key}.weights", cls=cls,
                            value=sorted(str(v) for v in w.values()), equation="(16)")
        return {"kind": kind, "weights": tuple(w.values())}, {"kind": kind, "weights": w}
    if kind == "quadratic":
        rows = listing(raw["P"], f"{key}.P", len(states), "rows", cls=cls)
        P = tuple(tuple(read_decimal(v, f"{key}.P") for v in
                        listing(r, f"{key}.P", len(states), "entries", cls=cls)) for r in rows)
        if len(P) != len(states) or any(len(r) != len(states) for r in P) or \
                any(P[i][j] != P[j][i] for i in range(len(P)) for j in range(i)):
            raise SpecError("P must be a symmetric matrix, one row and column per state",
                            key=f"{key}.P", cls=cls, equation="(16)")
        return {"kind": kind, "P": P}, {"kind": kind, "P": P}
    return "inf_norm" if kind == "inf_norm" else {"kind": kind}, {"kind": kind}


def read_proof(raw, key, cls, names, lyapunov):
    """Read ``proof = {splits = {name: [breakpoints]}}`` for V `lyapunov` (as parsed).

    Splits are for the ∞-norm kinds (``"inf_norm"``, or a table with
    weights): the quadratic kind's proof needs no cover.
    """
    if lyapunov != "inf_norm" and "weights" not in lyapunov:
        raise SpecError("proof splits are for the inf-norm kinds of V", key=key, cls=cls,
                        fix="remove proof, or use an inf-norm lyapunov kind")
    raw = exact_keys(raw, key, ("splits",), cls=cls)
    splits = exact_keys(raw["splits"], f"{key}.splits", (), names, cls=cls, noun="variable",
                        fix=f"split only {list(names)}")
    return {"splits": {n: tuple(read_decimal(v, f"{key}.splits.{n}") for v in
                                listing(p, f"{key}.splits.{n}", interval.LIMITS["sub_boxes"] + 1,
                                        "breakpoints", cls=cls))
                       for n, p in splits.items()}}


def _needs(cls, b, c=None, d=1):
    """Return the slope each gain needs for weights c (None: all 1) and bounds b / d.

    V = max_k c_k |x_k - x'_k|: κ needs max_k c_k Σ_x b_kx / c_x, ρ_w and ρ_u
    max_k c_k Σ b_kv over their variables, ℓ max_o Σ b_ov; with c None the
    sums alone, so that integer bounds (a parametric row's) stay integers.
    """
    w = dict(zip(cls.states, c)) if c else None

    def most(rows, names, kappa=False):
        def total(k):
            if w is None:
                return sum(b[k].get(n, 0) for n in names)
            return w.get(k, 1) * sum(b[k].get(n, 0) / (w[n] if kappa else 1) for n in names)
        return Fraction(max(map(total, rows), default=0), d)
    ones = c or (Fraction(1),)
    return {"psi_lower": min(ones), "psi_upper": max(ones), "gamma_hat": max(ones),
            "kappa": most(cls.states, cls.states, True), "rho_w": most(cls.states, cls.internal),
            "rho_u": most(cls.states, cls.inputs),
            "ell": most(cls.outputs, cls.states + cls.inputs + cls.internal)}


def prove(cls, coef, W, needs=None, name=None):
    """Prove (16)–(18) for a class's V and gains, or say why not.

    Parameters
    ----------
    cls : SubsystemClass
    coef : certify.check.gains.Coefficients
    W : tuple of (Fraction, Fraction)
        The class's internal-input box (`interval.internal_box`).
    needs : dict, optional
        For V the ∞-norm, the slope each gain needs, from bounds on
        |∂f/∂z| and |∂h/∂x| already proven by the caller (a parametric
        class's coefficients); else `interval.lipschitz` proves the bounds
        on the cover.
    name : str, optional
        The obligation's subject, if not ``cls.name`` (a table node's label).

    Returns
    -------
    list of Obligation
        For the ∞-norm kinds one ``gains_dominate_dynamics`` obligation
        whose values give each gain and the slope it needs; for
        ``quadratic``, those of `certify.check.quadratic.prove`.
    """
    from .obligations import _ob   # here: obligations imports us
    ob = partial(_ob, "gains_dominate_dynamics", name or cls.name)
    lyap = cls.lyapunov if isinstance(cls.lyapunov, dict) else {"kind": "inf_norm"}
    if lyap["kind"] == "quadratic":
        from . import quadratic   # here: quadratic imports obligations, which imports us
        return quadratic.prove(cls, lyap["P"], coef, W)
    if W is None:
        return [ob(False, "W is unknown: an in-neighbour's output map is undefined on its "
                   "state set")]
    if lyap["kind"] == "auto":
        return [ob(False, "lyapunov kind auto is for specs; a certificate names the kind")]
    try:
        needs = needs or _needs(cls, interval.lipschitz(cls, W, (cls.proof or {}).get("splits")),
                                lyap.get("weights"))
    except SpecError as err:
        return [ob(False, err.message)]
    have = {g: getattr(coef, g) for g in needs}
    bad = [g for g, v in needs.items() if (have[g] > v if g == "psi_lower" else have[g] < v)]
    return [ob(not bad, **have, **{f"{g} needs": v for g, v in needs.items()})]

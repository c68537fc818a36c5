"""Exact check of an optimal class-uniform design (LP duality).

With linear gains, (13), (14) and (19) are linear in the class-uniform
parameters, so the best design is a linear program over the quotient:
one ϖ_i, ϑ_i (and η^x_i) per quotient node, one φ_ij per quotient edge,
every variable ≥ 0. `build_lp` writes that program down, in `Fraction`,
from the network alone; the search (``certify.optimal``) solves it and
the certificate carries rational multipliers y ≥ 0, one per row.

Weak duality is the whole proof. For ``min c·x`` over ``A x ≤ b, x ≥ 0``
and any y ≥ 0 with ``c + Aᵀy ≥ 0`` (the reduced costs), every feasible
x has ``c·x ≥ −yᵀA x ≥ −yᵀb``. So −yᵀb bounds every class-uniform
design from below, and a design whose value equals the bound is optimal
among class-uniform parameters. `check_optimality` rebuilds A, b and c,
reads y, and recomputes the bound and the design's value; it trusts no
number the certificate derives.

For the conic objective (``cells``) the bound is Lagrangian: with the
same y, ``f(η) + yᵀ(A x − b)`` is minimized term by term, and each
``a·η^(−d) + r·η`` is at least ``(d+1)·q`` for any rational q with
``q^(d+1) ≤ a·(r/d)^d``. That bound is not equal to the value; the check
verifies it is a true lower bound and reports the gap.
"""

from __future__ import annotations

from dataclasses import dataclass
from fractions import Fraction
from math import prod

from . import gains
from .errors import FormatError
from .obligations import Obligation, read_nodes, state_span
from .rational import read_rational

__all__ = ["Row", "LinearProgram", "OBJECTIVES", "WHAT", "coefficients",
           "state_span", "cell_counts", "cell_factors", "build_lp", "reduced_costs", "dual_bound",
           "cells_cost", "cells_bound", "check_optimality"]

OBJECTIVES = ("precision", "grid", "cells")
WHAT = {"precision": "ϖ", "grid": "min η^x_i", "cells": "cells per period"}   # each one's value
_ZERO, _ONE = Fraction(0), Fraction(1)
_EQ = "LP duality"


@dataclass(frozen=True)
class Row:
    """One constraint ``Σ coeffs[v]·v ≤ rhs`` of the design LP."""

    id: str
    coeffs: tuple          # ((variable, Fraction), ...), nonzero entries
    rhs: Fraction
    equation: str


@dataclass(frozen=True)
class LinearProgram:
    """``min objective·x`` over ``rows``, every variable ≥ 0."""

    variables: tuple
    rows: tuple
    objective: dict        # variable -> Fraction (absent: 0)
    eta_x: dict            # node -> the fixed η^x_i (precision objective), else {}
    eta_u: dict            # node -> the fixed η^u_i


def coefficients(cls):
    """Return a class's exact `gains.Coefficients` if the LP may use them.

    None unless every gain is c·r with 0 ≤ κ < 1, ρ_w, ρ_u ≥ 0 and
    γ̂, ψ̲, ℓ > 0.
    """
    c = gains.coefficients(cls)[0]
    ok = c is not None and 0 <= c.kappa < 1 and min(c.rho_w, c.rho_u) >= 0 \
        and min(c.gamma_hat, c.psi_lower, c.ell) > 0
    return c if ok else None


def cell_counts(quotient, network):
    """Return n_c per node: its cells per period, 1 for a single cell.

    Parameters
    ----------
    quotient : Quotient
    network : dict
        The normalized network (``certify.spec.normalize`` of a network, or a payload's
        ``network``): a regular node (key ``(subnet, "class", name)``)
        counts the residues of that sub-network's period carrying the
        class; a cell's own node or a finite node counts once.
    """
    subnets = network.get("subnetworks", {}) if isinstance(network, dict) else {}
    return {n: max(1, subnets.get(node.key[0], {}).get("residues", []).count(node.key[-1]))
            if node.key[1:2] == ("class",) else 1 for n, node in quotient.nodes.items()}


def build_lp(quotient, objective, *, eta_x=None, eta_u=_ZERO, precision=None):
    """Write the class-uniform design problem as an exact LP.

    Parameters
    ----------
    quotient : certify.check.network.Quotient
    objective : {"precision", "grid", "cells"}
        ``precision``: minimize ϖ with η^x_i = `eta_x` at every node.
        ``grid`` and ``cells``: ϖ_i ≤ `precision`, η^x_i free; ``grid``
        maximizes t ≤ η^x_i (stated as min −t), ``cells`` carries no
        linear objective (its cost is `cells_cost`).
    eta_x, precision : Fraction
        The fixed grid or the fixed precision.
    eta_u : Fraction
        η^u_i at every node with a continuous input set (0 elsewhere).

    Returns
    -------
    LinearProgram or None
        None when a class's gains are not linear.
    """
    coef = {name: coefficients(node.cls) for name, node in quotient.nodes.items()}
    if any(c is None for c in coef.values()):
        return None
    # Finite input sets keep Û = U (η^u = 0), as Algorithm 1 does.
    fixed_u = {n: (eta_u if any(s[0] == "box" for s in node.cls.input_set) else _ZERO)
               for n, node in quotient.nodes.items()}
    pairs = sorted({(e.target, e.source) for e in quotient.edges})   # one φ_ij per in-neighbour
    fixed = objective == "precision"
    variables, rows = ["varpi"] if fixed else [], []
    for n in quotient.nodes:
        variables += [f"varpi:{n}", f"vartheta:{n}"] + ([] if fixed else [f"eta_x:{n}"])
    variables += [f"phi:{i}<-{j}" for i, j in pairs] + (["t"] if objective == "grid" else [])

    def row(rid, terms, rhs, equation):
        rows.append(Row(rid, tuple(sorted((v, a) for v, a in terms.items() if a)), rhs, equation))
    for i, j in pairs:
        # (14): α̲_j⁻¹(ϖ_j) + φ_ij ≤ ϑ_i.
        row(f"compositional:{i}<-{j}", {f"varpi:{j}": coef[j].alpha_inv, f"phi:{i}<-{j}": _ONE,
                                        f"vartheta:{i}": -_ONE}, _ZERO, "(14)")
    for n, node in quotient.nodes.items():
        c = coef[n]
        # (19): γ̂ η^x_i ≤ (1 − κ) ϖ_i − ρ_w ϑ_i − ρ_u η^u_i (η^x_i a number if fixed).
        row(f"quantization:{n}", {f"varpi:{n}": c.kappa - 1, f"vartheta:{n}": c.rho_w,
                                  f"eta_x:{n}": _ZERO if fixed else c.gamma_hat},
            -c.rho_u * fixed_u[n] - (c.gamma_hat * eta_x if fixed else 0), "(19)")
        # (13): ϖ_i ≤ ϖ, the variable or the given number.
        row(f"uniform_varpi:{n}", {f"varpi:{n}": _ONE, "varpi": -_ONE if fixed else _ZERO},
            _ZERO if fixed else precision, "(13)")
        if not fixed:
            row(f"grid_span:{n}", {f"eta_x:{n}": _ONE}, state_span(node.cls), "Def. symbolic model")
        if objective == "grid":
            row(f"min_grid:{n}", {"t": _ONE, f"eta_x:{n}": -_ONE}, _ZERO, "t ≤ η^x_i")
    goal = {"varpi": _ONE} if fixed else {"t": -_ONE} if objective == "grid" else {}
    return LinearProgram(tuple(variables), tuple(rows), goal,
                         {n: eta_x for n in quotient.nodes} if fixed else {}, fixed_u)


def reduced_costs(lp, y):
    """Return c + Aᵀy per variable, y keyed by row id."""
    d = {v: lp.objective.get(v, _ZERO) for v in lp.variables}
    for row in lp.rows:
        for v, a in row.coeffs:
            d[v] += y.get(row.id, _ZERO) * a
    return d


def dual_bound(lp, y):
    """Return −yᵀb, a bound on ``min c·x`` for dual-feasible y."""
    return -sum((y.get(r.id, _ZERO) * r.rhs for r in lp.rows), _ZERO)


def cell_factors(quotient, counts):
    """Return a_c = n_c·|X_c| per node: count times state volume."""
    return {name: counts[name] * prod(hi - lo for lo, hi in node.cls.state_set)
            for name, node in quotient.nodes.items()}


def cells_cost(quotient, counts, eta):
    """Return the abstract cells per period, Σ_c a_c/(η^x_c)^d_c.

    Parameters
    ----------
    quotient : Quotient
    counts : dict
        n_c per node (`cell_counts`).
    eta : dict of str to Fraction
        η^x per node, all > 0.
    """
    a = cell_factors(quotient, counts)
    return sum((a[n] / eta[n] ** len(node.cls.states) for n, node in quotient.nodes.items()), _ZERO)


def _negative(lp, d):
    """Return why some reduced cost is < 0 (non-grid columns first), or ''."""
    neg = sorted((v for v in lp.variables if d[v] < 0), key=lambda v: v.startswith("eta_x:"))
    return f"reduced cost of {neg[0]} is {d[neg[0]]} < 0" if neg else ""


def cells_bound(quotient, counts, lp, y, roots):
    """Return the Lagrangian bound on the cells cost, or a reason.

    Parameters
    ----------
    quotient, counts, lp
        The quotient, `cell_counts` and ``build_lp(quotient, "cells", ...)``.
    y : dict
        Row multipliers, all ≥ 0.
    roots : dict of str to Fraction
        q_c ≥ 0 per node with ``q_c^(d+1) ≤ a_c·(r_c/d)^d``.

    Returns
    -------
    (Fraction or None, str)
    """
    d = reduced_costs(lp, y)
    if why := _negative(lp, d):
        return None, why
    total, a = dual_bound(lp, y), cell_factors(quotient, counts)
    for n, node in quotient.nodes.items():
        dim, r, q = len(node.cls.states), d[f"eta_x:{n}"], roots.get(n, _ZERO)
        if q < 0 or q ** (dim + 1) > a[n] * (r / dim) ** dim:
            return None, f"root for {n} is too large: {q}^{dim + 1} > a·(r/d)^d"
        total += (dim + 1) * q
    return total, ""


def _design_point(nodes, precision):
    """Map the certificate's parameters onto the LP's variables (and more)."""
    x = {"varpi": precision, "t": min((e["eta_x"] for e in nodes.values()), default=_ZERO)}
    for n, e in nodes.items():
        x.update({f"varpi:{n}": e["varpi"], f"vartheta:{n}": e["vartheta"], f"eta_x:{n}": e["eta_x"]})
        x.update((f"phi:{n}<-{j}", v) for j, v in e["phi"].items())
    return x


def _feasible(lp, nodes, x, quotient):
    """Return the first violated condition of the LP at x, or ''."""
    for n in quotient.nodes:
        for name, fixed in (("eta_u", lp.eta_u), ("eta_x", lp.eta_x)):
            if fixed and nodes[n][name] != fixed[n]:
                return f"{name} of {n} is {nodes[n][name]}, the LP fixes {fixed[n]}"
        if lp.eta_x and not _ZERO < lp.eta_x[n] <= state_span(quotient.nodes[n].cls):
            return f"eta_x of {n} is outside (0, span(X)]"
    for v in lp.variables:
        if x.get(v, _ZERO) < 0:
            return f"{v} = {x.get(v, _ZERO)} < 0"
    for row in lp.rows:
        if (lhs := sum((a * x.get(v, _ZERO) for v, a in row.coeffs), _ZERO)) > row.rhs:
            return f"{row.id} {row.equation}: {lhs} > {row.rhs}"
    return ""


def _rationals(opt, name, most, what, shown=False):
    """Read optimality.<name>, a table of at most `most` "p/q" values."""
    raw = opt.get(name)
    if not isinstance(raw, dict) or len(raw) > most:
        raise FormatError(f"{name} maps {what} to \"p/q\" values", key=f"optimality.{name}",
                          value=type(raw).__name__ if shown else None)
    return {k: read_rational(v, key=f"optimality.{name}.{k}") for k, v in raw.items()}


def _ob(subject, holds, reason, **values):
    return Obligation(f"optimality:{subject}", "optimality", _EQ, holds, reason, values)


def check_optimality(payload, quotient, params=None):
    """Verify a payload's claim of an optimal class-uniform design.

    Parameters
    ----------
    payload : dict
        A certificate payload with an ``optimality`` object
        (``docs/certificate.md``).
    quotient : certify.check.network.Quotient
        The quotient of the payload's network, built by the checker.
    params : certify.check.obligations.Parameters, optional
        The payload's parameters, if already read (else its ``parameters``
        and ``precision`` are read here).

    Returns
    -------
    list of Obligation
        ``optimality:design`` (the design is a feasible point of the LP
        with the claimed value), ``optimality:dual`` (y ≥ 0, reduced
        costs ≥ 0) and ``optimality:bound`` (the recomputed bound equals
        the value: optimal among class-uniform parameters; for
        ``cells``, a true lower bound with its gap).

    Raises
    ------
    FormatError
        If the ``optimality`` object is malformed.
    """
    opt = payload.get("optimality")
    objective = opt.get("objective") if isinstance(opt, dict) else None
    if objective not in OBJECTIVES:
        raise FormatError(f"optimality needs an objective in {list(OBJECTIVES)}",
                          key="optimality.objective", value=objective)
    given_name = "eta_x" if objective == "precision" else "precision"
    fixed = {"objective": objective}   # what explain.py words the verdicts by
    for name, default in (("eta_u", "0"), (given_name, None)):
        fixed[name] = read_rational(opt.get(name, default), key=f"optimality.{name}")
    lp = build_lp(quotient, objective, **{k: v for k, v in fixed.items() if k != "objective"})
    if lp is None:
        return [_ob("design", False, "some class has a gain that is not c·r: no LP")]
    claimed = fixed["claimed"] = read_rational(opt.get("value"), key="optimality.value")
    nodes = params.nodes if params else read_nodes(payload.get("parameters"), quotient,
                                                   ("eta_x_max",))
    given = params.precision if params else read_rational(payload.get("precision"), key="precision")
    x, counts = _design_point(nodes, given), cell_counts(quotient, payload.get("network", {}))
    etas = {n: e["eta_x"] for n, e in nodes.items()}
    value = x["varpi"] if objective == "precision" else x["t"] if objective == "grid" else \
        cells_cost(quotient, counts, etas) if all(e > 0 for e in etas.values()) else None
    why = _feasible(lp, nodes, x, quotient)
    if not why and fixed.get("precision", given) != given:   # grid and cells fix ϖ
        why = f"the payload's precision is not the optimality's {fixed['precision']}"
    if not why and value != claimed:
        why = f"the design's {WHAT[objective]} is {value}, the certificate claims {claimed}"
    out = [_ob("design", not why, why, value=value, **fixed)]
    y = _rationals(opt, "multipliers", len(lp.rows), "LP row ids", shown=True)
    known = {r.id for r in lp.rows}
    bad = next((f"unknown row {r!r}" if r not in known else f"multiplier of {r} is {w} < 0"
                for r, w in y.items() if r not in known or w < 0), "")
    if objective == "cells":
        q = _rationals(opt, "roots", len(quotient.nodes), "node names")
        bound, why = (None, bad) if bad else cells_bound(quotient, counts, lp, y, q)
        return out + [_ob("dual", bound is not None, why, **fixed),
                      _ob("bound", bound is not None and bound <= claimed, "", bound=bound,
                          **fixed)]
    bad = bad or _negative(lp, reduced_costs(lp, y))
    bound = dual_bound(lp, y) * (-1 if objective == "grid" else 1)   # min −t ≥ −yᵀb: t ≤ yᵀb
    return out + [_ob("dual", not bad, bad, **fixed),
                  _ob("bound", not bad and not why and bound == claimed,
                      "not certified: " + (bad or why) if bad or why else "", bound=bound, **fixed)]

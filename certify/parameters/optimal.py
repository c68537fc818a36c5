"""Optimal class-uniform design: an LP, solved and made exact.

Stages, each a function from one record to the next:

``certify.check.optimality.build_lp`` (the exact LP over the quotient's
nodes and edges, never its cells) → `_solve_float` (cvxpy + Clarabel) →
`simplex.exact_simplex` (crossover: the Clarabel point picks a starting
basis, a `Fraction` simplex with Bland's rule finishes it, so the optimum
and the dual multipliers are exact and complementary) → `Solution`
(exact parameters, and the payload's ``parameters``, ``precision``,
``epsilon``, ``design`` and ``optimality`` as ``certify.certificate``
writes them, checked by ``certify.check.optimality`` before return).
``certify.certificate.optimal`` turns it into the whole payload.

Objectives: ``precision`` (smallest ϖ at a given grid η^x; ε = α̲⁻¹(ϖ)
follows), ``grid`` with cost ``min-eta`` (largest min_i η^x_i at a given
ϖ) and cost ``cells`` (fewest abstract cells per period,
Σ_c n_c·|X_c|/(η^x_c)^d_c, a conic program: t·η ≥ 1 is a rotated
second-order cone). The linear objectives get an exact dual certificate
whose bound equals the value; ``cells`` gets a Lagrangian lower bound.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from fractions import Fraction

from ..check import optimality
from ..check.errors import CertifyError
from ..errors import DesignError
from .. import certificate
from ..rationals import write_rational
from .simplex import exact_simplex
from ..spec import normalize

__all__ = ["Solution", "solve", "optimize", "COSTS"]

COSTS = ("min-eta", "cells")
_ZERO, _ONE = Fraction(0), Fraction(1)
_TOL = 1e-7


@dataclass(frozen=True)
class Solution:
    """An exact optimum with its certificate and timings."""

    objective: str
    lp: object                    # certify.check.optimality.LinearProgram
    x: dict                       # variable -> Fraction
    y: dict                       # row id -> Fraction (nonzero only)
    value: Fraction
    float_value: float
    lp_seconds: float
    exact_seconds: float
    fragments: dict = field(repr=False)   # the payload's sections (certify.certificate)
    crossover: dict = field(default_factory=dict)
    nodes: dict = field(default_factory=dict, repr=False)   # node -> parameters, Fractions
    precision: Fraction | None = None
    epsilon: Fraction | None = None


def _solve_float(lp, objective, weights=None, dims=None):
    """Solve the LP (or the conic cells program) with Clarabel."""
    import cvxpy as cp
    import numpy as np

    index = {v: k for k, v in enumerate(lp.variables)}
    A = np.zeros((len(lp.rows), len(lp.variables)))
    b = np.array([float(r.rhs) for r in lp.rows])
    for k, row in enumerate(lp.rows):
        for v, a in row.coeffs:
            A[k, index[v]] = float(a)
    x = cp.Variable(len(lp.variables), nonneg=True)
    cons = [A @ x <= b]
    if objective == "cells":
        terms = []
        for n, a in weights.items():
            eta = x[index[f"eta_x:{n}"]]
            # t·η ≥ 1 (a rotated second-order cone) for d = 1, η^(−d) in general.
            terms.append(float(a) * (cp.inv_pos(eta) if dims[n] == 1 else cp.power(eta, -dims[n])))
        goal = cp.Minimize(cp.sum(cp.hstack(terms)))
    else:
        c = np.zeros(len(lp.variables))
        for v, a in lp.objective.items():
            c[index[v]] = float(a)
        goal = cp.Minimize(c @ x)
    prob = cp.Problem(goal, cons)
    try:
        prob.solve(solver=cp.CLARABEL)
    except cp.error.SolverError as err:
        raise DesignError(f"Clarabel failed on the design LP: {err}",
                          fix="report this network to the certify developers") from None
    if prob.status in ("infeasible", "infeasible_inaccurate"):
        raise DesignError("no class-uniform design satisfies (13), (14) and (19) with these "
                          "fixed parameters", equation="(14), (19)",
                          fix="coarsen the precision or refine the grid (or lower --eta-u)")
    if prob.status not in ("optimal", "optimal_inaccurate"):
        raise DesignError(f"Clarabel ended {prob.status} on the design LP",
                          fix="report this network to the certify developers")
    duals = cons[0].dual_value
    return [max(0.0, float(v)) for v in x.value], [max(0.0, float(v)) for v in duals], \
        float(prob.value)


def _matrix(lp):
    index = {v: k for k, v in enumerate(lp.variables)}
    A = []
    for row in lp.rows:
        line = [_ZERO] * len(lp.variables)
        for v, a in row.coeffs:
            line[index[v]] = a
        A.append(line)
    return A, [r.rhs for r in lp.rows], [lp.objective.get(v, _ZERO) for v in lp.variables]


def _validate(network, quotient):
    """Refuse nonlinear or invalid gains, naming the class."""
    from .gains import linear_gains

    for name, node in quotient.nodes.items():
        linear_gains(node.cls)
        if optimality.coefficients(node.cls) is None:
            raise DesignError("the optimal design needs linear gains with 0 ≤ κ < 1 and "
                              "ψ̲, ℓ, γ̂ > 0", cls=node.cls.name, key=f"classes.{node.cls.name}.gains",
                              equation="(17), (22)", fix="give every gain as c*r")


def _root_below(x, k, digits=8):
    """Return a rational q ≥ 0 with q^k ≤ x (close to the k-th root)."""
    if x <= 0:
        return _ZERO
    scale = 10 ** digits
    target = math.floor(x * scale ** k)
    q = int(round(float(target) ** (1.0 / k))) if target < 10 ** 300 else 1
    while q > 0 and q ** k > target:
        q -= 1
    while (q + 1) ** k <= target:
        q += 1
    return Fraction(q, scale)


def _rational(v, den=10 ** 6):
    return Fraction(v).limit_denominator(den)


def _scaled(lp, quotient, x_float, den):
    """Scale the rounded conic grid η̃ by the largest feasible s."""
    index = {v: k for k, v in enumerate(lp.variables)}
    direction = {n: _rational(x_float[index[f"eta_x:{n}"]], den) for n in quotient.nodes}
    if any(d <= 0 for d in direction.values()):
        return None
    rows = list(lp.rows) + [optimality.Row(f"scale:{n}", tuple(sorted(
        ((f"eta_x:{n}", -_ONE), ("s", d)))), _ZERO, "η^x ≥ s·η̃") for n, d in direction.items()]
    scaled = optimality.LinearProgram(lp.variables + ("s",), tuple(rows), {"s": -_ONE},
                                      lp.eta_x, lp.eta_u)
    A, b, c = _matrix(scaled)
    xs, _, _ = exact_simplex(A, b, c, list(x_float) + [1.0])
    x = dict(zip(scaled.variables, xs))
    del x["s"]
    return _push(lp, quotient, x)


def _push(lp, quotient, x):
    """Raise every grid to what (19) and span(X) allow."""
    x = {v: x.get(v, _ZERO) for v in lp.variables}
    for n, node in quotient.nodes.items():
        co = optimality.coefficients(node.cls)
        slack = (1 - co.kappa) * x[f"varpi:{n}"] - co.rho_w * x[f"vartheta:{n}"] \
            - co.rho_u * lp.eta_u[n]
        x[f"eta_x:{n}"] = min(slack / co.gamma_hat, optimality.state_span(node.cls))
    ok = all(v >= 0 for v in x.values()) and all(
        sum((a * x[v] for v, a in r.coeffs), _ZERO) <= r.rhs for r in lp.rows)
    return x if ok and all(x[f"eta_x:{n}"] > 0 for n in quotient.nodes) else None


def _cells_exact(lp, quotient, counts, x_float, y_float, extra):
    """Make the conic optimum exact: the best rational candidate.

    The optimum of the cells program is irrational in general, so the
    design is the cheapest of: the conic grid rounded at growing
    denominators and scaled into the polytope, and the `extra` exact
    candidates (the max-min grid vertex, Algorithm 1's design).
    """
    cands = [_push(lp, quotient, x) for x in extra if x is not None]
    cands = [x for x in cands if x is not None]
    for den in (10 ** 3, 10 ** 6, 10 ** 9):
        x = _scaled(lp, quotient, x_float, den)
        if x is not None:
            cands.append(x)
    if not cands:
        raise DesignError("the cells optimum has a zero grid", equation="(19)")

    def cost(x):
        return optimality.cells_cost(quotient, counts, {n: x[f"eta_x:{n}"] for n in quotient.nodes})
    x = min(cands, key=cost)
    # Lagrangian bound from Clarabel's multipliers, repaired to be dual feasible.
    y = {r.id: _rational(v, 10 ** 4) for r, v in zip(lp.rows, y_float) if v > _TOL}
    coef = {n: optimality.coefficients(node.cls) for n, node in quotient.nodes.items()}
    pairs = sorted({(e.target, e.source) for e in quotient.edges})
    for n in quotient.nodes:
        into = [f"compositional:{n}<-{j}" for i, j in pairs if i == n]
        total = sum((y.get(k, _ZERO) for k in into), _ZERO)
        allowed = coef[n].rho_w * y.get(f"quantization:{n}", _ZERO)
        if total > allowed:
            for k in into:
                if k in y:
                    y[k] = y[k] * allowed / total
    d = optimality.reduced_costs(lp, y)
    for n in quotient.nodes:
        if d[f"varpi:{n}"] < 0:
            key = f"uniform_varpi:{n}"
            y[key] = y.get(key, _ZERO) - d[f"varpi:{n}"]
    y = {k: v for k, v in y.items() if v}
    d = optimality.reduced_costs(lp, y)
    a = optimality.cell_factors(quotient, counts)
    roots = {}
    for n, node in quotient.nodes.items():
        dim = len(node.cls.states)
        roots[n] = _root_below(a[n] * (d[f"eta_x:{n}"] / dim) ** dim, dim + 1)
    return x, y, roots


def _grid_vertex(quotient, precision, eta_u):
    """The exact max-min grid optimum, a candidate for the cells cost."""
    lp = optimality.build_lp(quotient, "grid", precision=precision, eta_u=eta_u)
    A, b, c = _matrix(lp)
    xs, _, _ = exact_simplex(A, b, c)
    return dict(zip(lp.variables, xs))


def _algorithm1_point(network, quotient, precision, eta_u, cells):
    """Algorithm 1's design as LP variables, or None without it."""
    try:
        from .algorithm1 import design_payload
        classes = design_payload(network, precision, eta_u=eta_u, cells=cells)["parameters"]
    except (ImportError, CertifyError):
        return None
    x = {}
    for n, c in classes.items():
        x[f"varpi:{n}"], x[f"vartheta:{n}"] = Fraction(c["varpi"]), Fraction(c["vartheta"])
        for j, v in c["phi"].items():
            x[f"phi:{n}<-{j}"] = Fraction(v)
    return x


def _algorithm1(network, objective, precision, eta_x, eta_u, counts, quotient, cells):
    """Algorithm 1's figures for the same question, or None."""
    try:
        from .algorithm1 import design_payload
    except ImportError:
        return None
    w = write_rational
    try:
        if objective == "precision":
            # Algorithm 1's ϖ_i, ϑ_i scale with ϖ, so its largest grid is affine
            # in ϖ: two runs give the smallest ϖ at which it accepts eta_x.
            one = design_payload(network, _ONE, eta_u=eta_u, cells=cells)["parameters"]
            two = design_payload(network, Fraction(2), eta_u=eta_u, cells=cells)["parameters"]
            need = _ZERO
            for n in one:
                m1, m2 = Fraction(one[n]["eta_x_max"]), Fraction(two[n]["eta_x_max"])
                slope = m2 - m1
                need = max(need, (eta_x - (m1 - slope)) / slope)
            payload = design_payload(network, need, eta_x=eta_x, eta_u=eta_u, cells=cells)
            return {"precision": payload["precision"], "epsilon": payload["epsilon"],
                    "eta_x": w(eta_x)}
        payload = design_payload(network, precision, eta_u=eta_u, cells=cells)
        etas = {n: Fraction(c["eta_x"]) for n, c in payload["parameters"].items()}
        out = {"precision": payload["precision"], "epsilon": payload["epsilon"],
               "eta_x_min": w(min(etas.values()))}
        if objective == "cells":
            out["cells"] = w(optimality.cells_cost(quotient, counts, etas))
        return out
    except (CertifyError, ZeroDivisionError, KeyError) as err:
        return {"note": f"Algorithm 1 gives no comparable design: {err}"}


def solve(network, objective, *, precision=None, eta_x=None, eta_u=None, cost="min-eta",
          cells=None, compare=True):
    """Find and certify the optimal class-uniform design.

    Parameters
    ----------
    network : certify.check.network.Network
    objective : {"precision", "grid"}
        ``precision``: the smallest ϖ (hence ε) with η^x_i = `eta_x`.
        ``grid``: the coarsest grid with ϖ_i ≤ `precision`.
    precision, eta_x, eta_u : Fraction-like, optional
        The fixed quantities; η^u (default 0) applies to continuous input
        sets only, as in Algorithm 1.
    cost : {"min-eta", "cells"}
        For ``grid``: maximize min_i η^x_i, or minimize the abstract
        cells per period Σ_c n_c·|X_c|/(η^x_c)^d_c.
    cells : int, optional
        Design for the truncation to this many cells per sub-network.
    compare : bool
        Also run Algorithm 1 on the same question, for ``design``.

    Returns
    -------
    Solution

    Raises
    ------
    DesignError
        On a missing or bad parameter, nonlinear gains, or no design.
    """
    if objective not in ("precision", "grid"):
        raise DesignError("the objective is precision or grid", key="--optimize",
                          value=objective, fix="use --optimize precision or --optimize grid")
    if cost not in COSTS:
        raise DesignError(f"the cost is one of {list(COSTS)}", key="--cost", value=cost)
    eta_u = _ZERO if eta_u is None else Fraction(eta_u)
    if eta_u < 0:
        raise DesignError("η^u must be >= 0", key="--eta-u", value=eta_u,
                          equation="Def. symbolic model")
    if cells is not None and (isinstance(cells, bool) or not isinstance(cells, int) or cells < 1):
        raise DesignError("cells must be a positive integer", key="--cells", value=cells)
    # the certificate embeds the truncation's finite network: fold what the checker folds
    from .truncation import truncated
    quotient = (network if cells is None else truncated(network, cells)).quotient()
    _validate(network, quotient)
    if objective == "precision":
        if eta_x is None or Fraction(eta_x) <= 0:
            raise DesignError("--optimize precision needs a positive grid --eta-x",
                              key="--eta-x", value=eta_x, fix="e.g. --eta-x 1/10")
        eta_x = Fraction(eta_x)
        for n, node in quotient.nodes.items():
            span = optimality.state_span(node.cls)
            if eta_x > span:
                raise DesignError(f"η^x exceeds span(X) = {span} at {n}", key="--eta-x",
                                  cls=node.cls.name, value=eta_x,
                                  equation="Def. symbolic model", fix=f"use --eta-x <= {span}")
        kind = "precision"
    else:
        if precision is None or Fraction(precision) <= 0:
            raise DesignError("--optimize grid needs a positive --precision",
                              key="--precision", value=precision, equation="(13)",
                              fix="e.g. --precision 4/5")
        precision = Fraction(precision)
        kind = "grid" if cost == "min-eta" else "cells"
    lp = optimality.build_lp(quotient, kind, eta_x=eta_x, eta_u=eta_u, precision=precision)
    counts = optimality.cell_counts(quotient, normalize(network))
    weights = optimality.cell_factors(quotient, counts)
    dims = {n: len(node.cls.states) for n, node in quotient.nodes.items()}
    t0 = time.perf_counter()
    x_float, y_float, value_float = _solve_float(lp, kind, weights, dims)
    t1 = time.perf_counter()
    roots, stats = None, {}
    if kind == "cells":
        extra = [_grid_vertex(quotient, precision, eta_u),
                 _algorithm1_point(network, quotient, precision, eta_u, cells) if compare
                 else None]
        x, y, roots = _cells_exact(lp, quotient, counts, x_float, y_float, extra)
        value = optimality.cells_cost(quotient, counts, {n: x[f"eta_x:{n}"] for n in quotient.nodes})
    else:
        A, b, c = _matrix(lp)
        xs, ys, stats = exact_simplex(A, b, c, x_float)
        x = dict(zip(lp.variables, xs))
        y = {r.id: v for r, v in zip(lp.rows, ys) if v}
        if kind == "grid":
            # Other grids may rise to what (19) allows; the minimum t cannot.
            x = _push(lp, quotient, x) or x
        value = x["varpi"] if kind == "precision" else x["t"]
        if kind == "grid" and value <= 0:
            raise DesignError(f"no positive grid exists at precision {precision}",
                              equation="(19)", fix="coarsen the precision or lower --eta-u")
    t2 = time.perf_counter()
    nodes, precision, epsilon, fragments = _fragments(
        network, quotient, lp, kind, x, y, value, roots, precision, eta_x, eta_u, counts, cells,
        compare)
    _self_check(network, quotient, fragments)
    return Solution(kind, lp, x, y, value, value_float, t1 - t0, t2 - t1, fragments, stats,
                    nodes, precision, epsilon)


def _fragments(network, quotient, lp, kind, x, y, value, roots, precision, eta_x, eta_u,
               counts, cells, compare):
    w, F = write_rational, Fraction
    coef = {n: optimality.coefficients(node.cls) for n, node in quotient.nodes.items()}
    if kind == "precision":
        precision = value
    nodes, sources = {}, quotient.in_neighbours()
    for n in quotient.nodes:
        c = coef[n]
        varpi, vartheta = x[f"varpi:{n}"], x[f"vartheta:{n}"]
        slack = (1 - c.kappa) * varpi - c.rho_w * vartheta - c.rho_u * lp.eta_u[n]
        nodes[n] = {"varpi": varpi, "vartheta": vartheta,
                    "eta_x": eta_x if kind == "precision" else x[f"eta_x:{n}"],
                    "eta_x_max": slack / c.gamma_hat, "eta_u": lp.eta_u[n],
                    "phi": {j: x[f"phi:{n}<-{j}"] for j in sources[n]}}
    epsilon = precision * max(c.alpha_inv for c in coef.values())
    opt = {"objective": kind, "eta_u": w(eta_u), "value": w(value),
           "multipliers": {k: w(v) for k, v in sorted(y.items())}}
    if kind == "precision":
        opt["eta_x"] = w(eta_x)
        opt["bound"] = w(optimality.dual_bound(lp, y))
    else:
        opt["precision"] = w(precision)
    if kind == "grid":
        opt["bound"] = w(-optimality.dual_bound(lp, y))
    if kind == "cells":
        opt["roots"] = {n: w(q) for n, q in sorted(roots.items())}
        bound, _ = optimality.cells_bound(quotient, counts, lp, y, roots)
        opt["bound"] = w(bound)
    opt["statement"] = _statement(kind, value, precision, eta_x, eta_u, opt["bound"])
    a1 = None if not compare else _algorithm1(network, "precision" if kind == "precision" else kind, precision,
                     eta_x, eta_u, counts, quotient, cells)
    design = {"method": "optimal", "objective": kind,
              "solver": "cvxpy+clarabel, exact Fraction simplex crossover",
              "summary": _summary(kind, value, precision, epsilon, eta_x, F(opt["bound"]), a1)}
    if a1 is not None:
        design["algorithm1"] = a1
    if cells is not None:
        design["cells"] = cells
    return nodes, precision, epsilon, certificate.fragments(nodes, precision, epsilon, design, opt)


def _show(q):
    """A rational as p/q, or its first 4 decimals and … when long."""
    q = Fraction(q)
    text = write_rational(q)
    if len(text) <= 9 or q < 0:
        return text
    scaled = math.floor(q * 10 ** 4)
    return f"{scaled // 10 ** 4}.{scaled % 10 ** 4:04d}…"


def _summary(kind, value, precision, epsilon, eta_x, bound, a1):
    a1 = a1 or {}
    if kind == "precision":
        text = (f"ϖ = {_show(value)}, ε = {_show(epsilon)} at η^x = {_show(eta_x)} "
                f"(dual bound {_show(bound)})")
        other = "precision" in a1 and (f"Algorithm 1 needs ϖ = {_show(a1['precision'])}, "
                                       f"ε = {_show(a1['epsilon'])}")
    elif kind == "grid":
        text = f"min η^x = {_show(value)} at ϖ = {_show(precision)} (dual bound {_show(bound)})"
        other = "eta_x_min" in a1 and f"Algorithm 1: min η^x = {_show(a1['eta_x_min'])}"
    else:
        text = (f"{_show(value)} abstract cells per period at ϖ = {_show(precision)} "
                f"(lower bound {_show(bound)})")
        other = "cells" in a1 and f"Algorithm 1: {_show(a1['cells'])} cells"
    return text + (f"; {other}" if other else "")


def _statement(kind, value, precision, eta_x, eta_u, bound):
    w = write_rational
    if kind == "precision":
        return (f"optimal among class-uniform parameters: with η^x = {w(eta_x)} and "
                f"η^u = {w(eta_u)}, no class-uniform design has ϖ < {w(value)}")
    if kind == "grid":
        return (f"optimal among class-uniform parameters: at ϖ = {w(precision)}, "
                f"η^u = {w(eta_u)}, no class-uniform design has min η^x_i > {w(value)}")
    return (f"at ϖ = {w(precision)}, no class-uniform design has fewer than {bound} "
            f"abstract cells per period; this one has {w(value)}")


def _self_check(network, quotient, fragments):
    """Run the trusted optimality check before anything is emitted."""
    payload = dict(fragments, network=normalize(network))
    failed = [o for o in optimality.check_optimality(payload, quotient) if o.holds is not True]
    if failed:
        raise DesignError(f"internal error: {failed[0].id} fails: {failed[0].reason}",
                          fix="report this network to the certify developers")


def optimize(network, objective, *, precision=None, eta_x=None, eta_u=None, cost="min-eta",
             cells=None):
    """Return the payload fragments of the optimal design.

    Parameters
    ----------
    network : certify.check.network.Network
    objective : {"precision", "grid"}
    precision, eta_x, eta_u, cost, cells
        As in `solve`.

    Returns
    -------
    dict
        ``parameters``, ``precision``, ``epsilon``, ``design`` and
        ``optimality`` in the layout of ``docs/certificate.md``; every
        number a ``"p/q"`` string.
    """
    return solve(network, objective, precision=precision, eta_x=eta_x, eta_u=eta_u,
                 cost=cost, cells=cells).fragments

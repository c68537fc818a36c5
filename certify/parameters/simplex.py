"""An exact simplex in `Fraction`, warm-started from a float point.

`exact_simplex` solves ``min c·x, A x ≤ b, x ≥ 0``: the approximate
optimum (from Clarabel) picks a starting basis (crossover), then Bland's
rule on exact rationals finishes it, so the vertex and the dual
multipliers are exact and complementary. Without a feasible start, a
two-phase big-M tableau finds one.
"""

from __future__ import annotations

import math
from fractions import Fraction

from ..errors import DesignError

__all__ = ["exact_simplex"]

_ZERO, _ONE = Fraction(0), Fraction(1)
_TOL = 1e-7


def _pivot(tab, costs, basis, r, j):
    row = tab[r]
    piv = row[j]
    if piv != 1:
        row = [v / piv for v in row]
        tab[r] = row
    nz = [k for k, v in enumerate(row) if v]
    for other in (t for k, t in enumerate(tab) if k != r):
        f = other[j]
        if f:
            for k in nz:
                other[k] -= f * row[k]
    for cost in costs:
        f = cost[j]
        if f:
            for k in nz:
                cost[k] -= f * row[k]
    basis[r] = j


def _run(tab, costs, basis, allowed):
    """Bland's rule on lexicographic cost rows until none improves."""
    rhs = len(tab[0]) - 1
    while True:
        enter = None
        for j in allowed:
            for cost in costs:
                if cost[j] < 0:
                    enter = j
                    break
                if cost[j] > 0:
                    break
            if enter is not None:
                break
        if enter is None:
            return
        best = None
        for r, row in enumerate(tab):
            if row[enter] > 0:
                ratio = row[rhs] / row[enter]
                if best is None or ratio < best[0] or (ratio == best[0] and basis[r] < basis[best[1]]):
                    best = (ratio, r)
        if best is None:
            raise DesignError("the design LP is unbounded", fix="report this network "
                              "to the certify developers")
        _pivot(tab, costs, basis, best[1], enter)


def _cost_row(c, tab, basis, width):
    z = list(c) + [_ZERO] * (width - len(c))
    for r, j in enumerate(basis):
        if j < len(c) and c[j]:
            f = c[j]
            z = [a - f * b for a, b in zip(z, tab[r])]
    return z


def _crossover(A, b, hint):
    """Start from the basis the float point suggests, if feasible."""
    m, n = len(A), len(A[0])
    tab = [A[k] + [_ONE if i == k else _ZERO for i in range(m)] + [b[k]] for k in range(m)]
    basis = [n + k for k in range(m)]
    slack = [float(b[k]) - sum(float(a) * h for a, h in zip(A[k], hint)) for k in range(m)]
    scale = max([1.0] + [abs(h) for h in hint])
    protected = set()
    for j in sorted(range(n), key=lambda j: -hint[j]):
        if hint[j] <= _TOL * scale:
            break
        rows = [r for r in range(m) if basis[r] not in protected and tab[r][j] != 0]
        if not rows:
            continue
        r = min(rows, key=lambda r: (slack[basis[r] - n] if basis[r] >= n else math.inf, r))
        _pivot(tab, [], basis, r, j)
        protected.add(j)
    if all(row[-1] >= 0 for row in tab):
        return tab, basis
    return None


def _big_m(A, b):
    """Slack basis, with an artificial column on every row with b < 0."""
    m, n = len(A), len(A[0])
    neg = [k for k in range(m) if b[k] < 0]
    width = n + m + len(neg)
    tab, basis = [], []
    for k in range(m):
        sign = -1 if b[k] < 0 else 1
        row = [sign * a for a in A[k]] + [_ZERO] * (m + len(neg)) + [sign * b[k]]
        row[n + k] = Fraction(sign)
        if b[k] < 0:
            col = n + m + neg.index(k)
            row[col] = _ONE
            basis.append(col)
        else:
            basis.append(n + k)
        tab.append(row)
    z1 = [_ZERO] * (width + 1)
    for r, j in enumerate(basis):
        if j >= n + m:
            z1 = [a - v for a, v in zip(z1, tab[r])]
            z1[j] = _ZERO
    return tab, basis, z1, n + m


def exact_simplex(A, b, c, hint=None):
    """Solve ``min c·x, A x ≤ b, x ≥ 0`` exactly in `Fraction`.

    Parameters
    ----------
    A : list of list of Fraction
    b, c : list of Fraction
    hint : list of float, optional
        An approximate optimum (from Clarabel): its largest entries pick
        the starting basis, so a good hint needs few or no pivots.

    Returns
    -------
    (list of Fraction, list of Fraction, dict)
        The optimal vertex x, the multipliers y ≥ 0 with c + Aᵀy ≥ 0 and
        −bᵀy = c·x, and ``{"warm": the hint gave a feasible start,
        "changed": basis positions Bland's rule changed after it}``.

    Raises
    ------
    DesignError
        If the LP is infeasible or unbounded.
    """
    m, n = len(A), len(A[0])
    start = _crossover(A, b, hint) if hint is not None else None
    if start is not None:
        tab, basis = start
        real = n + m
    else:
        tab, basis, z1, real = _big_m(A, b)
        z2 = _cost_row(c, tab, basis, len(tab[0]))
        _run(tab, [z1, z2], basis, range(real))
        if any(j >= real and tab[r][-1] > 0 for r, j in enumerate(basis)):
            raise DesignError("no class-uniform design satisfies (13), (14) and (19) with "
                              "these fixed parameters", equation="(14), (19)",
                              fix="coarsen the precision or refine the grid")
        for r, j in enumerate(basis):
            if j >= real:   # an artificial left basic at 0: pivot it out
                k = next(k for k in range(real) if tab[r][k] != 0)
                _pivot(tab, [], basis, r, k)
    z = _cost_row(c, tab, basis, len(tab[0]))
    before = list(basis)
    _run(tab, [z], basis, range(real))
    stats = {"warm": start is not None,
             "changed": sum(1 for u, v in zip(before, basis) if u != v)}
    x = [_ZERO] * n
    for r, j in enumerate(basis):
        if j < n:
            x[j] = tab[r][-1]
    y = [z[n + k] for k in range(m)]
    return x, y, stats

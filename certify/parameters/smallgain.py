"""The small-gain certificate (26) per strongly connected component.

For each SCC k of the quotient, the gains γ_ij = ρ_wi / ((1 − κ_i) α̲_j)
of (22) on its edges define the max-times operator Γ_k (23). The search:

1. a log-domain LP (cvxpy + Clarabel), ``min t`` subject to
   ``s_j − s_i − t ≤ −log γ_ij``, whose optimum is log r(Γ_k), the
   max-times spectral radius (the largest cycle geometric mean), and
   whose duals put weight on a critical cycle;
2. exact rationals: λ_k comes from r(Γ_k) = P^(1/L) computed exactly
   (Karp, `max_cycle_mean_exact`), not from the LP's float: its root when
   rational (9/13 on the case study), else the least m/10^10 above it by
   an integer L-th root, so r(Γ_k) ≤ λ_k < r(Γ_k) + 10⁻¹⁰; σ_k is the max-times Kleene star of Γ_k/λ_k applied
   to the all-ones vector, a finite computation once every cycle of
   Γ_k/λ_k has product at most 1; then Γ_k(σ_k) ≤ λ_k σ_k is verified
   edge by edge in `Fraction`.

Class-uniform σ on the quotient is enough for the infinite network: every
infinite edge maps to a quotient edge with the same γ (the quotient lemma
in `certify.check.network`), so the inequality of (26) for an infinite edge
is the inequality of its quotient edge.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from fractions import Fraction

import networkx as nx

from ..errors import DesignError

__all__ = ["SmallGain", "Cycle", "edge_gains", "scc_order", "small_gain",
           "max_cycle_mean_exact"]


@dataclass(frozen=True)
class Cycle:
    """A cycle of the quotient and its exact gain product."""

    nodes: tuple          # i0 <- i1 <- ... <- i0 (each influenced by the next)
    gains: tuple
    product: Fraction

    def describe(self):
        """Return ``a <- b <- a (3/2 * 4/5)``: the path and its gains (the product is a value)."""
        path = " <- ".join(self.nodes + self.nodes[:1])
        gains = " * ".join(str(g) for g in self.gains)
        return f"{path} ({gains})"


@dataclass(frozen=True)
class SmallGain:
    """Exact σ_k, λ_k satisfying (26) for one SCC."""

    scc: tuple
    lam: Fraction
    sigma: dict
    lp_lambda: float | None
    critical: Cycle | None


def edge_gains(quotient, linear):
    """Return γ_ij (22) for every quotient edge j -> i, keyed (i, j).

    Parameters
    ----------
    quotient : certify.check.network.Quotient
    linear : dict of str to certify.parameters.gains.LinearGains
        The linear gains of each node's class.
    """
    out = {}
    for e in quotient.edges:
        gi, gj = linear[e.target], linear[e.source]
        out[(e.target, e.source)] = gi.rho_w / (1 - gi.kappa) * gj.alpha_inv
    return out


def scc_order(quotient):
    """Return the SCCs, downstream first (those feeding no other SCC).

    The influence graph has an edge j -> i when j influences i. Algorithm 1
    (with the processing-order slip corrected) takes first the SCCs whose
    outputs feed no unprocessed SCC, then goes upstream.
    """
    graph = nx.DiGraph()
    graph.add_nodes_from(quotient.nodes)
    graph.add_edges_from((e.source, e.target) for e in quotient.edges)
    cond = nx.condensation(graph)
    order = list(reversed(list(nx.lexicographical_topological_sort(
        cond, key=lambda c: min(cond.nodes[c]["members"])))))
    return [tuple(sorted(cond.nodes[c]["members"])) for c in order]


def _closure(nodes, weight, strict=False):
    """Max-times Floyd–Warshall; stop early once a cycle reaches 1.

    Returns ``(matrix, None)`` when every cycle has product < 1 (<= 1 when
    `strict`), else ``(partial matrix, i)`` with a node i on a cycle of
    product >= 1 (> 1). Stopping early keeps every entry a product over
    simple paths, so the numbers stay small.
    """
    best = {i: {j: weight.get((i, j)) for j in nodes} for i in nodes}
    for k in nodes:
        for i in nodes:
            a = best[i][k]
            if a is None:
                continue
            row_k, row_i = best[k], best[i]
            for j in nodes:
                b = row_k[j]
                if b is not None and (row_i[j] is None or a * b > row_i[j]):
                    row_i[j] = a * b
        for i in nodes:
            d = best[i][i]
            if d is not None and (d > 1 if strict else d >= 1):
                return best, i
    return best, None


def _cycle_of(nodes, weight, tight):
    """Find a cycle among the `tight` edges and its exact product."""
    graph = nx.DiGraph()
    graph.add_edges_from((i, j) for (i, j) in tight)   # i is influenced by j
    try:
        edges = nx.find_cycle(graph)
    except nx.NetworkXNoCycle:
        return None
    seq = tuple(i for i, _ in edges)
    gains = tuple(weight[(i, j)] for i, j in edges)
    return Cycle(seq, gains, math.prod(gains, start=Fraction(1)))


def _iroot(x, n):
    """Return the integer floor of the n-th root of an integer x >= 0."""
    if x < 2:
        return x
    r = 1 << -(-x.bit_length() // n)      # above the root; Newton descends to its floor
    while True:
        s = ((n - 1) * r + x // r ** (n - 1)) // n
        if s >= r:
            return r
        r = s


def _root(value, n):
    """Return the exact n-th root of a positive rational, or None."""
    p, q = _iroot(value.numerator, n), _iroot(value.denominator, n)
    return Fraction(p, q) if p ** n == value.numerator and q ** n == value.denominator else None


def _root_above(value, n, digits=10):
    """Return the least m / 10^digits >= value^(1/n), with a root below 1.

    Exact integer arithmetic: m = ceil((value * 10^(digits*n))^(1/n)),
    so the bound is within 10^-digits above the root. More digits are
    taken while the bound would reach 1 although the root is below it.
    """
    a, b = value.numerator, value.denominator
    while True:
        den = 10 ** digits
        m = _iroot(a * den ** n // b, n)
        if m ** n * b < a * den ** n:
            m += 1
        if m < den or value >= 1 or digits > 4000:
            return Fraction(m, den)
        digits *= 2


def max_cycle_mean_exact(scc, weight):
    """Return the largest cycle geometric mean of an SCC, exactly.

    An independent exact computation (Karp's theorem in max-times form):
    r = max_v min_k (D_n(v) / D_k(v))^(1/(n-k)), compared without roots.

    Returns
    -------
    (Fraction, int)
        ``(P, L)`` such that r(Γ) = P^(1/L).
    """
    nodes = list(scc)
    n = len(nodes)
    preds = {i: [(j, w) for (t, j), w in weight.items() if t == i] for i in nodes}
    # D_k(v): the largest product of a walk of length k ending at v.
    walks = [{v: Fraction(1) for v in nodes}]
    for _ in range(n):
        prev = walks[-1]
        walks.append({v: max((prev[u] * w for u, w in preds[v] if prev.get(u) is not None),
                             default=None) for v in nodes})
    best = None
    for v in nodes:
        if walks[n][v] is None:
            continue
        worst = None
        for k in range(n):
            if walks[k][v] is None:
                continue
            cand = (walks[n][v] / walks[k][v], n - k)
            if worst is None or _mean_below(cand, worst):
                worst = cand
        if worst and (best is None or _mean_below(best, worst)):
            best = worst
    return best


def _log(x):
    return math.log(x.numerator) - math.log(x.denominator)


def _mean_below(a, b):
    """Return whether a[0]^(1/a[1]) < b[0]^(1/b[1]), exactly.

    Logarithms decide the clear cases; the exact powers (huge for long
    walks) only the close ones.
    """
    la, lb = _log(a[0]) / a[1], _log(b[0]) / b[1]
    if abs(la - lb) > 1e-9 * (1 + abs(la) + abs(lb)):
        return la < lb
    return a[0] ** b[1] < b[0] ** a[1]


def _lp(scc, weight):
    """Solve the log-domain LP; return (λ float, tight edges)."""
    import cvxpy as cp

    index = {v: k for k, v in enumerate(scc)}
    s, t = cp.Variable(len(scc)), cp.Variable()
    keys = list(weight)
    cons = [s[index[j]] - s[index[i]] - t <= -math.log(weight[(i, j)]) for (i, j) in keys]
    prob = cp.Problem(cp.Minimize(t), cons + [s[0] == 0])
    prob.solve(solver=cp.CLARABEL)
    if prob.status not in ("optimal", "optimal_inaccurate"):
        raise DesignError(f"the small-gain LP for SCC {list(scc)} ended {prob.status}",
                          equation="(26)", fix="report this network to the certify developers")
    duals = [c.dual_value for c in cons]
    top = max(duals) if duals else 0.0
    tight = [k for k, y in zip(keys, duals) if y is not None and y > 1e-6 * max(top, 1e-12)]
    return math.exp(t.value), tight


def small_gain(scc, weight):
    """Find exact σ_k > 0 and λ_k < 1 with Γ_k(σ_k) ≤ λ_k σ_k (26).

    Parameters
    ----------
    scc : tuple of str
        The nodes of one SCC.
    weight : dict
        γ_ij for the edges (i, j) with both ends in the SCC and γ_ij > 0.

    Returns
    -------
    SmallGain

    Raises
    ------
    DesignError
        When r(Γ_k) >= 1, naming a critical cycle and its gain product.
    """
    nodes = list(scc)
    if not weight:   # a single node without self-influence: Γ_k = 0
        return SmallGain(tuple(scc), Fraction(1, 2), {v: Fraction(1) for v in scc}, None, None)
    if nx.is_directed_acyclic_graph(nx.DiGraph(list(weight))):
        # The positive gains form no cycle (the SCC is held together by zero-gain
        # edges): Γ_k is nilpotent, r(Γ_k) = 0 and the LP is unbounded below.
        return _acyclic(scc, weight)
    lp_lam, tight = _lp(scc, weight)
    cycle = _cycle_of(nodes, weight, tight)
    _, bad = _closure(nodes, weight)
    if bad is not None:
        if cycle is None or cycle.product < 1:
            cycle = _exact_bad_cycle(nodes, weight)
        raise DesignError(f"the small-gain condition fails in the SCC {{{', '.join(scc)}}}: "
                          f"r(Γ) >= 1: the gain product of the critical cycle "
                          f"{cycle.describe()} is not below 1", key=cycle.nodes[0],
                          value=cycle.product, equation="(25)–(26)",
                          fix="reduce ρ_w or κ of the class of a node on this cycle (or raise "
                          "its α̲) until the product of gains on every cycle is below 1")
    # λ_k from the exact r(Γ_k) = P^(1/L) (Karp), never from the LP's float:
    # its exact root when rational (9/13 on the case study), else the
    # least m/10^10 above it, so r(Γ_k) <= λ_k < r(Γ_k) + 1e-10.
    radius, length = max_cycle_mean_exact(nodes, weight)
    lam = _root(radius, length) or _root_above(radius, length)
    star, bad = _closure(nodes, {k: w / lam for k, w in weight.items()}, strict=True)
    if bad is not None or not lam < 1:
        raise DesignError(f"internal error: no exact λ < 1 at r(Γ) for the SCC {list(scc)}",
                          equation="(26)", fix="report this network to the certify developers")
    sigma = {i: max([Fraction(1)] + [v for v in star[i].values() if v is not None])
             for i in nodes}
    for (i, j), w in weight.items():   # verify (26) edge by edge, exactly
        if w * sigma[j] > lam * sigma[i]:
            raise DesignError(f"internal error: (26) fails on {i} <- {j}", key=i, equation="(26)",
                              fix="report this network to the certify developers")
    return SmallGain(tuple(scc), lam, sigma, lp_lam, cycle)


def _acyclic(scc, weight, lam=Fraction(1, 2)):
    """Return (26) for an SCC whose positive gains form no cycle.

    σ_i = max(1, max_j γ_ij σ_j / λ), in an order where every j comes
    before the i it influences, so Γ_k(σ) ≤ λσ holds edge by edge.
    """
    graph = nx.DiGraph()
    graph.add_nodes_from(scc)
    graph.add_edges_from((j, i) for (i, j) in weight)   # j influences i
    sigma = {}
    for i in nx.lexicographical_topological_sort(graph):
        sigma[i] = max([Fraction(1)] + [weight[(i, j)] * sigma[j] / lam
                                        for j in graph.predecessors(i)])
    for (i, j), w in weight.items():   # verify (26) edge by edge, exactly
        if w * sigma[j] > lam * sigma[i]:
            raise DesignError(f"internal error: (26) fails on {i} <- {j}", key=i, equation="(26)",
                              fix="report this network to the certify developers")
    return SmallGain(tuple(scc), lam, sigma, None, None)


def _exact_bad_cycle(nodes, weight):
    """Find a simple cycle with product >= 1 by exact search."""
    graph = nx.DiGraph()
    graph.add_edges_from(weight)
    best = None
    for k, cyc in enumerate(nx.simple_cycles(graph)):
        gains = tuple(weight[(cyc[m], cyc[(m + 1) % len(cyc)])] for m in range(len(cyc)))
        c = Cycle(tuple(cyc), gains, math.prod(gains, start=Fraction(1)))
        if best is None or c.product > best.product:
            best = c
        if k > 100_000:
            break
    return best

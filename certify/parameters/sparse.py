"""Small gain (26) and Algorithm 1 in near-linear time.

The dense method (`certify.parameters.smallgain`) runs an LP, Karp's
theorem and a max-times Floyd–Warshall per SCC: cubic, fine for a few
hundred quotient nodes. Here every step is a pass over the edges:

1. SCCs of the influence graph by ``scipy.sparse.csgraph`` (it measured
   much faster than networkx at 10⁶ nodes: ``benchmarks/bench_scale.py``);
2. r(Γ_k) for all SCCs at once by Howard's policy iteration for the
   largest cycle mean of log γ (max-plus, multichain), vectorized with
   numpy: a policy is one in-edge per node, its value is found by pointer
   doubling, and a few improvement rounds usually settle it;
3. λ_k just above r(Γ_k) (relative margin `MARGIN`), and σ_k as the
   longest-path fixed point x_i = max(x_i, max_j log γ_ij + x_j − log λ'_k)
   with λ'_k between r(Γ_k) and λ_k, started from Howard's bias, so it
   usually stops after one sweep;
4. σ_i rounded up to m_i / 2^30 and (26), γ_ij σ_j ≤ λ_k σ_i, proven for
   every edge in Python integers (cross-multiplied, no Fraction objects);
5. Algorithm 1 in one pass over the SCCs, downstream first, in exact
   rationals, each SCC's share r rounded down to 40 significant bits so
   denominators stay bounded along chains of SCCs; then ϖ_i rounded down,
   ϑ_i up and η^x_i down to dyadic rationals of `ROUND_BITS` significant
   bits (more when λ_k is close to 1, `_bits`): (13), (14) and (19) still
   hold exactly, and the numbers the kernel multiplies stay small.

Floats only steer the search: the verdict is the integer proof of (26),
and the kernel rechecks everything a certificate carries.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from fractions import Fraction

import numpy as np

from ..errors import DesignError

__all__ = ["SparseDesign", "design_sparse", "MARGIN", "SIGMA_DENOMINATOR", "ROUND_BITS"]

MARGIN = 1e-6                 # λ_k = r(Γ_k)·(1 + MARGIN), rounded up
SIGMA_DENOMINATOR = 2 ** 30   # σ_i = m_i / 2^30
_SHARE_BITS = 40              # significant bits of each SCC's share r
ROUND_BITS = 20               # least significant bits of ϖ_i, ϑ_i and η^x_i (`_bits`)
_DUMMY = -60.0                # log-gain of the stand-in loop of a node with no positive in-edge
_TOL = 1e-11                  # float tolerance of Howard's improvement tests
_MAX_ROUNDS = 1000
_THIN = 1e-7                  # r(Γ_k) closer to 1 than this: left to the exact dense method


@dataclass(frozen=True)
class SparseDesign:
    """The result of `design_sparse`, per node in the input order.

    Attributes
    ----------
    nodes : tuple
        The node ids as given.
    scc : numpy.ndarray
        The SCC id of each node.
    order : tuple of int
        SCC ids, downstream first (those feeding no other SCC).
    lam : dict
        SCC id -> exact λ_k < 1.
    sigma : tuple of Fraction
        σ_i > 0 with γ_ij σ_j ≤ λ_k σ_i on every edge of an SCC (26).
    varpi, vartheta, eta_u, eta_x_max : tuple of Fraction or None
        Algorithm 1's parameters (φ_ij = 0 on every edge); None
        without a precision.
    rounds : int
        Howard's policy-improvement rounds.
    sweeps : int
        Sweeps of the longest-path fixed point.
    """

    nodes: tuple
    scc: object
    order: tuple
    lam: dict
    sigma: tuple
    varpi: tuple | None
    vartheta: tuple | None
    eta_u: tuple | None
    eta_x_max: tuple | None
    rounds: int
    sweeps: int

    def members(self):
        """Return SCC id -> node ids, in the input order."""
        out = {}
        for n, k in zip(self.nodes, self.scc.tolist()):
            out.setdefault(k, []).append(n)
        return out


def _log(x):
    return math.log(x.numerator) - math.log(x.denominator)


def _names(nodes, ids, most=8):
    ids = list(ids)
    shown = ", ".join(str(nodes[k]) for k in ids[:most])
    return shown + (f", … ({len(ids)} nodes)" if len(ids) > most else "")


def _sccs(n, src, tgt):
    """Return (count, label per node) of the SCCs."""
    from scipy.sparse import csr_matrix
    from scipy.sparse.csgraph import connected_components

    graph = csr_matrix((np.ones(len(src), dtype=np.int8), (src, tgt)), shape=(n, n))
    return connected_components(graph, directed=True, connection="strong")


def _first_per_node(mask, start, n_edges):
    """Return per node the first of its edges where `mask` holds."""
    idx = np.where(mask, np.arange(n_edges), n_edges)
    return np.minimum.reduceat(idx, start)


def _value(pi, pw):
    """Return (η, x) of a policy: x_i = pw_i − η_i + x_{π(i)}.

    The policy graph i -> π(i) has one cycle per weak component; η is the
    mean of pw on it. Cutting each cycle at its smallest node (a root with
    x = 0) leaves a forest, summed by pointer doubling in log2(n) gathers.
    """
    from scipy.sparse import csr_matrix
    from scipy.sparse.csgraph import connected_components

    n = len(pi)
    steps = max(1, int(n).bit_length() + 1)     # 2^steps > n
    jump = pi
    for _ in range(steps):
        jump = jump[jump]
    on_cycle = np.zeros(n, dtype=bool)
    on_cycle[jump] = True                       # the image of π^(2^steps): the cycles
    count, comp = connected_components(
        csr_matrix((np.ones(n, dtype=np.int8), (np.arange(n), pi)), shape=(n, n)),
        directed=True, connection="weak")
    cyc = np.flatnonzero(on_cycle)
    total = np.bincount(comp[cyc], weights=pw[cyc], minlength=count)
    length = np.bincount(comp[cyc], minlength=count)
    eta = (total / length)[comp]
    root = np.full(count, n, dtype=np.int64)
    np.minimum.at(root, comp[cyc], cyc)
    step = pw - eta
    step[root] = 0.0
    nxt = pi.copy()
    nxt[root] = root
    x = step
    for _ in range(steps):
        x = x + x[nxt]
        nxt = nxt[nxt]
    return eta, x, root, comp


def _toward_best(n, tgt, src, eta, label, policy):
    """Point every node at the best cycle of its SCC by a BFS in-tree.

    The multichain step of Howard's iteration, all at once: a node whose
    cycle mean is below its SCC's best takes the breadth-first path from
    a best node (a policy with a larger η), instead of gaining one hop of
    it per round.
    """
    from scipy.sparse import csr_matrix
    from scipy.sparse.csgraph import breadth_first_order

    top = np.full(label.max() + 1, -np.inf)
    np.maximum.at(top, label, eta)
    best = np.flatnonzero(eta >= top[label] - _TOL)
    rows = np.concatenate([src, np.full(len(best), n)])
    cols = np.concatenate([tgt, best])
    graph = csr_matrix((np.ones(len(rows), dtype=np.int8), (rows, cols)), shape=(n + 1, n + 1))
    _, pred = breadth_first_order(graph, n, directed=True, return_predecessors=True)
    pred = pred[:n]
    move = np.flatnonzero((pred >= 0) & (pred != n) & (eta < top[label] - _TOL))
    new = policy.copy()
    new[move] = np.searchsorted(tgt * n + src, move * n + pred[move])
    return new


def _howard(n, tgt, src, w, label):
    """Return (η, x, π, rounds): Howard's multichain policy iteration.

    Every node has an in-edge; edges are sorted by (target, source) and
    `label` is each node's SCC. At the end η_j ≤ η_i on every edge
    j -> i, and w_ij + x_j ≤ η_i + x_i where η_j = η_i, up to `_TOL`.
    """
    n_edges = len(tgt)
    start = np.searchsorted(tgt, np.arange(n))
    best = np.maximum.reduceat(w, start)
    policy = _first_per_node(w >= best[tgt], start, n_edges)
    for rounds in range(1, _MAX_ROUNDS + 1):
        pi, pw = src[policy], w[policy]
        eta, x, root, comp = _value(pi, pw)
        eta_src = eta[src]
        top = np.maximum.reduceat(eta_src, start)
        up = top > eta + _TOL
        val = np.where(eta_src >= eta[tgt] - _TOL, w + x[src] - eta[tgt], -np.inf)
        top2 = np.maximum.reduceat(val, start)
        better = ~up & (top2 > x + _TOL)
        if not up.any() and not better.any():
            return eta, x, pi, rounds
        if up.any():
            policy = _toward_best(n, tgt, src, eta, label, policy)
            continue
        new = policy.copy()
        if better.any():
            first = _first_per_node(val >= top2[tgt] - _TOL, start, n_edges)
            new[better] = first[better]
        policy = new
    raise DesignError(f"Howard's policy iteration did not settle in {_MAX_ROUNDS} rounds",
                      equation="(26)", fix="use --method dense, or report this network")


def _cycle_from(pi, start):
    """Return the policy cycle reached from `start`, as node ids."""
    seen, v = {}, start
    while v not in seen:
        seen[v] = len(seen)
        v = int(pi[v])
    cyc, u = [v], int(pi[v])
    while u != v:
        cyc.append(u)
        u = int(pi[u])
    return cyc


def _fail(nodes, members, cyc, a, b):
    """Raise the refusal of an SCC with r(Γ_k) >= 1, naming its cycle."""
    gains = [a[i] * b[cyc[(k + 1) % len(cyc)]] for k, i in enumerate(cyc)]
    product = math.prod(gains, start=Fraction(1))
    path = " <- ".join(str(nodes[i]) for i in cyc + cyc[:1])
    if product < 1:
        raise DesignError(f"the small-gain margin of the SCC {{{_names(nodes, members)}}} is "
                          f"too thin for the sparse method: r(Γ) is within {_THIN} of 1 near "
                          f"the cycle {path}, of gain product below 1", key=str(nodes[cyc[0]]),
                          value=product, equation="(26)", fix="use --method dense (exact), or "
                          "lower a gain on this cycle")
    raise DesignError(f"the small-gain condition fails in the SCC {{{_names(nodes, members)}}}: "
                      f"r(Γ) >= 1: the gain product of the critical cycle {path} "
                      f"({' * '.join(map(str, gains))}) is not below 1",
                      key=str(nodes[cyc[0]]), value=product, equation="(25)–(26)",
                      fix="reduce ρ_w or κ of a node on this cycle (or raise its α̲) until "
                      "the product of gains on every cycle is below 1")


def _lambda_above(r):
    """Return m / 10^d just above r, below 1."""
    target = min(r * (1 + MARGIN), r + (1 - r) / 2)
    digits = 9
    while 10.0 ** -digits > (1 - r) / 8 and digits < 15:
        digits += 1
    den = 10 ** digits
    return Fraction(math.ceil(target * den), den)


def _round_down(value, bits=_SHARE_BITS):
    """Return a dyadic rational ≤ value with `bits` bits."""
    e = bits - (value.numerator.bit_length() - value.denominator.bit_length())
    num, den = (value.numerator << e, value.denominator) if e >= 0 else \
        (value.numerator, value.denominator << -e)
    return Fraction(num // den, 1 << e) if e >= 0 else Fraction((num // den) << -e)


def _unique(keys):
    """Return the distinct integers of `keys`, sorted (as `np.unique`).

    A stable sort: `np.unique`'s default sort took 6.7 s on the 6·10⁶
    (target, source) keys of 10⁶ rooms, which come almost sorted; this
    takes 0.07 s.
    """
    keys = np.sort(keys, kind="stable")
    return keys[np.concatenate(([True], keys[1:] != keys[:-1]))] if len(keys) else keys


def _topological(count, lab_src, lab_tgt):
    """Return SCC ids, downstream first (Kahn's algorithm)."""
    cross = lab_src != lab_tgt
    pairs = _unique(lab_src[cross].astype(np.int64) * count + lab_tgt[cross])
    up, down = pairs // count, pairs % count
    outdeg = np.bincount(up, minlength=count)
    by_down = np.argsort(down, kind="stable")
    starts = np.searchsorted(down[by_down], np.arange(count + 1))
    preds = up[by_down].tolist()
    starts = starts.tolist()
    outdeg = outdeg.tolist()
    queue = [k for k in range(count) if outdeg[k] == 0]
    for k in queue:           # the list grows while it is read
        for p in preds[starts[k]:starts[k + 1]]:
            outdeg[p] -= 1
            if outdeg[p] == 0:
                queue.append(p)
    return queue


def design_sparse(nodes, edges, coefficients, *, precision=None, eta_u=None):
    """Design (26) and Algorithm 1 for a large network.

    Parameters
    ----------
    nodes : sequence
        Node ids (hashable, e.g. str), each once.
    edges : sequence of (target, slot, source)
        `source` influences `target` through internal-input `slot`.
    coefficients : mapping
        Node id -> `certify.check.gains.Coefficients`.
    precision : Fraction, optional
        The desired ϖ > 0; without it only (26) is designed.
    eta_u : mapping, optional
        Node id -> η^u_i (0 for a node not in it).

    Returns
    -------
    SparseDesign

    Raises
    ------
    DesignError
        When r(Γ_k) >= 1 in an SCC, naming a critical cycle and its gain
        product, or when (19) leaves no room for a state grid.
    """
    nodes = tuple(nodes)
    n = len(nodes)
    index = {v: k for k, v in enumerate(nodes)}
    if len(index) != n:
        raise DesignError("a node id is repeated", key="nodes")
    a, b = [], []                 # γ_ij = a_i · b_j, exactly
    for v in nodes:
        c = coefficients[v]
        if not (c.kappa < 1 and c.psi_lower > 0 and c.ell > 0):
            raise DesignError("κ < 1, ψ̲ > 0 and ℓ > 0 are needed for (22)", key=str(v),
                              value=f"κ = {c.kappa}, ψ̲ = {c.psi_lower}, ℓ = {c.ell}",
                              equation="(22)", fix="give gains with κ = c*r, c < 1, and "
                              "ψ̲, ℓ = c*r with c > 0")
        k, rho, ell, psi = c.kappa, c.rho_w, c.ell, c.psi_lower   # one Fraction each:
        a.append(Fraction(rho.numerator * k.denominator,            # ρ_w / (1 - κ)
                          rho.denominator * (k.denominator - k.numerator)))
        b.append(Fraction(ell.numerator * psi.denominator, ell.denominator * psi.numerator))
    try:
        tgt = np.fromiter((index[t] for t, _, _ in edges), dtype=np.int64, count=len(edges))
        src = np.fromiter((index[s] for _, _, s in edges), dtype=np.int64, count=len(edges))
    except KeyError as err:
        raise DesignError("an edge names an unknown node", key="edges",
                          value=str(err.args[0])) from None
    pair = _unique(tgt * n + src)               # one γ per (target, source)
    tgt, src = pair // n, pair % n              # sorted by target
    count, lab = _sccs(n, src, tgt)
    order = _topological(count, lab[src], lab[tgt])

    loga = np.array([_log(x) if x > 0 else -np.inf for x in a])
    logb = np.array([_log(x) for x in b])
    inner = (lab[src] == lab[tgt]) & (loga[tgt] > -np.inf)
    itgt, isrc = tgt[inner], src[inner]
    active = np.zeros(count, dtype=bool)
    active[lab[itgt]] = True                    # SCCs with a positive gain inside
    lam = {k: Fraction(1, 2) for k in range(count)}   # Γ_k = 0: any λ_k works
    sigma_num = [SIGMA_DENOMINATOR] * n         # σ = 1
    rounds = sweeps = 0
    if active.any():
        sub = np.flatnonzero(active[lab])       # nodes of active SCCs
        local = np.full(n, -1, dtype=np.int64)
        local[sub] = np.arange(len(sub))
        w = loga[itgt] + logb[isrc]
        lonely = np.setdiff1d(sub, itgt)        # no positive in-edge: a stand-in loop
        et = np.concatenate([local[itgt], local[lonely]])
        es = np.concatenate([local[isrc], local[lonely]])
        ew = np.concatenate([w, np.full(len(lonely), _DUMMY)])
        by = np.argsort(et * len(sub) + es)
        et, es, ew = et[by], es[by], ew[by]
        slab = lab[sub]
        eta, x, pi, rounds = _howard(len(sub), et, es, ew, slab)
        top = np.full(count, -np.inf)
        np.maximum.at(top, slab, eta)
        for k in np.flatnonzero(active).tolist():
            r = math.exp(top[k])
            if not r < 1 - _THIN:
                at = int(np.flatnonzero((slab == k) & (eta >= top[k] - _TOL))[0])
                members = sub[slab == k]
                _fail(nodes, members, [int(sub[v]) for v in _cycle_from(pi, at)], a, b)
            # r = 0 (every cycle crosses a zero gain) is the dense method's Γ_k = 0
            lam[k] = Fraction(1, 2) if top[k] < _DUMMY / 2 else _lambda_above(r)
        # the longest-path fixed point at λ' = sqrt(r λ) (λ/2 when r = 0), from
        # Howard's bias on the nodes that reach a critical cycle and 0 elsewhere
        loglam = np.array([_log(lam[k]) if active[k] else 0.0 for k in range(count)])
        shift = np.where(top < _DUMMY / 2, loglam - 1, (top + loglam) / 2)[slab][et]
        crit = eta >= top[slab] - _TOL
        low = np.full(count, np.inf)
        np.minimum.at(low, slab[crit], x[crit])
        x = np.where(crit, x - low[slab], 0.0)
        start = np.searchsorted(et, np.arange(len(sub)))
        for sweeps in range(1, 10 * len(sub) + 2):
            cand = np.maximum.reduceat(ew + x[es] - shift, start)
            grow = cand > x
            if not grow.any():
                break
            x = np.where(grow, cand, x)
        else:
            raise DesignError("the longest-path fixed point of (26) did not settle",
                              equation="(26)", fix="use --method dense, or report this network")
        low = np.full(count, np.inf)
        np.minimum.at(low, slab, x)
        x = x - low[slab]
        if x.max() > 600:
            raise DesignError("σ spans more than e^600 in an SCC: the sparse method's floats "
                              "cannot carry it", key="edges", equation="(26)",
                              fix="use --method dense")
        m = np.ceil(np.exp(x) * SIGMA_DENOMINATOR)
        for v, mv in zip(sub.tolist(), m.tolist()):
            sigma_num[v] = int(mv)
    _prove(nodes, lab, lam, sigma_num, a, b, itgt, isrc)
    sigma = tuple(Fraction(m, SIGMA_DENOMINATOR) for m in sigma_num)
    params = (None,) * 4 if precision is None else _algorithm1(
        nodes, lab, order, lam, sigma_num, coefficients, b, tgt, src, Fraction(precision),
        eta_u or {})
    return SparseDesign(nodes, lab, tuple(order), lam, sigma, *params, rounds, sweeps)


def _prove(nodes, lab, lam, m, a, b, itgt, isrc):
    """Prove γ_ij σ_j ≤ λ_k σ_i on every SCC edge, in integers.

    With γ_ij = a_i b_j, σ = m / D and λ_k = p/q, cross-multiplied:
    per target L_i = num(a_i)·q and R_i = p·m_i·den(a_i), per source
    L_j = num(b_j)·m_j and R_j = den(b_j); then L_i L_j ≤ R_i R_j.
    """
    for k, value in lam.items():
        if not 0 < value < 1:
            raise DesignError(f"internal error: λ = {value} for an SCC", equation="(26)")
    labs = lab.tolist()
    left_t, right_t, left_s, right_s = {}, {}, [], []
    for j in range(len(nodes)):
        left_s.append(b[j].numerator * m[j])
        right_s.append(b[j].denominator)
    for i in set(itgt.tolist()):
        p = lam[labs[i]]
        left_t[i] = a[i].numerator * p.denominator
        right_t[i] = p.numerator * m[i] * a[i].denominator
    for i, j in zip(itgt.tolist(), isrc.tolist()):
        if left_t[i] * left_s[j] > right_t[i] * right_s[j]:
            raise DesignError(f"internal error: (26) fails on {nodes[i]} <- {nodes[j]}",
                              key=str(nodes[i]), equation="(26)",
                              fix="use --method dense, or report this network")


def _bits(lam):
    """Return the significant bits of ϖ_i, ϑ_i and η^x_i in an SCC of λ_k.

    Rounding ϖ_i down and ϑ_i up, each by a relative 2^(1-bits) at most,
    costs (19) at most (1 + λ)·2^(1-bits)·(1-κ_i)ϖ_i of the slack
    (1 - λ)(1-κ_i)ϖ_i that (26) leaves it: the bits keep 63/64 of that.
    """
    need = math.ceil(64 * (1 + lam) / (1 - lam))   # 2^(bits-1) >= need
    return max(ROUND_BITS, 1 + (need - 1).bit_length())


def _floor(num, den, bits):
    """Return a dyadic Fraction <= num/den > 0, of `bits` significant bits."""
    e = bits - num.bit_length() + den.bit_length()
    return Fraction((num << e) // den, 1 << e) if e >= 0 else Fraction(num // (den << -e) << -e)


def _ceil(num, den, bits):
    """Return a dyadic Fraction >= num/den >= 0, of `bits` significant bits."""
    if num == 0:
        return Fraction(0)
    e = bits - num.bit_length() + den.bit_length()
    return Fraction(-(-(num << e) // den), 1 << e) if e >= 0 else \
        Fraction(-(-num // (den << -e)) << -e)


def _algorithm1(nodes, lab, order, lam, sigma_num, coefficients, ainv, tgt, src, precision,
                eta_u, rounded=True):
    """Run Algorithm 1 in one pass over the SCCs, downstream first.

    With `rounded`, each ϖ_i is rounded down, each ϑ_i up and each η^x_i
    down to a dyadic rational of `_bits` significant bits: every
    inequality Algorithm 1 establishes, (13), (14) and (19), still holds
    exactly, and the kernel's arithmetic on them stays small. If (19)
    then leaves no room at a node (a tight η^u), it runs again unrounded.
    `ainv` holds each node's α̲⁻¹ slope ℓ/ψ̲.
    """
    if precision <= 0:
        raise DesignError("the precision ϖ must be positive", key="--precision",
                          value=precision, equation="(13)", fix="e.g. --precision 4/5")
    n = len(nodes)
    coef = [coefficients[v] for v in nodes]
    labs = lab.tolist()
    by_lab = np.argsort(lab, kind="stable")
    lstart = np.searchsorted(lab[by_lab], np.arange(len(order) + 1)).tolist()
    members = by_lab.tolist()
    # in-edges by target (edges arrive sorted by target) and out-edges by source
    sl = src.tolist()
    istart = np.searchsorted(tgt, np.arange(n + 1)).tolist()
    by_src = np.argsort(src, kind="stable")
    ostart = np.searchsorted(src[by_src], np.arange(n + 1)).tolist()
    outs = tgt[by_src].tolist()
    varpi, vartheta, bits = [None] * n, [None] * n, [None] * n
    inv = [None] * n          # α̲⁻¹_j ϖ_j as (numerator, denominator), not reduced
    zero = Fraction(0)
    for k in order:
        mem = members[lstart[k]:lstart[k + 1]]
        r = precision * SIGMA_DENOMINATOR / max(sigma_num[i] for i in mem)
        for j in mem:   # j here feeds i downstream: ϖ_j ≤ α̲_j ϑ_i (φ_ij = 0)
            for i in outs[ostart[j]:ostart[j + 1]]:
                if labs[i] != k:
                    bound = vartheta[i] / (ainv[j] * Fraction(sigma_num[j], SIGMA_DENOMINATOR))
                    if bound < r:
                        r = bound
        if r <= 0:
            raise DesignError(f"Algorithm 1 leaves no precision to the SCC of {nodes[mem[0]]}",
                              key=str(nodes[mem[0]]), equation="(29)",
                              fix="raise --precision")
        r = _round_down(r)
        b = _bits(lam[k]) if rounded else None
        rn, rd = r.numerator, r.denominator * SIGMA_DENOMINATOR
        for i in mem:   # ϖ_i = σ_i r, rounded down
            varpi[i] = _floor(sigma_num[i] * rn, rd, b) if b else \
                Fraction(sigma_num[i] * rn, rd)
            bits[i] = b
            inv[i] = (ainv[i].numerator * varpi[i].numerator,
                      ainv[i].denominator * varpi[i].denominator)
        for i in mem:
            srcs = sl[istart[i]:istart[i + 1]]
            inside = [j for j in srcs if labs[j] == k]
            if inside:   # the largest α̲⁻¹_j ϖ_j, compared cross-multiplied
                top = inv[inside[0]]
                for j in inside[1:]:
                    if inv[j][0] * top[1] > top[0] * inv[j][1]:
                        top = inv[j]
                vartheta[i] = _ceil(*top, b) if b else Fraction(*top)
            elif srcs:
                need = max(ainv[j] for j in srcs) * precision
                g = coef[i]
                v = need if g.rho_w == 0 else min(
                    need, lam[k] * (1 - g.kappa) * varpi[i] / g.rho_w)
                vartheta[i] = _ceil(v.numerator, v.denominator, b) if b else v
            else:
                vartheta[i] = zero
    zero = Fraction(0)
    etau = tuple(x if type(x) is Fraction else Fraction(x) for x in
                 (eta_u.get(v, zero) for v in nodes))
    eta_x_max = []
    for i, g in enumerate(coef):
        # (19)'s slack (1-κ)ϖ - ρ_w ϑ - ρ_u η^u as num/den, in integers (not reduced)
        kd, v, t, u = g.kappa.denominator, varpi[i], vartheta[i], etau[i]
        rn, rd = g.rho_w.numerator * t.numerator, g.rho_w.denominator * t.denominator
        num = (kd - g.kappa.numerator) * v.numerator * rd - rn * kd * v.denominator
        den = kd * v.denominator * rd
        if u:
            un, ud = g.rho_u.numerator * u.numerator, g.rho_u.denominator * u.denominator
            num, den = num * ud - un * den, den * ud
        if num <= 0:
            if rounded:
                return _algorithm1(nodes, lab, order, lam, sigma_num, coefficients, ainv, tgt,
                                   src, precision, eta_u, rounded=False)
            slack = Fraction(num, den)
            raise DesignError(f"(19) leaves no room for a state grid at {nodes[i]}: "
                              f"(1-κ)ϖ - ρ_w ϑ - ρ_u η^u = {slack}", key=str(nodes[i]),
                              value=slack, equation="(19)", fix="lower --eta-u")
        num, den = num * g.gamma_hat.denominator, den * g.gamma_hat.numerator   # / γ̂
        eta_x_max.append(_floor(num, den, bits[i]) if bits[i] else Fraction(num, den))
    return tuple(varpi), tuple(vartheta), etau, tuple(eta_x_max)

"""Slacks of a certificate's obligations, for a human reader.

The kernel (``certify.check.obligations``) says whether each obligation
holds; it does not say by how much. This search-side module recomputes,
from the payload and the quotient, the margin of every quantitative
obligation (right side minus left side: negative means it fails), and
the edge gains γ_ij of (22) with the critical cycle of each SCC. It uses
the kernel's exact gain evaluation but decides nothing: the verdict is
the kernel's.
"""

from __future__ import annotations

from dataclasses import dataclass
from fractions import Fraction

from .check import gains
from .check.obligations import read_parameters

__all__ = ["Slack", "Family", "slacks", "edge_gains", "critical_cycles", "families",
           "node_slack", "scc_subject"]


@dataclass(frozen=True)
class Slack:
    """The margin of one obligation (None when it has no number)."""

    id: str
    kind: str
    subject: str
    value: Fraction | None
    what: str


@dataclass(frozen=True)
class Family:
    """One obligation kind: how many, how many fail, the tightest."""

    kind: str
    equation: str
    count: int
    failed: int
    unverified: int
    tightest: Slack | None


_CACHE = {}


def _memo(key, thunk):
    # Parameters are class-uniform: a 10^5-node quotient has few distinct
    # (gain, argument) pairs, so each is evaluated once. Keys are the trees
    # themselves (hashable tuples), never id(): an id is reused once a tree
    # is freed, and a cache keyed by it returns another network's value.
    if key not in _CACHE:
        if len(_CACHE) > 100_000:
            _CACHE.clear()
        _CACHE[key] = thunk()
    return _CACHE[key]


def _linear(cls, name):
    return _memo((cls.gains[name], "linear"), lambda: gains.linear(cls.gains[name]))


def _alpha_inv(cls, v):
    psi = _linear(cls, "psi_lower")
    if psi is None or psi <= 0:
        return None
    return _gain(cls, "ell", v / psi)


def _gain(cls, name, v):
    c = _linear(cls, name)   # the kernel reads gains c*r only
    return None if c is None else c * v


def edge_gains(quotient):
    """Return γ_ij = ρ_wi / ((1 − κ_i)·α̲_j) per quotient pair (i, j).

    A pair whose gains are not all linear (or κ_i ≥ 1) is left out.
    """
    out = {}
    for e in quotient.edges:
        ci, cj = quotient.nodes[e.target].cls, quotient.nodes[e.source].cls
        kappa, rho = _linear(ci, "kappa"), _linear(ci, "rho_w")
        psi, ell = _linear(cj, "psi_lower"), _linear(cj, "ell")
        if None in (kappa, rho, psi, ell) or kappa >= 1 or psi <= 0 or ell <= 0:
            continue
        out[(e.target, e.source)] = rho / ((1 - kappa) * (psi / ell))
    return out


def _inside(quotient, gamma):
    """Group the edge gains by SCC, keeping the edges inside one."""
    comps = quotient.sccs
    scc_of = {n: k for k, scc in enumerate(comps) for n in scc}   # ints: cheap to hash
    by_index = {}
    for (i, j), g in gamma.items():
        if scc_of[i] == scc_of[j]:
            by_index.setdefault(scc_of[i], {})[(i, j)] = g
    return {comps[k]: edges for k, edges in by_index.items()}


def critical_cycles(quotient, gamma=None, limit=64):
    """Return per SCC with a cycle its critical cycle and geometric mean.

    Parameters
    ----------
    quotient : Quotient
    gamma : dict, optional
        From `edge_gains`.
    limit : int
        SCCs larger than this are skipped (the search is cubic).

    Returns
    -------
    dict
        SCC tuple -> (cycle as a node tuple i0 <- i1 <- ..., mean as float).
    """
    import itertools
    import math

    import networkx as nx

    gamma = edge_gains(quotient) if gamma is None else gamma
    inside = _inside(quotient, gamma)
    out = {}
    for scc in quotient.sccs:
        edges = inside.get(scc, {})
        if not edges or len(scc) > limit:
            continue
        graph = nx.DiGraph(list(edges))   # i -> j: i is influenced by j
        best = None
        for cycle in itertools.islice(nx.simple_cycles(graph), 20_000):
            logs = [math.log(edges[(cycle[k], cycle[(k + 1) % len(cycle)])])
                    for k in range(len(cycle))]
            mean = math.exp(sum(logs) / len(logs))
            if best is None or mean > best[1] + 1e-12:
                best = (tuple(cycle), mean)
        if best is not None:
            out[scc] = best
    return out


def slacks(payload, quotient, params=None):
    """Return the margin of every quantitative obligation.

    Parameters
    ----------
    payload : dict
        A payload whose signature verified.
    quotient : Quotient
        The quotient of its network.
    params : Parameters, optional
        ``read_parameters(payload, quotient)``, when already read.

    Returns
    -------
    list of Slack
        For (19), (14), (13), (8), (26), the grid spans and (17).
    """
    params = read_parameters(payload, quotient) if params is None else params
    out = []

    def add(kind, subject, value, what):
        out.append(Slack(f"{kind}:{subject}", kind, subject, value, what))

    seen = set()
    for node in quotient.nodes.values():
        cls = node.cls
        if cls.name in seen:
            continue
        seen.add(cls.name)
        up = _linear(cls, "kappa")
        add("kappa_below_id", cls.name, None if up is None else 1 - up, "1 - slope of kappa")
    inverses = {}
    for name, p in params.nodes.items():
        cls = quotient.nodes[name].cls
        vals = [_gain(cls, "kappa", p["varpi"]), _gain(cls, "rho_w", p["vartheta"]),
                _gain(cls, "rho_u", p["eta_u"]), _gain(cls, "gamma_hat", p["eta_x_max"]),
                _gain(cls, "gamma_hat", p["eta_x"])]
        if None in vals:
            add("quantization", name, None, "a gain has no exact value")
        else:
            k, rw, ru, gmax, g = vals
            rhs = p["varpi"] - k - rw - ru
            # The claimed eta_x_max must meet (19) too; when it does, eta_x's margin shows.
            add("quantization", name, rhs - g if gmax <= rhs else rhs - gmax,
                "varpi - kappa(varpi) - rho_w(vartheta) - rho_u(eta_u) - gamma_hat(eta_x)")
        add("uniform_varpi", name, params.precision - p["varpi"], "varpi - varpi_i")
        span = min(hi - lo for lo, hi in cls.state_set)
        add("grid_span", name, span - p["eta_x"], "span(X) - eta_x")
        inverses[name] = _alpha_inv(cls, p["varpi"])
    for target, source in sorted({(e.target, e.source) for e in quotient.edges}):
        inv, p = inverses[source], params.nodes[target]
        add("compositional", f"{target}<-{source}",
            None if inv is None else p["vartheta"] - inv - p["phi"][source],
            "vartheta_i - alpha_lower^-1(varpi_j) - phi_ij")
    worst = None
    for node in quotient.nodes.values():
        inv = _alpha_inv(node.cls, params.precision)
        worst = inv if worst is None or inv is None else max(worst, inv)
    add("accuracy", "network", None if worst is None else params.epsilon - worst,
        "epsilon - alpha_lower^-1(varpi)")
    inside = _inside(quotient, edge_gains(quotient))
    for scc, lam, sigma in params.small_gain:
        margins = [lam * sigma[i] - g * sigma[j] for (i, j), g in inside.get(scc, {}).items()]
        add("small_gain", scc_subject(scc), min(margins + [1 - lam]),
            "min(1 - lambda, lambda*sigma_i - gamma_ij*sigma_j)")
    return out


def scc_subject(scc):
    """Return the subject of an SCC's (26) obligation, as the kernel names it.

    Its nodes joined by ``+`` up to 64 nodes; above, the first node and
    the count, so that an SCC of a million rooms has a short id.
    """
    return "+".join(scc) if len(scc) <= 64 else f"{scc[0]}+...({len(scc)} nodes)"


def families(verdict, margins):
    """Summarize the kernel's obligations by kind with the tightest slack.

    Parameters
    ----------
    verdict : certify.check.verify.Verdict
    margins : list of Slack
        From `slacks` (may be empty, e.g. when the signature failed).

    Returns
    -------
    list of Family
        In the kernel's order of kinds.
    """
    by_id = {m.id: m for m in margins}
    out = {}
    for ob in verdict.obligations:
        fam = out.setdefault(ob.kind, {"eq": ob.equation, "n": 0, "bad": 0, "unk": 0,
                                       "tight": None})
        fam["n"] += 1
        fam["bad"] += ob.holds is False
        fam["unk"] += ob.holds is None
        m = by_id.get(ob.id)
        if m is not None and m.value is not None and (
                fam["tight"] is None or m.value < fam["tight"].value):
            fam["tight"] = m
    return [Family(k, f["eq"], f["n"], f["bad"], f["unk"], f["tight"]) for k, f in out.items()]


def node_slack(margins):
    """Return each node's slacks over its node and edge obligations.

    Returns
    -------
    dict
        Node -> (smallest slack, its obligation id, every slack sorted);
        sorting nodes by the last entry ranks the tightest first and
        breaks ties by the next-smallest slack.
    """
    found = {}
    for m in margins:
        if m.value is None or m.kind not in ("quantization", "uniform_varpi", "grid_span",
                                             "compositional"):
            continue
        found.setdefault(m.subject.partition("<-")[0], []).append((m.value, m.id))
    return {n: (min(v)[0], min(v)[1], sorted(x for x, _ in v)) for n, v in found.items()}

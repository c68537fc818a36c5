"""The obligations a certificate must meet, discharged exactly.

Each obligation is one hypothesis of the paper's Theorems 2–4 for one
subject (a subsystem class, a quotient node, a quotient edge, an SCC or
the network), recomputed in `Fraction` from the embedded network and the
certificate's parameters. Nothing the certificate derives is trusted:
its ``obligations`` list is for humans and is never read here.

Why checking the quotient suffices: every cell of the infinite network
maps to the quotient node of its class, and every infinite edge j -> i to
the quotient edge between their nodes, with the same classes and the
same class-uniform parameters (``certify.check.network``). (14), (19)
and (26) depend on nothing else, so each infinite instance is one of the
finitely many checked here; α̲ = min_i α̲_i and ᾱ = max_i ψ̄_i are minima
and maxima over finitely many classes, so K∞ whenever each one is.

Gains are linear, c·r (`certify.check.gains`). Each obligation returns
its verdict and the exact numbers it rests on (``values``); the sentences
a human reads are written on the search side (``certify.explain``).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from fractions import Fraction

from . import interval, lyapunov
from .controller import internal_box
from .errors import FormatError
from .gains import coefficients, linear
from .network import GAIN_NAMES
from .rational import read_rational
from .reading import exact_keys, listing

__all__ = ["KINDS", "Obligation", "Parameters", "read_nodes", "read_parameters", "sccs",
           "undefined", "state_span", "discharge"]

# kind -> paper equation; exactly the table in docs/certificate.md.
KINDS = {
    "gain_kinf": "(16)–(18)",
    "kappa_below_id": "(17)",
    "gains_dominate_dynamics": "(16)–(18)",
    "grid_span": "Def. symbolic model",
    "quantization": "(19)",
    "compositional": "(14)",
    "uniform_alpha": "(12)",
    "uniform_varpi": "(13)",
    "accuracy": "(8)",
    "small_gain": "(26)",
}
_CLASS_KEYS = {"varpi", "vartheta", "eta_x", "eta_x_max", "eta_u", "phi"}
_ZERO = Fraction(0)
NOT_LINEAR = "not c*r"


@dataclass(frozen=True, slots=True)
class Obligation:
    """One discharged obligation: ``holds`` is True, False or None.

    ``values`` holds the exact numbers (and node names) the verdict rests
    on; ``reason`` is set only where numbers cannot say why (a gain that
    is not c·r, a map undefined on its sets, an unverifiable claim).
    """

    id: str
    kind: str
    equation: str
    holds: bool | None
    reason: str = ""
    values: dict = field(default_factory=dict)

    @property
    def subject(self):
        """Return what it is about: a class, node, edge, SCC or network."""
        return self.id.partition(":")[2]


@dataclass(frozen=True)
class Parameters:
    """The certificate's claimed numbers, read exactly."""

    precision: Fraction
    epsilon: Fraction
    nodes: dict            # quotient node -> {varpi, vartheta, eta_x, eta_x_max, eta_u, phi}
    small_gain: tuple      # (scc tuple, lambda, {node: sigma}) per entry


def _ob(kind, subject, holds, reason="", **values):
    return Obligation(f"{kind}:{subject}", kind, KINDS[kind], holds, reason, values)


def _keys(value, key, keys):
    return exact_keys(value, key, keys, error=FormatError, fix=f"give exactly {sorted(keys)}")


def read_nodes(value, quotient, optional=()):
    """Read the payload's ``parameters``: exact numbers per quotient node."""
    sources, nodes = quotient.in_neighbours(), {}
    for node, raw in _keys(value, "parameters", quotient.nodes).items():
        key = f"parameters.{node}"
        raw = exact_keys(raw, key, _CLASS_KEYS - set(optional), optional, error=FormatError,
                         fix=f"give exactly {sorted(_CLASS_KEYS)}")
        entry = {k: read_rational(raw[k], key=f"{key}.{k}") for k in sorted(set(raw) - {"phi"})}
        phi = _keys(raw["phi"], f"{key}.phi", sources[node])
        entry["phi"] = {j: read_rational(v, key=f"{key}.phi.{j}") for j, v in sorted(phi.items())}
        nodes[node] = entry
    return nodes


def read_parameters(payload, quotient):
    """Read the claimed parameters, matching them to the quotient.

    Parameters
    ----------
    payload : dict
        A ``certify/2`` payload.
    quotient : Quotient
        The quotient of its embedded network.

    Returns
    -------
    Parameters

    Raises
    ------
    FormatError
        If a number is not exact, or ``parameters`` or a ``phi`` does not
        list exactly the quotient's nodes or in-neighbours.
    """
    nodes = read_nodes(payload["parameters"], quotient)
    entries = listing(payload["small_gain"], "small_gain", len(quotient.nodes), "SCC entries",
                      FormatError)
    small_gain, seen = [], set()
    for k, raw in enumerate(entries):
        key = f"small_gain[{k}]"
        raw = _keys(raw, key, {"scc", "lambda", "sigma"})
        scc = raw["scc"]
        if not isinstance(scc, list) or not all(isinstance(n, str) for n in scc) \
                or len(set(scc)) != len(scc):
            raise FormatError("scc must be a list of distinct node names", key=f"{key}.scc")
        if tuple(sorted(scc)) in seen:   # a set: 10^5 one-node SCCs stay linear
            raise FormatError("two entries for the same SCC", key=f"{key}.scc", value=scc)
        seen.add(tuple(sorted(scc)))
        sigma = _keys(raw["sigma"], f"{key}.sigma", scc)
        small_gain.append((tuple(sorted(scc)), read_rational(raw["lambda"], key=f"{key}.lambda"),
                           {n: read_rational(v, key=f"{key}.sigma.{n}") for n, v in sigma.items()}))
    return Parameters(read_rational(payload["precision"], key="precision"),
                      read_rational(payload["epsilon"], key="epsilon"), nodes, tuple(small_gain))


def sccs(quotient):
    """Return the SCCs of the quotient as sorted tuples (Kosaraju).

    Iterative, so a large quotient cannot exhaust the recursion limit.
    """
    succ, pred = {n: [] for n in quotient.nodes}, {n: [] for n in quotient.nodes}
    for e in quotient.edges:
        succ[e.source].append(e.target)
        pred[e.target].append(e.source)
    order, seen = [], set()
    for root in quotient.nodes:   # post-order of a depth-first search along the edges
        stack = [] if root in seen else [(root, iter(succ[root]))]
        seen.add(root)
        while stack:
            nxt = next((m for m in stack[-1][1] if m not in seen), None)
            if nxt is None:
                order.append(stack.pop()[0])
            else:
                seen.add(nxt)
                stack.append((nxt, iter(succ[nxt])))
    comp = {}
    for root in reversed(order):   # what reaches each root, against the edges
        todo = [] if root in comp else [root]
        comp.setdefault(root, root)
        while todo:
            for m in pred[todo.pop()]:
                if m not in comp:
                    comp[m] = root
                    todo.append(m)
    groups = {}
    for n, root in comp.items():
        groups.setdefault(root, []).append(n)
    return sorted(tuple(sorted(g)) for g in groups.values())


def _gain_kinf(cls, coef, bad):
    if coef is None:
        return _ob("gain_kinf", cls.name, False, NOT_LINEAR, gain=bad)
    zero_ok = {"rho_w": not cls.internal, "rho_u": not cls.inputs}
    vals = {g: getattr(coef, g) for g in GAIN_NAMES}
    low = [g for g, c in vals.items() if not (c > 0 or c == 0 and zero_ok.get(g))]
    return _ob("gain_kinf", cls.name, not low, **vals, **({"gain": low[0]} if low else {}))


def _wbox(boxes, name):
    w = boxes.get(name)   # an error if an in-neighbour's h is undefined on its state set
    return None if isinstance(w, ZeroDivisionError) else w


def _alpha_inv(cls):
    """Return c with α̲⁻¹(v) = c·v, or None (ψ̲ or ℓ not c·r with c > 0)."""
    psi, ell = linear(cls.gains["psi_lower"]), linear(cls.gains["ell"])
    return ell / psi if psi is not None and ell is not None and psi > 0 and ell > 0 else None


def undefined(node, quotient):
    """Return what of f and h is undefined on X × U × W of a node, or None.

    W is the node's internal-input box; a divisor whose interval
    enclosure over the box contains 0 counts as undefined.
    """
    cls, todo = node.cls, [*node.cls.dynamics, *node.cls.output_map, *(
        t for slot in quotient.slot_sources(node.name) for s in slot
        for t in quotient.nodes[s].cls.output_map)]
    while todo and todo[-1][0] != "div":   # no division: defined everywhere, no boxes needed
        t = todo.pop()
        todo += [a for a in (t[2] if t[0] == "call" else t[1:]) if isinstance(a, tuple)]
    if not todo:
        return None
    rows = list(zip(cls.outputs, cls.output_map)) + [(f"{x}+", t) for x, t in
                                                      zip(cls.states, cls.dynamics)]
    try:
        box = interval.class_box(cls, internal_box(quotient, node.name))
    except ZeroDivisionError:
        return "the output map of an in-neighbour is undefined on its safe set"
    for text, tree in rows:
        try:
            interval.enclose(tree, box)
        except ZeroDivisionError:
            return f"{text} is undefined on X x U x W (a divisor's enclosure contains 0)"
    return None


def state_span(cls):
    """Return span(X_i): the narrowest side of the state box."""
    return min(hi - lo for lo, hi in cls.state_set)


def _grid_span(node, cls, p, quotient):
    bad_f = undefined(quotient.nodes[node], quotient)
    if bad_f:   # the symbolic model needs f on every cell of X
        return _ob("grid_span", node, False, bad_f)
    ex, eu, sx, su = p["eta_x"], p["eta_u"], state_span(cls), min(
        (hi - lo for lo, hi in interval.input_hull(cls)), default=_ZERO)
    ok = 0 < ex <= sx and 0 <= eu <= su and all(v >= 0 for v in p["phi"].values())
    return _ob("grid_span", node, ok, eta_x=ex, span_x=sx, eta_u=eu, span_u=su,
               **{f"phi {j}": v for j, v in p["phi"].items()})


def _quantization(node, coef, p):
    vp, vt, eu, ex, exm = (p[k] for k in ("varpi", "vartheta", "eta_u", "eta_x", "eta_x_max"))
    if vt < 0:   # rho_w is defined on r >= 0
        return _ob("quantization", node, False, vartheta=vt)
    k, rw, ru = coef.kappa * vp, coef.rho_w * vt, coef.rho_u * eu
    g, gmax, rhs = coef.gamma_hat * ex, coef.gamma_hat * exm, vp - k - rw - ru
    return _ob("quantization", node, g <= rhs and gmax <= rhs, gamma_hat=g, rhs=rhs, varpi=vp,
               kappa=k, rho_w=rw, rho_u=ru, eta_x_max=exm, gamma_hat_max=gmax)


def _compositional(target, source, inverse, pi):
    subject = f"{target}<-{source}"
    if inverse is None:
        return _ob("compositional", subject, False, NOT_LINEAR, node=source)
    phi, vt = pi["phi"][source], pi["vartheta"]
    return _ob("compositional", subject, inverse + phi <= vt, alpha_inv=inverse, phi=phi,
               lhs=inverse + phi, vartheta=vt)


def _accuracy(alphas, params):
    if None in alphas.values():
        return _ob("accuracy", "network", False, NOT_LINEAR,
                   cls=min(n for n, a in alphas.items() if a is None))
    worst = max(alphas.values()) * params.precision
    return _ob("accuracy", "network", params.epsilon >= worst, epsilon=params.epsilon,
               alpha_inv=worst, varpi=params.precision,
               **{f"class {n}": a * params.precision for n, a in sorted(alphas.items())})


def _small_gain(scc, lam, sigma, pairs, facts, alphas, quotient):
    subject = "+".join(scc)
    if not 0 < lam < 1:
        return _ob("small_gain", subject, False, **{"lambda": lam})
    low = [n for n in scc if sigma[n] <= 0]
    if low:
        return _ob("small_gain", subject, False, node=low[0], sigma=sigma[low[0]])
    tight = {}
    for i, j in pairs:
        ci, aj = facts[quotient.nodes[i].cls.name][1], alphas[quotient.nodes[j].cls.name]
        if ci is None or aj is None:   # (22) needs linear kappa, rho_w, psi_lower and ell
            return _ob("small_gain", subject, False, NOT_LINEAR, edge=f"{i}<-{j}")
        if ci.kappa >= 1:
            return _ob("small_gain", subject, False, node=i, kappa=ci.kappa)
        # γ_ij = ρ_w/((1-κ_i)·α̲_j) and α̲_j = r/alpha_inv_j
        gamma = ci.rho_w * aj / (1 - ci.kappa)
        vals = {"edge": f"{i}<-{j}", "gamma": gamma, "sigma_j": sigma[j], "lhs": gamma * sigma[j],
                "lambda": lam, "sigma_i": sigma[i], "rhs": lam * sigma[i]}
        if vals["lhs"] > vals["rhs"]:
            return _ob("small_gain", subject, False, **vals)
        if not tight or vals["rhs"] - vals["lhs"] < tight["rhs"] - tight["lhs"]:
            tight = vals
    return _ob("small_gain", subject, True, edges=len(pairs), **{"lambda": lam, **tight})


def discharge(payload, quotient, params=None):
    """Discharge every obligation of a payload on its quotient.

    Parameters
    ----------
    payload : dict
        A ``certify/2`` payload (already read and shape-checked).
    quotient : Quotient
        The quotient of its embedded network.
    params : Parameters, optional
        The payload's parameters, if already read.

    Returns
    -------
    tuple of Obligation
        In the order of `KINDS`, then by subject.

    Raises
    ------
    FormatError
        From `read_parameters`.
    """
    params = params or read_parameters(payload, quotient)
    classes = {node.cls.name: node.cls for node in quotient.nodes.values()}
    # class name -> (class, Coefficients or None, first gain not c*r)
    facts = {name: (cls, *coefficients(cls)) for name, cls in classes.items()}
    alphas = {name: _alpha_inv(f[0]) for name, f in facts.items()}
    obs, boxes = [], interval.internal_boxes(quotient)
    for name in sorted(facts):
        cls, coef, bad = facts[name]
        obs.append(_gain_kinf(cls, coef, bad))
        if coef is None:
            obs += [_ob(k, name, False, NOT_LINEAR, gain=bad)
                    for k in ("kappa_below_id", "gains_dominate_dynamics", "uniform_alpha")]
            continue
        obs += [_ob("kappa_below_id", name, coef.kappa < 1, kappa=coef.kappa),
                *lyapunov.prove(cls, coef, _wbox(boxes, name)),
                _ob("uniform_alpha", name, coef.psi_lower > 0 and coef.ell > 0
                    and coef.psi_upper > 0, psi_lower=coef.psi_lower, ell=coef.ell,
                    psi_upper=coef.psi_upper, classes=len(facts))]
    for node, p in params.nodes.items():
        cls = quotient.nodes[node].cls
        coef = facts[cls.name][1]
        obs.append(_grid_span(node, cls, p, quotient))
        obs.append(_quantization(node, coef, p) if coef else
                   _ob("quantization", node, False, NOT_LINEAR, gain=facts[cls.name][2]))
        obs.append(_ob("uniform_varpi", node, 0 < p["varpi"] <= params.precision,
                       varpi_i=p["varpi"], varpi=params.precision))
    pairs = sorted({(e.target, e.source) for e in quotient.edges})
    inverses = {j: None if alphas[quotient.nodes[j].cls.name] is None
                else alphas[quotient.nodes[j].cls.name] * p["varpi"]
                for j, p in params.nodes.items()}
    for target, source in pairs:
        obs.append(_compositional(target, source, inverses[source], params.nodes[target]))
    obs.append(_accuracy(alphas, params))
    truth = sccs(quotient)
    scc_of = {n: scc for scc in truth for n in scc}
    inside = {scc: [] for scc in truth}   # the edges of (26): both ends in one SCC
    for i, j in pairs:
        if scc_of[i] == scc_of[j]:
            inside[scc_of[i]].append((i, j))
    claimed = {scc: (lam, sigma) for scc, lam, sigma in params.small_gain}
    for scc in truth:
        if scc in claimed:
            obs.append(_small_gain(scc, *claimed[scc], inside[scc], facts, alphas, quotient))
        else:
            obs.append(_ob("small_gain", "+".join(scc), False, "no small_gain entry"))
    for scc in claimed:
        if not scc or scc_of.get(scc[0]) != scc:
            obs.append(_ob("small_gain", "+".join(scc), False, "not an SCC of the quotient"))
    order = list(KINDS)
    return tuple(sorted(obs, key=lambda o: (order.index(o.kind), o.id)))

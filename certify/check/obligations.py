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

A sign is read off the numerator (``x.numerator > 0``: a Fraction's
denominator is positive), 14 times faster than ``x > 0`` through
Fraction's comparison protocol, and done some 20 times per node.

Gains are linear, c·r (`certify.check.gains`). Each obligation returns
its verdict and the exact numbers it rests on (``values``); the sentences
a human reads are written on the search side (``certify.explain``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from fractions import Fraction
from itertools import chain
from typing import NamedTuple

from . import expr, interval, lyapunov, tables
from .controller import internal_box
from .errors import FormatError
from .gains import Coefficients, coefficients, linear
from .network import GAIN_NAMES, INF_NORM
from .rational import read_rational
from .reading import exact_keys, listing

__all__ = ["KINDS", "Obligation", "Parameters", "read_nodes", "read_parameters",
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


class Obligation(NamedTuple):
    """One discharged obligation: ``holds`` is True, False or None.

    ``values`` holds the exact numbers (and node names) the verdict rests
    on; ``reason`` is set only where numbers cannot say why (a gain that
    is not c·r, a map undefined on its sets, an unverifiable claim). An
    immutable tuple, built in C: a million rooms make 13 million of them.
    """

    id: str
    kind: str
    equation: str
    holds: bool | None
    reason: str = ""
    values: dict = {}   # read only, as every field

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
    sources, nodes, seen = quotient.in_neighbours(), {}, {}
    required, fix = _CLASS_KEYS - set(optional), f"give exactly {sorted(_CLASS_KEYS)}"

    def num(text, key):   # a million rows repeat few numbers: share one Fraction each
        if isinstance(text, str) and text not in seen:
            seen[text] = read_rational(text, key=key)
        return seen[text] if isinstance(text, str) else read_rational(text, key=key)
    for node, raw in _keys(value, "parameters", quotient.nodes).items():
        key = f"parameters.{node}"
        raw = exact_keys(raw, key, required, optional, error=FormatError, fix=fix)
        nodes[node] = {k: num(raw[k], f"{key}.{k}") for k in sorted(set(raw) - {"phi"})}
        phi = _keys(raw["phi"], f"{key}.phi", sources[node])
        nodes[node]["phi"] = {j: num(v, f"{key}.phi.{j}") for j, v in sorted(phi.items())}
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


def _gain_kinf(cls, coef, bad, name=None):
    name = name or cls.name
    if coef is None:
        return _ob("gain_kinf", name, False, NOT_LINEAR, gain=bad)
    zero_ok = {"rho_w": not cls.internal, "rho_u": not cls.inputs}
    vals = {g: getattr(coef, g) for g in GAIN_NAMES}
    low = [g for g, c in vals.items() if not (c.numerator > 0 or c == 0 and zero_ok.get(g))]
    return _ob("gain_kinf", name, not low, **vals, **({"gain": low[0]} if low else {}))


def _form(t, names, params):
    """Return {(name or None, parameter or None): c} of a tree, or None.

    The tree must be a sum of c·v·p terms: affine in `names` with
    coefficients affine in `params`. Each table row's parameters then
    give its coefficients by one dot product, without binding a tree.
    """
    if t[0] in ("num", "var"):
        m = (None, None) if t[0] == "num" else (t[1], None) if t[1] in names else \
            (None, t[1]) if t[1] in params else None
        return None if m is None else {m: Fraction(1) if t[0] == "var" else t[1]}
    a, b = (_form(x, names, params) if isinstance(x, tuple) else None for x in (t + (0, 0))[1:3])
    if a is None or t[0] not in ("neg", "add", "sub", "mul", "div") or t[0] != "neg" and b is None:
        return None
    if t[0] in ("mul", "div"):   # by a nonzero constant, or two factors of different kinds
        b = {k: 1 / c for k, c in b.items()} if t[0] == "div" and set(b) == {(None, None)} and \
            b[None, None] else b if t[0] == "mul" else None
        out = {}
        for (v, p), c in ({} if b is None else a).items():
            for (w, q), d in b.items():
                if v and w or (v or w) and (p and q or "?" in (p, q)):   # not c·v·p
                    return None
                m = (v or w, "?" if p and q else p or q)   # "?": a constant we never need
                out[m] = out.get(m, 0) + c * d
        return None if b is None else out
    out = dict(a) if t[0] != "neg" else {}
    for k, c in (a if t[0] == "neg" else b).items():
        out[k] = out.get(k, 0) + (c if t[0] == "add" else -c)
    return out


def _row(forms, values, cache):
    """Return a table row's Coefficients, its parameters as integers and their denominator.

    Rows repeat few gains: `cache` keeps one Fraction per (numerator, denominator).
    """
    d = math.lcm(*(v.denominator for v in values))
    nums, e = [v.numerator * (d // v.denominator) for v in values], forms[2]
    return Coefficients(*(f[0] if f[1] is None else _fraction(_scaled(f, nums, d, e), e * d, cache)
                          for f in map(forms[1].get, GAIN_NAMES))), nums, d


def _fraction(n, d, cache):
    if (n, d) not in cache:   # at most three per row: memory stays linear
        cache[n, d] = Fraction(n, d)
    return cache[n, d]


def _scaled(form, nums, d, lcm):
    """Return a form's value times lcm·d, an integer (lcm: a multiple of its e)."""
    e, terms = form
    return int(e * lcm * d) if terms is None else \
        lcm // e * sum(c * (d if i is None else nums[i]) for i, c in terms)


def _forms(cls, cache):
    """Return a parametric class's forms, or None where binding is needed (once per class)."""
    if cls.name not in cache:   # class names are unique in a network
        cache[cls.name] = cls.parameters and _make_forms(cls)
    return cache[cls.name]


def _make_forms(cls):
    names, par = cls.states + cls.inputs + cls.internal, cls.parameters
    rows = [(x, _form(t, names, par)) for x, t in zip(cls.states, cls.dynamics)] + \
        [(o, _form(t, cls.states, par)) for o, t in zip(cls.outputs, cls.output_map)]
    gains = {g: _form(t, ("r",), par) for g, t in cls.gains.items()}
    if cls.lyapunov != INF_NORM or any(f is None for _, f in rows) or \
            any(not f or any(v is None for v, _ in f) for f in gains.values()):
        return None

    def group(f):   # {v: (e, [(parameter index or None, integer c·e)])}
        out = {}
        for (v, p), c in f.items():
            out.setdefault(v, []).append((p, c))
        return {v: (sum(c for _, c in t), None) if {p for p, _ in t} == {None} else (
            e := math.lcm(*(c.denominator for _, c in t)), [
                (None if p is None else par.index(p), int(c * e)) for p, c in t])
            for v, t in out.items() if v}   # (c, None): a coefficient without parameters
    rows, gains = [(x, group(f)) for x, f in rows], {g: group(f)["r"] for g, f in gains.items()}
    return rows, gains, math.lcm(*(e if t else e.denominator for e, t in chain(
        gains.values(), *(f.values() for _, f in rows))))   # a denominator for them all


def _facts(node, W, classes, cache):
    """Return the class obligations of a node's class, its coefficients and the gain not c·r.

    A parametric class whose trees are `_form`s is evaluated per row; it
    proves (16)–(18) as `lyapunov.prove` does for V the ∞-norm: for
    affine f and h every derivative is a coefficient, so the interval
    bound of each is its absolute value.
    """
    name, cls = node.label or node.base.name, node.base
    forms = node.values and _forms(cls, cache)
    if forms:
        (coef, nums, d), bad = _row(forms, node.values, cache), None
    else:
        cls = node.cls
        coef, bad = coefficients(cls)
    obs = [_gain_kinf(cls, coef, bad, name)]
    if coef is None:
        return obs + [_ob(k, name, False, NOT_LINEAR, gain=bad)
                      for k in ("kappa_below_id", "gains_dominate_dynamics", "uniform_alpha")], \
            None, bad
    # a parametric class's needs: sums of its |coefficients|, integers over lcm·d (W: True)
    needs = forms and W is not None and lyapunov._needs(cls, {x: {v: abs(_scaled(
        t, nums, d, forms[2])) for v, t in f.items()} for x, f in forms[0]}, None, forms[2] * d)
    proof = lyapunov.prove(cls, coef, W, needs, name)
    return obs + [_ob("kappa_below_id", name, coef.kappa < 1, kappa=coef.kappa), *proof,
                  _ob("uniform_alpha", name, min(coef.psi_lower.numerator, coef.ell.numerator,
                      coef.psi_upper.numerator) > 0, psi_lower=coef.psi_lower, ell=coef.ell,
                      psi_upper=coef.psi_upper, classes=classes)], coef, None


def _alpha_inv(coef, node):
    """Return c with α̲⁻¹(v) = c·v, or None (ψ̲ or ℓ not c·r with c > 0).

    From the class's coefficients, or if some gain is not c·r from its
    ψ̲ and ℓ alone.
    """
    psi, ell = (coef.psi_lower, coef.ell) if coef else map(linear, (
        node.cls.gains["psi_lower"], node.cls.gains["ell"]))
    return ell / psi if psi is not None and ell is not None and psi.numerator > 0 and \
        ell.numerator > 0 else None


def undefined(node, quotient):
    """Return what of f and h is undefined on X × U × W of a node, or None.

    W is the node's internal-input box; a divisor whose interval
    enclosure over the box contains 0 counts as undefined.
    """
    if not any(map(_division, (node.base.dynamics, node.base.output_map, *(
            quotient.nodes[s].base.output_map for slot in quotient.slot_sources(node.name)
            for s in slot)))):   # no division: defined everywhere, no boxes needed
        return None
    cls = node.cls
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


def _division(trees):
    """Tell whether trees hold a division."""
    todo = list(trees)
    while todo and todo[-1][0] != "div":
        t = todo.pop()
        todo += [a for a in (t[2] if t[0] == "call" else t[1:]) if isinstance(a, tuple)]
    return bool(todo)


def state_span(cls):
    """Return span(X_i): the narrowest side of the state box."""
    return min(hi - lo for lo, hi in cls.state_set)


def _grid_span(node, nd, p, quotient, divides, spans):
    """Check the grids fit X and U; `spans` caches them per class whose sets bind no parameter."""
    if divides and (why := undefined(nd, quotient)):   # the model needs f on every cell of X
        return _ob("grid_span", node, False, why)
    c = replace(nd.base, **tables.sets(nd.base, nd.values)) if nd.base.named_sets else nd.base
    if c is not nd.base or c.name not in spans:   # a row's own sets, bound alone, each time
        spans[c.name] = state_span(c), min(
            (hi - lo for lo, hi in interval.input_hull(c)), default=_ZERO)
    ex, eu, (sx, su) = p["eta_x"], p["eta_u"], spans[nd.base.name]
    ok = ex.numerator > 0 and ex <= sx and eu.numerator >= 0 and eu <= su and \
        all(v.numerator >= 0 for v in p["phi"].values())
    return _ob("grid_span", node, ok, eta_x=ex, span_x=sx, eta_u=eu, span_u=su,
               **{f"phi {j}": v for j, v in p["phi"].items()})


def _mul(a, b):
    """Return a·b, skipping the Fraction product when a factor is 1 (common, and costly)."""
    return b if a == 1 else a if b == 1 else a * b


def _quantization(node, coef, p):
    vp, vt, eu, ex, exm = (p[k] for k in ("varpi", "vartheta", "eta_u", "eta_x", "eta_x_max"))
    if vt.numerator < 0:   # rho_w is defined on r >= 0
        return _ob("quantization", node, False, vartheta=vt)
    k, rw, ru = _mul(coef.kappa, vp), _mul(coef.rho_w, vt), _mul(coef.rho_u, eu)
    g, gmax, rhs = _mul(coef.gamma_hat, ex), _mul(coef.gamma_hat, exm), vp - k - rw - ru
    return _ob("quantization", node, g <= rhs and gmax <= rhs, gamma_hat=g, rhs=rhs, varpi=vp,
               kappa=k, rho_w=rw, rho_u=ru, eta_x_max=exm, gamma_hat_max=gmax)


def _compositional(target, source, inverse, pi):
    subject = f"{target}<-{source}"
    if inverse is None:
        return _ob("compositional", subject, False, NOT_LINEAR, node=source)
    phi, vt = pi["phi"][source], pi["vartheta"]
    lhs = inverse + phi if phi else inverse   # φ_ij = 0 in most designs: no Fraction sum
    return _ob("compositional", subject, lhs <= vt, alpha_inv=inverse, phi=phi, lhs=lhs,
               vartheta=vt)


def _accuracy(alphas, params):
    if any(a is None for a in alphas.values()):   # not `None in`: that calls Fraction.__eq__
        return _ob("accuracy", "network", False, NOT_LINEAR,
                   cls=min(n for n, a in alphas.items() if a is None))
    worst = max(alphas.values()) * params.precision
    shown = sorted(alphas) if len(alphas) <= 64 else [max(alphas, key=alphas.get)]
    return _ob("accuracy", "network", params.epsilon >= worst, epsilon=params.epsilon,
               alpha_inv=worst, varpi=params.precision,
               **{f"class {n}": alphas[n] * params.precision for n in shown})


def _sg_end(st):
    """Return the obligation (26) of an SCC once its inside edges are seen."""
    return st if isinstance(st, Obligation) else _ob(
        "small_gain", st[0], True, edges=st[4], **{"lambda": st[1], **st[3]})


def _sg_start(scc, lam, sigma):
    """Return the failing obligation of an SCC entry, or its running state."""
    subject = "+".join(scc) if len(scc) <= 64 else f"{scc[0]}+...({len(scc)} nodes)"
    if not 0 < lam < 1:
        return _ob("small_gain", subject, False, **{"lambda": lam})
    if low := [n for n in scc if sigma[n].numerator <= 0]:
        return _ob("small_gain", subject, False, node=low[0], sigma=sigma[low[0]])
    return [subject, lam, sigma, {}, 0, None]


def _target_gain(state, i, sources, facts, quotient):
    """Check (26) on a target's edges inside its SCC; return a failing obligation or None.

    γ_ij σ_j = a_i·(b_j σ_j) with a_i = ρ_w/(1-κ_i) and b_j = ℓ_j/ψ̲_j, so the
    edges into i hold iff the source of largest b_j σ_j does: one product per
    target, and that edge is also i's tightest.
    """
    subject, lam, sigma, tight, _, least = state
    (ci, _, _, a), b = facts[_label(quotient.nodes[i])], {
        j: facts[_label(quotient.nodes[j])][2] for j in sources}
    # (22) needs linear kappa, rho_w, psi_lower and ell (`is`: `None in` calls Fraction.__eq__)
    if ci is None or any(v is None for v in b.values()):
        j = next(j for j in sources if ci is None or b[j] is None)
        return _ob("small_gain", subject, False, NOT_LINEAR, edge=f"{i}<-{j}")
    if ci.kappa >= 1:
        return _ob("small_gain", subject, False, node=i, kappa=ci.kappa)
    j = max(sources, key=lambda j: _mul(b[j], sigma[j]))   # the first of the largest
    gamma = _mul(a, b[j])
    lhs, rhs = _mul(gamma, sigma[j]), _mul(lam, sigma[i])
    state[4] += len(sources)
    if least is None or rhs - lhs < least:
        vals = {"edge": f"{i}<-{j}", "gamma": gamma, "sigma_j": sigma[j], "lhs": lhs,
                "lambda": lam, "sigma_i": sigma[i], "rhs": rhs}
        if lhs > rhs:
            return _ob("small_gain", subject, False, **vals)
        state[3], state[5] = vals, rhs - lhs
    return None


def _label(node):
    return node.label or node.base.name


def _boxes(quotient, cache, divides):
    """Return {class: W} as `interval.internal_boxes`, binding no table row.

    A parametric class proven by its forms needs only to know that W
    exists (True): its derivatives do not depend on W, and without a
    division in any class W exists. W is None where an in-neighbour's
    output map is undefined on its state set.
    """
    out, ranges, plain = {}, {}, {}

    def image(s):
        n = quotient.nodes[s]
        if n.base.name not in plain:   # class names are unique in a network
            plain[n.base.name] = not n.base.named_sets and not set(n.base.parameters) & \
                set().union(*map(expr.free_names, n.base.output_map))
        key = n.base.name if plain[n.base.name] else _label(n)
        if key not in ranges:
            c = n.base if plain[n.base.name] else n.cls
            ranges[key] = [interval.enclose(t, dict(zip(c.states, c.state_set)))
                           for t in c.output_map]
        return ranges[key]
    for name, node in quotient.nodes.items():
        c = _label(node)
        if c in out and out[c] is None:   # an in-neighbour's h is undefined on its state set
            continue
        if not divides and node.values and _forms(node.base, cache):   # W exists: h has no
            out[c] = True                                               # division anywhere
            continue
        try:
            ivs = interval.slot_hulls(quotient, name, image)
        except ZeroDivisionError:
            out[c] = None
            continue
        out[c] = True if node.values and _forms(node.base, cache) else \
            tuple(map(interval.hull, out.get(c, ivs), ivs))
    return out


LIST_ALL = 4096   # quotient nodes up to which every obligation is listed


class Listing(tuple):
    """The obligations listed, and ``counts``: kind -> how many were checked.

    Up to `LIST_ALL` quotient nodes every obligation is listed; above,
    only those that fail or are unverified, and those an `offer` chose
    among the ones that hold (``certify check`` keeps the tightest,
    ``certify.listing``): which to show is for humans, not a verdict.
    """

    counts: dict


def _listing(obs, every, offer):
    counts, kept, see = {}, [], offer is not None and offer.offer   # bound once: 10^7 calls
    for o in obs:
        counts[o.kind] = counts.get(o.kind, 0) + 1
        if every or o.holds is not True:
            kept.append(o)
        elif see:
            see(o)
    order = list(KINDS)
    out = Listing(sorted(kept + (offer.chosen() if offer is not None and not every else []),
                         key=lambda o: (order.index(o.kind), o.id) if o.kind in KINDS
                         else (len(order), "")))   # others (optimality's) in their own order
    out.counts = counts
    return out


def discharge(payload, quotient, params=None, more=(), offer=None, part=None):
    """Discharge every obligation of a payload on its quotient.

    Parameters
    ----------
    payload : dict
        A ``certify/2`` payload (already read and shape-checked).
    quotient : Quotient
        The quotient of its embedded network.
    params : Parameters, optional
        The payload's parameters, if already read.
    more : iterable of Obligation
        Further obligations to list and count with these (optimality's).
    offer : object, optional
        Above `LIST_ALL` nodes, ``offer.offer(o)`` sees each obligation
        that holds, and ``offer.chosen()`` returns those to list too.
    part : (int, int), optional
        ``(k, m)``: only the obligations of the k-th of m slices of the
        node order (its nodes, their classes, the edges into them and
        their sources' nodes), and those of the whole network (accuracy
        over the classes seen, SCC entries). Every obligation of the whole
        is in the part of its node or edge's target, and an SCC's (26)
        holds iff it holds in every part: the m parts together hold iff
        the whole does. ``counts`` are the part's own.

    Returns
    -------
    Listing
        A tuple of Obligation in the order of `KINDS`, then by subject
        (all of them, or for a large quotient the failing and tightest
        ones), with ``counts`` per kind.

    Raises
    ------
    FormatError
        From `read_parameters`.
    """
    params = params or read_parameters(payload, quotient)
    return _listing(chain(_obligations(params, quotient, part), more),
                    len(quotient.nodes) <= LIST_ALL, offer)


def _obligations(params, quotient, part=None):
    classes = len({_label(n) for n in quotient.nodes.values()})
    bases = {n.base.name: n.base for n in quotient.nodes.values()}.values()
    divides, spans = any(_division(c.dynamics) or _division(c.output_map) for c in bases), {}
    facts, inverses, boxes = {}, {}, _boxes(quotient, cache := {}, divides)
    ins, need = quotient.in_neighbours(), params.nodes
    if part:   # the k-th of m slices of the targets, and the nodes they read
        n, (k, m) = len(need), part
        ins = {i: ins[i] for i in list(need)[n * k // m:n * (k + 1) // m]}
        need = set(ins).union(*ins.values())
    for node, p in ((i, q) for i, q in params.nodes.items() if i in need):
        nd = quotient.nodes[node]
        name = _label(nd)
        if name not in facts:   # the class obligations, once per (bound) class
            obs, coef, bad = _facts(nd, boxes[name], classes, cache)
            yield from obs
            facts[name] = (coef, bad, _alpha_inv(coef, nd),
                           coef and coef.kappa < 1 and coef.rho_w / (1 - coef.kappa))
        coef, bad, aj = facts[name][:3]
        vp = p["varpi"]
        inverses[node] = None if aj is None else _mul(aj, vp)   # α̲⁻¹(ϖ_j) of each source j
        yield _grid_span(node, nd, p, quotient, divides, spans)
        yield _quantization(node, coef, p) if coef else \
            _ob("quantization", node, False, NOT_LINEAR, gain=bad)
        yield _ob("uniform_varpi", node, vp.numerator > 0 and vp <= params.precision,
                  varpi_i=vp, varpi=params.precision)
    yield _accuracy({n: f[2] for n, f in facts.items()}, params)
    truth = quotient.sccs
    scc_of = {n: k for k, scc in enumerate(truth) for n in scc}   # an index: hashing a
    claimed = {scc: (lam, sigma) for scc, lam, sigma in params.small_gain}   # tuple is O(n)
    state = {}
    for k, scc in enumerate(truth):
        if scc in claimed:
            state[k] = _sg_start(scc, *claimed[scc])
        else:
            yield _ob("small_gain", "+".join(scc[:64]), False, "no small_gain entry")
    for scc in claimed:
        if not scc or scc[0] not in scc_of or truth[scc_of[scc[0]]] != scc:
            yield _ob("small_gain", "+".join(scc[:64]), False, "not an SCC of the quotient")
    for i, sources in ins.items():   # by target, then source, once each
        for j in sources:
            yield _compositional(i, j, inverses[j], params.nodes[i])
        st, inside = state.get(scc_of[i]), [j for j in sources if scc_of[j] == scc_of[i]]
        if isinstance(st, list) and inside:
            state[scc_of[i]] = _target_gain(st, i, inside, facts, quotient) or st
    yield from map(_sg_end, state.values())

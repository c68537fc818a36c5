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
"""

from __future__ import annotations

from dataclasses import dataclass
from fractions import Fraction

from . import expr, gains
from .controller import internal_box
from .errors import FormatError
from .network import INF_NORM
from .rational import read_rational

__all__ = ["KINDS", "Obligation", "Parameters", "read_parameters", "sccs",
           "undefined", "discharge"]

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
_ZERO, _ONE = Fraction(0), Fraction(1)


@dataclass(frozen=True)
class Obligation:
    """One discharged obligation: ``holds`` is True, False or None."""

    id: str
    kind: str
    equation: str
    holds: bool | None
    detail: str


@dataclass(frozen=True)
class Parameters:
    """The certificate's claimed numbers, read exactly."""

    precision: Fraction
    epsilon: Fraction
    classes: dict          # node -> {varpi, vartheta, eta_x, eta_x_max, eta_u, phi}
    small_gain: tuple      # (scc tuple, lambda, {node: sigma}) per entry


def _ob(kind, subject, holds, detail):
    return Obligation(f"{kind}:{subject}", kind, KINDS[kind], holds, detail)


def _q(x):
    bits = max(abs(x.numerator).bit_length(), x.denominator.bit_length())
    if bits > 3000:   # str() of a huge int is slow, and refused past 4300 digits
        return f"(a rational of about {bits * 30103 // 100000} digits)"
    return str(x.numerator) if x.denominator == 1 else f"{x.numerator}/{x.denominator}"


def _dict(value, key, keys=None):
    if not isinstance(value, dict):
        raise FormatError("expected an object", key=key, value=repr(value)[:40])
    if keys is not None and set(value) != set(keys):
        extra, missing = sorted(set(value) - set(keys)), sorted(set(keys) - set(value))
        raise FormatError(f"unknown key {extra[0]!r}" if extra else f"missing key {missing[0]!r}",
                          key=key, fix=f"give exactly {sorted(keys)}")
    return value


def read_parameters(payload, quotient):
    """Read the claimed parameters, matching them to the quotient.

    Parameters
    ----------
    payload : dict
        A ``certify/1`` payload.
    quotient : Quotient
        The quotient of its embedded network.

    Returns
    -------
    Parameters

    Raises
    ------
    FormatError
        If a number is not exact, or ``classes`` or a ``phi`` does not
        list exactly the quotient's nodes or in-neighbours.
    """
    sources = quotient.in_neighbours()
    classes = {}
    for node, raw in _dict(payload["classes"], "classes", quotient.nodes).items():
        key = f"classes.{node}"
        raw = _dict(raw, key, _CLASS_KEYS)
        entry = {k: read_rational(raw[k], key=f"{key}.{k}") for k in sorted(_CLASS_KEYS - {"phi"})}
        phi = _dict(raw["phi"], f"{key}.phi", sources[node])
        entry["phi"] = {j: read_rational(v, key=f"{key}.phi.{j}") for j, v in sorted(phi.items())}
        classes[node] = entry
    entries = payload["small_gain"]
    if not isinstance(entries, list) or len(entries) > len(quotient.nodes):
        raise FormatError("expected a list with one entry per SCC", key="small_gain")
    small_gain = []
    for k, raw in enumerate(entries):
        key = f"small_gain[{k}]"
        raw = _dict(raw, key, {"scc", "lambda", "sigma"})
        scc = raw["scc"]
        if not isinstance(scc, list) or not all(isinstance(n, str) for n in scc) \
                or len(set(scc)) != len(scc):
            raise FormatError("scc must be a list of distinct node names", key=f"{key}.scc")
        if any(tuple(sorted(scc)) == seen[0] for seen in small_gain):
            raise FormatError("two entries for the same SCC", key=f"{key}.scc", value=scc)
        sigma = _dict(raw["sigma"], f"{key}.sigma", scc)
        small_gain.append((tuple(sorted(scc)), read_rational(raw["lambda"], key=f"{key}.lambda"),
                           {n: read_rational(v, key=f"{key}.sigma.{n}") for n, v in sigma.items()}))
    return Parameters(read_rational(payload["precision"], key="precision"),
                      read_rational(payload["epsilon"], key="epsilon"), classes, tuple(small_gain))


def sccs(quotient):
    """Return the SCCs of the quotient as sorted tuples (Tarjan).

    Iterative, so a large quotient cannot exhaust the recursion limit.
    """
    succ = {n: set() for n in quotient.nodes}
    for e in quotient.edges:
        succ[e.source].add(e.target)
    succ = {n: sorted(t) for n, t in succ.items()}
    index, low, stack, on_stack, out = {}, {}, [], set(), []
    for root in quotient.nodes:
        if root in index:
            continue
        work = [(root, 0)]
        while work:
            node, i = work.pop()
            if i == 0:
                index[node] = low[node] = len(index)
                stack.append(node)
                on_stack.add(node)
            if i < len(succ[node]):
                work.append((node, i + 1))
                nxt = succ[node][i]
                if nxt not in index:
                    work.append((nxt, 0))
                elif nxt in on_stack:
                    low[node] = min(low[node], index[nxt])
                continue
            if work:   # return to the parent: fold this node's low link in
                parent = work[-1][0]
                low[parent] = min(low[parent], low[node])
            if low[node] == index[node]:
                comp = []
                while True:
                    top = stack.pop()
                    on_stack.discard(top)
                    comp.append(top)
                    if top == node:
                        break
                out.append(tuple(sorted(comp)))
    return sorted(out)


class _Class:
    """Per-class facts derived once: slopes, α̲⁻¹ and its reason."""

    def __init__(self, cls):
        self.cls = cls
        g = cls.gains
        self.psi = gains.linear(g["psi_lower"])
        self.kappa = gains.linear(g["kappa"])
        self.rho_w = gains.linear(g["rho_w"])
        ell = gains.linear(g["ell"])
        # α̲ = ψ̲ ∘ ℓ⁻¹ is linear when both are: α̲(r) = (ψ̲/ℓ)·r.
        positive = self.psi is not None and ell is not None and self.psi > 0 and ell > 0
        self.alpha = self.psi / ell if positive else None

    def alpha_inv(self, v):
        """Return (α̲⁻¹(v) = ℓ(v / c), reason) with ψ̲ = c·r."""
        if self.psi is None or self.psi <= 0:
            return None, (f"psi_lower of class {self.cls.name} is not c*r with c > 0, "
                          "so alpha_lower^-1 has no exact form")
        return gains.value(self.cls.gains["ell"], v / self.psi)

    def gain(self, name, v):
        return gains.value(self.cls.gains[name], v)


def _gain_kinf(c):
    cls, lines, ok = c.cls, [], True
    for name in ("psi_lower", "psi_upper", "kappa", "rho_w", "rho_u", "gamma_hat", "ell"):
        zero_ok = (name == "rho_w" and not cls.internal) or (name == "rho_u" and not cls.inputs)
        d = gains.kinf(cls.gains[name], zero_ok)
        ok &= d.holds
        if not d.holds:
            lines.append(f"{name}: {d.reason}")
    return _ob("gain_kinf", cls.name, ok, "; ".join(lines) or "all seven gains are K_inf")


def _kappa_below_id(c):
    tree = c.cls.gains["kappa"]
    low, up = gains.slopes(tree)
    text = expr.to_text(tree)
    if low == up and up is not None and up < 1:
        return _ob("kappa_below_id", c.cls.name, True, f"kappa = {_q(up)}*r < r for r > 0")
    if up is not None and up < 1:
        return _ob("kappa_below_id", c.cls.name, True, f"kappa(r) = {text} <= {_q(up)}*r < r for r > 0")
    if low is not None and low >= 1:
        return _ob("kappa_below_id", c.cls.name, False, f"kappa(r) = {text} >= {_q(low)}*r >= r")
    return _ob("kappa_below_id", c.cls.name, False,
               f"cannot decide exactly that kappa = {text} < id (no slope bound below 1)")


def _norm(rows, names):
    return max((sum(abs(coeffs[n]) for n in names) for coeffs, _ in rows), default=_ZERO)


def _gains_dominate(c):
    cls = c.cls
    dyn = [expr.affine(t, cls.states + cls.internal + cls.inputs) for t in cls.dynamics]
    out = [expr.affine(t, cls.states) for t in cls.output_map]
    # (gain, need lower (L >= bound) or upper (U <= bound), bound, what it
    # comes from). Each row is checked when what it needs is known, so a
    # nonlinear h cannot hide a false kappa, nor another V a false ell.
    needs, unknown = [], []
    if cls.lyapunov != INF_NORM:
        unknown.append("V is not the inf-norm distance (psi, gamma_hat, kappa, rho unverified)")
    else:
        needs += [("gamma_hat", "L", _ONE, "id"), ("psi_lower", "U", _ONE, "id"),
                  ("psi_upper", "L", _ONE, "id")]
        if None in dyn:
            unknown.append("f is not affine (kappa, rho_w, rho_u unverified)")
        else:
            needs += [("kappa", "L", _norm(dyn, cls.states), "|A|_inf"),
                      ("rho_w", "L", _norm(dyn, cls.internal), "|D|_inf"),
                      ("rho_u", "L", _norm(dyn, cls.inputs), "|B|_inf")]
    if None in out:
        unknown.append("h is not affine (ell unverified)")
    else:
        needs.append(("ell", "L", _norm(out, cls.states), "|C|_inf"))
    parts, bad = [], []
    for name, side, bound, what in needs:
        low, up = gains.slopes(cls.gains[name])
        slope = low if side == "L" else up
        rel = ">=" if side == "L" else "<="
        if slope is not None and (slope >= bound if side == "L" else slope <= bound):
            op = "=" if gains.linear(cls.gains[name]) is not None else rel
            parts.append(f"{name} {op} {_q(slope)}*r {rel} {_q(bound)}*r ({what})")
        elif slope is None or gains.linear(cls.gains[name]) is None:
            bad.append(f"cannot decide {name} {rel} {_q(bound)}*r ({what}): "
                       f"{'no' if slope is None else 'only the'} slope bound"
                       f"{'' if slope is None else ' ' + _q(slope)}")
        else:
            bad.append(f"{name} = {_q(slope)}*r but {_q(bound)}*r ({what}) is needed")
    if bad:
        return _ob("gains_dominate_dynamics", cls.name, False, "; ".join(bad))
    if unknown:
        return _ob("gains_dominate_dynamics", cls.name, None,
                   "; ".join(unknown) + ": those are the class's claim"
                   + "".join(f"; {p}" for p in parts))
    return _ob("gains_dominate_dynamics", cls.name, True, "; ".join(parts))


def _uniform_alpha(c, n_classes):
    cls = c.cls
    if c.psi is None or c.psi <= 0:
        return _ob("uniform_alpha", cls.name, False, c.alpha_inv(_ONE)[1])
    bad = [n for n in ("ell", "psi_upper") if not gains.kinf(cls.gains[n]).holds]
    if bad:
        return _ob("uniform_alpha", cls.name, False, f"{bad[0]} is not (decidably) K_inf")
    return _ob("uniform_alpha", cls.name, True,
               f"psi_lower = {_q(c.psi)}*r, so alpha_lower^-1(v) = ell(v/{_q(c.psi)}) exactly; "
               f"min and max over the {n_classes} classes are K_inf")


def undefined(node, quotient):
    """Return what of f and h is undefined on X × U × W of a node, or None.

    W is the node's internal-input box; a divisor whose interval
    enclosure over the box contains 0 counts as undefined.
    """
    cls = node.cls
    box = dict(zip(cls.states, cls.state_set))
    box.update((n, s[1:] if s[0] == "box" else (s[1][0], s[1][-1]))
               for n, s in zip(cls.inputs, cls.input_set))
    rows = [(f"{y} = {expr.to_text(t)}", t) for y, t in zip(cls.outputs, cls.output_map)]
    rows += [(f"{x}+ = {expr.to_text(t)}", t) for x, t in zip(cls.states, cls.dynamics)]
    try:
        box.update(zip(cls.internal, internal_box(quotient, node.name)))
    except ZeroDivisionError:
        return "the output map of an in-neighbour is undefined on its safe set"
    for text, tree in rows:
        try:
            expr.interval(tree, box)
        except ZeroDivisionError:
            return f"{text} is undefined on X x U x W (a divisor's enclosure contains 0)"
    return None


def _span_states(cls):
    return min(hi - lo for lo, hi in cls.state_set)


def _span_inputs(cls):
    spans = [(s[2] - s[1]) if s[0] == "box" else (max(s[1]) - min(s[1])) for s in cls.input_set]
    return min(spans, default=_ZERO)


def _grid_span(node, cls, p, quotient):
    sx, su = _span_states(cls), _span_inputs(cls)
    bad_f = undefined(quotient.nodes[node], quotient)
    ex, eu = p["eta_x"], p["eta_u"]
    bad_phi = [j for j, v in p["phi"].items() if v < 0]
    ok = 0 < ex <= sx and 0 <= eu <= su and not bad_phi and not bad_f
    phis = ", ".join(f"{j}: {_q(v)}" for j, v in p["phi"].items()) or "none"
    if bad_f:   # the symbolic model needs f on every cell of X
        return _ob("grid_span", node, False, bad_f)
    return _ob("grid_span", node, ok,
               f"0 < eta_x = {_q(ex)} <= {_q(sx)} = span(X); 0 <= eta_u = {_q(eu)} <= "
               f"{_q(su)} = span(U); phi >= 0 ({phis})"
               + ("" if ok else " -- " + ("eta_x out of range" if not 0 < ex <= sx else
                                         "eta_u out of range" if not 0 <= eu <= su else
                                         f"phi from {bad_phi[0]} is negative")))


def _quantization(node, c, p):
    vp, vt, eu = p["varpi"], p["vartheta"], p["eta_u"]
    if vt < 0:
        return _ob("quantization", node, False, f"vartheta = {_q(vt)} < 0 (rho_w is defined on r >= 0)")
    vals = [c.gain("kappa", vp), c.gain("rho_w", vt), c.gain("rho_u", eu),
            c.gain("gamma_hat", p["eta_x"]), c.gain("gamma_hat", p["eta_x_max"])]
    for (v, why), name in zip(vals, ("kappa", "rho_w", "rho_u", "gamma_hat", "gamma_hat")):
        if v is None:
            return _ob("quantization", node, False, f"cannot evaluate {name} exactly: {why}")
    k, rw, ru, g, gmax = (v for v, _ in vals)
    rhs = vp - k - rw - ru
    ok = g <= rhs
    detail = (f"gamma_hat(eta_x) = {_q(g)} {'<=' if ok else '>'} {_q(rhs)} = varpi - kappa(varpi) "
              f"- rho_w(vartheta) - rho_u(eta_u) = {_q(vp)} - {_q(k)} - {_q(rw)} - {_q(ru)}")
    if ok and gmax > rhs:
        return _ob("quantization", node, False, detail + f"; but the claimed eta_x_max = "
                   f"{_q(p['eta_x_max'])} breaks it: gamma_hat(eta_x_max) = {_q(gmax)} > {_q(rhs)}")
    return _ob("quantization", node, ok, detail)


def _compositional(target, source, inverse, pi):
    inv, why = inverse
    subject = f"{target}<-{source}"
    if inv is None:
        return _ob("compositional", subject, False, f"cannot compute alpha_lower^-1: {why}")
    phi, lhs = pi["phi"][source], inv + pi["phi"][source]
    ok = lhs <= pi["vartheta"]
    return _ob("compositional", subject, ok,
               f"alpha_lower^-1(varpi_j) + phi_ij = {_q(inv)} + {_q(phi)} = {_q(lhs)} "
               f"{'<=' if ok else '>'} {_q(pi['vartheta'])} = vartheta_i")


def _accuracy(facts, params):
    parts, worst = [], None
    for name in sorted(facts):
        inv, why = facts[name].alpha_inv(params.precision)
        if inv is None:
            return _ob("accuracy", "network", False, f"cannot compute alpha_lower^-1: {why}")
        parts.append(f"{name}: {_q(inv)}")
        worst = inv if worst is None else max(worst, inv)
    ok = params.epsilon >= worst
    return _ob("accuracy", "network", ok,
               f"epsilon = {_q(params.epsilon)} {'>=' if ok else '<'} {_q(worst)} = "
               f"alpha_lower^-1(varpi = {_q(params.precision)}), the max over classes ({', '.join(parts)})")


def _small_gain(scc, lam, sigma, pairs, facts, quotient):
    subject = "+".join(scc)
    if not 0 < lam < 1:
        return _ob("small_gain", subject, False, f"lambda = {_q(lam)} is not in (0, 1)")
    low = [n for n in scc if sigma[n] <= 0]
    if low:
        return _ob("small_gain", subject, False, f"sigma_{low[0]} = {_q(sigma[low[0]])} is not > 0")
    tight = None
    for i, j in pairs:
        ci, cj = facts[quotient.nodes[i].cls.name], facts[quotient.nodes[j].cls.name]
        if ci.kappa is None or ci.rho_w is None or cj.alpha is None:
            return _ob("small_gain", subject, False,
                       f"cannot decide the gain of {i}<-{j} exactly: (22) needs linear kappa, "
                       "rho_w, psi_lower and ell")
        if ci.kappa >= 1:
            return _ob("small_gain", subject, False, f"(22) needs kappa < 1 at {i}, "
                       f"but kappa = {_q(ci.kappa)}*r")
        gamma = ci.rho_w / ((1 - ci.kappa) * cj.alpha)
        lhs, rhs = gamma * sigma[j], lam * sigma[i]
        if lhs > rhs:
            return _ob("small_gain", subject, False,
                       f"edge {i}<-{j}: gamma*sigma_j = {_q(gamma)}*{_q(sigma[j])} = {_q(lhs)} > "
                       f"{_q(rhs)} = lambda*sigma_i")
        if tight is None or rhs - lhs < tight[0]:
            tight = (rhs - lhs, f"{i}<-{j}: {_q(gamma)}*{_q(sigma[j])} <= {_q(lam)}*{_q(sigma[i])}")
    return _ob("small_gain", subject, True,
               f"lambda = {_q(lam)} in (0, 1), sigma > 0, {len(pairs)} edges with "
               "gamma_ij*sigma_j <= lambda*sigma_i, gamma_ij = rho_w/((1-kappa)*alpha_j)"
               + (f"; tightest {tight[1]}" if tight else ""))


def discharge(payload, quotient, params=None):
    """Discharge every obligation of a payload on its quotient.

    Parameters
    ----------
    payload : dict
        A ``certify/1`` payload (already read and shape-checked).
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
    facts = {}
    for node in quotient.nodes.values():
        facts.setdefault(node.cls.name, _Class(node.cls))
    obs = []
    for name in sorted(facts):
        c = facts[name]
        obs += [_gain_kinf(c), _kappa_below_id(c), _gains_dominate(c),
                _uniform_alpha(c, len(facts))]
    for node, p in params.classes.items():
        cls = quotient.nodes[node].cls
        c = facts[cls.name]
        obs.append(_grid_span(node, cls, p, quotient))
        obs.append(_quantization(node, c, p))
        ok = 0 < p["varpi"] <= params.precision
        obs.append(_ob("uniform_varpi", node, ok, f"0 < varpi_i = {_q(p['varpi'])} "
                       f"{'<=' if ok else 'not <='} {_q(params.precision)} = varpi"))
    pairs = sorted({(e.target, e.source) for e in quotient.edges})
    # α̲_j⁻¹(ϖ_j) once per node, not once per edge: it may be costly.
    inverses = {j: facts[quotient.nodes[j].cls.name].alpha_inv(p["varpi"])
                for j, p in params.classes.items()}
    for target, source in pairs:
        obs.append(_compositional(target, source, inverses[source], params.classes[target]))
    obs.append(_accuracy(facts, params))
    truth = sccs(quotient)
    scc_of = {n: scc for scc in truth for n in scc}
    inside = {scc: [] for scc in truth}   # the edges of (26): both ends in one SCC
    for i, j in pairs:
        if scc_of[i] == scc_of[j]:
            inside[scc_of[i]].append((i, j))
    claimed = {scc: (lam, sigma) for scc, lam, sigma in params.small_gain}
    for scc in truth:
        if scc in claimed:
            obs.append(_small_gain(scc, *claimed[scc], inside[scc], facts, quotient))
        else:
            obs.append(_ob("small_gain", "+".join(scc), False,
                           "this SCC of the quotient has no small_gain entry"))
    for scc in claimed:
        if not scc or scc_of.get(scc[0]) != scc:
            shown = "; ".join("+".join(s) for s in truth[:8]) + ("; ..." if len(truth) > 8 else "")
            obs.append(_ob("small_gain", "+".join(scc), False,
                           f"not an SCC of the quotient; its SCCs are {shown}"))
    order = list(KINDS)
    return tuple(sorted(obs, key=lambda o: (order.index(o.kind), o.id)))

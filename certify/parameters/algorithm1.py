"""The design pipeline: network → quotient → (26) → Algorithm 1 → payload.

Each stage is a function from one frozen record to the next:

``prepare`` (quotient graph, gains validated, linear coefficients) →
``certify_small_gain`` (exact σ_k, λ_k per SCC, downstream first) →
``algorithm1`` (ϖ_i, ϑ_i, φ_ij, largest η^x_i) → ``choose_grid``
(η^x_i, η^u_i, refusing a grid that breaks (19)) → ``Design``, whose
payload ``certify.certificate`` writes (the JSON object that ``certify
design --json`` prints and the certificate signs).

Algorithm 1 is run with the slips of the paper's text corrected (see
``docs/paper.md``): SCCs are processed downstream first, each
SCC's r capped by the precision and by what its downstream out-neighbours
tolerate, (ϑ_i − φ_ij)·α̲_j / σ_j, and φ uses (1 − κ_i), as in (29).
"""

from __future__ import annotations

from dataclasses import dataclass
from fractions import Fraction

from ..errors import DesignError
from ..check import tables
from ..check.obligations import _division, undefined
from .boxes import internal_boxes
from .gains import (ClassReport, explain_refusal, node_gains, restricted, slopes_hold,
                    validate_class, validate_row)
from .smallgain import edge_gains, scc_order, small_gain

__all__ = ["Prepared", "Algorithm1Parameters", "Design", "prepare", "certify_small_gain",
           "algorithm1", "choose_grid", "design", "design_payload", "sparse_parameters",
           "SPARSE_ABOVE"]


@dataclass(frozen=True)
class Prepared:
    """A network folded into its quotient, with its gains checked."""

    network: object
    quotient: object
    linear: dict        # node -> LinearGains
    reports: tuple      # ClassReport per class
    cells: int | None


@dataclass(frozen=True)
class Algorithm1Parameters:
    """Algorithm 1's output per quotient node."""

    varpi: dict
    vartheta: dict
    phi: dict           # node -> {in-neighbour: φ_ij}
    eta_u: dict
    eta_x_max: dict     # the largest η^x that (19) allows


@dataclass(frozen=True)
class Design:
    """A complete design: parameters, grid and small-gain data."""

    prepared: Prepared
    precision: Fraction
    epsilon: Fraction
    small_gain: tuple   # SmallGain per SCC, downstream first
    params: Algorithm1Parameters
    eta_x: dict

    def payload(self):
        """Return the certificate payload (every number ``"p/q"``)."""
        from ..certificate import of_design
        return of_design(self)


def prepare(network, cells=None):
    """Fold the network and validate and linearize its gains.

    Parameters
    ----------
    network : certify.check.network.Network
    cells : int, optional
        Design for the truncation to this many cells per sub-network.

    Returns
    -------
    Prepared
    """
    if cells is not None:   # a truncation is a finite network, folded like any other
        from .truncation import truncated
        network = truncated(network, cells)
    quotient = network.quotient()
    bases = {id(n.base): n.base for n in quotient.nodes.values()}.values()
    divides = any(_division(c.dynamics) or _division(c.output_map) for c in bases)
    for name, node in quotient.nodes.items() if divides else ():   # the kernel's own test
        why = undefined(node, quotient)   # (None for every node where no class divides)
        if why:
            raise DesignError(why, key=f"classes.{node.cls.name}", cls=node.cls.name, value=name,
                              equation="(1)", fix="keep every divisor away from 0 on the "
                              "state, input and internal-input sets")
    # A parametric class is validated here on its first table row only: the
    # kernel's check, which follows every design (`_self_check`, or
    # ``certify design``'s whole check), proves each row, and a row it
    # refutes is explained by `validate_class` then (`explain_refusal`).
    first = {}   # parametric class -> its first table row's node
    for node in quotient.nodes.values():
        if node.values:
            first.setdefault(node.base.name, node)
    plain = [c for c in network.classes.values() if not c.parameters]
    boxes = internal_boxes(restricted(quotient, {c.name for c in plain} |
                                      {n.label for n in first.values()}))
    reports = []
    checked = [(c, validate_class(c, network, boxes)) for c in plain] + [
        (n.cls, validate_row(n, network, network, boxes)) for n in first.values()]
    for c, r in checked:   # a table row's refusal names its row (validate_row)
        if c.name in network.classes:
            reports.append(r)
        else:
            base = c.name.partition("[")[0]
            reports.append(ClassReport(base, r.verified, f"{r.note}; certify check proves the "
                                       f"gains of every table row of class {base}"))
    reports = tuple(reports)
    forms, linear = {}, {}
    for name, node in quotient.nodes.items():
        linear[name] = node_gains(node, forms)
        if node.values and not slopes_hold(linear[name], node.base):   # K∞, κ < 1: cheaply
            validate_row(node, network)   # raises, naming the row, its class and gain
    return Prepared(network, quotient, linear, reports, cells)


def certify_small_gain(prepared):
    """Return exact (26) data for every SCC, downstream first."""
    gammas = edge_gains(prepared.quotient, prepared.linear)
    out = []
    for scc in scc_order(prepared.quotient):
        members = set(scc)
        weight = {k: v for k, v in gammas.items() if k[0] in members and k[1] in members and v > 0}
        out.append(small_gain(scc, weight))
    return tuple(out)


def algorithm1(prepared, small_gains, precision, eta_u=None):
    """Run Algorithm 1 top-down for a desired precision ϖ.

    Parameters
    ----------
    prepared : Prepared
    small_gains : tuple of SmallGain
        Downstream first, as from `certify_small_gain`.
    precision : Fraction
        The desired ϖ > 0.
    eta_u : Fraction, optional
        Input quantization for classes with a continuous input set; finite
        input sets keep η^u = 0 (Û = U).

    Returns
    -------
    Algorithm1Parameters
    """
    q, lin = prepared.quotient, prepared.linear
    sources = q.in_neighbours()
    varpi, vartheta, phi = {}, {}, {}
    for sg in small_gains:
        members = set(sg.scc)
        r = precision / max(sg.sigma.values())
        for e in q.edges:   # j in this SCC feeds i downstream: ϖ_j <= α̲_j(ϑ_i − φ_ij)
            i, j = e.target, e.source
            if j in members and i not in members:
                r = min(r, (vartheta[i] - phi[i][j]) / (lin[j].alpha_inv * sg.sigma[j]))
        for i in sg.scc:
            varpi[i] = sg.sigma[i] * r
        for i in sg.scc:
            g = lin[i]
            phi[i] = {j: Fraction(0) for j in sources[i]}
            inside = [j for j in sources[i] if j in members]
            if inside:
                vartheta[i] = max(lin[j].alpha_inv * varpi[j] + phi[i][j] for j in inside)
            elif sources[i]:
                # Only upstream in-neighbours: ask no more than they need at full
                # precision, and leave (19) at least half of its slack.
                need = max(lin[j].alpha_inv for j in sources[i]) * precision
                vartheta[i] = need if g.rho_w == 0 else min(
                    need, sg.lam * (1 - g.kappa) * varpi[i] / g.rho_w)
            else:
                vartheta[i] = Fraction(0)
    etau = _input_quantization(prepared, eta_u)
    eta_x_max = {}
    for i in q.nodes:
        g = lin[i]
        slack = (1 - g.kappa) * varpi[i] - g.rho_w * vartheta[i] - g.rho_u * etau[i]
        if slack <= 0:
            raise DesignError(f"(19) leaves no room for a state grid at {i}: "
                              f"(1-κ)ϖ - ρ_w ϑ - ρ_u η^u = {slack}", key=i,
                              cls=q.nodes[i].cls.name, value=slack, equation="(19)",
                              fix="lower --eta-u")
        eta_x_max[i] = slack / g.gamma_hat
    return Algorithm1Parameters(varpi, vartheta, phi, etau, eta_x_max)


def _span(box):
    return min(hi - lo for lo, hi in box)


def choose_grid(prepared, params, eta_x=None):
    """Choose η^x_i: the largest (19) allows, or check a given one.

    Raises
    ------
    DesignError
        If a given η^x breaks (19) or exceeds span(X_i), naming the node.
    """
    out, spans = {}, {}   # class names are unique in a network
    for i, node in prepared.quotient.nodes.items():
        c = node.base
        if c.name not in spans:   # None: its sets name parameters, which each row binds
            spans[c.name] = None if c.named_sets else _span(c.state_set)
        span = spans[c.name] or _span(tables.sets(c, node.values)["state_set"])
        if eta_x is None:
            out[i] = min(params.eta_x_max[i], span)
            continue
        e = Fraction(eta_x)
        if e <= 0:
            raise DesignError("η^x must be positive", key="--eta-x", value=e,
                              equation="Def. symbolic model")
        if e > params.eta_x_max[i]:
            g = prepared.linear[i]
            raise DesignError(f"(19) fails for node {i}: γ̂(η^x) = {g.gamma_hat * e} > "
                              f"{params.eta_x_max[i] * g.gamma_hat} = (1-κ)ϖ - ρ_w ϑ - ρ_u η^u",
                              key="--eta-x", cls=node.cls.name, value=e, equation="(19)",
                              fix=f"use --eta-x <= {params.eta_x_max[i]} (or omit it)")
        if e > span:
            raise DesignError(f"η^x exceeds span(X) = {span} for node {i}", key="--eta-x",
                              cls=node.cls.name, value=e, equation="Def. symbolic model",
                              fix=f"use --eta-x <= {span}")
        out[i] = e
    return out


# Quotients larger than this go to the sparse method (certify.parameters.sparse):
# the dense one is cubic per SCC: on one ring of 50 rooms it takes 0.5 s, of 100
# rooms 7 s, of 200 rooms 59 s; the sparse one 0.03, 0.06 and 0.09 s.
SPARSE_ABOVE = 50


def _input_quantization(prepared, eta_u):
    """Return η^u_i per node: 0 for a finite input set (Û = U)."""
    zero, given = Fraction(0), None if eta_u is None else Fraction(eta_u)
    out, finite = {}, {}   # class names are unique in a network
    for i, node in prepared.quotient.nodes.items():
        c = node.base
        if c.name not in finite:
            finite[c.name] = all(s[0] == "set" for s in c.input_set)
        out[i] = zero if finite[c.name] or given is None else given
    return out


def sparse_parameters(prepared, precision, eta_u=None):
    """Return the small gains and parameters, sparse method.

    The same records as `certify_small_gain` and `algorithm1`, from
    `certify.parameters.sparse.design_sparse`.
    """
    from .smallgain import SmallGain
    from .sparse import design_sparse

    q = prepared.quotient
    names = list(q.nodes)
    etau = _input_quantization(prepared, eta_u)
    d = design_sparse(names, [(e.target, e.slot, e.source) for e in q.edges], prepared.linear,
                      precision=precision, eta_u=etau)
    members = d.members()
    pos = {v: k for k, v in enumerate(names)}
    sgs = tuple(SmallGain(tuple(sorted(members[k])), d.lam[k],
                          {i: d.sigma[pos[i]] for i in sorted(members[k])}, None, None)
                for k in d.order)
    sources, zero = q.in_neighbours(), Fraction(0)   # φ_ij = 0: one shared Fraction
    order = [i for sg in sgs for i in sg.scc]
    params = Algorithm1Parameters(
        {i: d.varpi[pos[i]] for i in order}, {i: d.vartheta[pos[i]] for i in order},
        {i: dict.fromkeys(sources[i], zero) for i in order},
        {i: d.eta_u[pos[i]] for i in order}, {i: d.eta_x_max[pos[i]] for i in order})
    return sgs, params


def design(network, precision, eta_x=None, eta_u=None, cells=None, method=None,
           self_check=True):
    """Run the whole pipeline and return the design.

    Parameters
    ----------
    network : certify.check.network.Network
    precision : Fraction
        The desired ϖ > 0 of Definition 3 / (13).
    eta_x, eta_u : Fraction, optional
        A state grid to check against (19), and the input quantization.
    cells : int, optional
        Design the finite network of the truncation to this many cells
        per sub-network (`certify.parameters.truncation`): its payload
        embeds that network, not the infinite one.
    method : {"dense", "sparse"}, optional
        How to find (26) and run Algorithm 1; by default the sparse
        method above `SPARSE_ABOVE` quotient nodes, else the dense one.
    self_check : bool
        Discharge the kernel's obligations on the payload before
        returning (`_self_check`). ``certify design`` passes False: it
        runs the kernel's whole check on the payload it signs instead, so
        one exact check is enough.

    Returns
    -------
    Design
    """
    precision = Fraction(precision)
    if precision <= 0:
        raise DesignError("the precision ϖ must be positive", key="--precision",
                          value=precision, equation="(13)", fix="e.g. --precision 4/5")
    if eta_u is not None and Fraction(eta_u) < 0:
        raise DesignError("η^u must be >= 0", key="--eta-u", value=eta_u,
                          equation="Def. symbolic model")
    if method not in (None, "dense", "sparse"):
        raise DesignError("the method is dense or sparse", key="--method", value=method)
    prepared = prepare(network, cells)   # with cells, the finite network the payload embeds
    if method is None:
        method = "sparse" if len(prepared.quotient.nodes) > SPARSE_ABOVE else "dense"
    if method == "sparse":
        sgs, params = sparse_parameters(prepared, precision, eta_u)
    else:
        sgs = certify_small_gain(prepared)
        params = algorithm1(prepared, sgs, precision, eta_u)
    grid = choose_grid(prepared, params, eta_x)
    epsilon = precision * max(g.alpha_inv for g in prepared.linear.values())
    result = Design(prepared, precision, epsilon, sgs, params, grid)
    if self_check:
        _self_check(result)
    return result


def _self_check(d):
    """Discharge the kernel's obligations before anything is emitted.

    The kernel decides (14), (19), (13) and the rest on the payload this
    design emits: the search side keeps no copy of them.
    """
    from ..check.obligations import discharge

    failed = [o for o in discharge(d.payload(), d.prepared.quotient) if o.holds is not True]
    if failed:   # unverified is not valid: certify check would refuse it too
        if failed[0].holds is False:
            explain_refusal(d.prepared.network, d.prepared.quotient, failed[0])
        raise DesignError(f"internal error: {failed[0].id} "
                          f"{'fails' if failed[0].holds is False else 'is not verified'}",
                          equation=failed[0].equation,
                          fix="report this network to the certify developers")


def design_payload(network, precision, eta_x=None, eta_u=None, cells=None, method=None):
    """Return the certificate payload of `design` (a JSON-ready dict)."""
    return design(network, precision, eta_x, eta_u, cells, method).payload()

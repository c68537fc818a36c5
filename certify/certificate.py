"""The one certificate builder: a design's numbers → the payload.

Algorithm 1 (`certify.parameters.algorithm1`) and the optimal design
(`certify.parameters.optimal`) compute exact parameters; this module alone
writes them into the payload that ``certify design --json`` prints and
the certificate signs (layout: ``docs/certificate.md``). Every number
leaves as a ``"p/q"`` string; the network hash is the kernel's own
canonical JSON, so search and check hash the same bytes.
"""

from __future__ import annotations

import dataclasses
import hashlib
from fractions import Fraction

from .check.envelope import canonical_json
from .errors import DesignError
from .rationals import write_rational
from .check.tables import PARAMETER_COLUMNS
from .check.verify import FORMAT
from .spec import derivation, normalize

__all__ = ["algorithm1", "optimal", "of_design", "assemble", "fragments",
           "describe_obligations", "canonical_sha256", "tabulate", "FORMAT"]


def canonical_sha256(obj):
    """Return the sha256 hex digest of an object's canonical JSON."""
    return hashlib.sha256(canonical_json(obj)).hexdigest()


def _parameters(nodes, order):
    """Return the payload's per-node parameters as strings."""
    w = write_rational
    out = {}
    for i in order:
        c = nodes[i]
        eta_x = w(c["eta_x"])   # mostly the largest η^x itself: written once
        out[i] = {"varpi": w(c["varpi"]), "vartheta": w(c["vartheta"]), "eta_x": eta_x,
                  "eta_x_max": eta_x if c["eta_x_max"] is c["eta_x"] else w(c["eta_x_max"]),
                  "eta_u": w(c["eta_u"]) if c["eta_u"] else "0",
                  "phi": {j: w(v) if v else "0" for j, v in sorted(c["phi"].items())}}
    return out


def fragments(nodes, precision, epsilon, design, optimality=None, order=None):
    """Return the payload's design-dependent sections.

    Parameters
    ----------
    nodes : dict
        Quotient node -> ``{varpi, vartheta, eta_x, eta_x_max, eta_u,
        phi}``, Fractions (``phi`` maps in-neighbours to φ_ij).
    precision, epsilon : Fraction
    design : dict
        The informative ``design`` section.
    optimality : dict, optional
        The ``optimality`` section, already written.
    order : iterable of str, optional
        The nodes' order in ``parameters`` (the quotient's); `nodes`' own
        order by default.

    Returns
    -------
    dict
        ``parameters``, ``precision``, ``epsilon``, ``design`` (and
        ``optimality``).
    """
    out = {"parameters": _parameters(nodes, nodes if order is None else order), "precision": write_rational(precision),
           "epsilon": write_rational(epsilon), "design": design}
    if optimality is not None:
        out["optimality"] = optimality
    return out


def _design_info(prepared, small_gains):
    info = {"method": "algorithm1", "order": [list(sg.scc) for sg in small_gains],
            "claims": [r.note for r in prepared.reports],
            "unverified_classes": sorted(r.name for r in prepared.reports if not r.verified)}
    if prepared.cells is not None:
        info["cells"] = prepared.cells
    chosen = derivation(prepared.network)
    if chosen:   # which V auto chose per class, and why (certify design prints it)
        info["lyapunov"] = chosen
    return info


def assemble(prepared, small_gains, nodes, precision, epsilon, design, optimality=None):
    """Return the whole payload of a design.

    Parameters
    ----------
    prepared : certify.parameters.algorithm1.Prepared
    small_gains : tuple of SmallGain
        σ_k and λ_k per SCC, downstream first.
    nodes, precision, epsilon, design, optimality
        As in `fragments` (the obligations list `nodes` in its order,
        ``parameters`` in the quotient's); `design` is merged over the Algorithm 1
        section (method, order, claims, unverified classes).

    Returns
    -------
    dict
        Every number a ``"p/q"`` string.
    """
    w = write_rational
    network = normalize(prepared.network)
    part = fragments(nodes, precision, epsilon, {**_design_info(prepared, small_gains), **design},
                     optimality, prepared.quotient.nodes)
    lambdas = [(sg.scc, sg.lam) for sg in small_gains]
    payload = {"format": FORMAT, "network": network,
               "network_sha256": canonical_sha256(network),
               "precision": part["precision"], "epsilon": part["epsilon"],
               "parameters": part["parameters"],
               "small_gain": [{"scc": list(sg.scc), "lambda": w(sg.lam),
                               "sigma": {i: w(v) for i, v in sorted(sg.sigma.items())}}
                              for sg in small_gains],
               "obligations": describe_obligations(prepared, nodes, precision, epsilon, lambdas),
               "design": part["design"]}
    if optimality is not None:
        payload["optimality"] = optimality
    return payload


def of_design(design):
    """Return the payload of an Algorithm 1 `Design`."""
    p = design.params
    nodes = {i: {"varpi": p.varpi[i], "vartheta": p.vartheta[i], "eta_x": design.eta_x[i],
                 "eta_x_max": p.eta_x_max[i], "eta_u": p.eta_u[i], "phi": p.phi[i]}
             for i in p.varpi}     # Algorithm 1's order (SCCs downstream first)
    return assemble(design.prepared, design.small_gain, nodes, design.precision,
                    design.epsilon, {})


def algorithm1(network, precision, eta_x=None, eta_u=None, cells=None, method=None,
               self_check=True):
    """Return the payload of Algorithm 1's design (``certify design``)."""
    from .parameters.algorithm1 import design
    return of_design(design(network, precision, eta_x, eta_u, cells, method, self_check))


# The optimal design's exact simplex grows fast with the quotient: measured on
# one ring of rooms, 10 s at 50 nodes, over 6 minutes at 100.
OPTIMIZE_MAX_NODES = 50


def optimal(network, objective, *, precision=None, eta_x=None, eta_u=None, cost="min-eta",
            cells=None):
    """Return the payload of the optimal class-uniform design.

    σ_k and λ_k do not depend on the precision, so they come from a run of
    Algorithm 1; the LP's parameters replace its own, and the obligations
    are described for the optimal parameters.

    Parameters
    ----------
    network : certify.check.network.Network
    objective : {"precision", "grid"}
    precision, eta_x, eta_u : Fraction, optional
        ``"precision"`` needs `eta_x`, ``"grid"`` needs `precision`.
    cost, cells
        As in `certify.parameters.optimal.solve`.

    Returns
    -------
    dict
    """
    from .parameters.algorithm1 import design
    from .parameters.optimal import solve

    if objective == "precision" and eta_x is None:
        raise DesignError("--optimize precision needs --eta-x", key="--eta-x",
                          fix="give the grid, e.g. --eta-x 1/10")
    if objective == "grid" and precision is None:
        raise DesignError("--optimize grid needs --precision", key="--precision",
                          fix="give the desired ϖ, e.g. --precision 4/5")
    if cells is not None:   # the certificate embeds the finite network that is designed
        from .parameters.truncation import truncated
        network = truncated(network, cells)
    size = len(network.quotient().nodes)
    if size > OPTIMIZE_MAX_NODES:
        raise DesignError(f"--optimize handles at most {OPTIMIZE_MAX_NODES} quotient nodes; "
                          f"this network has {size}", key="--optimize", value=size,
                          fix="drop --optimize: Algorithm 1 (the sparse method) designs "
                          "networks of 10^6 nodes; the exact simplex of the optimal design "
                          "took 10 s at 50 nodes and over 6 minutes at 100")
    base = design(network, precision or Fraction(1), None, eta_u)
    base = dataclasses.replace(base, prepared=dataclasses.replace(base.prepared, cells=cells))
    best = solve(network, objective, precision=precision, eta_x=eta_x, eta_u=eta_u, cost=cost)
    return assemble(base.prepared, base.small_gain, best.nodes, best.precision, best.epsilon,
                    best.fragments["design"], best.fragments["optimality"])


def describe_obligations(prepared, nodes, precision, epsilon, lambdas):
    """List the obligations of a design, instantiated, for humans.

    Parameters
    ----------
    prepared : certify.parameters.algorithm1.Prepared
    nodes : dict
        Quotient node -> its parameters ``{varpi, vartheta, eta_x, eta_u,
        phi}`` as Fractions.
    precision, epsilon : Fraction
    lambdas : list of (scc, λ)

    Returns
    -------
    list of dict
        ``{id, equation, statement}``; the checker derives its own. The
        nodes of a CSV node table are left out: their numbers go to the
        parameters table (`tabulate`), and a million statements would
        only fill memory.
    """
    q, lin = prepared.quotient, prepared.linear
    rows = {n for n, e in prepared.network.nodes.items() if "row" in e}
    out, seen = [], set()
    accuracy = {"id": "accuracy", "equation": "(8)", "statement": f"ε = α̲⁻¹(ϖ) = {epsilon}"}
    if rows.issuperset(q.nodes):   # every node a table row: only the network's own statement
        return [accuracy]
    for e in q.edges:
        i, j = e.target, e.source
        if (i, j) in seen or i in rows or j in rows:
            continue
        seen.add((i, j))
        ci, cj = nodes[i], nodes[j]
        out.append({"id": f"compositional:{i}<-{j}", "equation": "(14)",
                    "statement": f"α̲⁻¹({cj['varpi']}) + {ci['phi'][j]} = "
                    f"{lin[j].alpha_inv * cj['varpi'] + ci['phi'][j]} <= ϑ = {ci['vartheta']}"})
    for i, c in nodes.items():
        if i in rows:
            continue
        g = lin[i]
        rhs = (1 - g.kappa) * c["varpi"] - g.rho_w * c["vartheta"] - g.rho_u * c["eta_u"]
        out.append({"id": f"quantization:{i}", "equation": "(19)",
                    "statement": f"γ̂(η^x) = {g.gamma_hat * c['eta_x']} <= "
                    f"(1-κ)ϖ - ρ_w ϑ - ρ_u η^u = {rhs}"})
        out.append({"id": f"uniform_varpi:{i}", "equation": "(13)",
                    "statement": f"0 < ϖ_i = {c['varpi']} <= ϖ = {precision}"})
    for scc, lam in lambdas:
        if rows.intersection(scc):
            continue
        out.append({"id": f"small_gain:{'+'.join(scc)}", "equation": "(26)",
                    "statement": f"Γ(σ) <= λσ with λ = {lam} < 1, σ > 0"})
    out.append(accuracy)
    return out


def tabulate(payload, network, name):
    """Move the table nodes' parameters from a payload to a CSV table.

    A network with CSV tables keeps its per-node numbers out of the
    signed payload, which embeds the table's path, sha256 and row count
    as ``parameters_table`` (``docs/certificate.md``): one row per node
    of the node table, in its order, φ per sorted in-neighbour, and the
    node's SCC's λ and its σ.

    Parameters
    ----------
    payload : dict
        A payload with every node inline.
    network : certify.check.network.Network
    name : str
        The table's file name, written beside the certificate.

    Returns
    -------
    (dict, bytes or None)
        The payload and the table's bytes (None for a network without
        tables: the payload is returned unchanged).
    """
    order = [n for n, e in network.nodes.items() if "row" in e]
    if not order:
        return payload, None
    inside, classes = set(order), payload["parameters"]
    claims = {n: (sg["lambda"], sg["sigma"][n]) for sg in payload["small_gain"]
              for n in sg["scc"] if n in inside}
    rows = [",".join(PARAMETER_COLUMNS)]
    for n in order:
        c = classes[n]
        rows.append(",".join([n, *(c[k] for k in PARAMETER_COLUMNS[1:6]),
                              " ".join(c["phi"][j] for j in sorted(c["phi"])), *claims[n]]))
    data = ("\n".join(rows) + "\n").encode()

    def outside(subject):   # an id's subject names no table node
        return not inside.intersection(subject.replace("<-", "+").split("+"))
    out = {**payload, "parameters": {n: c for n, c in classes.items() if n not in inside},
           "small_gain": [sg for sg in payload["small_gain"] if outside("+".join(sg["scc"]))],
           "obligations": [o for o in payload["obligations"]
                           if outside(o["id"].partition(":")[2])],
           "design": {**payload["design"], "order": [s for s in payload["design"].get("order", [])
                                                      if outside("+".join(s))]},
           "parameters_table": {"path": name, "sha256": hashlib.sha256(data).hexdigest(),
                                "rows": len(order)}}
    return out, data

"""The finite network of a truncation (``certify design --cells N``).

A design for N cells per sub-network is a design for a finite network,
and the certificate must embed that network, so that ``certify check``
folds exactly what was designed. `finite_network` writes it: cell n ≤ N
of sub-network G becomes the plain node ``G_n`` with its class, safe set
and in-neighbours (links followed); the finite nodes stay as they are.

A cell beyond the cut that a kept cell reads is *free*, as in
``certify simulate``: it may be anywhere in its safe set. It becomes
the plain node ``G_n`` of the class ``<class>_free``: the same states,
state set and output map, no internal inputs, and the dynamics
x⁺ = (x + u)/2 with u ranging over the corner values of the free
nodes' safe sets, so that
its controller keeps it anywhere there and its gains (κ = 1/2) are
derived and proven like any other. Its in-neighbours beyond the cut are
not followed: the free node stands for all of them.
"""

from __future__ import annotations

import dataclasses
from fractions import Fraction

from ..errors import DesignError
from ..check.limits import LIMITS
from ..check.network import INF_NORM, NAME, SubsystemClass

__all__ = ["finite_network", "truncated", "node_name", "FREE"]

FREE = "_free"


def node_name(subnet, cell):
    """Return the plain node name of a sub-network's cell: ``G1_3``."""
    return f"{subnet}_{cell}"


def _free_class(cls):
    """Return the class of a free cell of class `cls`."""
    inputs = tuple(f"{x}_u" for x in cls.states)
    dynamics = tuple(("div", ("add", ("var", x), ("var", u)), ("num", Fraction(2)))
                     for x, u in zip(cls.states, inputs))
    return SubsystemClass(cls.name + FREE, cls.states, inputs, (), cls.outputs, dynamics,
                          cls.output_map, cls.state_set, (), cls.safe_set, INF_NORM, None,
                          INF_NORM)


def finite_network(network, cells):
    """Return the finite network of cells 1..`cells` of every sub-network.

    Parameters
    ----------
    network : certify.check.network.Network
        A loaded spec (its omitted gains already derived).
    cells : int
        Cells kept per sub-network.

    Returns
    -------
    certify.check.network.Network
        Only classes and plain nodes; the free classes' gains are left
        to derive (`certify.spec.derive_omitted`).

    Raises
    ------
    DesignError
        For a network with CSV tables, a name that is taken, or more
        nodes than a certificate may carry.
    """
    if not isinstance(cells, int) or cells < 1:
        raise DesignError("cells must be a positive integer", key="--cells", value=cells)
    if network.tables:
        raise DesignError("--cells truncates sub-networks; this network has CSV tables",
                          key="--cells", fix="drop --cells: a table network is finite already")
    kept = len(network.subnetworks) * cells + len(network.nodes)
    if kept > LIMITS["nodes"]:
        raise DesignError(f"the truncation has {kept} nodes, more than the "
                          f"{LIMITS['nodes']} a certificate may carry", key="--cells",
                          value=cells, fix=f"use at most {LIMITS['nodes'] // max(1, len(network.subnetworks))} cells")
    nodes, free, classes = {}, {}, dict(network.classes)

    def source(ref):
        real = network._real(ref)
        if isinstance(real, str):
            return real
        subnet, cell = real
        name = node_name(subnet, cell)
        if cell > cells and name not in free:
            cls = network.classes[network._class_of(network._base(real)).name]
            classes.setdefault(cls.name + FREE, _free_class(cls))
            free[name] = (cls.name + FREE, network.subnetworks[subnet]["safe_set"])
        return name

    for subnet, sub in network.subnetworks.items():
        for cell in range(1, cells + 1):
            cls = network._class_of(network._base((subnet, cell))).name
            nodes[node_name(subnet, cell)] = {
                "class": cls, "safe_set": sub["safe_set"],
                "neighbours": [source(r) for r in network.neighbours_of(subnet, cell)]}
    for name, entry in network.nodes.items():
        nodes[name] = {**entry, "neighbours": [source(r) for r in entry["neighbours"]]}
    for name, (cls, safe) in free.items():
        nodes[name] = {"class": cls, "neighbours": [], "safe_set": safe}
    clash = [n for n in list(nodes) + list(classes) if not NAME.fullmatch(n)]
    taken = set(network.nodes) & ({node_name(s, c) for s in network.subnetworks
                                   for c in range(1, cells + 1)} | set(free))
    if clash or taken or len(set(classes)) != len(classes) or \
            any(c.endswith(FREE) for c in network.classes):
        raise DesignError("the truncation's names clash: "
                          f"{sorted(set(clash) | taken)[:4] or 'a class ends in _free'}",
                          key="--cells", fix="rename the node or class")
    for name, cls in list(classes.items()):
        if name.endswith(FREE):
            # u takes every corner value of every free node's safe set: each
            # node can then stay anywhere in its own box, since x+ = (x + u)/2
            safe = [n["safe_set"] or cls.safe_set for n in nodes.values() if n["class"] == name]
            values = [tuple(sorted({v for b in safe for v in b[k]})) for k in range(len(cls.states))]
            classes[name] = dataclasses.replace(cls, input_set=tuple(("set", v) for v in values))
    return dataclasses.replace(network, classes=classes, subnetworks={}, nodes=nodes, links=())


def truncated(network, cells):
    """Return the finite network of a truncation, its free gains derived.

    What ``lyapunov = auto`` chose for the network's classes
    (`certify.spec.derivation`) carries over.
    """
    from .. import spec
    out = spec.derive_omitted(finite_network(network, cells))
    spec._remember(out, {**spec.derivation(network), **spec.derivation(out)})
    return out

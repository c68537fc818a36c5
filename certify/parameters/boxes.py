"""W_i of each class: the internal-input boxes the design validates gains on.

Search side. The gains (16)–(18) of a class hold on X × U × W, W the hull
over every node of the class of its in-neighbours' output ranges
(W_i ⊇ h_j(X_j)). The kernel computes its own W where it proves gains
(`certify.check.obligations`) and per node for a controller
(`certify.check.controller.internal_box`); these are the design's, from
the kernel's exact enclosures.
"""

from __future__ import annotations

import functools

from ..check.interval import enclose, hull, slot_hulls

__all__ = ["internal_box", "internal_boxes"]


def internal_box(network, class_name, quotient=None):
    """Return W_i of a class: per slot, the hull of h_j(X_j).

    Over every quotient node of the class, the hull of the ranges of its
    in-neighbours' output maps over their state sets (W_i ⊇ h_j(X_j)).

    Returns
    -------
    tuple of (Fraction, Fraction) or None
        One interval per internal input, in ``cls.internal`` order; None
        if no node of the network has the class.
    """
    w = internal_boxes(quotient or network.quotient()).get(class_name)
    if isinstance(w, ZeroDivisionError):
        raise w
    return w


def internal_boxes(q):
    """Return {class name: W_i} for every class, in one pass over q.

    A class whose in-neighbour's h is undefined on its state set maps to
    the ZeroDivisionError instead of a box.
    """
    out = {}

    @functools.cache   # h_j(X_j) once per source node
    def image(s):
        src = q.nodes[s].cls
        return [enclose(t, dict(zip(src.states, src.state_set))) for t in src.output_map]
    for name, node in q.nodes.items():
        c = node.cls.name
        try:
            if not isinstance(out.get(c), ZeroDivisionError):   # once undefined, it stays
                ivs = slot_hulls(q, name, image)
                out[c] = tuple(map(hull, out.get(c, ivs), ivs))
        except ZeroDivisionError as err:
            out[c] = err
    return out

"""Controller files: certify's own JSON format and SCOTS v0.2 text.

certify's format (``certify-controller/1``) is one JSON object::

    {"format": "certify-controller/1",
     "node": "G1.odd", "class": "odd",
     "payload_sha256": "<sha256 hex of the certificate payload>",
     "states": ["x"], "inputs": ["u"],
     "grid": {"eta": ["1/10"], "first": [50], "count": [101]},
     "input_values": [["0"], ["1"]],
     "winning": [[1, 13, [1]], [14, 45, [0, 1]], [46, 99, [0]]]}

The grid points are k·η for k = first .. first + count − 1 per state
dimension, each the centre of the closed cell k·η ± η/2; cells are indexed
from 0 with the first dimension fastest (as SCOTS does). ``winning`` lists
runs of consecutive cell indices [first, last] that allow the same input
indices (into ``input_values``). Every number is an integer or a "p/q"
string; the file never holds a float.

SCOTS v0.2 StaticController files (``docs/controllers.md``) carry
doubles printed at 17 significant digits. Reading takes each as the
shortest decimal that rounds to the same double (``0.10000000000000001``
is read as ``0.1``, i.e. exactly 1/10), which is what the value was meant
to be; ``certify.check.scots.shortest_decimal`` does it in integer
arithmetic. Writing prints ``format(float(v), ".17g")``; the state spacing
is chosen so that it reads back as a decimal no coarser than the
certificate's η^x (`scots_eta`).
"""

from __future__ import annotations

import json
import math
from fractions import Fraction
from pathlib import Path

import numpy as np

from ..check.controller import FORMAT, read_controller
from ..check.errors import FormatError
from ..rationals import write_rational
from .safety import LocalController

__all__ = ["write_certify", "write_scots", "read_local", "certify_text", "scots_text",
           "scots_eta", "file_name"]


def _runs(allowed):
    """Return the winning runs [first, last, inputs] of an allowed matrix.

    A run ends where the next winning cell is not the next index or allows
    other inputs; both are found for all cells at once (numpy), so Python
    only loops over the runs.
    """
    allowed = np.asarray(allowed, dtype=bool)
    win = np.flatnonzero(allowed.any(axis=1))
    if not len(win):
        return []
    rows = allowed[win]
    start = np.empty(len(win), dtype=bool)
    start[0] = True
    np.not_equal(win[1:], win[:-1] + 1, out=start[1:])
    start[1:] |= (rows[1:] != rows[:-1]).any(axis=1)
    firsts = np.flatnonzero(start)
    lasts = np.append(firsts[1:], len(win)) - 1
    return [[int(win[a]), int(win[b]), np.flatnonzero(rows[a]).tolist()]
            for a, b in zip(firsts.tolist(), lasts.tolist())]


def certify_text(controller, states, inputs):
    """Return a controller in certify's JSON format.

    Parameters
    ----------
    controller : LocalController
    states, inputs : sequence of str
        The class's state and input names.
    """
    g = controller.grid
    data = {"format": FORMAT, "node": controller.node, "class": controller.cls,
            "payload_sha256": controller.payload_sha256 or "",
            "states": list(states), "inputs": list(inputs),
            "grid": {"eta": [write_rational(e) for e in g.eta], "first": list(g.first),
                     "count": list(g.count)},
            "input_values": [[write_rational(v) for v in u] for u in controller.inputs],
            "winning": _runs(controller.allowed)}
    return json.dumps(data, separators=(",", ":")) + "\n"


def file_name(node, suffix=".json"):
    """Return a portable file name for a node's controller.

    A cell node's ``:`` (``G1:2``) is not portable (Windows, macOS
    Finder), so it is written ``-``, which no spec name may hold; readers
    take the node recorded inside the file, never its name.
    """
    return node.replace(":", "-") + suffix


def write_certify(controller, path, states, inputs):
    """Write a controller in certify's JSON format."""
    Path(path).write_text(certify_text(controller, states, inputs))


def scots_eta(eta):
    """Return the spacing to use in a SCOTS file: a short decimal ≤ η.

    The double printed for it reads back (shortest decimal) as a value no
    larger than η, so the file's grid is never coarser than the
    certificate's.
    """
    eta = Fraction(eta)
    x = float(eta)
    while Fraction(repr(x)) > eta:
        x = math.nextafter(x, 0.0)
    return Fraction(repr(x))


def _g(v):
    return format(float(v), ".17g")


def scots_text(controller):
    """Return a controller as SCOTS v0.2 StaticController text.

    The input alphabet must be a uniform grid (as SCOTS requires); a
    one-dimensional finite set {0, 1} is ``ETA 1, LOWER_LEFT 0,
    UPPER_RIGHT 1``.
    """
    g = controller.grid
    if not controller.inputs[0]:
        raise FormatError("SCOTS needs at least one input dimension",
                          fix="write certify's format (--format certify) for a class without inputs")
    vals = [sorted({u[d] for u in controller.inputs}) for d in range(len(controller.inputs[0]))]
    u_eta, u_first, u_count = [], [], []
    for axis in vals:
        step = min((b - a for a, b in zip(axis, axis[1:])), default=Fraction(1))
        ks = [v / step for v in axis]
        if any(k.denominator != 1 for k in ks):
            raise FormatError("SCOTS needs the input values on a uniform grid",
                              value=[str(v) for v in axis])
        u_eta.append(step)
        u_first.append(int(ks[0]))
        u_count.append(int(ks[-1]) - int(ks[0]) + 1)
    # SCOTS indexes the input grid with the first dimension fastest.
    index_of = {}
    for j, u in enumerate(controller.inputs):
        idx, stride = 0, 1
        for d, v in enumerate(u):
            idx += (int(v / u_eta[d]) - u_first[d]) * stride
            stride *= u_count[d]
        index_of[j] = idx
    total_u = math.prod(u_count)
    lines = ["#SCOTS:v0.2", "#TYPE:STATICCONTROLLER"]

    def grid_block(eta, first, count):
        dim = len(eta)
        out = ["#TYPE:UNIFORMGRID", "#MEMBER:DIM", str(dim)]
        for tag, values in (("ETA", eta), ("LOWER_LEFT", [f * e for f, e in zip(first, eta)]),
                            ("UPPER_RIGHT", [(f + c - 1) * e for f, c, e in zip(first, count, eta)])):
            out += [f"#VECTOR:{tag}", f"#BEGIN:{dim}"] + [_g(v) for v in values] + ["#END"]
        return out

    lines += ["#SCOTS:STATE_SPACE"] + grid_block(g.eta, g.first, g.count)
    lines += ["#SCOTS:INPUT_SPACE"] + grid_block(u_eta, u_first, u_count)
    lines += ["#TYPE:WINNINGDOMAIN", "#SCOTS:i (state) j_0 ... j_n (valid inputs)",
              "#MATRIX:DATA", f"#BEGIN:{g.size} {total_u}"]
    for i in np.flatnonzero(controller.winning):
        js = sorted(index_of[int(j)] for j in np.flatnonzero(controller.allowed[i]))
        lines.append(f"{i} " + " ".join(str(j) for j in js) + " ")
    lines.append("#END")
    return "\n".join(lines) + "\n"


def write_scots(controller, path):
    """Write a controller as a SCOTS v0.2 StaticController file."""
    Path(path).write_text(scots_text(controller))


def read_local(path, node=None):
    """Read a controller file (either format) as a LocalController.

    Parameters
    ----------
    path : str or Path
    node : str, optional
        The node to record for a SCOTS file (which names none).
    """
    from ..check.verify import open_input

    with open_input(path) as fh:      # streamed: a SCOTS file is read line by line
        return LocalController.from_check(read_controller(fh, str(path)), node)

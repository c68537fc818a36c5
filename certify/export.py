"""Checked controllers for deployment: a C header, CSV or NPZ.

`c_header` writes one C99 header with no dependencies (not even
``<math.h>``) and no dynamic memory: the grid, the winning cells as runs
of consecutive cell indices, a bitset of allowed inputs per run (every
cell of a run allows the same inputs, so this is the per-cell bitset,
run-length encoded), and ``int NAME_controller(const double *x,
unsigned char *allowed)``. The exporters never check anything: the
command that calls them (``certify export``) runs the kernel first.
"""

from __future__ import annotations

import csv
import io
import re
from fractions import Fraction

import numpy as np

__all__ = ["c_header", "csv_text", "write_npz", "c_name", "runs"]


def c_name(text):
    """Return a C identifier made from a node name (``G1.odd`` -> ``g1_odd``)."""
    name = re.sub(r"[^A-Za-z0-9_]", "_", text).lower()
    return name if re.match(r"[a-z_]", name) else f"n_{name}"


def runs(ctrl):
    """Return [(first, last, input indices)] of consecutive winning cells."""
    out = []
    for i in np.flatnonzero(ctrl.winning):
        js = tuple(int(j) for j in np.flatnonzero(ctrl.allowed[i]))
        if out and out[-1][1] == i - 1 and out[-1][2] == js:
            out[-1][1] = int(i)
        else:
            out.append([int(i), int(i), js])
    return [tuple(r) for r in out]


def _d(q):
    """A double literal for a rational (the nearest double, 17 digits)."""
    text = format(float(Fraction(q)), ".17g")
    return text if any(c in text for c in ".en") else text + ".0"


def _show(u):
    return "(" + ", ".join(str(v) for v in u) + ")"


def c_header(ctrl, prefix, *, node, payload_sha256, version, states, inputs):
    """Return a C99 header for one checked local controller.

    Parameters
    ----------
    ctrl : LocalController
    prefix : str
        A C identifier: the function is ``PREFIX_controller`` and the
        macros ``PREFIX_DIM``, ``PREFIX_INPUTS``.
    node, payload_sha256, version : str
        Stated in the first lines.
    states, inputs : sequence of str
        The class's state and input names, for the comments.
    """
    p, P = prefix, prefix.upper()
    g = ctrl.grid
    dim, m = len(g.eta), len(ctrl.inputs)
    nbytes = max(1, (m + 7) // 8)
    rs = runs(ctrl)
    sets = sorted({r[2] for r in rs})
    set_of = {s: k for k, s in enumerate(sets)}

    def bits(js):
        b = [0] * nbytes
        for j in js:
            b[j // 8] |= 1 << (j % 8)
        return "{" + ", ".join(f"0x{x:02x}" for x in b) + "}"

    lines = [
        f"/* certificate payload sha256: {payload_sha256}",
        f" * node: {node} (its controller passed certify check-controller for this certificate)",
        f" * certify --version: certify {version}",
        " *",
        f" * {p}_controller(x, allowed): x holds the {dim} state(s) "
        f"({', '.join(states)}); on return 1,",
        f" * allowed[j] is 1 if input value j may be applied and 0 if not, j = 0 .. {m - 1}:",
    ]
    lines += [f" *   {j}: {', '.join(inputs)} = {_show(u)}" for j, u in enumerate(ctrl.inputs)]
    lines += [
        " * x is assigned to a winning closed cell k*eta +- eta/2 that contains it (a",
        " * point on a shared face may go to either; faces are computed in double",
        " * precision). Outside the winning domain, or for NaN, it returns 0 and writes",
        " * nothing to allowed. C99, no library calls, no dynamic memory.",
        " */",
        f"#ifndef {P}_CONTROLLER_H",
        f"#define {P}_CONTROLLER_H",
        "",
        f"#define {P}_DIM {dim}",
        f"#define {P}_INPUTS {m}",
    ] + ([f"#define {p}_DIM {P}_DIM", f"#define {p}_INPUTS {P}_INPUTS"] if p != P else []) + [
        f"#define {P}_RUNS {len(rs)}",
        f"#define {P}_WINNING_CELLS {int(ctrl.winning.sum())}",
        "",
        f"static const double {p}_eta[{dim}] = {{{', '.join(_d(e) for e in g.eta)}}};",
        f"static const long {p}_first[{dim}] = {{{', '.join(str(f) for f in g.first)}}};",
        f"static const long {p}_count[{dim}] = {{{', '.join(str(c) for c in g.count)}}};",
        f"/* the input alphabet, in the order of the controller file's input_values */",
        f"static const double {p}_input_values[{max(m, 1)}][{max(len(ctrl.inputs[0]), 1)}] = {{"
        + ", ".join("{" + (", ".join(_d(v) for v in u) or "0.0") + "}" for u in ctrl.inputs)
        + "};",
        f"/* winning cells: runs [run_first, run_last] of cell indices (first dimension",
        f" * fastest), each with the bitset {p}_sets[run_set] of its allowed inputs */",
        f"static const unsigned long {p}_run_first[{max(len(rs), 1)}] = {{"
        + (", ".join(str(r[0]) for r in rs) or "0") + "};",
        f"static const unsigned long {p}_run_last[{max(len(rs), 1)}] = {{"
        + (", ".join(str(r[1]) for r in rs) or "0") + "};",
        f"static const unsigned short {p}_run_set[{max(len(rs), 1)}] = {{"
        + (", ".join(str(set_of[r[2]]) for r in rs) or "0") + "};",
        f"static const unsigned char {p}_sets[{max(len(sets), 1)}][{nbytes}] = {{"
        + (", ".join(bits(s) for s in sets) or "{0}") + "};",
        "",
        f"static inline long {p}_floor_(double t)",
        "{",
        "    long f = (long)t;",
        "    return ((double)f > t) ? f - 1 : f;",
        "}",
        "",
        f"/* the run holding a cell index, or -1 */",
        f"static inline long {p}_run_of_(unsigned long cell)",
        "{",
        f"    long lo = 0, hi = (long){P}_RUNS - 1;",
        f"    if ({P}_WINNING_CELLS == 0) return -1;",
        "    while (lo <= hi) {",
        "        long mid = lo + (hi - lo) / 2;",
        f"        if (cell < {p}_run_first[mid]) hi = mid - 1;",
        f"        else if (cell > {p}_run_last[mid]) lo = mid + 1;",
        "        else return mid;",
        "    }",
        "    return -1;",
        "}",
        "",
        f"static inline int {p}_controller(const double *x, unsigned char *allowed)",
        "{",
        f"    long klo[{P}_DIM], khi[{P}_DIM], k[{P}_DIM];",
        "    int d;",
        f"    for (d = 0; d < {P}_DIM; d++) {{",
        f"        double t;",
        "        if (!(x[d] == x[d])) return 0;             /* NaN */",
        f"        t = x[d] / {p}_eta[d];",
        f"        if (!(t >= (double){p}_first[d] - 1.0 && "
        f"t <= (double)({p}_first[d] + {p}_count[d]))) return 0;",
        f"        klo[d] = -{p}_floor_(0.5 - t);                 /* ceil(t - 1/2) */",
        f"        khi[d] = {p}_floor_(t + 0.5);",
        f"        if (klo[d] < {p}_first[d]) klo[d] = {p}_first[d];",
        f"        if (khi[d] > {p}_first[d] + {p}_count[d] - 1) "
        f"khi[d] = {p}_first[d] + {p}_count[d] - 1;",
        "        if (klo[d] > khi[d]) return 0;",
        "        k[d] = klo[d];",
        "    }",
        "    for (;;) {                                  /* every cell whose closure holds x */",
        "        unsigned long cell = 0, stride = 1;",
        "        long run;",
        f"        for (d = 0; d < {P}_DIM; d++) {{",
        f"            cell += (unsigned long)(k[d] - {p}_first[d]) * stride;",
        f"            stride *= (unsigned long){p}_count[d];",
        "        }",
        f"        run = {p}_run_of_(cell);",
        "        if (run >= 0) {",
        "            int j;",
        f"            const unsigned char *bits = {p}_sets[{p}_run_set[run]];",
        f"            for (j = 0; j < {P}_INPUTS; j++)",
        "                allowed[j] = (unsigned char)((bits[j / 8] >> (j % 8)) & 1);",
        "            return 1;",
        "        }",
        f"        for (d = 0; d < {P}_DIM; d++) {{",
        "            if (k[d] < khi[d]) { k[d]++; break; }",
        "            k[d] = klo[d];",
        "        }",
        f"        if (d == {P}_DIM) return 0;",
        "    }",
        "}",
        "",
        f"#endif /* {P}_CONTROLLER_H */",
    ]
    return "\n".join(lines) + "\n"


def csv_text(ctrl, states, inputs):
    """Return one CSV row per winning cell: index, coordinates, inputs.

    Columns: ``cell`` (the index, first dimension fastest), ``k_<state>``
    (integer grid coordinates: the cell is k·η ± η/2), ``<state>``
    (the centre k·η as an exact rational), then one 0/1 column per input
    value, named ``<inputs>=(<values>)``, in the file's order.
    """
    g = ctrl.grid
    buf = io.StringIO()
    out = csv.writer(buf, lineterminator="\n")
    names = ",".join(inputs)
    out.writerow(["cell"] + [f"k_{s}" for s in states] + list(states)
                 + [f"{names}={_show(u)}" for u in ctrl.inputs])
    for i in np.flatnonzero(ctrl.winning):
        ks = g.unravel(int(i))
        out.writerow([int(i)] + list(ks) + [str(k * e) for k, e in zip(ks, g.eta)]
                     + [int(b) for b in ctrl.allowed[i]])
    return buf.getvalue()


def write_npz(ctrl, path, *, node, payload_sha256, version, states, inputs):
    """Write the grid and a boolean array of allowed inputs as NPZ.

    Arrays: ``allowed`` of shape ``count + (inputs,)``, indexed by
    ``k - first`` per dimension then the input; ``eta`` (nearest
    doubles) and ``eta_exact`` ("p/q" strings); ``first``, ``count``;
    ``input_values``; ``states``, ``inputs``; ``node``,
    ``payload_sha256``, ``version``. No object arrays: it loads without
    ``allow_pickle``.
    """
    g = ctrl.grid
    dim = len(g.eta)
    allowed = ctrl.allowed.reshape(tuple(reversed(g.count)) + (len(ctrl.inputs),))
    allowed = np.transpose(allowed, tuple(reversed(range(dim))) + (dim,))
    values = np.array([[float(v) for v in u] for u in ctrl.inputs], dtype=float)
    np.savez_compressed(
        path, allowed=np.ascontiguousarray(allowed, dtype=bool),
        eta=np.array([float(e) for e in g.eta]), eta_exact=np.array([str(e) for e in g.eta]),
        first=np.array(g.first, dtype=np.int64), count=np.array(g.count, dtype=np.int64),
        input_values=values.reshape(len(ctrl.inputs), -1),
        states=np.array(list(states), dtype=str), inputs=np.array(list(inputs), dtype=str),
        node=np.array(node), payload_sha256=np.array(payload_sha256),
        version=np.array(version))

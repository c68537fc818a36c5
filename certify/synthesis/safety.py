"""Maximally permissive safety controllers and their composition (32).

`synthesize_safety` computes, on a local symbolic model, the largest
controlled-invariant set of cells inside the safe set: the greatest fixed
point of W ↦ {cells of W with an input whose successor box lies in W},
keeping every input that is valid in the fixed point (maximal
permissiveness). Each iteration is array arithmetic: a summed-area table
of the losing cells answers "does this index box hold a losing cell?" in
2^n lookups per (cell, input), so no transition list is ever formed.

`synthesize_design` does the same for all nodes of a design at once:
every one-dimensional affine node goes into one vectorized numpy batch
(one array of cells, one prefix sum per iteration for all of them), so
the per-call cost of numpy is paid once per design, not once per node.

`ComposedController` is the controller (32) of the Proposition on
composed controllers, C(x) = {u : u_i ∈ C_i(x_i) for all i}, C(Out) = ∅,
with each C_i refined to the concrete subsystem by u = û: a concrete
state gets the inputs of the cell it lies in.
"""

from __future__ import annotations

from dataclasses import dataclass
from fractions import Fraction

import numpy as np

from . import abstraction as _abs
from ..check import expr
from ..check.controller import Controller, Grid

__all__ = ["LocalController", "ComposedController", "synthesize_safety", "synthesize_design"]


@dataclass(frozen=True)
class LocalController:
    """A local safety controller on a grid.

    Attributes
    ----------
    node : str or None
        The quotient node it is for (None for a foreign file).
    cls : str or None
        The class name.
    grid : Grid
    inputs : tuple
        The input alphabet, tuples of Fraction.
    allowed : ndarray of bool, shape (cells, inputs)
        ``allowed[i, j]``: input j is valid in cell i.
    payload_sha256 : str or None
        The certificate payload it was synthesized for.
    """

    node: object
    cls: object
    grid: Grid
    inputs: tuple
    allowed: np.ndarray
    payload_sha256: object = None

    @property
    def winning(self):
        """Return the winning cells as a boolean mask."""
        return self.allowed.any(axis=1)

    def cell_of(self, x):
        """Return the cell index of a concrete state, or -1 off the grid.

        Parameters
        ----------
        x : array_like, shape (dims,) or (n, dims)
            Concrete states; a state on a cell face goes to the upper cell
            (either is valid: both cells' inputs keep it safe).
        """
        x = np.asarray(x, dtype=np.float64)
        flat = x.reshape(-1, len(self.grid.eta))
        index = np.zeros(len(flat), dtype=np.int64)
        ok = np.ones(len(flat), dtype=bool)
        stride = 1
        for d, (e, f, c) in enumerate(zip(self.grid.eta, self.grid.first, self.grid.count)):
            k = np.floor(flat[:, d] / float(e) + 0.5).astype(np.int64) - f
            ok &= (k >= 0) & (k < c)
            index += np.clip(k, 0, c - 1) * stride
            stride *= c
        out = np.where(ok, index, -1)
        return out if x.ndim > 1 else int(out[0])

    def inputs_at(self, x):
        """Return the input indices allowed at a concrete state (u = û)."""
        i = self.cell_of(x)
        return [] if i < 0 else [int(j) for j in np.flatnonzero(self.allowed[i])]

    def to_check(self):
        """Return the trusted checker's view of this controller."""
        rows = {int(i): tuple(int(j) for j in np.flatnonzero(self.allowed[i]))
                for i in np.flatnonzero(self.winning)}
        return Controller("certify", self.node, self.cls, self.payload_sha256, self.grid,
                          tuple(self.inputs), rows)

    @classmethod
    def from_check(cls, controller, node=None):
        """Build a LocalController from a file the checker read."""
        allowed = np.zeros((controller.grid.size, len(controller.inputs)), dtype=bool)
        for i, js in controller.winning.items():
            allowed[i, list(js)] = True
        return cls(controller.node or node, controller.cls, controller.grid,
                   controller.inputs, allowed, controller.payload_sha256)


def _losing_counts(losing, grid, lo, hi):
    """Count losing cells in the boxes [lo, hi] (relative, inclusive)."""
    shape = tuple(c + 1 for c in grid.count)
    table = np.zeros(shape, dtype=np.int64, order="F")
    table[tuple(slice(1, None) for _ in shape)] = losing.reshape(grid.count, order="F")
    for axis in range(len(shape)):
        np.cumsum(table, axis=axis, out=table)
    flat = table.ravel(order="F")
    strides = np.cumprod((1,) + shape[:-1])
    dims = len(shape)
    total = np.zeros(lo.shape[:-1], dtype=np.int64)
    for corner in range(1 << dims):
        index = np.zeros(lo.shape[:-1], dtype=np.int64)
        sign = 1
        for d in range(dims):
            if corner >> d & 1:
                index += (hi[..., d].astype(np.int64) + 1) * strides[d]
            else:
                index += lo[..., d].astype(np.int64) * strides[d]
                sign = -sign
        total += sign * flat[index]
    return total


def synthesize_safety(abstraction, payload_sha256=None):
    """Compute the maximally permissive safety controller of a model.

    Parameters
    ----------
    abstraction : Abstraction
        The local symbolic model.
    payload_sha256 : str, optional
        The certificate payload it is for, recorded in the controller.

    Returns
    -------
    LocalController
        Winning cells are the largest controlled-invariant set inside the
        safe set; every input valid there is kept.
    """
    grid = abstraction.grid
    count = np.asarray(grid.count, dtype=np.int32)
    inside = ((abstraction.lo >= 0) & (abstraction.hi <= count - 1)).all(axis=-1)
    # Clipped once: a box that leaves the grid is already excluded by `inside`.
    lo = np.clip(abstraction.lo, 0, count - 1)
    hi = np.clip(abstraction.hi, 0, count - 1)
    if len(grid.count) == 1:
        lo, hi = lo[..., 0], hi[..., 0] + 1
    win = abstraction.safe.copy()
    while True:
        if len(grid.count) == 1:
            # Prefix sums of the losing cells: a box [a, b] is clean iff L[b+1] == L[a].
            prefix = np.zeros(grid.size + 1, dtype=np.int32)
            np.cumsum(~win, out=prefix[1:])
            clean = prefix[hi] == prefix[lo]
        else:
            clean = _losing_counts(~win, grid, lo, hi) == 0
        allowed = clean & inside & win[:, None]
        new = allowed.any(axis=1)
        if np.array_equal(new, win):
            break
        win = new
    return LocalController(abstraction.node, abstraction.cls.name, grid,
                           abstraction.inputs, allowed, payload_sha256)


BATCH_CELLS = 1 << 15     # cells per vectorized batch


def _output_hull(node, dyn):
    """Return the hull of a node's output map over its safe set."""
    box = dict(zip(node.cls.states, node.safe_set))
    out = []
    for form, tree in zip(dyn.outputs, node.cls.output_map):
        if form is None:
            out.append(expr.interval(tree, box))
            continue
        coeffs, lo = form
        hi = lo
        for name, c in coeffs.items():
            a, b = box[name]
            lo, hi = (lo + c * a, hi + c * b) if c >= 0 else (lo + c * b, hi + c * a)
        out.append((lo, hi))
    return out


def _internal_boxes(quotient, names):
    """Return every node's internal-input box (as `internal_box`), in one pass."""
    slots = {}
    for e in quotient.edges:
        slots.setdefault(e.target, {}).setdefault(e.slot, set()).add(e.source)
    hulls, out = {}, {}
    for name in names:
        box = []
        for slot in sorted(slots.get(name, {})):
            hull = None
            for s in sorted(slots[name][slot]):
                if s not in hulls:
                    hulls[s] = _output_hull(quotient.nodes[s], _abs.compiled(quotient.nodes[s].cls))
                ivs = hulls[s]
                hull = ivs if hull is None else [(min(a[0], b[0]), max(a[1], b[1]))
                                                 for a, b in zip(hull, ivs)]
            box.extend(hull)
        out[name] = tuple(box)
    return out


def _prepare(node, eta_x, eta_u, wbox):
    """Return the integer data of a 1-D exact batch member, or None."""
    cls = node.cls
    dyn = _abs.compiled(cls)
    if len(cls.states) != 1 or dyn.forms is None:
        return None
    grid = _abs.state_grid(node.safe_set, eta_x)
    inputs = _abs.input_alphabet(cls, eta_u)
    rows = _abs.affine_rows(dyn, grid, inputs, wbox)
    if rows is None:
        return None
    (ip,), lo, hi, scale, flat = rows[0]
    # Safe: the whole cell in S_i and in X_i (as `abstract`), as a range of r.
    (e,), (f,) = grid.eta, grid.first
    k_min = max(_abs._ceil(b[0] / e + Fraction(1, 2)) for b in (node.safe_set[0], cls.state_set[0]))
    k_max = min(_abs._floor(b[1] / e - Fraction(1, 2)) for b in (node.safe_set[0], cls.state_set[0]))
    return grid, inputs, (ip, lo, hi, scale, flat, k_min - f, k_max - f)


def _batch_1d(members):
    """Solve many 1-D safety games in one array; return allowed per member."""
    count = [m[0].count[0] for m in members]
    data = [m[2] for m in members]
    n_in, total = len(members[0][1]), sum(count)
    counts = np.array(count, dtype=np.int64)

    def per(values):
        # One value per member, spread over its cells (a plain int when all agree).
        if all(v == values[0] for v in values):
            return values[0]
        return np.repeat(np.array(values, dtype=np.int64), counts)

    offset = [0] * len(count)
    for k in range(1, len(count)):
        offset[k] = offset[k - 1] + count[k - 1]
    base = per(offset)
    r = np.arange(total, dtype=np.int64) - base
    num = per([d[0] for d in data]) * r
    div, size = per([d[3] for d in data]), per(count)
    flat = per([int(d[4]) for d in data])
    lo = np.empty((n_in, total), dtype=np.int64)
    hi = np.empty((n_in, total), dtype=np.int64)
    inside = np.empty((n_in, total), dtype=bool)
    for t in range(n_in):
        k_lo = (num + per([d[1][t] for d in data])) // div
        k_hi = (num + per([d[2][t] for d in data])) // div
        if np.any(flat):                     # flat on a face: both sides
            swap = np.asarray(flat, dtype=bool)
            k_lo, k_hi = (np.where(swap, np.minimum(k_lo, k_hi), k_lo),
                          np.where(swap, np.maximum(k_lo, k_hi), k_hi))
        ok = inside[t]
        np.greater_equal(k_lo, 0, out=ok)
        ok &= k_hi < size
        # Indices into one prefix sum of all members; a box off its grid is excluded.
        np.add(k_lo, base, out=lo[t])
        np.add(k_hi, base + 1, out=hi[t])
        lo[t][~ok] = 0
        hi[t][~ok] = 0
    win = (r >= per([d[5] for d in data])) & (r <= per([d[6] for d in data]))
    prefix = np.zeros(total + 1, dtype=np.int64)
    while True:
        np.cumsum(~win, out=prefix[1:])
        allowed = (prefix.take(hi) == prefix.take(lo)) & inside & win
        new = allowed[0].copy()
        for row in allowed[1:]:
            new |= row
        if np.array_equal(new, win):
            break
        win = new
    return [allowed[:, o:o + c].T for o, c in zip(offset, count)]


def synthesize_design(quotient, etas, payload_sha256=None):
    """Synthesize the safety controllers of many nodes in one batch.

    Parameters
    ----------
    quotient : Quotient
        The network's quotient graph.
    etas : dict
        Node name to ``(eta_x, eta_u)``; every node listed is synthesized.
    payload_sha256 : str, optional
        Recorded in every controller.

    Returns
    -------
    dict
        Node name to its LocalController, equal to
        ``synthesize_safety(abstract(quotient, node, eta_x, eta_u))``.
    """
    wboxes = _internal_boxes(quotient, list(etas))
    prepared, groups, out = [], {}, {}
    for name, (eta_x, eta_u) in etas.items():
        node = quotient.nodes[name]
        # Nodes with the same class, sets, grid and internal box share their constants
        # (found by equality, not hashing: a Fraction's hash costs a modular inverse).
        key = (node.cls, node.safe_set, eta_x, eta_u, wboxes[name])
        for k, member in prepared:
            if k == key:
                break
        else:
            member = _prepare(node, eta_x, eta_u, wboxes[name])
            prepared.append((key, member))
        if member is None:
            out[name] = synthesize_safety(_abs.abstract(quotient, name, eta_x, eta_u),
                                          payload_sha256)
        else:
            groups.setdefault(len(member[1]), []).append((name, member))
    for group in groups.values():
        # Small nodes share one batch (numpy's per-call cost is paid once); large
        # ones go alone, so that the arrays of one batch stay in the cache.
        chunks, size = [[]], 0
        for item in group:
            cells = item[1][0].size
            if chunks[-1] and size + cells > BATCH_CELLS:
                chunks.append([])
                size = 0
            chunks[-1].append(item)
            size += cells
        for chunk in chunks:
            for (name, (grid, inputs, _)), allowed in zip(chunk, _batch_1d([m for _, m in chunk])):
                out[name] = LocalController(name, quotient.nodes[name].cls.name, grid, inputs,
                                            allowed, payload_sha256)
    return {name: out[name] for name in etas}


@dataclass(frozen=True)
class ComposedController:
    """The composed controller (32) of local controllers per node."""

    network: object
    controllers: dict       # quotient node name -> LocalController

    def __call__(self, states):
        """Return the allowed inputs of every cell, or None if x ∈ Out.

        Parameters
        ----------
        states : dict
            Cell reference (``"G1:3"``, ``(subnet, cell)`` or node name)
            to its concrete state.

        Returns
        -------
        dict or None
            Cell reference to the list of allowed input vectors; None when
            some cell is outside its controller's domain (C(Out) = ∅).
        """
        out = {}
        for ref, x in states.items():
            local = self.controllers[self.network.node_of(ref)]
            js = local.inputs_at(x)
            if not js:
                return None
            out[ref] = [local.inputs[j] for j in js]
        return out

    def contains(self, states, u):
        """Return whether u ∈ C(x): every u_i is allowed at its x_i."""
        allowed = self(states)
        return allowed is not None and all(
            tuple(Fraction(v) for v in u[ref]) in allowed[ref] for ref in states)

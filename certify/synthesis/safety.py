"""Maximally permissive safety controllers and their composition (32).

`synthesize_safety` computes, on a local symbolic model, the largest
controlled-invariant set of cells inside the safe set: the greatest fixed
point of W ↦ {cells of W with an input whose successor box lies in W},
keeping every input that is valid in the fixed point (maximal
permissiveness). Each iteration is array arithmetic: a summed-area table
of the losing cells answers "does this index box hold a losing cell?" in
2^n lookups per (cell, input), so no transition list is ever formed.

`synthesize_design` does the same for all nodes of a design at once:
each distinct model is solved once; a one-dimensional affine one on runs
of cells (`certify.synthesis.runs`, O(runs × inputs) per iteration), and
when its winning set breaks into many runs, in one vectorized numpy batch
with the others (one array of cells, one prefix sum per iteration for all
of them), so the per-call cost of numpy is paid once per design.

`ComposedController` is the controller (32) of the Proposition on
composed controllers, C(x) = {u : u_i ∈ C_i(x_i) for all i}, C(Out) = ∅,
with each C_i refined to the concrete subsystem by u = û: a concrete
state gets the inputs of the cell it lies in.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from fractions import Fraction

import numpy as np

from . import abstraction as _abs
from . import runs as _runs
from ..check import expr
from ..check.controller import Controller, Grid
from ..check.interval import enclose
from ..check.network import node_name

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
    box = None
    out = []
    for form, tree, pick in zip(dyn.outputs, node.cls.output_map, dyn.output_states):
        if pick is not None:                 # y = x_k: the safe interval itself
            out.append(node.safe_set[pick])
            continue
        if box is None:
            box = dict(zip(node.cls.states, node.safe_set))
        if form is None:
            out.append(enclose(tree, box))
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
        slots.setdefault(e.target, {}).setdefault(e.slot, []).append(e.source)
    by_node, by_model, out = {}, {}, {}
    for name in names:
        box = []
        node_slots = slots.get(name, {})
        for slot in sorted(node_slots):
            hull = None
            for s in node_slots[slot]:        # a hull does not depend on the order
                ivs = by_node.get(s)
                if ivs is None:
                    src = quotient.nodes[s]
                    # Sources of one class and one safe set (the same objects) share one hull.
                    model = (id(src.cls), id(src.safe_set))
                    ivs = by_model.get(model)
                    if ivs is None:
                        ivs = by_model[model] = _output_hull(src, _abs.compiled(src.cls))
                    by_node[s] = ivs
                if hull is None:
                    hull = ivs
                elif hull is not ivs:
                    hull = [a if a is b else (min(a[0], b[0]), max(a[1], b[1]))
                            for a, b in zip(hull, ivs)]
            box.extend(hull)
        out[name] = tuple(box)
    return out


def _grid_1d(box, eta):
    """Return `state_grid` of one interval, in integer arithmetic."""
    lo, hi = box
    n = eta.numerator if type(eta) is Fraction else 0
    if n > 0 and type(lo) is Fraction and type(hi) is Fraction:
        m = eta.denominator
        first = -((-lo.numerator * m) // (lo.denominator * n))
        count = (hi.numerator * m) // (hi.denominator * n) - first + 1
        if 0 < count <= _abs.MAX_CELLS:
            return Grid((eta,), (first,), (count,))
    return _abs.state_grid((box,), eta)       # the general path raises the errors


_ALPHABETS = {}


def _alphabet(cls, eta_u, key="eta_u"):
    """Return a class's input alphabet and its integers, made once per class.

    Returns
    -------
    (tuple, int, tuple)
        The alphabet (as `input_alphabet`), the lcm of its denominators,
        and per input the (numerator, denominator) of each value.
    """
    seen = _ALPHABETS.get(id(cls))
    if seen is not None and seen[0] is cls and seen[1] == eta_u:
        return seen[2]
    inputs = _abs.input_alphabet(cls, eta_u, key)
    ints = tuple(tuple((v.numerator, v.denominator) for v in u) for u in inputs)
    den = math.lcm(1, *(d for u in ints for _, d in u))
    if len(_ALPHABETS) >= 512:
        _ALPHABETS.clear()
    _ALPHABETS[id(cls)] = (cls, eta_u, (inputs, den, ints))
    return inputs, den, ints


def _rows_1d(dyn, grid, inputs, wbox, alphabet=None):
    """Return `affine_rows` of a one-state class: the same integers, fewer steps.

    The common denominator is G = 2·d·m·w (d of the class, η = n/m, w of
    the internal-input box and the inputs); see `affine_rows`. `alphabet`
    is the integer data of `_alphabet` (made here if not given).
    """
    (alpha,), beta, gamma, kappa = dyn.int_forms[0]
    eta = grid.eta[0]
    n, m, f = eta.numerator, eta.denominator, grid.first[0]
    if alphabet is None:
        ints = tuple(tuple((v.numerator, v.denominator) for v in u) for u in inputs)
        w_den = math.lcm(1, *(d for u in ints for _, d in u))
    else:
        w_den, ints = alphabet
    for a, b in wbox:
        w_den = math.lcm(w_den, a.denominator, b.denominator)
    per_dc = 2 * m * w_den
    g_all = dyn.denominator * per_dc
    a_g = alpha * n * 2 * w_den
    half = abs(a_g) // 2
    w_lo = w_hi = kappa * per_dc + a_g * f
    for c, (a, b) in zip(gamma, wbox):
        a = a.numerator * (per_dc // a.denominator)
        b = b.numerator * (per_dc // b.denominator)
        if c >= 0:
            w_lo, w_hi = w_lo + c * a, w_hi + c * b
        else:
            w_lo, w_hi = w_lo + c * b, w_hi + c * a
    off = g_all * n
    scale, ip, shift = 2 * off, 2 * m * a_g, off - 2 * f * off
    lo, hi = [], []
    for u in ints:
        bu = 0
        for b, (num, den) in zip(beta, u):
            bu += b * num * (per_dc // den)
        lo.append(2 * m * (w_lo - half + bu) + shift)
        hi.append(2 * m * (w_hi + half + bu) + shift - 2 * off)
    g = math.gcd(scale, ip, *lo, *hi)
    scale //= g
    ip //= g
    lo = [v // g for v in lo]
    hi = [v // g + scale - 1 for v in hi]
    if abs(ip) * grid.count[0] + max(map(abs, lo + hi)) + scale >= 1 << 62:
        return None
    return [([ip], lo, hi, scale, half == 0 and w_hi == w_lo)]


def _prepare(node, eta_x, eta_u, wbox):
    """Return the integer data of a 1-D exact batch member, or None."""
    cls = node.cls
    dyn = _abs.compiled(cls)
    if len(cls.states) != 1 or dyn.forms is None:
        return None
    grid = _grid_1d(node.safe_set[0], eta_x)
    inputs, u_den, u_ints = _alphabet(cls, eta_u, f"parameters.{node.name}.eta_u")
    rows = _rows_1d(dyn, grid, inputs, wbox, (u_den, u_ints))
    if rows is None:
        return None
    (ip,), lo, hi, scale, flat = rows[0]
    # Safe: the whole cell in S_i and in X_i (as `abstract`), as a range of r:
    # ceil(lo/η + 1/2) <= k <= floor(hi/η − 1/2), with lo = p/q and η = n/m.
    n, m = grid.eta[0].numerator, grid.eta[0].denominator
    (a, b), (c, d) = node.safe_set[0], cls.state_set[0]
    k_min = -min((-2 * a.numerator * m - a.denominator * n) // (2 * a.denominator * n),
                 (-2 * c.numerator * m - c.denominator * n) // (2 * c.denominator * n))
    k_max = min((2 * b.numerator * m - b.denominator * n) // (2 * b.denominator * n),
                (2 * d.numerator * m - d.denominator * n) // (2 * d.denominator * n))
    f = grid.first[0]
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


def _solve_1d(member):
    """Return a 1-D member's allowed matrix from its runs, or None."""
    grid, inputs, (ip, lo, hi, scale, flat, k_min, k_max) = member
    count = grid.count[0]
    runs = _runs.solve_runs([(ip, lo[t], hi[t], scale, flat) for t in range(len(inputs))],
                            max(k_min, 0), min(k_max, count - 1))
    return None if runs is None else _runs.fill(count, runs)


def synthesize_design(quotient, etas, payload_sha256=None):
    """Synthesize the safety controllers of many nodes in one batch.

    Nodes with the same dynamics, sets, grid and internal-input box have
    the same symbolic model, so each distinct model is solved once. A 1-D
    affine model is solved on runs of cells (`certify.synthesis.runs`);
    the others that are 1-D affine go into one vectorized numpy batch, and
    the rest take the per-node path.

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
        ``synthesize_safety(abstract(quotient, node, eta_x, eta_u))``; its
        ``allowed`` matrix is read-only (shared by nodes of one model).
    """
    nodes = quotient.nodes
    wboxes = _internal_boxes(quotient, list(etas))
    models, out, same, kinds = [], {}, {}, []
    for name, (eta_x, eta_u) in etas.items():
        node = nodes[name]
        # Two classes with one translation and the same sets (two names for one
        # dynamics) make the same models: one representative class for both.
        kind = same.get(id(node.cls))
        if kind is None:
            cls, dyn = node.cls, _abs.compiled(node.cls)
            kind = next((k for k in kinds if _abs.compiled(k) is dyn and k.state_set ==
                         cls.state_set and k.input_set == cls.input_set), cls)
            if kind is cls:
                kinds.append(cls)
            same[id(cls)] = kind
        # Found by equality, not hashing: a Fraction's hash costs a modular inverse.
        key = (node.safe_set, eta_x, eta_u, wboxes[name])
        for other, k, names, _ in models:
            if other is kind and k == key:
                names.append(name)
                break
        else:
            models.append((kind, key, [name], _prepare(node, eta_x, eta_u, wboxes[name])))

    def emit(names, grid, inputs, allowed):
        # Nodes of one model share its matrix, read-only, so none can change another's.
        allowed.flags.writeable = False
        for name in names:
            out[name] = LocalController(name, nodes[name].cls.name, grid, inputs, allowed,
                                        payload_sha256)

    groups = {}
    for _, _, names, member in models:
        if member is None:
            eta_x, eta_u = etas[names[0]]
            ctrl = synthesize_safety(_abs.abstract(quotient, names[0], eta_x, eta_u),
                                     payload_sha256)
            emit(names, ctrl.grid, ctrl.inputs, ctrl.allowed)
            continue
        allowed = _solve_1d(member)
        if allowed is None:
            groups.setdefault(len(member[1]), []).append((names, member))
        else:
            emit(names, member[0], member[1], allowed)
    for group in groups.values():
        # Small models share one batch (numpy's per-call cost is paid once); large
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
            for (names, (grid, inputs, _)), allowed in zip(chunk, _batch_1d([m for _, m in chunk])):
                emit(names, grid, inputs, allowed)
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
            local = self.controllers[node_name(self.network.node_key(ref))]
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

"""Maximally permissive safety controllers and their composition (32).

`synthesize_safety` computes, on a local symbolic model, the largest
controlled-invariant set of cells inside the safe set: the greatest fixed
point of W ↦ {cells of W with an input whose successor box lies in W},
keeping every input that is valid in the fixed point (maximal
permissiveness). Each iteration is array arithmetic: a summed-area table
of the losing cells answers "does this index box hold a losing cell?" in
2^n lookups per (cell, input), so no transition list is ever formed.

`ComposedController` is the controller (32) of the Proposition on
composed controllers, C(x) = {u : u_i ∈ C_i(x_i) for all i}, C(Out) = ∅,
with each C_i refined to the concrete subsystem by u = û: a concrete
state gets the inputs of the cell it lies in.
"""

from __future__ import annotations

from dataclasses import dataclass
from fractions import Fraction

import numpy as np

from .check.controller import Controller, Grid

__all__ = ["LocalController", "ComposedController", "synthesize_safety"]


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

"""One-dimensional safety games solved on runs of cells.

For a one-state affine class the successor box of cell r under input t
is ``[k_lo(r), k_hi(r)]`` with ``k = (ip·r + q) // L`` (the integer
constants of `certify.synthesis.abstraction.affine_rows`). Both ends are
monotone in r, so the cells whose box lies inside one run [a, b] of the
winning set form an interval of r, found with two integer divisions.
The greatest fixed point is then computed on the runs of the winning
set, never on its cells: each iteration costs O(runs × inputs) integer
operations, whatever the grid size. The result is the same controller
as the cell-by-cell iteration of `certify.synthesis.safety` (tests
compare the two); when the winning set breaks into more than
`MAX_RUNS` runs the caller goes back to the array path.
"""

from __future__ import annotations

import numpy as np

__all__ = ["solve_runs", "fill", "MAX_RUNS"]

MAX_RUNS = 64      # above this, array iterations are cheaper than Python loops


def _intersect(xs, ys):
    """Return the intersection of two sorted lists of disjoint runs."""
    out, i, j = [], 0, 0
    while i < len(xs) and j < len(ys):
        a = max(xs[i][0], ys[j][0])
        b = min(xs[i][1], ys[j][1])
        if a <= b:
            out.append((a, b))
        if xs[i][1] < ys[j][1]:
            i += 1
        else:
            j += 1
    return out


def _allowed(win, row):
    """Return the runs of cells of `win` whose successor box lies in `win`."""
    ip, q_lo, q_hi, scale, flat = row
    if ip == 0:
        # The box does not depend on the cell (a flat image on a face spans both cells).
        k_lo, k_hi = q_lo // scale, q_hi // scale
        if flat and k_lo > k_hi:
            k_lo, k_hi = k_hi, k_lo
        return list(win) if any(a <= k_lo and k_hi <= b for a, b in win) else []
    # k_lo(r) >= a  <=>  ip·r >= a·L − q_lo;   k_hi(r) <= b  <=>  ip·r <= (b+1)·L − 1 − q_hi.
    if len(win) == 1:                     # the common case: one run, one interval
        a, b = win[0]
        if ip > 0:
            r0 = -((q_lo - a * scale) // ip)
            r1 = ((b + 1) * scale - 1 - q_hi) // ip
        else:
            r0 = -(((b + 1) * scale - 1 - q_hi) // -ip)
            r1 = (q_lo - a * scale) // -ip
        r0, r1 = max(r0, a), min(r1, b)
        return [(r0, r1)] if r0 <= r1 else []
    cand = []
    if ip > 0:
        for a, b in win:
            r0 = -((q_lo - a * scale) // ip)
            r1 = ((b + 1) * scale - 1 - q_hi) // ip
            if r0 <= r1:
                cand.append((r0, r1))
    else:
        p = -ip
        for a, b in reversed(win):       # a decreasing map: later runs, earlier cells
            r0 = -(((b + 1) * scale - 1 - q_hi) // p)
            r1 = (q_lo - a * scale) // p
            if r0 <= r1:
                cand.append((r0, r1))
    return _intersect(cand, win)


def _union(lists):
    """Return the maximal runs of a union of run lists."""
    items = [run for runs in lists for run in runs]
    if len(items) > 1:
        items.sort()
    out = []
    for a, b in items:
        if out and a <= out[-1][1] + 1:
            if b > out[-1][1]:
                out[-1] = (out[-1][0], b)
        else:
            out.append((a, b))
    return out


def solve_runs(rows, first, last, max_runs=None):
    """Solve a one-dimensional safety game on runs.

    Parameters
    ----------
    rows : sequence of (ip, q_lo, q_hi, scale, flat)
        Per input, the integer successor constants (relative coordinates).
    first, last : int
        The safe cells, relative and already clipped to the grid.
    max_runs : int, optional
        Give up (return None) when the winning set has more runs.

    Returns
    -------
    list of list of (int, int) or None
        Per input, the runs of cells where it is allowed (inclusive).
    """
    cap = MAX_RUNS if max_runs is None else max_runs
    win = [(first, last)] if first <= last else []
    for row in rows:
        if row[0] != 0 and row[4]:
            return None                     # a flat image that moves: not monotone here
    while True:
        allowed = [_allowed(win, row) for row in rows]
        new = _union(allowed)
        if new == win:
            return allowed
        if len(new) > cap:
            return None
        win = new


def fill(cells, allowed):
    """Return the (cells, inputs) boolean matrix of per-input runs."""
    out = np.zeros((cells, len(allowed)), dtype=bool)
    for t, runs in enumerate(allowed):
        for a, b in runs:
            out[a:b + 1, t] = True
    return out

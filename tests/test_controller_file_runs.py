"""The vectorized runs of a controller file equal the per-cell loop."""

import numpy as np
from hypothesis import example, given, strategies as st
from hypothesis.extra.numpy import arrays

from certify.synthesis.controller_file import _runs


def per_cell_runs(allowed):
    """Return the runs as the writer built them before, one cell at a time."""
    runs = []
    for i in np.flatnonzero(allowed.any(axis=1)):
        js = [int(j) for j in np.flatnonzero(allowed[i])]
        if runs and runs[-1][1] == i - 1 and runs[-1][2] == js:
            runs[-1][1] = int(i)
        else:
            runs.append([int(i), int(i), js])
    return runs


@given(st.tuples(st.integers(1, 60), st.integers(1, 4)).flatmap(lambda shape: arrays(bool, shape)))
@example(np.zeros((5, 3), dtype=bool))
@example(np.ones((4, 3), dtype=bool))
def test_vectorized_runs_equal_the_per_cell_loop(allowed):
    assert _runs(allowed) == per_cell_runs(allowed)


@given(st.integers(1, 80), st.integers(1, 5), st.integers(0, 2**32 - 1), st.floats(0, 1))
def test_vectorized_runs_on_blocky_matrices(cells, inputs, seed, density):
    # Long runs of one row, broken by a change of row or a gap: what synthesis writes.
    rng = np.random.default_rng(seed)
    palette = rng.random((3, inputs)) < density
    allowed = palette[(rng.random(cells) < 0.2).cumsum() % 3]
    allowed[rng.random(cells) < 0.1] = False
    assert _runs(allowed) == per_cell_runs(allowed)


def test_runs_known_answer():
    allowed = np.array([[0, 0], [0, 1], [0, 1], [1, 1], [1, 1], [0, 0], [1, 1], [1, 0]],
                       dtype=bool)
    assert _runs(allowed) == [[1, 2, [1]], [3, 4, [0, 1]], [6, 6, [0, 1]], [7, 7, [0]]]

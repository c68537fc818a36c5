"""Local symbolic models: grids, alphabets, index boxes exact and sound."""

import math
from fractions import Fraction
from itertools import product
from pathlib import Path

import numpy as np
import pytest
from hypothesis import example, given
from hypothesis import strategies as st

from certify.synthesis.abstraction import abstract, input_alphabet, state_grid
from certify.check.controller import internal_box
from certify.errors import DesignError
from certify.check.network import load_network
from certify.spec import normalize, evaluate
from certify.spec import load_spec
from tests.test_synthesis import ETAS, NODE, affine_classes, affine_network

CASE = Path(__file__).parent.parent / "examples" / "road_traffic" / "network.toml"
F = Fraction


def corner_box(cls, grid, i, u, wbox):
    """Image hull of cell i under affine f, from the corners, in Fractions."""
    cell = grid.cell(i)
    names = list(cls.states) + list(cls.internal)
    corners = product(*(list(c) for c in cell), *(list(w) for w in wbox))
    images = []
    for values in corners:
        env = dict(zip(names, values))
        env.update(zip(cls.inputs, u))
        images.append([evaluate(t, env) for t in cls.dynamics])
    out = []
    for d, e in enumerate(grid.eta):
        lo, hi = min(v[d] for v in images), max(v[d] for v in images)
        a, b = math.floor(lo / e + F(1, 2)), math.ceil(hi / e - F(1, 2))
        out.append((min(a, b) - grid.first[d], max(a, b) - grid.first[d]))
    return out


def test_case_study_grid_and_internal_box():
    q = load_spec(CASE).quotient()
    model = abstract(q, "G1.odd", F(1, 10))
    assert model.grid.first == (50,) and model.grid.count == (101,)
    assert model.wbox == ((F(5), F(15)), (F(5), F(15)))
    assert model.exact and model.inputs == ((F(0),), (F(1),))
    assert not model.safe[0] and not model.safe[100] and model.safe[1:100].all()
    # G3 cell 2 reads G2's exit cell (safe [5, 15]) and G3 cells (safe [10, 25]):
    # it is its own node, so G3.even's cells read G3 cells only.
    assert internal_box(q, "G3:2") == ((F(5), F(15)), (F(10), F(25)))
    assert internal_box(q, "G3.even") == ((F(10), F(25)), (F(10), F(25)))
    # Cell 14 (x = 6.4), red: [17/30·6.35 + 3/2, 17/30·6.45 + 9/2] = [5.098.., 8.155]
    # meets the cells of 5.1 .. 8.2, i.e. relative indices 1 .. 32.
    assert (model.lo[14, 0, 0], model.hi[14, 0, 0]) == (1, 32)


def test_grid_is_multiples_of_eta_clipped_to_the_box():
    grid = state_grid(((F(503, 100), F(15)),), F(1, 10))
    assert grid.first == (51,) and grid.count == (100,)
    with pytest.raises(DesignError):
        state_grid(((F(1, 100), F(2, 100)),), F(1, 10))
    with pytest.raises(DesignError):
        state_grid(((F(0), F(1)),), F(0))


def test_input_alphabet():
    net = affine_network(F(1, 2), F(0), F(1), F(0), (0, 1))
    cls = net.classes["c"]
    assert input_alphabet(cls) == ((F(0),), (F(1),))
    box = load_network({"classes": {"c": dict(normalize(net)["classes"]["c"],
                                              input_set={"u": ["-1/2", "1"]})},
                        "subnetworks": normalize(net)["subnetworks"]}).classes["c"]
    assert input_alphabet(box, F(1, 2)) == ((F(-1, 2),), (F(0),), (F(1, 2),), (F(1),))
    with pytest.raises(DesignError) as info:
        input_alphabet(box, 0)
    assert (info.value.key, info.value.cls, info.value.value) == ("eta_u", "c", "0")
    net_box = load_network({"classes": {"c": dict(normalize(net)["classes"]["c"],
                                                  input_set={"u": ["-1/2", "1"]})},
                            "subnetworks": normalize(net)["subnetworks"]})
    q = net_box.quotient()
    node = sorted(q.nodes)[0]
    with pytest.raises(DesignError) as info:   # synthesis names the certificate's key
        abstract(q, node, F(1, 2), 0)
    assert (info.value.key, info.value.cls, info.value.value) == \
        (f"parameters.{node}.eta_u", "c", "0")


@given(affine_classes(), ETAS, st.booleans())
@example((F(0), F(0), F(1), F(1, 4), (0, 1)), F(1, 2), False)   # flat image on a face
def test_index_boxes_are_the_exact_corner_hull(params, eta, two_d):
    net = affine_network(*params, dims=2 if two_d else 1)
    q = net.quotient()
    model = abstract(q, NODE, eta)
    assert model.exact
    cls = q.nodes[NODE].cls
    for i in range(0, model.grid.size, max(1, model.grid.size // 7)):
        for j, u in enumerate(model.inputs):
            want = corner_box(cls, model.grid, i, u, model.wbox)
            for d, (lo, hi) in enumerate(want):
                c = model.grid.count[d]
                assert model.lo[i, j, d] == max(-1, min(lo, c))
                assert model.hi[i, j, d] == max(-1, min(hi, c))


@given(affine_classes(), ETAS)
def test_float_path_encloses_the_exact_boxes(params, eta):
    q = affine_network(*params).quotient()
    exact, loose = abstract(q, NODE, eta), abstract(q, NODE, eta, exact=False)
    assert not loose.exact
    assert (loose.lo <= exact.lo).all() and (loose.hi >= exact.hi).all()
    assert (exact.lo - loose.lo <= 1).all() and (loose.hi - exact.hi <= 1).all()


@given(st.fractions(F(-1, 2), F(1, 2), max_denominator=10),
       st.lists(st.fractions(F(0), F(1)), min_size=3, max_size=3))
def test_nonlinear_enclosure_is_sound(c, samples):
    base = normalize(affine_network(F(1, 2), F(1, 5), F(1), F(0), (0, 4)))
    cls = dict(base["classes"]["c"], dynamics={"x": f"x - x^3/20 + {c}*abs(w - 2) + u/(1 + x^2)"})
    q = load_network({"classes": {"c": cls}, "subnetworks": base["subnetworks"]}).quotient()
    model = abstract(q, NODE, F(1, 4))
    assert not model.exact
    tree = q.nodes[NODE].cls.dynamics[0]
    for i in range(model.grid.size):
        (lo, hi), = model.grid.cell(i)
        x = lo + (hi - lo) * samples[0]
        w = 4 * samples[1]
        for j, (u,) in enumerate(model.inputs):
            y = evaluate(tree, {"x": x, "w": w, "u": u})
            k = math.floor(y / F(1, 4) + F(1, 2)) - model.grid.first[0]
            k = max(-1, min(k, model.grid.count[0]))
            assert model.lo[i, j, 0] <= k <= model.hi[i, j, 0]


def test_memory_is_cells_times_inputs():
    q = load_spec(CASE).quotient()
    small, big = abstract(q, "G1.odd", F(1, 100)), abstract(q, "G1.odd", F(1, 1000))
    per_pair = lambda m: (m.lo.nbytes + m.hi.nbytes) / (m.grid.size * len(m.inputs))  # noqa: E731
    assert per_pair(small) == per_pair(big) == 8      # two int32 per (cell, input, dim)
    assert big.transitions > 40_000_000 / 2           # what an explicit list would hold


FINITE = st.floats(min_value=-1e150, max_value=1e150, allow_nan=False, allow_subnormal=True)


@given(FINITE, FINITE, FINITE, FINITE, st.sampled_from(["add", "sub", "mul", "div"]))
@example(1e-160, 1e-160, 1e-160, 1e-160, "mul")      # underflows to 0: must stay outward
@example(0.1, 0.1, 0.2, 0.2, "add")
@example(1 / 3, 1 / 3, 3.0, 3.0, "mul")
@example(0.0, 4.414255764181519e+141, -1.0, -2.4555112764112615e-167, "div")   # -1.8e308: past the floats
def test_float_interval_operations_round_outward(a, b, c, d, op):
    from certify.synthesis.abstraction import _compile_iv
    (a, b), (c, d) = sorted((a, b)), sorted((c, d))
    env = {"p": (np.float64(a), np.float64(b)), "q": (np.float64(c), np.float64(d))}
    lo, hi = _compile_iv((op, ("var", "p"), ("var", "q")))(env)
    if op == "div" and c <= 0 <= d:
        assert lo == -np.inf and hi == np.inf
        return
    exact = {"add": lambda x, y: x + y, "sub": lambda x, y: x - y,
             "mul": lambda x, y: x * y, "div": lambda x, y: x / y}[op]
    values = [exact(F(x), F(y)) for x in (a, b) for y in (c, d)]
    # A bound past the largest float is ±inf, which is still outward.
    assert lo == -np.inf or F(float(lo)) <= min(values)
    assert hi == np.inf or max(values) <= F(float(hi))
    assert lo <= hi

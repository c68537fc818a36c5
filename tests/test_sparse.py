"""The sparse design (certify.parameters.sparse) against the dense one."""

import math
import random
from fractions import Fraction as F

import networkx as nx
import pytest
from hypothesis import example, given, strategies as st

from certify.errors import DesignError
from certify.check.gains import Coefficients
from certify.check.verify import check_payload
from certify.parameters import sparse
from certify.parameters.algorithm1 import design
from certify.parameters.smallgain import max_cycle_mean_exact, small_gain
from certify.spec import load_spec
from tests.helpers import fields


def coef(kappa, rho_w, alpha_inv=F(1)):
    """Slopes with ψ̲ = 1, so α̲⁻¹ = ℓ."""
    return Coefficients(F(1), F(1), kappa, rho_w, F(1, 10), F(1), alpha_inv)


def gamma(c, i, j):
    return c[i].rho_w / (1 - c[i].kappa) * c[j].alpha_inv


def proven(d, edges, c):
    """Check (26) of a SparseDesign independently, in Fractions."""
    pos = {v: k for k, v in enumerate(d.nodes)}
    lab = d.scc.tolist()
    assert all(0 < lam < 1 for lam in d.lam.values())
    assert all(s >= 1 and s.denominator <= sparse.SIGMA_DENOMINATOR for s in d.sigma)
    for t, _, s in edges:
        i, j = pos[t], pos[s]
        if lab[i] == lab[j]:
            assert gamma(c, t, s) * d.sigma[j] <= d.lam[lab[i]] * d.sigma[i], (t, s)
    return True


def dense_radius(nodes, edges, c):
    """Return {SCC: r(Γ_k) as a float} (0 without a cycle), exactly via Karp."""
    g = nx.DiGraph()
    g.add_nodes_from(nodes)
    g.add_edges_from((s, t) for t, _, s in edges)
    out = {}
    for comp in nx.strongly_connected_components(g):
        w = {(t, s): gamma(c, t, s) for t, _, s in edges if t in comp and s in comp}
        w = {k: v for k, v in w.items() if v > 0}
        r = max_cycle_mean_exact(sorted(comp), w) if w else None
        out[frozenset(comp)] = (0.0 if r is None else math.exp(math.log(r[0]) / r[1]), w)
    return out


@st.composite
def networks(draw):
    n = draw(st.integers(1, 7))
    nodes = [f"n{k}" for k in range(n)]
    tenth = st.integers(1, 9).map(lambda k: F(k, 10))
    c = {v: coef(draw(tenth), draw(tenth), draw(st.integers(1, 12).map(lambda k: F(k, 10))))
         for v in nodes}
    pairs = draw(st.lists(st.tuples(st.sampled_from(nodes), st.sampled_from(nodes)),
                          max_size=3 * n, unique=True))
    return nodes, [(t, 1, s) for t, s in pairs], c


TWO = (["a", "b"], [("a", 1, "b"), ("b", 1, "a")],
       {"a": coef(F(1, 2), F(1, 2), F(6, 5)), "b": coef(F(1, 2), F(1, 2), F(6, 5))})


@given(networks())
@example(TWO)
@example((["a", "b"], [("a", 1, "b"), ("b", 1, "a")],
          {"a": coef(F(1, 2), F(1, 4)), "b": coef(F(1, 2), F(1, 4))}))
def test_sparse_agrees_with_dense(net):
    """Same verdict as the dense method; λ_k just above r(Γ_k); (26) exact."""
    nodes, edges, c = net
    radii = dense_radius(nodes, edges, c)
    assume_clear = all(abs(r - 1) > 1e-6 for r, _ in radii.values())
    if not assume_clear:
        return
    dense_ok = True
    for comp, (r, w) in radii.items():
        try:
            small_gain(tuple(sorted(comp)), w)
        except DesignError:
            dense_ok = False
    try:
        d = sparse.design_sparse(nodes, edges, c, precision=F(1))
    except DesignError as err:
        assert not dense_ok, str(err)
        assert err.equation == "(25)–(26)", str(err)   # refused on a cycle, not a thin margin
        return
    assert dense_ok
    assert proven(d, edges, c)
    members = d.members()
    for k, lam in d.lam.items():
        r, w = radii[frozenset(members[k])]
        if w:   # λ_k within the margin above r(Γ_k)
            assert r <= float(lam) <= r * (1 + 2 * sparse.MARGIN) + 1e-8


def test_refuses_naming_the_critical_cycle():
    """γ = 6/5 both ways: the cycle a <- b <- a has gain product 36/25."""
    nodes, edges, c = TWO
    with pytest.raises(DesignError) as err:
        sparse.design_sparse(nodes, edges, c)
    e = err.value
    assert (e.equation, e.value) == ("(25)–(26)", F(36, 25))   # the cycle's gain product
    assert e.key in ("a", "b")
    # the SCC, the critical cycle and its gains are named in the message; the product is the value
    text = e.message
    assert "{a, b}" in text and "(6/5 * 6/5)" in text and "36/25" not in text
    assert ("a <- b <- a" in text) or ("b <- a <- b" in text)


def test_a_margin_too_thin_for_floats_is_refused_with_the_product():
    """A cycle of gain product 1 - 10^-9: left to the exact dense method, the product as value."""
    nodes, edges = ["a", "b"], [("a", 1, "b"), ("b", 1, "a")]
    c = {"a": coef(F(1, 2), F(1, 4)), "b": coef(F(1, 2), 1 - F(1, 10 ** 9))}
    with pytest.raises(DesignError) as err:
        sparse.design_sparse(nodes, edges, c)
    e = err.value
    assert (e.key, e.value, e.equation) == ("a", 1 - F(1, 10 ** 9), "(26)")
    assert "a <- b <- a" in e.message and "--method dense" in e.fix


def test_refuses_a_loop_on_a_ring():
    """One room of a ring of 40 with a self-loop of gain 1 breaks (26)."""
    nodes = [f"r{k}" for k in range(40)]
    edges = [(nodes[k], 1, nodes[k - 1]) for k in range(40)] + [("r7", 2, "r7")]
    c = {v: coef(F(1, 2), F(1, 4)) for v in nodes}
    c["r7"] = coef(F(1, 2), F(1, 2))
    with pytest.raises(DesignError) as err:
        sparse.design_sparse(nodes, edges, c)
    assert (err.value.key, err.value.value, err.value.equation) == ("r7", F(1), "(25)–(26)")
    assert "r7 <- r7 (1)" in err.value.message     # the cycle and its gain


def test_integer_proof_rejects_a_bad_sigma():
    """The edge-by-edge proof is what decides: σ_a too small fails it."""
    nodes, edges, c = ["a", "b"], [("a", 1, "b"), ("b", 1, "a")], {
        "a": coef(F(1, 2), F(1, 4)), "b": coef(F(1, 2), F(3, 8))}
    d = sparse.design_sparse(nodes, edges, c)
    import numpy as np
    a = [c[v].rho_w / (1 - c[v].kappa) for v in nodes]
    b = [c[v].alpha_inv for v in nodes]
    itgt, isrc = np.array([0, 1]), np.array([1, 0])
    m = [s.numerator * (sparse.SIGMA_DENOMINATOR // s.denominator) for s in d.sigma]
    sparse._prove(nodes, d.scc, d.lam, m, a, b, itgt, isrc)    # the design's own σ holds
    with pytest.raises(DesignError) as err:
        sparse._prove(nodes, d.scc, d.lam, [m[0], 100 * m[1]], a, b, itgt, isrc)
    assert (err.value.key, err.value.equation) == ("a", "(26)")   # the node whose row fails
    assert "a <- b" in err.value.message                           # the edge


def test_downstream_first_and_algorithm1():
    """A chain b -> a: a is processed first; ϖ_b respects ϑ_a (14)."""
    nodes = ["a", "b"]
    edges = [("a", 1, "b")]
    c = {"a": coef(F(1, 2), F(1, 4), F(2)), "b": coef(F(1, 2), F(1, 4), F(3))}
    d = sparse.design_sparse(nodes, edges, c, precision=F(1))
    lab = d.scc.tolist()
    assert d.order == (lab[0], lab[1])
    assert d.varpi[0] == 1                      # a: σ = 1 and the whole precision
    # only upstream b: min(α̲⁻¹_b ϖ, λ (1 - κ) ϖ_a / ρ_w) = min(3, 1/2 · 1/2 / (1/4))
    assert d.vartheta[0] == 1
    # b's share: ϖ_b <= ϑ_a / α̲⁻¹_b = 1/3, rounded down to ROUND_BITS bits
    assert 0 < F(1, 3) - d.varpi[1] < F(1, 2 ** (sparse.ROUND_BITS - 1))
    assert d.varpi[1].denominator == 2 ** (sparse.ROUND_BITS + 2)
    assert c["b"].alpha_inv * d.varpi[1] <= d.vartheta[0]


@pytest.mark.parametrize("path", ["examples/road_traffic/network.toml",
                                  "examples/heterogeneous/network.toml"])
def test_design_method_sparse_passes_the_kernel(path):
    """Through the design path: the kernel accepts the sparse payload."""
    net = load_spec(path)
    sp, dn = design(net, F(4, 5), method="sparse"), design(net, F(4, 5), method="dense")
    obs, problems = check_payload(sp.payload())
    assert not problems and all(o.holds for o in obs)
    assert sp.epsilon == dn.epsilon
    assert set(sp.params.varpi) == set(dn.params.varpi)
    for sg in sp.small_gain:     # λ_k within the margin of the dense exact r(Γ_k)
        match = [g for g in dn.small_gain if set(g.scc) == set(sg.scc)]
        assert match and match[0].lam <= sg.lam <= match[0].lam * (1 + 2 * F(1, 10 ** 6))


def test_unknown_method_refused():
    with pytest.raises(DesignError) as err:
        design(load_spec("examples/road_traffic/network.toml"), 1, method="fast")
    assert (err.value.key, err.value.value) == ("--method", "fast")


def corridors(n, seed=0):
    """Rings of 3..120 rooms, each room coupled to both neighbours."""
    rng = random.Random(seed)
    nodes, edges, c, k = [], [], {}, 0
    while k < n:
        length = min(n - k, rng.randint(3, 120))
        names = [f"r{k + m}" for m in range(length)]
        for m, v in enumerate(names):
            a, b = F(rng.randint(50, 150), 1000), F(rng.randint(10, 40), 1000)
            c[v] = coef(1 - 2 * a - b, 2 * a)
            edges += [(v, 1, names[m - 1]), (v, 2, names[(m + 1) % length])]
        nodes += names
        k += length
    return nodes, edges, c


def test_hundred_thousand_nodes():
    """A 10^5-node design runs, and its (26) holds on every edge."""
    nodes, edges, c = corridors(100_000)
    d = sparse.design_sparse(nodes, edges, c, precision=F(1))
    assert len(d.sigma) == 100_000 and len(d.lam) > 1000
    assert proven(d, random.Random(1).sample(edges, 20_000), c)   # the design proved all
    assert all(0 < v <= 1 for v in d.varpi)


@pytest.mark.parametrize("field, value", [("ell", F(0)), ("psi_lower", F(0)), ("kappa", F(1))])
def test_refuses_gains_without_a_positive_gamma_denominator(field, value):
    """ℓ = 0 once crashed in log(0); κ = 1 and ψ̲ = 0 are refused the same way, naming (22)."""
    import dataclasses
    nodes, edges, c = ["a", "b"], [("a", 1, "b"), ("b", 1, "a")], {
        "a": coef(F(1, 2), F(1, 4)), "b": coef(F(1, 2), F(3, 8))}
    c["b"] = dataclasses.replace(c["b"], **{field: value})
    with pytest.raises(DesignError) as err:
        sparse.design_sparse(nodes, edges, c)
    assert fields(err.value, "key", "equation") == {"kind": "DesignError", "key": "b",
                                                    "equation": "(22)"}


@given(st.lists(st.integers(-2 ** 62, 2 ** 62), max_size=200))
@example([])
@example([5])
@example([3, 3, 3])
@example([2, 1, 2, 1, 0])
def test_unique_is_numpys(values):
    """The stable-sort `_unique` gives `np.unique`'s sorted distinct keys, dtype kept."""
    import numpy as np

    keys = np.array(values, dtype=np.int64)
    got = sparse._unique(keys)
    assert got.dtype == np.int64 and got.tolist() == np.unique(keys).tolist()
    assert keys.tolist() == values   # the input is not sorted in place

"""Dense and sparse (26) agree on accept/refuse, zero gains included (issue 14).

The dense `small_gain` refused an SCC whose positive-gain edges form no
cycle (the SCC held together by zero-gain edges): its LP was unbounded.
A zero gain comes from ρ_w = 0 here (ℓ > 0: the sparse method takes
log ℓ, and no spec has ℓ = 0, which gain_kinf refuses).
"""

from fractions import Fraction as F

import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from certify.errors import DesignError
from certify.check.gains import Coefficients
from certify.check.network import Edge
from certify.parameters.smallgain import edge_gains, scc_order, small_gain
from certify.parameters.sparse import design_sparse


class _Q:
    def __init__(self, n, edges):
        self.nodes = {f"n{k}": None for k in range(n)}
        self.edges = tuple(Edge(f"n{t}", f"n{s}", k) for k, (t, s) in enumerate(edges))


def _coef(kappa, rho_w, ell):
    return Coefficients(F(1), F(1), kappa, rho_w, F(1), F(1), ell)


def _dense(q, linear):
    """Return (26) per SCC as certify_small_gain finds it, or the refusal."""
    gammas = edge_gains(q, linear)
    out = []
    for scc in scc_order(q):
        members = set(scc)
        weight = {k: v for k, v in gammas.items() if k[0] in members and k[1] in members and v > 0}
        out.append((small_gain(scc, weight), weight))
    return out


def _accepts(fn):
    try:
        fn()
    except DesignError as err:
        assert "(25)" in err.equation or "(26)" in err.equation, str(err)
        return False
    return True


nets = st.integers(1, 5).flatmap(lambda n: st.tuples(
    st.just(n),
    st.lists(st.tuples(st.integers(0, n - 1), st.integers(0, n - 1)).filter(lambda e: e[0] != e[1]),
             max_size=12, unique=True),
    st.lists(st.tuples(st.sampled_from([F(1, 10), F(1, 2), F(4, 5)]),
                       st.sampled_from([F(0), F(0), F(1, 10), F(1, 2), F(9, 10)]),
                       st.sampled_from([F(1), F(2)])), min_size=n, max_size=n)))


@settings(max_examples=80, deadline=None)
@given(nets)
# a 2-cycle whose one edge has gain 0: the positive gains are acyclic
@example((2, [(0, 1), (1, 0)], [(F(1, 2), F(0), F(1)), (F(1, 2), F(1, 2), F(1))]))
# a 3-ring with one zero gain and a chord: still acyclic in the positive gains
@example((3, [(0, 1), (1, 2), (2, 0), (0, 2)], [(F(1, 2), F(9, 10), F(2)),
                                              (F(1, 2), F(9, 10), F(2)),
                                              (F(1, 2), F(0), F(2))]))
# a cycle of product exactly 1 is refused by both
@example((2, [(0, 1), (1, 0)], [(F(1, 2), F(1, 2), F(1)), (F(1, 2), F(1, 2), F(1))]))
def test_dense_and_sparse_agree_on_accept_or_refuse(net):
    n, edges, coefs = net
    q = _Q(n, edges)
    linear = {f"n{k}": _coef(*c) for k, c in enumerate(coefs)}
    dense = _accepts(lambda: _dense(q, linear))
    sparse = _accepts(lambda: design_sparse(list(q.nodes), [(e.target, e.slot, e.source)
                                                          for e in q.edges], linear))
    assert dense == sparse
    if dense:   # and the dense σ, λ satisfy (26) exactly
        for sg, weight in _dense(q, linear):
            assert 0 < sg.lam < 1 and all(s > 0 for s in sg.sigma.values())
            assert all(w * sg.sigma[j] <= sg.lam * sg.sigma[i] for (i, j), w in weight.items())


def test_an_scc_held_together_by_a_zero_gain_is_accepted_with_lambda_one_half():
    # n0 <- n1 has gain 0 (ρ_w of n0 is 0); n1 <- n0 has gain 1/2 / (1/2) * 1 = 1
    q = _Q(2, [(0, 1), (1, 0)])
    linear = {"n0": _coef(F(1, 2), F(0), F(1)), "n1": _coef(F(1, 2), F(1, 2), F(1))}
    [(sg, weight)] = _dense(q, linear)
    assert sg.scc == ("n0", "n1") and weight == {("n1", "n0"): F(1)}
    assert sg.lam == F(1, 2) and sg.sigma == {"n0": F(1), "n1": F(2)}

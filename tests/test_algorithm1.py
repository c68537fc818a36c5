"""The design pipeline: the paper's case study in exact numbers, and invariants."""

import math
from fractions import Fraction
from pathlib import Path

import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from certify.errors import DesignError
from certify.check.network import load_network, node_name
from certify.parameters.algorithm1 import design, design_payload
from certify.parameters.gains import linear_gains
from certify.parameters.smallgain import edge_gains, max_cycle_mean_exact, scc_order, small_gain
from certify.spec import load_spec
from tests.strategies import class_spec, networks

CASE = Path(__file__).parent.parent / "examples" / "road_traffic" / "network.toml"
F = Fraction


@pytest.fixture(scope="module")
def case():
    return load_spec(CASE)


def test_case_study_known_answers(case):
    p = design_payload(case, F(4, 5), F(1, 10))
    assert p["precision"] == "4/5" and p["epsilon"] == "4/5"
    assert set(p["parameters"]) == {"G1.odd", "G1.even", "G1:1", "G1:2", "G1:4", "G2.odd", "G2.even",
                                 "G2:1", "G2:2", "G2:4", "G3.odd", "G3.even", "G3:2", "G4.odd",
                                 "G4.even", "G4:2"}
    for name, c in p["parameters"].items():
        assert (c["varpi"], c["vartheta"], c["eta_x"], c["eta_x_max"], c["eta_u"]) == \
            ("4/5", "4/5", "1/10", "8/75", "0"), name
        assert set(c["phi"].values()) == {"0"}
    assert len(p["small_gain"]) == 4
    for sg in p["small_gain"]:
        assert sg["lambda"] == "9/13" and set(sg["sigma"].values()) == {"1"}


def test_case_study_gains_are_nine_thirteenths(case):
    q = case.quotient()
    lin = {k: linear_gains(v.cls) for k, v in q.nodes.items()}
    assert set(edge_gains(q, lin).values()) == {F(9, 13)}


def test_processing_order_is_downstream_first(case):
    order = scc_order(case.quotient())
    pos = {n: k for k, scc in enumerate(order) for n in scc}
    assert pos["G4.odd"] < pos["G3.odd"] < pos["G2.odd"]


def test_largest_grid_reported_without_eta_x(case):
    p = design_payload(case, F(4, 5))
    assert {c["eta_x"] for c in p["parameters"].values()} == {"8/75"}


def test_coarse_grid_is_refused_naming_19(case):
    with pytest.raises(DesignError) as err:
        design(case, F(4, 5), F(1, 5))
    e = err.value
    assert (e.key, e.cls, e.value, e.equation) == ("--eta-x", "even", F(1, 5), "(19)")
    assert "node G1.even" in e.message      # the quotient node; its class is the cls field
    assert "8/75" in e.fix                  # the largest grid (19) allows


def test_a_grid_wider_than_the_state_set_is_refused_naming_the_class():
    net = load_network({"classes": {"p": class_spec(F(1, 2), [])}, "subnetworks": {},
                        "links": [], "nodes": {"P": {"class": "p", "neighbours": []}}})
    with pytest.raises(DesignError) as err:   # (19) allows η^x up to 500; span(X) = 100
        design(net, F(1000), F(200))
    e = err.value
    assert (e.key, e.cls, e.value, e.equation) == ("--eta-x", "p", F(200), "Def. symbolic model")
    assert "node P" in e.message and "100" in e.fix


def test_grid_at_the_bound_is_accepted(case):
    assert design(case, F(4, 5), F(8, 75)).eta_x["G1.odd"] == F(8, 75)
    with pytest.raises(DesignError):
        design(case, F(4, 5), F(8, 75) + F(1, 10 ** 9))


def test_payload_is_deterministic(case):
    assert design_payload(case, F(4, 5), F(1, 10)) == design_payload(case, F(4, 5), F(1, 10))


def _two_cycle(g1, g2):
    """Two classes feeding each other with γ = g1 and g2 (κ = 1/2, α̲ = id)."""
    a = F(1, 2)
    classes = {"p": class_spec(a, [g1 * (1 - a)]), "q": class_spec(a, [g2 * (1 - a)])}
    return load_network({"classes": classes, "subnetworks": {}, "links": [],
                         "nodes": {"P": {"class": "p", "neighbours": ["Q"]},
                                   "Q": {"class": "q", "neighbours": ["P"]}}})


def test_small_gain_failure_names_the_cycle():
    net = _two_cycle(F(3, 2), F(4, 5))      # product 6/5 >= 1
    with pytest.raises(DesignError) as err:
        design(net, F(1))
    e = err.value
    assert (e.equation, e.value) == ("(25)–(26)", F(6, 5))   # the cycle's gain product, exactly
    assert e.key in ("P", "Q")
    # the critical cycle and its gains are named in the message, the product only as the value
    assert "P <- Q <- P (3/2 * 4/5)" in e.message or "Q <- P <- Q (4/5 * 3/2)" in e.message
    assert "6/5" not in e.message


def test_cycle_product_exactly_one_is_refused():
    with pytest.raises(DesignError) as err:
        design(_two_cycle(F(2), F(1, 2)), F(1))
    assert (err.value.equation, err.value.value) == ("(25)–(26)", F(1))   # product exactly 1
    assert "2 * 1/2" in err.value.message or "1/2 * 2" in err.value.message   # the cycle's gains


def test_irrational_spectral_radius_gets_exact_lambda_above_it():
    net = _two_cycle(F(1, 2), F(1, 3))      # r = sqrt(1/6), irrational
    d = design(net, F(1))
    lam = d.small_gain[0].lam
    assert lam < 1 and lam ** 2 >= F(1, 6)
    assert abs(float(lam) - math.sqrt(1 / 6)) < 1e-6


def _exact_radius(payload_net):
    q = payload_net.quotient()
    lin = {k: linear_gains(v.cls) for k, v in q.nodes.items()}
    gam = edge_gains(q, lin)
    worst = None
    for scc in scc_order(q):
        w = {k: v for k, v in gam.items() if k[0] in scc and k[1] in scc}
        if w:
            p, n = max_cycle_mean_exact(scc, w)
            if worst is None or p ** worst[1] > worst[0] ** n:
                worst = (p, n)
    return worst


def _brute_force(net, payload, cells):
    """Check (14) and (19) cell by cell on a truncation, exactly."""
    cls = {k: {kk: F(vv) if isinstance(vv, str) else vv for kk, vv in v.items()}
           for k, v in payload["parameters"].items()}
    for subnet in net.subnetworks:
        for n in range(1, cells + 1):
            i = node_name(net.node_key((subnet, n)))
            ci, gi = cls[i], linear_gains(net.classes[payload_class(net, i)])
            rhs = (1 - gi.kappa) * ci["varpi"] - gi.rho_w * ci["vartheta"] - gi.rho_u * ci["eta_u"]
            assert gi.gamma_hat * ci["eta_x"] <= rhs
            for ref in net.neighbours_of(subnet, n):
                if ref[1] > cells:
                    continue
                j = node_name(net.node_key(ref))
                gj = linear_gains(net.classes[payload_class(net, j)])
                phi = F(ci["phi"][j])                 # KeyError = a missing quotient edge
                assert gj.alpha_inv * cls[j]["varpi"] + phi <= ci["vartheta"]


def payload_class(net, node):
    return net.quotient().nodes[node].cls.name


@settings(max_examples=40)
@given(networks(), st.sampled_from([F(1), F(4, 5), F(1, 100)]))
@example(data={"classes": {"S0r0": class_spec(F(1, 2), [F(1, 4)])},
               "subnetworks": {"S0": {"period": 1, "residues": ["S0r0"],
                                      "offsets": {"S0r0": [1]}, "exceptions": {}}},
               "nodes": {}, "links": []}, precision=F(4, 5))
def test_design_is_sound_on_truncations_or_refuses(data, precision):
    net = load_network(data)
    radius = _exact_radius(net)
    fails = radius is not None and radius[0] >= 1
    if fails:
        with pytest.raises(DesignError) as err:
            design(net, precision)
        assert err.value.equation == "(25)–(26)"
        return
    payload = design_payload(net, precision)
    assert F(payload["epsilon"]) == precision
    _brute_force(net, payload, 24)


@settings(max_examples=30)
@given(st.lists(st.fractions(min_value=F(1, 10), max_value=F(3), max_denominator=10),
                min_size=2, max_size=4))
def test_lp_lambda_agrees_with_exact_karp(gains):
    # A ring of len(gains) nodes: r(Γ) is the geometric mean of the gains.
    nodes = [f"n{k}" for k in range(len(gains))]
    weight = {(nodes[k], nodes[(k + 1) % len(nodes)]): g for k, g in enumerate(gains)}
    p, n = max_cycle_mean_exact(tuple(nodes), weight)
    assert p ** len(gains) == math.prod(gains) ** n
    if p >= 1:
        with pytest.raises(DesignError):
            small_gain(tuple(nodes), weight)
        return
    sg = small_gain(tuple(nodes), weight)
    assert abs(sg.lp_lambda - float(p) ** (1 / n)) < 1e-6
    assert sg.lam < 1 and sg.lam ** n >= p
    for (i, j), w in weight.items():
        assert w * sg.sigma[j] <= sg.lam * sg.sigma[i]


def test_upstream_precision_is_capped_by_downstream_tolerance():
    # B is fed by A and has large ρ_w: ϑ_B = λ(1-κ)ϖ_B/ρ_w = 1/2·1/2·1/2 = 1/8,
    # so Algorithm 1 must cap A's ϖ at α̲_A·ϑ_B = 1/8 for (14) to hold.
    classes = {"src": class_spec(F(1, 2), []), "dst": class_spec(F(1, 2), [F(2)])}
    net = load_network({"classes": classes, "subnetworks": {}, "links": [],
                        "nodes": {"A": {"class": "src", "neighbours": []},
                                  "B": {"class": "dst", "neighbours": ["A"]}}})
    p = design_payload(net, F(1))
    assert p["parameters"]["B"]["vartheta"] == "1/8"
    assert p["parameters"]["A"]["varpi"] == "1/8"
    assert p["parameters"]["B"]["varpi"] == "1"
    assert p["epsilon"] == "1"


# --- λ_k hugs r(Γ_k) (issue 10, family 11) -----------------------------------

TOL = F(1, 10 ** 9)


def _radius_by_cycles(nodes, weight):
    """Return (P, L) with r = P^(1/L): the best simple cycle, by brute force."""
    import itertools
    best = None
    for size in range(1, len(nodes) + 1):
        for cyc in itertools.permutations(nodes, size):
            if cyc[0] != min(cyc):
                continue
            hops = [(cyc[k], cyc[(k + 1) % size]) for k in range(size)]
            if all(h in weight for h in hops):
                p = math.prod((weight[h] for h in hops), start=F(1))
                if best is None or p ** best[1] > best[0] ** size:
                    best = (p, size)
    return best


def _assert_hugs_radius(nodes, weight, sg):
    p, n = _radius_by_cycles(nodes, weight)
    assert 0 < sg.lam < 1 and sg.lam ** n >= p          # λ >= r(Γ)
    assert sg.lam - TOL <= 0 or (sg.lam - TOL) ** n <= p  # λ - r(Γ) <= 1e-9
    for (i, j), w in weight.items():                    # (26), exactly
        assert w * sg.sigma[j] <= sg.lam * sg.sigma[i]


def test_lambda_stays_at_the_radius_when_the_lp_lands_a_hair_below(monkeypatch):
    # Period 2, critical cycle product 3/4: r = sqrt(3/4) = 0.866...; an LP
    # estimate a hair low used to send λ to (λ + 1)/2 = 0.933.
    import certify.parameters.smallgain as sgm
    weight = {("a", "b"): F(1, 2), ("b", "a"): F(3, 2)}
    real = sgm._lp
    monkeypatch.setattr(sgm, "_lp", lambda scc, w: (real(scc, w)[0] - 1e-8, real(scc, w)[1]))
    sg = small_gain(("a", "b"), weight)
    assert abs(float(sg.lam) - math.sqrt(3 / 4)) < 1e-9
    _assert_hugs_radius(["a", "b"], weight, sg)


@st.composite
def _max_times(draw):
    """A strongly connected max-times matrix on 1-4 nodes (a ring plus extras)."""
    n = draw(st.integers(1, 4))
    nodes = [f"n{k}" for k in range(n)]
    gain = st.fractions(min_value=F(1, 12), max_value=F(3), max_denominator=12).filter(
        lambda g: g > 0)
    weight = {(nodes[k], nodes[(k + 1) % n]): draw(gain) for k in range(n)}
    for i in nodes:
        for j in nodes:
            if (i, j) not in weight and draw(st.booleans()):
                weight[(i, j)] = draw(gain)
    return nodes, weight


@settings(max_examples=60, deadline=None)
@given(_max_times())
@example((["a", "b"], {("a", "b"): F(1, 2), ("b", "a"): F(3, 2)}))
@example((["a"], {("a", "a"): F(2, 3)}))
def test_lambda_is_within_1e9_above_the_radius(matrix):
    nodes, weight = matrix
    p, n = _radius_by_cycles(nodes, weight)
    if p >= 1:
        with pytest.raises(DesignError) as err:
            small_gain(tuple(nodes), weight)
        assert err.value.equation == "(25)–(26)"
        return
    _assert_hugs_radius(nodes, weight, small_gain(tuple(nodes), weight))

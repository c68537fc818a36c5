"""(26) is decided per target: the source of largest b_j·σ_j stands for all.

`obligations._target_gain` checks γ_ij σ_j ≤ λ σ_i once per target, on
the in-neighbour of largest (ℓ_j/ψ̲_j)·σ_j. These tests compare its
verdict, with σ moved at random, against every edge checked one by one.
"""

from fractions import Fraction as F

from hypothesis import example, given, settings
from hypothesis import strategies as st

from certify.check import obligations
from certify.check.gains import coefficients
from certify.check.network import load_network
from certify.errors import DesignError
from certify.parameters.algorithm1 import design_payload
from tests.strategies import class_spec, networks

RING = {"classes": {"S0r0": class_spec(F(1, 2), [F(1, 4), F(1, 8)])},
        "subnetworks": {"S0": {"period": 1, "residues": ["S0r0"],
                               "offsets": {"S0r0": [1, 2]}, "exceptions": {}}},
        "nodes": {}, "links": []}


def _every_edge(quotient, entry):
    """Return whether γ_ij σ_j ≤ λ σ_i on every edge inside the SCC, edge by edge."""
    scc, lam, sigma = entry["scc"], F(entry["lambda"]), {n: F(v) for n, v in entry["sigma"].items()}
    for e in quotient.edges:
        if e.target in scc and e.source in scc:
            ci, cj = coefficients(quotient.nodes[e.target].cls)[0], \
                coefficients(quotient.nodes[e.source].cls)[0]
            gamma = ci.rho_w / (1 - ci.kappa) * cj.ell / cj.psi_lower
            if gamma * sigma[e.source] > lam * sigma[e.target]:
                return False
    return True


@settings(max_examples=60, deadline=None)
@given(networks(), st.data())
@example(RING, None)
def test_the_verdict_per_target_is_the_verdict_per_edge(data, draw):
    net = load_network(data)
    try:
        payload = design_payload(net, F(1))
    except DesignError:   # r(Γ) >= 1: nothing to compare
        return
    q = net.quotient()
    for entry in payload["small_gain"]:   # move each σ by a factor in [1/2, 2]
        for n in entry["sigma"]:
            k = draw.draw(st.fractions(F(1, 2), F(2), max_denominator=8)) if draw else F(3, 4)
            entry["sigma"][n] = str(F(entry["sigma"][n]) * k)
    got = {o.subject: o.holds for o in obligations.discharge(payload, q) if o.kind == "small_gain"}
    for entry in payload["small_gain"]:
        scc = entry["scc"]
        subject = "+".join(sorted(scc)) if len(scc) <= 64 else None
        assert got[subject] is _every_edge(q, entry), subject

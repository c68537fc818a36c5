"""Kernel cuts (kcut-c): what moved keeps refusing what it refused."""

import copy

import pytest

from certify import api
from certify.check import verify
from tests.helpers import ROOT, SIGNER_PUB, build


@pytest.fixture(scope="module")
def optimal_payload():
    net = api.load_spec(ROOT / "examples" / "road_traffic" / "network.toml")
    return api.optimize(net, "precision", eta_x="1/10")


def test_optimality_obligations_are_listed_and_counted_with_the_others(optimal_payload):
    v = verify.check_certificate(build.sign(optimal_payload), SIGNER_PUB)
    assert v.valid
    assert [o.id for o in v.obligations][-3:] == [
        "optimality:design", "optimality:dual", "optimality:bound"]
    assert v.counts["optimality"] == 3 and v.counts["small_gain"] >= 1
    assert sum(v.counts.values()) == len(v.obligations)


def test_a_claimed_value_below_the_optimum_makes_the_verdict_invalid(optimal_payload):
    p = copy.deepcopy(optimal_payload)
    p["optimality"]["value"] = "1/2"
    v = verify.check_certificate(build.sign(p), SIGNER_PUB)
    assert not v.valid and {o.id for o in v.failed} >= {"optimality:design"}
    assert v.counts["optimality"] == 3


def test_an_in_neighbour_output_map_undefined_on_its_states_leaves_w_unknown():
    # _boxes marks W None for every class fed by such an in-neighbour; (16)-(18) then fails.
    p = build.case_study_payload()
    p["network"]["classes"]["odd"]["output_map"]["y"] = "x/(x - 20)"
    p["network_sha256"] = build.network_sha256(p["network"])
    v = verify.check_certificate(build.sign(p), SIGNER_PUB)
    unknown = [o for o in v.obligations if o.reason.startswith("W is unknown")]
    assert not v.valid and unknown
    assert all(o.kind == "gains_dominate_dynamics" and o.holds is False for o in unknown)


def test_the_kernel_front_end_counts_what_it_checked_not_what_it_listed(monkeypatch, capsys):
    from certify.check import obligations
    from certify.check.__main__ import main
    from tests.helpers import CERTS
    monkeypatch.setattr(obligations, "LIST_ALL", 1)   # the case study's 16 nodes: compact
    good, pub = CERTS / "good.cert", CERTS / "signer.pub"
    v = verify.check_files(good, pub)
    assert v.valid and len(v.obligations) < sum(v.counts.values())
    assert main([str(good), "--pub", str(pub)]) == 0
    assert capsys.readouterr().out == f"VALID: {sum(v.counts.values())} obligations hold\n"

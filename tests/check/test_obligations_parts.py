"""A check in parts holds iff the whole check does (`discharge`'s ``part``).

``certify design`` checks a large network in parts, one per core
(`certify.beside`). Each part discharges the obligations of a slice of
the nodes; together they must give every obligation of the whole, with
the same verdict, for holding and for tampered designs. `check_payload`
may reuse a network read ahead, but only the one its payload embeds.
"""

import copy

import pytest
from hypothesis import example, given, strategies as st

from certify.check import obligations, verify
from certify.check.network import load_network
from certify.parameters.algorithm1 import design
from certify.spec import load_spec
from tests.test_building import generate

ROOMS = 150


@pytest.fixture(scope="module")
def building(tmp_path_factory):
    out = tmp_path_factory.mktemp("parts")
    generate(out, ROOMS, 5, "--inline")
    payload = design(load_spec(out / "building.toml"), 1).payload()
    return payload, load_network(payload["network"], signed=True).quotient()


def _tamper(payload, how, k):
    """Return a copy of `payload` with one number of node k (in the node order) broken."""
    out = copy.deepcopy(payload)
    names = list(out["parameters"])
    node = names[k % len(names)]
    p, sg = out["parameters"][node], out["small_gain"][0]
    if how == "varpi":        # above the precision: (13) fails
        p["varpi"] = "2"
    elif how == "vartheta":   # below every α̲⁻¹(ϖ_j): (14) fails on the edges into it
        p["vartheta"] = "1/1000000"
    elif how == "sigma":      # (26) fails on its edges
        sg["sigma"][node] = "1/1000000000"
    elif how == "lambda":     # the SCC's entry fails, in every part
        sg["lambda"] = "1"
    return out


def _seen(payload, quotient, part):
    listing = obligations.discharge(payload, quotient, part=part)
    return {(o.kind, o.id, o.holds) for o in listing}, listing.counts


@given(st.integers(1, 5), st.sampled_from([None, "varpi", "vartheta", "sigma", "lambda"]),
       st.integers(0, ROOMS - 1))
@example(2, None, 0)
@example(3, "sigma", ROOMS - 1)      # the last node: the last part's slice
@example(2, "vartheta", ROOMS // 2)  # the first node of the second half
@example(5, "varpi", 0)
def test_the_parts_together_are_the_whole(building, m, how, k):
    payload, quotient = building
    payload = _tamper(payload, how, k) if how else payload
    whole, counts = _seen(payload, quotient, None)
    parts = [_seen(payload, quotient, (j, m)) for j in range(m)]
    union = set().union(*(seen for seen, _ in parts))
    assert {(kind, i) for kind, i, _ in union} == {(kind, i) for kind, i, _ in whole}
    # an obligation that fails in the whole fails in some part, and only those fail
    assert {o for o in union if o[2] is not True} == {o for o in whole if o[2] is not True}
    assert all(all(h is True for *_, h in seen) for seen, _ in parts) == \
        all(h is True for *_, h in whole) == (how is None)
    # the edges are split by target: each (14) is checked in exactly one part
    assert sum(c["compositional"] for _, c in parts) == counts["compositional"]
    assert all(c["quantization"] < counts["quantization"] for _, c in parts) or m == 1


def test_one_part_is_the_whole_check(building):
    payload, quotient = building
    whole = obligations.discharge(payload, quotient)
    one = obligations.discharge(payload, quotient, part=(0, 1))
    assert tuple(whole) == tuple(one) and whole.counts == one.counts
    assert len(whole) > 10 * ROOMS


def test_a_part_lists_the_nodes_of_its_slice_and_their_sources(building):
    payload, quotient = building
    names = list(obligations.read_parameters(payload, quotient).nodes)
    first = {o.id.split(":", 1)[1] for o in obligations.discharge(payload, quotient, part=(0, 2))
             if o.kind == "uniform_varpi"}
    mine = set(names[:len(names) // 2])
    sources = set().union(*(quotient.in_neighbours()[i] for i in mine))
    assert first == mine | sources and len(mine) < len(first) < len(names)


def test_a_network_read_ahead_is_used_when_it_is_the_payloads(building, monkeypatch):
    payload, _ = building
    network = load_network(payload["network"], signed=True)
    read = (payload["network"], None, network, network.quotient())
    plain = verify.check_payload(payload)
    monkeypatch.setattr(verify, "load_network", _refuse_to_read)
    assert verify.check_payload(payload, read=read) == plain
    assert all(o.holds is True for o in plain[0]) and plain[1] == ()


def _refuse_to_read(*args, **kwargs):
    raise AssertionError("read again")


@pytest.mark.parametrize("differ", ["network", "data"])
def test_a_network_read_ahead_that_is_not_the_payloads_is_read_again(building, monkeypatch,
                                                                      differ):
    """A read-ahead of another network (or directory) is ignored, never trusted."""
    payload, _ = building
    other = copy.deepcopy(payload["network"])
    cls = next(iter(other["classes"].values()))
    cls["gains"]["kappa"] = "r"     # κ = id: (16) fails for this network, not the payload's
    wrong = load_network(other, signed=True)
    read = (other, None, wrong, wrong.quotient()) if differ == "network" else \
        (payload["network"], "elsewhere", wrong, wrong.quotient())
    calls = []
    real = verify.load_network
    monkeypatch.setattr(verify, "load_network", lambda *a, **k: calls.append(1) or real(*a, **k))
    obs, problems = verify.check_payload(payload, read=read)
    assert calls == [1] and problems == ()
    assert all(o.holds is True for o in obs)
    assert any(o.holds is False for o in verify.check_payload(
        {**payload, "network": other}, read=(other, None, wrong, wrong.quotient()))[0])

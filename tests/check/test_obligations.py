"""Obligations on the case study, SCCs, and what a payload must list."""

import importlib.util
import re
from collections import Counter
from fractions import Fraction as F
from pathlib import Path

import pytest
from hypothesis import given, strategies as st

from certify.check import obligations
from certify.check.errors import FormatError
from certify.check.network import Edge, Quotient, load_network
from certify.explain import detail

ROOT = Path(__file__).resolve().parents[1]
_spec = importlib.util.spec_from_file_location("certbuild", ROOT / "tests/data/certificates/build.py")
build = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(build)


@pytest.fixture
def case():
    payload = build.case_study_payload()
    return payload, load_network(payload["network"]).quotient()


def test_kinds_are_the_table_of_the_contract():
    text = (ROOT / "docs/certificate.md").read_text(encoding="utf-8")
    table = text[text.index("## Obligation kinds"):].split("\n## ")[0]
    rows = re.findall(r"^\| `(\w+)` \| ([^|]+?) \|", table, flags=re.M)
    assert dict(rows) == obligations.KINDS


def test_case_study_every_obligation_holds_with_the_papers_numbers(case):
    obs = obligations.discharge(*case)
    assert all(o.holds is True for o in obs), [o for o in obs if o.holds is not True]
    by_id = {o.id: o for o in obs}
    assert Counter(o.kind for o in obs) == {
        "gain_kinf": 3, "kappa_below_id": 3, "gains_dominate_dynamics": 3, "uniform_alpha": 3,
        "grid_span": 16, "quantization": 16, "uniform_varpi": 16, "compositional": 38,
        "accuracy": 1, "small_gain": 4}
    assert "1/10 <= 8/75 = varpi - kappa(varpi) - rho_w(vartheta) - rho_u(eta_u) = " \
           "4/5 - 34/75 - 6/25 - 0" in detail(by_id["quantization:G3.odd"])
    assert "9/13*1 <= 9/13*1" in detail(by_id["small_gain:G3.even+G3.odd+G3:2"])
    assert "4/5 + 0 = 4/5 <= 4/5" in detail(by_id["compositional:G3:2<-G2:1"])
    assert "epsilon = 4/5 >= 4/5" in detail(by_id["accuracy:network"])
    assert "kappa = 17/30*r >= 17/30*r (|A|_inf)" in detail(by_id["gains_dominate_dynamics:odd"])
    assert "rho_u = 5*r >= 5*r (|B|_inf)" in detail(by_id["gains_dominate_dynamics:single"])
    assert all(o.equation == obligations.KINDS[o.kind] for o in obs)


def test_case_study_sccs(case):
    assert obligations.sccs(case[1]) == sorted(tuple(s) for s in build.SCCS)


def test_the_boundary_of_19_is_exact(case):
    payload, q = case
    payload["parameters"]["G1.odd"]["eta_x"] = "8/75"
    assert all(o.holds for o in obligations.discharge(payload, q))
    payload["parameters"]["G1.odd"]["eta_x"] = "8/75"
    payload["parameters"]["G1.odd"]["eta_x_max"] = "2667/25000"
    ob = {o.id: o for o in obligations.discharge(payload, q)}["quantization:G1.odd"]
    assert ob.holds is False and "eta_x_max = 2667/25000 breaks it" in detail(ob)


@pytest.mark.parametrize("edit,says", [
    (lambda p: p["parameters"].pop("G3.odd"), "missing key 'G3.odd'"),
    (lambda p: p["parameters"]["G3.odd"]["phi"].pop("G3.even"), "missing key 'G3.even'"),
    (lambda p: p["parameters"]["G3.odd"]["phi"].update(G1=0), "unknown key 'G1'"),
    (lambda p: p["parameters"]["G3.odd"].update(eta_x=0.1), "exact number"),
    (lambda p: p["small_gain"][0]["sigma"].pop("G4.odd"), "missing key 'G4.odd'"),
    (lambda p: p["small_gain"].append(dict(p["small_gain"][0])), "two entries for the same SCC"),
])
def test_payloads_that_do_not_match_the_quotient_are_unreadable(case, edit, says):
    payload, q = case
    edit(payload)
    with pytest.raises(FormatError, match=says):
        obligations.discharge(payload, q)


def _lyapunov_and_gain(payload, lyapunov=None, gain=None):
    cls = payload["network"]["classes"]["odd"]
    if lyapunov:
        cls["lyapunov"] = lyapunov
    if gain:
        cls["gains"].update(gain)
    return payload, load_network(payload["network"]).quotient()


def test_other_lyapunov_function_is_unverified_not_failed(case):
    obs = obligations.discharge(*_lyapunov_and_gain(case[0], lyapunov="2*abs(x - x')"))
    by_id = {o.id: o for o in obs}
    assert by_id["gains_dominate_dynamics:odd"].holds is None
    assert "unverified" in detail(by_id["gains_dominate_dynamics:odd"])
    assert all(o.holds for o in obs if o.id != "gains_dominate_dynamics:odd")


@pytest.mark.parametrize("gain", ["r^3 - r^2 + r", "r^2", "max(r, 2*r)", "r + 1"])
def test_a_gain_that_is_not_c_times_r_is_refused_by_name(case, gain):
    """Gains are c*r only: any other gain fails every class obligation, named."""
    obs = obligations.discharge(*_lyapunov_and_gain(case[0], gain={"gamma_hat": gain}))
    by_id = {o.id: o for o in obs}
    for kind in ("gain_kinf", "kappa_below_id", "gains_dominate_dynamics", "uniform_alpha"):
        ob = by_id[f"{kind}:odd"]
        assert ob.holds is False and ob.reason == obligations.NOT_LINEAR
        assert ob.values == {"gain": "gamma_hat"}
    assert detail(by_id["gain_kinf:odd"]).startswith("gamma_hat is not c*r")
    assert by_id["gain_kinf:even"].holds is True   # the other classes are untouched


def test_a_linear_gain_written_otherwise_is_read_exactly(case):
    obs = obligations.discharge(*_lyapunov_and_gain(case[0], gain={"kappa": "(r + r)*17/60"}))
    by_id = {o.id: o for o in obs}
    assert all(o.holds for o in obs)
    assert by_id["kappa_below_id:odd"].values == {"kappa": F(17, 30)}


def test_nonlinear_gain_in_a_cycle_cannot_pass_26(case):
    obs = obligations.discharge(*_lyapunov_and_gain(case[0], gain={"rho_w": "3/10*r + r^2"}))
    by_id = {o.id: o for o in obs}
    sg = by_id["small_gain:G1.even+G1.odd+G1:1+G1:2+G1:4"]
    assert sg.holds is False and sg.reason == obligations.NOT_LINEAR
    assert "needs linear" in detail(sg)
    assert by_id["quantization:G1.odd"].holds is False
    assert by_id["gains_dominate_dynamics:odd"].values == {"gain": "rho_w"}


def _reachable(nodes, edges):
    reach = {n: {n} for n in nodes}
    for _ in nodes:
        for s, t in edges:
            reach[s] |= reach[t]
    return reach


@given(st.integers(1, 7).flatmap(lambda n: st.tuples(
    st.just(n), st.sets(st.tuples(st.integers(0, n - 1), st.integers(0, n - 1)), max_size=16))))
def test_sccs_match_mutual_reachability(graph):
    n, pairs = graph
    nodes = [f"n{k}" for k in range(n)]
    edges = {(nodes[s], nodes[t]) for s, t in pairs}
    q = Quotient({v: None for v in nodes}, tuple(sorted(Edge(t, s, 0) for s, t in edges)))
    reach = _reachable(nodes, edges)
    truth = sorted({tuple(sorted(w for w in nodes if v in reach[w] and w in reach[v]))
                    for v in nodes})
    assert obligations.sccs(q) == truth


def test_kappa_at_least_one_fails_without_dividing_by_zero(case):
    obs = obligations.discharge(*_lyapunov_and_gain(case[0], gain={"kappa": "r"}))
    by_id = {o.id: o for o in obs}
    assert by_id["kappa_below_id:odd"].holds is False
    assert "needs kappa < 1" in detail(by_id["small_gain:G1.even+G1.odd+G1:1+G1:2+G1:4"])


def test_huge_values_are_reported_not_printed(case):
    payload, q = _lyapunov_and_gain(case[0])
    for key, last in (("vartheta", "1"), ("eta_u", "3"), ("varpi", "9")):
        payload["parameters"]["G1.odd"][key] = "1/" + "7" * 398 + last
    ob = {o.id: o for o in obligations.discharge(payload, q)}["quantization:G1.odd"]
    assert ob.holds is False and ob.values["rhs"].denominator.bit_length() > 3000
    assert "(a rational of about 1197 digits)" in detail(ob)


def test_grid_span_uses_the_narrowest_side_and_the_input_span(case):
    payload = case[0]
    cls = payload["network"]["classes"]["odd"]
    cls["input_set"] = {"u": ["0", "1/20"]}
    payload["parameters"]["G1.odd"]["eta_u"] = "1/10"
    q = load_network(payload["network"]).quotient()
    by_id = {o.id: o for o in obligations.discharge(payload, q)}
    assert by_id["grid_span:G1.odd"].holds is False
    assert "0 <= eta_u = 1/10 <= 1/20 = span(U)" in detail(by_id["grid_span:G1.odd"])
    assert "eta_u out of range" in detail(by_id["grid_span:G1.odd"])
    payload["parameters"]["G1.odd"]["eta_u"] = "1/20"
    payload["parameters"]["G1.odd"]["eta_x"] = "50"
    by_id = {o.id: o for o in obligations.discharge(payload, q)}
    assert by_id["grid_span:G1.odd"].holds is True   # η^x = span(X) = 50 is allowed


def test_an_empty_or_foreign_scc_entry_fails_26(case):
    payload, q = case
    payload["small_gain"].append({"scc": [], "lambda": "1/2", "sigma": {}})
    payload["small_gain"].append({"scc": ["G9.odd"], "lambda": "1/2", "sigma": {"G9.odd": "1"}})
    failed = [o for o in obligations.discharge(payload, q) if o.holds is False]
    assert [o.id for o in failed] == ["small_gain:", "small_gain:G9.odd"]
    assert all("not an SCC of the quotient" in detail(o) for o in failed)


def test_small_gain_entries_are_read_in_linear_time(case):
    """A duplicate SCC is found by a set, not by comparing every pair."""
    payload, q = _lyapunov_and_gain(case[0])
    first = payload["small_gain"][0]
    payload["small_gain"] = [first, dict(first, scc=list(reversed(first["scc"])))]
    with pytest.raises(FormatError, match="two entries for the same SCC"):
        obligations.read_parameters(payload, q)
    entries = payload["small_gain"][:1] * 3
    payload["small_gain"] = entries
    with pytest.raises(FormatError) as info:
        obligations.read_parameters(payload, q)
    assert info.value.key == "small_gain[1].scc"

"""Obligations on the case study, SCCs, and what a payload must list."""

import dataclasses
import re
from collections import Counter
from fractions import Fraction as F

import pytest
from hypothesis import given, strategies as st

import proofs
from certify.check.errors import FormatError, SpecError
from certify.errors import DesignError
from certify.check.network import Edge, Quotient, load_network
from certify.check import controller, expr, gains, obligations, verify
from certify.explain import detail
from certify.parameters.algorithm1 import design
from tests.helpers import DATA, ROOT, SIGNER_PUB, build, fields, signed as _signed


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
    # The paper's numbers (its README, case study), as the verdict records them.
    assert by_id["quantization:G3.odd"].values == {
        "gamma_hat": F(1, 10), "rhs": F(8, 75), "varpi": F(4, 5), "kappa": F(34, 75),
        "rho_w": F(6, 25), "rho_u": 0, "eta_x_max": F(8, 75), "gamma_hat_max": F(8, 75)}
    sg = by_id["small_gain:G3.even+G3.odd+G3:2"].values
    assert (sg["lhs"], sg["rhs"], sg["lambda"], sg["edges"]) == (F(9, 13), F(9, 13), F(9, 13), 7)
    assert by_id["compositional:G3:2<-G2:1"].values == {
        "alpha_inv": F(4, 5), "phi": 0, "lhs": F(4, 5), "vartheta": F(4, 5)}
    acc = by_id["accuracy:network"].values
    assert (acc["epsilon"], acc["varpi"]) == (F(4, 5), F(4, 5))
    for cls in ("odd", "single"):
        dom = by_id[f"gains_dominate_dynamics:{cls}"].values
        assert (dom["kappa"], dom["kappa needs"], dom["rho_u"], dom["rho_u needs"]) == (
            F(17, 30), F(17, 30), 5, 5)
    assert all(o.reason == "" for o in obs)   # numbers say why; no prose reason
    assert all(o.equation == obligations.KINDS[o.kind] for o in obs)


def test_case_study_sccs(case):
    assert case[1].sccs == sorted(tuple(s) for s in build.SCCS)


def test_the_boundary_of_19_is_exact(case):
    payload, q = case
    payload["parameters"]["G1.odd"]["eta_x"] = "8/75"
    assert all(o.holds for o in obligations.discharge(payload, q))
    payload["parameters"]["G1.odd"]["eta_x"] = "8/75"
    payload["parameters"]["G1.odd"]["eta_x_max"] = "2667/25000"
    ob = {o.id: o for o in obligations.discharge(payload, q)}["quantization:G1.odd"]
    assert ob.holds is False and ob.values["eta_x_max"] == F(2667, 25000) > ob.values["rhs"]
    assert ob.values["gamma_hat"] == F(8, 75) == ob.values["rhs"]   # eta_x alone holds, at its edge


@pytest.mark.parametrize("edit,key,value,named", [
    (lambda p: p["parameters"].pop("G3.odd"), "parameters", None, "G3.odd"),
    (lambda p: p["parameters"]["G3.odd"]["phi"].pop("G3.even"), "parameters.G3.odd.phi", None,
     "G3.even"),
    (lambda p: p["parameters"]["G3.odd"]["phi"].update(G1=0), "parameters.G3.odd.phi", None,
     "G1"),
    (lambda p: p["parameters"]["G3.odd"].update(eta_x=0.1), "parameters.G3.odd.eta_x", "0.1",
     None),
    (lambda p: p["small_gain"][0]["sigma"].pop("G4.odd"), "small_gain[0].sigma", None, "G4.odd"),
    (lambda p: p["small_gain"].append(dict(p["small_gain"][0])), "small_gain[4].scc",
     ["G4.even", "G4.odd", "G4:2"], None),
])
def test_payloads_that_do_not_match_the_quotient_are_unreadable(case, edit, key, value, named):
    payload, q = case
    edit(payload)
    with pytest.raises(FormatError) as info:
        obligations.discharge(payload, q)
    assert (info.value.key, info.value.value) == (key, value)
    if named:   # a missing or unknown key is named in the message, quoted
        assert f"key '{named}'" in info.value.message


def _lyapunov_and_gain(payload, lyapunov=None, gain=None):
    cls = payload["network"]["classes"]["odd"]
    if lyapunov:
        cls["lyapunov"] = lyapunov
    if gain:
        cls["gains"].update(gain)
    return payload, load_network(payload["network"]).quotient()


def test_another_lyapunov_function_is_refused_not_left_unverified(case):
    # An expression V could only ever be unverified, and unverified is not valid.
    with pytest.raises(SpecError) as info:
        _lyapunov_and_gain(case[0], lyapunov="2*abs(x - x')")
    assert fields(info.value, "key", "cls", "equation") == {
        "kind": "SpecError", "key": "classes.odd.lyapunov", "cls": "odd", "equation": "(16)–(18)"}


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
    assert sg.values == {"edge": "G1.odd<-G1.even"}   # the edge whose gain is not linear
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
    assert q.sccs == truth


def test_kappa_at_least_one_fails_without_dividing_by_zero(case):
    obs = obligations.discharge(*_lyapunov_and_gain(case[0], gain={"kappa": "r"}))
    by_id = {o.id: o for o in obs}
    assert by_id["kappa_below_id:odd"].holds is False
    sg = by_id["small_gain:G1.even+G1.odd+G1:1+G1:2+G1:4"]
    assert sg.holds is False and sg.reason == "" and sg.values == {"node": "G1.odd", "kappa": 1}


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
    span = by_id["grid_span:G1.odd"]
    assert span.holds is False and span.reason == ""
    assert {k: span.values[k] for k in ("eta_x", "span_x", "eta_u", "span_u")} == {
        "eta_x": F(1, 10), "span_x": 50, "eta_u": F(1, 10), "span_u": F(1, 20)}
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
    assert [(o.reason, o.values) for o in failed] == [("not an SCC of the quotient", {})] * 2


def test_small_gain_entries_are_read_in_linear_time(case):
    """A duplicate SCC is found by a set, not by comparing every pair."""
    payload, q = _lyapunov_and_gain(case[0])
    first = payload["small_gain"][0]
    payload["small_gain"] = [first, dict(first, scc=list(reversed(first["scc"])))]
    with pytest.raises(FormatError) as info:
        obligations.read_parameters(payload, q)
    assert (info.value.key, info.value.value) == ("small_gain[1].scc", first["scc"][::-1])
    entries = payload["small_gain"][:1] * 3
    payload["small_gain"] = entries
    with pytest.raises(FormatError) as info:
        obligations.read_parameters(payload, q)
    assert info.value.key == "small_gain[1].scc"


# --- obligations: alpha, its inverse and degenerate gains --------------


def _with_gains(**changed):
    """Check the case study after setting gains of every class."""
    def edit(net):
        for cls in net["classes"].values():
            cls["gains"].update(changed)
    return {o.id: o for o in verify.check_certificate(_signed(edit), SIGNER_PUB).obligations}


def test_alpha_is_psi_over_ell_and_its_inverse_is_ell_of_v_over_psi():
    # psi = r/2, ell = 2r: alpha = r/4, alpha^-1(4/5) = ell(8/5) = 16/5 and
    # gamma = (3/10) / ((13/30) * (1/4)) = 36/13. With psi = ell = r (the
    # case study) psi/ell = psi*ell and v/psi = v*psi: this tells them apart.
    obs = _with_gains(psi_lower="1/2*r", ell="2*r")
    acc = obs["accuracy:network"]
    assert acc.holds is False and (acc.values["epsilon"], acc.values["alpha_inv"]) == (
        F(4, 5), F(16, 5))
    comp = obs["compositional:G1.even<-G1.odd"]
    assert comp.holds is False and comp.values == {
        "alpha_inv": F(16, 5), "phi": 0, "lhs": F(16, 5), "vartheta": F(4, 5)}
    sg = obs["small_gain:G4.even+G4.odd+G4:2"]
    assert sg.holds is False and (sg.values["gamma"], sg.values["lhs"], sg.values["rhs"]) == (
        F(36, 13), F(36, 13), F(9, 13))


@pytest.mark.parametrize("gain", ["psi_lower", "ell"])
def test_a_zero_psi_or_ell_is_a_failure_not_a_crash(gain):
    obs = _with_gains(**{gain: "0*r"})
    assert obs["gain_kinf:odd"].holds is False
    sg = obs["small_gain:G4.even+G4.odd+G4:2"]
    assert sg.holds is False and sg.reason == obligations.NOT_LINEAR
    assert sg.values == {"edge": "G4.even<-G4.even"}
    if gain == "psi_lower":
        assert obs["uniform_alpha:odd"].holds is False
        acc = obs["accuracy:network"]
        assert acc.holds is False and (acc.reason, acc.values) == (obligations.NOT_LINEAR,
                                                                   {"cls": "even"})


def test_a_nonlinear_psi_has_no_exact_inverse():
    obs = _with_gains(psi_lower="r^2")
    ua = obs["uniform_alpha:odd"]
    assert ua.holds is False and ua.values == {"gain": "psi_lower"}
    assert detail(ua).startswith("psi_lower is not c*r")
    comp = obs["compositional:G1.even<-G1.odd"]
    assert comp.holds is False and (comp.reason, comp.values) == (obligations.NOT_LINEAR,
                                                                  {"node": "G1.odd"})


@pytest.mark.parametrize("gain", ["rho_w", "rho_u"])
def test_a_zero_rho_is_refused_where_the_class_has_those_inputs(gain):
    obs = _with_gains(**{gain: "0*r"})
    gk = obs["gain_kinf:odd"]
    assert gk.holds is False and detail(gk) == f"{gain}: the zero gain is not K_inf"


# --- obligations: kappa < id, gains vs dynamics, alpha, grid span -------


def _check(net_edit=lambda net: None, payload_edit=lambda p: None):
    """Check the signed case study after editing its network and payload."""
    p = build.case_study_payload()
    net_edit(p["network"])
    payload_edit(p)
    p["network_sha256"] = build.network_sha256(p["network"])
    return {o.id: o for o in verify.check_certificate(build.sign(p), SIGNER_PUB).obligations}


def _set_class(key, value):
    def edit(net):
        for cls in net["classes"].values():
            cls[key] = value
    return edit


@pytest.mark.parametrize("kappa", ["min(1/2*r, r^2)", "r^3 - r^2 + r", "1/2*r + r^2"])
def test_a_nonlinear_kappa_is_refused_not_analysed(kappa):
    obs = _with_gains(kappa=kappa)
    for kind in ("gain_kinf", "kappa_below_id", "gains_dominate_dynamics"):
        ob = obs[f"{kind}:odd"]
        assert (ob.holds, ob.reason, ob.values) == (False, "not c*r", {"gain": "kappa"})


def test_kappa_equal_to_id_is_refused():
    ob = _with_gains(kappa="r")["kappa_below_id:odd"]
    assert ob.holds is False and ob.values == {"kappa": 1}
    assert detail(ob) == "kappa = 1*r >= r"


def test_psi_lower_must_be_below_id_not_above():
    ob = _with_gains(psi_lower="2*r")["gains_dominate_dynamics:odd"]
    assert ob.holds is False and detail(ob) == "psi_lower = 2*r but 1*r (id) is needed"
    ob = _with_gains(psi_lower="1/2*r")["gains_dominate_dynamics:odd"]
    assert ob.holds is True and (ob.values["psi_lower"], ob.values["psi_lower needs"]) == (
        F(1, 2), 1)


def _named_v(v):
    """Set every class's V to `v`, then name it as the spec side does (`name_inf_norm`)."""
    from certify.spec import name_inf_norm

    def edit(net):
        _set_class("lyapunov", v)(net)
        net["classes"] = name_inf_norm(net)["classes"]
    return edit


def test_abs_of_the_difference_is_the_inf_norm_in_one_dimension():
    # The issue's false gains hid behind V = abs(x - x'): it is the inf-norm, which the
    # spec side names "inf_norm" before the kernel reads it, so checked.
    for v in ["abs(x - x')", "abs(x' - x)", "max(abs(x - x'), abs(x' - x))"]:
        assert _check(_named_v(v))["gains_dominate_dynamics:odd"].holds is True

    def lie(net):
        _named_v("abs(x - x')")(net)
        for cls in net["classes"].values():
            cls["gains"]["kappa"] = "1/2*r"
    ob = _check(lie)["gains_dominate_dynamics:odd"]
    assert ob.holds is False and (ob.values["kappa"], ob.values["kappa needs"]) == (
        F(1, 2), F(17, 30))


def test_a_certificate_whose_v_is_spelled_as_an_expression_is_refused():
    # A certificate that spells the inf-norm as abs(x - x') (the spec side names it
    # "inf_norm" before signing) is refused at load, like any expression V.
    with pytest.raises(FormatError) as info:
        _check(_set_class("lyapunov", "abs(x - x')"))
    assert info.value.key.endswith(".lyapunov") and "inf_norm" in info.value.fix


def test_nonlinear_dynamics_are_proven_not_left_unverified():
    def square_f(net):
        for cls in net["classes"].values():
            cls["dynamics"]["x"] = "(17/30)*x^2"
    ob = _check(square_f)["gains_dominate_dynamics:odd"]   # issue 12: proven, not unverified
    assert ob.holds is False and detail(ob) == "kappa = 17/30*r but 170/3*r (|A|_inf) is needed"

    ob = _check(_set_class("output_map", {"y": "x^2"}))["gains_dominate_dynamics:odd"]
    assert ob.holds is False and detail(ob) == "ell = 1*r but 100*r (|C|_inf) is needed"


def test_uniform_alpha_needs_a_kinf_ell_and_says_why():
    ob = _with_gains(ell="max(r, 1)")["uniform_alpha:odd"]
    assert ob.holds is False and ob.values == {"gain": "ell"}
    ob = _with_gains(ell="0*r")["uniform_alpha:odd"]
    assert ob.holds is False and detail(ob) == "ell = 0*r is not K_inf (c must be > 0)"
    ob = _check()["uniform_alpha:odd"]
    assert ob.holds is True and ob.values["classes"] == 3 and detail(ob) == (
        "psi_lower = 1*r and ell = 1*r, so alpha_lower^-1(v) = 1*v exactly; "
        "min and max over the 3 classes are K_inf")


def test_grid_span_uses_the_width_of_the_state_and_input_sets():
    def shifted(net):
        for cls in net["classes"].values():
            cls["state_set"] = {"x": ["2", "50"]}
            cls["input_set"] = {"u": {"set": ["1", "2"]}}

    def eta(node, **values):
        return lambda p: p["parameters"][node].update(values)

    ob = _check(shifted, eta("G1.odd", eta_x="49"))["grid_span:G1.odd"]
    assert ob.holds is False and detail(ob).endswith("-- eta_x out of range")
    assert _check(shifted, eta("G1.odd", eta_x="48"))["grid_span:G1.odd"].holds is True
    ob = _check(shifted, eta("G1.odd", eta_u="2"))["grid_span:G1.odd"]
    assert ob.holds is False and "<= 1 = span(U)" in detail(ob)


def test_grid_span_names_the_first_bad_parameter():
    def edit(**values):
        return lambda p: p["parameters"]["G1:2"].update(values)

    ob = _check(payload_edit=edit(eta_x="50", eta_u="2"))["grid_span:G1:2"]
    assert detail(ob).endswith("-- eta_u out of range")
    for eu in ("0", "1"):
        ob = _check(payload_edit=edit(eta_x="50", eta_u=eu, phi={"G1:1": "-1"}))["grid_span:G1:2"]
        assert ob.holds is False and detail(ob).endswith("-- phi from G1:1 is negative")
    ob = _check()["grid_span:G1:2"]
    assert ob.holds is True and detail(ob).endswith("phi >= 0 (G1:1: 0)")


# --- obligations: quantization and read_parameters -----------------------


def test_a_negative_vartheta_fails_quantization_and_zero_is_read():
    def vt(value):
        return lambda p: p["parameters"]["G1.odd"].update(vartheta=value)

    ob = _check(payload_edit=vt("-1"))["quantization:G1.odd"]
    assert (ob.kind, ob.holds) == ("quantization", False)
    assert detail(ob) == "vartheta = -1 < 0 (rho_w is defined on r >= 0)"
    ob = _check(payload_edit=vt("0"))["quantization:G1.odd"]
    assert ob.holds is True and "rho_w(vartheta)" in detail(ob)


def _set(path, value):
    def edit(p):
        *head, last = path
        target = p
        for k in head:
            target = target[k]
        target[last] = value
    return edit


@pytest.mark.parametrize("path,value,key", [
    (("parameters", "G1.odd", "varpi"), "0.8", "parameters.G1.odd.varpi"),
    (("parameters", "G1.odd", "phi", "G1.even"), "x", "parameters.G1.odd.phi.G1.even"),
    (("parameters", "G1.odd", "phi"), [], "parameters.G1.odd.phi"),
    (("parameters", "G1.odd"), [], "parameters.G1.odd"),
    (("parameters", "G1.odd", "bogus"), "1", "parameters.G1.odd"),
    (("parameters",), [], "parameters"),
    (("small_gain", 0, "lambda"), "0.5", "small_gain[0].lambda"),
    (("small_gain", 0, "sigma", "G4.odd"), "one", "small_gain[0].sigma.G4.odd"),
    (("small_gain", 0, "sigma"), {"G4.odd": "1"}, "small_gain[0].sigma"),
    (("small_gain", 0, "bogus"), 1, "small_gain[0]"),
    (("small_gain", 0, "scc"), ["G4.odd", "G4.odd"], "small_gain[0].scc"),
    (("small_gain", 1, "scc"), ["G4.odd", "G4.even", "G4:2"], "small_gain[1].scc"),
    (("small_gain",), {}, "small_gain"),
    (("precision",), "0.8", "precision"),
    (("epsilon",), "0.8", "epsilon"),
])
def test_bad_parameters_name_their_key(path, value, key):
    with pytest.raises(FormatError) as info:
        _check(payload_edit=_set(path, value))
    assert info.value.key == key
    assert info.value.message


def test_object_errors_show_the_value_and_key_errors_the_fix():
    with pytest.raises(FormatError) as info:
        _check(payload_edit=_set(("parameters", "G1.odd"), [1]))
    assert info.value.message == "expected a table" and info.value.value == "[1]"
    with pytest.raises(FormatError) as info:
        _check(payload_edit=_set(("small_gain", 0, "bogus"), 1))
    assert info.value.fix == "give exactly ['lambda', 'scc', 'sigma']"
    with pytest.raises(FormatError) as info:
        _check(payload_edit=_set(("small_gain", 1, "scc"), ["G4.odd", "G4.even", "G4:2"]))
    assert info.value.value == ["G4.odd", "G4.even", "G4:2"]


def _gain_class(internal, inputs, **changed):
    from types import SimpleNamespace
    g = {n: "r" for n in ("psi_lower", "psi_upper", "kappa", "rho_w", "rho_u", "gamma_hat",
                          "ell")}
    g.update(changed)
    cls = SimpleNamespace(name="c", internal=internal, inputs=inputs,
                          gains={n: expr.parse(t) for n, t in g.items()})
    return (cls, *gains.coefficients(cls))


def test_a_zero_rho_is_allowed_only_without_those_inputs():
    from certify.check import obligations
    ob = obligations._gain_kinf(*_gain_class((), ("u",), rho_w="0*r"))
    assert ob.holds is True and detail(ob) == "all seven gains are c*r with c > 0"
    ob = obligations._gain_kinf(*_gain_class(("w",), (), rho_u="0*r"))
    assert ob.holds is True
    ob = obligations._gain_kinf(*_gain_class(("w",), (), rho_w="0*r"))
    assert ob.holds is False and detail(ob) == "rho_w: the zero gain is not K_inf"
    ob = obligations._gain_kinf(*_gain_class(("w",), ("u",), ell="-1/2*r"))
    assert ob.holds is False and detail(ob) == "ell = -1/2*r with c < 0 is not K_inf"


def test_the_case_study_details_of_kappa_and_small_gain():
    obs = _check()
    assert detail(obs["kappa_below_id:odd"]) == "kappa = 17/30*r < r for r > 0"
    # Every edge of the G4 SCC is tight: the first in order is named.
    assert detail(obs["small_gain:G4.even+G4.odd+G4:2"]).endswith(
        "; tightest G4.even<-G4.even: 9/13*1 <= 9/13*1")


def test_an_scc_without_internal_edges_names_no_tightest_edge():
    from fractions import Fraction

    from certify.check import obligations
    ob = obligations._sg_end(obligations._sg_start(("n",), Fraction(1, 2), {"n": Fraction(1)}))
    assert ob.holds is True and detail(ob) == (
        "lambda = 1/2 in (0, 1), sigma > 0, 0 edges with gamma_ij*sigma_j <= lambda*sigma_i, "
        "gamma_ij = rho_w/((1-kappa)*alpha_j)")


def test_a_side_bound_uses_the_slope_of_its_side():
    ob = _with_gains(psi_upper="1/2*r")["gains_dominate_dynamics:odd"]
    assert ob.holds is False and detail(ob) == "psi_upper = 1/2*r but 1*r (id) is needed"
    assert ob.values["psi_upper"] == F(1, 2) and ob.values["psi_upper needs"] == 1


def test_quantization_subtracts_rho_u_and_names_an_unevaluable_gain():
    def eta_u(p):
        p["parameters"]["G1.odd"]["eta_u"] = "1/500"

    ob = _check(payload_edit=eta_u)["quantization:G1.odd"]
    assert ob.holds is False and detail(ob).startswith("gamma_hat(eta_x) = 1/10 > 29/300 = ")
    assert ob.values["rho_u"] == F(1, 100)   # rho_u(eta_u) = 5 * 1/500
    ob = _with_gains(rho_w="r/(r - 4/5)")["quantization:G1.odd"]
    assert ob.holds is False and detail(ob).startswith("rho_w is not c*r")


def test_small_gain_names_what_22_needs():
    ob = _with_gains(rho_w="r^2")["small_gain:G4.even+G4.odd+G4:2"]
    assert ob.holds is False and detail(ob) == (
        "cannot decide the gain of G4.even<-G4.even exactly: (22) needs linear kappa, "
        "rho_w, psi_lower and ell")


def test_an_scc_given_as_a_string_is_refused_as_an_scc():
    with pytest.raises(FormatError) as info:
        _check(payload_edit=_set(("small_gain", 0, "scc"), "abc"))
    assert (info.value.key, info.value.message) == (
        "small_gain[0].scc", "scc must be a list of distinct node names")


def drift(kinds, pairs):
    """Return the pairs only the checker has and those only proofs/ has."""
    checker = set(kinds.items())
    return checker - pairs, pairs - checker


def test_checker_and_proofs_state_the_same_obligations():
    only_checker, only_proofs = drift(obligations.KINDS, proofs.obligation_pairs())
    assert not only_checker, f"checked but stated in no proofs/ hypothesis: {only_checker}"
    assert not only_proofs, f"stated in proofs/ but not checked: {only_proofs}"


def test_every_kind_has_a_single_equation():
    pairs = proofs.obligation_pairs()
    assert len({k for k, _ in pairs}) == len(pairs)


def test_removing_a_checker_obligation_is_caught(monkeypatch):
    for kind in list(obligations.KINDS):
        reduced = {k: v for k, v in obligations.KINDS.items() if k != kind}
        monkeypatch.setattr(obligations, "KINDS", reduced)
        only_checker, only_proofs = drift(obligations.KINDS, proofs.obligation_pairs())
        assert not only_checker and only_proofs == {(kind, proofs_equation(kind))}
        monkeypatch.undo()


def proofs_equation(kind):
    return next(e for k, e in proofs.obligation_pairs() if k == kind)


def _without_kind(kind):
    """Return every result with the hypotheses of one kind unmarked."""
    out = []
    for r in proofs.RESULTS:
        hyps = tuple(dataclasses.replace(h, kind=None) if h.kind == kind else h
                     for h in r.hypotheses)
        out.append(dataclasses.replace(r, hypotheses=hyps))
    return tuple(out)


@pytest.mark.parametrize("kind", sorted(obligations.KINDS))
def test_removing_a_proofs_hypothesis_is_caught(kind, monkeypatch):
    monkeypatch.setattr(proofs, "RESULTS", _without_kind(kind))
    only_checker, only_proofs = drift(obligations.KINDS, proofs.obligation_pairs(proofs.RESULTS))
    assert only_checker == {(kind, obligations.KINDS[kind])} and not only_proofs


def test_a_changed_equation_number_is_caught(monkeypatch):
    monkeypatch.setitem(obligations.KINDS, "quantization", "(20)")
    only_checker, only_proofs = drift(obligations.KINDS, proofs.obligation_pairs())
    assert only_checker == {("quantization", "(20)")}
    assert only_proofs == {("quantization", "(19)")}


def test_what_the_checker_discharges_is_stated_in_proofs():
    """On the case study the checker emits every kind, each stated in proofs/."""

    from certify.check.verify import check_certificate
    data = DATA / "certificates"
    verdict = check_certificate((data / "good.cert").read_bytes(),
                                (data / "signer.pub").read_bytes())
    emitted = {(o.kind, o.equation) for o in verdict.obligations if o.kind != "optimality"}
    assert emitted == proofs.obligation_pairs()

CONTROLLER = "check-controller"


def test_controller_checker_and_proposition_state_the_same_obligations():
    pairs = proofs.obligation_pairs(checker=CONTROLLER)
    assert pairs == set(controller.KINDS.items()) == {("safe_set", "Def. safety controller"),
                                                     ("image", "Def. safety controller")}
    # The certificate checker's pairs exclude them, and the reverse.
    assert not pairs & proofs.obligation_pairs()


@pytest.mark.parametrize("kind", sorted(controller.KINDS))
def test_removing_a_controller_obligation_is_caught(kind, monkeypatch):
    monkeypatch.setattr(proofs, "RESULTS", _without_kind(kind))
    only_checker, only_proofs = drift(controller.KINDS,
                                      proofs.obligation_pairs(proofs.RESULTS, CONTROLLER))
    assert only_checker == {(kind, controller.KINDS[kind])} and not only_proofs
    monkeypatch.undo()
    reduced = {k: v for k, v in controller.KINDS.items() if k != kind}
    only_checker, only_proofs = drift(reduced, proofs.obligation_pairs(checker=CONTROLLER))
    assert not only_checker and only_proofs == {(kind, controller.KINDS[kind])}


def test_what_the_controller_checker_refutes_is_stated_in_proofs():
    """The known-bad controllers hit every obligation kind, and only those."""
    import json
    expected = json.loads((DATA / "controllers"
                           / "expected.json").read_text())
    refuted = {v["kind"] for v in expected.values() if v["exit"] == 1}
    assert set(controller.KINDS) <= refuted
    stated = {k for k, _ in proofs.obligation_pairs(checker=CONTROLLER)}
    assert refuted - stated <= {"node", "class", "grid", "input"}


def test_controller_kinds_are_the_table_of_the_contract():
    import re
    text = (ROOT / "docs" / "certificate.md").read_text(encoding="utf-8")
    table = text[text.index("## Controller obligation kinds"):].split("\n## ")[0]
    rows = re.findall(r"^\| `(\w+)` \| ([^|]+?) \|", table, flags=re.M)
    assert dict(rows) == controller.KINDS


PUB = build.public_pem("signer")


def _verdict(edit):
    p = build.case_study_payload()
    edit(p["network"]["classes"]["odd"])
    p["network_sha256"] = build.network_sha256(p["network"])
    return verify.check_certificate(build.sign(p), PUB)


def _obligation(verdict, oid):
    return next(o for o in verdict.obligations if o.id == oid)


def test_a_false_kappa_behind_zero_times_x_squared_fails():
    def edit(cls):
        cls["dynamics"]["x"] += " + 0*x*x"
        cls["gains"]["kappa"] = "1/100*r"
    v = _verdict(edit)
    ob = _obligation(v, "gains_dominate_dynamics:odd")
    assert not v.valid and ob.holds is False
    assert (ob.values["kappa"], ob.values["kappa needs"]) == (F(1, 100), F(17, 30))


def test_false_gains_behind_abs_of_the_difference_fail():
    from certify.spec import name_inf_norm

    def edit(cls):
        cls["lyapunov"] = "abs(x - x')"
        cls["gains"]["rho_u"] = "r"
        cls.update(name_inf_norm({"classes": {"odd": cls}})["classes"]["odd"])
        assert cls["lyapunov"] == "inf_norm"
    v = _verdict(edit)
    ob = _obligation(v, "gains_dominate_dynamics:odd")
    assert not v.valid and ob.holds is False
    assert (ob.values["rho_u"], ob.values["rho_u needs"]) == (1, 5)


@pytest.mark.parametrize("where, text, named", [
    ("dynamics", "17/30*x + 3/20*w1 + 3/20*w2 + 5*u + x/0", "x+ is "),
    ("dynamics", "17/30*x + 3/20*w1 + 3/20*w2 + 5*u + 1/(x - 1)", "x+ is "),   # 1 is in X = [0, 50]
    ("output_map", "x/(x - 20)", "y is "),
])
def test_dynamics_undefined_on_the_sets_fail_in_check_and_design(where, text, named):
    def edit(cls):
        cls[where][next(iter(cls[where]))] = text
    v = _verdict(edit)
    bad = [o for o in v.obligations if o.holds is False]
    # issue 12: the proof of (16)-(18) needs the derivatives there too, and fails with them
    assert not v.valid and bad and {o.kind for o in bad} <= {"grid_span", "gains_dominate_dynamics"}
    assert any(detail(o).startswith(named) and "undefined on X x U x W" in detail(o) for o in bad)
    net = build.case_study_payload()["network"]
    edit(net["classes"]["odd"])
    with pytest.raises(DesignError) as info:
        design(load_network(net), "4/5")
    assert info.value.cls == "odd" and info.value.equation == "(1)"
    assert info.value.message.startswith(named) or "in-neighbour" in info.value.message


def test_a_divisor_away_from_zero_is_defined():
    def edit(cls):
        cls["dynamics"]["x"] = "17/30*x + 3/20*w1 + 3/20*w2 + 5*u + 0*x/(x + 1)"
    v = _verdict(edit)
    assert all(o.holds is not False for o in v.obligations if o.kind == "grid_span")


def test_an_in_neighbour_output_map_undefined_on_its_states_leaves_w_unknown():
    # _boxes marks W None for every class fed by such an in-neighbour; (16)-(18) then fails.
    p = build.case_study_payload()
    p["network"]["classes"]["odd"]["output_map"]["y"] = "x/(x - 20)"
    p["network_sha256"] = build.network_sha256(p["network"])
    v = verify.check_certificate(build.sign(p), SIGNER_PUB)
    unknown = [o for o in v.obligations if o.reason.startswith("W is unknown")]
    assert not v.valid and unknown
    assert all(o.kind == "gains_dominate_dynamics" and o.holds is False for o in unknown)


def test_a_network_without_inputs_has_an_input_span_of_zero():
    payload = build.case_study_payload()
    for cls in payload["network"]["classes"].values():
        cls["inputs"], cls["input_set"] = [], {}
        cls["dynamics"] = {k: v.replace(" + 5*u", "") for k, v in cls["dynamics"].items()}
        cls["gains"]["rho_u"] = "0*r"
    for params in payload["parameters"].values():
        params["eta_u"] = "0"
    assert all("u" not in v for c in payload["network"]["classes"].values()
               for v in c["dynamics"].values())
    obs = {o.id: o for o in obligations.discharge(
        payload, load_network(payload["network"]).quotient())}
    assert all(o.holds for o in obs.values())
    span = obs["grid_span:G1.odd"].values
    assert (span["eta_u"], span["span_u"]) == (0, 0)

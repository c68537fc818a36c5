"""Optimal design: known answers, bad certificates, properties."""

import ast
import copy
import math
from fractions import Fraction as F
from pathlib import Path

import pytest
from hypothesis import event, example, given, settings
from hypothesis import strategies as st

from certify.check.errors import FormatError
from certify.errors import DesignError
from certify.check.network import load_network
from certify.check.optimality import build_lp, check_optimality, coefficients
from certify.parameters.algorithm1 import design_payload
from certify.parameters.optimal import optimize, solve
from certify.parameters.simplex import exact_simplex
from certify.spec import normalize
from certify.spec import load_spec
from tests.strategies import class_spec, networks

ROOT = Path(__file__).resolve().parent.parent
CASE = ROOT / "examples" / "road_traffic" / "network.toml"
HETERO = ROOT / "examples" / "heterogeneous" / "network.toml"


@pytest.fixture(scope="module")
def case():
    return load_spec(CASE)


@pytest.fixture(scope="module")
def best_precision(case):
    return optimize(case, "precision", eta_x="1/10")


@pytest.fixture(scope="module")
def best_grid(case):
    return optimize(case, "grid", precision="4/5")


def _verdicts(fragments, net):
    payload = dict(fragments, network=normalize(net))
    return {o.id: o.holds for o in check_optimality(payload, net.quotient())}


def _paper_obligations_hold(fragments, net, base):
    """Run the main checker's obligations on the merged payload."""
    from certify.check.obligations import discharge

    payload = dict(base)
    payload.update(fragments)
    failed = [o for o in discharge(payload, net.quotient()) if o.holds is False]
    return not failed


def _all_hold(fragments, net):
    verdicts = _verdicts(fragments, net)
    return set(verdicts) == {"optimality:design", "optimality:dual", "optimality:bound"} \
        and all(v is True for v in verdicts.values())


# Known answers: the case study.

def test_best_precision_at_a_tenth_is_three_quarters(best_precision, case):
    assert best_precision["precision"] == "3/4"
    assert best_precision["epsilon"] == "3/4"
    opt = best_precision["optimality"]
    assert (opt["value"], opt["bound"], opt["eta_x"]) == ("3/4", "3/4", "1/10")
    assert "optimal among class-uniform parameters" in opt["statement"]
    assert all(c["eta_x"] == "1/10" for c in best_precision["parameters"].values())
    assert _all_hold(best_precision, case)


def test_coarsest_grid_at_four_fifths_is_eight_75ths(best_grid, case):
    opt = best_grid["optimality"]
    assert (opt["value"], opt["bound"], opt["precision"]) == ("8/75", "8/75", "4/5")
    assert min(F(c["eta_x"]) for c in best_grid["parameters"].values()) == F(8, 75)
    assert best_grid["precision"] == "4/5" and best_grid["epsilon"] == "4/5"
    assert _all_hold(best_grid, case)


def test_clarabel_point_gives_a_warm_start(case):
    for kw in ({"eta_x": "1/10"}, {"precision": "4/5"}):
        sol = solve(case, "precision" if "eta_x" in kw else "grid", compare=False, **kw)
        assert sol.crossover["warm"] is True
        assert abs(abs(sol.float_value) - float(sol.value)) < 1e-6


def test_payload_fragments_are_exact_strings_and_deterministic(best_precision, case):
    def numbers(obj):
        if isinstance(obj, dict):
            for v in obj.values():
                yield from numbers(v)
        elif isinstance(obj, list):
            for v in obj:
                yield from numbers(v)
        else:
            yield obj
    assert not any(isinstance(v, float) for v in numbers(best_precision))
    assert optimize(case, "precision", eta_x="1/10") == best_precision


def test_case_study_classes_carry_every_in_neighbour(best_precision, case):
    q = case.quotient()
    assert set(best_precision["parameters"]) == set(q.nodes)
    for n, c in best_precision["parameters"].items():
        assert set(c["phi"]) == set(q.in_neighbours()[n])
        assert set(c) == {"varpi", "vartheta", "eta_x", "eta_x_max", "eta_u", "phi"}


def test_algorithm1_is_reported_beside_the_optimum(best_precision, best_grid):
    assert best_precision["design"]["algorithm1"]["precision"] == "3/4"
    assert best_grid["design"]["algorithm1"]["eta_x_min"] == "8/75"
    assert best_grid["design"]["method"] == "optimal"


def test_cells_cost_has_a_verified_lower_bound(case):
    f = optimize(case, "grid", precision="4/5", cost="cells")
    opt = f["optimality"]
    assert opt["objective"] == "cells"
    assert F(opt["bound"]) <= F(opt["value"]) <= F(f["design"]["algorithm1"]["cells"])
    # 16 quotient nodes of width 50: one cell per period per node at most
    # 50/(8/75) each, so the uniform 8/75 grid costs 7500.
    assert F(opt["value"]) == 7500
    assert F(opt["value"]) - F(opt["bound"]) < F(1, 100)
    assert _all_hold(f, case)


# Known-bad certificates: each tampering is caught.

def _tampered(fragments, change):
    bad = copy.deepcopy(fragments)
    change(bad)
    return bad


@pytest.mark.parametrize("change, failing", [
    (lambda f: f["optimality"].update(value="7/10"), "optimality:design"),
    (lambda f: f.update(precision="7/10"), "optimality:design"),
    (lambda f: f["parameters"]["G3.odd"].update(varpi="7/10"), "optimality:design"),
    (lambda f: f["parameters"]["G3.odd"].update(eta_x="1/5"), "optimality:design"),
    (lambda f: f["optimality"].update(eta_x="1/20"), "optimality:design"),
    (lambda f: f["optimality"]["multipliers"].update(
        {"quantization:G1.even": "7"}), "optimality:dual"),
    (lambda f: f["optimality"]["multipliers"].update(
        {"uniform_varpi:G1.even": "-1"}), "optimality:dual"),
    (lambda f: f["optimality"]["multipliers"].update(
        {"made_up:G1.even": "1"}), "optimality:dual"),
    # y = 0 and y/2 are dual feasible (c ≥ 0) but bound only 0 and 3/8.
    (lambda f: f["optimality"]["multipliers"].clear(), "optimality:bound"),
    (lambda f: f["optimality"]["multipliers"].update(
        {k: str(F(v) / 2) for k, v in f["optimality"]["multipliers"].items()}),
     "optimality:bound"),
])
def test_tampered_precision_certificates_are_rejected(best_precision, case, change, failing):
    verdicts = _verdicts(_tampered(best_precision, change), case)
    assert verdicts[failing] is False
    assert verdicts["optimality:bound"] is False


def test_weaker_but_valid_multipliers_do_not_prove_optimality(best_grid, case):
    # Doubling every multiplier keeps y ≥ 0 but the reduced cost of t,
    # −1 + 2, is fine while the bound doubles: no longer equal to the value.
    bad = _tampered(best_grid, lambda f: f["optimality"]["multipliers"].update(
        {k: str(2 * F(v)) for k, v in f["optimality"]["multipliers"].items()}))
    verdicts = _verdicts(bad, case)
    assert verdicts["optimality:dual"] is True
    assert verdicts["optimality:bound"] is False


def test_grid_claim_at_another_precision_is_rejected(best_grid, case):
    bad = _tampered(best_grid, lambda f: f["optimality"].update(precision="1"))
    assert _verdicts(bad, case)["optimality:design"] is False


def test_a_suboptimal_design_is_not_certified_optimal(best_grid, case):
    # A finer but feasible grid: the design holds, the bound 8/75 does not match it.
    def finer(f):
        for c in f["parameters"].values():
            c["eta_x"] = "1/10"
        f["optimality"]["value"] = "1/10"
    verdicts = _verdicts(_tampered(best_grid, finer), case)
    assert verdicts["optimality:design"] is True
    assert verdicts["optimality:bound"] is False


@pytest.mark.parametrize("optimality", [
    None, {"objective": "fastest"}, {"objective": "grid", "precision": 0.8},
    {"objective": "precision", "eta_x": "1/10", "value": "3/4", "multipliers": []},
])
def test_malformed_optimality_is_a_format_error(best_precision, case, optimality):
    payload = dict(best_precision, network=normalize(case), optimality=optimality)
    with pytest.raises(FormatError):
        check_optimality(payload, case.quotient())


def test_the_checker_imports_only_the_standard_library():
    tree = ast.parse((ROOT / "certify" / "check" / "optimality.py").read_text())
    imports = {("." * n.level + (n.module or "")) if isinstance(n, ast.ImportFrom)
               else a.name for n in ast.walk(tree) if isinstance(n, (ast.Import, ast.ImportFrom))
               for a in n.names}
    assert imports <= {"__future__", "dataclasses", "fractions", "math", ".", ".errors",
                       ".rational", ".obligations"}
    calls = {n.func.id for n in ast.walk(tree)
             if isinstance(n, ast.Call) and isinstance(n.func, ast.Name)}
    assert not calls & {"float", "eval", "exec", "compile", "__import__"}
    assert not any(isinstance(n, ast.Constant) and isinstance(n.value, float)
                   for n in ast.walk(tree))


# Refusals.

def test_nonlinear_gains_are_refused():
    spec = class_spec(F(1, 2), [F(1, 4)])
    spec["gains"]["kappa"] = "1/2*r + 1/100*r^2"
    net = load_network({"classes": {"c": spec}, "subnetworks": {"S": {
        "period": 1, "residues": ["c"], "offsets": {"c": [1]}}}, "links": []})
    with pytest.raises(DesignError, match="linear"):
        optimize(net, "precision", eta_x="1/10")


@pytest.mark.parametrize("kwargs, key", [
    ({"objective": "precision"}, "--eta-x"),
    ({"objective": "precision", "eta_x": "0"}, "--eta-x"),
    ({"objective": "precision", "eta_x": "51"}, "--eta-x"),
    ({"objective": "grid"}, "--precision"),
    ({"objective": "grid", "precision": "4/5", "cost": "volume"}, "--cost"),
    ({"objective": "speed", "precision": "4/5"}, "--optimize"),
    ({"objective": "grid", "precision": "4/5", "eta_u": "-1"}, "--eta-u"),
])
def test_bad_parameters_are_refused_naming_the_option(case, kwargs, key):
    with pytest.raises(DesignError) as err:
        optimize(case, **kwargs)
    assert key in str(err.value)


def test_small_gain_failure_makes_the_lp_infeasible():
    # κ = 1/2, ρ_w = 3/5 on a self-loop: γ = 6/5 ≥ 1, no design exists.
    net = load_network({"classes": {"c": class_spec(F(1, 2), [F(3, 5)])}, "subnetworks": {
        "S": {"period": 1, "residues": ["c"], "offsets": {"c": [1]}}}, "links": []})
    with pytest.raises(DesignError, match="no class-uniform design"):
        optimize(net, "precision", eta_x="1/10")


# The exact simplex on its own.

def test_exact_simplex_textbook_lp():
    # max 3x + 5y s.t. x <= 4, 2y <= 12, 3x + 2y <= 18: optimum 36 at (2, 6).
    A = [[F(1), F(0)], [F(0), F(2)], [F(3), F(2)]]
    x, y, _ = exact_simplex(A, [F(4), F(12), F(18)], [F(-3), F(-5)])
    assert x == [2, 6]
    assert y == [0, F(3, 2), 1]     # the textbook shadow prices


def test_exact_simplex_needs_phase_one_and_detects_infeasibility():
    # min x s.t. -x <= -3 (x >= 3): b < 0, the slack basis is infeasible.
    x, y, _ = exact_simplex([[F(-1)]], [F(-3)], [F(1)])
    assert x == [3] and y == [1]
    with pytest.raises(DesignError):
        exact_simplex([[F(-1)], [F(1)]], [F(-3), F(2)], [F(1)])


@given(st.lists(st.lists(st.fractions(-3, 3, max_denominator=4), min_size=3, max_size=3),
                min_size=1, max_size=4),
       st.lists(st.fractions(-1, 3, max_denominator=4), min_size=3, max_size=3),
       st.none() | st.lists(st.floats(0, 5), min_size=3, max_size=3))
def test_exact_simplex_certificate_is_a_dual_proof(rows, c, hint):
    # Over A x ≤ 1 and x ≤ 1 (so bounded), x ≥ 0: x = 0 is feasible. Any
    # hint, good or bad, must end in the same exact optimum.
    rows = rows + [[F(int(i == j)) for j in range(3)] for i in range(3)]
    b = [F(1)] * len(rows)
    x, y, _ = exact_simplex(rows, b, c, hint)
    cold, _, _ = exact_simplex(rows, b, c)
    assert sum(ci * xi for ci, xi in zip(c, x)) == sum(ci * xi for ci, xi in zip(c, cold))
    assert all(v >= 0 for v in x) and all(v >= 0 for v in y)
    assert all(sum(a * v for a, v in zip(r, x)) <= 1 for r in rows)
    reduced = [c[j] + sum(y[k] * rows[k][j] for k in range(len(rows))) for j in range(3)]
    assert all(d >= 0 for d in reduced)
    assert sum(ci * xi for ci, xi in zip(c, x)) == -sum(b[k] * y[k] for k in range(len(b)))


# Properties on random networks.

def _least_fixed_point(net, eta_x):
    """Smallest ϖ by value iteration in floats: independent of the LP."""
    q = net.quotient()
    co = {n: coefficients(node.cls) for n, node in q.nodes.items()}
    src = {n: [(j, float(co[j].alpha_inv)) for j in js] for n, js in q.in_neighbours().items()}
    base = {n: float(co[n].gamma_hat * eta_x / (1 - co[n].kappa)) for n in q.nodes}
    gain = {n: float(co[n].rho_w / (1 - co[n].kappa)) for n in q.nodes}
    v = {n: 0.0 for n in q.nodes}
    for _ in range(3000):
        v = {n: base[n] + gain[n] * max((a * v[j] for j, a in src[n]), default=0.0)
             for n in q.nodes}
    return max(v.values())


def _two_cycle(a, d):
    return {"classes": {"c": class_spec(a, [d])}, "subnetworks": {
        "S": {"period": 1, "residues": ["c"], "offsets": {"c": [1]}, "exceptions": {}}},
        "nodes": {}, "links": []}


_FRAC = st.fractions(min_value=F(1, 20), max_value=F(19, 20), max_denominator=20)


@st.composite
def small_gain_networks(draw):
    """Random networks whose classes get γ_ij < 1: ρ_w < 1 − κ."""
    data = draw(networks())
    for name, spec in data["classes"].items():
        a, share = draw(_FRAC), draw(_FRAC)
        k = len(spec["internal"])
        data["classes"][name] = class_spec(a, [(1 - a) * share / k] * k, draw(_FRAC) * 4)
    return data


@settings(max_examples=30)
@given(st.one_of(networks(), small_gain_networks()), st.sampled_from([F(1), F(4, 5)]))
@example(_two_cycle(F(17, 30), F(3, 10)), F(4, 5))
def test_optimum_never_worse_than_algorithm1_and_certified(data, precision):
    net = load_network(data)
    try:
        a1 = design_payload(net, precision)
    except DesignError:
        event("Algorithm 1 refuses")
        with pytest.raises(DesignError):
            optimize(net, "grid", precision=precision)
        return
    a1_grid = min(F(c["eta_x"]) for c in a1["parameters"].values())
    event("designed")
    grid = solve(net, "grid", precision=precision, compare=False)
    assert grid.value >= a1_grid
    assert F(grid.fragments["optimality"]["bound"]) == grid.value
    assert math.isclose(-grid.float_value, float(grid.value), rel_tol=1e-5, abs_tol=1e-7)
    assert _all_hold(grid.fragments, net)
    assert _paper_obligations_hold(grid.fragments, net, a1)
    best = solve(net, "precision", eta_x=a1_grid, compare=False)
    assert best.value <= precision
    assert F(best.fragments["optimality"]["bound"]) == best.value
    assert math.isclose(float(best.value), _least_fixed_point(net, a1_grid), rel_tol=1e-6)
    assert _all_hold(best.fragments, net)
    assert _paper_obligations_hold(best.fragments, net, a1)


def test_lp_has_one_phi_per_in_neighbour_not_per_slot():
    # Cell 1 of the two-offset class reads cells 2 and 3, both of class c:
    # one quotient pair c <- c, one φ and one (14) row.
    data = _two_cycle(F(1, 2), F(1, 5))
    data["subnetworks"]["S"]["offsets"]["c"] = [1, 2]
    data["classes"]["c"] = class_spec(F(1, 2), [F(1, 10), F(1, 10)])
    lp = build_lp(load_network(data).quotient(), "precision", eta_x=F(1, 10))
    assert [r.id for r in lp.rows if r.id.startswith("compositional")] == ["compositional:S.c<-S.c"]
    assert sum(v.startswith("phi:") for v in lp.variables) == 1


@pytest.mark.skipif(not HETERO.exists(), reason="heterogeneous example not present")
def test_heterogeneous_example_beats_algorithm1():
    net = load_spec(HETERO)
    f = optimize(net, "precision", eta_x="1/10")
    assert F(f["precision"]) < F(f["design"]["algorithm1"]["precision"])
    assert F(f["epsilon"]) < F(f["design"]["algorithm1"]["epsilon"])
    assert _all_hold(f, net)
    g = optimize(net, "grid", precision="1")
    assert F(g["optimality"]["value"]) > F(g["design"]["algorithm1"]["eta_x_min"])
    assert _all_hold(g, net)


# End to end: certify design --optimize, signed, then certify check.

@pytest.mark.parametrize("argv, claim", [
    (["--optimize", "precision", "--eta-x", "1/10"], "3/4"),
    (["--optimize", "grid", "--precision", "4/5"], "8/75"),
    (["--optimize", "grid", "--precision", "4/5", "--cost", "cells"], "7500"),
])
def test_signed_optimal_certificate_is_checked(tmp_path, argv, claim):
    import argparse

    from certify.check.verify import check_certificate
    from certify.commands import design as command
    from certify.signing import keygen, sign_payload

    parser = argparse.ArgumentParser()
    command.add_arguments(parser)
    payload = command.build_payload(parser.parse_args([str(CASE)] + argv))
    assert payload["optimality"]["value"] == claim
    key, pub = keygen(tmp_path / "keys")
    verdict = check_certificate(sign_payload(payload, key), pub.read_bytes())
    ours = [o for o in verdict.obligations if o.kind == "optimality"]
    assert verdict.valid, verdict.problems or [o for o in verdict.obligations if o.holds is False]
    assert {o.id for o in ours} == {"optimality:design", "optimality:dual", "optimality:bound"}
    assert all(o.holds is True for o in ours)
    # The same payload with a multiplier raised past the proof is refused.
    bad = copy.deepcopy(payload)
    row = sorted(bad["optimality"]["multipliers"])[0]
    bad["optimality"]["multipliers"][row] = str(F(bad["optimality"]["multipliers"][row]) + 5)
    assert not check_certificate(sign_payload(bad, key), pub.read_bytes()).valid

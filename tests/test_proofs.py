"""proofs/: every derivation holds, and each can fail.

Each result must hold as stated, fail when any one hypothesis is
dropped (no hypothesis is decoration), and fail when a hypothesis is
replaced by the paper's slips or by a plausible mistake. The stated
relations are also checked against the case study in exact numbers.
"""

import subprocess
import sys
from fractions import Fraction

import pytest
import sympy as sp

import proofs
from proofs import accuracy, controller, derivation, quotient, theorem2, theorem3, theorem4
from proofs.derivation import Hypothesis, Result, apply, combine, eq, le, lt, reciprocal, subst


def test_python_m_proofs_prints_one_line_per_result_and_exits_0():
    out = subprocess.run([sys.executable, "-m", "proofs"], capture_output=True, text=True,
                         check=False, timeout=300)
    assert out.returncode == 0, out.stdout + out.stderr
    lines = out.stdout.splitlines()
    assert len(lines) == len(proofs.RESULTS) + 1
    for r, line in zip(proofs.RESULTS, lines):
        assert line.startswith(r.name) and " holds " in line
    assert lines[-1] == f"{len(proofs.RESULTS)} of {len(proofs.RESULTS)} results hold."


def test_python_m_proofs_exits_1_when_a_result_fails(monkeypatch, capsys):
    from proofs import __main__ as main
    broken = Result("broken", "x ≤ 0 from nothing", (), (("x<=0", le(sp.Symbol("x"), 0)),), ())
    monkeypatch.setattr(main, "RESULTS", proofs.RESULTS[:1] + (broken,))
    assert main.main() == 1
    out = capsys.readouterr().out
    assert "broken" in out and "FAILS" in out and "1 of 2 results hold." in out


@pytest.mark.parametrize("result", proofs.RESULTS, ids=lambda r: r.name)
def test_each_result_holds(result):
    verdict = result.check()
    assert verdict.holds, verdict.detail


_CASES = [(r, h.label) for r in proofs.RESULTS for h in r.hypotheses]


@pytest.mark.parametrize("result,label", _CASES, ids=[f"{r.name}-{l}" for r, l in _CASES])
def test_dropping_any_hypothesis_breaks_the_derivation(result, label):
    verdict = result.check(drop=[label])
    assert not verdict.holds, f"{label} is not needed by {result.name}"


T2, T4 = theorem2, theorem4

# label -> (result, hypothesis label, broken statement, what the break is)
BROKEN = {
    "(19) without rho_u": (T2.LINEAR, "(19)", le(T2.g * T2.eta_x, T2.varpi - T2.k * T2.varpi
                                                 - T2.pw * T2.vartheta)),
    "(19) with kappa for 1-kappa": (T2.LINEAR, "(19)", le(T2.g * T2.eta_x, T2.k * T2.varpi
                                                          - T2.pw * T2.vartheta - T2.pu * T2.eta_u)),
    "(19) K∞ without rho_w": (T2.KINF, "(19)", le(T2.gf(T2.eta_x), T2.varpi - T2.kf(T2.varpi)
                                                  - T2.puf(T2.eta_u))),
    "kappa may be negative": (T2.LINEAR, "0<=kappa", le(T2.k, 1)),
    "(18) with a factor 2": (T2.LINEAR, "(18)", le(T2.Vp, T2.Vm + 2 * T2.g * T2.dx)),
    "forward (19) doubled": (T2.FORWARD, "(19)", le(T2.g * T2.eta_x, 2 * T2._S)),
    "(13) lower bound reversed": (theorem3.WELL_DEFINED, "(13)l", le(theorem3.varpi_i,
                                                                   theorem3.vlow)),
    "(14) without phi": (theorem3.LINEAR, "(14)", le(theorem3.varpi_j / theorem3.a_j,
                                                      theorem3.vartheta_i)),
    "(14) with alpha for alpha^-1": (theorem3.LINEAR, "(14)", le(
        theorem3.a_j * theorem3.varpi_j + theorem3.phi, theorem3.vartheta_i)),
    "(13) reversed": (theorem3.LINEAR, "varpi_i<=varpi", le(theorem3.varpi, theorem3.varpi_i)),
    "(29) with kappa (Algorithm 1 slip)": (T4.INSIDE, "(29)", lt(
        T4.pw * T4.Phi, T4.k * T4.varpi_i - T4.pw * T4.M)),
    "(26) with lambda = 1": (T4.INSIDE, "lambda<1", le(T4.lam, 1)),
    "(26) without (1 - kappa)": (T4.INSIDE, "(26)", le(T4.pw / T4.a_j * T4.sig_j,
                                                       T4.lam * T4.sig_i)),
    "line 5 with r = 2 varpi / max sigma": (T4.FIRST, "r", eq(T4.smax * T4.r, 2 * T4.varpi)),
    "line 7 without the cap of (13)": (T4.UPSTREAM, "r<=first", le(T4.r * T4.smax, 2 * T4.varpi)),
    "accuracy with alpha for alpha^-1": (accuracy.LINEAR, "epsilon", le(
        accuracy.a * accuracy.varpi, accuracy.eps)),
    "quotient: phi of another edge": (quotient.EDGES, "phi_ij=phi_pq",
                                      eq(quotient.phi_q, 2 * quotient.phi)),
    "controller keeps x' in dom only if x' is safe": (controller.CONTROLLER[2], "(ii) local",
                                                       sp.Implies(sp.And(*sp.symbols(
                                                           "D_i U_i W_i P_i Sn_i")),
                                                           sp.Symbol("Dn_i"))),
}


@pytest.mark.parametrize("name", sorted(BROKEN))
def test_a_broken_hypothesis_breaks_the_derivation(name):
    result, label, statement = BROKEN[name]
    assert result.check().holds
    verdict = result.check(replace={label: statement})
    assert not verdict.holds and verdict.detail


# The case study in exact numbers (README): kappa = 17/30, rho_w = 3/10,
# rho_u = 5, gamma_hat = 1, varpi_i = vartheta_i = 4/5, eta_u = 0.
CASE = {T2.k: Fraction(17, 30), T2.pw: Fraction(3, 10), T2.pu: 5, T2.g: 1,
        T2.varpi: Fraction(4, 5), T2.vartheta: Fraction(4, 5), T2.eta_u: 0}


def _holds(rel, values):
    return bool(rel.subs({k: sp.Rational(v) for k, v in values.items()}))


def test_case_study_quantization_bound_is_8_75():
    rel = T2.LINEAR.hypothesis("(19)").statement
    assert _holds(rel, {**CASE, T2.eta_x: Fraction(1, 10)})
    assert _holds(rel, {**CASE, T2.eta_x: Fraction(8, 75)})
    assert not _holds(rel, {**CASE, T2.eta_x: Fraction(8, 75) + Fraction(1, 10**9)})


def test_case_study_small_gain_is_9_13():
    rel = T4.INSIDE.hypothesis("(26)").statement
    values = {T4.pw: Fraction(3, 10), T4.k: Fraction(17, 30), T4.a_j: 1, T4.sig_i: 1,
              T4.sig_j: 1}
    assert _holds(rel, {**values, T4.lam: Fraction(9, 13)})
    assert not _holds(rel, {**values, T4.lam: Fraction(9, 13) - Fraction(1, 10**9)})


def test_case_study_accuracy_is_4_5():
    rel = accuracy.LINEAR.hypothesis("epsilon").statement
    assert _holds(rel, {accuracy.varpi: Fraction(4, 5), accuracy.a: 1, accuracy.eps: Fraction(4, 5)})
    assert not _holds(rel, {accuracy.varpi: Fraction(4, 5), accuracy.a: 1,
                            accuracy.eps: Fraction(79, 100)})


def test_every_kind_is_the_checkers_table():
    kinds = {h.kind for r in proofs.RESULTS for h in r.hypotheses
             if h.checker == "check"} - {None}
    controller = {h.kind for r in proofs.RESULTS for h in r.hypotheses
                  if h.checker == "check-controller"} - {None}
    assert controller == {"safe_set", "image"}
    assert {h.checker for r in proofs.RESULTS for h in r.hypotheses} == {
        "check", "check-controller"}
    assert kinds == {"gain_kinf", "kappa_below_id", "gains_dominate_dynamics", "grid_span",
                     "quantization", "compositional", "uniform_alpha", "uniform_varpi",
                     "accuracy", "small_gain"}


# The rules of the derivation checker, each shown to reject a bad step.
x, y, z = sp.symbols("x y z", real=True)


def _one(hyps, steps, goal):
    return Result("t", "t", tuple(Hypothesis(f"h{n}", s, "(0)") for n, s in enumerate(hyps)),
                  (("goal", goal),), tuple(steps)).check()


def test_combine_accepts_a_valid_combination():
    assert _one([le(x, y), le(y, z)], [combine("s", le(x, z), (1, "h0"), (1, "h1"))], le(x, z)).holds


@pytest.mark.parametrize("steps,goal", [
    ([combine("s", le(x, z), (1, "h0"))], le(x, z)),                      # missing a fact
    ([combine("s", le(x, z), (-1, "h0"), (2, "h1"))], le(x, z)),          # negative coefficient
    ([combine("s", le(x, z), (y, "h0"), (1, "h1"))], le(x, z)),           # symbolic coefficient
    ([combine("s", lt(x, z), (1, "h0"), (1, "h1"))], lt(x, z)),           # strict from <=
    ([combine("s", eq(x, z), (1, "h0"), (1, "h1"))], eq(x, z)),           # = from <=
    ([combine("s", le(x, z), (1, "h0", "h1"))], le(x, z)),                # product is not a sum
    ([combine("s", le(x, z), (1, "h9"))], le(x, z)),                      # unknown fact
    ([reciprocal("s", lt(0, 1 / x), "h0")], lt(0, 1 / x)),                # not from 0 < x
    ([subst("s", le(z, z), "h0", "h1")], le(z, z)),                       # h1 is not x = ...
    ([], le(x, z)),                                                       # conclusion not derived
    ([combine("s", le(x, y), (1, "h0")), combine("s", le(x, y), (1, "h0"))], le(x, y)),  # reuse
])
def test_a_bad_step_is_rejected(steps, goal):
    assert not _one([le(x, y), le(y, z)], steps, goal).holds


def test_an_equation_times_its_own_reciprocal_derives_nothing():
    # x = y gives 0 = 0 only: (z - x)/(y - x) * (y - x) would "prove" x <= z.
    bad = combine("s", le(x, z), ((z - x) / (y - x), "h0"))
    assert not _one([eq(x, y)], [bad], le(x, z)).holds
    w = sp.Symbol("w", real=True)
    ok = combine("s", eq(x * w, y * w), (w, "h0"))
    assert _one([eq(x, y)], [ok], eq(x * w, y * w)).holds
    divided = combine("s", eq(x / w, y / w), (1 / w, "h0"))
    assert not _one([eq(x, y)], [divided], eq(x / w, y / w)).holds
    assert Result("t", "t", (Hypothesis("h0", eq(x, y), "(0)"), Hypothesis("w", lt(0, w), "(0)")),
                  (("goal", eq(x / w, y / w)),), (divided,)).check().holds


def test_apply_needs_every_premise():
    a, b = sp.symbols("a b", real=True)
    f = sp.Function("f")
    mono = Hypothesis("mono", sp.Implies(sp.And(le(0, a), le(a, b)), le(f(a), f(b))), "(0)",
                      bound=(a, b))
    base = (Hypothesis("h0", le(x, y), "(0)"), mono)
    step = apply("s", le(f(x), f(y)), "mono", {a: x, b: y})
    r = Result("t", "t", base, (("goal", le(f(x), f(y))),), (step,))
    assert not r.check().holds                       # 0 <= x is not known
    r = Result("t", "t", base + (Hypothesis("h1", le(0, x), "(0)"),),
               (("goal", le(f(x), f(y))),), (step,))
    assert r.check().holds
    wrong = apply("s", le(f(y), f(x)), "mono", {a: x, b: y})
    assert not Result("t", "t", r.hypotheses, r.conclusions, (wrong,)).check().holds
    partial = apply("s", le(f(x), f(y)), "mono", {a: x})
    assert not Result("t", "t", r.hypotheses, r.conclusions, (partial,)).check().holds


def test_results_have_unique_names_and_labels():
    names = [r.name for r in proofs.RESULTS]
    assert len(names) == len(set(names))
    for r in proofs.RESULTS:
        labels = [h.label for h in r.hypotheses]
        assert len(labels) == len(set(labels)), r.name
        assert all(isinstance(h, derivation.Hypothesis) and h.equation for h in r.hypotheses)


def test_proofs_imports_nothing_from_certify():
    code = "import sys, proofs; print(sorted(m for m in sys.modules if m.split('.')[0] == 'certify'))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True,
                         timeout=300)
    assert out.stdout.strip() == "[]"

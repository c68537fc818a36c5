"""The kernel's quadratic-V prover: exact LDLᵀ, vertex maxima, gains."""

import dataclasses
from fractions import Fraction as F
from itertools import product

import pytest
from hypothesis import example, given, strategies as st

from certify.check import quadratic
from certify.check.errors import SpecError
from certify.check.gains import Coefficients
from certify.check.network import load_network
from certify.check.quadratic import MAX_DIM, prove, psd, root_up, vertex_max

ONE = {g: "r" for g in ("psi_lower", "psi_upper", "kappa", "rho_w", "rho_u", "gamma_hat", "ell")}


def make_class(dynamics, outputs=None, inputs=(), internal=(), lyapunov="inf_norm"):
    """Build a SubsystemClass through the kernel's loader (V = inf_norm there)."""
    states = list(dynamics)
    outputs = outputs or {"y": states[0]}
    raw = {"states": states, "inputs": list(inputs), "internal": list(internal),
           "outputs": list(outputs), "dynamics": dynamics, "output_map": outputs,
           "state_set": {s: [-1, 1] for s in states},
           "input_set": {u: [-1, 1] for u in inputs},
           "safe_set": {s: [-1, 1] for s in states}, "lyapunov": lyapunov, "gains": ONE}
    src = {**raw, "lyapunov": "inf_norm", "states": ["s"], "inputs": [], "internal": [], "outputs": ["y"],
           "dynamics": {"s": "s/2"}, "output_map": {"y": "s"}, "state_set": {"s": [-1, 1]},
           "input_set": {}, "safe_set": {"s": [-1, 1]}}
    nodes = {f"s{k}": {"class": "src", "neighbours": []} for k in range(len(internal))}
    nodes["n"] = {"class": "c", "neighbours": sorted(nodes)}
    return load_network({"classes": {"c": raw, "src": src}, "nodes": nodes}).classes["c"]


def coef(**kw):
    base = dict(psi_lower=F(1), psi_upper=F(1), kappa=F(1, 2), rho_w=F(1), rho_u=F(1),
                gamma_hat=F(1), ell=F(1))
    base.update({k: F(v) for k, v in kw.items()})
    return Coefficients(**base)


def verdicts(obs):
    return {o.id.rsplit(".", 1)[1]: o.holds for o in obs}


def mat(rows):
    return tuple(tuple(F(x) for x in r) for r in rows)


@pytest.mark.parametrize("M, pivot", [
    ([[2, 1], [1, 2]], None),          # positive definite
    ([[1, 2], [2, 1]], 1),             # indefinite: Schur complement -3
    ([[1, 1], [1, 1]], None),          # singular PSD: a zero pivot, zero row
    ([[0, 1], [1, 0]], 0),             # zero pivot with a nonzero row: indefinite
    ([[0, 0], [0, 1]], None),
    ([[0, 0], [0, -1]], 1),
    ([[4, 2, 2], [2, 1, 1], [2, 1, 1]], None),   # rank one
    ([[4, 2, 2], [2, 1, 1], [2, 1, F(99, 100)]], 2),
    ([[-1]], 0),
    ([], None),
])
def test_psd_known_matrices(M, pivot):
    assert psd(mat(M)) == pivot


def lower(n, entries):
    return [[F(1) if i == j else entries[i * n + j] if j < i else F(0) for j in range(n)]
            for i in range(n)]


def ldlt(L, D):
    n = len(D)
    return [[sum(L[i][k] * D[k] * L[j][k] for k in range(n)) for j in range(n)] for i in range(n)]


rationals = st.fractions(min_value=-3, max_value=3, max_denominator=7)


@given(st.integers(1, 5).flatmap(lambda n: st.tuples(
    st.lists(rationals, min_size=n * n, max_size=n * n),
    st.lists(st.fractions(min_value=0, max_value=3, max_denominator=7), min_size=n, max_size=n),
    st.integers(0, n - 1), st.fractions(min_value=F(1, 9), max_value=2, max_denominator=9))))
@example(([F(0)] * 4, [F(0), F(1)], 1, F(1, 9)))   # a zero pivot before a negative one
def test_psd_accepts_ldlt_and_refuses_one_negative_pivot(case):
    entries, D, k, minus = case
    D, n = list(D), len(D)   # a copy: the @example's list must survive a second run
    L = lower(n, entries)
    assert psd(ldlt(L, D)) is None
    D[k] = -minus   # congruence keeps the inertia: one negative eigenvalue
    assert psd(ldlt(L, D)) is not None


@given(st.integers(1, 6).flatmap(lambda n: st.lists(rationals, min_size=n * n, max_size=n * n)))
def test_vertex_max_is_the_brute_force_maximum(entries):
    n = int(len(entries) ** 0.5)
    M = [[entries[i * n + j] + entries[j * n + i] for j in range(n)] for i in range(n)]
    brute = max(sum(M[i][j] * v[i] * v[j] for i in range(n) for j in range(n))
                for v in product((1, -1), repeat=n))
    assert vertex_max(M) == brute


def test_vertex_max_known():
    assert vertex_max(mat([[2, F(1, 2)], [F(1, 2), 1]])) == 4
    assert vertex_max(mat([[1, -1], [-1, 1]])) == 4
    assert vertex_max([]) == 0


@given(st.fractions(min_value=0, max_value=10 ** 6, max_denominator=10 ** 4))
@example(F(2))
@example(F(0))
def test_root_up_is_an_upper_bound_within_its_resolution(x):
    r = root_up(x)
    assert r >= 0 and r * r >= x
    assert r - F(1, 10 ** 6 * x.denominator) < 0 or (r - F(1, 10 ** 6 * x.denominator)) ** 2 < x
    if x == 4:
        assert r == 2


def test_road_traffic_class_with_P_one_proves_the_case_study_gains():
    cls = make_class({"x": "17/30*x + 3/20*w1 + 3/20*w2 + 5*u"}, inputs=["u"],
                     internal=["w1", "w2"])
    good = coef(kappa=F(17, 30), rho_w=F(3, 10), rho_u=5)
    obs = prove(cls, mat([[1]]), good)
    assert all(o.holds for o in obs), obs
    assert [o.equation for o in obs] == ["(16)–(18)"] * 7
    assert [o.id.rsplit(".", 1)[1] for o in obs] == ["psi_lower", "psi_upper", "kappa", "rho_w",
                                                      "rho_u", "gamma_hat", "ell"]
    assert obs[0].id == "gains_dominate_dynamics:c.psi_lower" and obs[0].kind == "gains_dominate_dynamics"
    for lie, gain in ((dict(kappa=F(16, 30)), "kappa"), (dict(rho_w=F(29, 100)), "rho_w"),
                      (dict(rho_u=F(49, 10)), "rho_u"), (dict(psi_upper=F(99, 100)), "psi_upper"),
                      (dict(gamma_hat=F(99, 100)), "gamma_hat"), (dict(ell=F(99, 100)), "ell"),
                      (dict(psi_lower=F(101, 100)), "psi_lower"), (dict(kappa=F(-17, 30)), "kappa"),
                      (dict(psi_lower=0), "psi_lower")):
        got = verdicts(prove(cls, mat([[1]]), coef(**{**dataclasses.asdict(good), **lie})))
        assert [g for g, h in got.items() if not h] == [gain], lie
    rho_w = [o for o in prove(cls, mat([[1]]), good) if o.id.endswith("rho_w")][0]
    assert rho_w.values["rho_w needs"] == F(3, 10)


NILPOTENT = {"x1": "x2", "x2": "0*x1"}   # |A|_inf = 1, but A^2 = 0


def test_quadratic_V_proves_kappa_one_half_where_inf_norm_needs_one():
    cls = make_class(NILPOTENT)
    P = mat([[1, 0], [0, 4]])   # k^2 P - A^T P A = diag(k^2, 4k^2 - 1)
    good = coef(kappa=F(1, 2), psi_upper=F(9, 4), gamma_hat=F(9, 4), rho_w=0, rho_u=0)
    assert all(verdicts(prove(cls, P, good)).values())
    assert verdicts(prove(cls, P, coef(**{**dataclasses.asdict(good), "kappa": F(49, 100)})))["kappa"] is False
    # psi_upper^2 >= max v^T P v = 5
    assert verdicts(prove(cls, P, coef(**{**dataclasses.asdict(good), "psi_upper": F(2)})))["psi_upper"] is False
    ob = [o for o in prove(cls, P, good) if o.id.endswith("psi_upper")][0]
    assert ob.values["psi_upper needs"] ** 2 >= 5 > (ob.values["psi_upper needs"] - F(1, 10 ** 6)) ** 2


def test_a_changed_entry_of_P_is_refused():
    cls = make_class(NILPOTENT)
    good = coef(kappa=F(1, 2), psi_upper=F(9, 4), gamma_hat=F(9, 4), rho_w=0, rho_u=0)
    got = verdicts(prove(cls, mat([[1, 0], [0, 3]]), good))   # 3k^2 - 1 < 0 at k = 1/2
    assert got["kappa"] is False and got["psi_lower"] is True
    got = verdicts(prove(cls, mat([[F(99, 100), 0], [0, 4]]), good))   # P - I not PSD
    assert got["psi_lower"] is False


@pytest.mark.parametrize("P", [[["1", "1/10"], ["0", "4"]], [["1"]], [["1", "0"]],
                               [["1", "0"], ["0", "4"], ["0", "0"]], [["1"], ["4"]], "1",
                               [[1.0, 0.0], [0.0, 4.0]], [["1", "0"], ["0", "x"]]])
def test_a_P_not_symmetric_of_rationals_one_row_and_column_per_state_is_refused_on_reading(P):
    # quadratic.prove gets its P from lyapunov.read_lyapunov, which refuses these.
    with pytest.raises(SpecError) as err:
        make_class(NILPOTENT, lyapunov={"kind": "quadratic", "P": P})
    assert err.value.key == "classes.c.lyapunov.P"
    cls = make_class(NILPOTENT, lyapunov={"kind": "quadratic", "P": [["1", "0"], ["0", "4"]]})
    assert cls.lyapunov["P"] == mat([[1, 0], [0, 4]])


def test_nonaffine_dynamics_refuse_kappa_and_rho_but_prove_psi():
    cls = make_class({"x": "x*x/2 + w"}, internal=["w"])
    got = prove(cls, mat([[1]]), coef())
    v = verdicts(got)
    assert v["kappa"] is v["rho_w"] is v["rho_u"] is False
    assert v["psi_lower"] and v["psi_upper"] and v["gamma_hat"] and v["ell"]
    assert "not affine" in [o for o in got if o.id.endswith("kappa")][0].reason
    assert verdicts(prove(make_class({"x": "x/2"}, outputs={"y": "abs(x)"}), mat([[1]]),
                          coef()))["ell"] is False


def test_too_many_states_are_refused_before_work():
    n = MAX_DIM + 1
    cls = make_class({f"x{k}": f"x{k}/2" for k in range(n)})
    P = tuple(tuple(F(int(i == j)) for j in range(n)) for i in range(n))
    obs = prove(cls, P, coef())
    assert len(obs) == 7 and all(o.holds is False and "more than" in o.reason for o in obs)


def test_hostile_denominators_are_refused_by_the_cost_guard():
    from certify.check.quadratic import MAX_BITS
    cls = make_class({"x1": "x1/2", "x2": "x2/2"})
    primes = [2 ** 127 - 1, 2 ** 521 - 1]   # coprime denominators: their lcm is their product
    assert vertex_max([[F(1, primes[0]), 0], [0, F(1, primes[1])]]) is not None
    big = F(1, 3 ** MAX_BITS)   # about 1.58 MAX_BITS bits
    assert vertex_max([[big]]) is None
    obs = verdicts(prove(cls, mat([[1 + big, 0], [0, 1]]), coef(psi_upper=2, gamma_hat=2)))
    assert obs["psi_upper"] is False and obs["gamma_hat"] is False


def test_sixteen_dimensions_are_within_reach():
    n = MAX_DIM
    dyn = {f"x{k}": f"x{k}/2 + u{k}" for k in range(n)}
    cls = make_class(dyn, inputs=[f"u{k}" for k in range(n)])
    P = tuple(tuple(F(2 if i == j else 1 if abs(i - j) == 1 else 0, 4) for j in range(n))
              for i in range(n))
    # max v^T P v over the cube: v = 1, sum of all entries = (2n + 2(n - 1))/4
    top = F(2 * n + 2 * (n - 1), 4)
    assert vertex_max(P) == top
    got = verdicts(prove(cls, P, coef(psi_lower=F(0), psi_upper=root_up(top),
                                       gamma_hat=root_up(top), rho_u=root_up(top))))
    assert got["psi_upper"] and got["gamma_hat"] and got["rho_u"] and got["kappa"]


def test_each_gain_records_exactly_the_numbers_its_verdict_rests_on():
    cls = make_class({"x": "17/30*x + 3/20*w1 + 3/20*w2 + 5*u"}, inputs=["u"],
                     internal=["w1", "w2"], outputs={"y": "2*x"})
    obs = {o.id.rsplit(".", 1)[1]: o for o in prove(cls, mat([[1]]), coef(kappa=F(17, 30),
                                                                         ell=F(2)))}
    # A pivot is recorded only when the LDL^T test fails; ell names what it needs.
    assert obs["psi_lower"].values == {"psi_lower": 1} and obs["psi_lower"].holds
    assert obs["kappa"].values == {"kappa": F(17, 30)} and obs["kappa"].holds
    assert obs["ell"].values == {"ell": 2, "ell needs": 2} and obs["ell"].holds
    low = {o.id.rsplit(".", 1)[1]: o for o in prove(cls, mat([[1]]), coef(psi_lower=2,
                                                                        kappa=F(1, 2)))}
    assert set(low["psi_lower"].values) == {"psi_lower", "failed pivot"}
    assert set(low["kappa"].values) == {"kappa", "failed pivot"}
    assert not low["psi_lower"].holds and not low["kappa"].holds


# The obligations come in quadratic._GAINS's order, and a P that is not
# positive definite is refused, not a traceback.

_frac = st.fractions(min_value=-3, max_value=3, max_denominator=8)


@given(a=_frac, b=_frac, p=_frac, q=_frac, g=_frac, k=_frac)
@example(a=F(1, 2), b=F(1), p=F(0), q=F(2), g=F(1), k=F(1, 2))
def test_quadratic_gains_come_in_their_fixed_order(a, b, p, q, g, k):
    cls = make_class({"x": f"{a}*x + {b}*z", "z": "z/2 + u"}, inputs=("u",))
    P = ((q, p), (p, q))
    obs = quadratic.prove(cls, P, coef(psi_lower=g, psi_upper=g, gamma_hat=g, kappa=k))
    # the reference: the order the old code sorted the obligations into
    assert [o.id.rsplit(".", 1)[1] for o in obs] == list(quadratic._GAINS)
    assert obs == sorted(obs, key=lambda o: quadratic._GAINS.index(o.id.rsplit(".", 1)[1]))


def test_a_negative_definite_p_is_refused_not_a_traceback():
    # root_up(m) of a negative vertex maximum raised ValueError out of the kernel.
    cls = make_class({"x": "x/2 + z", "z": "z/2"})
    obs = {o.id.rsplit(".", 1)[1]: o for o in quadratic.prove(cls, ((F(-1), F(0)), (F(0), F(-2))),
                                                             coef())}
    assert obs["psi_lower"].holds is False
    assert obs["psi_upper"].values["psi_upper needs"] == 0 and obs["psi_upper"].holds is True

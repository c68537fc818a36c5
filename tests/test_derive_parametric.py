"""A parametric (table) class may omit its gains: formulas in its parameters (issues 12, 14)."""

import subprocess
import sys
from fractions import Fraction as F
from pathlib import Path

import pytest
from hypothesis import example, given
from hypothesis import strategies as st

from certify import api
from certify.check.errors import SpecError
from certify.check.expr import parse
from certify.check.network import INF_NORM, SubsystemClass
from certify.check.obligations import _forms   # the per-class path for table rows
from certify.check.verify import check_payload
from certify.cli import main
from certify.parameters.parametric import derive_class, rows_of, signs
from certify.spec import derivation, evaluate, load_spec, normalize
from tests.helpers import fields

ROOT = Path(__file__).resolve().parents[1]
GENERATE = ROOT / "examples/building/generate.py"


def _generate(out, rooms, *extra):
    subprocess.run([sys.executable, GENERATE, "--rooms", str(rooms), "--seed", "3", "--out", out,
                    *extra], check=True, capture_output=True)
    return out / "building.toml"


def _design(spec, *args):
    return {k: v for k, v in api.design(load_spec(spec), *args).payload().items()
            if k != "created"}


@pytest.mark.parametrize("rooms", [30, 300])
def test_the_building_without_gains_gets_the_hand_written_design(tmp_path, rooms):
    hand = _design(_generate(tmp_path / "hand", rooms), 1)
    bare = _generate(tmp_path / "bare", rooms, "--derive-gains")
    assert "gains =" not in bare.read_text()
    derived = _design(bare, 1)
    # the formulas written are the hand-written ones, so the network (and its hash) agree
    assert derived["network"] == hand["network"]
    assert derived["network_sha256"] == hand["network_sha256"]
    for key in ("parameters", "small_gain", "epsilon", "precision", "design"):
        assert derived[key] == hand[key], key   # sigma, lambda, epsilon, eta per node
    obs, problems = check_payload(derived, data=tmp_path / "bare")
    assert not problems and len(obs) > rooms and all(o.holds for o in obs)
    # the kernel proves them per row from its per-class affine forms, binding no tree
    assert all(_forms(c, {}) for c in load_spec(bare).classes.values())


def test_certify_check_accepts_the_derived_building(tmp_path, capsys):
    bare = _generate(tmp_path / "b", 40, "--derive-gains")
    assert main(["keygen", str(tmp_path / "k")]) == 0
    cert = tmp_path / "b" / "b.cert"
    assert main(["design", str(bare), "--precision", "1", "--key",
                 str(tmp_path / "k" / "certify.key"), "-o", str(cert)]) == 0
    capsys.readouterr()
    assert main(["check", str(cert), "--pub", str(tmp_path / "k" / "certify.pub")]) == 0
    assert "VALID" in capsys.readouterr().out.upper()


def test_auto_picks_inf_norm_and_says_why(tmp_path):
    bare = _generate(tmp_path / "b", 30, "--derive-gains")
    text = bare.read_text().replace('lyapunov = "inf_norm"\n', "")
    (tmp_path / "b" / "auto.toml").write_text(text)
    hand = load_spec(_generate(tmp_path / "h", 30))
    auto = load_spec(tmp_path / "b" / "auto.toml")
    assert normalize(auto) == normalize(hand)
    why = derivation(auto)
    assert set(why) == set(auto.classes) and {w["kind"] for w in why.values()} == {INF_NORM}
    assert all("per row" in w["reason"] for w in why.values())


def test_the_inline_building_without_gains_gets_the_same_design(tmp_path):
    hand = _design(_generate(tmp_path / "hand", 30, "--inline"), 1)
    derived = _design(_generate(tmp_path / "bare", 30, "--inline", "--derive-gains"), 1)
    assert derived["network"] == hand["network"] and derived == hand


# A small table network of our own: a ring of cells x+ = (a - 1/2) x + b w + u.

RING = """[classes.cell]
parameters = ["a", "b"]
states = ["x"]
inputs = ["u"]
internal = ["w"]
outputs = ["y"]
dynamics = {{ x = "{f}" }}
output_map = {{ y = "x" }}
state_set = {{ x = [-10, 10] }}
input_set = {{ u = {{ set = [0, 1] }} }}
safe_set = {{ x = [-5, 5] }}
{gains}
[tables]
nodes = "nodes.csv"
edges = "edges.csv"
"""


def _ring(tmp, a_values, f="(a - 1/2)*x + b*w + u", gains=""):
    tmp.mkdir(exist_ok=True)
    n = len(a_values)
    (tmp / "nodes.csv").write_text("name,class,a,b\n" + "".join(
        f"n{k},cell,{a},1/10\n" for k, a in enumerate(a_values)))
    (tmp / "edges.csv").write_text("target,slot,source\n" + "".join(
        f"n{k},1,n{(k - 1) % n}\n" for k in range(n)))
    (tmp / "ring.toml").write_text(RING.format(f=f, gains=gains))
    return tmp / "ring.toml"


def test_a_coefficient_negative_on_every_row_gets_its_negation(tmp_path):
    spec = _ring(tmp_path / "d", ["1/10", "1/5", "3/10", "1/4"])
    cls = load_spec(spec).classes["cell"]
    assert {g: t for g, t in normalize(load_spec(spec))["classes"]["cell"]["gains"].items()
            if g in ("kappa", "rho_w", "rho_u")} == \
        {"kappa": "-(a - (1/2))*r", "rho_w": "b*r", "rho_u": "r"}
    assert cls.lyapunov == INF_NORM and _forms(cls, {})   # the kernel's per-class fast path
    hand = _ring(tmp_path / "h", ["1/10", "1/5", "3/10", "1/4"], gains=(
        'gains = { psi_lower = "r", psi_upper = "r", kappa = "(1/2 - a)*r", rho_w = "b*r", '
        'rho_u = "r", gamma_hat = "r", ell = "r" }'))
    derived, written = _design(spec, 1), _design(hand, 1)
    assert derived["parameters"] == written["parameters"]
    assert derived["small_gain"] == written["small_gain"]
    obs, problems = check_payload(derived, data=tmp_path / "d")
    assert not problems and all(o.holds for o in obs)
    assert any(o.kind == "gains_dominate_dynamics" for o in obs)


def test_a_coefficient_of_both_signs_is_refused_naming_two_rows(tmp_path):
    spec = _ring(tmp_path, ["1/10", "3/5", "1/5"])
    with pytest.raises(SpecError) as info:
        load_spec(spec)
    err = info.value
    assert fields(err, "key", "cls", "equation") == {
        "kind": "SpecError", "key": "classes.cell.dynamics.x", "cls": "cell",
        "equation": "(16)–(18)"}
    # the two rows are named only in the message: node, row number and parameter value
    assert "n1 (row 2: a = 3/5" in err.message and "n0 (row 1: a = 1/10" in err.message
    assert "abs(...)" in err.message and err.fix


def test_a_bilinear_room_is_refused_naming_class_key_equation_and_fix(tmp_path):
    spec = _ring(tmp_path, ["1/10", "1/5"], f="(1 - a - b*u)*x + b*w + b*u*(5 - x)")
    with pytest.raises(SpecError) as info:
        load_spec(spec)
    err = info.value
    assert fields(err, "key", "cls", "equation") == {
        "kind": "SpecError", "key": "classes.cell.dynamics.x", "cls": "cell", "equation": "(17)"}
    assert "(1 - a - b*u)*x + b*w + b*u*(5 - x)" in err.message and err.fix   # the formula
    assert str(spec) == err.file


def test_a_weighted_v_for_a_parametric_class_is_refused(tmp_path):
    spec = _ring(tmp_path, ["1/10", "1/5"],
                 gains='lyapunov = { kind = "weighted_inf_norm", weights = { x = "2" } }')
    with pytest.raises(SpecError) as info:
        load_spec(spec)
    assert fields(info.value, "key", "cls") == {"kind": "SpecError",
                                                "key": "classes.cell.lyapunov", "cls": "cell"}
    assert "inf_norm" in info.value.fix


# Random affine parametric classes: the formulas per row are the exact matrix norms.

PARAMS = ("p", "q")
coefficient = st.tuples(*[st.fractions(-2, 2, max_denominator=6)] * 3)   # c0 + c1 p + c2 q
values = st.tuples(*[st.fractions(-3, 3, max_denominator=5)] * 2)


def _text(c):
    return f"(({c[0]}) + ({c[1]})*p + ({c[2]})*q)"


def _at(c, row):
    return c[0] + c[1] * row[0] + c[2] * row[1]


def _class(n, A, B, E, C):
    xs, us, ws = [f"x{k}" for k in range(n)], ["u0"], ["w0", "w1"]

    def tree(row, names):
        return parse(" + ".join(f"{_text(c)}*{v}" for c, v in zip(row, names)) + " + p")
    box = tuple((F(-1), F(1)) for _ in xs)
    return SubsystemClass("c", tuple(xs), tuple(us), tuple(ws), ("y",),
                          tuple(tree(A[k] + B[k] + E[k], xs + us + ws) for k in range(n)),
                          (tree(C, xs),), box, (("box", F(0), F(1)),), box, INF_NORM, None,
                          {"kind": "auto"}, None, PARAMS)


def _norm(rows, row):
    return max((sum(abs(_at(c, row)) for c in r) for r in rows), default=F(0))


classes = st.integers(1, 2).flatmap(lambda n: st.tuples(
    st.just(n), *[st.lists(st.lists(coefficient, min_size=k, max_size=k), min_size=m,
                           max_size=m) for k, m in ((n, n), (1, n), (2, n))],
    st.lists(coefficient, min_size=n, max_size=n), st.lists(values, min_size=1, max_size=6)))


@given(classes)
@example((1, [[(F(1, 2), F(-1), F(0))]], [[(F(0), F(0), F(1))]],
          [[(F(1, 4), F(0), F(0)), (F(-1, 4), F(0), F(0))]], [(F(1), F(0), F(0))],
          [(F(1), F(0)), (F(2), F(1))]))    # kappa 1/2 - p < 0 on both rows: its negation
@example((1, [[(F(0), F(1), F(0))]], [[(F(1), F(0), F(0))]],
          [[(F(0), F(0), F(0)), (F(0), F(0), F(0))]], [(F(1), F(0), F(0))],
          [(F(1), F(0)), (F(-1), F(0))]))   # p on rows p = 1 and p = -1: refused
@example((2, [[(F(0), F(1), F(0)), (F(0), F(0), F(0))], [(F(0), F(0), F(1)), (F(0), F(0), F(0))]],
          [[(F(0), F(0), F(0))]] * 2, [[(F(0), F(0), F(0))] * 2] * 2,
          [(F(1), F(0), F(0)), (F(0), F(0), F(0))],
          [(F(1), F(2)), (F(2), F(1))]))    # kappa: p on one row, q on the other: refused
def test_derived_formulas_per_row_are_the_exact_matrix_norms(case):
    n, A, B, E, C, rows = case
    cls = _class(n, A, B, E, C)
    try:
        got = derive_class(cls, rows_of(PARAMS, rows)).gains
    except SpecError as err:   # refused: some coefficient has both signs, or no row dominates
        seen = [{(_at(c, row) > 0) - (_at(c, row) < 0) for row in rows}
                for r in A + B + E + [C] for c in r]
        mixed = any({1, -1} <= s for s in seen)
        where = ("classes.c.dynamics.", "classes.c.output_map.")
        assert mixed and err.key.startswith(where) or \
            (err.key, err.equation) == ("classes.c.gains", "(16)–(18)")
        return
    for row in rows:
        env = {"r": F(1), **dict(zip(PARAMS, row))}
        at = {g: evaluate(t, env) for g, t in got.items()}
        assert at["kappa"] == _norm(A, row)
        assert at["rho_u"] == _norm(B, row) and at["rho_w"] == _norm(E, row)
        assert at["ell"] == _norm([C], row)
        assert at["psi_lower"] == at["psi_upper"] == at["gamma_hat"] == 1
    assert all("abs" not in str(t) and "max" not in str(t) for t in got.values())


tiny = st.builds(lambda k, e: F(k, 10 ** e), st.integers(-3, 3), st.integers(20, 40))


@given(st.lists(st.tuples(st.fractions(-5, 5, max_denominator=1000), tiny, tiny), min_size=1,
                max_size=8))
@example([(F(1, 10), F(1, 10 ** 30), F(1, 10 ** 30)),    # exactly 0; floats say -1e-30
          (F(1, 10), F(2, 10 ** 30), F(1, 10 ** 30))])   # exactly 1e-30; floats say -1e-30
def test_signs_are_exact_where_floats_cannot_tell(rows):
    # (p + s) - p - t is s - t exactly; in floats p + s rounds to p, so it is -t
    tree = parse("(p + s) - p - t")
    got = signs(tree, rows_of(("p", "s", "t"), rows))
    want = [(v > 0) - (v < 0) for v in (evaluate(tree, dict(zip("pst", r))) for r in rows)]
    assert list(got) == want

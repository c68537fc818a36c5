"""`lyapunov = auto` keeps the kind whose network design is best (issue 12)."""

import json
import math
import re
import subprocess
import sys
from fractions import Fraction as F
from pathlib import Path

import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from certify import api
from certify.check.network import Edge
from certify.parameters import derive
from certify.parameters.smallgain import max_cycle_mean_exact
from certify.spec import derivation, load_spec

ROOT = Path(__file__).resolve().parents[1]
ROOMS = ROOT / "examples/rooms/network.toml"
PLATOON = ROOT / "examples/platoon/network.toml"


def _without_lines(src, dst, starts, add=""):
    text = "\n".join(line for line in src.read_text().splitlines()
                     if not line.startswith(starts))
    dst.write_text(text.replace("[classes.", add + "[classes.") if add else text)
    return dst


def _payload(spec, *args):
    p = api.design(load_spec(spec), *args).payload()
    return {k: v for k, v in p.items() if k != "created"}


def test_rooms_auto_reproduces_the_hand_derived_design(tmp_path):
    # README's table, written by hand: the design must be the same numbers
    hand = ROOMS.read_text().replace(
        'safe_set = { T = [19, 21] }\n\n[classes.first]',
        'safe_set = { T = [19, 21] }\nlyapunov = "inf_norm"\ngains = { psi_lower = "r", '
        'psi_upper = "r", kappa = "289/500*r", rho_w = "2/5*r", rho_u = "51/20*r", '
        'gamma_hat = "r", ell = "r" }\n\n[classes.first]', 1)
    (tmp_path / "hand.toml").write_text(hand)
    hand = _payload(tmp_path / "hand.toml", 1, "1/200", "1/200")
    auto = _payload(ROOMS, 1, "1/200", "1/200")
    assert auto["network"]["classes"]["room"] == hand["network"]["classes"]["room"]
    chosen = auto["design"].pop("lyapunov")
    assert "lyapunov" not in hand["design"] or set(hand["design"]["lyapunov"]) == {"first"}
    hand["design"].pop("lyapunov", None)
    assert auto["parameters"] == hand["parameters"] and auto["small_gain"] == hand["small_gain"]
    assert chosen["room"]["kind"] == "inf_norm"
    assert chosen["room"]["reason"].startswith("chose inf_norm: the network's r(Γ) is 0.947867")
    assert "quadratic: dynamics not affine" in chosen["room"]["reason"]


def test_platoon_auto_chooses_the_quadratic_v_written_by_hand(tmp_path):
    bare = _without_lines(PLATOON, tmp_path / "bare.toml", ("lyapunov =", "gains ="))
    hand, auto = load_spec(PLATOON), load_spec(bare)
    for name in ("follower", "leader"):
        assert auto.classes[name].lyapunov_given == hand.classes[name].lyapunov_given
        assert auto.classes[name].gains == hand.classes[name].gains
    why = derivation(auto)["follower"]
    assert why["kind"] == "quadratic"
    # the reason names the other kinds and why they lost
    assert re.search(r"inf_norm: kappa 1\.12\d* >= 1", why["reason"])
    assert "weighted_inf_norm: kappa 1.10" in why["reason"]
    assert derivation(hand) == {}


def _cls(name, kappa, rho_w, internal=1):
    return name, {"psi_lower": F(1), "psi_upper": F(1), "kappa": F(kappa), "rho_w": F(rho_w),
                  "rho_u": F(1), "gamma_hat": F(1), "ell": F(1)}


def test_a_class_off_every_cycle_is_chosen_by_the_slack_not_its_own_edge_gain(tmp_path):
    # n2 and n3 (class d) feed each other, n2 feeds n1 (class c); c is on no cycle, so r(Γ) is
    # d's whatever V c takes. Kind A has the smaller own edge gain (0.2 < 0.375),
    # kind B the larger slack of (19) (1 - 1/5 - 3/10 = 1/2 > 2/5): B is best.
    spec = tmp_path / "two.toml"
    cls = ('[classes.{0}]\nstates = ["x"]\ninputs = ["u"]\ninternal = ["w"]\noutputs = ["y"]\n'
           'dynamics = {{ x = "{1}*x + {2}*w + u" }}\noutput_map = {{ y = "x" }}\n'
           'state_set = {{ x = [-1, 1] }}\ninput_set = {{ u = [0, 1] }}\n'
           'safe_set = {{ x = [-1, 1] }}\n')
    spec.write_text(cls.format("c", "1/2", "1/10") + cls.format("d", "1/10", "1/10") +
                    '[nodes.n1]\nclass = "c"\nneighbours = ["n2"]\n'
                    '[nodes.n2]\nclass = "d"\nneighbours = ["n3"]\n'
                    '[nodes.n3]\nclass = "d"\nneighbours = ["n2"]\n')
    net = load_spec(spec)
    a = derive.Derived({"kind": "inf_norm"}, dict([_cls("c", "1/2", "1/10")])["c"], None)
    b = derive.Derived({"kind": "weighted_inf_norm", "weights": {"x": F(1)}},
                       dict([_cls("c", "1/5", "3/10")])["c"], None)
    own = derive.Derived(a.lyapunov, a.gains, None, "own", {}, {"inf_norm": a,
                                                                 "weighted_inf_norm": b})
    d = derive.Derived({"kind": "inf_norm"}, dict([_cls("d", "1/10", "1/10")])["d"], None)
    assert derive._score(None, a.gains) < derive._score(None, b.gains)   # own ranking: A
    got = derive.choose_kinds(net, {"c": own, "d": d})
    assert got["c"][0] == "weighted_inf_norm"
    assert "r(Γ) is 0.111111 and the slack of (19) 0.5" in got["c"][1]
    assert "inf_norm: r(Γ) 0.111111, slack 0.4" in got["c"][1]
    # equal in everything: ties go to inf_norm
    same = derive.Derived(a.lyapunov, a.gains, None, "own", {},
                          {"inf_norm": a, "weighted_inf_norm": derive.Derived(
                              b.lyapunov, a.gains, None)})
    assert derive.choose_kinds(net, {"c": same, "d": d})["c"][0] == "inf_norm"


graphs = st.integers(1, 5).flatmap(lambda n: st.tuples(
    st.just(n),
    st.lists(st.tuples(st.integers(0, n - 1), st.integers(0, n - 1)), max_size=10, unique=True),
    st.lists(st.tuples(st.fractions(F(1, 20), F(19, 20), max_denominator=20),
                       st.fractions(0, F(3, 2), max_denominator=10)), min_size=n, max_size=n)))


class _C:
    def __init__(self, name):
        self.name = name


class _N:
    def __init__(self, name):
        self.cls = _C(name)


@settings(max_examples=60, deadline=None)
@given(graphs)
@example((2, [(0, 1), (1, 0)], [(F(1, 2), F(1, 4)), (F(1, 5), F(1))]))
@example((1, [], [(F(1, 2), F(1))]))
def test_network_radius_is_the_exact_max_cycle_mean(g):
    n, edges, gains = g
    slopes = {f"k{k}": {"psi_lower": F(1), "kappa": kappa, "rho_w": rho, "gamma_hat": F(1),
                        "ell": F(1)} for k, (kappa, rho) in enumerate(gains)}
    nodes = {f"k{k}": _N(f"k{k}") for k in range(n)}
    q = type("Q", (), {"nodes": nodes,
                       "edges": tuple(Edge(f"k{t}", f"k{s}", 0) for t, s in edges)})()
    r, _ = derive.network_radius(q, slopes)
    weight = {(f"k{t}", f"k{s}"): slopes[f"k{t}"]["rho_w"] / (1 - slopes[f"k{t}"]["kappa"])
              for t, s in edges}
    weight = {k: v for k, v in weight.items() if v > 0}
    exact = max_cycle_mean_exact(list(nodes), weight) if weight else None
    want = 0.0 if exact is None else float(exact[0]) ** (1 / exact[1])
    assert math.isclose(r, want, rel_tol=1e-9, abs_tol=1e-12)


def test_design_prints_the_choice_and_json_carries_it():
    cmd = [sys.executable, "-m", "certify", "design", str(ROOMS), "--precision", "1",
           "--eta-u", "1/200"]
    text = subprocess.run(cmd, capture_output=True, text=True, check=True).stdout
    assert "class room: V = inf_norm (lyapunov auto) -- chose inf_norm: the network's r(Γ)" in text
    out = subprocess.run(cmd + ["--json"], capture_output=True, text=True, check=True).stdout
    assert json.loads(out)["design"]["lyapunov"]["first"]["kind"] == "inf_norm"

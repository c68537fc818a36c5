"""``[nodes.X] parameters = {...}`` binds a parametric class (issue 14)."""

from fractions import Fraction as F
from pathlib import Path

import pytest

from certify import api
from certify.check import expr
from certify.check.errors import SpecError
from certify.check.gains import coefficients
from certify.check.tables import bind
from certify.spec import load_spec, normalize
from tests.helpers import build

ROOT = Path(__file__).resolve().parents[1]

ROOM = '''[classes.room]
parameters = ["a", "b"]
states = ["T"]
inputs = ["u"]
internal = ["w1", "w2"]
outputs = ["y"]
dynamics = { T = "(1 - 2*a - b)*T + a*(w1 + w2) + b*10 + 1/2*u" }
output_map = { y = "T" }
state_set = { T = [0, 40] }
input_set = { u = { set = ["0", "1/2", "1"] } }
safe_set = { T = [17, 23] }
'''
GAINS = ('lyapunov = "inf_norm"\ngains = { psi_lower = "r", psi_upper = "r", '
         'kappa = "(1 - 2*a - b)*r", rho_w = "2*a*r", rho_u = "1/2*r", gamma_hat = "r", '
         'ell = "r" }\n')


def _node(name, a, b, neighbours, extra=""):
    return (f'\n[nodes.{name}]\nclass = "room"\nparameters = {{ a = {a}, b = {b} }}\n'
            f'neighbours = {neighbours}\n{extra}')


def _ring(tmp_path, gains=GAINS, r3=("0.1", "0.05")):
    text = ROOM + gains + _node("r1", '"0.1"', '"1/20"', '["r2", "r3"]') + \
        _node("r2", '"3/20"', '"1/20"', '["r3", "r1"]') + _node("r3", *r3, '["r1", "r2"]')
    (tmp_path / "ring.toml").write_text(text)
    return tmp_path / "ring.toml"


def test_nodes_that_bind_the_same_values_share_one_exact_class(tmp_path):
    net = load_spec(_ring(tmp_path))
    assert {n: e["class"] for n, e in net.nodes.items()} == {
        "r1": "room__r1", "r2": "room__r2", "r3": "room__r1"}   # 0.1 = "1/10" exactly
    assert "room" not in net.classes and not net.classes["room__r2"].parameters
    c = coefficients(net.classes["room__r2"])[0]
    assert (c.kappa, c.rho_w) == (F(13, 20), F(3, 10))


def test_the_binding_is_the_node_tables_binding(tmp_path):
    import tomllib

    from certify.check.network import _load_class
    proto = _load_class("room", tomllib.loads(ROOM + GAINS, parse_float=str)["classes"]["room"])
    table = bind(proto, (F(3, 20), F(1, 20)), "room[r2]")   # the node table's binding
    ours = load_spec(_ring(tmp_path)).classes["room__r2"]
    names = ours.states + ours.inputs + ours.internal
    assert [expr.affine(t, names) for t in ours.dynamics] == \
        [expr.affine(t, names) for t in table.dynamics]
    assert coefficients(ours) == coefficients(table)


def test_a_ring_of_bound_nodes_designs_and_checks_valid(tmp_path):
    net = load_spec(_ring(tmp_path))
    payload = api.design(net, 1).payload()
    verdict = api.check_certificate(build.sign(payload), build.public_pem("signer"))
    assert verdict.valid
    assert set(payload["network"]["classes"]) == {"room__r1", "room__r2"}


def test_omitted_gains_are_derived_per_bound_class(tmp_path):
    net = load_spec(_ring(tmp_path, gains=""))
    c = coefficients(net.classes["room__r1"])[0]
    assert (c.kappa, c.rho_w, c.rho_u) == (F(3, 4), F(1, 5), F(1, 2))


# r3's binding, the error's key and value, what else the message names (None: no more)
@pytest.mark.parametrize("r3, key, value, named", [
    (('"1/10"', '"x"'), "nodes.r3.parameters.b", "x", None),
    (('"1/10"', '"1/20", c = "1"'), "nodes.r3.parameters", ["a", "b", "c"], "['a', 'b']"),
])
def test_a_bad_binding_names_the_node_and_the_parameter(tmp_path, r3, key, value, named):
    with pytest.raises(SpecError) as err:
        load_spec(_ring(tmp_path, r3=r3))
    assert (err.value.key, err.value.value) == (key, value)
    assert named is None or named in err.value.message     # the parameters it must bind


def test_a_missing_parameter_is_refused(tmp_path):
    text = ROOM + GAINS + \
        '\n[nodes.r1]\nclass = "room"\nparameters = { a = "1/10" }\nneighbours = ["r2", "r2"]\n'
    (tmp_path / "m.toml").write_text(text)
    with pytest.raises(SpecError) as err:
        load_spec(tmp_path / "m.toml")
    assert (err.value.key, err.value.cls, err.value.value) == ("nodes.r1.parameters", "room", ["a"])
    assert "['a']" not in err.value.message   # the parameters it binds: the value, not repeated


def test_parameters_on_a_class_without_any_are_refused(tmp_path):
    text = (ROOT / "examples/road_traffic/network.toml").read_text() + \
        '\n[nodes.n]\nclass = "single"\nparameters = { a = "1" }\nneighbours = ["G1:1"]\n'
    (tmp_path / "p.toml").write_text(text)
    with pytest.raises(SpecError) as err:
        load_spec(tmp_path / "p.toml")
    assert (err.value.key, err.value.cls) == ("nodes.n.parameters", "single")
    assert "single" not in err.value.message   # the class is the cls field

"""Classes given as matrices, in TOML, from Python and from python-control."""

from fractions import Fraction as F
from pathlib import Path

import pytest

from certify.check import expr
from certify.check.errors import SpecError
from certify.check.network import load_network
from certify.matrices import expand, from_matrices, from_statespace
from certify.spec import load_spec

CLASS = '''
[classes.car]
states = ["p", "v"]
inputs = ["u"]
internal = ["w"]
outputs = ["y"]
{body}
state_set = {{ p = [-1, 1], v = [-1, 1] }}
input_set = {{ u = [-1, 1] }}
safe_set = {{ p = [-1, 1], v = [-1, 1] }}
lyapunov = "inf_norm"
gains = {{ psi_lower = "r", psi_upper = "r", kappa = "r", rho_w = "r", rho_u = "r", gamma_hat = "r", ell = "r" }}

[classes.lead]
states = ["p"]
inputs = []
internal = []
outputs = ["y"]
dynamics = {{ p = "p/2" }}
output_map = {{ y = "p" }}
state_set = {{ p = [-1, 1] }}
input_set = {{}}
safe_set = {{ p = [-1, 1] }}
lyapunov = "inf_norm"
gains = {{ psi_lower = "r", psi_upper = "r", kappa = "r/2", rho_w = "r", rho_u = "r", gamma_hat = "r", ell = "r" }}

[nodes.l]
class = "lead"
neighbours = []

[nodes.c]
class = "car"
neighbours = ["l"]
'''

MATRICES = ('matrices = { A = [["1", "1/10"], [-0.425, "7/10"]], B = [[0], ["1/10"]], '
            'E = [["0"], ["1/40"]], e = ["1/3", 0], C = [["1", "-2"]], h0 = ["5"] }')
WRITTEN = ('dynamics = { p = "p + 1/10*v + 1/3", v = "-17/40*p + 7/10*v + 1/10*u + 1/40*w" }\n'
           'output_map = { y = "p - 2*v + 5" }')


def spec(tmp_path, body):
    path = tmp_path / "net.toml"
    path.write_text(CLASS.format(body=body))
    return path


def forms(cls):
    names = cls.states + cls.inputs + cls.internal
    return ([expr.affine(t, names) for t in cls.dynamics],
            [expr.affine(t, cls.states) for t in cls.output_map])


def test_toml_matrices_read_as_the_written_expressions(tmp_path):
    given = load_spec(spec(tmp_path, MATRICES)).classes["car"]
    written = load_spec(spec(tmp_path, WRITTEN)).classes["car"]
    assert forms(given) == forms(written)
    dyn, out = forms(given)
    assert dyn[1][0] == {"p": F(-17, 40), "v": F(7, 10), "u": F(1, 10), "w": F(1, 40)}
    assert dyn[0][1] == F(1, 3) and out[0] == ({"p": 1, "v": -2}, 5)


def test_matrices_without_C_keep_the_written_output_map(tmp_path):
    body = ('matrices = { A = [["1", "1/10"], ["-17/40", "7/10"]], B = [[0], ["1/10"]], '
            'E = [[0], ["1/40"]] }\noutput_map = { y = "p" }')
    cls = load_spec(spec(tmp_path, body)).classes["car"]
    assert forms(cls)[1] == [({"p": 1, "v": 0}, 0)]
    assert forms(cls)[0][0] == ({"p": 1, "v": F(1, 10), "u": 0, "w": 0}, 0)


# body, the error's key and value, the shape the message names (None: no more)
@pytest.mark.parametrize("body, key, value, shape", [
    ('matrices = { A = [["1"]], B = [[0], [1]], E = [[0], [1]], C = [[1, 0]] }',
     "classes.car.matrices.A", "[['1']]", "2 x 2"),
    ('matrices = { A = [[1, 0], [0, 1]], E = [[0], [1]], C = [[1, 0]] }',
     "classes.car.matrices.B", None, "2 x 1"),   # missing: the key names it, no value
    ('matrices = { A = [[1, 0], [0, 1]], B = [[0], [1]], E = [[0], [1]], C = [[1, 0]] }\n'
     'output_map = { y = "p" }', "classes.car.output_map", None, None),
    ('matrices = { A = [[1, 0], [0, 1]], B = [[0], [1]], E = [[0], [1]], F = [[1]] }\n'
     'output_map = { y = "p" }', "classes.car.matrices", "F", None),
    ('matrices = { A = [[1, "x"], [0, 1]], B = [[0], [1]], E = [[0], [1]], C = [[1, 0]] }',
     "classes.car.matrices.A[0][1]", "x", None),
    ('matrices = { A = [[1, 0], [0, 1]], B = [[0], [1]], E = [[0], [1]], h0 = [1] }\n'
     'output_map = { y = "p" }', "classes.car.matrices.h0", None, None),
])
def test_bad_matrices_name_the_file_key_and_class(tmp_path, body, key, value, shape):
    with pytest.raises(SpecError) as err:
        load_spec(spec(tmp_path, body))
    assert (err.value.key, err.value.cls, err.value.value) == (key, "car", value)
    assert err.value.file == str(tmp_path / "net.toml")
    assert shape is None or shape in err.value.message


def test_python_api_builds_a_loadable_class():
    made = from_matrices([[F(1, 2), 0], [1, "0.25"]], [[1], [0]], states=["a", "b"],
                         inputs=["u"], C=[[0, 1]], outputs=["y"])
    assert made == {"dynamics": {"a": "1/2*a + u", "b": "a + 1/4*b"},
                    "output_map": {"y": "b"}}
    with pytest.raises(SpecError) as err:
        from_matrices([[0.5]], states=["a"])
    assert (err.value.key, err.value.value) == ("matrices.A[0][0]", "0.5")   # no class given
    with pytest.raises(SpecError) as err:
        from_matrices([[0.5]], states=["a"], cls="k")
    assert (err.value.key, err.value.cls, err.value.value) == \
        ("classes.k.matrices.A[0][0]", "k", "0.5")   # the spec's key of the class's matrix
    assert from_matrices([[0.5]], states=["a"], binary=True) == {"dynamics": {"a": "1/2*a"}}
    assert from_matrices([[0]], states=["a"], e=["-3"]) == {"dynamics": {"a": "-3"}}
    assert from_matrices([[-1]], states=["a"]) == {"dynamics": {"a": "-a"}}


def test_bad_names_are_blamed_on_the_class_key():
    with pytest.raises(SpecError) as err:
        from_matrices([[1]], C=[[1]], states=["a"], outputs="y", cls="k", key="classes.k.matrices")
    assert err.value.key == "classes.k.outputs" and err.value.cls == "k"


def test_expand_leaves_networks_without_matrices_alone():
    data = {"classes": {"c": {"dynamics": {"x": "x"}}}}
    assert expand(data) is data


@pytest.fixture
def control():
    return pytest.importorskip(
        "control", reason="python-control is an optional extra (pip install .[control])")


def _model(control, dt=0.1, D=0):
    return control.ss([[1, 0.1], [-0.425, 0.7]], [[0, 0], [0.1, 0.025]], [[1, 0]], [[D, 0]],
                      dt, inputs=["u", "w"], states=["p", "v"], outputs=["y"])


def test_statespace_floats_are_taken_at_their_exact_binary_value(control):
    made = from_statespace(_model(control), inputs=["u"], internal=["w"])
    assert made["states"] == ["p", "v"] and made["internal"] == ["w"]
    raw = {**made, "state_set": {"p": [-1, 1], "v": [-1, 1]}, "input_set": {"u": [-1, 1]},
           "safe_set": {"p": [-1, 1], "v": [-1, 1]}, "lyapunov": "inf_norm",
           "gains": {g: "r" for g in ("psi_lower", "psi_upper", "kappa", "rho_w", "rho_u",
                                      "gamma_hat", "ell")}}
    lead = {**raw, "states": ["q"], "inputs": [], "internal": [], "dynamics": {"q": "q/2"},
            "output_map": {"y": "q"}, "state_set": {"q": [0, 1]}, "input_set": {},
            "safe_set": {"q": [0, 1]}}
    net = load_network({"classes": {"car": raw, "lead": lead},
                        "nodes": {"l": {"class": "lead", "neighbours": []},
                                  "c": {"class": "car", "neighbours": ["l"]}}})
    dyn = expr.affine(net.classes["car"].dynamics[0], ("p", "v", "u", "w"))
    assert dyn[0]["v"] == F(0.1) == F(3602879701896397, 36028797018963968) != F(1, 10)
    assert expr.affine(net.classes["car"].dynamics[1], ("p", "v", "u", "w"))[0]["w"] == F(0.025) != F(1, 40)


@pytest.mark.parametrize("kw, key, value", [(dict(dt=0), None, "0"),
                                            (dict(D=1), "statespace.D[0][0]", "1.0")])
def test_statespace_refusals(control, kw, key, value):
    with pytest.raises(SpecError) as err:
        from_statespace(_model(control, **kw), inputs=["u"], internal=["w"])
    assert (err.value.key, err.value.value) == (key, value)   # D's offending entry
    with pytest.raises(SpecError) as err:      # inputs and internal must split u, w
        from_statespace(_model(control), inputs=["u"], internal=[])
    assert err.value.value == ["u", "w"]


def test_statespace_default_labels_need_names(control):
    sys = control.ss([[0.5]], [[1]], [[1]], [[0]], True)   # labels x[0], u[0], y[0]
    with pytest.raises(SpecError) as err:
        from_statespace(sys, inputs=["u[0]"])
    assert err.value.value == "x[0]"             # the default label
    sys = control.ss([[0.5]], [[1]], [[1]], [[0]], True, inputs=["u"])
    made = from_statespace(sys, inputs=["u"], states=["x"], outputs=["y"])
    assert made["dynamics"] == {"x": "1/2*x + u"} and made["output_map"] == {"y": "x"}


def test_case_study_given_as_matrices_designs_exactly_as_written(tmp_path):
    from certify.api import design
    root = Path(__file__).resolve().parents[1]
    text = (root / "examples/road_traffic/network.toml").read_text()
    two = 'dynamics = { x = "17/30*x + 3/20*w1 + 3/20*w2 + 5*u" }'
    one = 'dynamics = { x = "17/30*x + 3/10*w + 5*u" }'
    assert text.count(two) == 2 and text.count(one) == 1
    text = text.replace(two, 'matrices = { A = [["17/30"]], B = [[5]], E = [["3/20", 0.15]] }')
    text = text.replace(one, 'matrices = { A = [["17/30"]], B = [[5]], E = [["3/10"]] }')
    path = tmp_path / "net.toml"
    path.write_text(text)
    given = design(load_spec(path), "4/5", eta_x="1/10")
    written = design(load_spec(root / "examples/road_traffic/network.toml"), "4/5", eta_x="1/10")
    assert given.epsilon == written.epsilon == F(4, 5)
    assert given.payload()["parameters"] == written.payload()["parameters"]
    assert given.payload()["network"]["classes"]["single"]["dynamics"] == {
        "x": "(17/30)*x + 5*u + (3/10)*w"}

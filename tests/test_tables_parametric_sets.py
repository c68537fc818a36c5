"""Sets that use a class's parameters, bound per table row.

A class's state, input and safe intervals may name its parameters, e.g.
``safe_set = { T = ["lo", "hi"] }``: every room of a node table then has
its own comfort band, state range and heater range. The kernel binds them
per row; the grid spans (Def. symbolic model), the internal-input boxes,
synthesis and the controller checks all use the row's own sets. Known-bad
rows (an empty interval, a name that is no parameter, a parameter inside
a finite set) are refused with the row and what to change.
"""

import dataclasses
import functools
import json
import shutil
import tomllib
from pathlib import Path
from fractions import Fraction as F

import pytest
from hypothesis import example, given, strategies as st

from certify.check import obligations, tables
from certify.check.controller import check_controller, parse_certify
from certify.check.errors import SpecError
from certify.check.network import load_network
from certify.cli import main
from certify.errors import DesignError
from certify.parameters.algorithm1 import choose_grid, design
from certify.spec import load_spec, normalize
from tests.helpers import run, run_error

ROOM = """\
[classes.room]
parameters = ["a", "b", "c", "lo", "hi", "top", "umax"]
states = ["T"]
inputs = ["u"]
internal = ["w1", "w2"]
outputs = ["y"]
dynamics = { T = "(1 - 2*a - b)*T + a*(w1 + w2) + b*10 + c*u" }
output_map = { y = "T" }
state_set = { T = [0, "top"] }
input_set = { u = [0, "umax"] }
safe_set = { T = ["lo", "hi"] }
lyapunov = "inf_norm"
gains = { psi_lower = "r", psi_upper = "r", kappa = "(1 - 2*a - b)*r", rho_w = "2*a*r", rho_u = "c*r", gamma_hat = "r", ell = "r" }
"""

HEADER = "name,class,a,b,c,lo,hi,top,umax"
EXAMPLE = Path(__file__).resolve().parent.parent / "examples" / "bands"


def band(j):
    """Return room j's (lo, hi, top, umax) texts: three kinds of room, narrow to wide."""
    return [("18", "22", "30", "4"), ("17.5", "24", "40", "5"), ("16", "26.5", "35", "9/2")][j % 3]


def write(path, n=6, rows=None, spec=ROOM):
    """Write two rings of n/2 rooms with their own bands; return the spec's path."""
    nodes, edges, half = [HEADER], ["target,slot,source"], n // 2
    for k in range(n):
        ring, j = divmod(k, half)
        nodes.append(f"r{k},room,0.05,1/20,1/5," + ",".join(band(k)))
        edges += [f"r{k},1,r{ring * half + (j + 1) % half}",
                  f"r{k},2,r{ring * half + (j - 1) % half}"]
    for k, text in (rows or {}).items():
        nodes[k] = text
    (path / "rooms.csv").write_text("\n".join(nodes) + "\n")
    (path / "links.csv").write_text("\n".join(edges) + "\n")
    (path / "b.toml").write_text(spec + '\n[tables]\nnodes = "rooms.csv"\nedges = "links.csv"\n')
    return path / "b.toml"


def test_each_row_binds_its_own_sets(tmp_path):
    net = load_spec(write(tmp_path))
    q = net.quotient()
    assert net.classes["room"].safe_set == (("lo", "hi"),)   # as written: names
    assert q.nodes["r0"].safe_set == ((F(18), F(22)),)
    assert q.nodes["r1"].safe_set == ((F(35, 2), F(24)),)
    assert q.nodes["r2"].cls.state_set == ((F(0), F(35)),)
    assert q.nodes["r2"].cls.input_set == (("box", F(0), F(9, 2)),)
    assert q.nodes["r2"].cls.safe_set == q.nodes["r2"].safe_set == ((F(16), F(53, 2)),)
    # The normalized form keeps the names, and loads back to the same bound sets.
    form = normalize(net)
    assert form["classes"]["room"]["safe_set"] == {"T": ["lo", "hi"]}
    assert form["classes"]["room"]["state_set"] == {"T": ["0", "top"]}
    again = load_network(form, base=tmp_path, signed=True).quotient()
    assert {n: v.safe_set for n, v in again.nodes.items()} == \
        {n: v.safe_set for n, v in q.nodes.items()}


@functools.cache
def room_class():
    """Return the room class as parsed: its set bounds still parameter names."""
    data = tomllib.loads(ROOM)
    plain = {"states": ["x"], "inputs": [], "internal": [], "outputs": ["y"],
             "dynamics": {"x": "x/2"}, "output_map": {"y": "x"}, "state_set": {"x": [0, 1]},
             "input_set": {}, "safe_set": {"x": [0, 1]}, "lyapunov": "inf_norm",
             "gains": {"psi_lower": "r", "psi_upper": "r", "kappa": "r/2", "rho_w": "0*r",
                       "rho_u": "0*r", "gamma_hat": "r", "ell": "r"}}
    return load_network({"classes": {**data["classes"], "plain": plain}, "subnetworks": {
        "G": {"period": 1, "residues": ["plain"], "offsets": {"plain": []}}}}).classes["room"]


@given(st.lists(st.tuples(st.integers(-400, 400), st.integers(-400, 400)), min_size=1,
                max_size=8))
@example([(0, 0), (0, 400), (400, 400)])   # a point, the whole range, a point at the top
@example([(-400, 7)])                       # a band below zero
def test_bound_sets_are_the_rows_exact_values(pairs):
    """`tables.sets` puts each row's values in; `named_sets` tells the classes that need it."""
    cls = room_class()
    assert cls.named_sets
    for lo, hi in pairs:
        lo, hi = sorted((F(lo, 10), F(hi, 10)))
        got = tables.sets(cls, (F(1, 20), F(1, 20), F(1, 5), lo, hi, F(41), F(2)))
        assert got == {"state_set": ((F(0), F(41)),), "input_set": (("box", F(0), F(2)),),
                       "safe_set": ((lo, hi),)}
        assert not dataclasses.replace(cls, **got).named_sets   # bound: no names left


BAD = [
    ({3: "r2,room,0.05,1/20,1/5,22,18,35,9/2"},
     "rooms.csv, row 3: this row makes safe_set of class room empty: [22, 18]"),
    ({1: "r0,room,0.05,1/20,1/5,18,22,-1,4"},
     "rooms.csv, row 1: this row makes state_set of class room empty: [0, -1]"),
    ({5: "r4,room,0.05,1/20,1/5,18,22,30,-2"},
     "rooms.csv, row 5: this row makes input_set of class room empty: [0, -2]"),
    ({2: "r1,room,0.05,1/20,1/5,18,,30,4"}, "rooms.csv, row 2: missing parameter 'hi'"),
]


@pytest.mark.parametrize("rows, message", BAD)
def test_a_row_that_empties_a_set_is_refused_with_its_row(tmp_path, rows, message):
    with pytest.raises(SpecError) as err:
        load_spec(write(tmp_path, rows=rows))
    assert message in str(err.value)
    assert err.value.fix   # and says what to change
    code, _, out = run("design", tmp_path / "b.toml", "--precision", "1")
    assert code == 2 and message in out


@pytest.mark.parametrize("edit, message", [
    (('["lo", "hi"]', '["lo", "high"]'),
     "key 'classes.room.safe_set.T': class room: neither a number nor a parameter of the "
     "class (value: high). Fix: write a number or one of its parameters"),
    (('[0, "umax"]', '{ set = [0, "umax"] }'),
     "key 'classes.room.input_set.u': class room: a finite input set holds numbers only: a "
     "parameter may bound an interval, not be a value of a set (value: umax). Fix: write an "
     'interval such as u = [0, "umax"], or list the numbers'),
])
def test_a_set_bound_that_is_no_parameter_is_refused(tmp_path, edit, message):
    with pytest.raises(SpecError) as err:
        load_spec(write(tmp_path, spec=ROOM.replace(*edit)))
    assert message in str(err.value)


def test_a_class_without_that_parameter_is_refused_in_the_certificate_too(tmp_path):
    """A certificate's network whose set names a parameter the class lacks is refused."""
    form = normalize(load_spec(write(tmp_path)))
    form["classes"]["room"]["safe_set"] = {"T": ["lo", "T_hi"]}
    with pytest.raises(SpecError, match="neither a number nor a parameter.*T_hi"):
        load_network(form, base=tmp_path, signed=True)
    # The kernel, without the spec's own reading, refuses a parameter in a finite set too.
    form = normalize(load_spec(write(tmp_path)))
    form["classes"]["room"]["input_set"] = {"u": {"set": ["0", "umax"]}}
    with pytest.raises(SpecError, match="input_set.u': not an exact number"):
        load_network(form, base=tmp_path, signed=True)


def test_the_grid_fits_each_rooms_own_state_set(tmp_path):
    """η^x is chosen, and checked, against each row's span(X), not the class's."""
    d = design(load_spec(write(tmp_path)), F(1000))   # (19) allows η^x past every span
    assert all(e <= {0: 30, 1: 40, 2: 35}[int(n[1:]) % 3] for n, e in d.eta_x.items())
    with pytest.raises(DesignError, match="η\\^x exceeds span\\(X\\) = 30 for node r0"):
        choose_grid(d.prepared, d.params, eta_x=F(31))


def _payload(tmp_path):
    return design(load_spec(write(tmp_path, n=6)), F(1000)).payload()


def test_the_kernel_checks_each_grid_against_its_rows_span(tmp_path):
    payload = _payload(tmp_path)
    q = load_network(payload["network"], base=tmp_path, signed=True).quotient()
    listing = obligations.discharge(payload, q)
    spans = {o.id: o.values["span_x"] for o in listing if o.kind == "grid_span"}
    assert spans == {f"grid_span:r{k}": F((30, 40, 35)[k % 3]) for k in range(6)}
    assert all(o.holds for o in listing)
    # η^x of r0 (span 30) set to 31: only r0's grid obligation fails; 31 fits r1 (40).
    for name, holds in (("r0", False), ("r1", True)):
        bad = json.loads(json.dumps(payload))
        bad["parameters"][name]["eta_x"] = "31"
        bad["parameters"][name]["eta_x_max"] = "31"
        got = {o.id: o.holds for o in obligations.discharge(bad, q) if o.kind == "grid_span"}
        assert got[f"grid_span:{name}"] is holds


def test_design_check_synthesize_and_check_controllers_use_each_rooms_band(tmp_path, capsys):
    """examples/bands, as its run.sh runs it: every step uses each room's own sets."""
    write(tmp_path)   # the example's tables are the ones this module writes
    for name in ("rooms.csv", "links.csv"):
        assert (tmp_path / name).read_bytes() == (EXAMPLE / name).read_bytes()
    spec = Path(shutil.copy(EXAMPLE / "bands.toml", tmp_path / "bands.toml"))
    assert main(["keygen", str(tmp_path / "k")]) == 0
    cert, pub = tmp_path / "b.cert", tmp_path / "k" / "certify.pub"
    assert main(["design", str(spec), "--precision", "10", "--eta-u", "1/2",
                 "--key", str(tmp_path / "k" / "certify.key"), "-o", str(cert)]) == 0
    assert main(["check", str(cert), "--pub", str(pub)]) == 0
    assert main(["synthesize", str(cert), "--pub", str(pub), "--out", str(tmp_path / "c"),
                 "--workers", "0"]) == 0
    manifest = json.loads((tmp_path / "c" / "manifest.json").read_text())
    assert len(manifest["nodes"]) == 6 and not manifest.get("failed")
    capsys.readouterr()
    assert main(["check-controller", str(cert), str(tmp_path / "c"), "--pub", str(pub),
                 "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["safe"]
    # The closed loop starts in, and stays in, each room's own band.
    assert main(["simulate", str(spec), "--cert", str(cert), "--controllers",
                 str(tmp_path / "c"), "--steps", "40", "--trajectories",
                 str(tmp_path / "t.json")]) == 0
    run_ = json.loads((tmp_path / "t.json").read_text())
    assert run_["violations"] == [] and run_["domain_exits"] == 0
    for k, cell in enumerate(run_["cells"]):
        lo, hi = (float(F(v)) for v in band(k)[:2])
        assert cell["node"] == f"r{k}" and cell["safe_set"] == [[lo, hi]]
        assert all(lo <= x[k][0] <= hi for x in run_["states"])
    # Each room's winning cells lie in its own band: r2's (16..26.5) is refused as r0's (18..22).
    d = design(load_spec(spec), F(10), eta_u=F(1, 2))
    net, params = d.prepared.network, d.payload()["parameters"]
    own = {n: parse_certify((tmp_path / "c" / manifest["nodes"][n]["file"]).read_bytes())
           for n in ("r0", "r1", "r2")}
    assert all(check_controller(net, n, params, c).safe for n, c in own.items())

    def offence(node, given):
        c = dataclasses.replace(own[given], node=node, cls=f"room[{node}]")
        return check_controller(net, node, params, c).offence
    # r2's heater reaches 9/2, past r0's input set [0, 4] ...
    assert (offence("r0", "r2").reason, offence("r0", "r2").input) == ("input_set", (F(9, 2),))
    # ... and its cells go below 17.5, out of r1's band (its inputs fit r1's [0, 5]).
    got = offence("r1", "r2")
    assert (got.kind, got.reason) == ("safe_set", "safe_set") and got.image[0][0] < F(35, 2)


def test_a_spec_node_binds_its_sets_as_a_table_row_does(tmp_path):
    """``[nodes.X] parameters = {...}`` binds the set bounds too; a bad value is refused."""
    ring = "".join(f'[nodes.r{k}]\nclass = "room"\nneighbours = ["r{(k + 1) % 3}", '
                   f'"r{(k + 2) % 3}"]\nparameters = {{ a = "0.05", b = "1/20", c = "1/5", '
                   f'lo = "{band(k)[0]}", hi = "{band(k)[1]}", top = "{band(k)[2]}", '
                   f'umax = "{band(k)[3]}" }}\n' for k in range(3))
    (tmp_path / "n.toml").write_text(ROOM + ring)
    q = load_spec(tmp_path / "n.toml").quotient()
    assert {n: (v.safe_set, v.cls.state_set[0][1], v.cls.input_set[0][2])
            for n, v in q.nodes.items()} == {
        "r0": (((F(18), F(22)),), F(30), F(4)), "r1": (((F(35, 2), F(24)),), F(40), F(5)),
        "r2": (((F(16), F(53, 2)),), F(35), F(9, 2))}
    (tmp_path / "n.toml").write_text(ROOM + ring.replace('hi = "22"', 'hi = "17"'))
    with pytest.raises(SpecError, match="classes.room__r0.safe_set.T.*empty interval"):
        load_spec(tmp_path / "n.toml")

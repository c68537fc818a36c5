"""Specs with CSV node and edge tables and parametric classes.

`write_building` builds a spec and its two tables in a directory: rooms on
rings of different lengths, each room reading its two ring neighbours,
each with its own wall coupling a, loss b and heater gain c. The known-bad
tables below are each refused with the file, the row and what to change.
"""

import hashlib
from fractions import Fraction as F

import pytest

from certify.check import limits
from certify.check.errors import SpecError
from certify.check.network import load_network
from certify.spec import load_spec, normalize
from tests.helpers import run

ROOM = """\
[classes.room]
parameters = ["a", "b", "c"]
states = ["T"]
inputs = ["u"]
internal = ["w1", "w2"]
outputs = ["y"]
dynamics = { T = "(1 - 2*a - b)*T + a*(w1 + w2) + b*10 + c*u" }
output_map = { y = "T" }
state_set = { T = [0, 40] }
input_set = { u = [0, 30] }
safe_set = { T = [1, 39] }
lyapunov = "inf_norm"
gains = { psi_lower = "r", psi_upper = "r", kappa = "(1 - 2*a - b)*r", rho_w = "2*a*r", rho_u = "c*r", gamma_hat = "r", ell = "r" }
"""


def rings(n):
    """Return ring lengths 3, 4, 5, 3, 4, ... summing to n (n >= 3)."""
    out = []
    while n - sum(out) >= 6:
        out.append(3 + len(out) % 3)
    return out + [n - sum(out)]


def write_building(path, n, extra=""):
    """Write building.toml, rooms.csv and links.csv for n rooms; return the spec."""
    nodes, edges, k = ["name,class,a,b,c"], ["target,slot,source"], 0
    for length in rings(n):
        for j in range(length):
            me = f"r{k + j}"
            nodes.append(f"{me},room,0.1{j % 3},{1 + j % 2}/20,0.5")
            edges += [f"{me},1,r{k + (j + 1) % length}", f"{me},2,r{k + (j - 1) % length}"]
        k += length
    (path / "rooms.csv").write_text("\n".join(nodes) + "\n")
    (path / "links.csv").write_text("\n".join(edges) + "\n")
    spec = path / "building.toml"
    spec.write_text(ROOM + extra + '\n[tables]\nnodes = "rooms.csv"\nedges = "links.csv"\n')
    return spec


def edit(path, name, line, text):
    """Replace line `line` (0 = the header) of a table with `text`."""
    rows = (path / name).read_text().splitlines()
    rows[line] = text
    (path / name).write_text("\n".join(rows) + "\n")


def test_a_building_of_10_4_rooms_loads_with_exact_per_node_classes(tmp_path):
    net = load_spec(write_building(tmp_path, 10_000))
    q = net.quotient()
    assert len(q.nodes) == 10_000 and len(q.edges) == 20_000
    from certify.check.gains import coefficients
    coef = coefficients(q.nodes["r4"].cls)[0]   # r4: second room of the ring r3..r6
    assert (coef.kappa, coef.rho_w, coef.rho_u) == (1 - 2 * F(11, 100) - F(2, 20), F(22, 100), F(1, 2))
    assert q.slot_sources("r4") == [["r5"], ["r3"]]
    tables = normalize(net)["tables"]
    assert tables["nodes"] == {"path": "rooms.csv", "rows": 10_000, "sha256": hashlib.sha256(
        (tmp_path / "rooms.csv").read_bytes()).hexdigest()}
    assert tables["edges"]["rows"] == 20_000 and normalize(net)["nodes"] == {}


def test_the_normalized_form_loads_back_to_itself(tmp_path):
    net = load_spec(write_building(tmp_path, 30))
    data = normalize(net)
    assert normalize(load_network(data, base=tmp_path)) == data
    assert data["classes"]["room"]["parameters"] == ["a", "b", "c"]


def test_nodes_that_bind_the_same_values_share_one_class(tmp_path):
    q = load_spec(write_building(tmp_path, 12)).quotient()
    assert q.nodes["r0"].cls is q.nodes["r3"].cls            # both a = 0.10, b = 1/20
    assert q.nodes["r0"].cls is not q.nodes["r1"].cls and q.nodes["r0"].cls.name == "room[r0]"


# (table, line to replace, its new text, what the message says); row n is line n.
BAD = [
    ("rooms.csv", 2, "r1,room,0.11,,0.5", "rooms.csv, row 2: missing parameter 'b' of class room"),
    ("rooms.csv", 0, "name,class,a,b,c,d", "rooms.csv, row 1: 5 cells but the header has 6"),
    ("rooms.csv", 3, "r2,hall,0.1,1/20,0.5", "rooms.csv, row 3: unknown class 'hall'"),
    ("rooms.csv", 3, "r1,room,0.1,1/20,0.5", "rooms.csv, row 3: duplicate node"),
    ("rooms.csv", 1, "r 0,room,0.1,1/20,0.5", "rooms.csv, row 1: not a valid node name"),
    ("rooms.csv", 2, "r1,room,0.1,1/20", "rooms.csv, row 2: 4 cells but the header has 5"),
    ("rooms.csv", 2, "r1,room,0.1,1/0,0.5", "rooms.csv, row 2: key 'b': zero denominator"),
    ("rooms.csv", 0, "name,kind,a,b,c", "rooms.csv, header: the header is name,class and distinct parameter names"),
    ("links.csv", 4, "r1,2,r99", "links.csv, row 4: unknown cell reference 'r99'"),
    ("links.csv", 4, "r1,2,G1:2", "links.csv, row 4: unknown cell reference 'G1:2'"),
    ("links.csv", 4, "r99,2,r0", "links.csv, row 4: the target is not a node of the node table"),
    ("links.csv", 4, "r1,1,r0", "links.csv, row 4: slot 1 of r1 is given twice"),
    ("links.csv", 4, "r1,3,r0", "rooms.csv, row 2: node r1 has edges in slots [1, 3], not 1, 2, ...; breaks (2)"),
    ("links.csv", 4, "r1,2,r1", "links.csv, row 4: node r1 lists itself"),
    ("links.csv", 4, "r1,0,r0", "links.csv, row 4: slot is an integer 1..32"),
]


@pytest.mark.parametrize("name, line, text, message", BAD)
def test_a_bad_row_is_refused_with_its_row_number(tmp_path, name, line, text, message):
    spec = write_building(tmp_path, 12)
    edit(tmp_path, name, line, text)
    with pytest.raises(SpecError) as err:
        load_spec(spec)
    assert message in str(err.value)


def test_a_node_with_too_few_edges_is_refused_at_its_row(tmp_path):
    spec = write_building(tmp_path, 12)
    rows = (tmp_path / "links.csv").read_text().splitlines()
    (tmp_path / "links.csv").write_text("\n".join(rows[:4] + rows[5:]) + "\n")   # r1 loses slot 2
    # The fold checks (2) for every node, table rows too, naming the row.
    with pytest.raises(SpecError, match=r"rooms.csv, row 2: key 'classes.room.internal': class "
                       r"room: node r1 has 2 internal inputs but its in-neighbours provide 1 "
                       r"outputs.*breaks \(2\)"):
        load_spec(spec).quotient()
    (tmp_path / "links.csv").write_text("\n".join(rows[:3] + rows[5:]) + "\n")   # r1 has none
    with pytest.raises(SpecError, match=r"rooms.csv, row 2: .* provide 0 outputs"):
        load_spec(spec).quotient()
    code, _, err = run("design", spec, "--precision", "1")
    assert code == 2 and "rooms.csv, row 2:" in err and "provide 0 outputs" in err


def test_a_value_for_a_parameter_the_class_lacks_is_refused(tmp_path):
    spec = write_building(tmp_path, 12)
    rows = (tmp_path / "rooms.csv").read_text().splitlines()
    rows = [rows[0] + ",d"] + [r + "," for r in rows[1:]]
    rows[3] += "7"
    (tmp_path / "rooms.csv").write_text("\n".join(rows) + "\n")
    with pytest.raises(SpecError, match="rooms.csv, row 3: unexpected parameter 'd' of class room"):
        load_spec(spec)


def test_a_table_over_the_size_limits_is_refused(tmp_path, monkeypatch):
    spec = write_building(tmp_path, 300)
    monkeypatch.setitem(limits.LIMITS, "table_bytes", 2000)
    with pytest.raises(SpecError, match="rooms.csv, row [0-9]+: table over 2000 bytes or"):
        load_spec(spec)
    monkeypatch.setitem(limits.LIMITS, "table_bytes", 1 << 20)
    monkeypatch.setitem(limits.LIMITS, "table_rows", 299)
    with pytest.raises(SpecError, match="rooms.csv, row 300: table over [0-9]+ bytes or 299 rows"):
        load_spec(spec)


@pytest.mark.parametrize("path", ["../rooms.csv", "/tmp/rooms.csv", ".hidden.csv", "a//b.csv", 7])
def test_a_table_path_outside_the_directory_is_refused(tmp_path, path):
    spec = write_building(tmp_path, 12)
    spec.write_text(spec.read_text().replace('"rooms.csv"', repr(path).replace("'", '"')))
    with pytest.raises(SpecError, match="tables.nodes.*a table path is relative"):
        load_spec(spec)


def test_a_parametric_class_cannot_be_a_sub_network_residue(tmp_path):
    spec = write_building(tmp_path, 12, '[subnetworks.G1]\nperiod = 1\nresidues = ["room"]\n'
                          'offsets = { room = [-1, 1] }\n')
    with pytest.raises(SpecError, match="class room has parameters.*the node table"):
        load_spec(spec)


def test_a_parameter_may_not_share_a_state_name(tmp_path):
    spec = write_building(tmp_path, 12)
    spec.write_text(spec.read_text().replace('["a", "b", "c"]', '["a", "b", "c", "T"]'))
    with pytest.raises(SpecError, match="parameter names must be distinct"):
        load_spec(spec)


def test_table_nodes_mix_with_finite_nodes_and_sub_network_cells(tmp_path):
    extra = ('[classes.wall]\nstates = ["x"]\ninputs = []\ninternal = []\noutputs = ["y"]\n'
             'dynamics = { x = "x/2" }\noutput_map = { y = "x" }\nstate_set = { x = [0, 40] }\n'
             'input_set = {}\nsafe_set = { x = [1, 39] }\nlyapunov = "inf_norm"\n'
             'gains = { psi_lower = "r", psi_upper = "r", kappa = "r/2", rho_w = "0*r", '
             'rho_u = "0*r", gamma_hat = "r", ell = "r" }\n'
             '[nodes.outside]\nclass = "wall"\n'
             '[subnetworks.G1]\nperiod = 1\nresidues = ["wall"]\noffsets = { wall = [] }\n')
    spec = write_building(tmp_path, 12, extra)
    edit(tmp_path, "links.csv", 2, "r0,2,outside")
    edit(tmp_path, "links.csv", 4, "r1,2,G1:3")
    q = load_spec(spec).quotient()
    assert q.slot_sources("r0") == [["r1"], ["outside"]]
    assert q.slot_sources("r1") == [["r2"], ["G1.wall"]]
    edit(tmp_path, "rooms.csv", 5, "outside,room,0.1,1/20,0.5")
    with pytest.raises(SpecError, match="rooms.csv, row 5: duplicate node") as err:
        load_spec(spec)
    assert (err.value.value, err.value.fix) == ("outside", "names are unique across the spec and tables")


def test_design_json_of_a_table_network_validates_and_keeps_rows_out(tmp_path, capsys):
    import json

    from certify.cli import main
    from tests.test_schemas import validator
    spec = write_building(tmp_path, 30)
    assert main(["design", str(spec), "--precision", "1", "--json"]) == 0
    payload = json.loads(capsys.readouterr().out)
    validator("design").validate(payload)
    assert payload["parameters"] == {} and payload["parameters_table"]["rows"] == 30
    assert payload["network"]["tables"]["edges"]["rows"] == 60
    assert not any(o["id"].startswith("quantization:") for o in payload["obligations"])
    assert not (tmp_path / "building.parameters.csv").exists()   # without -o, only checked

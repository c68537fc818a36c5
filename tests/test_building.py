"""examples/building/generate.py: reproducible buildings, in both forms."""

import csv
import subprocess
import sys
from fractions import Fraction as F
from pathlib import Path

import pytest

from certify.errors import DesignError
from certify.check.verify import check_payload
from certify.parameters.algorithm1 import design
from certify.spec import load_spec

ROOT = Path(__file__).resolve().parent.parent
GENERATE = ROOT / "examples" / "building" / "generate.py"


def generate(out, rooms, seed, *extra):
    subprocess.run([sys.executable, str(GENERATE), "--rooms", str(rooms), "--seed", str(seed),
                    "--out", str(out), *extra], check=True, capture_output=True)
    return {p.name: p.read_bytes() for p in sorted(Path(out).iterdir())}


@pytest.mark.parametrize("extra", [(), ("--inline",)])
def test_byte_identical_per_seed(tmp_path, extra):
    one = generate(tmp_path / "a", 700, 3, *extra)
    two = generate(tmp_path / "b", 700, 3, *extra)
    other = generate(tmp_path / "c", 700, 4, *extra)
    assert one == two
    assert one != other and set(one) == set(other)
    expected = {"building.toml"} if extra else {"building.toml", "rooms.csv", "links.csv"}
    assert set(one) == expected


def test_tables_follow_the_interface(tmp_path):
    """Headers, one row per room, and slots that match each class."""
    generate(tmp_path, 500, 1)
    with open(tmp_path / "rooms.csv", newline="") as fh:
        rows = list(csv.reader(fh))
    assert rows[0] == ["name", "class", "a1", "a2", "a3", "a4", "a5", "a6", "b", "c", "T_e"]
    rooms = {r[0]: r for r in rows[1:]}
    assert len(rooms) == len(rows) - 1 == 500
    with open(tmp_path / "links.csv", newline="") as fh:
        links = list(csv.reader(fh))
    assert links[0] == ["target", "slot", "source"]
    slots = {}
    for target, slot, source in links[1:]:
        assert source in rooms and source != target
        slots.setdefault(target, []).append(int(slot))
    for name, (_, cls, *cells) in rooms.items():
        k = int(cls.removeprefix("room"))
        assert slots.get(name, []) == list(range(1, k + 1)), name
        a, (b, c, t_e) = [F(x) for x in cells[:k]], map(F, cells[6:])
        assert cells[k:6] == [""] * (6 - k)       # only the class's own parameters
        assert sum(a) + b + c <= 1 and b > 0 and c >= b * (23 - t_e), name
    text = (tmp_path / "building.toml").read_text()
    assert '[tables]\nnodes = "rooms.csv"\nedges = "links.csv"\n' in text
    assert 'parameters = ["a1", "a2", "a3", "a4", "a5", "a6", "b", "c", "T_e"]' in text
    # 500 rooms: 8 floors of 7 x 9; corners of the end floors have 3 neighbours, inner rooms 6
    assert {cls for _, cls, *_ in rooms.values()} == {"room3", "room4", "room5", "room6"}


def test_a_grid_of_floors_with_six_neighbours(tmp_path):
    """Neighbours on the floor and above and below, coupled both ways: one SCC."""
    generate(tmp_path, 3000, 0, "--inline")
    net = load_spec(tmp_path / "building.toml")
    d = design(net, 1)
    assert len(d.small_gain) == 1 and len(d.small_gain[0].scc) == 3000
    import importlib.util
    spec = importlib.util.spec_from_file_location("generate", GENERATE)
    gen = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(gen)
    layout, neighbours = gen.layout, gen.neighbours
    assert layout(3000) == (14, 14, 16)
    floor = 14 * 16
    middle = floor + 16 + 1                      # floor 1, row 1, column 1
    assert neighbours(middle, 3000, 14, 16) == [middle - 1, middle + 1, middle - 16,
                                                middle + 16, middle - floor, middle + floor]
    assert neighbours(0, 3000, 14, 16) == [1, 16, floor]
    assert neighbours(2999, 3000, 14, 16) == [2998, 2999 - 16, 2999 - floor]


def test_inline_building_designs_and_checks(tmp_path):
    """The sparse design of a 600-room building passes the kernel."""
    generate(tmp_path, 600, 2, "--inline")
    net = load_spec(tmp_path / "building.toml")
    d = design(net, 1)                      # 600 nodes: the sparse method
    assert all(sg.lp_lambda is None for sg in d.small_gain)
    obs, problems = check_payload(d.payload())
    assert not problems and obs and all(o.holds for o in obs)


def test_inline_refused_above_its_limit(tmp_path):
    r = subprocess.run([sys.executable, str(GENERATE), "--rooms", "5000", "--out",
                        str(tmp_path), "--inline"], capture_output=True, text=True)
    assert r.returncode == 2 and "--inline writes at most 4096 rooms" in r.stderr
    assert not any(tmp_path.iterdir())


def test_optimize_refused_above_its_size(tmp_path):
    generate(tmp_path, 60, 0, "--inline")
    from certify.certificate import optimal
    with pytest.raises(DesignError) as err:
        optimal(load_spec(tmp_path / "building.toml"), "grid", precision=F(1))
    assert (err.value.key, err.value.value) == ("--optimize", 60)
    assert "50" in err.value.message           # the limit


def test_a_table_building_runs_design_to_checked_controllers(tmp_path, capsys):
    """The tables reach synthesis and the controller check (--data), not only check."""
    import json

    from certify.cli import main

    generate(tmp_path / "b", 40, 5)
    (tmp_path / "cert").mkdir()
    assert main(["keygen", str(tmp_path / "k")]) == 0
    cert, pub = tmp_path / "cert" / "b.cert", tmp_path / "k" / "certify.pub"
    assert main(["design", str(tmp_path / "b" / "building.toml"), "--precision", "1",
                 "--key", str(tmp_path / "k" / "certify.key"), "-o", str(cert)]) == 0
    data = ["--data", str(tmp_path / "b")]
    # Without --data the tables are looked for beside the certificate, and are not there.
    assert main(["synthesize", str(cert), "--pub", str(pub), "--out", str(tmp_path / "x"),
                 "--workers", "0"]) == 2
    assert "rooms.csv" in capsys.readouterr().err
    assert main(["synthesize", str(cert), "--pub", str(pub), "--out", str(tmp_path / "c"),
                 "--workers", "0", *data]) == 0
    manifest = json.loads((tmp_path / "c" / "manifest.json").read_text())
    assert len(manifest["nodes"]) == 40 and not manifest.get("failed")
    capsys.readouterr()
    assert main(["check-controller", str(cert), str(tmp_path / "c"), "--pub", str(pub),
                 *data, "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["safe"] and len(out["controllers"]) == 40 and out["missing"] == []
    # report and export check the certificate through the same tables.
    assert main(["report", str(cert), "--pub", str(pub), "--controllers", str(tmp_path / "c"),
                 *data, "-o", str(tmp_path / "r.html")]) == 0
    assert "40 controllers checked, 0 unsafe" in capsys.readouterr().out
    assert main(["report", str(cert), "--pub", str(pub), "-o", str(tmp_path / "r2.html")]) == 2
    assert main(["export", str(tmp_path / "c"), "--cert", str(cert), "--pub", str(pub), *data,
                 "--format", "csv", "-o", str(tmp_path / "e")]) == 0
    assert len(list((tmp_path / "e").glob("*.csv"))) == 40
    # A controller file changed after the store was written is refused.
    victim = tmp_path / "c" / manifest["nodes"]["r0"]["file"]
    victim.write_bytes(victim.read_bytes().replace(b'"r0"', b'"r1"', 1))
    assert main(["check-controller", str(cert), str(tmp_path / "c"), "--pub", str(pub),
                 *data]) != 0

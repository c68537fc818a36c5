"""certify export: the C header compiled and called, CSV, NPZ, refusals."""

import csv
import json
import shutil
import subprocess
from fractions import Fraction as F
from pathlib import Path

import numpy as np
import pytest

from certify.check.network import node_name
from certify.check.controller import Grid
from certify.cli import main
from certify.synthesis.controller_file import read_local
from certify.export import c_header, runs
from certify.synthesis.safety import LocalController

ROOT = Path(__file__).parent.parent
CASE = ROOT / "examples" / "road_traffic" / "network.toml"
DATA = ROOT / "tests" / "data"
CERT = DATA / "certificates" / "good.cert"
PUB = DATA / "certificates" / "signer.pub"
CC = shutil.which("cc")


@pytest.fixture(scope="module")
def controllers(tmp_path_factory):
    out = tmp_path_factory.mktemp("ctrl")
    assert main(["synthesize", str(CASE), "--cert", str(CERT), "--out", str(out)]) == 0
    return out


def _run_c(tmp_path, headers, calls):
    """Compile a program that calls each (prefix, dim, inputs, point) and prints."""
    if CC is None:
        pytest.skip("no C compiler (cc) on this machine: the C header test needs one")
    lines = ["#include <stdio.h>"] + [f'#include "{h}"' for h in headers] + [
        "int main(void) {", "    unsigned char a[64];", "    double x[8];", "    int r, j;",
        "    volatile double zero = 0.0;", "    (void)zero;"]
    for prefix, dim, m, point in calls:
        lines.append("    for (j = 0; j < 64; j++) a[j] = 7;")
        for d, v in enumerate(point):
            lit = ("(zero/zero)" if v != v else "(1.0/zero)" if v == float("inf")
                   else "(-1.0/zero)" if v == -float("inf") else repr(float(v)))
            lines.append(f"    x[{d}] = {lit};")
        lines.append(f"    r = {prefix}_controller(x, a);")
        lines.append('    printf("%d", r);')
        lines.append(f'    for (j = 0; j < {m}; j++) printf(" %d", a[j]);')
        lines.append('    printf("\\n");')
    lines += ["    return 0;", "}"]
    src = tmp_path / "main.c"
    src.write_text("\n".join(lines) + "\n")
    exe = tmp_path / "main"
    build = subprocess.run([CC, "-std=c99", "-Wall", "-Werror", "-pedantic",
                            "-I", str(tmp_path), "-o", str(exe), str(src)],
                           capture_output=True, text=True)
    assert build.returncode == 0, build.stderr
    run = subprocess.run([str(exe)], capture_output=True, text=True, check=True)
    return [[int(t) for t in line.split()] for line in run.stdout.splitlines()]


def _points(ctrl):
    """Winning centres (with their row) and points just outside the domain."""
    g = ctrl.grid
    inside, outside = [], []
    win = ctrl.winning
    for i in range(g.size):
        centre = [float(p) for p in g.point(i)]
        if win[i]:
            inside.append((centre, [int(b) for b in ctrl.allowed[i]]))
            continue
        outside.append(centre)
    # Just beyond the outermost faces of the grid, and beyond each losing cell's centre.
    for d in range(len(g.eta)):
        for i in np.flatnonzero(win)[[0, -1]]:
            p = [float(v) for v in g.point(int(i))]
            ks = g.unravel(int(i))
            if ks[d] in (g.first[d], g.first[d] + g.count[d] - 1):
                p[d] += (1 if ks[d] != g.first[d] else -1) * float(g.eta[d]) * 0.51
                outside.append(p)
    return inside, outside


def test_header_agrees_with_the_json_at_every_cell(controllers, tmp_path):
    calls, expect = [], []
    headers = []
    for node in ("G1.odd", "G3.even"):
        prefix = node.replace(".", "_").lower()
        out = tmp_path / f"{prefix}.h"
        assert main(["export", str(controllers / f"{node}.json"), "--cert", str(CERT),
                     "--pub", str(PUB), "--format", "c", "--prefix", prefix, "-o", str(out)]) == 0
        text = out.read_text()
        sha = json.loads((controllers / f"{node}.json").read_text())["payload_sha256"]
        assert text.startswith(f"/* certificate payload sha256: {sha}")
        assert f" * node: {node} " in text.splitlines()[1] and "certify --version" in text
        assert "#include" not in text and "malloc" not in text
        headers.append(out.name)
        data = json.loads((controllers / f"{node}.json").read_text())
        ctrl = read_local(controllers / f"{node}.json")
        assert len(ctrl.inputs) == len(data["input_values"])
        inside, outside = _points(ctrl)
        assert inside and outside
        for p, row in inside:
            calls.append((prefix, 1, len(ctrl.inputs), p))
            expect.append([1] + row)
        for p in outside + [[float("nan")], [float("inf")], [-float("inf")]]:
            calls.append((prefix, 1, len(ctrl.inputs), p))
            expect.append([0] + [7] * len(ctrl.inputs))   # nothing written
    got = _run_c(tmp_path, headers, calls)
    assert got == expect


def test_a_face_between_two_winning_cells_may_go_to_either(tmp_path):
    # 2-D, three inputs, random allowed sets: at a shared corner any touching
    # winning cell's row is right; at centres exactly the cell's own row.
    rng = np.random.default_rng(5)
    grid = Grid((F(1, 4), F(1, 2)), (-3, 2), (7, 5))
    allowed = rng.random((grid.size, 3)) < 0.45
    allowed[rng.random(grid.size) < 0.3] = False
    ctrl = LocalController("n", "c", grid, ((F(0),), (F(1),), (F(2),)), allowed)
    (tmp_path / "two.h").write_text(c_header(ctrl, "two", node="n", payload_sha256="0" * 64,
                                             version="test", states=("a", "b"), inputs=("u",)))
    calls, want = [], []
    for i in range(grid.size):
        p = [float(v) for v in grid.point(i)]
        calls.append(("two", 2, 3, p))
        want.append({(1, *map(int, allowed[i]))} if allowed[i].any() else {(0, 7, 7, 7)})
        lo = [float(a) for a, _ in grid.cell(i)]       # the cell's lower-left corner
        touching = [j for j in range(grid.size)
                    if all(a <= v <= b for v, (a, b) in zip(lo, grid.cell(j)))]
        ok = {(1, *map(int, allowed[j])) for j in touching if allowed[j].any()}
        calls.append(("two", 2, 3, lo))
        want.append(ok or {(0, 7, 7, 7)})
    got = _run_c(tmp_path, ["two.h"], calls)
    assert all(tuple(g) in w for g, w in zip(got, want)), [
        (c[3], g, w) for c, g, w in zip(calls, got, want) if tuple(g) not in w][:5]
    assert len(runs(ctrl)) <= int(ctrl.winning.sum())


def test_two_headers_compile_together_unused(controllers, tmp_path):
    for node in ("G1.odd", "G1.even"):
        assert main(["export", str(controllers / f"{node}.json"), "--cert", str(CERT), "--pub",
                     str(PUB), "--format", "c", "--prefix", node.replace(".", "_"),
                     "-o", str(tmp_path / f"{node}.h")]) == 0
    if CC is None:
        pytest.skip("no C compiler (cc) on this machine")
    src = tmp_path / "u.c"
    src.write_text('#include "G1.odd.h"\n#include "G1.even.h"\n'
                   "int main(void) { return G1_odd_DIM + G1_EVEN_INPUTS - 3; }\n")
    build = subprocess.run([CC, "-std=c99", "-Wall", "-Werror", "-Wextra", "-o",
                            str(tmp_path / "u"), str(src)], capture_output=True, text=True)
    assert build.returncode == 0, build.stderr
    assert subprocess.run([str(tmp_path / "u")]).returncode == 0


def test_export_refuses_an_unsafe_controller(controllers, tmp_path, capsys):
    data = json.loads((controllers / "G1.odd.json").read_text())
    data["winning"] = [[0, 100, [0, 1]]]     # every cell, both inputs: not invariant
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(data))
    out = tmp_path / "bad.h"
    code = main(["export", str(bad), "--cert", str(CERT), "--pub", str(PUB), "--format", "c",
                 "-o", str(out)])
    assert code == 1 and not out.exists()
    assert "fails certify check-controller for G1.odd" in capsys.readouterr().err
    tampered = DATA / "certificates" / "tampered.cert"
    code = main(["export", str(controllers / "G1.odd.json"), "--cert", str(tampered),
                 "--pub", str(PUB), "--format", "c", "-o", str(out)])
    assert code == 1 and not out.exists()


def test_csv_and_npz_match_the_json(controllers, tmp_path):
    src = controllers / "G3.odd.json"
    data = json.loads(src.read_text())
    assert main(["export", str(src), "--cert", str(CERT), "--pub", str(PUB), "--format", "csv",
                 "-o", str(tmp_path / "c.csv")]) == 0
    rows = list(csv.reader((tmp_path / "c.csv").open()))
    assert rows[0] == ["cell", "k_x", "x", "u=(0)", "u=(1)"]
    want = {i: js for a, b, js in data["winning"] for i in range(a, b + 1)}
    assert {int(r[0]): [j for j in range(2) if r[3 + j] == "1"] for r in rows[1:]} == want
    first, eta = data["grid"]["first"][0], F(data["grid"]["eta"][0])
    assert all(F(r[2]) == (first + int(r[0])) * eta == int(r[1]) * eta for r in rows[1:])
    assert main(["export", str(src), "--cert", str(CERT), "--pub", str(PUB), "--format", "npz",
                 "-o", str(tmp_path / "c.bin")]) == 0
    z = np.load(tmp_path / "c.bin")          # no allow_pickle needed
    assert z["allowed"].shape == (data["grid"]["count"][0], 2)
    assert {int(i): list(np.flatnonzero(z["allowed"][i])) for i in
            np.flatnonzero(z["allowed"].any(axis=1))} == want
    assert str(z["eta_exact"][0]) == data["grid"]["eta"][0] and str(z["node"]) == "G3.odd"


def test_directory_export_writes_a_header_per_node_and_a_cell_map(controllers, tmp_path):
    out = tmp_path / "hdrs"
    assert main(["export", str(controllers), "--cert", str(CERT), "--pub", str(PUB),
                 "--format", "c", "--cells", "4", "-o", str(out)]) == 0
    names = {p.name for p in out.glob("*.h")}
    # One header per node of the store, also for nodes that share a controller file.
    nodes = json.loads((controllers / "manifest.json").read_text())["nodes"]
    assert names == {n.replace(":", "-") + ".h" for n in nodes} and len(names) == 16
    rows = list(csv.DictReader((out / "cell_map.csv").open()))
    from certify.spec import load_spec
    network = load_spec(ROOT / "examples" / "road_traffic" / "network.toml")
    assert len(rows) == 16          # 4 cells of each of the 4 sub-networks
    assert [r["cell"] for r in rows[:4]] == ["G1:1", "G1:2", "G1:3", "G1:4"]
    for row in rows:
        assert row["node"] == node_name(network.node_key(row["cell"]))
        assert f"{row['prefix']}_controller" in (out / row["file"]).read_text()
    assert rows[2]["node"] == "G1.odd"          # cell 3 is a regular odd cell
    assert len({r["file"] for r in rows}) < len(rows)   # regular cells share a header


def test_version_flag(capsys):
    from certify import __version__
    assert main(["--version"]) == 0
    assert capsys.readouterr().out == f"certify {__version__}\n"
    assert __version__[0].isdigit()

"""check-controller: SCOTS files, known-bad controllers, witnesses."""

import json
import math
from fractions import Fraction
from itertools import product
from pathlib import Path

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from certify.synthesis.abstraction import abstract
from certify.check.controller import check_controller, internal_box, read_controller
from certify.cli import main
from certify.synthesis.safety import LocalController, synthesize_safety
from certify.spec import normalize, evaluate
from tests.test_synthesis import ETAS, NODE, affine_classes, affine_network

ROOT = Path(__file__).parent.parent
CERTS = ROOT / "tests" / "data" / "certificates"
BAD = ROOT / "tests" / "data" / "controllers"
SCOTS = ROOT / "tests" / "data" / "controllers" / "traffic_g1_odd_eta0.1.scs"
CASE = ROOT / "examples" / "road_traffic" / "network.toml"
EXPECTED = json.loads((BAD / "expected.json").read_text())
F = Fraction


def check(capsys, controller, cell=None, pub="signer.pub", cert=CERTS / "good.cert", js=False):
    argv = ["check-controller", str(cert), str(controller), "--pub", str(CERTS / pub)]
    argv += ["--cell", cell] if cell else []
    argv += ["--json"] if js else []
    code = main(argv)
    out = capsys.readouterr()
    return code, out.out + out.err


def test_the_scots_file_passes_for_g1_3(capsys):
    code, out = check(capsys, SCOTS, "G1:3")
    assert code == 0 and out.startswith("SAFE: 99 winning cells and 131")


def test_the_scots_file_for_another_class(capsys):
    # G1:2 reads one neighbour with weight 3/10: the same disturbance [3/2, 9/2].
    code, out = check(capsys, SCOTS, "G1:2")
    assert code == 0 and "of G1:2 are" in out
    # G3's safe set is [10, 25]: the first winning cell, 5.1, sticks out.
    code, out = check(capsys, SCOTS, "G3:1")
    assert code == 1 and "cell 1 at (51/10) is [(101/20), (103/20)], not inside" in out


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_known_bad_controllers_are_rejected_naming_the_cell(capsys, name):
    want = EXPECTED[name]
    code, out = check(capsys, BAD / name, want["cell"])
    assert code == want["exit"], out
    assert want["says"] in out
    code, out = check(capsys, BAD / name, want["cell"], js=True)
    report = json.loads(out)
    assert code == want["exit"] and report["safe"] is False
    if want["exit"] == 1:
        assert report["offence"]["kind"] == want["kind"]
        assert report["offence"]["cell"] == want["offending"]
        assert report["offence"]["equation"] == ("Def. safety controller"
                                                 if want["kind"] in ("safe_set", "image")
                                                 else None)


def test_known_bad_files_equal_a_fresh_build():
    import importlib.util
    spec = importlib.util.spec_from_file_location("build", BAD / "build.py")
    build = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(build)
    for name, (text, verdict) in build.files().items():
        assert (BAD / name).read_text() == text, name
        assert EXPECTED[name] == verdict


def test_a_certificate_that_does_not_verify_fails(capsys):
    code, out = check(capsys, SCOTS, "G1:3", pub="liar.pub")
    assert code == 1 and "does not verify" in out


def test_a_scots_file_needs_a_cell_and_unreadable_input_exits_2(capsys, tmp_path):
    code, out = check(capsys, SCOTS)
    assert code == 2 and "--cell" in out
    code, out = check(capsys, tmp_path / "missing.scs", "G1:3")
    assert code == 2 and "cannot read" in out
    code, out = check(capsys, SCOTS, "G9:3")
    assert code == 2 and "unknown cell reference" in out
    (tmp_path / "bin").write_bytes(b"\xff\xfe")
    code, out = check(capsys, tmp_path / "bin", "G1:3")
    assert code == 2 and "neither a certify controller" in out


def test_keygen_design_synthesize_check_flow(capsys, tmp_path):
    from certify.parameters.algorithm1 import design_payload
    from certify.signing import keygen, sign_payload
    from certify.spec import load_spec

    key, pub = keygen(tmp_path / "keys")
    cert = tmp_path / "cert.json"
    cert.write_bytes(sign_payload(design_payload(load_spec(CASE), F(4, 5), F(1, 10)), key))
    assert main(["synthesize", str(CASE), "--cert", str(cert), "--out", str(tmp_path / "c")]) == 0
    assert main(["synthesize", str(CASE), "--cert", str(cert), "--cell", "G1:3",
                 "--format", "scs", "-o", str(tmp_path / "g1.scs")]) == 0
    capsys.readouterr()
    # The store: 16 nodes served by 9 distinct controllers (G2's nodes share G1's).
    manifest = json.loads((tmp_path / "c" / "manifest.json").read_text())
    assert len(manifest["nodes"]) == 16 and len(manifest["files"]) == 9
    files = sorted(tmp_path / "c" / name for name in manifest["files"])
    for path in files + [tmp_path / "g1.scs"]:
        argv = ["check-controller", str(cert), str(path), "--pub", str(pub)]
        argv += ["--cell", "G1:3"] if path.suffix == ".scs" else []
        assert main(argv) == 0, capsys.readouterr().out
    assert "SAFE" in capsys.readouterr().out


# -- property: accepted controllers survive, rejected ones have witnesses ----

def _f(cls, x, u, w):
    env = dict(zip(cls.states, x))
    env.update(zip(cls.inputs, u))
    env.update(zip(cls.internal, w))
    return tuple(evaluate(t, env) for t in cls.dynamics)


def _winning_cells_of(grid, winning, y):
    """Return the winning cells whose closed cell contains y."""
    axes = []
    for v, e in zip(y, grid.eta):
        t = v / e
        ks = {math.floor(t + F(1, 2))}
        if (t + F(1, 2)).denominator == 1:
            ks.add(int(t - F(1, 2)))      # on a face: the cell below holds it too
        axes.append(ks)
    cells = [grid.ravel(ks) for ks in product(*axes)]
    return [c for c in cells if c is not None and c in winning]


def _simulate(net, ctrl, rng_seed, steps=15):
    """Closed loop from random cell points, w at corners of its box."""
    q = net.quotient()
    cls, wbox = q.nodes[NODE].cls, internal_box(q, NODE)
    rng = np.random.default_rng(rng_seed)
    cells = sorted(ctrl.winning)
    for _ in range(3):
        i = cells[rng.integers(len(cells))]
        x = tuple(lo + (hi - lo) * F(int(rng.integers(0, 5)), 4) for lo, hi in ctrl.grid.cell(i))
        for _ in range(steps):
            here = _winning_cells_of(ctrl.grid, ctrl.winning, x)
            assert here, f"state {x} left the winning cells"
            i = here[int(rng.integers(len(here)))]
            js = ctrl.winning[i]
            u = ctrl.inputs[js[int(rng.integers(len(js)))]]
            w = tuple(box[int(rng.integers(2))] for box in wbox)
            x = _f(cls, x, u, w)


def _witness(net, ctrl, offence):
    """Reproduce a rejection from scratch; return a description of the witness."""
    q = net.quotient()
    node = q.nodes[NODE]
    cls = node.cls
    wbox = internal_box(q, NODE)
    i = offence.cell
    cell = ctrl.grid.cell(i)
    if offence.kind == "safe_set":
        assert any(lo < s_lo or hi > s_hi for (lo, hi), (s_lo, s_hi) in zip(cell, node.safe_set))
        return "cell outside the safe set"
    assert offence.kind == "image"
    u = offence.input
    assert u in [ctrl.inputs[j] for j in ctrl.winning[i]]
    corners = [(x, w) for x in product(*cell) for w in product(*wbox)]
    images = [_f(cls, x, u, w) for x, w in corners]
    if len(cls.states) == 1:
        # The image is the interval between the extreme corners: find a concrete
        # (x, w) whose successor lies in no winning cell.
        lo_at = min(range(len(images)), key=lambda k: images[k][0])
        hi_at = max(range(len(images)), key=lambda k: images[k][0])
        (x0, w0), (x1, w1) = corners[lo_at], corners[hi_at]
        for s in [F(k, 64) for k in range(65)]:
            x = tuple(a + s * (b - a) for a, b in zip(x0, x1))
            w = tuple(a + s * (b - a) for a, b in zip(w0, w1))
            y = _f(cls, x, u, w)
            if not _winning_cells_of(ctrl.grid, ctrl.winning, y):
                return f"x = {x}, w = {w} goes to {y}"
        raise AssertionError("no concrete witness found on the extreme segment")
    # In 2-D the check is on the interval hull: reproduce the hull and the cell.
    hull = [(min(v[d] for v in images), max(v[d] for v in images)) for d in range(2)]
    assert [tuple(b) for b in offence.image] == [tuple(h) for h in hull]
    if offence.reaches == "outside the grid":
        return "hull outside the grid"
    ks = ctrl.grid.unravel(offence.reaches)
    assert offence.reaches not in ctrl.winning
    for k, e, (lo, hi) in zip(ks, ctrl.grid.eta, hull):
        assert k * e - e / 2 <= hi and k * e + e / 2 >= lo
    return "hull meets a losing cell"


@settings(max_examples=40)
@given(affine_classes(), ETAS, st.booleans(),
       st.lists(st.tuples(st.integers(0, 10 ** 6), st.integers(0, 1)), max_size=3),
       st.lists(st.integers(0, 10 ** 6), max_size=2), st.integers(0, 2 ** 32 - 1))
@example((F(17, 30), F(3, 10), F(5), F(0), (5, 15)), F(1, 10), False, [(60, 1)], [], 0)
@example((F(17, 30), F(3, 10), F(5), F(0), (5, 15)), F(1, 10), False, [], [50], 0)
def test_accepted_controllers_survive_and_rejected_ones_have_witnesses(
        params, eta, two_d, add, drop, seed):
    net = affine_network(*params, dims=2 if two_d else 1)
    base = synthesize_safety(abstract(net.quotient(), NODE, eta))
    allowed = base.allowed.copy()
    size = base.grid.size
    for i, j in add:
        allowed[i % size, j] = True
    for i in drop:
        allowed[i % size] = False
    ctrl = LocalController(NODE, "c", base.grid, base.inputs, allowed).to_check()
    verdict = check_controller(net, NODE, {NODE: {"eta_x": str(eta)}}, ctrl)
    if verdict.safe:
        if ctrl.winning:
            _simulate(net, ctrl, seed)
    else:
        assert _witness(net, ctrl, verdict.offence)


def test_wrong_node_and_coarse_grid_are_named(tmp_path):
    net = affine_network(F(1, 2), F(1, 5), F(1), F(1), (0, 4))
    ctrl = synthesize_safety(abstract(net.quotient(), NODE, F(1, 4))).to_check()
    v = check_controller(net, NODE, {NODE: {"eta_x": "1/8"}}, ctrl)
    assert v.offence.kind == "grid" and "coarser" in v.offence.message
    assert check_controller(net, NODE, {NODE: {"eta_x": "1/2"}}, ctrl).safe   # finer: fine
    v = check_controller(net, "G.other", {}, ctrl)
    assert v.offence.kind == "node"
    v = check_controller(net, NODE, {}, ctrl)
    assert v.offence.kind == "node" and "no parameters" in v.offence.message
    with pytest.raises(Exception, match="not a certify-controller/1 file"):
        read_controller(json.dumps({"format": "x"}).encode())


# -- the checker stays trusted, and never shows a traceback ------------------

TRUSTED = [ROOT / "certify" / "check" / "controller.py",
           ROOT / "certify" / "check" / "scots.py"]


@pytest.mark.parametrize("path", TRUSTED, ids=lambda p: p.name)
def test_trusted_modules_use_only_the_standard_library_and_no_floats(path):
    import ast
    import sys
    tree = ast.parse(path.read_text())
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                assert alias.name.split(".")[0] in sys.stdlib_module_names, alias.name
        elif isinstance(node, ast.ImportFrom) and node.level == 0:
            assert node.module.split(".")[0] in sys.stdlib_module_names | {"__future__"}
        elif isinstance(node, ast.Constant):
            assert not isinstance(node.value, float), f"float literal at line {node.lineno}"
        elif isinstance(node, ast.Call) and isinstance(node.func, ast.Name):
            assert node.func.id not in ("float", "eval", "exec"), node.lineno


@settings(max_examples=60)
@given(st.lists(st.tuples(st.integers(0, 140), st.sampled_from(
    ["", "#END", "#BEGIN:1", "x", "1e999", "-1", "0.1", "99999999999 0", "5 0 1 1", "\x00",
     "#BEGIN:101 2", "#MATRIX:DATA", "nan", "1 2 3 4 5 6"])), min_size=1, max_size=4))
def test_mangled_scots_files_never_raise(tmp_path_factory, edits):
    lines = SCOTS.read_text().splitlines()
    for at, text in edits:
        lines[min(at, len(lines) - 1)] = text
    path = tmp_path_factory.mktemp("m") / "m.scs"
    path.write_text("\n".join(lines) + "\n")
    argv = ["check-controller", str(CERTS / "good.cert"), str(path), "--cell", "G1:3",
            "--pub", str(CERTS / "signer.pub"), "--json"]
    import contextlib
    import io
    with contextlib.redirect_stdout(io.StringIO()) as out, \
            contextlib.redirect_stderr(io.StringIO()):
        code = main(argv)
    assert code in (0, 1, 2)
    assert json.loads(out.getvalue())["safe"] is (code == 0)


def test_a_grid_too_large_for_the_check_is_refused():
    text = SCOTS.read_text().replace("#VECTOR:UPPER_RIGHT\n#BEGIN:1\n15\n",
                                     "#VECTOR:UPPER_RIGHT\n#BEGIN:1\n2000000\n")
    with pytest.raises(Exception, match="too large grid"):
        read_controller(text.encode())
    # Eight dimensions: 10^6 points, but a summed-area table of 2^7·(10^6 + 1).
    data = {"format": "certify-controller/1", "node": "n", "class": "c", "payload_sha256": "",
            "states": list("abcdefgh"), "inputs": [],
            "grid": {"eta": ["1"] * 8, "first": [0] * 8, "count": [1] * 7 + [10 ** 6]},
            "input_values": [[]], "winning": []}
    with pytest.raises(Exception, match="a grid has 1 to"):
        read_controller(json.dumps(data).encode())


def test_cells_outside_the_state_set_are_refused_and_never_synthesized():
    base = affine_network(F(1, 2), F(1, 5), F(1), F(1), (0, 4))
    raw = normalize(base)
    from certify.check.network import load_network
    narrow = load_network({"classes": {"c": dict(raw["classes"]["c"], state_set={"x": ["1", "10"]})},
                           "subnetworks": raw["subnetworks"]})
    params = {NODE: {"eta_x": "1/4"}}
    ours = synthesize_safety(abstract(narrow.quotient(), NODE, F(1, 4)))
    assert ours.winning.any() and check_controller(narrow, NODE, params, ours.to_check()).safe
    wide = synthesize_safety(abstract(base.quotient(), NODE, F(1, 4))).to_check()
    v = check_controller(narrow, NODE, params, wide)
    assert v.offence.kind == "safe_set" and v.offence.cell == 1
    assert "not inside the state set of class c" in v.offence.message

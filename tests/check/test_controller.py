"""The controller check: reading, refusals, verdicts, the fast path.

Merged by subject from the former test_controller_check.py (SCOTS files,
known-bad controllers, witnesses), test_check_controller_mutants.py
(refusals and verdicts pinned exactly) and test_controller_fast.py (the
run-level integer check decides as a plain per-pair Fraction check).
"""

import argparse
import copy
import json
import math
import os
import random
import subprocess
import sys
from fractions import Fraction
from itertools import product
from pathlib import Path

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from certify.check import expr
from certify.check.controller import (MAX_BYTES, MAX_GRID, MAX_INPUTS, Controller, Grid,
                                      _Winning, _cover, _runs, check_controller, grid_limit,
                                      internal_box, parse_certify, read_controller)
from certify.check.errors import SHOWN as SHOWN_CHARS, FormatError
from certify.check.network import load_network
from certify.check.scots import shortest_decimal
from certify.cli import main
from certify.commands import check_controller as controller_cli
from certify.commands.check_controller import offence_json
from certify.explain import offence as offence_text
from certify.spec import evaluate, load_spec, normalize
from certify.synthesis.abstraction import abstract
from certify.synthesis.safety import LocalController, synthesize_safety
from tests.test_synthesis import ETAS, NODE, affine_classes, affine_network
from certify.check.verify import check_files
from tests.check.images import image_box, ravel
from tests.helpers import fields, run_error

ROOT = Path(__file__).parents[2]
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
    code, out = check(capsys, SCOTS, "G1:2", js=True)
    assert code == 0 and {k: v for k, v in json.loads(out).items() if k in (
        "safe", "node", "cells", "pairs")} == {"safe": True, "node": "G1:2", "cells": 99,
                                              "pairs": 131}
    # G3's safe set is [10, 25]: the first winning cell, 5.1, sticks out.
    code, out = check(capsys, SCOTS, "G3:1", js=True)
    report = json.loads(out)
    assert code == 1 and (report["safe"], report["node"]) == (False, "G3.odd")
    offence = report["offence"]
    assert (offence["kind"], offence["cell"], offence["point"], offence["image"]) == (
        "safe_set", 1, ["51/10"], [["101/20", "103/20"]])
    code, out = check(capsys, SCOTS, "G3:1")
    assert code == 1 and out == f"UNSAFE (G3.odd): {offence['message']}\n"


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
    code, out = check(capsys, SCOTS, "G1:3", pub="liar.pub", js=True)
    report = json.loads(out)
    verdict = check_files(str(CERTS / "good.cert"), str(CERTS / "liar.pub"))
    assert code == 1 and report["safe"] is False and "offence" not in report
    assert report["reasons"] == list(verdict.problems) and len(verdict.problems) == 1
    code, out = check(capsys, SCOTS, "G1:3", pub="liar.pub")
    assert code == 1 and out.startswith("UNSAFE: ") and out.endswith(f": {verdict.problems[0]}\n")


def test_a_scots_file_needs_a_cell_and_unreadable_input_exits_2(capsys, tmp_path):
    code, out = check(capsys, SCOTS)
    assert code == 2 and "--cell" in out
    pub = ("--pub", CERTS / "signer.pub")
    missing, binary = tmp_path / "missing.scs", tmp_path / "bin"
    binary.write_bytes(b"\xff\xfe")
    for path, cell, kind, file in [(missing, "G1:3", "FormatError", str(missing)),
                                   (SCOTS, "G9:3", "SpecError", "argument --cell"),
                                   (binary, "G1:3", "FormatError", str(binary))]:
        code, _, err, error = run_error("check-controller", CERTS / "good.cert", path,
                                        "--cell", cell, *pub)
        assert code == 2 and fields(error, "file", "key", "value") == {
            "kind": kind, "file": file, "key": None, "value": None}
        assert err == f"certify check-controller: cannot read: {error}\n"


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
    cells = [ravel(grid, ks) for ks in product(*axes)]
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
    assert (v.offence.kind, v.offence.reason, v.offence.cell) == ("grid", "coarse", 1)
    assert v.offence.values == {"dimension": "x", "eta": F(1, 4), "eta_x": F(1, 8),
                                "node": NODE, "cls": "c"}
    assert check_controller(net, NODE, {NODE: {"eta_x": "1/2"}}, ctrl).safe   # finer: fine
    v = check_controller(net, "G.other", {}, ctrl)
    assert (v.offence.kind, v.offence.reason) == ("node", "unknown_node")
    assert v.offence.values == {"node": "G.other", "cls": None}
    v = check_controller(net, NODE, {}, ctrl)
    assert (v.offence.kind, v.offence.reason) == ("node", "no_parameters")
    assert v.offence.values == {"node": NODE, "cls": "c"}
    with pytest.raises(FormatError) as info:
        read_controller(json.dumps({"format": "x"}).encode())
    assert (info.value.key, info.value.value) == ("format", "'x'")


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
    with pytest.raises(FormatError) as info:
        read_controller(text.encode())
    assert (info.value.key, info.value.value) == (None, "5..2000000")
    # Eight dimensions: MAX_GRID points are read (the check keeps the winning
    # cells as segment bounds, no table of the grid), one more is refused.
    data = {"format": "certify-controller/1", "node": "n", "class": "c", "payload_sha256": "",
            "states": list("abcdefgh"), "inputs": [],
            "grid": {"eta": ["1"] * 8, "first": [0] * 8, "count": [1] * 7 + [MAX_GRID]},
            "input_values": [[]], "winning": []}
    assert read_controller(json.dumps(data).encode()).grid.size == MAX_GRID
    data["grid"]["count"] = [1] * 6 + [2, MAX_GRID // 2 + 1]
    with pytest.raises(FormatError) as info:
        read_controller(json.dumps(data).encode())
    assert (info.value.key, info.value.value) == ("grid.count", [1] * 6 + [2, MAX_GRID // 2 + 1])
    assert str(MAX_GRID) in info.value.message   # the bound is named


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
    assert (v.offence.kind, v.offence.reason, v.offence.cell) == ("safe_set", "state_set", 1)
    assert v.offence.image == ((F(1, 8), F(3, 8)),) and v.offence.values["cls"] == "c"


# -- refusals and verdicts, pinned exactly ----------------------------------
# The controller checker's refusals and verdicts, pinned exactly.
# 
# Each known-bad input is one edit of a valid controller and is refused
# with its whole rendered message (file, key, value, fix), so a changed
# word, key, bound or truncation shows. Bounds are tested at the bound and
# one past it.

LONG = "x" * 50                       # repr longer than the 40 characters shown
SHOWN = repr(LONG)[:40]
B62 = 1 << 62

# A valid certify controller: 1-D, cells 50..150 of spacing 1/10, two inputs.
BASE = {"format": "certify-controller/1", "node": "G1.odd", "class": "odd",
        "payload_sha256": "ab12", "states": ["x"], "inputs": ["u"],
        "grid": {"eta": ["1/10"], "first": [50], "count": [101]},
        "input_values": [["0"], ["1"]],
        "winning": [[1, 3, [0, 1]], [5, 5, [1]]]}


def edited(path, value):
    """Return BASE with the entry at a key path replaced (or deleted)."""
    data = copy.deepcopy(BASE)
    *head, last = path
    at = data
    for k in head:
        at = at[k]
    if value is DELETE:
        del at[last]
    else:
        at[last] = value
    return data


DELETE = object()


def refusal(data, name="c.json"):
    """Return the FormatError read_controller raises for a dict or text."""
    text = data if isinstance(data, str) else json.dumps(data)
    with pytest.raises(FormatError) as info:
        read_controller(text.encode(), name)
    return info.value


def test_the_base_controller_reads_exactly():
    c = read_controller(json.dumps(BASE).encode(), "c.json")
    assert (c.source, c.node, c.cls, c.payload_sha256) == ("certify", "G1.odd", "odd", "ab12")
    assert c.grid.eta == (F(1, 10),) and c.grid.first == (50,) and c.grid.count == (101,)
    assert c.inputs == ((F(0),), (F(1),))
    assert c.winning == {1: (0, 1), 2: (0, 1), 3: (0, 1), 5: (1,)}


def _m(key, message, value=None, fix=None):
    """Return the rendered message for c.json."""
    text = "c.json: " + (f"key '{key}': " if key else "") + message
    if value is not None:
        text += f" (value: {value})"
    if fix:
        text += f". Fix: {fix}"
    return text


INT = "expected an integer in [{}, {}]"
LIST = "expected a list of at most {} entries"
STR = "expected a string"
RUN = "a winning run is [first cell, last cell, [inputs]]"
SET = "a run allows a non-empty, sorted set of inputs"
KEYS = ("expected exactly the keys ['class', 'format', 'grid', 'input_values', 'inputs', "
        "'node', 'payload_sha256', 'states', 'winning']")
EXACT = 'expected an exact number as a "p/q" string'
EXACT_FIX = 'write rationals as strings such as "4/5"'

# (id, key path, new value, key, message, value shown)
CASES = [
    ("format-long", ["format"], LONG, "format", "not a certify-controller/1 file", SHOWN),
    ("format-missing", ["format"], DELETE, "format", "not a certify-controller/1 file", "None"),
    ("keys-extra", ["extra"], 1, None, KEYS,
     "['class', 'extra', 'format', 'grid', 'input_values', 'inputs', 'node', "
     "'payload_sha256', 'states', 'winning']"),
    ("keys-missing", ["states"], DELETE, None, KEYS,
     "['class', 'format', 'grid', 'input_values', 'inputs', 'node', 'payload_sha256', "
     "'winning']"),
    ("node-int", ["node"], 5, "node", STR, "5"),
    ("node-201", ["node"], "n" * 201, "node", STR, repr("n" * 201)[:40]),
    ("class-list", ["class"], [LONG], "class", STR, repr([LONG])[:40]),
    ("sha-none", ["payload_sha256"], None, "payload_sha256", STR, "None"),
    ("grid-list", ["grid"], [1], "grid", "expected a table", "[1]"),
    ("grid-keys", ["grid", "count"], DELETE, "grid", "grid is {eta, first, count}",
     "['eta', 'first']"),
    ("grid-extra", ["grid", "x"], 1, "grid", "grid is {eta, first, count}",
     "['count', 'eta', 'first', 'x']"),
    ("eta-not-list", ["grid", "eta"], LONG, "grid.eta", LIST.format(8), SHOWN),
    ("eta-dict", ["grid", "eta"], {"1": 1}, "grid.eta", LIST.format(8), "{'1': 1}"),
    ("eta-9", ["grid", "eta"], ["1"] * 9, "grid.eta", LIST.format(8),
     repr(["1"] * 9)[:40]),
    ("eta-true", ["grid", "eta"], [True], "grid.eta", EXACT, "True"),
    ("first-not-list", ["grid", "first"], LONG, "grid.first", LIST.format(8), SHOWN),
    ("first-9", ["grid", "first"], [0] * 9, "grid.first", LIST.format(8), repr([0] * 9)),
    ("first-str", ["grid", "first"], [LONG], "grid.first", INT.format(-B62, B62), SHOWN),
    ("first-low", ["grid", "first"], [-B62 - 1], "grid.first", INT.format(-B62, B62),
     str(-B62 - 1)),
    ("first-high", ["grid", "first"], [B62 + 1], "grid.first", INT.format(-B62, B62),
     str(B62 + 1)),
    ("count-not-list", ["grid", "count"], 3, "grid.count", LIST.format(8), "3"),
    ("count-9", ["grid", "count"], [1] * 9, "grid.count", LIST.format(8), repr([1] * 9)),
    ("count-0", ["grid", "count"], [0], "grid.count", INT.format(1, MAX_GRID), "0"),
    ("count-true", ["grid", "count"], [True], "grid.count", INT.format(1, MAX_GRID), "True"),
    ("count-str", ["grid", "count"], ["3"], "grid.count", INT.format(1, MAX_GRID), "'3'"),
    ("count-high", ["grid", "count"], [MAX_GRID + 1], "grid.count", INT.format(1, MAX_GRID),
     str(MAX_GRID + 1)),
    ("inputs-not-list", ["inputs"], LONG, "inputs", LIST.format(64), SHOWN),
    ("inputs-65", ["inputs"], ["u"] * 65, "inputs", LIST.format(64), repr(["u"] * 65)[:40]),
    ("values-not-list", ["input_values"], LONG, "input_values", LIST.format(MAX_INPUTS),
     SHOWN),
    ("values-row", ["input_values"], [LONG], "input_values", LIST.format(64), SHOWN),
    ("values-bad", ["input_values"], [["1/0"]], "input_values", "zero denominator", "1/0"),
    ("values-none", ["input_values"], [[None]], "input_values", EXACT, "None"),
    ("values-empty", ["input_values"], [], "input_values",
     f"a controller has 1 to {MAX_INPUTS} inputs", None),
    ("values-width", ["input_values"], [["0"], ["1", "2"]], "input_values",
     "input values must be distinct vectors of one length", None),
    ("values-repeat", ["input_values"], [["0"], ["0/3"]], "input_values",
     "input values must be distinct vectors of one length", None),
    ("states-not-list", ["states"], LONG, "states", LIST.format(8), SHOWN),
    ("states-two", ["states"], ["x", "y"], "states", "one grid dimension per state", None),
    ("states-none", ["states"], [], "states", "one grid dimension per state", None),
    ("winning-not-list", ["winning"], LONG, "winning", LIST.format(MAX_GRID), SHOWN),
    ("run-dict", ["winning"], [{"a": 1, "b": 2, "c": 3}], "winning", RUN,
     "{'a': 1, 'b': 2, 'c': 3}"),
    ("run-short", ["winning"], [[1, 2]], "winning", RUN, "[1, 2]"),
    ("run-long", ["winning"], [[1, 2, [0], LONG]], "winning", RUN,
     repr([1, 2, [0], LONG])[:40]),
    ("run-negative", ["winning"], [[-1, 0, [0]]], "winning", INT.format(0, 100), "-1"),
    ("run-past", ["winning"], [[101, 101, [0]]], "winning", INT.format(0, 100), "101"),
    ("run-overlap", ["winning"], [[1, 3, [0]], [3, 4, [0]]], "winning", INT.format(4, 100),
     "3"),
    ("run-back", ["winning"], [[1, 3, [0]], [2, 4, [0]]], "winning", INT.format(4, 100),
     "2"),
    ("run-hi-below", ["winning"], [[5, 4, [0]]], "winning", INT.format(5, 100), "4"),
    ("run-hi-past", ["winning"], [[100, 101, [0]]], "winning", INT.format(100, 100), "101"),
    ("run-hi-str", ["winning"], [[1, LONG, [0]]], "winning", INT.format(1, 100), SHOWN),
    ("run-inputs-not-list", ["winning"], [[1, 1, LONG]], "winning", LIST.format(2), SHOWN),
    ("run-inputs-3", ["winning"], [[1, 1, [0, 1, 1]]], "winning", LIST.format(2),
     "[0, 1, 1]"),
    ("run-input-past", ["winning"], [[1, 1, [2]]], "winning", INT.format(0, 1), "2"),
    ("run-input-negative", ["winning"], [[1, 1, [-1]]], "winning", INT.format(0, 1), "-1"),
    ("run-empty", ["winning"], [[1, 1, []]], "winning", SET, "[1, 1, []]"),
    ("run-unsorted", ["winning"], [[1, 1, [1, 0]]], "winning", SET, "[1, 1, [1, 0]]"),
    ("run-repeat", ["winning"], [[1, 1, [1, 1]]], "winning", SET, "[1, 1, [1, 1]]"),
    ("run-empty-long", ["winning"], [[10, 99, []]], "winning", SET,
     "[10, 99, []]"),
]


@pytest.mark.parametrize("path, value, key, message, shown",
                         [c[1:] for c in CASES], ids=[c[0] for c in CASES])
def test_a_bad_field_is_refused_naming_key_and_value(path, value, key, message, shown):
    err = refusal(edited(path, value))
    fix = EXACT_FIX if message == EXACT else None
    value = err.value[:SHOWN_CHARS] if isinstance(err.value, str) else err.value   # as shown
    value = None if value is None else str(value)
    assert (err.file, err.key, err.message, value) == ("c.json", key, message, shown)
    assert str(err) == _m(key, message, shown, fix)


def test_bounds_at_the_limit_are_accepted():
    ok = [(["node"], "n" * 200), (["class"], ""), (["grid", "first"], [-B62]),
          (["grid", "first"], [B62]), (["grid", "count"], [6]),
          (["winning"], [[0, 0, [0]], [100, 100, [0, 1]]]), (["winning"], []),
          (["input_values"], [["7"], ["8"]])]
    for path, value in ok:
        c = read_controller(json.dumps(edited(path, value)).encode())
        assert c.source == "certify"
    tiny = edited(["grid", "count"], [1])
    tiny["winning"] = [[0, 0, [1]]]
    assert read_controller(json.dumps(tiny).encode()).winning == {0: (1,)}
    c = read_controller(json.dumps(edited(["winning"], [[0, 0, [0]], [1, 100, [1]]])).encode())
    assert sorted(c.winning) == list(range(101)) and c.winning[0] == (0,)
    # One input, and 64 input components.
    one = edited(["input_values"], [["3/7"]])
    one["winning"] = [[4, 4, [0]]]
    c = read_controller(json.dumps(one).encode())
    assert c.inputs == ((F(3, 7),),) and c.winning == {4: (0,)}
    wide = edited(["inputs"], [f"u{k}" for k in range(64)])
    wide["input_values"] = [[str(k) for k in range(64)], ["0"] * 64]
    c = read_controller(json.dumps(wide).encode())
    assert c.inputs[0] == tuple(F(k) for k in range(64))
    # 64 + 1 components is refused at the row, before the widths are compared.
    wide["input_values"][0].append("0")
    err = refusal(wide)
    assert (err.key, err.message) == ("input_values", LIST.format(64))


def test_the_largest_alphabet_is_accepted_and_one_more_refused():
    data = edited(["input_values"], [[str(k)] for k in range(MAX_INPUTS)])
    data["winning"] = [[0, 0, [MAX_INPUTS - 1]]]
    c = read_controller(json.dumps(data).encode())
    assert len(c.inputs) == MAX_INPUTS and c.winning == {0: (MAX_INPUTS - 1,)}
    data["input_values"].append(["-1"])
    err = refusal(data)
    assert (err.key, err.message) == ("input_values", LIST.format(MAX_INPUTS))


LONG_FLOAT = "0.123456789012345678901234567890123"


@pytest.mark.parametrize("literal, shown, says", [
    (LONG_FLOAT, LONG_FLOAT[:40], "JSON floats are"), ("NaN", "NaN", "NaN or Infinity is"),
    ("-Infinity", "-Infinity", "NaN or Infinity is"), ("1e5", "1e5", "JSON floats are")])
def test_floats_are_refused_with_the_literal(literal, shown, says):
    text = json.dumps(BASE).replace('"1/10"', literal)
    err = refusal(text)
    assert (err.key, err.value) == (None, shown)
    assert str(err) == (f"c.json: controller JSON: {says} refused (value: {shown}). "
                        'Fix: write exact numbers as "p/q" strings')


def test_unreadable_json_is_refused():
    err = refusal('{"a": ' + "[" * 100_000)
    assert str(err) == "c.json: controller JSON nests deeper than 32 levels"
    err = refusal('{"format": }')
    assert str(err) == "c.json: controller JSON is not JSON: Expecting value at line 1 column 12"
    err = refusal('{"format": "x", "format": "y"}')       # a duplicate key is refused
    assert str(err) == ("c.json: controller JSON: duplicate key in JSON object (value: format). "
                        "Fix: write each key once")


def test_a_top_level_non_object_names_itself():
    with pytest.raises(FormatError) as info:
        parse_certify(b"[1, 2]")
    assert (info.value.key, info.value.value) == ("format", "[1, 2]")
    assert str(info.value) == "key 'format': not a certify-controller/1 file (value: [1, 2])"
    with pytest.raises(FormatError) as info:
        parse_certify(json.dumps([LONG]).encode())
    assert info.value.value[:SHOWN_CHARS] == repr([LONG])[:40]   # render cuts it


def test_many_unknown_keys_show_twelve():
    data = dict(BASE, **{f"k{i}": 0 for i in range(6)})
    err = refusal(data)
    assert err.value == sorted(data)[:12] and len(err.value) == 12


# -- SCOTS v0.2 --------------------------------------------------------------

def _grid_lines(eta, lower, upper):
    out = ["#TYPE:UNIFORMGRID", "#MEMBER:DIM", str(len(eta))]
    for tag, values in (("ETA", eta), ("LOWER_LEFT", lower), ("UPPER_RIGHT", upper)):
        out += [f"#VECTOR:{tag}", f"#BEGIN:{len(values)}"] + list(values) + ["#END"]
    return out


def scots_lines(eta=("0.5",), lower=("1",), upper=("3",), ueta=("1",), ulower=("0",),
                uupper=("2",), rows=("0 0 1", "2 2", "4"), begin="#BEGIN:5 3"):
    """Return the lines of a small SCOTS file: cells 2..6 of 1/2, inputs 0, 1, 2."""
    return (["#SCOTS:v0.2", "#TYPE:STATICCONTROLLER", "#SCOTS:STATE_SPACE"]
            + _grid_lines(eta, lower, upper) + ["#SCOTS:INPUT_SPACE"]
            + _grid_lines(ueta, ulower, uupper)
            + ["#TYPE:WINNINGDOMAIN", "#SCOTS:i (state) j_0 ... j_n (valid inputs)",
               "#MATRIX:DATA", begin] + list(rows) + ["#END"])


def scots_refusal(lines):
    text = "\n".join(lines) + "\n"
    with pytest.raises(FormatError) as info:
        read_controller(text.encode(), "c.scs")
    return str(info.value)


def test_a_small_scots_file_reads_exactly():
    c = read_controller(("\n".join(scots_lines()) + "\n").encode(), "c.scs")
    assert (c.source, c.node, c.cls, c.payload_sha256) == ("scots", None, None, None)
    assert c.grid.eta == (F(1, 2),) and c.grid.first == (2,) and c.grid.count == (5,)
    assert c.inputs == ((F(0),), (F(1),), (F(2),))
    assert c.winning == {0: (0, 1), 2: (2,)}       # state 4 allows nothing: not winning


def test_scots_in_two_dimensions_with_comments_and_blank_lines():
    lines = scots_lines(eta=("0.25", "1"), lower=("-0.5", "2"), upper=("0.5", "3"),
                        ueta=("0.5", "1"), ulower=("0", "-1"), uupper=("0.5", "-1"),
                        rows=("5 1 0", "0 1"), begin="#BEGIN:10 2")
    at = lines.index("#MATRIX:DATA")
    lines[at:at] = ["#SCOTS:another comment", "", "   "]
    c = read_controller(("\n".join(lines) + "\n").encode())
    assert c.grid.first == (-2, 2) and c.grid.count == (5, 2)
    assert c.inputs == ((F(0), F(-1)), (F(1, 2), F(-1)))
    assert c.winning == {5: (0, 1), 0: (1,)}
    assert c.grid.point(5) == (F(-1, 2), F(3)) and c.grid.unravel(9) == (2, 3)


# (id, line index, new text or None to delete, whole message)
SCOTS_CASES = [
    ("header", 0, "#SCOTS:v0.3", "c.scs: line 1: expected '#SCOTS:v0.2' (value: #SCOTS:v0.3)"),
    ("type", 1, "#TYPE:X" + "y" * 50,
     f"c.scs: line 2: expected '#TYPE:STATICCONTROLLER' (value: {('#TYPE:X' + 'y' * 50)[:40]})"),
    ("state-space", 2, "#SCOTS:STATE", "c.scs: line 3: expected '#SCOTS:STATE_SPACE' "
     "(value: #SCOTS:STATE)"),
    ("grid-type", 3, "#TYPE:GRID", "c.scs: line 4: expected '#TYPE:UNIFORMGRID' "
     "(value: #TYPE:GRID)"),
    ("dim-tag", 4, "#MEMBER:DIMS", "c.scs: line 5: expected '#MEMBER:DIM' (value: #MEMBER:DIMS)"),
    ("dim-0", 5, "0", "c.scs: line 6: state space dimension must be 1..8 (value: 0)"),
    ("dim-9", 5, "9", "c.scs: line 6: state space dimension must be 1..8 (value: 9)"),
    ("dim-long", 5, "1" * 30, f"c.scs: line 6: state space dimension must be 1..8 "
     f"(value: {'1' * 20})"),
    ("dim-2", 5, "2", "c.scs: state space: ETA, LOWER_LEFT and UPPER_RIGHT need 2 entries"),
    ("eta-tag", 6, "#VECTOR:ETAS", "c.scs: line 7: expected '#VECTOR:ETA' (value: #VECTOR:ETAS)"),
    ("begin", 7, "#BEGIN:x", "c.scs: line 8: expected #BEGIN:n after #VECTOR:ETA "
     "(value: #BEGIN:x)"),
    ("begin-3-digits", 7, "#BEGIN:100", "c.scs: line 8: expected #BEGIN:n after #VECTOR:ETA "
     "(value: #BEGIN:100)"),
    ("begin-long", 7, "#BEGIN:" + "z" * 50, "c.scs: line 8: expected #BEGIN:n after "
     f"#VECTOR:ETA (value: {('#BEGIN:' + 'z' * 50)[:40]})"),
    ("number", 8, "one", "c.scs: not a decimal number (value: one)"),
    ("end", 9, "#ENDS", "c.scs: line 10: expected '#END' (value: #ENDS)"),
    ("eta-0", 8, "0", "c.scs: state space: grid spacing must be positive (value: 0)"),
    ("eta-negative", 8, "-0.5", "c.scs: state space: grid spacing must be positive "
     "(value: -1/2)"),
    ("lower-off-grid", 12, "1.25", "c.scs: state space: LOWER_LEFT is not a grid point (a "
     "multiple of ETA) as a double (value: 1.25). Fix: the nearest grid point is 2·1/2 = 1"),
    ("upper-off-grid", 16, "2.75", "c.scs: state space: UPPER_RIGHT is not a grid point (a "
     "multiple of ETA) as a double (value: 2.75). Fix: the nearest grid point is 6·1/2 = 3"),
    ("empty", 16, "0.5", "c.scs: state space: empty or too large grid (value: 1..0.5)"),
    ("input-space", 18, "#SCOTS:INPUT", "c.scs: line 19: expected '#SCOTS:INPUT_SPACE' "
     "(value: #SCOTS:INPUT)"),
    ("input-dim", 21, "9", "c.scs: line 22: input space dimension must be 1..8 (value: 9)"),
    ("input-eta", 24, "-1", "c.scs: input space: grid spacing must be positive (value: -1)"),
    ("winning-tag", 34, "#TYPE:WINNING", "c.scs: line 35: expected '#TYPE:WINNINGDOMAIN' "
     "(value: #TYPE:WINNING)"),
    ("matrix", 36, "#MATRIX:DAT", "c.scs: line 37: expected '#MATRIX:DATA' "
     "(value: #MATRIX:DAT)"),
    ("matrix-long", 36, "#MATRIX:" + "q" * 50, "c.scs: line 37: expected '#MATRIX:DATA' "
     f"(value: {('#MATRIX:' + 'q' * 50)[:40]})"),
    ("n-m", 37, "#BEGIN:5 4", "c.scs: line 38: expected #BEGIN:5 3 (grid points and inputs) "
     "(value: #BEGIN:5 4)"),
    ("n-m-n", 37, "#BEGIN:6 3", "c.scs: line 38: expected #BEGIN:5 3 (grid points and inputs) "
     "(value: #BEGIN:6 3)"),
    ("n-m-form", 37, "#BEGIN:5,3", "c.scs: line 38: expected #BEGIN:5 3 (grid points and "
     "inputs) (value: #BEGIN:5,3)"),
    ("row-text", 38, "0 a", "c.scs: line 39: expected 'state input input ...' indices "
     "(value: 0 a)"),
    ("row-negative", 38, "0 -1", "c.scs: line 39: expected 'state input input ...' indices "
     "(value: 0 -1)"),
    ("row-too-many", 38, "0 0 1 2 0", "c.scs: line 39: expected 'state input input ...' "
     "indices (value: 0 0 1 2 0)"),
    ("row-ten-digits", 38, "0 0123456789", "c.scs: line 39: expected 'state input input ...' "
     "indices (value: 0 0123456789)"),
    ("row-state-past", 38, "5 0", "c.scs: line 39: state index out of range, repeated, or bad "
     "inputs (value: 5 0)"),
    ("row-repeated", 39, "0 2", "c.scs: line 40: state index out of range, repeated, or bad "
     "inputs (value: 0 2)"),
    ("row-input-past", 38, "0 3", "c.scs: line 39: state index out of range, repeated, or bad "
     "inputs (value: 0 3)"),
    ("row-input-twice", 38, "0 1 1", "c.scs: line 39: state index out of range, repeated, or "
     "bad inputs (value: 0 1 1)"),
    ("row-long", 38, "0 " + "1 " * 30, "c.scs: line 39: expected 'state input input ...' "
     f"indices (value: {('0 ' + '1 ' * 30).strip()[:40]})"),
    ("after-end", 41, "#END\nmore", "c.scs: line 43: unexpected text after #END (value: more)"),
    ("after-end-long", 41, "#END\n" + "m" * 50,
     f"c.scs: line 43: unexpected text after #END (value: {'m' * 40})"),
]


@pytest.mark.parametrize("at, text, message", [c[1:] for c in SCOTS_CASES],
                         ids=[c[0] for c in SCOTS_CASES])
def test_a_bad_scots_line_is_refused_with_its_line_number(at, text, message):
    lines = scots_lines()
    lines[at:at + 1] = text.split("\n")
    assert scots_refusal(lines) == message


@pytest.mark.parametrize("cut, what", [
    (1, "'#TYPE:STATICCONTROLLER'"), (5, "the dimension"), (7, "#BEGIN:n"), (8, "a number"),
    (9, "'#END'"), (36, "#MATRIX:DATA"), (37, "#BEGIN:N M"), (38, "#END"), (40, "#END"),
    (41, "#END")])
def test_a_truncated_scots_file_names_what_it_expected(cut, what):
    assert scots_refusal(scots_lines()[:cut]) == (f"c.scs: unexpected end of file, "
                                                  f"expected {what.strip(chr(39))}")


def test_scots_line_numbers_count_blank_lines():
    lines = scots_lines()
    lines[1:1] = ["", "  "]
    lines[4] = "#SCOTS:STATE"
    assert scots_refusal(lines) == ("c.scs: line 5: expected '#SCOTS:STATE_SPACE' "
                                    "(value: #SCOTS:STATE)")


def test_scots_grid_bounds():
    # 8 dimensions are accepted, the grid point snap allows doubles' error only.
    lines = scots_lines(eta=("1",) * 8, lower=("0",) * 8, upper=("1",) * 7 + ("0",),
                        rows=("0 0",), begin="#BEGIN:128 3")
    c = read_controller(("\n".join(lines) + "\n").encode())
    assert c.grid.count == (2,) * 7 + (1,) and c.winning == {0: (0,)}
    # Judged as written: 2^-20 off a grid point was snapped once; now refused (both ends).
    tiny = "9.5367431640625e-07"      # 2^-20
    lines = scots_lines(eta=("1",), lower=(tiny,), upper=("4",), begin="#BEGIN:5 3")
    assert scots_refusal(lines) == ("c.scs: state space: LOWER_LEFT is not a grid point (a "
                                    f"multiple of ETA) as a double (value: {tiny}). Fix: the "
                                    "nearest grid point is 0·1 = 0")
    lines = scots_lines(eta=("1",), lower=("0",), upper=(tiny,), rows=(), begin="#BEGIN:1 3")
    assert "UPPER_RIGHT is not a grid point" in scots_refusal(lines)
    # MAX_GRID points in one dimension: accepted; one more: refused.
    lines = scots_lines(eta=("1",), lower=("0",), upper=(str(MAX_GRID - 1),), rows=(),
                        begin=f"#BEGIN:{MAX_GRID} 3")
    c = read_controller(("\n".join(lines) + "\n").encode())
    assert c.grid.count == (MAX_GRID,) and c.winning == {}
    lines = scots_lines(eta=("1",), lower=("0",), upper=(str(MAX_GRID),), rows=(),
                        begin=f"#BEGIN:{MAX_GRID + 1} 3")
    assert scots_refusal(lines) == (f"c.scs: state space: empty or too large grid "
                                    f"(value: 0..{MAX_GRID})")
    # A one-point grid: first == last.
    lines = scots_lines(upper=("1",), rows=("0 1",), begin="#BEGIN:1 3")
    assert read_controller(("\n".join(lines) + "\n").encode()).grid.count == (1,)


def test_scots_input_alphabet_bound():
    lines = scots_lines(uupper=(str(MAX_INPUTS - 1),), rows=(f"0 {MAX_INPUTS - 1}",),
                        begin=f"#BEGIN:5 {MAX_INPUTS}")
    c = read_controller(("\n".join(lines) + "\n").encode())
    assert len(c.inputs) == MAX_INPUTS and c.winning == {0: (MAX_INPUTS - 1,)}
    lines = scots_lines(uupper=(str(MAX_INPUTS),), begin=f"#BEGIN:5 {MAX_INPUTS + 1}")
    assert scots_refusal(lines) == f"c.scs: more than {MAX_INPUTS} inputs (value: 4097)"


def test_neither_format_is_refused():
    err = refusal("SCOTS\n")
    assert str(err) == ("c.json: neither a certify controller (JSON) nor a SCOTS v0.2 file. "
                        "Fix: give a file written by certify synthesize or SCOTS v0.2")
    with pytest.raises(FormatError) as info:
        read_controller(b"\xff{}", "c.json")
    assert info.value.message.startswith("neither a certify controller")
    with pytest.raises(FormatError) as info:
        read_controller(b'{"\xff": 1}', "c.json")
    assert str(info.value) == "c.json: controller JSON is not UTF-8 text (byte 2)"


class _Sized:
    """Stand in for a file of a given length, cheaply."""

    def __init__(self, n):
        self.n = n

    def __len__(self):
        return self.n

    def decode(self, encoding):
        return "x"


def test_the_file_size_bound():
    assert MAX_BYTES == 256 << 20
    with pytest.raises(FormatError) as info:
        read_controller(_Sized(MAX_BYTES + 1), "big.json")
    assert str(info.value) == f"big.json: controller file larger than {MAX_BYTES} bytes"



# -- the exact check -----------------------------------------------------------


GAINS = {g: "r" for g in ("psi_lower", "psi_upper", "kappa", "rho_w", "rho_u", "gamma_hat",
                          "ell")}


def network(dynamics=None, safe=None, state_set=None, input_set=None, states=("x",),
            output="x", internal=("w",), offsets=(1,), name="c"):
    """Return a one-class network; by default x⁺ = x/2 + w/4 + 1/2 + u, x, w ∈ [0, 4]."""
    safe = safe or {s: ["0", "4"] for s in states}
    cls = {"states": list(states), "inputs": ["u"], "internal": list(internal),
           "outputs": ["y"], "dynamics": dynamics or {"x": "1/2*x + 1/4*w + 1/2 + u"},
           "output_map": {"y": output}, "state_set": state_set or safe,
           "input_set": input_set or {"u": {"set": ["0", "1"]}}, "safe_set": safe,
           "lyapunov": "inf_norm", "gains": GAINS}
    return load_network({"classes": {name: cls},
                         "subnetworks": {"G": {"period": 1, "residues": [name],
                                               "offsets": {name: list(offsets)}}}})


NODE = "G.c"
HALF = {NODE: {"eta_x": "1/2"}}


def ctrl(winning, eta=(F(1, 2),), first=(1,), count=(7,), inputs=((F(0),), (F(1),)),
         node=None, cls=None):
    return Controller("certify", node, cls, None, Grid(tuple(eta), tuple(first), tuple(count)),
                      tuple(inputs), dict(winning))


ALL0 = {i: (0,) for i in range(7)}      # cells 1/2 .. 7/2, each allowing u = 0


def test_the_default_controller_is_safe_with_exact_counts():
    v = check_controller(network(), NODE, HALF, ctrl(ALL0))
    assert v.safe and (v.node, v.cells, v.pairs) == (NODE, 7, 7)
    both = {**ALL0, 0: (0, 1), 1: (0, 1)}
    v = check_controller(network(), NODE, HALF, ctrl(both))
    assert v.safe and (v.cells, v.pairs) == (7, 9)


def test_the_internal_box_and_images_are_exact():
    net = network()
    q = net.quotient()
    assert internal_box(q, NODE) == ((F(0), F(4)),)
    cls = q.nodes[NODE].cls
    # x ∈ [1/4, 3/4], w ∈ [0, 4], u = 1: [1/8 + 3/2, 3/8 + 5/2].
    assert image_box(cls, ((F(1, 4), F(3, 4)),), (F(1),), ((F(0), F(4)),)) == \
        ((F(13, 8), F(23, 8)),)
    # A negative coefficient swaps the ends, of x and of w.
    neg = network({"x": "2 - 1/2*x - 1/4*w + u"}).quotient().nodes[NODE].cls
    assert image_box(neg, ((F(1, 4), F(3, 4)),), (F(0),), ((F(0), F(4)),)) == \
        ((F(2) - F(3, 8) - 1, F(2) - F(1, 8)),)
    # Non-affine f: the interval enclosure.
    sq = network({"x": "x*x/4 + w/8 + u"}).quotient().nodes[NODE].cls
    assert image_box(sq, ((F(1), F(2)),), (F(1),), ((F(0), F(4)),)) == ((F(5, 4), F(5, 2)),)
    # Two sources feeding one slot: the hull of their output ranges.
    two = network(output="x/2 + 1", offsets=(1, 2), internal=("w1", "w2"),
                  dynamics={"x": "1/2*x + 1/8*w1 + 1/8*w2"})
    assert internal_box(two.quotient(), NODE) == ((F(1), F(3)), (F(1), F(3)))
    neg_out = network(output="4 - x")
    assert internal_box(neg_out.quotient(), NODE) == ((F(0), F(4)),)
    sq_out = network(output="x*x", safe={"x": ["1", "2"]})
    assert internal_box(sq_out.quotient(), NODE) == ((F(1), F(4)),)


def offence(v):
    assert not v.safe
    return v.offence


def test_wrong_node_class_and_parameters_are_named():
    net = network()
    o = offence(check_controller(net, "G.x", HALF, ctrl(ALL0)))
    assert o.reason == "unknown_node"
    assert (o.kind, offence_text(o)) == ("node", "the network has no node 'G.x'")
    o = offence(check_controller(net, NODE, HALF, ctrl(ALL0, node="G.d")))
    assert (o.reason, o.values["found"]) == ("other_node", "G.d")
    assert (o.kind, offence_text(o)) == ("node", "the controller is for G.d, not node G.c (class c)")
    assert check_controller(net, NODE, HALF, ctrl(ALL0, node=NODE, cls="c")).safe
    o = offence(check_controller(net, NODE, HALF, ctrl(ALL0, cls="k")))
    assert o.reason == "other_class"
    assert (o.kind, offence_text(o)) == ("class", "the controller is for class k, not node G.c (class c)")
    for classes in ({}, {NODE: "1/2"}, {"G.d": {"eta_x": "1/2"}}):
        v = check_controller(net, NODE, classes, ctrl(ALL0))
        assert (v.node, v.cells, v.pairs) == (NODE, 7, 0)
        o = offence(v)
        assert o.reason == "no_parameters"
        assert (o.kind, offence_text(o)) == ("node", "the certificate has no parameters for node G.c (class c)")
    with pytest.raises(FormatError) as info:
        check_controller(net, NODE, {NODE: {"eta_x": 0.5}}, ctrl(ALL0))
    assert info.value.key == "parameters.G.c.eta_x"
    o = offence(check_controller(net, NODE, HALF, ctrl({}, eta=(F(1, 2),) * 2, first=(1, 1),
                                                       count=(7, 7))))
    assert (o.reason, o.values["found"], o.values["need"]) == ("dimensions", 2, 1)
    assert (o.kind, offence_text(o)) == ("class", "the controller has 2 state dimensions, "
                                            "class c has 1")
    o = offence(check_controller(net, NODE, HALF, ctrl(ALL0, inputs=((F(0),), (F(0), F(1))))))
    assert o.reason == "input_width"
    assert (o.kind, offence_text(o)) == ("class", "the controller's inputs do not have the 1 "
                                            "components of class c")
    assert offence_json(o) == {"kind": "class", "message": offence_text(o), "cell": None, "point": None,
                           "input": None, "image": None, "reaches": None, "equation": None}


def test_a_grid_coarser_than_eta_x_is_named_at_its_first_cell():
    net = network()
    assert check_controller(net, NODE, HALF, ctrl(ALL0)).safe            # η = η^x: fine
    o = offence(check_controller(net, NODE, {NODE: {"eta_x": "49/100"}}, ctrl(ALL0)))
    assert (o.kind, o.cell, o.point) == ("grid", 0, (F(1, 2),))
    assert (o.reason, o.values["eta"], o.values["dimension"]) == ("coarse", F(1, 2), "x")
    assert offence_text(o) == ("cell 0 at (1/2): grid spacing 1/2 in dimension x is coarser than "
                         "the certificate's eta_x = 49/100 for node G.c (class c) (19)")
    o = offence(check_controller(net, NODE, {NODE: {"eta_x": "1/3"}},
                                 ctrl({3: (0,), 5: (0,)})))
    assert o.reason == "coarse"
    assert o.cell == 3 and offence_text(o).startswith("cell 3 at (2): grid spacing 1/2")
    o = offence(check_controller(net, NODE, {NODE: {"eta_x": "1/3"}}, ctrl({})))
    assert (o.cell, o.point) == (None, None)
    assert o.reason == "coarse"
    assert offence_text(o) == ("grid spacing 1/2 in dimension x is coarser than the certificate's "
                         "eta_x = 1/3 for node G.c (class c) (19)")
    # In two dimensions the coarse one is named.
    net2 = network({"x": "1/2*x + 1/4*w + 1/2 + u", "z": "1/2*z + 1"}, states=("x", "z"))
    c2 = ctrl({}, eta=(F(1, 4), F(1, 2)), first=(1, 1), count=(7, 7))
    o = offence(check_controller(net2, NODE, {NODE: {"eta_x": "1/4"}}, c2))
    assert o.reason == "coarse"
    assert offence_text(o).startswith("grid spacing 1/2 in dimension z is coarser")


def test_an_inadmissible_input_is_named_only_where_used():
    net = network()
    bad = ((F(0),), (F(1, 2),))
    assert check_controller(net, NODE, HALF, ctrl(ALL0, inputs=bad)).safe     # never allowed
    o = offence(check_controller(net, NODE, HALF, ctrl({**ALL0, 4: (0, 1), 2: (1,)},
                                                        inputs=bad)))
    assert (o.kind, o.cell, o.point, o.input) == ("input", 2, (F(3, 2),), (F(1, 2),))
    assert o.reason == "input_set"
    assert offence_text(o) == ("cell 2 at (3/2) allows input (1/2), which is outside the input set "
                         "of class c")
    assert offence_json(o)["input"] == ["1/2"] and offence_json(o)["equation"] is None
    # A box input set: its ends are admissible, beyond them not.
    boxed = network(input_set={"u": ["0", "1"]})
    assert check_controller(boxed, NODE, HALF, ctrl(ALL0)).safe
    for u in (F(-1, 10), F(11, 10)):
        o = offence(check_controller(boxed, NODE, HALF,
                                     ctrl({0: (1,)}, inputs=((F(0),), (u,)))))
        assert (o.kind, o.input) == ("input", (u,))
    inside = ctrl({0: (0, 1)}, inputs=((F(0),), (F(1, 10),)))
    o = offence(check_controller(boxed, NODE, HALF, inside))   # 1/10 is admissible
    assert (o.kind, o.cell, o.input, o.reaches) == ("image", 0, (F(0),), 1)


def test_a_cell_outside_the_safe_or_state_set_is_named():
    net = network(safe={"x": ["1/4", "15/4"]}, state_set={"x": ["0", "4"]})
    assert check_controller(net, NODE, HALF, ctrl(ALL0)).safe   # the cells touch the faces
    tight = network(safe={"x": ["1/4", "7/2"]}, state_set={"x": ["0", "4"]})
    o = offence(check_controller(tight, NODE, HALF, ctrl(ALL0)))
    assert (o.kind, o.cell, o.point) == ("safe_set", 6, (F(7, 2),))
    assert o.image == ((F(13, 4), F(15, 4)),)
    assert o.reason == "safe_set"
    assert offence_text(o) == "cell 6 at (7/2) is [(13/4), (15/4)], not inside the safe set of node G.c (class c)"
    assert offence_json(o)["equation"] == "Def. safety controller"
    assert offence_json(o)["image"] == [["13/4", "15/4"]]
    low = network(safe={"x": ["1/2", "4"]}, state_set={"x": ["0", "4"]})
    o = offence(check_controller(low, NODE, HALF, ctrl(ALL0)))
    assert (o.kind, o.cell) == ("safe_set", 0)
    assert o.reason == "safe_set"
    assert offence_text(o) == "cell 0 at (1/2) is [(1/4), (3/4)], not inside the safe set of node G.c (class c)"
    # Safe set wider than the state set (the spec's promise broken): refused all the same.
    wide = network(safe={"x": ["0", "4"]}, state_set={"x": ["1/2", "7/2"]})
    for cells, at in (({1: (0,), 0: (0,)}, 0), ({6: (0,)}, 6)):
        o = offence(check_controller(wide, NODE, HALF, ctrl(cells)))
        assert (o.kind, o.cell, o.image) == ("safe_set", at, ctrl({}).grid.cell(at))
        assert o.reason == "state_set"
        assert offence_text(o) == (f"cell {at} at ({F(at + 1, 2)}) is not inside the state set "
                             "of class c")


def test_an_image_outside_the_grid_is_named():
    o = offence(check_controller(network(), NODE, HALF, ctrl({**ALL0, 6: (0, 1)})))
    assert (o.kind, o.cell, o.point, o.input, o.reaches) == \
        ("image", 6, (F(7, 2),), (F(1),), "outside the grid")
    assert o.image == ((F(25, 8), F(35, 8)),)
    assert o.reason == "outside_grid"
    assert offence_text(o) == ("cell 6 at (7/2) with input (1) reaches [(25/8), (35/8)], "
                         "outside the grid")
    j = offence_json(o)
    assert (j["image"], j["reaches"], j["point"], j["equation"]) == \
        ([["25/8", "35/8"]], "outside the grid", ["7/2"], "Def. safety controller")
    down = network({"x": "x - 1/2 + u"})
    o = offence(check_controller(down, NODE, HALF, ctrl(ALL0)))
    assert (o.cell, o.reaches, o.image) == (0, "outside the grid", ((F(-1, 4), F(1, 4)),))


def test_a_hole_is_named_by_the_first_cell_reaching_it():
    holed = {i: js for i, js in ALL0.items() if i != 3}
    v = check_controller(network(), NODE, HALF, ctrl(holed))
    o = offence(v)
    assert (v.cells, v.pairs) == (6, 0)
    assert (o.kind, o.cell, o.input, o.reaches) == ("image", 0, (F(0),), 3)
    assert o.reason == "not_winning"
    assert offence_text(o) == ("cell 0 at (1/2) with input (0) reaches [(5/8), (15/8)], which meets "
                         "cell 3 at (2), not winning")
    assert offence_json(o)["reaches"] == 3 and offence_json(o)["cell"] == 0
    # Two holes: the lower one is named.
    o = offence(check_controller(network(), NODE, HALF,
                                 ctrl({i: js for i, js in ALL0.items() if i not in (2, 3)})))
    assert (o.cell, o.reaches) == (0, 2)
    o = offence(check_controller(network(), NODE, HALF,
                                 ctrl({i: js for i, js in ALL0.items() if i not in (1, 3)})))
    assert (o.cell, o.reaches) == (0, 1)


BOX = {"u": ["0", "1"]}
# Cells 5/2, 3, 7/2 (indices 4, 5, 6): input j takes cell 4 + j to the same image.
FACE_LO = ((F(5, 8),), (F(3, 8),), (F(1, 8),))      # image [9/4, 7/2]: lower face of 5/2
FACE_HI = ((F(7, 8),), (F(5, 8),), (F(3, 8),))      # image [5/2, 15/4]: top face of the grid


def test_an_image_on_a_cell_face_does_not_need_the_cell_beyond():
    net = network(input_set=BOX)
    for inputs, image in ((FACE_LO, (F(9, 4), F(7, 2))), (FACE_HI, (F(5, 2), F(15, 4)))):
        c = ctrl({4: (0,), 5: (1,), 6: (2,)}, inputs=inputs)
        v = check_controller(net, NODE, HALF, c)
        assert v.safe and (v.cells, v.pairs) == (3, 3)
        assert image_box(net.quotient().nodes[NODE].cls, c.grid.cell(6), inputs[2],
                         ((F(0), F(4)),)) == (image,)
    # Just past the face, the cell beyond is needed.
    c = ctrl({4: (0,), 5: (1,), 6: (2,)}, inputs=((F(5, 8),), (F(3, 8),), (F(1, 9),)))
    o = offence(check_controller(net, NODE, HALF, c))
    assert (o.cell, o.reaches) == (6, 3)
    c = ctrl({4: (0,), 5: (1,), 6: (2,)}, inputs=((F(7, 8),), (F(5, 8),), (F(2, 5),)))
    o = offence(check_controller(net, NODE, HALF, c))
    assert (o.cell, o.reaches) == (6, "outside the grid")


def test_a_flat_image_on_a_face_needs_both_cells():
    net = network({"x": "9/4 + u"})
    assert check_controller(net, NODE, HALF, ctrl({3: (0,), 4: (0,)})).safe
    for alone, other in ((4, 3), (3, 4)):
        o = offence(check_controller(net, NODE, HALF, ctrl({alone: (0,)})))
        assert (o.cell, o.reaches, o.image) == (alone, other, ((F(9, 4), F(9, 4)),))
    # Flat inside a cell: that cell only.
    net = network({"x": "2 + u"})
    assert check_controller(net, NODE, HALF, ctrl({3: (0,)})).safe


def test_f_that_cannot_be_enclosed_is_named():
    net = network({"x": "1/(x - 1) + 2 + u"}, safe={"x": ["0", "4"]})
    o = offence(check_controller(net, NODE, HALF, ctrl({1: (1,), 2: (0,)})))
    assert (o.kind, o.cell, o.point, o.input) == ("image", 1, (F(1),), (F(1),))
    assert o.reason == "unbounded"
    assert offence_text(o) == "cell 1: f cannot be enclosed (a divisor may be 0)"
    assert offence_json(o)["equation"] == "Def. safety controller"


def test_an_empty_domain_is_safe():
    # (the command notes it: test_cli_notes_another_certificate_and_an_empty_domain)
    v = check_controller(network(), NODE, HALF, ctrl({}))
    assert v.safe and (v.cells, v.pairs) == (0, 0)


# -- grids, numbers, the winning segments -------------------------------------


DIMS = "a grid needs 1 to 8 dimensions, equal in eta, first, count"


@pytest.mark.parametrize("grid, key, message, shown", [
    ({"eta": [], "first": [], "count": []}, "grid", DIMS, None),
    ({"eta": ["1"], "first": [0, 0], "count": [1]}, "grid", DIMS, None),
    ({"eta": ["1"], "first": [0], "count": [1, 1]}, "grid", DIMS, None),
    ({"eta": ["1", "1"], "first": [0], "count": [1, 1]}, "grid", DIMS, None),
    ({"eta": ["0"], "first": [0], "count": [1]}, "grid.eta", "grid spacing must be positive",
     "['0']"),
    ({"eta": ["1", "-1/2"], "first": [0, 0], "count": [1, 1]}, "grid.eta",
     "grid spacing must be positive", "['1', '-1/2']"),
    ({"eta": ["1", "1"], "first": [0, 0], "count": [MAX_GRID, 2]}, "grid.count",
     f"a grid has 1 to {MAX_GRID} points", f"[{MAX_GRID}, 2]"),
    ({"eta": ["1", "1"], "first": [0, 0], "count": [2, MAX_GRID // 2 + 1]}, "grid.count",
     f"a grid has 1 to {MAX_GRID} points", f"[2, {MAX_GRID // 2 + 1}]"),
])
def test_a_bad_grid_is_refused(grid, key, message, shown):
    data = edited(["grid"], grid)
    data["states"] = ["x"] * len(grid["eta"])
    data["winning"] = []
    err = refusal(data)
    value = None if err.value is None else str(err.value)
    assert (err.key, err.message, value) == (key, message, shown)


def test_grid_size_bounds_at_the_limit():
    def read(count):
        data = edited(["grid"], {"eta": ["1"] * len(count), "first": [0] * len(count),
                                 "count": list(count)})
        data["states"] = ["x"] * len(count)
        data["winning"] = [[0, 0, [0]]]
        return read_controller(json.dumps(data).encode())
    assert read([MAX_GRID]).grid.size == MAX_GRID
    # (1 + 1)·(MAX_GRID − 1 + 1) = 2·MAX_GRID table entries: the most allowed.
    assert read([1, MAX_GRID - 1]).grid.size == MAX_GRID - 1
    assert read([1] * 8).grid.size == 1
    assert read([2] * 8).grid.size == 256


def test_grid_indices_and_cells():
    g = Grid((F(1, 2), F(1, 3)), (-2, 5), (3, 4))
    assert g.size == 12
    assert [g.unravel(i) for i in (0, 1, 2, 3, 11)] == [(-2, 5), (-1, 5), (0, 5), (-2, 6),
                                                        (0, 8)]
    assert ravel(g, (0, 8)) == 11 and ravel(g, (-2, 5)) == 0 and ravel(g, (-1, 6)) == 4
    for ks in ((-3, 5), (1, 5), (0, 4), (0, 9)):
        assert ravel(g, ks) is None
    assert g.point(4) == (F(-1, 2), F(2))
    assert g.cell(4) == ((F(-3, 4), F(-1, 4)), (F(11, 6), F(13, 6)))
    assert all(ravel(g, g.unravel(i)) == i for i in range(g.size))


def test_cover_is_the_range_of_cells_a_box_meets():
    e = (F(1, 2),)
    assert _cover(((F(5, 8), F(15, 8)),), e) == [(1, 4)]
    assert _cover(((F(1, 4), F(3, 4)),), e) == [(1, 1)]      # exactly one cell
    assert _cover(((F(1, 4), F(1, 4)),), e) == [(0, 1)]      # flat on a face: both
    assert _cover(((F(-1, 4), F(1, 4)),), e) == [(0, 0)]
    assert _cover(((F(-3, 4), F(-1, 5)),), e) == [(-1, 0)]
    assert _cover(((F(0), F(0)),), e) == [(0, 0)]
    assert _cover(((F(1, 3), F(2)), (F(-1), F(-1, 2))), (F(1), F(1, 4))) == [(0, 2), (-4, -2)]


@settings(max_examples=60)
@given(st.lists(st.fractions(F(-5), F(5), max_denominator=12), min_size=2, max_size=2),
       st.sampled_from([F(1, 2), F(1, 3), F(2, 5), F(1)]))
@example([F(1, 4), F(1, 4)], F(1, 2))
def test_cover_meets_exactly_the_cells_whose_interior_the_box_meets(ends, eta):
    lo, hi = sorted(ends)
    (k_lo, k_hi), = _cover(((lo, hi),), (eta,))
    for k in range(-30, 31):
        a, b = k * eta - eta / 2, k * eta + eta / 2
        meets = (lo < b and hi > a) or (lo == hi and a <= lo <= b)
        assert (k_lo <= k <= k_hi) == meets, k


@settings(max_examples=60)
@given(st.integers(1, 3).flatmap(lambda d: st.tuples(
    st.lists(st.integers(1, 4), min_size=d, max_size=d),
    st.lists(st.integers(-3, 3), min_size=d, max_size=d))), st.data())
def test_losing_agrees_with_brute_force(shape, data):
    count, first = shape
    grid = Grid((F(1),) * len(count), tuple(first), tuple(count))
    # Cells win with one of two input sets: runs that differ only in their inputs.
    winning = {i: (0,) if data.draw(st.booleans()) else (0, 1) for i in range(grid.size)
               if data.draw(st.booleans())}
    rows = _Winning(grid, _runs(grid, winning))
    box = []
    for f, c in zip(first, count):
        a, b = sorted((data.draw(st.integers(f, f + c - 1)), data.draw(st.integers(f, f + c - 1))))
        box.append((a, b))
    cells = list(product(*[range(a, b + 1) for a, b in box]))
    losers = [ravel(grid, ks) for ks in cells if ravel(grid, ks) not in winning]
    assert rows.losing(list(box)) == min(losers, default=None)   # the loser of lowest index


def test_losing_names_the_lowest_index_loser_across_merged_runs():
    grid = Grid((F(1), F(1)), (0, 10), (4, 2))
    full = {i: (0,) if i % 3 else (0, 1) for i in range(grid.size)}   # runs of 1 to 2 cells
    assert _Winning(grid, _runs(grid, full)).losing([(0, 3), (10, 11)]) is None
    holed = {i: js for i, js in full.items() if grid.unravel(i) not in ((3, 10), (0, 11))}
    assert _Winning(grid, _runs(grid, holed)).losing([(0, 3), (10, 11)]) == ravel(grid, (3, 10))
    assert _Winning(grid, _runs(grid, holed)).losing([(0, 2), (10, 11)]) == ravel(grid, (0, 11))
    assert _Winning(grid, _runs(grid, holed)).losing([(1, 3), (11, 11)]) is None


@pytest.mark.parametrize("text, value", [
    ("0.10000000000000001", F(1, 10)), ("-0.10000000000000001", F(-1, 10)),
    ("+2.5", F(5, 2)), (".5", F(1, 2)), ("5.", F(5)), ("1E2", F(100)), ("1e-2", F(1, 100)),
    ("0", F(0)), ("-0.0", F(0)),
    ("9007199254740993", F(9007199254740992)),            # a tie: to even
    ("9007199254740995", F(9007199254740996)),
    ("9007199254740993.000001", F(9007199254740994)),     # past the tie: up
    ("1.7976931348623158e308", F(17976931348623157) * 10 ** 292),
    ("-1.7976931348623158e308", -F(17976931348623157) * 10 ** 292),
    ("2e-324", F(0)), ("3e-324", F(5, 10 ** 324)), ("2.4e-324", F(0)), ("2.5e-324", F(5, 10 ** 324)),
    ("2.4703282292062328e-324", F(5, 10 ** 324)),
    ("2.2250738585072011e-308", F(2225073858507201, 10 ** 323)),     # the largest subnormal
    ("2.2250738585072014e-308", F(22250738585072014, 10 ** 324)),    # the smallest normal
    ("1" * 40, F(11111111111111112) * 10 ** 23),        # 40 characters: the most read
])
def test_shortest_decimal_known_answers(text, value):
    assert shortest_decimal(text) == value


@pytest.mark.parametrize("text, shown", [
    ("1" * 41, "1" * 40), ("0x10", "0x10"), ("1e", "1e"), ("1e12345", "1e12345"),
    ("--1", "--1"), ("1.2.3", "1.2.3"), ("", ""), ("e5", "e5"), ("1_0", "1_0")])
def test_shortest_decimal_refuses_what_is_not_a_decimal(text, shown):
    with pytest.raises(FormatError) as info:
        shortest_decimal(text)
    assert str(info.value) == f"not a decimal number (value: {shown})"


@pytest.mark.parametrize("text, shown", [
    ("1.7976931348623159e308", "about 2^1023"),   # rounds up to 2^1024
    ("-1e309", "about 2^1026"), ("1e400", "about 2^1328")])
def test_numbers_beyond_the_doubles_are_refused(text, shown):
    with pytest.raises(FormatError) as info:
        shortest_decimal(text)
    assert str(info.value) == (f"number too large for a double (value: {shown}). "
                               "Fix: a double is below 2^1024 (about 1.8e308)")


@settings(max_examples=100)
@given(st.integers(-10 ** 20, 10 ** 20), st.integers(-340, 310))
@example(5, -324)
@example(123456789012345678901, -30)
@example(1, 23)
def test_shortest_decimal_is_the_repr_of_the_nearest_double(mantissa, exponent):
    text = f"{mantissa}e{exponent}"
    x = float(text)
    if x in (float("inf"), float("-inf")):
        with pytest.raises(FormatError, match="too large"):
            shortest_decimal(text)
    else:
        assert shortest_decimal(text) == F(repr(x))


def test_a_huge_exponent_is_a_format_error():
    # Found by the mutation work: str() of 10^9999 passed Python's 4300-digit limit.
    with pytest.raises(FormatError, match="number too large for a double") as info:
        shortest_decimal("1e9999")
    assert info.value.value == "about 2^33215"


# -- certify check-controller --------------------------------------------------


GOOD, SIGNER, LIAR = CERTS / "good.cert", CERTS / "signer.pub", CERTS / "liar.pub"
SCS = ROOT / "tests" / "data" / "controllers" / "traffic_g1_odd_eta0.1.scs"
SHA = "7b343782e5b033d44b9e6dc6cc4289df612f781a40a860246ad323bff1eb17a0"


def cli(capsys, controller, *extra, cert=GOOD, pub=SIGNER):
    argv = ["check-controller", str(cert), str(controller), "--pub", str(pub), *extra]
    code = main(argv)
    out = capsys.readouterr()
    return code, out.out, out.err


def certify_json(path, sha="", node="G1.odd", winning=None):
    """Write the real SCOTS controller of G1.odd in certify's format."""
    c = read_controller(SCS.read_bytes())
    rows = sorted((winning if winning is not None else c.winning).items())
    data = {"format": "certify-controller/1", "node": node, "class": "odd",
            "payload_sha256": sha, "states": ["x"], "inputs": ["u"],
            "grid": {"eta": [str(e) for e in c.grid.eta], "first": list(c.grid.first),
                     "count": list(c.grid.count)},
            "input_values": [[str(v) for v in u] for u in c.inputs],
            "winning": [[i, i, list(js)] for i, js in rows]}
    path.write_text(json.dumps(data))
    return path


def test_cli_safe_text_and_json(capsys):
    code, out, err = cli(capsys, SCS, "--cell", "G1:3")
    assert (code, err) == (0, "")
    assert out == (f"SAFE: 99 winning cells and 131 (cell, input) pairs of G1.odd are exactly "
                   f"invariant under the certificate {SHA[:16]}...\n")
    code, out, err = cli(capsys, SCS, "--cell", "G1:3", "--json")
    assert (code, err) == (0, "")
    assert json.loads(out) == {"certificate": str(GOOD), "controller": str(SCS), "safe": True,
                               "node": "G1.odd", "cells": 99, "pairs": 131,
                               "payload_sha256": SHA, "notes": []}
    assert out.startswith('{\n "certificate"')          # indented by one


def test_cli_notes_another_certificate_and_an_empty_domain(capsys, tmp_path):
    for sha in ("", SHA):
        code, out, err = cli(capsys, certify_json(tmp_path / "a.json", sha))
        assert (code, err) == (0, "") and "note" not in out and out.startswith("SAFE: 99 ")
    other = "f00d" * 16
    code, out, err = cli(capsys, certify_json(tmp_path / "b.json", other))
    assert code == 0
    assert out.endswith("...\n  note: the controller was synthesized for another certificate "
                        "(payload sha256 f00df00df00df00d...)\n")
    code, out, _ = cli(capsys, tmp_path / "b.json", "--json")
    assert json.loads(out)["notes"] == ["the controller was synthesized for another "
                                        "certificate (payload sha256 f00df00df00df00d...)"]
    code, out, _ = cli(capsys, certify_json(tmp_path / "c.json", other, winning={}))
    assert code == 0 and out == (
        f"SAFE: 0 winning cells and 0 (cell, input) pairs of G1.odd are exactly invariant under "
        f"the certificate {SHA[:16]}...\n  note: the controller's domain is empty\n"
        "  note: the controller was synthesized for another certificate "
        "(payload sha256 f00df00df00df00d...)\n")
    # --cell picks the node to check, and the file must be for it.
    code, out, _ = cli(capsys, certify_json(tmp_path / "d.json", node="G1.even"), "--cell", "G1:3")
    assert code == 1 and out == "UNSAFE (G1.odd): the controller is for G1.even, not node G1.odd (class odd)\n"
    code, out, _ = cli(capsys, tmp_path / "d.json")
    assert code == 1 and out == ("UNSAFE (G1.even): the controller is for class odd, not "
                                 "node G1.even (class even)\n")


def test_cli_unsafe_text_and_json(capsys, tmp_path):
    c = read_controller(SCS.read_bytes())
    path = certify_json(tmp_path / "u.json", winning={i: js for i, js in c.winning.items()
                                                      if i != 50})
    code, out, err = cli(capsys, path)
    assert (code, err) == (1, "")
    assert out == ("UNSAFE (G1.odd): cell 1 at (51/10) with input (1) reaches "
                   "[(5617/600), (7451/600)], which meets cell 50 at (10), not winning\n")
    code, out, err = cli(capsys, path, "--json")
    report = json.loads(out)
    assert (code, err, report["safe"], report["cells"], report["pairs"]) == (1, "", False, 98, 0)
    message = ("cell 1 at (51/10) with input (1) reaches [(5617/600), (7451/600)], which "
               "meets cell 50 at (10), not winning")
    assert report["offence"] == {"kind": "image", "message": message, "cell": 1,
                                 "point": ["51/10"], "input": ["1"],
                                 "image": [["5617/600", "7451/600"]], "reaches": 50,
                                 "equation": "Def. safety controller"}


def test_cli_a_certificate_that_does_not_verify(capsys):
    code, out, err = cli(capsys, SCS, "--cell", "G1:3", pub=LIAR)
    assert (code, err) == (1, "")
    assert out == ("UNSAFE: the certificate does not verify: the signature does not verify "
                   "against the given public key (the payload was altered, or it was signed by "
                   "another key)\n")
    code, out, err = cli(capsys, SCS, "--cell", "G1:3", "--json", cert=CERTS /
                         "eta_x_one_fifth.cert", pub=LIAR)
    # The kernel's own front end names the obligation and its equation; the
    # sentence (certify.explain) returns once check-controller leaves the kernel.
    reason = "quantization:G3.odd (19)"
    assert (code, err) == (1, "")
    assert json.loads(out) == {"certificate": str(CERTS / "eta_x_one_fifth.cert"),
                               "controller": str(SCS), "safe": False,
                               "error": "the certificate does not verify", "reasons": [reason]}
    code, out, err = cli(capsys, SCS, "--cell", "G1:3", cert=CERTS / "eta_x_one_fifth.cert",
                         pub=LIAR)
    assert out == f"UNSAFE: the certificate does not verify: {reason}\n"


def test_cli_unreadable_input_exits_2_on_stderr(capsys, tmp_path):
    code, out, err = cli(capsys, SCS)
    assert (code, out) == (2, "")
    assert err == ("certify check-controller: a SCOTS file names no node: give --cell "
                   "SUBNET:INDEX (e.g. --cell G1:3)\n")
    code, out, err = cli(capsys, SCS, "--json")
    assert (code, err) == (2, "")
    assert json.loads(out) == {"certificate": str(GOOD), "controller": str(SCS), "safe": False,
                               "error": "a SCOTS file needs --cell"}
    # A bad --cell is blamed on the argument, not on the controller file.
    code, out, err = cli(capsys, SCS, "--cell", "G9:3")
    assert (code, out) == (2, "")
    assert err == ("certify check-controller: cannot read: argument --cell: unknown cell "
                   "reference 'G9:3'. Fix: write SUBNET:INDEX (e.g. G1:3) or a node name\n")
    code, out, err = cli(capsys, SCS, "--cell", "G9:3", "--json")
    assert (code, err) == (2, "")
    assert json.loads(out) == {"certificate": str(GOOD), "controller": str(SCS), "safe": False,
                               "error": "argument --cell: unknown cell reference 'G9:3'. Fix: "
                                        "write SUBNET:INDEX (e.g. G1:3) or a node name"}
    bad = tmp_path / "bad.scs"
    bad.write_text("#SCOTS:v0.2\nnope\n")
    code, out, err = cli(capsys, bad, "--cell", "G1:3")
    assert (code, out) == (2, "")
    assert err == (f"certify check-controller: cannot read: {bad}: line 2: expected "
                   "'#TYPE:STATICCONTROLLER' (value: nope)\n")


def test_cli_other_read_failures_are_cut_to_200_characters(capsys, monkeypatch):
    for kind in (RecursionError, MemoryError, OverflowError, ValueError):
        def boom(data, name, limit, kind=kind):
            raise kind("y" * 300)
        monkeypatch.setattr(controller_cli, "read_controller", boom)
        code, out, err = cli(capsys, SCS, "--cell", "G1:3")
        assert (code, out, err) == (2, "", f"certify check-controller: cannot read: "
                                           f"{'y' * 200}\n")
        code, out, err = cli(capsys, SCS, "--cell", "G1:3", "--json")
        assert (code, err) == (2, "")
        assert json.loads(out) == {"certificate": str(GOOD), "controller": str(SCS),
                                   "safe": False, "error": "y" * 200}


def test_cli_arguments():
    parser = argparse.ArgumentParser()
    controller_cli.add_arguments(parser)
    args = parser.parse_args(["c", "k", "--pub", "p"])
    assert (args.cert, args.controller, args.pub, args.cell, args.json) == ("c", "k", "p", None,
                                                                            False)
    assert parser.parse_args(["c", "k", "--pub", "p", "--json", "--cell", "G1:3"]).json
    with pytest.raises(SystemExit):
        parser.parse_args(["c", "k"])                      # --pub is required
    helps = {a.dest: (a.help, a.required) for a in parser._actions if a.dest != "help"}
    assert helps == {
        "cert": ("the certificate (a DSSE envelope)", True),
        "controller": ("a certify controller (.json) or SCOTS v0.2 file", True),
        "cell": ("the cell it is for, e.g. G1:3 (required for SCOTS)", False),
        "pub": ("the signer's Ed25519 public key (PEM)", True),
        "data": ("the directory of the network's CSV tables (default: the certificate's "
                 "directory)", False),
        "json": ("print the verdict as JSON", False)}


def test_cli_output_that_the_terminal_cannot_encode_is_escaped(tmp_path):
    path = certify_json(tmp_path / "e.json", "é" * 20)
    env = dict(os.environ, PYTHONIOENCODING="ascii")
    run = subprocess.run([sys.executable, "-c", "import sys; from certify.cli import main; "
                          "sys.exit(main(sys.argv[1:]))", "check-controller", str(GOOD),
                          str(path), "--pub", str(SIGNER)], capture_output=True, env=env,
                         cwd=ROOT, timeout=120)
    assert run.returncode == 0, run.stderr
    assert run.stdout.decode("ascii").endswith(
        "(payload sha256 " + "\\xe9" * 16 + "...)\n")


def test_the_case_study_internal_boxes():
    q = load_spec(ROOT / "examples" / "road_traffic" / "network.toml").quotient()
    low, high = (F(5), F(15)), (F(10), F(25))
    assert internal_box(q, "G1:2") == (low,)
    assert internal_box(q, "G1.odd") == internal_box(q, "G2.even") == (low, low)
    # G3's second cell reads y_0 = G2's first cell, exactly: [5, 15], not a hull.
    assert internal_box(q, "G3:2") == (low, high)
    assert internal_box(q, "G3.even") == internal_box(q, "G3.odd") == (high, high)
    assert internal_box(q, "G4:2") == internal_box(q, "G4.even") == (high, high)


def test_an_unreadable_certificate_is_named(capsys):
    # Found by the mutation work: the error used to name the controller file.
    bad = CERTS / "not_json.cert"
    code, out, err = cli(capsys, SCS, "--cell", "G1:3", cert=bad)
    assert code == 2 and err.startswith(f"certify check-controller: cannot read: {bad}: ")


# -- the check agrees with a brute-force reference ----------------------------

def _met(lo, hi, eta, ks):
    """Return the grid indices k whose closed cell's interior the interval meets."""
    out = []
    for k in ks:
        a, b = k * eta - eta / 2, k * eta + eta / 2
        if (lo < b and hi > a) or (lo == hi and a <= lo <= b):
            out.append(k)
    return out


def reference(net, ctrl_, eta):
    """Return (kind, cell, input) of the first offence by brute force, or None."""
    q = net.quotient()
    node = q.nodes[NODE]
    cls = node.cls
    wbox = internal_box(q, NODE)
    g = ctrl_.grid
    for i in sorted(ctrl_.winning):
        if any(lo < s_lo or hi > s_hi for (lo, hi), (s_lo, s_hi) in zip(g.cell(i), node.safe_set)):
            return ("safe_set", i, None), None
    for i in sorted(ctrl_.winning):
        for j in ctrl_.winning[i]:
            u = ctrl_.inputs[j]
            corners = []
            for x in product(*g.cell(i)):
                for w in product(*wbox):
                    env = dict(zip(cls.states, x))
                    env.update(zip(cls.inputs, u))
                    env.update(zip(cls.internal, w))
                    corners.append([evaluate(t, env) for t in cls.dynamics])
            hull = [(min(c[d] for c in corners), max(c[d] for c in corners))
                    for d in range(len(cls.states))]
            met = [_met(lo, hi, eta, range(-200, 201)) for lo, hi in hull]
            if any(k < f or k >= f + c for ks, f, c in zip(met, g.first, g.count) for k in ks):
                return ("image", i, u), "outside the grid"
            losing = [ks for ks in product(*met) if ravel(g, ks) not in ctrl_.winning]
            if losing:
                return ("image", i, u), losing
    return None, None


COEF = st.sampled_from([F(0), F(1, 2), F(-1, 2), F(1, 3), F(3, 4), F(1, 4), F(-1, 4)])


@settings(max_examples=40)
@given(st.booleans(), st.lists(COEF, min_size=5, max_size=5),
       st.sampled_from([F(0), F(1, 2), F(1), F(3, 2)]),
       st.lists(st.tuples(st.integers(0, 48), st.sampled_from([(0,), (1,), (0, 1)])),
                max_size=49))
@example(False, [F(1, 2), F(1, 4), F(0), F(0), F(0)], F(1, 2),
         [(i, (0,)) for i in range(7)])
@example(True, [F(1, 2), F(1, 4), F(1, 4), F(1, 2), F(0)], F(1),
         [(i, (0,)) for i in range(49)])
def test_the_verdict_is_that_of_a_brute_force_check(two_d, coef, c0, cells):
    a, d, b, e, f = coef
    if two_d:
        net = network({"x": f"{a}*x + {d}*w + {b}*z + {c0} + u", "z": f"{e}*z + {f}*x + 1"},
                      states=("x", "z"))
        grid = dict(eta=(F(1, 2),) * 2, first=(1, 1), count=(7, 7))
    else:
        net = network({"x": f"{a}*x + {d}*w + {c0} + u"})
        grid = dict(eta=(F(1, 2),), first=(1,), count=(7,))
        cells = [(i % 7, js) for i, js in cells]
    c = ctrl(dict(cells), **grid)
    v = check_controller(net, NODE, HALF, c)
    want, reaches = reference(net, c, F(1, 2))
    pairs = sum(len(js) for js in c.winning.values())
    if want is None:
        assert v.safe and (v.cells, v.pairs) == (len(c.winning), pairs)
    else:
        o = offence(v)
        assert (o.kind, o.cell, o.input) == want
        if reaches == "outside the grid":
            assert o.reaches == reaches
        elif reaches is not None:
            assert c.grid.unravel(o.reaches) in reaches
            if not two_d:
                assert c.grid.unravel(o.reaches) == min(reaches)


def test_a_scots_grid_far_from_the_origin_counts_its_own_points():
    lines = scots_lines(eta=("1",), lower=("6000000",), upper=("6000010",), rows=("10 2",),
                        begin="#BEGIN:11 3")
    c = read_controller(("\n".join(lines) + "\n").encode())
    assert (c.grid.first, c.grid.count, c.winning) == ((6000000,), (11,), {10: (2,)})
    half = MAX_GRID // 2
    lines = scots_lines(eta=("1",), lower=(str(-half),), upper=(str(half),), rows=(),
                        begin=f"#BEGIN:{MAX_GRID + 1} 3")
    assert scots_refusal(lines) == (f"c.scs: state space: empty or too large grid "
                                    f"(value: {-half}..{half})")


def test_scots_indices_may_carry_leading_zeros_up_to_their_width():
    lines = scots_lines(rows=("000000002 000000001",), begin="#BEGIN:000000005 00003")
    c = read_controller(("\n".join(lines) + "\n").encode())
    assert c.winning == {2: (1,)}
    lines = scots_lines(rows=(), begin="#BEGIN:0000000005 3")
    assert scots_refusal(lines).startswith("c.scs: line 38: expected #BEGIN:5 3")
    lines = scots_lines(rows=(), begin="#BEGIN:5 000003")
    assert scots_refusal(lines).startswith("c.scs: line 38: expected #BEGIN:5 3")
    lines = scots_lines(rows=("0000000002 1",))
    assert scots_refusal(lines).startswith("c.scs: line 39: expected 'state input input")


def test_an_unsorted_run_shows_forty_characters_of_itself():
    data = edited(["input_values"], [[str(k)] for k in range(12)])
    run = [1, 3, list(range(11, -1, -1))]
    data["winning"] = [run]
    err = refusal(data)
    assert len(repr(run)) > 41
    assert (err.key, err.message, err.value[:SHOWN_CHARS]) == ("winning", SET, repr(run)[:40])


def test_leading_white_space_does_not_hide_the_format():
    c = read_controller(b" \n\t " + json.dumps(BASE).encode() + b"\n\n", "c.json")
    assert c.source == "certify" and c.winning[5] == (1,)
    c = read_controller(("\n \n" + "\n".join(scots_lines()) + "\n").encode(), "c.scs")
    assert c.source == "scots" and c.winning == {0: (0, 1), 2: (2,)}


def test_cells_may_touch_the_faces_of_the_state_set():
    net = network(safe={"x": ["1/4", "15/4"]}, state_set={"x": ["1/4", "15/4"]},
                  dynamics={"x": "1/2*x + 1/4*w + 1/2 + u"})
    v = check_controller(net, NODE, HALF, ctrl(ALL0))
    assert v.safe and (v.cells, v.pairs) == (7, 7)


def test_a_scots_row_may_allow_the_whole_alphabet():
    lines = scots_lines(rows=("1 2 0 1", "3 0"))
    c = read_controller(("\n".join(lines) + "\n").encode())
    assert c.winning == {1: (0, 1, 2), 3: (0,)}


def test_both_ends_of_a_box_input_set_are_admissible():
    boxed = network(input_set={"u": ["0", "1"]})
    for j, image in ((0, ((F(5, 8), F(15, 8)),)), (1, ((F(13, 8), F(23, 8)),))):
        o = offence(check_controller(boxed, NODE, HALF, ctrl({0: (j,)})))
        assert (o.kind, o.input, o.image) == ("image", (F(j),), image)


def test_affine_maps_are_hulled_exactly_even_when_a_name_repeats():
    # Interval arithmetic would widen x − x/2 on [1/4, 3/4] to [−1/8, 5/8].
    twice = network({"x": "x - 1/2*x + 1/4*w + 1/2 + u"}).quotient().nodes[NODE].cls
    assert image_box(twice, ((F(1, 4), F(3, 4)),), (F(1),), ((F(0), F(4)),)) == \
        ((F(13, 8), F(23, 8)),)
    v = check_controller(network({"x": "x - 1/2*x + 1/4*w + 1/2 + u"}), NODE, HALF, ctrl(ALL0))
    assert v.safe and v.pairs == 7
    again = network(output="2*x - x")
    assert internal_box(again.quotient(), NODE) == ((F(0), F(4)),)


# -- the fast path against a per-pair Fraction check -----------------------

def floor(q):
    return q.numerator // q.denominator


def fast_reference(net, ctrl):
    """Return (kind, cell, input, cells missed) of the first offence, or None."""
    q = net.quotient()
    node, grid = q.nodes[NODE], ctrl.grid
    for i in sorted(ctrl.winning):
        if any(lo < a or hi > b for (lo, hi), (a, b) in zip(grid.cell(i), node.safe_set)):
            return "safe_set", i, None, None
    cls = node.cls
    w = dict(zip(cls.internal, internal_box(q, NODE)))
    for i in sorted(ctrl.winning):
        for j in ctrl.winning[i]:
            # The hull of an affine map over a box is spanned by its corners.
            corners = [dict(zip(cls.states, xs), **dict(zip(cls.internal, ws)),
                            **dict(zip(cls.inputs, ctrl.inputs[j])))
                       for xs in product(*grid.cell(i)) for ws in product(*w.values())]
            ranges = []
            for d, tree in enumerate(cls.dynamics):
                ys = [evaluate(tree, c) for c in corners]
                e = grid.eta[d]
                a, b = floor(min(ys) / e + F(1, 2)), -floor(-(max(ys) / e - F(1, 2)))
                ranges.append(range(min(a, b), max(a, b) + 1))
            hit = [ravel(grid, ks) for ks in product(*ranges)]
            if None in hit:
                return "image", i, j, "outside the grid"
            missed = [k for k in hit if k not in ctrl.winning]
            if missed:
                return "image", i, j, missed
    return None


@settings(max_examples=60, deadline=None)
@given(affine_classes(), ETAS, st.booleans(), st.booleans(), st.integers(0, 2 ** 32))
@example((F(17, 30), F(3, 10), F(5), F(0), (5, 15)), F(1, 10), False, False, 1)
@example((F(1, 2), F(0), F(1), F(1, 4), (0, 2)), F(1, 2), True, True, 7)   # one cover moves
def test_the_fast_check_agrees_with_a_plain_exact_check(params, eta, two_d, flip, seed):
    a, d, b, c0, safe = params
    net = affine_network(a, d, b, c0, safe, dims=2 if two_d else 1)
    full = synthesize_safety(abstract(net.quotient(), NODE, eta)).to_check()
    rnd = random.Random(seed)
    winning = dict(full.winning)
    # Perturb the maximal controller a little: drop cells and inputs, add others.
    for i in rnd.sample(range(full.grid.size), min(3, full.grid.size)):
        if i in winning and rnd.random() < 0.5:
            del winning[i]
        elif flip:
            winning[i] = tuple(sorted(rnd.sample(range(len(full.inputs)),
                                                 rnd.randint(1, len(full.inputs)))))
    ctrl = Controller("certify", None, None, None, full.grid, full.inputs, winning)
    verdict = check_controller(net, NODE, {NODE: {"eta_x": str(eta)}}, ctrl)
    want = fast_reference(net, ctrl)
    if want is None:
        assert verdict.safe, verdict.offence
        assert verdict.pairs == sum(len(js) for js in winning.values())
        return
    o = verdict.offence
    assert o is not None and (o.kind, o.cell) == want[:2]
    if o.kind == "image":
        assert o.input == ctrl.inputs[want[2]]
        assert o.reaches == want[3] if want[3] == "outside the grid" else o.reaches in want[3]


def test_an_internal_box_that_cannot_be_enclosed_is_a_clear_refusal():
    # y = 1/x over a safe set that holds 0: the neighbour's output is unbounded.
    import json

    from certify.check.network import load_network
    net = affine_network(F(1, 2), F(1, 10), F(1), F(0), (-1, 1))
    from certify.spec import normalize
    data = json.loads(json.dumps(normalize(net)))
    data["classes"]["c"]["output_map"] = {"y": "1/x"}
    net = load_network(data)
    grid = Grid((F(1, 2),), (-2,), (5,))
    ctrl = Controller("certify", None, None, None, grid, ((F(0),), (F(1),)), {2: (0,)})
    verdict = check_controller(net, NODE, {NODE: {"eta_x": "1/2"}}, ctrl)
    assert (verdict.offence.kind, verdict.offence.reason) == ("image", "internal_unbounded")


# --- the reader's bounds and refusals (from the former test_controller_input.py) ---


def test_with_no_certified_node_a_controller_may_have_one_grid_point():
    verdict = check_files(CERTS / "good.cert", CERTS / "signer.pub")
    quotient = verdict.quotient
    from certify.commands.check_controller import read_limit
    assert read_limit(quotient, {}, None) == 1
    assert read_limit(quotient, {n: "not a table" for n in quotient.nodes}, "G1.odd") == 1
    most = read_limit(quotient, verdict.payload["parameters"], None)
    assert most > 1 and most == max(read_limit(quotient, verdict.payload["parameters"], n)
                                    for n in quotient.nodes)


def test_a_node_certified_with_eta_x_zero_may_have_one_grid_point_per_refinement():
    from certify.check.controller import REFINE
    verdict = check_files(str(CERTS / "good.cert"), str(CERTS / "signer.pub"))
    # eta_x = 0 fails (19) in the certificate; the bound must not divide by it.
    assert grid_limit(verdict.quotient.nodes["G1.odd"].cls, F(0)) == REFINE

"""A table network's rows: validated cheaply before the design, proven by the kernel.

`prepare` proves a parametric class's gains on its first table row only
and reads every row's slopes from the class's parametric forms; the
kernel's check proves every row. A row that breaks its class's gains is
still refused by name, in the API and on the command line.
"""

import csv
import subprocess
import sys
from fractions import Fraction as F
from pathlib import Path

import pytest

from certify.check.errors import SpecError
from certify.check.gains import coefficients
from certify.parameters.algorithm1 import design, prepare
from certify.spec import load_spec
from tests.helpers import fields, refused, run_error

ROOT = Path(__file__).resolve().parent.parent
GENERATE = ROOT / "examples" / "building" / "generate.py"


@pytest.fixture(scope="module")
def building(tmp_path_factory):
    out = tmp_path_factory.mktemp("b40")
    subprocess.run([sys.executable, str(GENERATE), "--rooms", "40", "--seed", "2", "--out",
                    str(out)], check=True, capture_output=True)
    return out


def _edit_row(src, dst, edit):
    """Copy a building to dst with `edit(rows)` applied to its node table; return its result."""
    dst.mkdir()
    for name in ("building.toml", "links.csv"):
        (dst / name).write_bytes((src / name).read_bytes())
    with open(src / "rooms.csv", newline="") as fh:
        rows = list(csv.reader(fh))
    row = edit(rows)
    with open(dst / "rooms.csv", "w", newline="") as fh:
        csv.writer(fh, lineterminator="\n").writerows(rows)
    return row


def _second_of_a_class(rows):
    """Return the index of the second row of the first class seen twice."""
    seen = {}
    for k, r in enumerate(rows[1:], 1):
        if r[1] in seen:
            return k
        seen[r[1]] = k
    raise AssertionError("no class has two rows")


def test_slopes_of_every_row_equal_the_bound_class(building):
    """The forms give each row exactly the slopes of its bound class's trees."""
    prepared = prepare(load_spec(building / "building.toml"))
    rows = [(n, node) for n, node in prepared.quotient.nodes.items() if node.values]
    assert len(rows) == 40
    for name, node in rows:
        assert prepared.linear[name] == coefficients(node.cls)[0]
    # the building's own formulas: κ = 1 − Σa − b, ρ_w = Σa, ρ_u = c
    name, node = rows[7]
    values = dict(zip(node.base.parameters, node.values))
    a = sum(v for p, v in values.items() if p.startswith("a"))
    assert prepared.linear[name].kappa == 1 - a - values["b"]
    assert prepared.linear[name].rho_w == a and prepared.linear[name].rho_u == values["c"]


def test_only_the_first_row_is_proven_before_the_design(building):
    """One report per class, saying that the checker proves every row."""
    prepared = prepare(load_spec(building / "building.toml"))
    classes = {node.base.name for node in prepared.quotient.nodes.values()}
    assert sorted(r.name for r in prepared.reports) == sorted(classes)
    assert all(r.verified and "every table row" in r.note for r in prepared.reports)


def test_a_later_row_too_small_for_its_gains_is_refused_by_name(building, tmp_path):
    """ρ_w = Σa·r is below Σ|a| once a later row has a negative coupling."""
    def negative_a1(rows):
        k = _second_of_a_class(rows)
        rows[k][2] = "-0.01"
        return k, rows[k]
    k, row = _edit_row(building, tmp_path / "b", negative_a1)
    network = load_spec(tmp_path / "b" / "building.toml")
    err = refused(design, network, F(1), error=SpecError)
    got = fields(err, "cls", "key", "equation", "file")
    assert got["kind"] == "SpecError" and got["equation"] == "(17)"
    assert got["file"] == f"rooms.csv, row {k}"     # the table and row, as its other errors
    assert got["cls"].startswith(f"{row[1]}[") and got["key"].endswith(".gains.rho_w")
    proven = sum(abs(F(a)) for a in row[2:8] if a)      # Σ|a| of the row: 207/1000
    assert err.value.startswith("((-1/100) + ") and f"{proven}*r" in err.fix
    code, out, _, shown = run_error("design", str(tmp_path / "b" / "building.toml"),
                                    "--precision", "1")
    assert code == 2 and shown is not None
    assert fields(shown, "cls", "key", "equation", "file") == got


def test_a_later_row_with_kappa_not_below_id_is_refused_by_name(building, tmp_path):
    """A row whose couplings sum past 1 makes κ = 1 − Σa − b negative: not K∞."""
    def big_a1(rows):
        k = _second_of_a_class(rows)
        rows[k][2] = "1.5"
        return k, rows[k]
    k, row = _edit_row(building, tmp_path / "b", big_a1)
    err = refused(prepare, load_spec(tmp_path / "b" / "building.toml"), error=SpecError)
    got = fields(err, "cls", "key", "file")
    assert got["cls"].startswith(f"{row[1]}[") and got["key"].endswith(".gains.kappa")
    assert got["file"] == f"rooms.csv, row {k}"


def test_the_unchanged_building_designs_and_checks(building, tmp_path):
    """The fast path changes nothing on a valid building: the kernel accepts it."""
    code, out, err, shown = run_error("design", str(building / "building.toml"),
                                      "--precision", "1", "--json")
    assert code == 0 and shown is None, err


def test_table_nodes_get_no_human_statements(building):
    """The payload's human list leaves table nodes out; the kernel still checks them."""
    network = load_spec(building / "building.toml")
    d = design(network, F(1))
    payload = d.payload()
    rows = {n for n, e in network.nodes.items() if "row" in e}
    named = {part for o in payload["obligations"]
             for part in o["id"].partition(":")[2].replace("<-", "+").split("+")}
    assert rows and not rows & named
    assert [o["id"] for o in payload["obligations"]] == ["accuracy"]


def test_the_api_self_check_refuses_an_unverified_obligation(building, monkeypatch):
    """Unverified is not valid: design() refuses it as certify check would."""
    from certify.check import obligations
    from certify.errors import DesignError

    real = obligations.discharge

    def with_one_unverified(payload, quotient, *args, **kwargs):
        obs = list(real(payload, quotient, *args, **kwargs))
        return obs + [obligations.Obligation("accuracy:network", "accuracy", "(8)", None, "?")]
    monkeypatch.setattr(obligations, "discharge", with_one_unverified)
    err = refused(design, load_spec(building / "building.toml"), F(1), error=DesignError)
    assert err.equation == "(8)" and "accuracy:network" in err.message   # the obligation

"""The kernel's CSV tables: streamed, hashed, refused by row, before work.

A certificate of a table network embeds each table's path, sha256 and
row count; `certify check` reads them from ``--data DIR`` (by default the
certificate's directory) and its per-node parameters table from beside
the certificate. Every table that differs from the signed hash, and
every bad row of a re-signed table, is refused before any obligation.
"""

import hashlib
import json
import shutil
from pathlib import Path

import pytest
from hypothesis import example, given, settings, strategies as st

from certify.check import obligations, tables
from certify.check.envelope import canonical_json, read_envelope
from certify.check.errors import FormatError, SpecError
from certify.check.network import load_network
from certify.check.verify import check_files
from certify.cli import main
from certify.signing import sign_payload
from tests.helpers import fields, refused, run_error
from tests.test_tables_spec import edit, write_building


@pytest.fixture(scope="module")
def signed(tmp_path_factory):
    """A 40-room building, designed and signed into out/b.cert."""
    root = tmp_path_factory.mktemp("building")
    spec = write_building(root, 40)
    assert main(["keygen", str(root / "keys")]) == 0
    (root / "out").mkdir()
    assert main(["design", str(spec), "--precision", "1", "--key", str(root / "keys/certify.key"),
                 "-o", str(root / "out/b.cert")]) == 0
    return root


def copy(signed, tmp_path):
    shutil.copytree(signed, tmp_path / "b")
    return tmp_path / "b"


def check(root, *data):
    return main(["check", str(root / "out/b.cert"), "--pub", str(root / "keys/certify.pub"), *data])


def refusal(root, *data):
    """Run ``certify check`` on root's certificate: (code, stderr, the error shown)."""
    code, _, err, error = run_error("check", root / "out/b.cert", "--pub",
                                    root / "keys/certify.pub", *data)
    assert err == f"certify check: cannot read the certificate: {error}\n"
    return code, error


def payload(root):
    return json.loads(read_envelope((root / "out/b.cert").read_bytes()).payload)


def resign(root, change):
    p = payload(root)
    change(p)
    (root / "out/b.cert").write_bytes(sign_payload(p, root / "keys/certify.key"))


def test_the_certificate_embeds_hashes_not_rows(signed, capsys):
    p = payload(signed)
    assert p["network"]["nodes"] == {} and p["parameters"] == {} and p["small_gain"] == []
    assert p["network"]["tables"]["nodes"] == {"path": "rooms.csv", "rows": 40, "sha256":
                                               hashlib.sha256((signed / "rooms.csv").read_bytes()).hexdigest()}
    table = (signed / "out/b.parameters.csv").read_bytes()
    assert p["parameters_table"] == {"path": "b.parameters.csv", "rows": 40,
                                     "sha256": hashlib.sha256(table).hexdigest()}
    rows = table.decode().splitlines()
    assert rows[0] == ",".join(tables.PARAMETER_COLUMNS) and rows[1].startswith("r0,")
    assert len(rows[1].split(",")[6].split(" ")) == 2          # phi of r0's two in-neighbours


def test_check_finds_the_tables_with_data_and_the_parameters_beside_the_certificate(signed, capsys):
    assert check(signed, "--data", str(signed)) == 0
    lines = capsys.readouterr().out.splitlines()
    verdict = check_files(str(signed / "out/b.cert"), str(signed / "keys/certify.pub"),
                          str(signed))
    assert verdict.valid and "small_gain:r0+r1+r2" in [o.id for o in verdict.obligations]
    assert lines[-1] == f"VALID: the signature verifies and all {len(verdict.obligations)} " \
        "obligations hold"
    code, error = refusal(signed)          # out/ holds no rooms.csv
    assert code == 2 and fields(error, "file", "key") == {
        "kind": "FormatError", "file": str(signed / "out/rooms.csv"), "key": None}


@pytest.mark.parametrize("name, line, text", [
    ("rooms.csv", 2, "r1,room,0.11,1/20,0.5"),            # a legal row, another a
    ("links.csv", 3, "r1,1,r0"),                             # a legal edge, another source
    ("out/b.parameters.csv", 2, None),                       # a number of r1
])
def test_a_table_that_differs_from_its_hash_is_refused(signed, tmp_path, capsys, monkeypatch,
                                                       name, line, text):
    root = copy(signed, tmp_path)
    rows = (root / name).read_text().splitlines()
    edit(root, name, line, text or rows[line].replace("1/20", "1/21", 1).replace(",0,", ",1/99,"))
    monkeypatch.setattr(obligations, "discharge", None)      # refused before any obligation
    code, error = refusal(root, "--data", str(root))
    assert code == 2 and (error.file, error.key, error.value) == (Path(name).name, None, None)
    found = hashlib.sha256((root / name).read_bytes()).hexdigest()
    signed_for = hashlib.sha256((signed / name).read_bytes()).hexdigest()
    assert f"{found[:16]}..." in error.message and f"{signed_for[:16]}..." in error.message
    assert "--data DIR" in error.fix


def test_a_re_signed_parameters_table_is_read_by_row(signed, tmp_path, capsys):
    root = copy(signed, tmp_path)
    table = root / "out/b.parameters.csv"
    rows = table.read_text().splitlines()
    rows[1], rows[2] = rows[2], rows[1]
    table.write_text("\n".join(rows) + "\n")

    def rehash(p):
        p["parameters_table"]["sha256"] = hashlib.sha256(table.read_bytes()).hexdigest()
    resign(root, rehash)
    code, error = refusal(root, "--data", str(root))
    assert code == 2 and fields(error, "file", "key", "value") == {
        "kind": "SpecError", "file": "b.parameters.csv, row 1", "key": None, "value": "r1"}


def test_a_re_signed_lie_in_the_parameters_table_fails_its_obligation(signed, tmp_path, capsys):
    root = copy(signed, tmp_path)
    table = root / "out/b.parameters.csv"
    rows = [r.split(",") for r in table.read_text().splitlines()]
    rows[5][3] = rows[5][4] = "10"                     # eta_x of r4 far beyond (19)
    table.write_text("\n".join(",".join(r) for r in rows) + "\n")
    resign(root, lambda p: p["parameters_table"].update(
        sha256=hashlib.sha256(table.read_bytes()).hexdigest()))
    assert check(root, "--data", str(root)) == 1
    lines = capsys.readouterr().out.splitlines()
    verdict = check_files(str(root / "out/b.cert"), str(root / "keys/certify.pub"), str(root))
    assert [o.id for o in verdict.obligations if o.holds is not True] == ["quantization:r4"]
    assert "INVALID:" in lines and any(line.split()[:3] == ["FAIL", "(19)", "quantization:r4:"]
                                       for line in lines)


def test_a_row_count_that_differs_from_the_signed_one_is_refused(signed, tmp_path, capsys):
    root = copy(signed, tmp_path)
    resign(root, lambda p: p["network"]["tables"]["edges"].update(rows=79))
    code, error = refusal(root, "--data", str(root))
    assert code == 2 and fields(error, "file", "key", "value") == {
        "kind": "FormatError", "file": "links.csv", "key": None, "value": None}
    assert "80" in error.message and "79" in error.message   # the count found and the signed


def test_a_bad_row_is_reported_only_once_the_hash_matched(tmp_path):
    path = tmp_path / "t.csv"
    path.write_bytes(b"name,class\nok,room\nbad,room,extra\n")
    header = ("name", "class")
    seen = []
    error = refused(tables.read_table, path, "t.csv", header, lambda n, c, h: seen.append(c),
                    error=SpecError)
    assert (error.file, error.key, error.value) == ("t.csv, row 2", None, None)
    error = refused(tables.read_table, path, "t.csv", header, lambda n, c, h: None, "0" * 64,
                    error=SpecError)
    assert error.file == "t.csv" and "0" * 16 + "..." in error.message
    assert hashlib.sha256(path.read_bytes()).hexdigest()[:16] in error.message
    assert seen == [["ok", "room"]]


def test_a_table_is_streamed_and_hashed_as_its_bytes(tmp_path):
    path = tmp_path / "t.csv"
    data = b"name,class\n" + b"".join(b"n%d,room\r\n" % k for k in range(10_000))
    path.write_bytes(data)
    rows = []
    digest, n = tables.read_table(path, "t.csv", ("name", "class"),
                                  lambda n, c, h: rows.append((n, c, h)))
    assert n == 10_000 and rows[-1] == (10_000, ["n9999", "room"], ["name", "class"])
    assert digest == hashlib.sha256(data).hexdigest()


def test_a_fifo_or_a_huge_line_is_refused(tmp_path, monkeypatch):
    import os
    os.mkfifo(tmp_path / "fifo.csv")
    error = refused(tables.read_table, tmp_path / "fifo.csv", "fifo.csv", ("name", "class"),
                    lambda *a: None, error=SpecError)
    assert error.file == str(tmp_path / "fifo.csv")   # refused before a row is read
    (tmp_path / "t.csv").write_bytes(b"name," + b"x" * (tables.MAX_LINE + 1) + b"\n")
    error = refused(tables.read_table, tmp_path / "t.csv", "t.csv", ("name", "class"),
                    lambda *a: None, error=SpecError)
    assert error.file == "t.csv, row 0" and str(tables.MAX_LINE) in error.message


def test_a_certificate_without_its_directory_names_data(signed):
    env = (signed / "out/b.cert").read_bytes()
    from certify.check.verify import check_certificate
    error = refused(check_certificate, env, (signed / "keys/certify.pub").read_bytes(),
                    error=FormatError)
    assert (error.file, error.key, error.value) == (None, "tables.nodes", None)
    assert "--data DIR" in error.render()
    assert check_files(signed / "out/b.cert", signed / "keys/certify.pub", signed).valid


def test_a_signed_network_must_pin_every_table_by_its_hash(signed, tmp_path, capsys):
    root = copy(signed, tmp_path)

    def unpin(p):
        p["network"]["tables"]["nodes"] = "rooms.csv"
        p["network_sha256"] = hashlib.sha256(canonical_json(p["network"])).hexdigest()
    resign(root, unpin)
    code, error = refusal(root, "--data", str(root))
    assert code == 2 and fields(error, "file", "key", "value") == {
        "kind": "FormatError", "file": str(root / "out/b.cert"), "key": "tables.nodes",
        "value": "'rooms.csv'"}


def test_the_kernel_alone_reads_the_tables_from_data(signed, capsys):
    from certify.check.__main__ import main as kernel
    cert, pub = str(signed / "out/b.cert"), str(signed / "keys/certify.pub")
    assert kernel([cert, "--pub", pub, "--data", str(signed)]) == 0
    assert capsys.readouterr().out.startswith("VALID: ")
    assert kernel([cert, "--pub", pub]) == 2 and "rooms.csv" in capsys.readouterr().err
    assert kernel([cert, "--pub", pub, "--dat", str(signed)]) == 2
    assert "usage: python -m certify.check CERT --pub PUB [--data DIR]" in capsys.readouterr().err


def _rewrite_parameters(root, change):
    """Change the rows of the parameters table, then re-sign its hash."""
    table = root / "out/b.parameters.csv"
    rows = table.read_text().splitlines()
    table.write_text("\n".join(change(rows)) + "\n")
    resign(root, lambda p: p["parameters_table"].update(
        sha256=hashlib.sha256(table.read_bytes()).hexdigest()))


def test_the_parameters_table_is_refused_row_by_row_with_its_fix(signed, tmp_path):
    root = copy(signed, tmp_path)

    def swap(rows):
        rows[1], rows[2] = rows[2], rows[1]
        return rows
    _rewrite_parameters(root, swap)
    code, error = refusal(root, "--data", str(root))
    assert code == 2 and fields(error, "file", "value") == {
        "kind": "SpecError", "file": "b.parameters.csv, row 1", "value": "r1"}
    assert (error.message, error.fix) == ("not the node of this row in the node table",
                                          "write one row per table node, in the node table's order")


def test_a_phi_with_the_wrong_count_is_refused_with_the_cell(signed, tmp_path):
    root = copy(signed, tmp_path)
    cells = {}

    def widen(rows):
        cells.update(enumerate(rows[1].split(",")))
        cells[6] += " 0"                     # r0 has two in-neighbours: three values
        rows[1] = ",".join(cells[k] for k in sorted(cells))
        return rows
    _rewrite_parameters(root, widen)
    code, error = refusal(root, "--data", str(root))
    assert code == 2 and fields(error, "file", "key", "value") == {
        "kind": "SpecError", "file": "b.parameters.csv, row 1", "key": None, "value": cells[6]}
    assert "3" in error.message and "2" in error.message   # values given and in-neighbours


def test_a_parameters_table_short_of_rows_is_refused(signed, tmp_path):
    root = copy(signed, tmp_path)
    _rewrite_parameters(root, lambda rows: rows[:-1])
    resign(root, lambda p: p["parameters_table"].update(rows=39))
    code, error = refusal(root, "--data", str(root))
    assert code == 2 and fields(error, "key", "value") == {
        "kind": "FormatError", "key": "parameters_table", "value": None}
    assert error.message == "the parameters table has 39 rows for 40 table nodes" and error.fix


def test_a_table_entry_with_another_key_is_a_format_error(signed, tmp_path):
    root = copy(signed, tmp_path)
    resign(root, lambda p: p["parameters_table"].update(extra=1))
    code, error = refusal(root, "--data", str(root))
    assert code == 2 and fields(error, "key", "value") == {
        "kind": "FormatError", "key": "parameters_table", "value": None}


def test_an_empty_table_names_its_file(tmp_path):
    (tmp_path / "t.csv").write_bytes(b"")
    error = refused(tables.read_table, tmp_path / "t.csv", "t.csv", ("name", "class"),
                    lambda *a: None, error=SpecError)
    assert (error.file, error.key, error.value) == ("t.csv", None, None)


def test_a_spec_table_header_and_path_are_named(tmp_path):
    from certify.spec import load_spec
    spec = write_building(tmp_path, 4)
    edit(tmp_path, "rooms.csv", 0, "name,klass,a,b,c")
    error = refused(load_spec, spec, error=SpecError)
    assert (error.value, error.file) == ("name,klass,a,b,c", "rooms.csv, header")
    edit(tmp_path, "rooms.csv", 0, "name,class,a,b,c")
    spec.write_text(spec.read_text().replace('edges = "links.csv"', 'edges = "../links.csv"'))
    error = refused(load_spec, spec, error=SpecError)
    assert (error.key, error.value) == ("tables.edges", "'../links.csv'")


def test_an_scc_with_two_lambdas_is_refused_by_its_nodes(signed, tmp_path):
    root = copy(signed, tmp_path)

    def relabel(rows):
        cells = rows[1].split(",")
        cells[7] = "1/3" if cells[7] != "1/3" else "1/4"     # r0's lambda, not its ring's
        rows[1] = ",".join(cells)
        return rows
    _rewrite_parameters(root, relabel)
    code, error = refusal(root, "--data", str(root))
    assert code == 2 and (error.key, error.value) == ("parameters_table", ["r0", "r1", "r2"])
    assert error.message == "an SCC with a table node needs all its nodes in the tables, with one λ"


def test_the_byte_bound_of_a_table_is_inclusive(tmp_path, monkeypatch):
    path = tmp_path / "t.csv"
    path.write_bytes(b"name,class\nok,room\n")
    monkeypatch.setitem(tables.LIMITS, "table_bytes", len(path.read_bytes()))
    assert tables.read_table(path, "t.csv", ("name", "class"), lambda *a: None)[1] == 1
    monkeypatch.setitem(tables.LIMITS, "table_bytes", len(path.read_bytes()) - 1)
    error = refused(tables.read_table, path, "t.csv", ("name", "class"), lambda *a: None,
                    error=SpecError)
    assert error.file == "t.csv, row 1" and "docs/limits.md" in error.fix


def test_a_row_keeps_its_trailing_blanks_and_loses_only_its_line_end(tmp_path):
    path = tmp_path / "t.csv"
    path.write_bytes(b"name,class\r\nok,room \r\nnext,\troom\n")
    rows = []
    tables.read_table(path, "t.csv", ("name", "class"), lambda n, c, h: rows.append(c))
    assert rows == [["ok", "room "], ["next", "\troom"]]   # so "room " is no class name


def test_an_edge_from_a_missing_node_says_what_a_source_is(tmp_path):
    from certify.spec import load_spec
    spec = write_building(tmp_path, 4)
    edit(tmp_path, "links.csv", 4, "r1,2,r99")
    error = refused(load_spec, spec, error=SpecError)
    assert error.file == "links.csv, row 4" and "'r99'" in error.message
    assert error.fix == "write SUBNET:INDEX (e.g. G1:3) or a node name"


# `read_table` streams a table: it sees exactly the rows, row numbers and
# refusals of a plain reference reader, and the faster node, edge and
# parameter reading keeps every refusal.

def line_by_line(data, bytes_limit, rows_limit, max_line):
    """The rows of a two-column table read one line at a time, or the first row refused.

    Returns ``("rows", [cells...])``, ``("over", row)`` for a size limit
    or ``("bad", row)`` for a row whose cell count is not the header's.
    """
    pieces = data.split(b"\n")
    lines = [p + b"\n" for p in pieces[:-1]] + ([pieces[-1]] if pieces[-1] else [])
    size, rows, bad = 0, [], None
    for n, line in enumerate(lines):
        size += len(line)
        if size > bytes_limit or n > rows_limit or len(line) > max_line:
            return "over", n
        cells = line.decode("utf-8", "replace").rstrip("\r\n").split(",")
        if n and len(cells) != 2 and bad is None:
            bad = n
        rows.append(cells)
    if not rows or rows[0] != ["a", "b"]:
        return "header", 0
    return ("bad", bad) if bad is not None else ("rows", rows[1:])


def streamed(path, data):
    rows = []
    try:
        digest, n = tables.read_table(path, "t.csv", ("a", "b"), lambda n, c, h: rows.append(c))
    except SpecError as err:
        row = err.file.rpartition(" ")[2]
        kind = "over" if "table over" in err.message else "header" if row == "header" else "bad"
        return kind, 0 if row == "header" else int(row)
    assert digest == hashlib.sha256(data).hexdigest() and n == len(rows)
    return "rows", rows


CELL = st.sampled_from(["x", "é", "1/2", "", "a\r", "\xff", "r,1"])
ROW = st.lists(CELL, min_size=0, max_size=3).map(",".join)


@settings(max_examples=150, deadline=None)
@given(rows=st.lists(ROW, max_size=12), end=st.sampled_from(["\n", "\r\n", ""]),
       limits=st.tuples(st.integers(0, 80), st.integers(0, 12), st.integers(1, 12)))
@example(rows=["x,y"], end="\n", limits=(9, 12, 12))        # the byte bound: inclusive
@example(rows=["x,y", "z,w"], end="\n", limits=(80, 1, 12))  # one row too many
@example(rows=["xxxxxxxxxx,y"], end="", limits=(80, 12, 12))  # a last line, no newline
@example(rows=["é" * 4 + ",y"], end="\n", limits=(80, 12, 10))  # bytes, not characters
def test_the_table_reader_reads_what_a_plain_reader_reads(tmp_path_factory, rows, end, limits):
    data = ("a,b" + "".join(end + r for r in rows) + end).encode("utf-8", "surrogateescape")
    data = data.replace("\xff".encode(), b"\xff")   # an invalid UTF-8 byte, read as U+FFFD
    path = tmp_path_factory.mktemp("t") / "t.csv"
    path.write_bytes(data)
    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(tables, "MAX_LINE", limits[2])
        patch.setitem(tables.LIMITS, "table_bytes", limits[0])
        patch.setitem(tables.LIMITS, "table_rows", limits[1])
        assert streamed(path, data) == line_by_line(data, *limits)


def test_a_long_crlf_table_with_two_byte_characters_is_read_whole(tmp_path):
    data = b"a,b\r\n" + b"".join(b"n%d,\xc3\xa9%d\r\n" % (k, k) for k in range(3000))
    (tmp_path / "t.csv").write_bytes(data)
    kind, rows = streamed(tmp_path / "t.csv", data)
    assert kind == "rows" and len(rows) == 3000 and rows[2999] == ["n2999", "é2999"]


def network(tmp_path, rooms=12, edit=None):
    spec = write_building(tmp_path, rooms)
    if edit:
        path = tmp_path / "rooms.csv"
        path.write_text(edit(path.read_text().splitlines()))
    from certify.spec import load_spec
    return load_spec(spec)


@pytest.mark.parametrize("tail", ["", "00"])
def test_rows_that_write_the_same_numbers_share_one_bound_class(tmp_path, tail):
    def twins(rows):
        first = rows[1].split(",")
        rows[2] = ",".join([rows[2].split(",")[0], first[1], first[2] + tail, *first[3:]])
        return "\n".join(rows) + "\n"   # r1 binds r0's numbers, written alike or not
    nodes = network(tmp_path, edit=twins).nodes
    r0, r1 = nodes["r0"], nodes["r1"]
    assert r0["bound"][0] == r1["bound"][0] and r0["bound"][1] == "room[r0]"
    # shared by the same texts (keyed by text, never hashing a Fraction); 0.1 and
    # 0.100 bind equal values under two labels, each proven on its own
    assert (r0["bound"] is r1["bound"]) is (tail == "")
    assert nodes["r2"]["bound"] is not r0["bound"]


def test_a_hole_in_a_node_slots_names_the_slots_given(tmp_path):
    spec = write_building(tmp_path, 6)
    links = (tmp_path / "links.csv").read_text().splitlines()
    target = links[1].split(",")[0]
    mine = [k for k, r in enumerate(links) if r.startswith(target + ",")]
    del links[mine[0]]   # its slot 1
    (tmp_path / "links.csv").write_text("\n".join(links) + "\n")
    from certify.spec import load_spec
    error = refused(load_spec, spec, error=SpecError)
    assert error.file == "rooms.csv, row 1" and error.equation == "(2)"
    assert f"slots {list(range(2, len(mine) + 1))}, not 1, 2" in error.message


def test_a_slot_given_twice_is_refused_by_its_row(tmp_path):
    spec = write_building(tmp_path, 6)
    links = (tmp_path / "links.csv").read_text().splitlines()
    links.insert(2, links[1].rpartition(",")[0] + "," + links[2].rpartition(",")[2])
    (tmp_path / "links.csv").write_text("\n".join(links) + "\n")
    from certify.spec import load_spec
    error = refused(load_spec, spec, error=SpecError)
    assert error.file == "links.csv, row 2" and "given twice" in error.message


@pytest.mark.parametrize("slot", ["0", "01", "33", "x", "1.0", " 1"])
def test_a_slot_outside_1_to_the_limit_is_refused(tmp_path, slot):
    spec = write_building(tmp_path, 6)
    links = (tmp_path / "links.csv").read_text().splitlines()
    target, _, source = links[1].split(",")
    links[1] = f"{target},{slot},{source}"
    (tmp_path / "links.csv").write_text("\n".join(links) + "\n")
    from certify.spec import load_spec
    error = refused(load_spec, spec, error=SpecError)
    assert (error.file, error.value) == ("links.csv, row 1", slot)


def test_merged_parameters_keep_the_table_texts_and_share_repeats(signed):
    payload = json.loads(read_envelope((signed / "out/b.cert").read_bytes()).payload)
    net = load_network(payload["network"], base=signed, signed=True)
    merged = tables.merge_parameters(payload, net, net.quotient(), signed / "out")
    rows = [r.split(",") for r in (signed / "out/b.parameters.csv").read_text().splitlines()[1:]]
    assert len(rows) == len(merged["parameters"]) - len(payload["parameters"]) > 0
    for cells in rows:
        got = merged["parameters"][cells[0]]
        assert [got[k] for k in tables.PARAMETER_COLUMNS[1:6]] == cells[1:6]
        assert got["eta_x_max"] is got["eta_x"] or got["eta_x_max"] != got["eta_x"]
        assert list(got["phi"].values()) == (cells[6].split(" ") if cells[6] else [])
    table = [e for e in merged["small_gain"] if e not in payload["small_gain"]]
    assert table and len({e["lambda"] for e in table}) == len({id(e["lambda"]) for e in table})

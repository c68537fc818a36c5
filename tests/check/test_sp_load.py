"""Fast table loading keeps every refusal: rows and limits, shared values, sorted edges.

`read_table` streams a table; these tests pin that it sees exactly the
rows, row numbers and refusals of a plain reference reader, and that the
faster node, edge and parameter reading keeps every refusal.
"""

import hashlib

import pytest
from hypothesis import example, given, settings, strategies as st

from certify.check import tables
from certify.check.errors import SpecError
from certify.check.network import Edge, Quotient, load_network
from tests.check.test_tables import signed  # noqa: F401  (a designed 40-room building)
from tests.helpers import refused
from tests.test_tables_spec import write_building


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


@given(st.lists(st.tuples(st.sampled_from("abc"), st.sampled_from("abc"), st.integers(0, 2)),
                max_size=12))
def test_quotient_edges_sort_by_target_source_slot(raw):
    edges = [Edge(*e) for e in raw]
    q = Quotient({}, tuple(edges))
    assert list(q.edges) == sorted(edges, key=lambda e: (e.target, e.source, e.slot))


def test_a_folded_network_lists_each_edge_once_in_order(tmp_path):
    net = load_network({
        "classes": {"c": {"states": ["x"], "inputs": [], "internal": ["w1", "w2"],
                          "outputs": ["y"], "dynamics": {"x": "x/4 + w1/4 + w2/4"},
                          "output_map": {"y": "x"}, "state_set": {"x": [-1, 1]},
                          "input_set": {}, "safe_set": {"x": [-1, 1]}, "lyapunov": "inf_norm",
                          "gains": {g: "r" for g in ("psi_lower", "psi_upper", "kappa",
                                                     "rho_w", "rho_u", "gamma_hat", "ell")}}},
        "subnetworks": {"G": {"period": 1, "residues": ["c"], "offsets": {"c": [-1, 1]},
                              "exceptions": {}}},
        "links": [{"source": "G:1", "target": "G", "cell": 0}]})
    q = net.quotient()
    # every cell it visits feeds the one node through both slots: two edges, not one per cell
    assert q.edges == (Edge("G.c", "G.c", 0), Edge("G.c", "G.c", 1))


def test_merged_parameters_keep_the_table_texts_and_share_repeats(signed):
    import json
    from certify.check.envelope import read_envelope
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

"""What the kernel's table reader accepts: paths, bytes and headers."""

import pytest

from certify.check import tables
from certify.check.errors import SpecError


def _keep(rows):
    return lambda n, cells, header: rows.append((n, cells))


def test_a_table_in_a_subdirectory_is_read(tmp_path):
    # A relative path of several parts is split at "/" and each part checked.
    (tmp_path / "data").mkdir()
    (tmp_path / "data" / "t.csv").write_bytes(b"a,b\n1,2\n")
    rows = []
    got = tables._read("data/t.csv", "tables.nodes", tmp_path, ("a", "b"), _keep(rows), False)
    assert (got["path"], got["rows"], rows) == ("data/t.csv", 1, [(1, ["1", "2"])])


def test_bytes_that_are_not_utf8_reach_the_row_check_not_a_traceback(tmp_path):
    # An invalid byte is read as U+FFFD, so the row's own check refuses it by row.
    path = tmp_path / "t.csv"
    path.write_bytes(b"a,b\n1,\xff\n")
    rows = []
    assert tables.read_table(path, "t.csv", ("a", "b"), _keep(rows))[1] == 1
    assert rows == [(1, ["1", "\ufffd"])]
    with pytest.raises(SpecError) as err:
        tables.read_table(path, "t.csv", ("a", "b"), lambda n, c, h: tables._fail("bad", c[1]))
    assert (err.value.file, err.value.value) == ("t.csv, row 1", "\ufffd")


@pytest.mark.parametrize("more", [False, True])
def test_a_column_after_the_header_is_refused_unless_more_are_allowed(tmp_path, more):
    path = tmp_path / "t.csv"
    path.write_bytes(b"a,b,c\n1,2,3\n")
    rows = []
    read = lambda: tables.read_table(path, "t.csv", ("a", "b"), _keep(rows), more=more)
    if more:
        assert read()[1] == 1 and rows == [(1, ["1", "2", "3"])]
    else:
        with pytest.raises(SpecError) as err:
            read()
        assert (err.value.file, err.value.value, rows) == ("t.csv, header", "a,b,c", [])

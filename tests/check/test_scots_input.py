"""SCOTS files as strangers write them: streamed, bounded, exact grids.

These are to join tests/check/test_scots.py once that file has moved
there (another helper owns it this stop).
"""

import pytest

from certify.check.errors import FormatError
from certify.check.scots import MAX_LINE, parse_scots
from tests.helpers import SCOTS_TEXT, _lower_left


def test_a_scots_file_is_streamed_and_bounded_line_by_line():
    """Before: a 100 MB SCOTS file was split into a tuple per line first (5.7 GB)."""
    end = SCOTS_TEXT.rindex("#END")
    # #BEGIN is line 38: then 101 grid points and 256 lines besides at most.
    with pytest.raises(FormatError, match="line 396: more lines than the grid has points"):
        parse_scots(SCOTS_TEXT[:end] + "\n" * 10 ** 6 + SCOTS_TEXT[end:])
    with pytest.raises(FormatError, match=f"line 138: longer than {MAX_LINE} bytes"):
        parse_scots(SCOTS_TEXT[:end] + "1 " * MAX_LINE + "\n" + SCOTS_TEXT[end:])
    with pytest.raises(FormatError, match="line 3: not ASCII text"):
        parse_scots(SCOTS_TEXT.replace("#SCOTS:STATE_SPACE", "#SCOTS:STATE_SPACE\u00a0"))


def test_a_scots_corner_is_the_double_of_a_grid_point_or_refused():
    """Before: 4e-8 off the grid was snapped, and the file judged on other cells."""
    with pytest.raises(FormatError) as info:
        parse_scots(_lower_left("5.00000004"))
    assert str(info.value) == ("state space: LOWER_LEFT is not a grid point (a multiple of "
                               "ETA) as a double (value: 5.00000004). Fix: the nearest grid "
                               "point is 50·1/10 = 5")
    with pytest.raises(FormatError, match="UPPER_RIGHT is not a grid point"):
        parse_scots(SCOTS_TEXT.replace("\n15\n", "\n15.000000000000004\n", 1))
    # Exactly: the double nearest 51/10, and the one SCOTS computes as 51 * 0.1.
    for text in ("5.1", "5.0999999999999996", "5.1000000000000005"):
        body = _lower_left(text).replace("#BEGIN:101 2", "#BEGIN:100 2").replace("\n99 0 \n", "\n")
        assert parse_scots(body).grid.first == (51,)
    with pytest.raises(FormatError, match="LOWER_LEFT is not a grid point"):
        parse_scots(_lower_left("5.1000000000000014"))          # two doubles further


def test_the_byte_bound_of_a_scots_file_is_inclusive(monkeypatch):
    import io

    from certify.check import scots
    monkeypatch.setattr(scots, "MAX_BYTES", 10)
    lines = scots.Lines(io.BytesIO(b"a\n" * 5))
    assert [lines.read() for _ in range(6)] == [(n, "a") for n in range(1, 6)] + [None]
    lines = scots.Lines(io.BytesIO(b"a\n" * 5 + b"b"))
    [lines.read() for _ in range(5)]
    with pytest.raises(FormatError) as info:
        lines.read()
    assert info.value.message == "line 6: the file passes 10 bytes"

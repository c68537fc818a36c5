"""SCOTS v0.2 interop: shortest-decimal doubles, reading, writing."""

import io
import math
from fractions import Fraction
from pathlib import Path

import numpy as np
import pytest
from hypothesis import example, given
from hypothesis import strategies as st

from certify.synthesis.abstraction import abstract
from certify.check.controller import read_controller
from certify.check.scots import MAX_LINE, Lines, _floor_log, parse_scots, shortest_decimal
from certify.check.errors import FormatError
from certify.synthesis.controller_file import read_local, scots_eta, scots_text
from certify.spec import load_spec
from certify.synthesis.safety import LocalController, synthesize_safety
from tests.helpers import SCOTS_TEXT, _lower_left

ROOT = Path(__file__).parents[2]
CASE = ROOT / "examples" / "road_traffic" / "network.toml"
SCOTS = ROOT / "tests" / "data" / "controllers" / "traffic_g1_odd_eta0.1.scs"
F = Fraction


@pytest.fixture(scope="module")
def scots():
    return read_controller(SCOTS.read_bytes(), str(SCOTS))


@pytest.fixture(scope="module")
def ours():
    return synthesize_safety(abstract(load_spec(CASE).quotient(), "G1.odd", F(1, 10)))


@given(st.floats(allow_nan=False, allow_infinity=False))
@example(0.1)
@example(5e-324)                  # the smallest subnormal
@example(2.2250738585072014e-308)
@example(1.7976931348623157e308)  # the largest double: 17 digits must not overflow
@example(5.1000000000000005)      # 51·0.1 in doubles, as SCOTS prints k·η
def test_shortest_decimal_is_the_repr_of_the_double(x):
    assert shortest_decimal(format(x, ".17g")) == Fraction(repr(x))
    assert shortest_decimal(repr(x)) == Fraction(repr(x))


def test_scots_doubles_read_exactly():
    assert shortest_decimal("0.10000000000000001") == F(1, 10)
    assert shortest_decimal("0.33333333333333331") == F(3333333333333333, 10 ** 16)
    assert shortest_decimal("1e-400") == 0
    for bad in ("0x1p-3", "nan", "inf", "1.0.0", "", "1" * 50):
        with pytest.raises(FormatError):
            shortest_decimal(bad)


def test_the_sample_is_byte_for_byte_the_file_scots_wrote():
    import hashlib
    import re
    provenance = (SCOTS.parent / "PROVENANCE.md").read_text(encoding="utf-8")
    stated = re.search(r"sha256 ([0-9a-f]{64})", provenance).group(1)
    assert hashlib.sha256(SCOTS.read_bytes()).hexdigest() == stated


def test_the_real_scots_file(scots):
    assert scots.grid.eta == (F(1, 10),) and scots.grid.first == (50,)
    assert scots.grid.count == (101,) and scots.inputs == ((F(0),), (F(1),))
    assert sorted(scots.winning) == list(range(1, 100))
    assert {scots.winning[i] for i in range(1, 14)} == {(1,)}
    assert {scots.winning[i] for i in range(14, 46)} == {(0, 1)}
    assert {scots.winning[i] for i in range(46, 100)} == {(0,)}


def test_our_controller_contains_every_scots_pair(scots, ours):
    assert ours.grid == scots.grid
    pairs = [(i, j) for i, js in scots.winning.items() for j in js]
    assert pairs and all(ours.allowed[i, j] for i, j in pairs)
    # and is no larger: both are the maximal safety controller of this cell.
    assert int(ours.allowed.sum()) == len(pairs)


def test_writing_scots_reproduces_the_real_file(ours):
    strip = lambda text: [line.rstrip() for line in text.splitlines()]  # noqa: E731
    assert strip(scots_text(ours)) == strip(SCOTS.read_text())


def test_scots_round_trip_in_two_dimensions(tmp_path):
    from certify.check.controller import Grid
    grid = Grid((F(1, 4), F(1, 2)), (-3, 2), (5, 3))
    inputs = tuple((F(a), F(b)) for b in (0, 1) for a in (0, 2))   # first input fastest
    rng = np.random.default_rng(1)
    allowed = rng.random((grid.size, len(inputs))) < 0.4
    ctrl = LocalController(None, None, grid, inputs, allowed)
    path = tmp_path / "c.scs"
    path.write_text(scots_text(ctrl))
    back = read_local(path)
    assert back.grid == grid
    for i in range(grid.size):
        got = {back.inputs[j] for j in np.flatnonzero(back.allowed[i])}
        assert got == {inputs[j] for j in np.flatnonzero(allowed[i])}


@given(st.fractions(F(1, 10 ** 6), F(10), max_denominator=10 ** 6))
@example(F(1, 3))
@example(F(1, 10))
def test_scots_eta_is_never_coarser(eta):
    e = scots_eta(eta)
    assert 0 < e <= eta and eta - e < eta * F(1, 10 ** 14)
    assert shortest_decimal(format(float(e), ".17g")) == e


@pytest.mark.parametrize("edit, line, value", [
    (lambda t: t.replace("#BEGIN:101 2", "#BEGIN:100 2"), 38, "#BEGIN:100 2"),
    (lambda t: t.replace("\n99 0 \n", "\n99 0 \n101 0 \n"), 138, "101 0"),    # out of range
    (lambda t: t.replace("\n98 0 \n", "\n98 0 \n98 0 \n"), 137, "98 0"),      # repeated
    (lambda t: t.replace("\n98 0 \n", "\n98 0 7 \n"), 136, "98 0 7"),        # a bad input
    (lambda t: t.replace("\n15\n", "\n15.05\n", 1), None, "15.05"),         # not a grid point
    (lambda t: t.replace("0.10000000000000001", "-0.1"), None, "-1/10"),      # eta not positive
    (lambda t: t + "extra\n", 139, "extra"),                                  # after #END
    (lambda t: t.replace("#MEMBER:DIM\n1", "#MEMBER:DIM\n12", 1), 6, "12"),    # dimension
])
def test_malformed_scots_files_are_refused(edit, line, value):
    text = edit(SCOTS.read_text())
    with pytest.raises(FormatError) as info:
        parse_scots(text)
    assert (info.value.key, info.value.value) == (None, value)
    # The line of the fault, or the header block it is in.
    assert info.value.message.startswith(f"line {line}: " if line else "state space: ")


def test_scots_lower_left_printed_as_a_double_product_snaps_to_the_grid():
    text = SCOTS.read_text().replace("#VECTOR:LOWER_LEFT\n#BEGIN:1\n5\n",
                                     "#VECTOR:LOWER_LEFT\n#BEGIN:1\n5.1000000000000005\n")
    text = text.replace("#BEGIN:101 2", "#BEGIN:100 2").replace("\n99 0 \n", "\n")
    ctrl = parse_scots(text)
    assert ctrl.grid.first == (51,) and ctrl.grid.count == (100,)
    assert math.isclose(float(ctrl.grid.point(0)[0]), 5.1)


# --- the reader's bounds and refusals (from the former test_scots_input.py) ---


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


def test_an_upper_right_corner_as_scots_multiplies_it_in_doubles_is_read():
    # 51 * 0.1 in doubles is 5.1000000000000005, not the double nearest 51/10
    # (5.1), nor 5 + 1 * 0.1: SCOTS writes k * eta computed in doubles.
    import io

    from certify.check import scots

    def grid(hi):
        text = ("#SCOTS:STATE_SPACE\n#TYPE:UNIFORMGRID\n#MEMBER:DIM\n1\n#VECTOR:ETA\n#BEGIN:1\n0.1\n#END\n"
                "#VECTOR:LOWER_LEFT\n#BEGIN:1\n5\n#END\n"
                f"#VECTOR:UPPER_RIGHT\n#BEGIN:1\n{hi}\n#END\n")
        return scots._scots_grid(scots.Lines(io.BytesIO(text.encode())), "#SCOTS:STATE_SPACE",
                                "state space")
    assert repr(51 * 0.1) == "5.1000000000000005"
    for hi in ("5.1", "5.1000000000000005"):
        assert (grid(hi).first, grid(hi).count) == ((50,), (2,)), hi
    with pytest.raises(FormatError) as info:
        grid("5.100000000000001")                    # two doubles further
    assert info.value.value == "5.100000000000001"


def test_a_long_begin_line_is_shown_cut_to_forty_characters():
    from certify.check.errors import SHOWN
    long = "#BEGIN:100 2" + " " * 60 + "x"
    with pytest.raises(FormatError) as info:
        parse_scots(SCOTS_TEXT.replace("#BEGIN:101 2", long))
    # The field holds the line; the message shows its first SHOWN characters.
    assert info.value.value.startswith("#BEGIN:100 2") and SHOWN == 40
    assert f"(value: {long[:SHOWN]})" in str(info.value) and long not in str(info.value)


# A file that ends early, `_floor_log` and the shortest decimal at a power of
# two (names imported from certify.check.scots: `scots` is this file's fixture).

def test_a_scots_file_that_ends_early_names_what_was_expected():
    lines = Lines(io.BytesIO(b"a\n\n"))
    assert lines.read("x") == (1, "a")
    with pytest.raises(FormatError) as info:
        lines.read("#END")
    assert info.value.message == "unexpected end of file, expected #END"
    assert Lines(io.BytesIO(b"")).read() is None


def _floor_log_before(q, base):
    """scots._floor_log as it was first: correct the length estimate both ways, stepwise."""
    e = q.numerator.bit_length() - q.denominator.bit_length() if base == 2 else \
        len(str(q.numerator)) - len(str(q.denominator))
    while F(base) ** e > q:
        e -= 1
    while F(base) ** (e + 1) <= q:
        e += 1
    return e


_positive = st.builds(F, st.integers(1, 10 ** 40), st.integers(1, 10 ** 40)) | st.builds(
    lambda n, k: F(n) * F(2) ** k, st.integers(1, 2 ** 60), st.integers(-1100, 1100))


@given(q=_positive, base=st.sampled_from((2, 10)))
@example(q=F(1), base=2)
@example(q=F(1), base=10)
@example(q=F(999, 1000), base=10)
@example(q=F(10 ** 9), base=10)
@example(q=F(2 ** 53 - 1, 2 ** 1074), base=2)
@example(q=F(1, 3), base=2)
def test_floor_log_reads_the_estimate_once_as_the_stepwise_version_did(q, base):
    e = _floor_log(q, base)
    assert e == _floor_log_before(q, base)
    assert F(base) ** e <= q < F(base) ** (e + 1)


@given(st.floats(allow_nan=False, allow_infinity=False) | st.builds(
    lambda k, sign: sign * 2.0 ** k, st.integers(-1074, 1023), st.sampled_from((1, -1))))
@example(2.0 ** -24)   # 5.9604644775390625e-08: repr ...063; the nearest 16 digits ...062 fail
@example(0.1)
def test_the_shortest_decimal_is_reprs_also_at_a_power_of_two(x):
    # Before: round() to the nearest candidate only, so for 2^-24 no 16-digit
    # decimal was found and the double itself (17 digits) came back.
    assert shortest_decimal(format(x, ".17g")) == F(repr(x))
    assert shortest_decimal(repr(x)) == F(repr(x))


@pytest.mark.parametrize("where", ["header", "body"])
def test_text_that_is_not_unicode_is_refused_as_a_format_error(where):
    """A lone surrogate (text decoded with surrogateescape) is a FormatError, not UnicodeError."""
    bad = "#SCOTS:v0.2\ud800\n" + SCOTS_TEXT.split("\n", 1)[1] if where == "header" else \
        SCOTS_TEXT.replace("#TYPE:STATICCONTROLLER", "#TYPE:STATICCONTROLLER\ud800", 1)
    assert bad != SCOTS_TEXT
    with pytest.raises(FormatError):
        parse_scots(bad)

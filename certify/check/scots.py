"""SCOTS v0.2 StaticController files, read exactly.

SCOTS prints doubles at 17 digits (``0.10000000000000001``); each is read
as the shortest decimal that rounds to the same double (``0.1``), then
exactly as a Fraction. That is computed here in integer arithmetic, no
float is ever formed. The file is streamed line by line, bounded in line
length, line count and bytes before any cell is stored.
"""

from __future__ import annotations

import io
import re
from fractions import Fraction

from .controller import MAX_BYTES, MAX_DIM, MAX_GRID, MAX_INPUTS, Controller, check_grid
from .errors import FormatError

__all__ = ["parse_scots", "shortest_decimal", "Lines", "MAX_LINE", "MAX_HEADER_LINES"]

MAX_LINE = 1 << 16         # a line of a SCOTS file
MAX_HEADER_LINES = 256     # lines of a SCOTS file besides one per grid point

_DECIMAL = re.compile(r"[-+]?(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][-+]?[0-9]{1,4})?")


def _floor_log(q, base):
    """Return the integer e with base**e <= q < base**(e + 1), q > 0.

    With n < base**a and base**(b - 1) <= d for a and b the lengths of
    q = n/d in that base, a - b is the answer or one more.
    """
    e = q.numerator.bit_length() - q.denominator.bit_length() if base == 2 else \
        len(str(q.numerator)) - len(str(q.denominator))
    return e - (Fraction(base) ** e > q)


def _nearest_double(q):
    """Round a rational to the nearest IEEE double, exactly."""
    e = max(_floor_log(abs(q), 2), -1022) if q else -1022   # below 2^-1022: spacing 2^-1074
    scale = Fraction(2) ** (e - 52)
    value = round(q / scale) * scale   # to even at a tie, symmetric in the sign
    if abs(value) >= 2 ** 1024:
        # str() of the rational could pass Python's 4300-digit limit: give its size.
        raise FormatError("number too large for a double", value=f"about 2^{e}",
                          fix="a double is below 2^1024 (about 1.8e308)")
    return value


def _double(text):
    """Return the double nearest to a decimal, exactly."""
    if len(text) > 40 or not _DECIMAL.fullmatch(text):
        raise FormatError("not a decimal number", value=text)
    return _nearest_double(Fraction(text))


def shortest_decimal(text):
    """Read a decimal as the shortest decimal of its nearest double.

    Parameters
    ----------
    text : str
        A decimal such as ``0.10000000000000001`` (as SCOTS prints).

    Returns
    -------
    Fraction
        The shortest decimal that rounds to the same double (what Python's
        ``repr`` of the double prints), exactly: ``1/10`` for the example.
    """
    double = _double(text)
    top = _floor_log(abs(double), 10) if double else 0   # 0 is its own one-digit decimal
    for digits in range(1, 18):   # 17 significant digits always round-trip a double
        step = Fraction(10) ** (top - digits + 1)
        near = round(double / step)
        other = near + 1 if near * step < double else near - 1
        # the nearest first; at a power of two only the other neighbour may round-trip
        for candidate in (near * step, other * step):
            if digits == 17 or abs(candidate) < 2 ** 1024 and _nearest_double(candidate) == double:
                return candidate


class Lines:
    """The non-blank lines of a stream, stripped, bounded in length and number."""

    def __init__(self, fh):
        self.fh, self.n, self.size, self.most = fh, 0, 0, MAX_HEADER_LINES

    def read(self, what=None):
        """Return the next (line number, text), at the end None, or refuse it expecting `what`."""
        while raw := self.fh.readline(MAX_LINE + 1):
            self.n, self.size = self.n + 1, self.size + len(raw)
            if len(raw) > MAX_LINE or self.n > self.most or self.size > MAX_BYTES:
                raise FormatError(f"line {self.n}: " + (
                    f"longer than {MAX_LINE} bytes" if len(raw) > MAX_LINE else
                    "more lines than the grid has points" if self.n > self.most else
                    f"the file passes {MAX_BYTES} bytes"), fix="give the file SCOTS wrote")
            if raw.strip():
                if not raw.isascii():
                    raise FormatError(f"line {self.n}: not ASCII text")
                return self.n, raw.strip().decode("ascii")
        if what:
            raise FormatError(f"unexpected end of file, expected {what}")
        return None

    def expect(self, *tags, comments=False):
        for tag in tags:
            n, line = self.read(tag)
            while comments and line.startswith("#SCOTS:"):   # a comment line SCOTS writes
                n, line = self.read(tag)
            if line != tag:
                raise FormatError(f"line {n}: expected {tag!r}", value=line)

    def block(self, tag):
        self.expect(tag)
        n, line = self.read("#BEGIN:n")
        if not (m := re.fullmatch(r"#BEGIN:([0-9]{1,2})", line)):
            raise FormatError(f"line {n}: expected #BEGIN:n after {tag}", value=line)
        values = [self.read("a number")[1] for _ in range(int(m.group(1)))]
        self.expect("#END")
        return values


def _on_grid(what, tag, text, k, eta, doubles):
    # Judged as written: the double nearest to the grid point k·η, or the one
    # SCOTS computes for it in doubles; no tolerance beyond that.
    if _double(text) not in {_nearest_double(v) for v in doubles}:
        raise FormatError(f"{what}: {tag} is not a grid point (a multiple of ETA) as a double",
                          value=text, fix=f"the nearest grid point is {k}·{eta} = {k * eta}")


def _scots_grid(lines, section, what, most=MAX_GRID):
    lines.expect(section, "#TYPE:UNIFORMGRID", "#MEMBER:DIM")
    n, line = lines.read("the dimension")
    if not re.fullmatch(r"[1-9]", line) or int(line) > MAX_DIM:
        raise FormatError(f"line {n}: {what} dimension must be 1..{MAX_DIM}", value=line[:20])
    eta, lower, upper = (lines.block(t) for t in
                         ("#VECTOR:ETA", "#VECTOR:LOWER_LEFT", "#VECTOR:UPPER_RIGHT"))
    if not len(eta) == len(lower) == len(upper) == int(line):
        raise FormatError(f"{what}: ETA, LOWER_LEFT and UPPER_RIGHT need {line} entries")
    grid = []
    for e_text, lo, hi in zip(eta, lower, upper):
        e, d_e = shortest_decimal(e_text), _double(e_text)
        if e <= 0:
            raise FormatError(f"{what}: grid spacing must be positive", value=str(e))
        k0, k1 = round(_double(lo) / e), round(_double(hi) / e)
        _on_grid(what, "LOWER_LEFT", lo, k0, e, (k0 * e, k0 * d_e))
        _on_grid(what, "UPPER_RIGHT", hi, k1, e, (k1 * e, k1 * d_e,
                                                  _double(lo) + _nearest_double((k1 - k0) * d_e)))
        if k1 < k0 or k1 - k0 + 1 > MAX_GRID:
            raise FormatError(f"{what}: empty or too large grid", value=f"{lo}..{hi}")
        grid.append((e, k0, k1 - k0 + 1))
    return check_grid(*zip(*grid), most)


def parse_scots(text, max_grid=MAX_GRID):
    """Parse a SCOTS v0.2 StaticController file (``#SCOTS:v0.2``), streamed."""
    lines = text if isinstance(text, Lines) else Lines(io.BytesIO(text.encode("utf-8", "replace")))
    lines.expect("#SCOTS:v0.2", "#TYPE:STATICCONTROLLER")
    grid = _scots_grid(lines, "#SCOTS:STATE_SPACE", "state space", max_grid)
    ugrid = _scots_grid(lines, "#SCOTS:INPUT_SPACE", "input space")
    if ugrid.size > MAX_INPUTS:
        raise FormatError(f"more than {MAX_INPUTS} inputs", value=ugrid.size)
    inputs = tuple(ugrid.point(j) for j in range(ugrid.size))
    lines.expect("#TYPE:WINNINGDOMAIN")
    lines.expect("#MATRIX:DATA", comments=True)
    n, line = lines.read("#BEGIN:N M")
    m = re.fullmatch(r"#BEGIN:([0-9]{1,9})\s+([0-9]{1,5})", line)
    if not m or int(m.group(1)) != grid.size or int(m.group(2)) != ugrid.size:
        raise FormatError(f"line {n}: expected #BEGIN:{grid.size} {ugrid.size} "
                          "(grid points and inputs)", value=line)
    lines.most = n + grid.size + MAX_HEADER_LINES      # one line per grid point at most
    winning = {}
    while (row := lines.read("#END"))[1] != "#END":
        n, line = row
        fields = line.split()
        if not all(re.fullmatch(r"[0-9]{1,9}", f) for f in fields) or len(fields) > ugrid.size + 1:
            raise FormatError(f"line {n}: expected 'state input input ...' indices", value=line)
        i, allowed = int(fields[0]), sorted({int(f) for f in fields[1:]})
        if i >= grid.size or i in winning or any(j >= ugrid.size for j in allowed) \
                or len(allowed) != len(fields) - 1:
            raise FormatError(f"line {n}: state index out of range, repeated, or bad inputs",
                              value=line)
        if allowed:
            winning[i] = tuple(allowed)
    if (extra := lines.read()) is not None:
        raise FormatError(f"line {extra[0]}: unexpected text after #END", value=extra[1])
    return Controller("scots", None, None, None, grid, inputs, winning)


"""Exact checking of local safety controllers against a certificate.

A local controller is a uniform grid, the finite input alphabet, and for
every winning cell the inputs it allows. The check is that of the safety
controller Definition (the one before (32)), on whole cells and in exact
rationals:

* the controller is for the node it is checked as, and its spacing is no
  coarser than the certificate's η^x (finer is fine: (19) is monotone);
* (i) every winning cell lies inside the node's safe set, and every input
  it allows lies in the class's input set;
* (ii) for every winning cell and every input it allows, the image of the
  whole cell under f, for all internal inputs in the hull of the
  in-neighbours' output images of their safe sets (assume-guarantee, the
  Remark after that Definition), lies in the union of winning cells.

Grid semantics (as SCOTS v0.2): grid points are the multiples k·η of the
spacing, one index k per state dimension; the point k·η stands for the
closed cell [k·η − η/2, k·η + η/2]. Cells are numbered from the first
grid point with the first dimension running fastest.

Images: for affine f the image box is the exact interval hull (from the
affine coefficients); otherwise ``expr.interval`` gives a sound rational
enclosure. A box lies in the union of winning cells when every cell whose
interior it meets is winning; an image that is flat on a cell face must be
covered on both sides (conservative only on that measure-zero case).

Files: certify's own JSON format (``certify-controller/1``, see
``certify/controller_file.py``) and SCOTS v0.2 StaticController text.
SCOTS prints doubles at 17 digits (``0.10000000000000001``); each is read
as the shortest decimal that rounds to the same double (``0.1``), then
exactly as a Fraction. That is computed here in integer arithmetic, no
float is ever formed.
"""

from __future__ import annotations

import io
import re
from array import array
from dataclasses import dataclass
from fractions import Fraction

from . import expr
from .envelope import read_json
from .errors import FormatError
from .rational import read_rational

__all__ = ["Grid", "Controller", "Offence", "ControllerVerdict", "read_controller",
           "parse_certify", "parse_scots", "shortest_decimal", "internal_box",
           "image_box", "check_controller", "grid_limit", "FORMAT", "KINDS", "MAX_BYTES",
           "MAX_GRID", "MAX_INPUTS"]

FORMAT = "certify-controller/1"
MAX_BYTES = 256 << 20      # a SCOTS file, read line by line
MAX_JSON_BYTES = 8 << 20   # a certify controller, parsed whole
MAX_LINE = 1 << 16         # a line of a SCOTS file
MAX_HEADER_LINES = 256     # lines of a SCOTS file besides one per grid point
MAX_GRID = 10_000_000      # grid points of one controller
MAX_INPUTS = 4096          # inputs of the alphabet
MAX_DIM = 8
REFINE = 16                # a controller's grid points per point of the certificate's
# Offence kind -> the hypothesis of the controller Proposition it refutes
# (proofs/controller.py; the drift test keeps the two equal). The other
# kinds (node, class, grid, input) reject a controller before the check.
KINDS = {"safe_set": "Def. safety controller", "image": "Def. safety controller"}


# -- numbers ----------------------------------------------------------------

_DECIMAL = re.compile(r"[-+]?(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][-+]?[0-9]{1,4})?")


def _floor_log(q, base):
    """Return the integer e with base**e <= q < base**(e + 1), q > 0."""
    e = q.numerator.bit_length() - q.denominator.bit_length() if base == 2 else \
        len(str(q.numerator)) - len(str(q.denominator))
    while Fraction(base) ** e > q:
        e -= 1
    while Fraction(base) ** (e + 1) <= q:
        e += 1
    return e


def _round_half_even(q):
    n = q.numerator // q.denominator
    rest = q - n
    if rest > Fraction(1, 2) or (rest == Fraction(1, 2) and n % 2):
        n += 1
    return n


def _nearest_double(q):
    """Round a rational to the nearest IEEE double, exactly."""
    if q == 0:
        return Fraction(0)
    sign, q = (1, q) if q > 0 else (-1, -q)
    e = max(_floor_log(q, 2), -1022)     # below 2^-1022 the spacing stays 2^-1074
    scale = Fraction(2) ** (e - 52)
    value = _round_half_even(q / scale) * scale
    if value >= Fraction(2) ** 1024:
        # str() of the rational could pass Python's 4300-digit limit: give its size.
        raise FormatError("number too large for a double", value=f"about 2^{e}",
                          fix="a double is below 2^1024 (about 1.8e308)")
    return sign * value


def _double(text):
    """Return the double nearest to a decimal, exactly."""
    if len(text) > 40 or not _DECIMAL.fullmatch(text):
        raise FormatError("not a decimal number", value=text[:40])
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
    if double == 0:
        return Fraction(0)
    sign, v = (1, double) if double > 0 else (-1, -double)
    top = _floor_log(v, 10)
    for digits in range(1, 18):
        step = Fraction(10) ** (top - digits + 1)
        candidate = _round_half_even(v / step) * step
        if candidate < Fraction(2) ** 1024 and _nearest_double(candidate) == v:
            return sign * candidate
    return sign * v   # unreachable: 17 digits always round-trip


# -- records ----------------------------------------------------------------

@dataclass(frozen=True)
class Grid:
    """A uniform grid: points k·η for k = first .. first + count − 1."""

    eta: tuple       # Fraction per state dimension
    first: tuple     # int per dimension
    count: tuple     # int per dimension

    @property
    def size(self):
        """Return the number of grid points."""
        n = 1
        for c in self.count:
            n *= c
        return n

    def unravel(self, index):
        """Return the integer grid coordinates k of a cell index."""
        ks = []
        for first, count in zip(self.first, self.count):
            index, r = divmod(index, count)
            ks.append(first + r)
        return tuple(ks)

    def ravel(self, ks):
        """Return the cell index of grid coordinates, or None if outside."""
        index, stride = 0, 1
        for k, first, count in zip(ks, self.first, self.count):
            if not first <= k < first + count:
                return None
            index += (k - first) * stride
            stride *= count
        return index

    def cell(self, index):
        """Return the closed cell of an index, as (lo, hi) per dimension."""
        return tuple((k * e - e / 2, k * e + e / 2) for k, e in zip(self.unravel(index), self.eta))

    def point(self, index):
        """Return the grid point of an index."""
        return tuple(k * e for k, e in zip(self.unravel(index), self.eta))


@dataclass(frozen=True)
class Controller:
    """A local controller as read from a file."""

    source: str          # "certify" or "scots"
    node: object         # the quotient node name it was made for, or None
    cls: object          # its class name, or None
    payload_sha256: object
    grid: Grid
    inputs: tuple        # input vectors, tuples of Fraction
    winning: dict        # cell index -> tuple of input indices (sorted, non-empty)


@dataclass(frozen=True)
class Offence:
    """Why a controller is not safe: the first offending cell or field."""

    kind: str            # node, class, grid, safe_set, input, image
    message: str
    cell: object = None  # cell index
    point: object = None
    input: object = None
    image: object = None
    reaches: object = None

    def to_json(self):
        """Return a JSON-ready dict with rationals as strings."""
        def text(v):
            if isinstance(v, Fraction):
                return str(v)
            if isinstance(v, tuple):
                return [text(x) for x in v]
            return v
        out = {k: text(getattr(self, k)) for k in
               ("kind", "message", "cell", "point", "input", "image", "reaches")}
        out["equation"] = KINDS.get(self.kind)
        return out


@dataclass(frozen=True)
class ControllerVerdict:
    """The result of checking one controller."""

    node: str
    cells: int
    pairs: int
    offence: object      # an Offence, or None when safe
    notes: tuple = ()

    @property
    def safe(self):
        """Return whether the controller passed every check."""
        return self.offence is None


# -- reading ----------------------------------------------------------------

def read_controller(data, name="controller", max_grid=MAX_GRID):
    """Read a controller file in certify's format or SCOTS v0.2.

    Parameters
    ----------
    data : bytes or binary file
        The file contents, or the file open for reading (streamed).
    name : str
        The file name, for error messages.
    max_grid : int
        The most grid points accepted (`grid_limit`), checked before any
        cell is read.

    Returns
    -------
    Controller

    Raises
    ------
    FormatError
        If the file cannot be read; the message names the file and line.
    """
    if isinstance(data, (bytes, bytearray)) or not hasattr(data, "read"):
        if len(data) > MAX_BYTES:
            raise FormatError(f"controller file larger than {MAX_BYTES} bytes", file=name)
        data = io.BytesIO(data)
    head = data.read(1024)
    try:
        if head.lstrip().startswith(b"{"):
            return parse_certify(head + data.read(MAX_JSON_BYTES + 1 - len(head)), max_grid)
        if head.lstrip().startswith(b"#SCOTS:"):
            return parse_scots(_Lines(data, head), max_grid)
    except FormatError as err:
        err.file = name
        err.args = (err.render(),)
        raise
    raise FormatError("neither a certify controller (JSON) nor a SCOTS v0.2 file",
                      file=name, fix="give a file written by certify synthesize or SCOTS v0.2")


def _int(value, key, lo, hi):
    if isinstance(value, bool) or not isinstance(value, int) or not lo <= value <= hi:
        raise FormatError(f"expected an integer in [{lo}, {hi}]", key=key, value=repr(value)[:40])
    return value


def _list(value, key, most):
    if not isinstance(value, list) or len(value) > most:
        raise FormatError(f"expected a list of at most {most} entries", key=key,
                          value=repr(value)[:40])
    return value


def _check_grid(eta, first, count, most=MAX_GRID):
    if not 1 <= len(eta) <= MAX_DIM or not len(eta) == len(first) == len(count):
        raise FormatError(f"a grid needs 1 to {MAX_DIM} dimensions, equal in eta, first, count",
                          key="grid")
    if any(e <= 0 for e in eta):
        raise FormatError("grid spacing must be positive", key="grid.eta",
                          value=[str(e) for e in eta])
    grid = Grid(tuple(eta), tuple(first), tuple(count))
    table = 1
    for c in count:
        table *= c + 1
    # The check keeps a summed-area table of (count + 1) per dimension: bound that too.
    if any(c < 1 for c in count) or grid.size > min(most, MAX_GRID) or table > 2 * MAX_GRID:
        raise FormatError(f"a grid has 1 to {min(most, MAX_GRID)} points" + (
            "" if most >= MAX_GRID else " (the certificate's grid for the node)"),
            key="grid.count", value=list(count))
    return grid


def _inputs_of(rows, width):
    if not 1 <= len(rows) <= MAX_INPUTS:
        raise FormatError(f"a controller has 1 to {MAX_INPUTS} inputs", key="input_values")
    if any(len(r) != width for r in rows) or len(set(rows)) != len(rows):
        raise FormatError("input values must be distinct vectors of one length",
                          key="input_values")
    return tuple(rows)


def parse_certify(text, max_grid=MAX_GRID):
    """Parse certify's JSON controller format (``certify-controller/1``)."""
    data = read_json(text.encode("utf-8", "replace") if isinstance(text, str) else text,
                     "controller JSON", MAX_JSON_BYTES)
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        raise FormatError(f"not a {FORMAT} file", key="format",
                          value=repr(data.get("format") if isinstance(data, dict) else data)[:40])
    need = {"format", "node", "class", "payload_sha256", "states", "inputs", "grid",
            "input_values", "winning"}
    if set(data) != need:
        raise FormatError(f"expected exactly the keys {sorted(need)}", value=sorted(data)[:12])
    for key in ("node", "class", "payload_sha256"):
        if not isinstance(data[key], str) or len(data[key]) > 200:
            raise FormatError("expected a string", key=key, value=repr(data[key])[:40])
    grid_raw = data["grid"]
    if not isinstance(grid_raw, dict) or set(grid_raw) != {"eta", "first", "count"}:
        raise FormatError("grid is {eta, first, count}", key="grid")
    eta = [read_rational(v, key="grid.eta") for v in _list(grid_raw["eta"], "grid.eta", MAX_DIM)]
    first = [_int(v, "grid.first", -(1 << 62), 1 << 62)
             for v in _list(grid_raw["first"], "grid.first", MAX_DIM)]
    count = [_int(v, "grid.count", 1, MAX_GRID)
             for v in _list(grid_raw["count"], "grid.count", MAX_DIM)]
    grid = _check_grid(eta, first, count, max_grid)
    rows = [tuple(read_rational(v, key="input_values") for v in _list(r, "input_values", 64))
            for r in _list(data["input_values"], "input_values", MAX_INPUTS)]
    inputs = _inputs_of(rows, len(_list(data["inputs"], "inputs", 64)))
    if len(_list(data["states"], "states", MAX_DIM)) != len(eta):
        raise FormatError("one grid dimension per state", key="states")
    winning, last = {}, -1
    for run in _list(data["winning"], "winning", MAX_GRID):
        if not isinstance(run, list) or len(run) != 3:
            raise FormatError("a winning run is [first cell, last cell, [inputs]]",
                              key="winning", value=repr(run)[:40])
        lo = _int(run[0], "winning", last + 1, grid.size - 1)
        hi = _int(run[1], "winning", lo, grid.size - 1)
        allowed = tuple(_int(j, "winning", 0, len(inputs) - 1)
                        for j in _list(run[2], "winning", len(inputs)))
        if not allowed or list(allowed) != sorted(set(allowed)):
            raise FormatError("a run allows a non-empty, sorted set of inputs", key="winning",
                              value=repr(run)[:40])
        for i in range(lo, hi + 1):
            winning[i] = allowed
        last = hi
    return Controller("certify", data["node"], data["class"], data["payload_sha256"],
                      grid, inputs, winning)


class _Lines:
    """The non-blank lines of a stream, stripped, bounded in length and number."""

    def __init__(self, fh, head=b""):
        self.fh, self.head, self.n, self.size, self.most = fh, io.BytesIO(head), 0, 0, \
            MAX_HEADER_LINES

    def read(self):
        while True:
            raw = self.head.readline(MAX_LINE + 1)    # the bytes already read, then the file
            if not raw.endswith(b"\n"):
                raw += self.fh.readline(MAX_LINE + 1 - len(raw))
            if not raw:
                return None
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

    def next(self, what):
        line = self.read()
        if line is None:
            raise FormatError(f"unexpected end of file, expected {what}")
        return line

    def expect(self, tag):
        n, line = self.next(tag)
        if line != tag:
            raise FormatError(f"line {n}: expected {tag!r}", value=line[:40])

    def block(self, tag):
        self.expect(tag)
        n, line = self.next("#BEGIN:n")
        m = re.fullmatch(r"#BEGIN:([0-9]{1,2})", line)
        if not m:
            raise FormatError(f"line {n}: expected #BEGIN:n after {tag}", value=line[:40])
        values = [self.next("a number")[1] for _ in range(int(m.group(1)))]
        self.expect("#END")
        return values


def _on_grid(what, tag, text, k, eta, doubles):
    # Judged as written: the double nearest to the grid point k·η, or the one
    # SCOTS computes for it in doubles; no tolerance beyond that.
    if _double(text) not in {_nearest_double(v) for v in doubles}:
        raise FormatError(f"{what}: {tag} is not a grid point (a multiple of ETA) as a double",
                          value=text, fix=f"the nearest grid point is {k}·{eta} = {k * eta}")


def _scots_grid(lines, what, most=MAX_GRID):
    lines.expect("#TYPE:UNIFORMGRID")
    lines.expect("#MEMBER:DIM")
    n, line = lines.next("the dimension")
    if not re.fullmatch(r"[1-9]", line) or int(line) > MAX_DIM:
        raise FormatError(f"line {n}: {what} dimension must be 1..{MAX_DIM}", value=line[:20])
    dim = int(line)
    eta, lower, upper = (lines.block(t) for t in
                         ("#VECTOR:ETA", "#VECTOR:LOWER_LEFT", "#VECTOR:UPPER_RIGHT"))
    if not len(eta) == len(lower) == len(upper) == dim:
        raise FormatError(f"{what}: ETA, LOWER_LEFT and UPPER_RIGHT need {dim} entries")
    etas, first, count = [], [], []
    for e_text, lo, hi in zip(eta, lower, upper):
        e, d_e = shortest_decimal(e_text), _double(e_text)
        if e <= 0:
            raise FormatError(f"{what}: grid spacing must be positive", value=str(e))
        k0, k1 = _round_half_even(_double(lo) / e), _round_half_even(_double(hi) / e)
        _on_grid(what, "LOWER_LEFT", lo, k0, e, (k0 * e, k0 * d_e))
        _on_grid(what, "UPPER_RIGHT", hi, k1, e, (k1 * e, k1 * d_e,
                                                  _double(lo) + _nearest_double((k1 - k0) * d_e)))
        if k1 < k0 or k1 - k0 + 1 > MAX_GRID:
            raise FormatError(f"{what}: empty or too large grid", value=f"{lo}..{hi}")
        etas.append(e)
        first.append(k0)
        count.append(k1 - k0 + 1)
    return _check_grid(etas, first, count, most)


def parse_scots(text, max_grid=MAX_GRID):
    """Parse a SCOTS v0.2 StaticController file (``#SCOTS:v0.2``), streamed."""
    lines = text if isinstance(text, _Lines) else _Lines(io.BytesIO(text.encode("utf-8",
                                                                              "replace")))
    lines.expect("#SCOTS:v0.2")
    lines.expect("#TYPE:STATICCONTROLLER")
    lines.expect("#SCOTS:STATE_SPACE")
    grid = _scots_grid(lines, "state space", max_grid)
    lines.expect("#SCOTS:INPUT_SPACE")
    ugrid = _scots_grid(lines, "input space")
    if ugrid.size > MAX_INPUTS:
        raise FormatError(f"more than {MAX_INPUTS} inputs", value=ugrid.size)
    inputs = tuple(ugrid.point(j) for j in range(ugrid.size))
    lines.expect("#TYPE:WINNINGDOMAIN")
    n, line = lines.next("#MATRIX:DATA")
    while line.startswith("#SCOTS:"):          # a comment line SCOTS writes
        n, line = lines.next("#MATRIX:DATA")
    if line != "#MATRIX:DATA":
        raise FormatError(f"line {n}: expected '#MATRIX:DATA'", value=line[:40])
    n, line = lines.next("#BEGIN:N M")
    m = re.fullmatch(r"#BEGIN:([0-9]{1,9})\s+([0-9]{1,5})", line)
    if not m or int(m.group(1)) != grid.size or int(m.group(2)) != ugrid.size:
        raise FormatError(f"line {n}: expected #BEGIN:{grid.size} {ugrid.size} "
                          "(grid points and inputs)", value=line[:40])
    lines.most = n + grid.size + MAX_HEADER_LINES      # one line per grid point at most
    winning = {}
    while True:
        n, line = lines.next("#END")
        if line == "#END":
            break
        fields = line.split()
        if not all(re.fullmatch(r"[0-9]{1,9}", f) for f in fields) or len(fields) > ugrid.size + 1:
            raise FormatError(f"line {n}: expected 'state input input ...' indices",
                              value=line[:40])
        i, allowed = int(fields[0]), sorted({int(f) for f in fields[1:]})
        if i >= grid.size or i in winning or any(j >= ugrid.size for j in allowed) \
                or len(allowed) != len(fields) - 1:
            raise FormatError(f"line {n}: state index out of range, repeated, or bad inputs",
                              value=line[:40])
        if allowed:
            winning[i] = tuple(allowed)
    extra = lines.read()
    if extra is not None:
        raise FormatError(f"line {extra[0]}: unexpected text after #END", value=extra[1][:40])
    return Controller("scots", None, None, None, grid, inputs, winning)


# -- the exact check --------------------------------------------------------

def _range(tree, names, box):
    """Return the exact hull of an affine tree over a box, else an enclosure."""
    aff = expr.affine(tree, names)
    if aff is None:
        return expr.interval(tree, box)
    coeffs, lo = aff
    hi = lo
    for name, c in coeffs.items():
        a, b = box[name]
        lo, hi = (lo + c * a, hi + c * b) if c >= 0 else (lo + c * b, hi + c * a)
    return lo, hi


def internal_box(quotient, name):
    """Return the internal-input box of a node (assume-guarantee).

    Per internal-input slot, the hull over the slot's source nodes of the
    image of their output map over their safe set.

    Returns
    -------
    tuple of (Fraction, Fraction)
        One interval per internal input of the node's class, in order.
    """
    out = []
    for sources in quotient.slot_sources(name):
        hull = None
        for s in sources:
            src = quotient.nodes[s]
            box = dict(zip(src.cls.states, src.safe_set))
            ivs = [_range(t, src.cls.states, box) for t in src.cls.output_map]
            hull = ivs if hull is None else [(min(a[0], b[0]), max(a[1], b[1]))
                                             for a, b in zip(hull, ivs)]
        out.extend(hull)
    return tuple(out)


class _Image:
    """The image hull of a cell under f, with the affine forms read once."""

    def __init__(self, cls, wbox):
        self.cls = cls
        self.wbox = wbox
        self.names = cls.states + cls.inputs + cls.internal
        self.forms = []
        for tree in cls.dynamics:
            aff = expr.affine(tree, self.names)
            if aff is None:
                self.forms.append(None)
                continue
            coeffs, const = aff
            # The internal inputs add a fixed interval: fold it into the constant.
            w_lo = w_hi = const
            for name, (a, b) in zip(cls.internal, wbox):
                c = coeffs[name]
                w_lo, w_hi = (w_lo + c * a, w_hi + c * b) if c >= 0 else (w_lo + c * b, w_hi + c * a)
            self.forms.append(([coeffs[n] for n in cls.states], [coeffs[n] for n in cls.inputs],
                               w_lo, w_hi))

    def __call__(self, cell, u):
        out = []
        for tree, form in zip(self.cls.dynamics, self.forms):
            if form is None:
                box = dict(zip(self.cls.states, cell))
                box.update((n, (v, v)) for n, v in zip(self.cls.inputs, u))
                box.update(zip(self.cls.internal, self.wbox))
                out.append(expr.interval(tree, box))
                continue
            xs, us, lo, hi = form
            shift = sum((c * v for c, v in zip(us, u)), Fraction(0))
            lo, hi = lo + shift, hi + shift
            for c, (a, b) in zip(xs, cell):
                lo, hi = (lo + c * a, hi + c * b) if c >= 0 else (lo + c * b, hi + c * a)
            out.append((lo, hi))
        return tuple(out)


def image_box(cls, cell, u, wbox):
    """Return the image hull of a cell under f for one input, exactly.

    Parameters
    ----------
    cls : SubsystemClass
    cell : tuple of (Fraction, Fraction)
        The cell, one interval per state.
    u : tuple of Fraction
        The input.
    wbox : tuple of (Fraction, Fraction)
        The internal-input box.

    Returns
    -------
    tuple of (Fraction, Fraction)
        Exact for affine f (the interval hull), a sound enclosure otherwise.
    """
    return _Image(cls, wbox)(cell, u)


def _floor(q):
    return q.numerator // q.denominator


def _cover(image, eta):
    """Return per dimension the grid range [k_lo, k_hi] of cells the box meets."""
    out = []
    for (lo, hi), e in zip(image, eta):
        k_lo, k_hi = _floor(lo / e + Fraction(1, 2)), -_floor(-(hi / e - Fraction(1, 2)))
        out.append((min(k_lo, k_hi), max(k_lo, k_hi)))   # flat on a face: both sides
    return out


class _Counts:
    """Summed-area table of the winning cells, for exact box queries."""

    def __init__(self, grid, winning):
        self.grid = grid
        self.shape = [c + 1 for c in grid.count]
        self.strides = [1]
        for s in self.shape[:-1]:
            self.strides.append(self.strides[-1] * s)
        table = array("q", bytes(8 * self.strides[-1] * self.shape[-1]))
        for index in winning:
            ks = grid.unravel(index)
            table[sum((k - f + 1) * st for k, f, st in zip(ks, grid.first, self.strides))] = 1
        for axis, st in enumerate(self.strides):
            n = self.shape[axis]
            for i in range(len(table)):
                if (i // st) % n:
                    table[i] += table[i - st]
        self.table = table

    def count(self, box):
        """Return the number of winning cells in a box of grid coordinates."""
        total = 0
        rel = [(lo - f, hi - f + 1) for (lo, hi), f in zip(box, self.grid.first)]
        for corner in range(1 << len(rel)):
            i, sign = 0, 1
            for d, (lo, hi) in enumerate(rel):
                if corner >> d & 1:
                    i += hi * self.strides[d]
                else:
                    i += lo * self.strides[d]
                    sign = -sign
            total += sign * self.table[i]
        return total

    def losing(self, box):
        """Return one non-winning cell of a box (grid coordinates), or None."""
        volume = 1
        for lo, hi in box:
            volume *= hi - lo + 1
        if self.count(box) == volume:
            return None
        while any(lo < hi for lo, hi in box):
            d = max(range(len(box)), key=lambda a: box[a][1] - box[a][0])
            lo, hi = box[d]
            mid = (lo + hi) // 2
            low = box[:d] + [(lo, mid)] + box[d + 1:]
            vol = 1
            for a, b in low:
                vol *= b - a + 1
            box = low if self.count(low) < vol else box[:d] + [(mid + 1, hi)] + box[d + 1:]
        return tuple(lo for lo, _ in box)


def _admissible(cls, u):
    for value, spec in zip(u, cls.input_set):
        if spec[0] == "set" and value not in spec[1]:
            return False
        if spec[0] == "box" and not spec[1] <= value <= spec[2]:
            return False
    return True


def _show(v):
    return "(" + ", ".join(str(x) for x in v) + ")"


def grid_limit(quotient, classes, node=None):
    """Return the most grid points a controller for a node may have.

    `REFINE` times as many as the certificate's own grid (spacing η^x)
    has over the class's state set, one more per dimension: a finer grid
    is sound ((19) is monotone), a much finer one is work the certificate
    did not ask for. For a node not certified (or None), the most over
    the certified nodes.
    """
    if node not in quotient.nodes or not isinstance(classes.get(node), dict):
        return max([grid_limit(quotient, classes, n) for n in quotient.nodes
                    if isinstance(classes.get(n), dict)] or [1])
    eta = read_rational(classes[node].get("eta_x"), key=f"classes.{node}.eta_x")
    size = REFINE
    for lo, hi in quotient.nodes[node].cls.state_set:
        size *= _floor((hi - lo) / eta) + 2 if eta > 0 else 1
    return min(size, MAX_GRID)


def check_controller(network, node, classes, controller):
    """Check a local controller exactly against a certified node.

    Parameters
    ----------
    network : Network
        The certificate's network.
    node : str
        The quotient node the controller is checked for.
    classes : dict
        The certificate payload's ``classes`` table (for η^x).
    controller : Controller

    Returns
    -------
    ControllerVerdict
        Safe, or the first offence: the cell (index and coordinates), the
        input, and where its image reaches.
    """
    quotient = network.quotient()
    cells = len(controller.winning)

    def fail(kind, message, **kw):
        return ControllerVerdict(node, cells, 0, Offence(kind, message, **kw))

    if node not in quotient.nodes:
        return fail("node", f"the network has no node {node!r}")
    n = quotient.nodes[node]
    cls = n.cls
    if controller.node is not None and controller.node != node:
        return fail("node", f"the controller is for {controller.node}, not {node}")
    if controller.cls is not None and controller.cls != cls.name:
        return fail("class", f"the controller is for class {controller.cls}, "
                    f"but {node} has class {cls.name}")
    if node not in classes or not isinstance(classes[node], dict):
        return fail("node", f"the certificate has no parameters for {node}")
    eta_x = read_rational(classes[node].get("eta_x"), key=f"classes.{node}.eta_x")
    grid = controller.grid
    _check_grid(grid.eta, grid.first, grid.count, grid_limit(quotient, classes, node))
    if len(grid.eta) != len(cls.states):
        return fail("class", f"the controller has {len(grid.eta)} state dimensions, "
                    f"class {cls.name} has {len(cls.states)}")
    if any(len(u) != len(cls.inputs) for u in controller.inputs):
        return fail("class", f"the controller's inputs do not have the "
                    f"{len(cls.inputs)} components of class {cls.name}")
    for d, e in enumerate(grid.eta):
        if e > eta_x:
            i = min(controller.winning, default=None)
            at = "" if i is None else f"cell {i} at {_show(grid.point(i))}: "
            return fail("grid", f"{at}grid spacing {e} in dimension {cls.states[d]} is "
                        f"coarser than the certificate's eta_x = {eta_x} for {node} (19)",
                        cell=i, point=None if i is None else grid.point(i))
    notes = []
    for j, u in enumerate(controller.inputs):
        if not _admissible(cls, u):
            users = [i for i in sorted(controller.winning) if j in controller.winning[i]]
            if users:
                i = users[0]
                return fail("input", f"cell {i} at {_show(grid.point(i))} allows input "
                            f"{_show(u)}, which is outside the input set of class {cls.name}",
                            cell=i, point=grid.point(i), input=u)
    # (i): every winning cell inside the safe set.
    for i in sorted(controller.winning):
        cell = grid.cell(i)
        for (lo, hi), (s_lo, s_hi) in zip(cell, n.safe_set):
            if lo < s_lo or hi > s_hi:
                return fail("safe_set", f"cell {i} at {_show(grid.point(i))} is "
                            f"[{_show(c[0] for c in cell)}, {_show(c[1] for c in cell)}], "
                            f"not inside the safe set of {node}", cell=i,
                            point=grid.point(i), image=cell)
        # S_i ⊆ X_i is the spec's promise; a cell outside X_i is refused all the same.
        for (lo, hi), (x_lo, x_hi) in zip(cell, cls.state_set):
            if lo < x_lo or hi > x_hi:
                return fail("safe_set", f"cell {i} at {_show(grid.point(i))} is not inside "
                            f"the state set of class {cls.name}", cell=i,
                            point=grid.point(i), image=cell)
    # (ii): every allowed input keeps the whole cell in the winning cells.
    wbox = internal_box(quotient, node)
    counts = _Counts(grid, controller.winning)
    image_of = _Image(cls, wbox)
    pairs = 0
    for i in sorted(controller.winning):
        cell = grid.cell(i)
        for j in controller.winning[i]:
            u = controller.inputs[j]
            pairs += 1
            try:
                image = image_of(cell, u)
            except ZeroDivisionError:
                return fail("image", f"cell {i}: f cannot be enclosed (a divisor may be 0)",
                            cell=i, point=grid.point(i), input=u)
            box = _cover(image, grid.eta)
            where = f"cell {i} at {_show(grid.point(i))} with input {_show(u)}"
            shown = f"[{_show(lo for lo, _ in image)}, {_show(hi for _, hi in image)}]"
            for (lo, hi), f, c in zip(box, grid.first, grid.count):
                if lo < f or hi > f + c - 1:
                    return fail("image", f"{where} reaches {shown}, outside the grid",
                                cell=i, point=grid.point(i), input=u, image=image,
                                reaches="outside the grid")
            bad = counts.losing(list(box))
            if bad is not None:
                k = grid.ravel(bad)
                return fail("image", f"{where} reaches {shown}, which meets cell {k} at "
                            f"{_show(tuple(b * e for b, e in zip(bad, grid.eta)))}, "
                            "not winning", cell=i, point=grid.point(i), input=u,
                            image=image, reaches=k)
    if not controller.winning:
        notes.append("the controller's domain is empty")
    return ControllerVerdict(node, cells, pairs, None, tuple(notes))

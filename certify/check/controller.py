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

Images: per component of f, the summands affine in the states, inputs
and internal inputs give the exact interval hull (from their
coefficients); every other summand is enclosed by ``interval.enclose``, a
sound rational enclosure (for affine f the image box is exact). A box
lies in the union of winning cells when every cell whose interior it
meets is winning: the domain of C is the union of the closed winning
cells, so an image that ends on a face of a losing cell is accepted. An
image that is flat on a cell face is held to more: it must be covered on
both sides. Since a run is first checked with one image over the hull of
its inputs, that stricter rule applies only where the hull's image is
flat; one input's flat image inside a wider hull is accepted like any
image that ends on a face.

Speed: the check works on runs of winning cells along the first
dimension that allow the same inputs; the winning cells are kept as
sorted bounds of index segments, so a box query costs one bisection per
row of the box. One image of the run's box over
the hull of its inputs, which contains every cell's image for every
input, decides the whole run when it fits (for affine f and one
dimension exactly so: the image of a run is then the hull of its ends'
images); else the run is halved, down to one cell, and a cell's inputs
are split, down to one input, whose offence is reported. A summand's
enclosure is kept per box of the names it reads (``sin(v)`` once per
row of cells).

Files: certify's own JSON format (``certify-controller/1``, see
``certify/synthesis/controller_file.py``, ``docs/controllers.md``) and
SCOTS v0.2 StaticController text (`certify.check.scots`).
"""

from __future__ import annotations

import io
from bisect import bisect_right
from array import array
from dataclasses import dataclass
from fractions import Fraction
from functools import lru_cache, partial
from itertools import chain, product
from math import ceil, floor, prod

from . import expr
from .envelope import read_json
from .interval import enclose, hull, slot_hulls
from .errors import FormatError
from .rational import read_rational
from .reading import exact_keys, integer, listing

__all__ = ["Grid", "Controller", "Offence", "ControllerVerdict", "read_controller",
           "parse_certify", "check_grid", "internal_box", "check_controller", "grid_limit",
           "FORMAT", "KINDS", "MAX_BYTES", "MAX_GRID", "MAX_INPUTS"]

FORMAT = "certify-controller/1"
MAX_BYTES = 256 << 20      # a SCOTS file, read line by line
MAX_JSON_BYTES = 8 << 20   # a certify controller, parsed whole
MAX_GRID = 10_000_000      # grid points of one controller
MAX_INPUTS = 4096          # inputs of the alphabet
MAX_DIM = 8
MAX_MEMO = 1 << 16         # summand enclosures kept (`_enclosure`)
REFINE = 16                # a controller's grid points per point of the certificate's
_HALF = Fraction(1, 2)
# Offence kind -> the hypothesis of the controller Proposition it refutes
# (proofs/controller.py; the drift test keeps the two equal). The other
# kinds (node, class, grid, input) reject a controller before the check.
KINDS = {"safe_set": "Def. safety controller", "image": "Def. safety controller"}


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
        return prod(self.count)

    def unravel(self, index):
        """Return the integer grid coordinates k of a cell index."""
        return tuple(f + index // prod(self.count[:d]) % c
                     for d, (f, c) in enumerate(zip(self.first, self.count)))

    def holds(self, box):
        """Return whether a box of grid coordinates lies in the grid."""
        return all(f <= lo and hi < f + c for (lo, hi), f, c in zip(box, self.first, self.count))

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
    """Why a controller is not safe: the first offending cell or field.

    `reason` names the check that failed; `values` holds the names and
    numbers it refers to (``certify.explain.offence`` words them).
    """

    kind: str            # node, class, grid, safe_set, input, image
    reason: str
    cell: object = None  # cell index
    point: object = None
    input: object = None
    image: object = None
    reaches: object = None
    values: dict = None


@dataclass(frozen=True)
class ControllerVerdict:
    """The result of checking one controller."""

    node: str
    cells: int
    pairs: int
    offence: object      # an Offence, or None when safe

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
    if not hasattr(data, "read"):   # the bytes themselves
        if len(data) > MAX_BYTES:
            raise FormatError(f"controller file larger than {MAX_BYTES} bytes", file=name)
        data = io.BytesIO(data)
    from .scots import Lines, parse_scots
    head = data.read(1024)
    data.seek(-len(head), io.SEEK_CUR)   # a regular file or the bytes: seekable
    try:
        if head.lstrip().startswith(b"{"):
            return parse_certify(data.read(MAX_JSON_BYTES + 1), max_grid)
        if head.lstrip().startswith(b"#SCOTS:"):
            return parse_scots(Lines(data), max_grid)
    except FormatError as err:
        raise err.in_file(name)
    raise FormatError("neither a certify controller (JSON) nor a SCOTS v0.2 file",
                      file=name, fix="give a file written by certify synthesize or SCOTS v0.2")


_int, _list = partial(integer, error=FormatError), partial(listing, error=FormatError)


def check_grid(eta, first, count, most=MAX_GRID):
    if not 1 <= len(eta) <= MAX_DIM or not len(eta) == len(first) == len(count):
        raise FormatError(f"a grid needs 1 to {MAX_DIM} dimensions, equal in eta, first, count",
                          key="grid")
    if any(e <= 0 for e in eta):
        raise FormatError("grid spacing must be positive", key="grid.eta",
                          value=[str(e) for e in eta])
    grid = Grid(tuple(eta), tuple(first), tuple(count))
    if any(c < 1 for c in count) or grid.size > min(most, MAX_GRID):
        raise FormatError(f"a grid has 1 to {min(most, MAX_GRID)} points" + (
            "" if most >= MAX_GRID else " (the certificate's grid for the node)"),
            key="grid.count", value=list(count))
    return grid


def parse_certify(text, max_grid=MAX_GRID):
    """Parse certify's JSON controller format (``certify-controller/1``) from bytes."""
    data = read_json(text, "controller JSON", MAX_JSON_BYTES)
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        raise FormatError(f"not a {FORMAT} file", key="format",
                          value=repr(data.get("format") if isinstance(data, dict) else data))
    need = {"format", "node", "class", "payload_sha256", "states", "inputs", "grid",
            "input_values", "winning"}
    exact_keys(data, None, need, what=f"expected exactly the keys {sorted(need)}",
               error=FormatError)
    for key in ("node", "class", "payload_sha256"):
        if not isinstance(data[key], str) or len(data[key]) > 200:
            raise FormatError("expected a string", key=key, value=repr(data[key]))
    raw = exact_keys(data["grid"], "grid", ("eta", "first", "count"),
                     what="grid is {eta, first, count}", error=FormatError)
    eta, first, count = (_list(raw[k], f"grid.{k}", MAX_DIM) for k in ("eta", "first", "count"))
    grid = check_grid([read_rational(v, key="grid.eta") for v in eta],
                      [_int(v, "grid.first", -(1 << 62), 1 << 62) for v in first],
                      [_int(v, "grid.count", 1, MAX_GRID) for v in count], max_grid)
    rows = [tuple(read_rational(v, key="input_values") for v in _list(r, "input_values", 64))
            for r in _list(data["input_values"], "input_values", MAX_INPUTS)]
    if not rows:
        raise FormatError(f"a controller has 1 to {MAX_INPUTS} inputs", key="input_values")
    width = len(_list(data["inputs"], "inputs", 64))
    if any(len(r) != width for r in rows) or len(set(rows)) != len(rows):
        raise FormatError("input values must be distinct vectors of one length", key="input_values")
    if len(_list(data["states"], "states", MAX_DIM)) != len(grid.eta):
        raise FormatError("one grid dimension per state", key="states")
    winning, last = {}, -1
    for run in _list(data["winning"], "winning", MAX_GRID):
        if not isinstance(run, list) or len(run) != 3:
            raise FormatError("a winning run is [first cell, last cell, [inputs]]",
                              key="winning", value=repr(run))
        lo = _int(run[0], "winning", last + 1, grid.size - 1)
        last = _int(run[1], "winning", lo, grid.size - 1)
        allowed = tuple(_int(j, "winning", 0, len(rows) - 1)
                        for j in _list(run[2], "winning", len(rows)))
        if not allowed or list(allowed) != sorted(set(allowed)):
            raise FormatError("a run allows a non-empty, sorted set of inputs", key="winning",
                              value=repr(run))
        winning.update(dict.fromkeys(range(lo, last + 1), allowed))
    return Controller("certify", data["node"], data["class"], data["payload_sha256"],
                      grid, tuple(rows), winning)


# -- the exact check --------------------------------------------------------

def _hull(terms, const):
    """Return const + Σ c·[a, b] in interval arithmetic, terms (c, (a, b))."""
    lo = hi = const
    for c, (a, b) in terms:
        lo, hi = (lo + c * a, hi + c * b) if c >= 0 else (lo + c * b, hi + c * a)
    return lo, hi


def _summands(tree, sign=1):
    """Return a tree's summands as (sign, tree), splitting + and −."""
    if tree[0] in ("add", "sub"):
        return _summands(tree[1], sign) + _summands(tree[2], -sign if tree[0] == "sub" else sign)
    return _summands(tree[1], -sign) if tree[0] == "neg" else [(sign, tree)]


def _split(tree, names):
    """Split a tree into its affine part and its other summands.

    Returns the affine summands as (coefficient, name) terms and a
    constant, and the others as (sign, tree, the names it reads).
    """
    parts = [(sign, t, expr.affine(t, names)) for sign, t in _summands(tree)]
    lin = [(sign, aff) for sign, _, aff in parts if aff is not None]
    coef = {n: sum((sign * aff[0][n] for sign, aff in lin), Fraction(0)) for n in names}
    const = sum((sign * aff[1] for sign, aff in lin), Fraction(0))
    rest = [(sign, t, sorted(expr.free_names(t))) for sign, t, aff in parts if aff is None]
    return [(c, n) for n, c in coef.items() if c], const, rest


@lru_cache(maxsize=MAX_MEMO)
def _enclosure(tree, ranges):
    """Return `interval.enclose` of a summand over its (name, interval) ranges, kept."""
    return enclose(tree, dict(ranges))


class _Image:
    """The image hull of a box under maps (f, or h), one interval per map.

    Per map, the summands affine in `names` are hulled exactly from their
    coefficients (all of it, when the map is affine: x − x/2 is x/2) and
    each other summand is enclosed by `interval.enclose`, kept per box of the
    names it reads (`_enclosure`): ``sin(v)`` once per row of cells.
    """

    def __init__(self, trees, names, fixed=()):
        self.names, self.fixed = names, tuple(fixed)   # fixed: the last names' intervals
        self.rows = [_split(tree, names) for tree in trees]

    def __call__(self, *boxes):
        box = dict(zip(self.names, (*chain(*boxes), *self.fixed)))
        return tuple(_hull([(c, box[n]) for c, n in lin] + [
            (sign, _enclosure(t, tuple((n, box[n]) for n in names))) for sign, t, names in rest],
            const) for lin, const, rest in self.rows)


def internal_box(quotient, name):
    """Return the internal-input box of a node (assume-guarantee).

    Per internal-input slot, the hull over the slot's source nodes of the
    image of their output map over their safe set.

    Returns
    -------
    tuple of (Fraction, Fraction)
        One interval per internal input of the node's class, in order.
    """
    def image(s):
        src = quotient.nodes[s]
        return _Image(src.cls.output_map, src.cls.states)(src.safe_set)
    return slot_hulls(quotient, name, image)


def _cover(image, eta):
    """Return per dimension the grid range [k_lo, k_hi] of cells the box meets."""
    ends = [(floor(lo / e + _HALF), ceil(hi / e - _HALF)) for (lo, hi), e in zip(image, eta)]
    return [(min(k), max(k)) for k in ends]   # flat on a face: both sides


class _Winning:
    """The winning cells as sorted bounds [first, last + 1) of index segments."""

    def __init__(self, grid, runs):
        self.grid, self.bounds = grid, array("q")
        for lo, hi, _ in runs:   # in cell order
            if self.bounds and self.bounds[-1] == lo:   # the run goes on with other inputs
                self.bounds[-1] = hi + 1
            else:
                self.bounds.extend((lo, hi + 1))

    def losing(self, box):
        """Return the index of the lowest non-winning cell in a box of the grid, or None."""
        grid, (lo, hi) = self.grid, box[0]
        axes = [[(k - f) * prod(grid.count[:d]) for k in range(a, b + 1)]
                for d, ((a, b), f) in enumerate(zip(box, grid.first)) if d]
        for offsets in product(*reversed(axes)):   # the rows in index order
            i = lo - grid.first[0] + sum(offsets)
            j = bisect_right(self.bounds, i)   # odd: cell i lies in a segment ending at bounds[j]
            if j % 2 == 0 or self.bounds[j] <= i + hi - lo:
                return i if j % 2 == 0 else self.bounds[j]
        return None


def _runs(grid, winning):
    """Return the winning cells as runs [first, last, inputs] along a row."""
    runs, row = [], grid.count[0]
    for i, a in sorted(winning.items()):
        if runs and runs[-1][1] == i - 1 and i % row and runs[-1][2] == a:
            runs[-1][1] = i
        else:
            runs.append([i, i, a])
    return runs


def grid_limit(cls, eta_x):
    """Return the most grid points a controller for a node of a class may have.

    `REFINE` times as many as the certificate's own grid (spacing η^x)
    has over the class's state set, one more per dimension: a finer grid
    is sound ((19) is monotone), a much finer one is work the certificate
    did not ask for.
    """
    size = prod(floor((hi - lo) / eta_x) + 2 if eta_x > 0 else 1 for lo, hi in cls.state_set)
    return min(REFINE * size, MAX_GRID)


def check_controller(network, node, parameters, controller, quotient=None):
    """Check a local controller exactly against a certified node.

    Parameters
    ----------
    network : Network
        The certificate's network.
    node : str
        The quotient node the controller is checked for.
    parameters : dict
        The certificate payload's ``parameters`` table (for η^x).
    controller : Controller
    quotient : Quotient, optional
        The network's quotient, when the caller has folded it already.

    Returns
    -------
    ControllerVerdict
        Safe, or the first offence: the cell (index and coordinates), the
        input, and where its image reaches.
    """
    quotient = network.quotient() if quotient is None else quotient
    cells, grid = len(controller.winning), controller.grid
    n = quotient.nodes.get(node)
    cls = n and n.cls

    def fail(kind, reason, cell=None, input=None, image=None, reaches=None, **values):
        point = None if cell is None else grid.point(cell)
        values.update(node=node, cls=cls and cls.name)
        return ControllerVerdict(node, cells, 0, Offence(kind, reason, cell, point, input,
                                                         image, reaches, values))

    if n is None:
        return fail("node", "unknown_node")
    if controller.node is not None and controller.node != node:
        return fail("node", "other_node", found=controller.node)
    if controller.cls is not None and controller.cls != cls.name:
        return fail("class", "other_class", found=controller.cls)
    if not isinstance(parameters.get(node), dict):
        return fail("node", "no_parameters")
    eta_x = read_rational(parameters[node].get("eta_x"), key=f"parameters.{node}.eta_x")
    check_grid(grid.eta, grid.first, grid.count, grid_limit(cls, eta_x))
    if len(grid.eta) != len(cls.states):
        return fail("class", "dimensions", found=len(grid.eta), need=len(cls.states))
    if any(len(u) != len(cls.inputs) for u in controller.inputs):
        return fail("class", "input_width", need=len(cls.inputs))
    for d, e in enumerate(grid.eta):
        if e > eta_x:
            return fail("grid", "coarse", min(controller.winning, default=None),
                        dimension=cls.states[d], eta=e, eta_x=eta_x)
    runs = _runs(grid, controller.winning)
    for j, u in enumerate(controller.inputs):
        users = [r[0] for r in runs if j in r[2]]
        if users and not all(v in s[1] if s[0] == "set" else s[1] <= v <= s[2]
                             for v, s in zip(u, cls.input_set)):
            return fail("input", "input_set", users[0], u)

    # (i): every winning cell inside S_i, and inside X_i (S_i ⊆ X_i is the spec's promise).
    bounds = [(ceil(max(s[0], x[0]) / e + _HALF), floor(min(s[1], x[1]) / e - _HALF))
              for s, x, e in zip(n.safe_set, cls.state_set, grid.eta)]
    for lo, hi, _ in runs:
        ks = grid.unravel(lo)
        out = not all(a <= k <= b for k, (a, b) in zip(ks, bounds))
        if out or ks[0] + hi - lo > bounds[0][1]:   # the first cell, or the first past the end
            i = lo if out else lo + bounds[0][1] - ks[0] + 1
            cell = grid.cell(i)
            safe = all(s[0] <= a and b <= s[1] for (a, b), s in zip(cell, n.safe_set))
            return fail("safe_set", "state_set" if safe else "safe_set", i, image=cell)
    # (ii): every allowed input keeps the whole cell in the winning cells.
    try:
        image_of = _Image(cls.dynamics, cls.states + cls.inputs + cls.internal,
                          internal_box(quotient, node))
    except ZeroDivisionError:
        return fail("image", "internal_unbounded")
    winning = _Winning(grid, runs)

    def offence(lo, hi, allowed):
        """Return the first offence among cells lo..hi of a row and the allowed inputs."""
        us = [controller.inputs[j] for j in allowed]
        try:   # one enclosure over the cells' box and the inputs' hull decides most
            image = image_of(list(map(hull, grid.cell(lo), grid.cell(hi))),
                             [(min(c), max(c)) for c in zip(*us)])
            box = _cover(image, grid.eta)
            if grid.holds(box) and winning.losing(box) is None:
                return None
        except ZeroDivisionError:
            image = None
        if lo < hi or len(us) > 1:   # else halve the cells, then split the inputs
            mid = (lo + hi) // 2
            parts = [(lo, mid, allowed), (mid + 1, hi, allowed)] if lo < hi else \
                [(lo, lo, (j,)) for j in allowed]
            return next(filter(None, (offence(*part) for part in parts)), None)
        if image is None:
            return fail("image", "unbounded", lo, us[0])
        if not grid.holds(box):
            return fail("image", "outside_grid", lo, us[0], image, "outside the grid")
        bad = winning.losing(box)
        return fail("image", "not_winning", lo, us[0], image, bad, meets=grid.point(bad))

    return next(filter(None, (offence(*run) for run in runs)), None) or ControllerVerdict(
        node, cells, sum((hi - lo + 1) * len(allowed) for lo, hi, allowed in runs), None)

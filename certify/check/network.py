"""The network model and its finite quotient graph.

A network has finitely many subsystem classes, infinite periodic
sub-networks over the cells 1, 2, 3, ..., finitely many exceptional
cells, finitely many links between sub-networks, and plain finite nodes.
`load_network` validates a network's JSON form (a spec, or the normalized
form a certificate embeds) with bounded sizes and parses it (the search
side, ``certify.spec.normalize``, writes the normalized form); `Network.quotient` folds the
infinite graph into finitely many nodes, each a structural key printed by
`node_name`: ``(subnet, "class", c)`` as ``G1.odd`` for the regular cells
of a class, ``(subnet, "cell", n)`` as ``G1:2`` for a cell of its own,
``("node", name)`` for a finite node. No class name can spell ``G1:2``.

The refined fold: a cell has its own node when it is exceptional, or when
its signature (its class and, per slot, the unrefined node of its
in-neighbour) is not the signature of any periodic cell of its class.
Past E + S (E the last exceptional cell, S the widest offset) every cell
is regular and reads regular real cells, so no such cell lies there; the
internal-input box of every node is then exact per slot.

Why the quotient suffices (the quotient lemma, ``proofs/quotient.py``):
every cell maps to one node of its class, and every edge j -> i of the
infinite graph (j influences i) maps to the quotient edge between their
nodes. The gain of an edge (22), and conditions (14), (19) and (26) for
it, depend only on the two classes and their node-uniform parameters, so
checking every quotient edge checks every infinite edge. Cells beyond
E + 2S + p repeat with the period p (they and their in-neighbours are
all past E + S), so one period of them shows every pattern. Every cell
the fold visits is checked to get exactly its internal inputs (2).
"""

from __future__ import annotations

import re
from bisect import bisect_left, bisect_right
from dataclasses import dataclass
from functools import cached_property
from itertools import count, filterfalse, repeat
from operator import attrgetter
from typing import NamedTuple

from . import expr, lyapunov as lyap, tables
from .errors import SpecError
from .limits import LIMITS
from .rational import read_decimal
from .reading import NAME, exact_keys, integer, known, listing, table

__all__ = ["SubsystemClass", "Node", "Edge", "Quotient", "Network",
           "load_network", "node_name", "GAIN_NAMES", "INF_NORM"]

GAIN_NAMES = ("psi_lower", "psi_upper", "kappa", "rho_w", "rho_u",
              "gamma_hat", "ell")
INF_NORM = "inf_norm"
CELL = re.compile(r"[1-9][0-9]{0,6}")   # an exceptional cell's index


@dataclass(frozen=True)
class SubsystemClass:
    """A subsystem class: dynamics, sets and δ-ISS gains (16)–(18)."""

    name: str
    states: tuple
    inputs: tuple
    internal: tuple
    outputs: tuple
    dynamics: tuple        # one tree per state, x+ = f(x, u, w)
    output_map: tuple      # one tree per output, y = h(x)
    state_set: tuple       # (lo, hi) per state
    input_set: tuple       # ("box", lo, hi) or ("set", values) per input
    safe_set: tuple        # (lo, hi) per state
    lyapunov: object       # INF_NORM or a kind table
    gains: dict | None     # gain name -> tree in r; None: omitted in a spec, to derive
    lyapunov_given: object = None   # V as written (INF_NORM or a table)
    proof: dict | None = None       # {"splits": {name: breakpoints}} for the inf-norm kinds
    parameters: tuple = ()          # names each node binds (certify.check.tables)

    @cached_property
    def named_sets(self):
        """Tell whether a set's bound names a parameter (each table row binds it)."""
        pairs = (*self.state_set, *self.safe_set, *(s[1:] for s in self.input_set if s[0] == "box"))
        return any(isinstance(x, str) for pair in pairs for x in pair)


@dataclass(frozen=True, slots=True)
class Node:
    """A quotient node: a (sub-network, class), exceptional cell or node.

    A table node keeps its class as written (`base`) and the parameter
    values its row binds; `cls` binds them on first use only, so a check
    of a million rooms never copies a million trees.
    """

    name: str
    base: SubsystemClass
    safe_set: tuple
    key: tuple = ()        # structural identity; `name` is node_name(key)
    values: tuple = ()     # the parameters a table row binds, in base.parameters order
    label: str = ""        # the bound class's name, shared by nodes with equal values

    @property
    def cls(self):
        """Return the node's class, with its parameters put in (one per label)."""
        if not self.values:
            return self.base
        hit = _BOUND.get((id(self.base), self.label, self.values))
        if hit is None or hit[0] is not self.base:   # classes are unhashable: by identity
            hit = _BOUND[id(self.base), self.label, self.values] = (
                self.base, tables.bind(self.base, self.values, self.label))
        return hit[1]


_BOUND = {}


class Edge(NamedTuple):
    """A quotient edge: `source` influences `target` through `slot`.

    An immutable tuple, built and compared in C: millions of edges sort
    by (target, source, slot) without a key.
    """

    target: str
    source: str
    slot: int


@dataclass(frozen=True)
class Quotient:
    """The finite quotient graph of a network."""

    nodes: dict
    edges: tuple

    def __post_init__(self):   # sorted by target, source, slot: slot_sources bisects
        object.__setattr__(self, "edges", tuple(sorted(self.edges)))

    def in_neighbours(self):
        """Return every node's sorted in-neighbour names, in one pass, then kept (read only)."""
        if "_in" not in self.__dict__:
            out = {n: [] for n in self.nodes}
            for e in self.edges:   # sorted: a repeated source is the last one
                if not out[e.target] or out[e.target][-1] != e.source:
                    out[e.target].append(e.source)
            object.__setattr__(self, "_in", out)
        return self._in

    @cached_property
    def sccs(self):
        """Return the SCCs as sorted tuples (Kosaraju), computed once.

        Iterative, so a large quotient cannot exhaust the recursion limit.
        """
        succ, pred = {n: [] for n in self.nodes}, self.in_neighbours()   # repeats change no SCC
        for e in self.edges:
            succ[e.source].append(e.target)
        order, seen = [], set()
        for root in self.nodes:   # post-order of a depth-first search along the edges
            stack = [] if root in seen else [(root, iter(succ[root]))]
            seen.add(root)
            while stack:
                nxt = next(filterfalse(seen.__contains__, stack[-1][1]), None)
                if nxt is None:
                    order.append(stack.pop()[0])
                else:
                    seen.add(nxt)
                    stack.append((nxt, iter(succ[nxt])))
        done, groups = set(), []
        for root in reversed(order):   # what reaches each root, against the edges
            groups.append([])
            todo = [] if root in done else [root]
            done.add(root)
            while todo:
                groups[-1].append(todo.pop())
                for m in pred[groups[-1][-1]]:
                    if m not in done:
                        done.add(m)
                        todo.append(m)
        return sorted(tuple(sorted(g)) for g in groups if g)

    def slot_sources(self, target):
        """Return, per internal-input slot, the sorted source names."""
        slots, key = {}, attrgetter("target")
        for e in self.edges[bisect_left(self.edges, target, key=key):
                            bisect_right(self.edges, target, key=key)]:
            slots.setdefault(e.slot, []).append(e.source)
        return [slots[k] for k in sorted(slots)]


@dataclass(frozen=True)
class Network:
    """A validated network in normalized form."""

    classes: dict
    subnetworks: dict      # name -> dict(period, residues, offsets, exceptions, safe_set)
    nodes: dict            # finite node name -> dict(class, neighbours, safe_set)
    links: tuple           # (target subnet, virtual cell <= 0, source ref)
    tables: dict = None    # the node and edge tables' {path, sha256, rows}

    def _real(self, ref, _depth=0):
        """Return a reference as a finite node name or a real (subnet, cell >= 1)."""
        if isinstance(ref, str):
            if ref in self.nodes:
                return ref
            subnet, sep, cell = ref.partition(":")
            if not sep or subnet not in self.subnetworks or not re.fullmatch(r"-?[0-9]{1,7}", cell):
                raise SpecError(f"unknown cell reference {ref!r}",
                                fix="write SUBNET:INDEX (e.g. G1:3) or a node name")
            ref = (subnet, int(cell))
        subnet, cell = ref
        if cell < 1:
            for target, virtual, source in self.links:
                if target == subnet and virtual == cell and _depth < 4:
                    return self._real(source, _depth + 1)
            raise SpecError(f"cell {cell} of sub-network {subnet} does not exist "
                            "and no link feeds it", key=f"subnetworks.{subnet}",
                            value=cell, fix="add a [[links]] entry with "
                            f"target = \"{subnet}\" and cell = {cell}, or change the offsets")
        return ref

    def _base(self, real):
        """Return the unrefined node key of a real cell or finite node."""
        if isinstance(real, str):
            return ("node", real)
        cls, _, exceptional = _cell(self.subnetworks[real[0]], real[1])
        return (real[0], "cell", real[1]) if exceptional else (real[0], "class", cls)

    @cached_property
    def _refined(self):
        """Return the regular cells whose in-neighbours set them apart.

        A cell's signature is its class and, per slot, the unrefined node
        of its in-neighbour. Past E + S (last exceptional cell, widest
        offset) every cell has a periodic signature; a cell at or before
        it whose signature is not one of those gets its own node.
        """
        out = set()
        for subnet, sub in self.subnetworks.items():
            last, span = _last_cell(sub)
            p = sub["period"]
            edge = last - span - p      # E + S

            def sig(n):
                return _cell(sub, n)[0], tuple(self._base(self._real(r))
                                               for r in self.neighbours_of(subnet, n))
            periodic = {sig(n) for n in range(edge + 1, edge + p + 1)}
            out |= {(subnet, n) for n in range(1, edge + 1)
                    if not _cell(sub, n)[2] and sig(n) not in periodic}
        return out

    def node_key(self, ref):
        """Return the structural key of a cell reference's quotient node.

        ``(subnet, "class", name)`` for the regular cells of a class,
        ``(subnet, "cell", n)`` for an exceptional or set-apart cell,
        ``("node", name)`` for a finite node.
        """
        real = self._real(ref)
        key = self._base(real)
        return (real[0], "cell", real[1]) if key[1] == "class" and real in self._refined else key

    def _class_of(self, key):
        if key[0] == "node":
            return self.classes[self.nodes[key[1]]["class"]]
        return self.classes[key[2] if key[1] == "class" else _cell(self.subnetworks[key[0]], key[2])[0]]

    def neighbours_of(self, subnet, cell):
        """Return the in-neighbour cell references of one cell, by slot."""
        return [(subnet, cell + d) for d in _cell(self.subnetworks[subnet], cell)[1]]

    def quotient(self):
        """Fold the infinite graph into its finite quotient.

        A truncation to N cells is a finite network of its own
        (``certify.parameters.truncation``), folded like any other.

        Returns
        -------
        Quotient

        Raises
        ------
        SpecError
            If a cell's in-neighbours do not bring exactly its internal
            inputs (2), or two cells of one node differ in a slot's size.
        """
        nodes, edges, seen, met = {}, {}, {}, {}   # edges: per target, with a class's repeats

        def source(ref):   # a reference's node and output count, once per reference
            key = self.node_key(ref)
            return met.setdefault(ref, (node_name(key), len(self._class_of(key).outputs)))

        def visit(key, label, safe, refs):
            cls, name = self._class_of(key), node_name(key)
            row = self.nodes[key[1]] if key[0] == "node" else {}
            if name not in nodes:
                nodes[name] = Node(name, cls, safe or cls.safe_set, key, *row.get("bound", ()))
            sources, dims = zip(*[met.get(r) or source(r) for r in refs]) if refs else ((), ())
            if sum(dims) != len(cls.internal):
                raise SpecError(f"{label} has {len(cls.internal)} internal inputs but its "
                                f"in-neighbours provide {sum(dims)} outputs",
                                key=f"classes.{cls.name}.internal", cls=cls.name,
                                value=len(cls.internal), equation="(2)", file="row" in row and
                                f"{self.tables['nodes']['path']}, row {row['row']}" or None,
                                fix="give one internal input per in-neighbour output")
            old = seen.setdefault(name, (dims, sources))
            for k, (a, b) in enumerate(zip(old[0], dims) if old[0] != dims else ()):
                if a != b:
                    raise SpecError(f"slot {k} of {name} is fed by nodes with different "
                                    "output dimensions", key=name, cls=cls.name,
                                    value=sorted({old[1][k], sources[k]}))
            edges.setdefault(name, []).extend(map(Edge, repeat(name), sources, count()))

        for subnet, sub in self.subnetworks.items():
            for cell in range(1, _last_cell(sub)[0] + 1):
                visit(self.node_key((subnet, cell)), f"cell {subnet}:{cell}", sub["safe_set"],
                      self.neighbours_of(subnet, cell))
        for name, spec in self.nodes.items():
            visit(("node", name), f"node {name}", spec["safe_set"], spec["neighbours"])
        # by target, source, slot, as Quotient keeps them: its sort then only confirms
        return Quotient(dict(sorted(nodes.items())), tuple(
            e for t in sorted(edges) for e in sorted(set(edges[t]))))

    def fold_size(self):
        """Return how many cells `quotient` visits, to bound it first."""
        return sum(_last_cell(sub)[0] for sub in self.subnetworks.values())


def node_name(key):
    """Return the printed name of a node key: G1.odd, G1:2 or the node's name.

    Class, sub-network and node names hold neither '.' nor ':', so no two
    keys print alike.
    """
    return key[1] if key[0] == "node" else (f"{key[0]}.{key[2]}" if key[1] == "class"
                                            else f"{key[0]}:{key[2]}")


def _cell(sub, cell):
    """Return (class name, offsets, exceptional?) of a real cell >= 1."""
    exc = sub["exceptions"].get(cell)
    if exc is not None:
        return exc["class"], exc["offsets"], True
    cls = sub["residues"][(cell - 1) % sub["period"]]
    return cls, sub["offsets"][cls], False


def _last_cell(sub):
    """Return (last cell the fold visits, widest offset) of a sub-network.

    Past E + S (the last exceptional cell plus the widest offset) no cell
    is set apart; past E + 2S a cell and its neighbours are all periodic
    and unrefined, so one more period shows every pattern.
    """
    offsets = [d for offs in sub["offsets"].values() for d in offs]
    offsets += [d for e in sub["exceptions"].values() for d in e["offsets"]]
    span = max(map(abs, offsets), default=0)
    return max(sub["exceptions"], default=0) + 2 * span + sub["period"], span


def _names(value, key, cls=None):
    value = listing(value, key, LIMITS["variables"], "names", cls=cls)
    for v in value:
        if not isinstance(v, str) or not NAME.fullmatch(v) or v == "r":
            raise SpecError("not a valid variable name", key=key, cls=cls, value=repr(v),
                            fix="use letters, digits and _ ('r' is reserved for gains)")
    if len(set(value)) != len(value):
        raise SpecError("duplicate name", key=key, cls=cls, value=value)
    return tuple(value)


def _expr(text, key, cls, allowed):
    try:
        tree = expr.parse(text)
    except SpecError as err:
        raise SpecError(err.message, key=key, cls=cls, fix=err.fix) from None
    unknown = expr.free_names(tree) - set(allowed)
    if unknown:
        raise SpecError(f"unknown name {sorted(unknown)[0]!r}", key=key, cls=cls,
                        value=text, fix=f"use only {sorted(allowed)}")
    return tree


def _exprs(raw, key, field, cls, names, allowed):
    """Return the trees of a class's `field` (one per name), from its table `raw`."""
    raw = exact_keys(raw[field], f"{key}.{field}", names, cls=cls,
                     what=f"{field} must give exactly {list(names)}")
    return tuple(_expr(raw[n], f"{key}.{field}.{n}", cls, allowed) for n in names)


def _box(value, key, cls, names, finite_ok=False, par=()):
    value = exact_keys(value, key, names, what=f"expected bounds for exactly {list(names)}",
                       cls=cls)
    return tuple(_bound(value[n], f"{key}.{n}", cls, finite_ok, par) for n in names)


def _bound(v, at, cls, finite_ok, par=()):
    """Return one name's (lo, hi); with `finite_ok`, ("box", lo, hi) or ("set", values).

    An interval's bound may be one of the class's parameters `par`, kept
    as its name: each table row binds it (`tables.sets`).
    """
    if finite_ok and isinstance(v, dict):
        vals = v.get("set")
        if set(v) != {"set"} or not isinstance(vals, list) or not 1 <= len(vals) <= 4096:
            raise SpecError("a finite set is {set = [v1, v2, ...]}", key=at, cls=cls)
        return "set", tuple(sorted({read_decimal(x, at) for x in vals}))
    if not isinstance(v, list) or len(v) != 2:
        raise SpecError("an interval is [lo, hi]", key=at, cls=cls, value=repr(v))
    if par and (name := next((x for x in v if isinstance(x, str) and NAME.fullmatch(x) and
                              x not in par), 0)):
        raise SpecError("neither a number nor a parameter of the class", key=at, cls=cls,
                        value=name, fix=f"write a number or one of its parameters {list(par)}")
    lo, hi = (x if x in par else read_decimal(x, at) for x in v)
    if str not in (type(lo), type(hi)) and lo > hi:
        raise SpecError("empty interval (lo > hi)", key=at, cls=cls,
                        value=f"[{lo}, {hi}]", fix="swap the bounds")
    return ("box", lo, hi) if finite_ok else (lo, hi)


_CLASS_KEYS = ("states", "inputs", "internal", "outputs", "dynamics", "output_map",
               "state_set", "input_set", "safe_set")
_OPTIONAL = ("lyapunov", "gains", "proof", "parameters")


def _load_class(name, raw):
    key = f"classes.{name}"
    raw = exact_keys(raw, key, _CLASS_KEYS, _OPTIONAL, cls=name,
                     fix=f"use only {sorted(_CLASS_KEYS + _OPTIONAL)}")
    states, inputs, internal, outputs = (_names(raw[k], f"{key}.{k}", name) for k in _CLASS_KEYS[:4])
    par = _names(raw.get("parameters", []), f"{key}.parameters", name)
    if not states or len(set(states + inputs + internal + par)) != len(states + inputs + internal + par):
        raise SpecError("state, input, internal and parameter names must be distinct and states "
                        "non-empty", key=key, cls=name)
    dynamics = _exprs(raw, key, "dynamics", name, states, states + inputs + internal + par)
    output_map = _exprs(raw, key, "output_map", name, outputs, states + par)
    boxes = [_box(raw[k], f"{key}.{k}", name, n, k == "input_set", par)
             for k, n in (("state_set", states), ("input_set", inputs), ("safe_set", states))]
    lyapunov, given = lyap.read_lyapunov(raw.get("lyapunov", INF_NORM if "gains" in raw else
                                                 {"kind": "auto"}), f"{key}.lyapunov", name, states)
    proof = lyap.read_proof(raw["proof"], f"{key}.proof", name, states + inputs + internal,
                            lyapunov) if "proof" in raw else None
    gains = None   # omitted in a spec: certify derives them
    if "gains" in raw:   # with kind auto (refused by certify.spec), (16)-(18) fail in the proof
        gains_raw = exact_keys(raw["gains"], f"{key}.gains", GAIN_NAMES, cls=name, noun="gain",
                               fix=f"give exactly {list(GAIN_NAMES)}", equation="(16)–(18)")
        gains = {g: _expr(gains_raw[g], f"{key}.gains.{g}", name, ("r",) + par) for g in GAIN_NAMES}
    return SubsystemClass(name, states, inputs, internal, outputs, dynamics, output_map, *boxes,
                          lyapunov, gains, given, proof, par)


def _offsets(value, key):
    out = [integer(d, key, -LIMITS["offset"], LIMITS["offset"])
           for d in listing(value, key, LIMITS["offsets"], "integer offsets")]
    if 0 in out:
        raise SpecError("offset 0 would make a cell its own in-neighbour", key=key,
                        value=0, fix="N_i excludes i: remove the 0")
    return out


def load_network(data, file=None, base=None, signed=False):
    """Validate a network's JSON form and parse it.

    Parameters
    ----------
    data : dict
        ``classes``, ``subnetworks``, ``nodes`` and ``links``: a spec
        read from TOML, or the normalized form a certificate embeds.
    file : str, optional
        The file it came from, for error messages.
    base : str or Path, optional
        The directory its ``tables`` lie in.
    signed : bool
        A certificate's network: each table must give its sha256.

    Returns
    -------
    Network

    Raises
    ------
    SpecError
        Naming the key, class and value that is wrong.
    """
    try:
        return _load(data, base, signed)
    except SpecError as err:
        raise err.in_file(file)


def _named(raw, key, most, too_many, bad_name, taken=(), least=0, pattern=NAME):
    """Return a table of at least `least`, at most `most` entries, keys matching `pattern`."""
    raw = table(raw, key)
    if not least <= len(raw) <= most:
        raise SpecError(too_many, key=key, value=len(raw))
    for name in raw:
        if not pattern.fullmatch(str(name)) or name in taken:
            raise SpecError(bad_name, key=f"{key}.{name}" if pattern is CELL else key, value=name)
    return raw


def _load(data, base, signed):
    data = exact_keys(data, "network", (), ("classes", "subnetworks", "nodes", "links", "tables"),
                      fix="use classes, subnetworks, nodes, links and tables")
    classes = {n: _load_class(n, c) for n, c in _named(
        data.get("classes", {}), "classes", LIMITS["classes"],
        f"a network needs 1 to {LIMITS['classes']} classes", "not a valid class name",
        least=1).items()}

    def class_name(value, key):
        if classes[known(value, classes, key, "class")].parameters:
            raise SpecError(f"class {value} has parameters", key=key,
                            fix="bind them per node: put its nodes in the node table")
        return value

    subnets = {}
    for name, raw in _named(data.get("subnetworks", {}), "subnetworks", LIMITS["subnetworks"],
                            "too many sub-networks", "not a valid sub-network name").items():
        key = f"subnetworks.{name}"
        raw = exact_keys(raw, key, (), ("period", "residues", "offsets", "exceptions", "safe_set"),
                         fix="use period, residues, offsets, exceptions, safe_set")
        period = integer(raw.get("period"), f"{key}.period", 1, LIMITS["period"])
        residues = raw.get("residues")
        if not isinstance(residues, list) or len(residues) != period:
            raise SpecError(f"residues must list the class of each of the {period} residues",
                            key=f"{key}.residues", value=repr(residues))
        residues = [class_name(c, f"{key}.residues") for c in residues]
        offs_raw = exact_keys(raw.get("offsets", {}), f"{key}.offsets", set(residues),
                              what="offsets must give the in-neighbour offsets of each class "
                              "in residues", fix=f"give offsets for exactly {sorted(set(residues))}")
        offsets = {c: _offsets(offs_raw[c], f"{key}.offsets.{c}") for c in sorted(offs_raw)}
        exceptions = {}
        for cell_text, exc in _named(raw.get("exceptions", {}), f"{key}.exceptions",
                                     LIMITS["exceptions"], "too many exceptional cells",
                                     "an exceptional cell is a positive integer index",
                                     pattern=CELL).items():
            ekey = f"{key}.exceptions.{cell_text}"
            exc = exact_keys(exc, ekey, ("class", "offsets"),
                             what="an exceptional cell has exactly class and offsets")
            exceptions[int(cell_text)] = {"class": class_name(exc["class"], f"{ekey}.class"),
                                          "offsets": _offsets(exc["offsets"], f"{ekey}.offsets")}
        safe = None
        if "safe_set" in raw:
            states = {classes[c].states for c in residues + [e["class"] for e in exceptions.values()]}
            if len(states) != 1:
                raise SpecError("a sub-network safe_set needs all its classes to share state names",
                                key=f"{key}.safe_set")
            safe = _box(raw["safe_set"], f"{key}.safe_set", None, states.pop())
        subnets[name] = {"period": period, "residues": residues, "offsets": offsets,
                         "exceptions": dict(sorted(exceptions.items())), "safe_set": safe}

    nodes = {}
    for name, raw in _named(data.get("nodes", {}), "nodes", LIMITS["nodes"],
                            "too many finite nodes",
                            "not a valid node name (or it clashes with a sub-network)",
                            subnets).items():
        key = f"nodes.{name}"
        raw = exact_keys(raw, key, ("class",), ("neighbours", "safe_set"),
                         what="a node has class, neighbours and optionally safe_set")
        neigh = listing(raw.get("neighbours", []), f"{key}.neighbours", LIMITS["offsets"],
                        "node names or SUBNET:INDEX cells")
        if not all(isinstance(n, str) and len(n) < 80 for n in neigh):
            raise SpecError("a neighbour is a node name or a SUBNET:INDEX cell",
                            key=f"{key}.neighbours", value=repr(neigh))
        cls = class_name(raw["class"], f"{key}.class")
        nodes[name] = {"class": cls, "neighbours": list(neigh), "safe_set": None if "safe_set"
                       not in raw else _box(raw["safe_set"], f"{key}.safe_set", cls,
                                            classes[cls].states)}

    refs, finite = None, list(nodes.items())   # a table's edges are checked as they are read
    if "tables" in data:
        rows, refs = tables.load_tables(data["tables"], Network(classes, subnets, nodes, ()),
                                        base, signed)
        nodes.update(rows)
    links = []
    for k, link in enumerate(listing(data.get("links", []), "links", LIMITS["links"], "links")):
        key = f"links[{k}]"
        link = exact_keys(link, key, ("source", "target", "cell"),
                          what="a link has exactly source, target and cell",
                          fix='e.g. {source = "G2:7", target = "G3", cell = 0}')
        known(link["target"], subnets, f"{key}.target", "sub-network")
        cell = integer(link["cell"], f"{key}.cell", -LIMITS["offset"], 0)
        if not isinstance(link["source"], str) or len(link["source"]) > 80:
            raise SpecError("source is SUBNET:INDEX or a node name", key=f"{key}.source")
        if any(t == link["target"] and c == cell for t, c, _ in links):
            raise SpecError("two links feed the same virtual cell", key=key, value=cell)
        links.append((link["target"], cell, link["source"]))
    if not subnets and not nodes:
        raise SpecError("a network needs at least one sub-network or node", key="network")
    net = Network(classes, subnets, nodes, tuple(links), refs)
    if net.fold_size() > LIMITS["fold_cells"]:   # bound the fold before anyone does it
        raise SpecError(f"the network needs {net.fold_size()} cells to fold, more than "
                        f"{LIMITS['fold_cells']}", key="subnetworks",
                        fix="number exceptional cells from 1 and keep offsets small")
    for _, _, source in links:   # every link source must resolve to a real cell
        net._real(source)
        if source not in nodes and int(source.partition(":")[2]) < 1:
            raise SpecError("a link's source must be a real cell (index >= 1)",
                            key="links", value=source)
    for name, entry in finite:
        for ref in entry["neighbours"]:
            if net._real(ref) == name:
                raise SpecError(f"node {name} lists itself as an in-neighbour",
                                key=f"nodes.{name}.neighbours", value=ref,
                                fix="N_i excludes i: remove it")
    return net

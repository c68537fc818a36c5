"""Networks as data: CSV node and edge tables, streamed and hashed.

A spec's ``[tables]`` names a node table (header ``name,class,<parameter
columns>``) and an edge table (``target,slot,source``); a certificate
embeds each table's path, sha256 and row count instead of its rows
(``docs/spec.md``). `read_table` streams a table with a byte limit,
hashes it and converts every row; the first bad row is raised, with its
row number, only once the whole table hashed as expected, so a tampered
table is refused as tampered. `load_tables` turns both tables into
finite node entries; `bind` puts a node's parameters into its class,
its sets too (`sets`).
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import re
import sys
from pathlib import Path

from .errors import FormatError, SpecError
from .limits import LIMITS
from .rational import read_decimal
from .reading import NAME, exact_keys, known

__all__ = ["read_table", "load_tables", "bind", "sets", "merge_parameters", "PARAMETER_COLUMNS"]

MAX_LINE = 1 << 16
_PART = re.compile(r"[A-Za-z0-9_-][A-Za-z0-9_.-]{0,127}")
PARAMETER_COLUMNS = ("node", "varpi", "vartheta", "eta_x", "eta_x_max", "eta_u", "phi",
                     "lambda", "sigma")


def read_table(path, shown, names, convert, sha256=None, more=False):
    """Stream a CSV table through `convert`, hashing its bytes.

    Plain CSV: one row a line, cells split at commas, no quoting (names
    and numbers need none).

    Parameters
    ----------
    path : Path
        The file.
    shown : str
        Its name in messages (the path as the spec or certificate wrote it).
    names : tuple of str
        The header's columns: all of them, or with `more` the first ones,
        the rest distinct parameter names.
    convert : callable
        ``convert(n, cells, header)`` for data row n (from 1; the header
        is row 0); raises SpecError for a bad row.
    sha256 : str, optional
        The hex digest the table must have.
    more : bool
        Whether columns may follow `names`.

    Returns
    -------
    (str, int)
        The sha256 hex digest and the number of data rows.

    Raises
    ------
    SpecError
        Naming the file and row: a size over the limits (at once), a
        hash mismatch, else the first bad row.
    """
    from .verify import open_input   # verify imports the network, which imports this
    digest, size, first, n, header = hashlib.sha256(), 0, None, -1, None
    with open_input(path, SpecError) as fh:
        while line := fh.readline(MAX_LINE + 1):
            size, n = size + len(line), n + 1
            if size > LIMITS["table_bytes"] or n > LIMITS["table_rows"] or len(line) > MAX_LINE:
                raise SpecError(f"table over {LIMITS['table_bytes']} bytes or {LIMITS['table_rows']}"
                                f" rows, or a line over {MAX_LINE} bytes; refused",
                                file=f"{shown}, row {n}", fix="split the network (docs/limits.md)")
            digest.update(line)
            cells = line.decode("utf-8", "replace").rstrip("\r\n").split(",")
            try:   # a bad row is raised once the hash matched: tampering is named first
                if first is not None:
                    continue
                if header is None:
                    header, rest = cells, cells[len(names):]
                    if tuple(cells[:len(names)]) != names or len(set(rest)) != len(rest) or \
                            not all(NAME.fullmatch(c) for c in rest) or rest and not more:
                        raise SpecError(f"the header is {','.join(names)}" + (
                            " and distinct parameter names" if more else ""), value=",".join(cells))
                elif len(cells) != len(header):
                    raise SpecError(f"{len(cells)} cells but the header has {len(header)}")
                else:
                    convert(n, cells, header)
            except SpecError as err:
                first = err.in_file(f"{shown}, " + (f"row {n}" if n else "header"))
    if sha256 is not None and digest.hexdigest() != sha256:
        raise SpecError(f"sha256 is {digest.hexdigest()[:16]}... but the certificate says "
                        f"{str(sha256)[:16]}...", file=shown, fix="restore the table the "
                        "certificate was signed with, or give --data DIR where it lies")
    if first or header is None:
        raise first or SpecError("empty table: no header", file=shown)
    return digest.hexdigest(), n


def _read(entry, key, base, names, convert, signed, error=SpecError, more=False):
    """Read one table of a spec (a path) or certificate ({path, sha256, rows})."""
    entry = exact_keys(entry, key, ("path", "sha256", "rows"), error=error) \
        if signed or isinstance(entry, dict) else {"path": entry}
    parts = entry["path"].split("/") if isinstance(entry["path"], str) else [""]
    if len(parts) > 8 or not all(_PART.fullmatch(p) for p in parts):
        raise error("a table path is relative, with no '..' or hidden parts", key=key,
                    value=repr(entry["path"]), fix='e.g. nodes = "rooms.csv"')
    if base is None:
        raise error("this network's nodes are in CSV tables", key=key,
                    fix="give the directory that holds them (certify check --data DIR)")
    digest, rows = read_table(Path(base, *parts), entry["path"], names, convert,
                              entry.get("sha256"), more)
    if entry.get("rows", rows) != rows:
        raise error(f"the table has {rows} rows, not {entry['rows']}", file=entry["path"])
    return {"path": entry["path"], "sha256": digest, "rows": rows}


def _fail(message, value, fix=None):
    raise SpecError(message, value=value, fix=fix)


def load_tables(raw, net, base, signed):
    """Read the node and edge tables into finite node entries.

    Parameters
    ----------
    raw : dict
        ``{nodes, edges}``, each a path (a spec) or ``{path, sha256,
        rows}`` (a certificate: the hash and row count must match).
    net : certify.check.network.Network
        The network so far: its classes, sub-networks and finite nodes
        (their names are taken; an edge's source not in the node table
        must be one of them or a real cell).
    base : str or Path or None
        The directory the paths are relative to.
    signed : bool
        Whether `raw` is a certificate's: then each table has its hash.

    Returns
    -------
    (dict, dict)
        Node name -> ``{class, neighbours, safe_set, row, bound}`` in
        table order (``bound``: the node's parameter values and the name
        of its bound class, or ``()``; ``safe_set``: its bound safe set if
        the class's sets name parameters, else None), and the normalized
        ``tables`` entry.
    """
    raw = exact_keys(raw, "tables", ("nodes", "edges"), fix='give nodes = "...csv" and '
                     'edges = "...csv"')
    nodes, names, bound, classes, taken = {}, {}, {}, net.classes, {*net.nodes, *net.subnetworks}
    number = functools.lru_cache(maxsize=None)(read_decimal)   # a million rows, a few numbers
    slots = {str(k): k for k in range(1, LIMITS["offsets"] + 1)}

    def node(n, cells, header):
        name, cls = cells[0], cells[1]
        if not NAME.fullmatch(name) or name in nodes or name in taken:
            _fail("duplicate node" if name in nodes or name in taken else "not a valid node name",
                  name, "names are unique across the spec and tables")
        c = classes[known(cls, classes, None, "class")]
        filled = {p: v for p, v in zip(header[2:], cells[2:]) if v}
        if filled.keys() != set(c.parameters):
            bad = sorted(set(c.parameters) ^ filled.keys())
            _fail(f"{'missing' if bad[0] in c.parameters else 'unexpected'} parameter {bad[0]!r} "
                  f"of class {cls}", name, "give every parameter of its class, and only those")
        key = (cls, *(filled[p] for p in c.parameters))   # hashing texts, not Fractions
        # nodes that bind the same texts share one bound class name (and tuple)
        if key not in bound:
            values = tuple(number(t, p) for t, p in zip(key[1:], c.parameters))
            box = c.named_sets and sets(c, values)   # the sets, if they name parameters
            for k, b in ((k, b) for k, s in (box or {}).items() for b in s if b[0] != "set"):
                if b[-2] > b[-1]:
                    _fail(f"this row makes {k} of class {cls} empty: [{b[-2]}, {b[-1]}]",
                          name, "give each interval's lower bound at most its upper bound")
            bound[key] = (values, f"{cls}[{name}]") if values else (), box and box["safe_set"]
        names[name] = name
        nodes[name] = {"class": cls, "neighbours": [], "safe_set": bound[key][1], "row": n,
                       "bound": bound[key][0]}

    def edge(n, cells, _):
        target, slot, source = cells
        entry, k = nodes.get(target), slots.get(slot)
        if entry is None:
            _fail("the target is not a node of the node table", target)
        if k is None:
            _fail(f"slot is an integer 1..{LIMITS['offsets']}", slot)
        if source == target:
            _fail(f"node {target} lists itself as an in-neighbour", source, "N_i excludes i")
        if source not in names:
            net._real(source)   # a node of the spec or a real cell, else refused
        source = names.get(source) or sys.intern(source)   # a million edges share a name
        got = entry["neighbours"]
        got.extend([None] * (k - len(got)))
        if got[k - 1] is not None:
            _fail(f"slot {slot} of {target} is given twice", source)
        got[k - 1] = source
    refs = {"nodes": _read(raw["nodes"], "tables.nodes", base, ("name", "class"), node, signed,
                           more=True),
            "edges": _read(raw["edges"], "tables.edges", base, ("target", "slot", "source"), edge,
                           signed)}
    for name, entry in nodes.items():   # their outputs fit the inputs (2): the quotient checks
        if None in entry["neighbours"]:
            got = [k for k, s in enumerate(entry["neighbours"], 1) if s]
            raise SpecError(f"node {name} has edges in slots {got}, not 1, 2, ...",
                            file=f"{refs['nodes']['path']}, row {entry['row']}", equation="(2)",
                            fix=f"give one row of {refs['edges']['path']} per in-neighbour "
                            "output, in slots 1, 2, ...")
    return nodes, refs


def bind(cls, values, name):
    """Return a class with a node's parameters put into its trees and sets.

    Each parameter becomes its exact value, so the proofs that follow
    see an ordinary class: gains c·r with a rational c, affine f, sets of
    rational bounds.
    """
    env = {p: ("num", v) for p, v in zip(cls.parameters, values)}

    def sub(t):   # a subtree without parameters is shared, not copied
        if t[0] in ("var", "num"):
            return env.get(t[1], t) if t[0] == "var" else t
        new = (t[0], t[1], tuple(map(sub, t[2]))) if t[0] == "call" else \
            (t[0], *(sub(a) if isinstance(a, tuple) else a for a in t[1:]))
        return t if new == t else new
    return dataclasses.replace(cls, name=name, parameters=(), dynamics=tuple(map(sub, cls.dynamics)),
                               output_map=tuple(map(sub, cls.output_map)),
                               gains={g: sub(t) for g, t in cls.gains.items()},
                               **sets(cls, values))


def sets(cls, values):
    """Return a class's state, input and safe sets with a row's parameter values put in.

    A bound that names a parameter (`network._bound`) becomes its value.
    """
    env = dict(zip(cls.parameters, values))

    def put(pair):
        return tuple(env.get(x, x) for x in pair)
    return {"state_set": tuple(map(put, cls.state_set)), "safe_set": tuple(map(put, cls.safe_set)),
            "input_set": tuple(s if s[0] == "set" else ("box", *put(s[1:])) for s in cls.input_set)}


def merge_parameters(payload, network, quotient, base):
    """Return the payload with its per-node parameters table read in.

    The table (``parameters_table``: path, sha256, rows) has one row per
    node of the node table, in its order: the node's numbers, φ per
    sorted in-neighbour (space-separated), its SCC's λ and its σ. An
    SCC with a table node must be all table nodes, with one λ.
    """
    order, lambdas = [n for n, e in network.nodes.items() if "row" in e], {}
    sources, classes, claims = quotient.in_neighbours(), dict(payload["parameters"]), {}

    def row(n, cells, _):
        node, phi = n <= len(order) and order[n - 1], cells[6].split(" ") if cells[6] else []
        if cells[0] != node:   # keyed by the node table's name: one string per node
            _fail("not the node of this row in the node table", cells[0],
                  "write one row per table node, in the node table's order")
        if len(phi) != len(sources[node]):
            _fail(f"phi gives {len(phi)} values for {len(sources[node])} in-neighbours", cells[6])
        cells[4] = cells[3] if cells[4] == cells[3] else cells[4]   # η^x_max, most often η^x
        classes[node] = dict(zip(PARAMETER_COLUMNS[1:6], cells[1:6]),
                             phi=dict(zip(sources[node], phi)))
        claims[node] = (lambdas.setdefault(cells[7], cells[7]), cells[8])   # one λ text per SCC
    _read(payload["parameters_table"], "parameters_table", base, PARAMETER_COLUMNS, row, True,
          FormatError)
    if len(claims) != len(order):
        raise FormatError(f"the parameters table has {len(claims)} rows for {len(order)} "
                          "table nodes", key="parameters_table", fix="one row per table node")
    small_gain = list(payload["small_gain"])
    for scc in quotient.sccs:
        inside = {n in claims for n in scc}
        if inside == {True} and len({claims[n][0] for n in scc}) == 1:
            small_gain.append({"scc": list(scc), "lambda": claims[scc[0]][0],
                               "sigma": {n: claims[n][1] for n in scc}})
        elif True in inside:
            raise FormatError("an SCC with a table node needs all its nodes in the tables, "
                              "with one λ", key="parameters_table", value=list(scc[:4]))
    return {**payload, "parameters": classes, "small_gain": small_gain}

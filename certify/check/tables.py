"""Networks as data: CSV node and edge tables, streamed and hashed.

A spec's ``[tables]`` names a node table (header ``name,class,<parameter
columns>``) and an edge table (``target,slot,source``); a certificate
embeds each table's path, sha256 and row count instead of its rows
(``docs/spec.md``). `read_table` streams a table with a byte limit,
hashes it and converts every row; the first bad row is raised, with its
row number, only once the whole table hashed as expected, so a tampered
table is refused as tampered. `load_tables` turns both tables into
finite node entries; `bind` puts a node's parameters into its class.
"""

from __future__ import annotations

import csv
import dataclasses
import hashlib
import re
import sys
from pathlib import Path

from .errors import SpecError
from .limits import LIMITS
from .rational import read_rational

__all__ = ["read_table", "load_tables", "bind", "table_path"]

MAX_LINE = 1 << 16
NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_]{0,63}")
_PART = re.compile(r"[A-Za-z0-9_-][A-Za-z0-9_.-]{0,127}")


def table_path(value, key, base):
    """Return a table's file under `base`: a relative path, no '..'."""
    parts = value.split("/") if isinstance(value, str) and len(value) < 1024 else [""]
    if len(parts) > 8 or not all(_PART.fullmatch(p) for p in parts):
        raise SpecError("a table path is relative, with no '..' or hidden parts", key=key,
                        value=repr(value), fix='e.g. nodes = "rooms.csv"')
    return Path(base, *parts)


def read_table(path, shown, columns, convert, sha256=None):
    """Stream a CSV table through `convert`, hashing its bytes.

    Parameters
    ----------
    path : Path
        The file.
    shown : str
        Its name in messages (the path as the spec or certificate wrote it).
    columns : callable
        Checks the header (a list of str); raises SpecError.
    convert : callable
        ``convert(n, cells, header)`` for data row n (from 1; the header
        is row 0); raises SpecError for a bad row.
    sha256 : str, optional
        The hex digest the table must have.

    Returns
    -------
    (list, str, int)
        The header, the sha256 hex digest and the number of data rows.

    Raises
    ------
    SpecError
        Naming the file and row: a size over the limits (at once), a
        hash mismatch, else the first bad row.
    """
    from .verify import open_input   # verify imports the network, which imports this
    digest, size, most = hashlib.sha256(), 0, LIMITS["table_bytes"]
    first, n, header = None, 0, None
    with open_input(path, SpecError) as fh:
        def lines():
            nonlocal size
            while line := fh.readline(MAX_LINE + 1):
                size += len(line)
                if size > most or len(line) > MAX_LINE:
                    raise SpecError(f"table larger than {most} bytes or a line longer than "
                                    f"{MAX_LINE} bytes; refused", file=f"{shown}, row {n + 1}",
                                    fix="split the network or see docs/limits.md")
                digest.update(line)
                yield line.decode("utf-8", "replace")
        reader = csv.reader(lines(), strict=True)
        while True:
            try:
                cells = next(reader, None)
            except csv.Error as err:
                cells, first = [], first or SpecError(f"not CSV: {err}", file=f"{shown}, row {n + 1}")
            if cells is None:
                break
            if header is None:
                header, cells = cells, None
                try:
                    columns(header)
                except SpecError as err:
                    first = err.in_file(f"{shown}, header")
                continue
            n += 1
            if n > LIMITS["table_rows"]:
                raise SpecError(f"table with more than {LIMITS['table_rows']} rows; refused",
                                file=shown, fix="split the network or see docs/limits.md")
            if first is None:
                try:
                    if len(cells) != len(header):
                        raise SpecError(f"{len(cells)} cells but the header has {len(header)}")
                    convert(n, cells, header)
                except SpecError as err:
                    first = err.in_file(f"{shown}, row {n}")
    actual = digest.hexdigest()
    if sha256 is not None and actual != sha256:
        raise SpecError(f"sha256 is {actual[:16]}... but the certificate says "
                        f"{str(sha256)[:16]}...", file=shown,
                        fix="restore the table the certificate was signed with, or give "
                        "--data DIR where it lies")
    if header is None and first is None:
        first = SpecError("empty table: no header", file=shown)
    if first is not None:
        raise first
    return header, actual, n


def _header(names):
    def check(header):
        if tuple(header[:len(names)]) != names:
            raise SpecError(f"the header must begin {','.join(names)}", value=",".join(header))
        rest = header[len(names):]
        if not all(NAME.fullmatch(c) for c in rest) or len(set(rest)) != len(rest):
            raise SpecError("parameter columns must be distinct names", value=",".join(rest))
    return check


def _fail(message, value, fix=None):
    raise SpecError(message, value=value, fix=fix)


def load_tables(raw, classes, taken, dims, base, normalized):
    """Read the node and edge tables into finite node entries.

    Parameters
    ----------
    raw : dict
        ``{nodes, edges}``: paths (a spec) or ``{path, sha256, rows}``
        (a certificate, whose hashes and row counts must match).
    classes : dict
        Class name -> SubsystemClass.
    taken : set of str
        Names already used (sub-networks, finite nodes).
    dims : callable
        ``dims(ref)``: the output count of a finite node's or a
        SUBNET:INDEX cell's class, None if there is no such node.
    base : str or Path
        The directory the paths are relative to.
    normalized : bool
        Whether `raw` is the normalized form.

    Returns
    -------
    (dict, dict)
        Node name -> ``{class, neighbours, safe_set, parameters, row}``
        in table order, and the normalized ``tables`` entry.
    """
    from .reading import exact_keys, integer
    raw = exact_keys(raw, "tables", ("nodes", "edges"), fix='give nodes = "...csv" and '
                     'edges = "...csv"')
    refs = {}
    for k in ("nodes", "edges"):
        entry = raw[k]
        if normalized:
            entry = exact_keys(entry, f"tables.{k}", ("path", "sha256", "rows"))
            integer(entry["rows"], f"tables.{k}.rows", 0, LIMITS["table_rows"])
        refs[k] = entry if normalized else {"path": entry}
        table_path(refs[k]["path"], f"tables.{k}", base)
    if base is None:
        raise SpecError("this network's nodes are in CSV tables", key="tables",
                        fix="give the directory that holds them (certify check --data DIR)")
    nodes, out = {}, {}

    def node(n, cells, header):
        name, cls = cells[0], cells[1]
        if not NAME.fullmatch(name) or name in taken or name in nodes:
            _fail("duplicate node" if name in nodes or name in taken else
                  "not a valid node name", name, "names are unique across the spec and tables")
        c = classes.get(cls) or _fail(f"unknown class {cls[:40]!r}", cls,
                                      f"use one of {sorted(classes)[:8]}")
        values = dict(zip(header[2:], cells[2:]))
        for p in c.parameters:
            if values.get(p, "") == "":
                _fail(f"missing parameter {p!r} of class {cls}", name, f"give column {p}")
        extra = [p for p, v in values.items() if v != "" and p not in c.parameters]
        if extra:
            _fail(f"class {cls} has no parameter {extra[0]!r}", name, "leave that cell empty")
        nodes[name] = {"class": cls, "neighbours": [], "safe_set": None, "row": n,
                       "parameters": tuple(read_rational(values[p], key=p, decimals=True,
                                                         error=SpecError) for p in c.parameters)}
    paths = {k: table_path(refs[k]["path"], f"tables.{k}", base) for k in refs}
    _, out["nodes"], rows = read_table(paths["nodes"], refs["nodes"]["path"],
                                            _header(("name", "class")), node,
                                            refs["nodes"].get("sha256"))
    slots, first = {}, {}
    names = sys.intern

    def edge(n, cells, _):
        target, slot, source = cells
        if target not in nodes:
            _fail("the target is not a node of the node table", target)
        if not re.fullmatch(r"[1-9][0-9]{0,2}", slot) or int(slot) > LIMITS["offsets"]:
            _fail(f"slot is an integer 1..{LIMITS['offsets']}", slot)
        if source == target:
            _fail(f"node {target} lists itself as an in-neighbour", source, "N_i excludes i")
        if source not in nodes and dims(source) is None:
            _fail("edge from a missing node", source, "name a node or a cell such as G1:3")
        got = slots.setdefault(target, {})
        if int(slot) in got:
            _fail(f"slot {slot} of {target} is given twice", source)
        got[int(slot)] = names(source)
        first.setdefault(target, n)
    _, out["edges"], erows = read_table(paths["edges"], refs["edges"]["path"],
                                        _header(("target", "slot", "source")), edge,
                                        refs["edges"].get("sha256"))
    for k, count in (("nodes", rows), ("edges", erows)):
        if normalized and refs[k]["sha256"] == out[k] and refs[k]["rows"] != count:
            raise SpecError(f"the table has {count} rows, not {refs[k]['rows']}",
                            file=refs[k]["path"])
    for name, entry in nodes.items():
        got, cls = slots.get(name, {}), classes[entry["class"]]
        where = (refs["edges"]["path"], first[name]) if name in first else \
            (refs["nodes"]["path"], entry["row"])
        if sorted(got) != list(range(1, len(got) + 1)):
            raise SpecError(f"the slots of {name} are {sorted(got)}, not 1..{len(got)}",
                            file=f"{where[0]}, row {where[1]}", fix="number slots from 1")
        entry["neighbours"] = [got[k] for k in sorted(got)]
        width = sum(len(classes[nodes[s]["class"]].outputs) if s in nodes else dims(s)
                    for s in entry["neighbours"])
        if width != len(cls.internal):
            raise SpecError(f"node {name} has {len(cls.internal)} internal inputs but its "
                            f"{len(got)} edges bring {width} outputs", cls=cls.name,
                            file=f"{where[0]}, row {where[1]}", equation="(2)",
                            fix="give one edge per in-neighbour, slots 1..k")
    return nodes, {k: {"path": refs[k]["path"], "sha256": out[k], "rows": c}
                   for k, c in (("nodes", rows), ("edges", erows))}


def bind(cls, values, name):
    """Return a class with a node's parameters put into its trees.

    Each parameter becomes its exact value, so the proofs that follow
    see an ordinary class: gains c·r with a rational c, affine f.
    """
    env = {p: ("num", v) for p, v in zip(cls.parameters, values)}

    def sub(t):
        if t[0] == "var":
            return env.get(t[1], t)
        if t[0] == "num":
            return t
        if t[0] == "call":
            return ("call", t[1], tuple(sub(a) for a in t[2]))
        return (t[0], *(sub(a) if isinstance(a, tuple) else a for a in t[1:]))
    return dataclasses.replace(cls, name=name, parameters=(), dynamics=tuple(map(sub, cls.dynamics)),
                               output_map=tuple(map(sub, cls.output_map)),
                               gains={g: sub(t) for g, t in cls.gains.items()})

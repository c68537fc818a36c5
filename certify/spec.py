"""Read a network spec from TOML into the normalized model.

The TOML layout is the normalized JSON layout (``docs/spec.md``):
tables ``classes``, ``subnetworks``, ``nodes`` and an array ``links``,
and optionally ``tables``: CSV node and edge tables, paths relative to
the spec (`certify.check.tables`; normalized, each becomes its path,
sha256 and row count).
Decimals are read exactly: TOML floats are handed over as their text,
so ``0.1`` is 1/10, never the nearest double.
"""

from __future__ import annotations

import dataclasses
import tomllib
import weakref
from pathlib import Path

from .check.errors import SpecError
from .check.expr import Undefined, parse
from .check.network import INF_NORM, load_network
from .check.rational import MAX_DIGITS
from .rationals import write_rational
from .check.verify import read_file
from .matrices import expand as expand_matrices

__all__ = ["load_spec", "normalize", "to_text", "evaluate", "derive_omitted", "derivation",
           "to_toml", "bind_nodes", "name_inf_norm",
           "MAX_SPEC_BYTES"]

MAX_SPEC_BYTES = 1 << 20


def load_spec(path):
    """Load and validate a TOML network spec.

    Parameters
    ----------
    path : str or Path
        The spec file.

    Returns
    -------
    Network

    Raises
    ------
    SpecError
        If the file is missing, too large, not TOML, or not a valid network.
    """
    path = Path(path)
    # A regular file only, read with a byte limit: /dev/zero or a FIFO is refused.
    raw = read_file(path, MAX_SPEC_BYTES, error=SpecError)
    try:
        data = tomllib.loads(raw.decode("utf-8"), parse_float=str)
    except (UnicodeDecodeError, tomllib.TOMLDecodeError) as err:
        raise SpecError(f"not valid TOML: {err}", file=str(path)) from None
    except RecursionError:   # tomllib recurses once per nested array or table
        raise SpecError("arrays or tables nested too deeply", file=str(path),
                        fix="a network spec needs only a few levels of nesting") from None
    except ValueError:       # int() refuses more than 4300 digits
        raise SpecError(f"integer with more than {MAX_DIGITS} digits", file=str(path)) from None
    _bounded_ints(data, str(path))
    data = expand_matrices(data, file=str(path))   # classes given as matrices (issue 12)
    try:
        _finite_sets_hold_numbers(data)
        data = name_inf_norm(bind_nodes(data))   # [nodes.X] parameters = {...} (issue 14)
        return derive_omitted(load_network(data, file=str(path), base=path.parent))
    except SpecError as err:
        raise err.in_file(str(path))


def _finite_sets_hold_numbers(data):
    """Refuse a parameter's name in a finite input set, saying where one may stand.

    An interval's bound may name a parameter; a finite set may not (the
    kernel would only say "not an exact number").
    """
    classes = data.get("classes")
    for name, cls in (classes.items() if isinstance(classes, dict) else ()):
        par = cls.get("parameters") if isinstance(cls, dict) else None
        sets = cls.get("input_set") if isinstance(par, list) else None
        for u, spec in (sets.items() if isinstance(sets, dict) else ()):
            values = spec.get("set") if isinstance(spec, dict) else None
            bad = [v for v in values if isinstance(v, str) and v in par] \
                if isinstance(values, list) else []
            if bad:
                raise SpecError("a finite input set holds numbers only: a parameter may "
                                "bound an interval, not be a value of a set",
                                key=f"classes.{name}.input_set.{u}", cls=name, value=bad[0],
                                fix=f'write an interval such as {u} = [0, "{bad[0]}"], or '
                                "list the numbers")


def bind_nodes(data):
    """Bind the parameters a ``[nodes.NAME]`` node gives, in the spec.

    A node of a parametric class gives ``parameters = {a = "1/5", ...}``,
    one exact value per parameter of its class. The values go into the
    class's dynamics, output map, gains and set bounds, as the node table
    binds them (`certify.check.tables.bind`), and the node gets that bound class:
    an ordinary class named ``CLASS__NODE`` after the first node that
    binds those values, which the certificate embeds like any other.
    A parametric class that only such nodes use is dropped (a node table
    still binds it otherwise).

    Parameters
    ----------
    data : dict
        The spec as read from TOML.

    Returns
    -------
    dict
        The spec with those nodes' classes bound; `data` itself when no
        node gives parameters.

    Raises
    ------
    SpecError
        A node that gives parameters its class does not have, misses one,
        or gives a value that is not an exact number.
    """
    nodes, classes = data.get("nodes"), data.get("classes")
    if not isinstance(nodes, dict) or not isinstance(classes, dict) or not any(
            isinstance(n, dict) and "parameters" in n for n in nodes.values()):
        return data
    from .check.rational import read_rational

    nodes, classes, bound, used = dict(nodes), dict(classes), {}, set()
    for name, node in nodes.items():
        if not isinstance(node, dict):
            continue
        cname = node.get("class")
        if "parameters" not in node:
            used.add(cname)
            continue
        key = f"nodes.{name}.parameters"
        cls, given = classes.get(cname), node["parameters"]
        names = cls.get("parameters") if isinstance(cls, dict) else None
        if not isinstance(names, list) or not names:
            named = isinstance(cname, str)   # the class, in its field
            raise SpecError("its class has no parameters to bind" if named else
                            f"class {cname!r} has no parameters to bind"[:120], key=key,
                            cls=cname[:40] if named else None,
                            fix="drop parameters, or declare them in the class")
        if not isinstance(given, dict) or set(given) != set(names):
            have = sorted(map(str, given))[:12] if isinstance(given, dict) else repr(given)[:40]
            raise SpecError(f"the node must bind exactly the parameters {names} of its class",
                            key=key, cls=cname, value=have,
                            fix="give one exact value per parameter, e.g. "
                            + ", ".join(f'{p} = "1/5"' for p in names[:3]))
        values = tuple(read_rational(given[p], key=f"{key}.{p}", decimals=True,
                                     error=SpecError) for p in names)
        if (cname, values) not in bound:
            bound[(cname, values)] = f"{cname}__{name}"
            classes[bound[(cname, values)]] = _bound_class(cls, dict(zip(names, values)))
        nodes[name] = {k: v for k, v in node.items() if k != "parameters"}
        nodes[name]["class"] = bound[(cname, values)]
    for data_key in ("subnetworks",):
        for sub in (data.get(data_key) or {}).values():
            if isinstance(sub, dict):
                used.update(sub.get("residues") or [])
                used.update(e.get("class") for e in (sub.get("exceptions") or {}).values()
                            if isinstance(e, dict))
    if "tables" not in data:   # a node table may still bind the class
        for cname, _ in bound:
            if cname not in used:
                classes.pop(cname, None)
    return {**data, "classes": classes, "nodes": nodes}


def name_inf_norm(data):
    """Write a V spelled as the ∞-norm distance as ``lyapunov = "inf_norm"``.

    ``max(abs(x - x'), abs(y' - y), ...)`` over exactly the states of its
    class (any order, either sign) is the ∞-norm distance; the kernel
    refuses every expression V (it cannot prove one), so a spec has this
    spelling named before it is loaded, and the certificate embeds
    ``"inf_norm"``.

    Parameters
    ----------
    data : dict
        The spec as read from TOML.

    Returns
    -------
    dict
        The spec with those V renamed; a class in any other shape is left
        to the kernel's loader to refuse.

    Raises
    ------
    SpecError
        A class of ``lyapunov = {kind = "auto"}`` that gives its gains
        (auto derives them; in a certificate the kernel's proof of
        (16)–(18) fails on kind auto).
    """
    classes = data.get("classes")
    if not isinstance(classes, dict):
        return data
    for name, cls in classes.items():
        lyap = cls.get("lyapunov") if isinstance(cls, dict) else None
        if isinstance(lyap, dict) and lyap.get("kind") == "auto" and "gains" in cls:
            raise SpecError("lyapunov kind auto derives the gains: omit them",
                            key=f"classes.{name}.gains", cls=name,
                            fix="remove gains, or name the kind of V")
    named = {name: {**cls, "lyapunov": INF_NORM} for name, cls in classes.items()
             if isinstance(cls, dict) and _is_inf_norm(cls)}
    return {**data, "classes": {**classes, **named}} if named else data


def _is_inf_norm(cls):
    """Tell whether a raw class's V is max over its states s of abs(s - s')."""
    states, text = cls.get("states"), cls.get("lyapunov")
    if not isinstance(text, str) or not isinstance(states, list) or \
            not all(isinstance(s, str) for s in states):
        return False
    try:
        todo, seen = [parse(text)], set()
    except SpecError:
        return False
    while todo:
        t = todo.pop()
        if t[:2] == ("call", "max"):
            todo += t[2]
            continue
        if t[:2] != ("call", "abs") or t[2][0][0] != "sub" or \
                {a[0] for a in t[2][0][1:]} != {"var"}:
            return False
        s = t[2][0][1][1].rstrip("'")
        if {a[1] for a in t[2][0][1:]} != {s, s + "'"}:
            return False
        seen.add(s)
    return seen == set(states)


def _bound_class(raw, env):
    """Return a class's raw spec with the parameters put into its texts and set bounds."""
    def sub(t):
        if t[0] == "var":
            return ("num", env[t[1]]) if t[1] in env else t
        if t[0] == "num":
            return t
        if t[0] == "call":
            return (t[0], t[1], tuple(map(sub, t[2])))
        return (t[0], *(sub(a) if isinstance(a, tuple) else a for a in t[1:]))

    def text(value):
        return to_text(sub(parse(value))) if isinstance(value, str) else value
    def bound(value):   # an interval's bound may name a parameter; a finite set may not
        return write_rational(env[value]) if isinstance(value, str) and value in env else value
    out = {k: v for k, v in raw.items() if k != "parameters"}
    for part in ("dynamics", "output_map", "gains"):
        if isinstance(raw.get(part), dict):
            out[part] = {k: text(v) for k, v in raw[part].items()}
    for part in ("state_set", "input_set", "safe_set"):
        if isinstance(raw.get(part), dict):
            out[part] = {k: list(map(bound, v)) if isinstance(v, list) else v
                         for k, v in raw[part].items()}
    return out


def _slope_tree(c):
    """Return the tree of c*r that the text a user writes parses to."""
    return ("var", "r") if c == 1 else ("num", c) if c == 0 else parse(f"{c}*r")


def _lyapunov_text(table):
    """Return the JSON form of a lyapunov table (rationals as text)."""
    out = {"kind": table["kind"]}
    if "weights" in table:
        out["weights"] = {x: write_rational(c) for x, c in table["weights"].items()}
    if "P" in table:
        out["P"] = [[write_rational(v) for v in row] for row in table["P"]]
    return out


def derive_omitted(network):
    """Derive the gains of every class that omits them (issue 12).

    The derived slopes, the V they hold for and the cover's splits are
    written into the class exactly as if the user had written them, so
    the certificate carries them and the checker proves them. For the
    ``auto`` classes the kind of V is chosen for the whole network
    (`certify.parameters.derive.choose_kinds`); `derivation` tells which
    and why. A class with parameters (bound per node table row) gets its
    gains as formulas in them, for V the ∞-norm
    (`certify.parameters.parametric`), which the kernel proves per row.

    Parameters
    ----------
    network : certify.check.network.Network

    Returns
    -------
    Network
        The same network if every class gives its gains.

    Raises
    ------
    SpecError
        If a derivation fails, or κ ≥ 1 for every kind of V (naming the
        best κ per kind and the property that fails), or a parametric
        class's gains are not formulas the kernel reads (naming the
        coefficient and the rows).
    """
    from .parameters.derive import choose_kinds, derive_gains

    from .parameters.parametric import derive_tables

    derived, notes = {}, {}
    formulas = derive_tables(network, [n for n, c in network.classes.items()
                                       if c.gains is None and c.parameters])
    for name, cls in network.classes.items():
        if cls.gains is not None or cls.parameters:
            continue
        given = cls.lyapunov_given   # INF_NORM or a kind table: the kernel refuses expressions
        d = derive_gains(network, name, given["kind"] if isinstance(given, dict) else INF_NORM)
        if d.gains["kappa"] >= 1:
            raise SpecError(d.reason or f"the derived kappa {d.gains['kappa']} is not below 1",
                            key=f"classes.{name}.dynamics", cls=name, equation="(17)",
                            fix="the dynamics are not contracting on the state set: shrink it "
                            "or change the model")
        derived[name] = d
    for name, (kind, why) in choose_kinds(network, derived).items():
        derived[name] = dataclasses.replace(derived[name].candidates[kind], reason=why)
        notes[name] = {"kind": kind, "reason": why}
    classes = dict(network.classes)
    for name, d in derived.items():
        cls = network.classes[name]
        lyap = {"kind": d.lyapunov["kind"]}
        if "weights" in d.lyapunov:
            lyap["weights"] = tuple(d.lyapunov["weights"][x] for x in cls.states)
        if "P" in d.lyapunov:
            lyap["P"] = tuple(tuple(r) for r in d.lyapunov["P"])
        classes[name] = dataclasses.replace(
            cls, gains={g: _slope_tree(c) for g, c in d.gains.items()},
            lyapunov=INF_NORM if lyap["kind"] == INF_NORM else lyap,
            lyapunov_given=INF_NORM if lyap["kind"] == INF_NORM else d.lyapunov,
            proof=d.proof)
    for name, f in formulas.items():   # formulas in the parameters, proven per row
        classes[name] = dataclasses.replace(network.classes[name], gains=f.gains,
                                            lyapunov=INF_NORM, lyapunov_given=INF_NORM)
        if network.classes[name].lyapunov_given == {"kind": "auto"}:
            notes[name] = {"kind": INF_NORM, "reason": f.reason}
    if not derived and not formulas:
        return network
    out = dataclasses.replace(network, classes=classes)
    _remember(out, notes)
    return out


_NOTES = {}   # id(network) -> {class: {kind, reason}}, dropped with the network


def _remember(network, notes):
    if notes:
        _NOTES[id(network)] = notes
        weakref.finalize(network, _NOTES.pop, id(network), None)


def derivation(network):
    """Return which kind of V ``auto`` chose per class, and why.

    Parameters
    ----------
    network : certify.check.network.Network
        From `load_spec` (or `derive_omitted`).

    Returns
    -------
    dict
        Class name -> ``{"kind", "reason"}`` for every class whose spec
        says ``lyapunov = {kind = "auto"}`` (or omits V and gains); empty
        for a network whose V were all written.
    """
    return dict(_NOTES.get(id(network), {}))


def _bounded_ints(data, path):
    """Refuse an integer longer than a certificate may carry, as check does."""
    todo = [("", data)]
    while todo:
        key, item = todo.pop()
        if isinstance(item, dict):
            todo += ((f"{key}.{k}" if key else str(k), v) for k, v in item.items())
        elif isinstance(item, list):
            todo += ((f"{key}[{k}]", v) for k, v in enumerate(item))
        elif isinstance(item, int) and abs(item) >= 10 ** MAX_DIGITS:
            raise SpecError(f"integer with more than {MAX_DIGITS} digits", file=path, key=key,
                            fix=f"write at most {MAX_DIGITS} digits")


def _rationals(box, names):
    """Write a box's bounds as rationals; a bound that names a parameter stays its name."""
    out = {}
    for n, b in zip(names, box):
        if b[0] == "set":
            out[n] = {"set": [write_rational(v) for v in b[1]]}
        else:
            out[n] = [v if isinstance(v, str) else write_rational(v) for v in b[-2:]]
    return out


def normalize(network):
    """Return the normalized JSON form of a parsed network.

    This is the form a certificate embeds (and hashes): every number an
    integer or ``"p/q"`` string, every expression printed canonically by
    `to_text`, finite sets sorted, links sorted.
    Loading it again gives the same network, and normalizing that gives
    it back unchanged.

    Parameters
    ----------
    network : certify.check.network.Network

    Returns
    -------
    dict
    """
    classes = {}
    for name, c in network.classes.items():
        lyap = c.lyapunov_given
        classes[name] = {
            "states": list(c.states), "inputs": list(c.inputs), "internal": list(c.internal),
            "outputs": list(c.outputs),
            "dynamics": {s: to_text(t) for s, t in zip(c.states, c.dynamics)},
            "output_map": {y: to_text(t) for y, t in zip(c.outputs, c.output_map)},
            "state_set": _rationals(c.state_set, c.states),
            "input_set": _rationals(c.input_set, c.inputs),
            "safe_set": _rationals(c.safe_set, c.states),
            "lyapunov": lyap if lyap == INF_NORM else _lyapunov_text(lyap)}
        if c.gains is not None:   # omitted: a spec whose gains load_spec derives
            classes[name]["gains"] = {g: to_text(t) for g, t in c.gains.items()}
        if c.parameters:
            classes[name]["parameters"] = list(c.parameters)
        if c.proof:
            classes[name]["proof"] = {"splits": {n: [write_rational(v) for v in pts]
                                                 for n, pts in c.proof["splits"].items()}}
    subnets = {}
    for name, sub in network.subnetworks.items():
        subnets[name] = {"period": sub["period"], "residues": list(sub["residues"]),
                         "offsets": {c: list(o) for c, o in sub["offsets"].items()},
                         "exceptions": {str(n): {"class": e["class"], "offsets": list(e["offsets"])}
                                        for n, e in sorted(sub["exceptions"].items())}}
        if sub["safe_set"] is not None:
            states = network.classes[sub["residues"][0]].states
            subnets[name]["safe_set"] = _rationals(sub["safe_set"], states)
    nodes = {}
    for name, node in network.nodes.items():
        if "row" in node:   # a table's node: the certificate embeds the table's hash
            continue
        nodes[name] = {"class": node["class"], "neighbours": list(node["neighbours"])}
        if node["safe_set"] is not None:
            nodes[name]["safe_set"] = _rationals(node["safe_set"],
                                                 network.classes[node["class"]].states)
    links = [{"source": s, "target": t, "cell": c} for t, c, s in sorted(network.links)]
    out = {"classes": classes, "subnetworks": subnets, "nodes": nodes, "links": links}
    if network.tables:
        out["tables"] = network.tables
    return out


def to_toml(normalized, comment=""):
    """Write a normalized network (`normalize`) as a TOML spec.

    Every value of the normalized form is a string, an integer, a list or
    a table, so inline TOML (JSON's string escapes are TOML's) reads back
    the same form: `load_spec` of the text normalizes to `normalized`.

    Parameters
    ----------
    normalized : dict
    comment : str, optional
        Lines put first, each as a TOML comment.

    Returns
    -------
    str
    """
    import json

    def value(v):
        if isinstance(v, dict):
            return "{" + ", ".join(f"{json.dumps(k)} = {value(x)}" for k, x in v.items()) + "}"
        if isinstance(v, list):
            return "[" + ", ".join(value(x) for x in v) + "]"
        if isinstance(v, bool) or not isinstance(v, (str, int)):
            raise TypeError(f"not a normalized value: {v!r}")
        return json.dumps(v)
    head = "".join(f"# {line}\n" for line in comment.splitlines())
    out = [head + (f"tables = {value(normalized['tables'])}\n" if "tables" in normalized else "")]
    for section in ("classes", "subnetworks", "nodes"):
        for name, body in normalized.get(section, {}).items():
            out.append(f"[{section}.{name}]\n" + "".join(f"{k} = {value(v)}\n"
                                                         for k, v in body.items()))
    for link in normalized.get("links", []):
        out.append("[[links]]\n" + "".join(f"{k} = {value(v)}\n" for k, v in link.items()))
    return "\n".join(out)


_PREC = {"add": 1, "sub": 1, "mul": 2, "div": 2, "neg": 3, "pow": 4}


def to_text(node):
    """Print a tree as text that `parse` reads back to the same tree.

    Parameters
    ----------
    node : tuple
        An expression tree.

    Returns
    -------
    str
        Canonical text: rationals as ``p/q`` (parenthesized), minimal spaces.
    """
    kind = node[0]
    if kind == "num":
        v = node[1]
        text = str(v.numerator) if v.denominator == 1 else f"{v.numerator}/{v.denominator}"
        return text if v.denominator == 1 and v >= 0 else f"({text})"
    if kind == "var":
        return node[1]
    if kind == "call":
        return f"{node[1]}({', '.join(to_text(a) for a in node[2])})"
    if kind == "neg":
        inner = to_text(node[1])
        return f"-{inner}" if _prec(node[1]) > 3 else f"-({inner})"
    if kind == "pow":
        base = to_text(node[1])
        if _prec(node[1]) <= 4:
            base = f"({base})"
        return f"{base}^{node[2]}"
    sym = {"add": " + ", "sub": " - ", "mul": "*", "div": "/"}[kind]
    left, right = to_text(node[1]), to_text(node[2])
    if _prec(node[1]) < _PREC[kind]:
        left = f"({left})"
    # The operators associate to the left, so a right operand of the same
    # precedence needs parens too: a*(b/c) is not a*b/c.
    if _prec(node[2]) <= _PREC[kind]:
        right = f"({right})"
    return left + sym + right


def _prec(node):
    return 5 if node[0] in ("num", "var", "call") else _PREC[node[0]]


def evaluate(node, env):
    """Evaluate a tree exactly at rational values.

    Parameters
    ----------
    node : tuple
        An expression tree.
    env : dict of str to Fraction
        A value for every free name.

    Returns
    -------
    Fraction

    Raises
    ------
    Undefined
        A `SpecError` (and a ZeroDivisionError) on a division by 0.
    """
    kind = node[0]
    if kind == "num":
        return node[1]
    if kind == "var":
        return env[node[1]]
    if kind == "neg":
        return -evaluate(node[1], env)
    if kind == "pow":
        return evaluate(node[1], env) ** node[2]
    if kind == "call":
        vals = [evaluate(a, env) for a in node[2]]
        if node[1] not in ("abs", "max", "min"):
            raise Undefined(f"{node[1]} has no exact rational value: use an enclosure "
                            "(certify.check.interval)")
        return abs(vals[0]) if node[1] == "abs" else (max if node[1] == "max" else min)(vals)
    a, b = evaluate(node[1], env), evaluate(node[2], env)
    if kind == "add":
        return a + b
    if kind == "sub":
        return a - b
    if kind == "mul":
        return a * b
    if b == 0:
        raise Undefined("division by zero in expression")
    return a / b

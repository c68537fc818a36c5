"""Fuzz the spec side: expressions, networks, TOML, and the quotient.

Untrusted input may only ever give a valid value or a `CertifyError`
with a message: never another exception, never a hang, never code
execution. Expressions round-trip through `to_text` with their exact
value, and `interval` encloses `evaluate` on every box. The quotient of
a random periodic network agrees with a brute-force truncation computed
here from the spec's documented semantics (docs/spec.md), independently
of `Network.node_key`.
"""

import copy
import json
import os
import signal
import tempfile
import tomllib
from contextlib import contextmanager
from fractions import Fraction
from pathlib import Path

import pytest
from hypothesis import assume, event, example, given, settings
from hypothesis import strategies as st
from hypothesis.control import currently_in_test_context

from certify.check import expr
from certify.check.interval import enclose
from certify.check.errors import CertifyError
from certify.check.network import load_network
from certify.spec import load_spec, normalize, to_text, evaluate
from tests.strategies import edit_lines

ROOT = Path(__file__).parent.parent
CASE_TOML = (ROOT / "examples" / "road_traffic" / "network.toml").read_bytes()
CASE = tomllib.loads(CASE_TOML.decode(), parse_float=str)
HANG_SECONDS = 20
# Fuzzers run 4x the profile's examples: 240 under "ci", 8000 under "thorough".
FUZZ = settings(max_examples=4 * settings.default.max_examples)


@contextmanager
def no_hang(seconds=HANG_SECONDS):
    """Turn a call that runs longer than `seconds` into a failure."""
    def alarm(signum, frame):
        raise TimeoutError(f"no answer within {seconds} s: a hang")
    old = signal.signal(signal.SIGALRM, alarm)
    signal.alarm(seconds)
    try:
        yield
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, old)


def only_clear_errors(fn, *args):
    """Call fn; return its value or None after a CertifyError with a message."""
    with no_hang():
        try:
            return fn(*args)
        except CertifyError as err:
            text = str(err)
            assert text and "Traceback" not in text
            assert err.exit_code in (1, 2)
            if currently_in_test_context():
                event(f"clear error: {type(err).__name__}")
            return None


# ---------------------------------------------------------------- expressions

NAMES = st.sampled_from(["x", "y", "w1", "u", "x'"])
LEAF = st.one_of(
    st.builds(lambda v: ("num", v), st.fractions(min_value=-50, max_value=50, max_denominator=12)),
    st.builds(lambda n: ("var", n), NAMES))


def _extend(children):
    return st.one_of(
        st.builds(lambda a: ("neg", a), children),
        st.builds(lambda op, a, b: (op, a, b), st.sampled_from(["add", "sub", "mul", "div"]),
                  children, children),
        st.builds(lambda a, k: ("pow", a, k), children, st.integers(0, 3)),
        st.builds(lambda a: ("call", "abs", (a,)), children),
        st.builds(lambda f, args: ("call", f, tuple(args)), st.sampled_from(["max", "min"]),
                  st.lists(children, min_size=1, max_size=3)),
    )


TREES = st.recursive(LEAF, _extend, max_leaves=12)
POINTS = st.fixed_dictionaries({n: st.fractions(min_value=-20, max_value=20, max_denominator=8)
                                for n in ["x", "y", "w1", "u", "x'"]})


def _value(tree, env):
    try:
        return evaluate(tree, env)
    except ZeroDivisionError:
        return None


@example(("num", Fraction(-3)), {"x": Fraction(0)})        # prints as (-3), reads as -(3)
@example(("div", ("num", Fraction(1)), ("num", Fraction(3))), {"x": Fraction(0)})  # folds to 1/3
@example(("pow", ("neg", ("var", "x")), 2), {"x": Fraction(2)})
@example(("sub", ("var", "x"), ("sub", ("var", "y"), ("var", "x"))), {"x": Fraction(1), "y": Fraction(5)})
@example(("mul", ("var", "x"), ("num", Fraction(-1, 2))), {"x": Fraction(3)})  # x*-1/2, see below
@given(TREES, POINTS)
def test_to_text_round_trips_with_the_same_value(tree, env):
    text = to_text(tree)
    assume(len(text) <= expr.MAX_TEXT)
    again = only_clear_errors(expr.parse, text)
    if again is None:               # only a depth beyond MAX_DEPTH may be refused
        return
    assert expr.parse(to_text(again)) == again       # printing is canonical
    env = {**{n: Fraction(1) for n in expr.free_names(tree)}, **env}
    assert _value(again, env) == _value(tree, env)
    assert expr.free_names(again) == expr.free_names(tree)


@pytest.mark.parametrize("text", ["x*(-1/2)", "x*(y/w1)", "x-(y-u)", "x/(y*u)", "x/(y/u)"])
def test_to_text_reads_back_to_the_same_tree(text):
    """Found by fuzzing: a*(b/c) printed as a*b/c (fixed in 571ecd1)."""
    tree = expr.parse(text)
    assert expr.parse(to_text(tree)) == tree


def _boxes(names):
    return st.fixed_dictionaries({n: st.tuples(
        st.fractions(min_value=-10, max_value=10, max_denominator=6),
        st.fractions(min_value=0, max_value=5, max_denominator=6)).map(lambda t: (t[0], t[0] + t[1]))
        for n in names})


@example(("pow", ("var", "x"), 2), {"x": (Fraction(-1), Fraction(2))}, {"x": Fraction(0)})
@example(("call", "abs", (("var", "x"),)), {"x": (Fraction(-3), Fraction(1))}, {"x": Fraction(1, 2)})
@example(("div", ("num", Fraction(1)), ("var", "x")), {"x": (Fraction(1), Fraction(2))},
         {"x": Fraction(2)})
@example(("mul", ("var", "x"), ("var", "x")), {"x": (Fraction(-2), Fraction(3))}, {"x": Fraction(-2)})
@given(TREES, _boxes(["x", "y", "w1", "u", "x'"]), st.data())
def test_interval_encloses_every_value_in_the_box(tree, box, data):
    if isinstance(data, dict):      # an @example passes the point directly
        point = data
    else:
        t = st.fractions(min_value=0, max_value=1, max_denominator=12)
        point = {n: lo + data.draw(t) * (hi - lo) for n, (lo, hi) in box.items()}
    box = {**{n: (Fraction(0), Fraction(0)) for n in expr.free_names(tree)}, **box}
    point = {**{n: Fraction(0) for n in expr.free_names(tree)}, **point}
    point = {n: min(max(v, box[n][0]), box[n][1]) for n, v in point.items()}
    try:
        lo, hi = enclose(tree, box)
    except ZeroDivisionError:       # a divisor interval that contains 0 is refused
        return
    value = evaluate(tree, point)     # never divides by 0 when interval did not
    assert lo <= value <= hi


TOKENS = st.sampled_from(["x", "r", "w1", "x'", "abs", "max", "min", "(", ")", ",", "+", "-",
                          "*", "/", "^", "**", "1", "0", "0.5", "1e3", "1/3", " ", "__import__",
                          "'os'", ".", "[", "]", "lambda", ":", "9" * 250, "2^99", "e", "\n"])


@example("__import__('os').system('touch /tmp/certify_pwned')")
@example("(" * 5000)
@example("(" * 70 + "x" + ")" * 70)
@example("-" * 3000 + "x")
@example("x^17")
@example("x^-1")
@example("1e999999999")
@example("1/0")
@example("max()")
@example("abs(x, y)")
@example("9" * 201)
@example("x\x00")
@FUZZ
@given(st.one_of(st.text(max_size=200), st.lists(TOKENS, max_size=60).map("".join)))
def test_parse_accepts_a_tree_or_gives_a_clear_error(text):
    tree = only_clear_errors(expr.parse, text)
    if tree is not None:
        assert expr.parse(to_text(tree)) == tree
    assert not os.path.exists("/tmp/certify_pwned")


@pytest.mark.parametrize("text", ["1e999999999*r", "1E+999999999", ".5e99999999", "x*1e-99999999"])
def test_a_huge_decimal_exponent_is_refused_quickly(text):
    """Found by fuzzing: Fraction('1e999999999') hung the parser (fixed in ef7df6c)."""
    assert only_clear_errors_within(5, expr.parse, text) is None


def only_clear_errors_within(seconds, fn, *args):
    """`only_clear_errors` with a shorter hang limit."""
    with no_hang(seconds):
        try:
            return fn(*args)
        except CertifyError as err:
            assert str(err)
            return None


# -------------------------------------------------------------- network specs

JSON = st.recursive(
    st.one_of(st.none(), st.booleans(), st.integers(-10**6, 10**6), st.text(max_size=12),
              st.sampled_from(["17/30*r", "r", "inf_norm", "0", "1/0", "x", "G1:1", "odd"])),
    lambda c: st.one_of(st.lists(c, max_size=4), st.dictionaries(st.text(max_size=8), c, max_size=4)),
    max_leaves=20)


def _paths(value, prefix=()):
    yield prefix
    if isinstance(value, dict):
        for k, v in value.items():
            yield from _paths(v, prefix + (k,))
    elif isinstance(value, list):
        for k, v in enumerate(value):
            yield from _paths(v, prefix + (k,))


CASE_PATHS = list(_paths(CASE))[1:]
ODD = ["", "x", "r", "-1", "0", "1/0", "1e400", "10**9", "9" * 500, "__import__('os')",
       "G9:1", "G1:0", "G1:-5", "odd", "even", "single", "inf_norm", "abs(x)", "x^99",
       "(" * 100, "17/30*x + 3/20*w1 + 3/20*w2 + 5*u + v"]
VALUES = st.one_of(JSON, st.sampled_from(ODD), st.integers(-10**9, 10**9),
                   st.lists(st.sampled_from(ODD), max_size=3))


@st.composite
def mutated_case(draw):
    """Apply 1–4 structure-aware mutations to the case-study spec."""
    data = copy.deepcopy(CASE)
    for _ in range(draw(st.integers(1, 4))):
        path = draw(st.sampled_from(CASE_PATHS))
        parent = data
        try:
            for k in path[:-1]:
                parent = parent[k]
            parent[path[-1]]
        except (KeyError, IndexError, TypeError):
            continue
        if not isinstance(parent, (dict, list)):     # an index into a string
            continue
        key, action = path[-1], draw(st.sampled_from(["delete", "replace", "rename", "dup"]))
        if action == "delete":
            del parent[key]
        elif action == "replace":
            parent[key] = draw(VALUES)
        elif action == "rename" and isinstance(parent, dict):
            parent[draw(st.sampled_from(ODD + ["classes", "offsets", "period"]))] = parent.pop(key)
        elif action == "dup" and isinstance(parent, list):
            parent.append(copy.deepcopy(parent[key]))
    return data


def _load_and_fold(data):
    net = load_network(data)
    net.quotient()
    return net


@pytest.mark.parametrize("where", ["residues", "exception", "node", "link"])
def test_a_list_as_a_name_gets_a_clear_error(where):
    """Found by fuzzing: `value not in classes` raised TypeError (fixed in a01864f)."""
    data = copy.deepcopy(CASE)
    if where == "residues":
        data["subnetworks"]["G2"]["residues"] = [[], "even"]
    elif where == "exception":
        data["subnetworks"]["G1"]["exceptions"]["2"]["class"] = {"a": 1}
    elif where == "node":
        data["nodes"] = {"n": {"class": ["odd"], "neighbours": []}}
    else:
        data["links"][0]["target"] = ["G3"]
    assert only_clear_errors(_load_and_fold, data) is None


def _without_gains(cls):
    data = copy.deepcopy(CASE)
    del data["classes"][cls]["gains"]
    return data


@example({"classes": {}, "subnetworks": {}})
@example({"classes": {"a": None}})
@example(_without_gains("odd"))   # found by fuzzing: normalize read the gains load_spec derives
@example([])
@example({"links": [{"source": "G1:1", "target": "G1", "cell": 0}] * 2})
@FUZZ
@given(st.one_of(JSON, mutated_case()))
def test_load_network_gives_a_network_or_a_clear_error(data):
    net = only_clear_errors(_load_and_fold, data)
    if net is not None:
        assert normalize(load_network(json.loads(json.dumps(normalize(net))))) == normalize(net)


def _spec_file(raw):
    fd, path = tempfile.mkstemp(suffix=".toml")
    with os.fdopen(fd, "wb") as fh:
        fh.write(raw)
    return path


def _load_spec_bytes(raw):
    path = _spec_file(raw)
    try:
        net = only_clear_errors(lambda: load_spec(path).quotient())
    finally:
        os.unlink(path)
    return net


def _byte(draw, line):
    if not line:
        return line
    i = draw(st.integers(0, len(line) - 1))
    return line[:i] + bytes([draw(st.integers(0, 255))]) + line[i + 1:]


def _token(draw, line):
    old = draw(st.sampled_from([b"17/30", b"odd", b"even", b"2", b"G1", b"r", b"[", b"=",
                                b'"', b"cell = 0", b"offsets", b"inf_norm"]))
    new = draw(st.sampled_from([b"", b"x", b"-1", b"0", b"1e999", b"[[", b"{", b"\xff",
                                b"odd", b"G9", b'"""', b"99999999", b"0.1"]))
    return line.replace(old, new)


@st.composite
def mutated_toml(draw):
    """Delete, duplicate, swap or corrupt lines and bytes of the TOML."""
    return b"\n".join(edit_lines(draw, CASE_TOML.split(b"\n"), {"byte": _byte, "token": _token}))


@example(b"")
@example(b"\xff\xfe")
@example(CASE_TOML.replace(b"17/30*x", b"__import__('os').system('id')"))
@example(CASE_TOML.replace(b"period = 2", b"period = 1e3", 1))
@example(CASE_TOML + b"\n[[links]]\nsource = \"G4:1\"\ntarget = \"G1\"\ncell = 0\n")
@FUZZ
@given(st.one_of(st.binary(max_size=300), mutated_toml()))
def test_load_spec_gives_a_network_or_a_clear_error(raw):
    _load_spec_bytes(raw)


@pytest.mark.parametrize("raw", [b"[classes.odd]\nstates = [" + b"[" * 5000,
                                 b"x = " + b"{a = " * 3000])
def test_deeply_nested_toml_gets_a_clear_error(raw):
    """Found by fuzzing: a RecursionError traceback."""
    assert _load_spec_bytes(raw) is None


def test_load_spec_reads_the_unmutated_case_study():
    q = _load_spec_bytes(CASE_TOML)
    assert q is not None and "G1:2" in q.nodes


# ------------------------------------------ quotient vs brute-force truncation

def _class(m, kappa=Fraction(1, 2), rho_w=Fraction(1, 4), psi=Fraction(1)):
    """A scalar affine class x+ = kappa x + sum_k (rho_w/m) w_k + u, V = |x - x'|."""
    internal = [f"w{k}" for k in range(m)]
    dyn = " + ".join([f"{kappa}*x"] + [f"{rho_w / m}*{w}" for w in internal] + ["u"])
    return {"states": ["x"], "inputs": ["u"], "internal": internal, "outputs": ["y"],
            "dynamics": {"x": dyn}, "output_map": {"y": "x"}, "state_set": {"x": [0, 10]},
            "input_set": {"u": {"set": [0, 1]}}, "safe_set": {"x": [0, 10]},
            "lyapunov": "inf_norm",
            "gains": {"psi_lower": f"{psi}*r", "psi_upper": "r", "kappa": f"{kappa}*r",
                      "rho_w": f"{rho_w}*r" if m else "0", "rho_u": "r", "gamma_hat": "r",
                      "ell": "r"}}


# "cell2" and "cell3" once collided with the node of an exceptional cell 2 or 3.
CLASS_POOL = {**{f"c{m}{v}": m for m in range(1, 4) for v in "ab"}, "cell2": 1, "cell3": 2}
OFFSET = st.sampled_from([-4, -3, -2, -1, 1, 2, 3, 4])


@st.composite
def periodic_networks(draw):
    """Periods 1–4, random offsets, exceptions, links and finite nodes."""
    names = [f"G{k}" for k in range(draw(st.integers(1, 3)))]
    subnets, used = {}, set()
    for s in names:
        period = draw(st.integers(1, 4))
        residues = [draw(st.sampled_from(sorted(CLASS_POOL))) for _ in range(period)]
        offsets = {c: draw(st.lists(OFFSET, min_size=CLASS_POOL[c], max_size=CLASS_POOL[c]))
                   for c in sorted(set(residues))}
        exceptions = {}
        for cell in draw(st.sets(st.integers(1, 9), max_size=3)):
            c = draw(st.sampled_from(sorted(CLASS_POOL)))
            exceptions[str(cell)] = {"class": c, "offsets": draw(
                st.lists(OFFSET, min_size=CLASS_POOL[c], max_size=CLASS_POOL[c]))}
            used.add(c)
        used |= set(residues)
        subnets[s] = {"period": period, "residues": residues, "offsets": offsets,
                      "exceptions": exceptions}
    cell_ref = st.builds(lambda s, c: f"{s}:{c}", st.sampled_from(names), st.integers(1, 12))
    nodes = {}
    for k in range(draw(st.integers(0, 2))):
        c = draw(st.sampled_from(sorted(CLASS_POOL)))
        refs = st.one_of(cell_ref, st.sampled_from([f"n{j}" for j in range(k)] or ["G0:1"]))
        nodes[f"n{k}"] = {"class": c, "neighbours": draw(
            st.lists(refs, min_size=CLASS_POOL[c], max_size=CLASS_POOL[c]))}
        used.add(c)
    sources = st.one_of(cell_ref, st.sampled_from(sorted(nodes) or ["G0:1"]))
    links = []
    for s, sub in subnets.items():       # feed every virtual cell a cell can reach
        offs = [d for o in sub["offsets"].values() for d in o] + \
               [d for e in sub["exceptions"].values() for d in e["offsets"]]
        for cell in range(min(offs + [1]) + 1, 1):
            links.append({"source": draw(sources), "target": s, "cell": cell})
    third = st.sampled_from([Fraction(1, 5), Fraction(1, 2), Fraction(4, 5)])
    classes = {c: _class(CLASS_POOL[c], draw(third), draw(third) / 2,
                         draw(st.sampled_from([Fraction(1, 2), Fraction(1)])))
               for c in sorted(used)}
    return {"classes": classes, "subnetworks": subnets, "nodes": nodes, "links": links}


def _cell(spec, subnet, cell, refine=True):
    """Return (node, class, offsets) of a real cell, from docs/spec.md.

    An exceptional cell is SUBNET:N; so is a regular cell whose class and
    in-neighbours' unrefined nodes (per slot) match no cell far out (past
    cell 100, beyond every exception and offset here) of its residue's class.
    """
    sub = spec["subnetworks"][subnet]
    if str(cell) in sub.get("exceptions", {}):
        e = sub["exceptions"][str(cell)]
        return f"{subnet}:{cell}", e["class"], e["offsets"]
    c = sub["residues"][(cell - 1) % sub["period"]]
    if refine:
        def sig(n):
            cls, _, offs = _cell(spec, subnet, n, False)
            return cls, tuple(_resolve(spec, f"{subnet}:{n + d}", False) for d in offs)
        far = {sig(n) for n in range(101, 101 + sub["period"])}
        if sig(cell) not in far:
            return f"{subnet}:{cell}", c, sub["offsets"][c]
    return f"{subnet}.{c}", c, sub["offsets"][c]


def _resolve(spec, ref, refine=True):
    """Return the node of a reference: a node name or SUBNET:INDEX (virtual via links)."""
    if ref in spec.get("nodes", {}):
        return ref
    subnet, _, index = ref.partition(":")
    index = int(index)
    if index >= 1:
        return _cell(spec, subnet, index, refine)[0]
    link = next(l for l in spec["links"] if l["target"] == subnet and l["cell"] == index)
    return _resolve(spec, link["source"], refine)


def truncation(spec, cells):
    """Return the quotient images (target, source, slot) of the edges into cells 1..N."""
    edges, classes = set(), {}
    for subnet in spec["subnetworks"]:
        for cell in range(1, cells + 1):
            node, cls, offsets = _cell(spec, subnet, cell)
            classes[node] = cls
            for slot, d in enumerate(offsets):
                edges.add((node, _resolve(spec, f"{subnet}:{cell + d}"), slot))
    for name, n in spec.get("nodes", {}).items():
        classes[name] = n["class"]
        for slot, ref in enumerate(n["neighbours"]):
            edges.add((name, _resolve(spec, ref), slot))
    return edges, classes


def enough_cells(spec):
    """E + 2S + p, the bound of the quotient lemma (proofs/quotient.py), per network."""
    out = 1
    for sub in spec["subnetworks"].values():
        offs = [abs(d) for o in sub["offsets"].values() for d in o] + \
               [abs(d) for e in sub.get("exceptions", {}).values() for d in e["offsets"]]
        out = max(out, max(map(int, sub.get("exceptions", {})), default=0) + 2 * max(offs)
                  + sub["period"])
    return out


CASE_EDGES = {("G1:2", "G1:1", 0), ("G3:2", "G2:1", 0), ("G4:2", "G3.odd", 0)}


@example(CASE, 1)
@example({"classes": {"c1a": _class(1)}, "nodes": {},
          "subnetworks": {"G0": {"period": 1, "residues": ["c1a"], "offsets": {"c1a": [-4]},
                                 "exceptions": {"9": {"class": "c1a", "offsets": [4]}}}},
          "links": [{"source": "G0:12", "target": "G0", "cell": c} for c in (-3, -2, -1, 0)]}, 3)
@given(periodic_networks(), st.integers(1, 40))
def test_quotient_agrees_with_brute_force_truncations(spec, cells):
    net = load_network(spec)
    q = net.quotient()
    got = {(e.target, e.source, e.slot) for e in q.edges}
    small, small_classes = truncation(spec, cells)
    assert small <= got, "a truncated edge has no quotient edge"
    big, big_classes = truncation(spec, enough_cells(spec))
    assert big == got, "a quotient edge appears in no truncation, or one is missing"
    assert truncation(spec, enough_cells(spec) + 13)[0] == got
    assert {n: node.cls.name for n, node in q.nodes.items()} == big_classes
    if spec is CASE:
        assert CASE_EDGES <= got and len(q.nodes) == 16 and len(got) == 38


# --------------------------- quotient verdicts vs brute force on the cells

SMALL = st.sampled_from([Fraction(0), Fraction(1, 10), Fraction(1, 4), Fraction(1, 2),
                         Fraction(4, 5), Fraction(1), Fraction(3, 2)])


def _gains_of(spec, cls):
    g = spec["classes"][cls]["gains"]
    c = lambda t: Fraction(t.split("*")[0]) if "*" in t else (Fraction(1) if t == "r" else Fraction(0))
    return {k: c(v) for k, v in g.items()}


@given(periodic_networks(), st.data())
def test_quotient_verdicts_agree_with_brute_force_on_the_cells(spec, data):
    """Random class-uniform parameters: the checker's verdict on each quotient node,
    edge and SCC is the conjunction of the same inequality over the cells."""
    import networkx as nx

    from certify.check import obligations
    net = load_network(spec)
    q = net.quotient()
    edges, classes = truncation(spec, enough_cells(spec))
    par = {n: {k: data.draw(SMALL) for k in ("varpi", "vartheta", "eta_x")} for n in q.nodes}
    phi = {(t, s): data.draw(SMALL) for t, s, _ in edges}
    graph = nx.DiGraph()
    graph.add_nodes_from(q.nodes)
    graph.add_edges_from((s, t) for t, s, _ in edges)
    comps = sorted(tuple(sorted(c)) for c in nx.strongly_connected_components(graph))
    assert comps == q.sccs
    lam = {c: data.draw(st.sampled_from([Fraction(1, 2), Fraction(9, 10)])) for c in comps}
    sigma = {n: data.draw(st.sampled_from([Fraction(1), Fraction(2)])) for n in q.nodes}
    payload = {"precision": "3/2", "epsilon": "3",
               "parameters": {n: {"varpi": str(p["varpi"]), "vartheta": str(p["vartheta"]),
                               "eta_x": str(p["eta_x"]), "eta_x_max": str(p["eta_x"]),
                               "eta_u": "0",
                               "phi": {s: str(phi[(t, s)]) for t, s in phi if t == n}}
                           for n, p in par.items()},
               "small_gain": [{"scc": list(c), "lambda": str(lam[c]),
                               "sigma": {n: str(sigma[n]) for n in c}} for c in comps]}
    verdict = {o.id: o.holds for o in obligations.discharge(payload, q)}
    g = {n: _gains_of(spec, classes[n]) for n in q.nodes}
    alpha = {n: g[n]["psi_lower"] for n in q.nodes}            # alpha = psi_lower / ell, ell = r
    scc_of = {n: c for c in comps for n in c}
    want14, want26 = {}, {c: True for c in comps}
    for t, s, _ in edges:          # every cell edge, as the quotient maps it
        ok = par[s]["varpi"] / alpha[s] + phi[(t, s)] <= par[t]["vartheta"]
        want14[(t, s)] = want14.get((t, s), True) and ok
        if scc_of[t] == scc_of[s]:
            gamma = g[t]["rho_w"] / ((1 - g[t]["kappa"]) * alpha[s])
            want26[scc_of[t]] &= gamma * sigma[s] <= lam[scc_of[t]] * sigma[t]
    for (t, s), ok in want14.items():
        assert verdict[f"compositional:{t}<-{s}"] is ok
    for c, ok in want26.items():
        assert verdict[f"small_gain:{'+'.join(c)}"] is ok
    for n, p in par.items():
        k = g[n]
        assert verdict[f"quantization:{n}"] is (k["gamma_hat"] * p["eta_x"] <= (1 - k["kappa"])
                                                * p["varpi"] - k["rho_w"] * p["vartheta"])
        assert verdict[f"uniform_varpi:{n}"] is (0 < p["varpi"] <= Fraction(3, 2))
    event("all (14) hold" if all(want14.values()) else "some (14) fails")
    event("all (26) hold" if all(want26.values()) else "some (26) fails")


@st.composite
def single_use_rational_trees(draw, names=("x", "y", "w1", "u")):
    """Trees of + - * / and negation in which each name occurs at most once."""
    pool = list(draw(st.permutations(names)))

    def build(depth):
        if depth == 0 or not pool or draw(st.booleans()):
            if pool and draw(st.booleans()):
                return ("var", pool.pop())
            return ("num", draw(st.fractions(-5, 5, max_denominator=4)))
        if draw(st.integers(0, 4)) == 0:
            return ("neg", build(depth - 1))
        op = draw(st.sampled_from(["add", "sub", "mul", "div"]))
        return (op, build(depth - 1), build(depth - 1))
    return build(4)


@example(("mul", ("var", "x"), ("var", "y")), {"x": (Fraction(-1), Fraction(2)),
                                               "y": (Fraction(-3), Fraction(1))})
@example(("div", ("num", Fraction(1)), ("var", "x")), {"x": (Fraction(1), Fraction(4))})
@example(("sub", ("var", "x"), ("neg", ("var", "y"))), {"x": (Fraction(0), Fraction(1)),
                                                        "y": (Fraction(2), Fraction(3))})
@given(single_use_rational_trees(), _boxes(["x", "y", "w1", "u"]))
def test_interval_is_tight_when_each_name_occurs_once(tree, box):
    """Single-use + - * / is monotone in each name, so the range's ends are at corners."""
    import itertools
    names = sorted(expr.free_names(tree))
    try:
        lo, hi = enclose(tree, box)
    except ZeroDivisionError:
        return
    values = [_value(tree, dict(zip(names, corner)))
              for corner in itertools.product(*(box[n] for n in names))]
    assert None not in values
    assert (lo, hi) == (min(values), max(values))

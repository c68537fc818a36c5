"""Exact wording of representative errors, pinned in one table.

Other tests assert on an error's fields (key, class, value, equation);
this table is where the rendered sentences themselves are pinned, so
that a change of wording is one deliberate edit here. Each row gives
the error's class, its fields and its text exactly as the user sees it.
"""

import copy
from fractions import Fraction

import pytest

from certify.check import envelope, expr, tables, verify
from certify.check.errors import CertifyError, FormatError, SpecError
from certify.check.network import load_network
from certify.check.rational import read_rational
from tests.check.test_quadratic import coef, make_class, mat, prove
from tests.helpers import build, run
from tests.test_fuzz_spec import CASE

PEM = b"-----BEGIN PUBLIC KEY-----\nAAAA\n-----END PUBLIC KEY-----\n"


def _raise(**fields):
    raise CertifyError("gains must be c*r", **fields)


def _spec(edit):
    spec = copy.deepcopy(CASE)
    edit(spec)
    return lambda: load_network(spec)


def _payload(**changed):
    p = build.case_study_payload()
    p.update(changed)
    return lambda: verify._shape(p)


def _table(tmp, text, names=("a", "b")):
    path = tmp / "t.csv"
    path.write_bytes(text)
    return lambda: tables.read_table(path, "t.csv", names, lambda n, cells, header: None)


def _nested(depth):
    value = 0
    for _ in range(depth):
        value = [value]
    return value


# name, call, error class, fields, rendered text
WORDING = [
    ("every field", lambda: _raise(file="net.toml", key="classes.odd.gains.kappa", cls="odd",
                                   value="r^2", equation="(14)", fix="write a linear gain"),
     CertifyError, {"key": "classes.odd.gains.kappa", "cls": "odd", "equation": "(14)"},
     "net.toml: key 'classes.odd.gains.kappa': class odd: gains must be c*r (value: r^2); "
     "breaks (14). Fix: write a linear gain"),
    ("json float", lambda: envelope.read_json(b"[0.125]", what="payload"),
     FormatError, {"value": "0.125"},
     'payload: JSON floats are refused (value: 0.125). Fix: write exact numbers as "p/q" '
     "strings"),
    ("duplicate key", lambda: envelope.read_json(b'{"a": 1, "a": 2}'),
     FormatError, {"value": "a"},
     "certificate: duplicate key in JSON object (value: a). Fix: write each key once"),
    ("not a number", lambda: read_rational("4/x"),
     FormatError, {"value": "4/x"},
     'not an exact number (value: 4/x). Fix: write "p/q" or an integer'),
    ("unexpected character", lambda: expr.parse("2 $ x"),
     SpecError, {},
     "unexpected character '$' at position 2 in expression '2 $ x'. Fix: use numbers, "
     "names, + - * / ^ and the functions abs, max, min, sin, cos, exp, log, sqrt, tanh"),
    ("unknown key", _spec(lambda s: s.update(zzz=1)),
     SpecError, {"key": "network"},
     "key 'network': unknown key 'zzz'. Fix: use classes, subnetworks, nodes, links and "
     "tables"),
    ("unknown key, shown to 40 characters", _spec(lambda s: s.update({"z" * 50: 1})),
     SpecError, {"key": "network"},
     "key 'network': unknown key '" + "z" * 40 + "'. Fix: use classes, subnetworks, nodes, "
     "links and tables"),
    ("weights not positive", _spec(lambda s: s["classes"]["odd"].update(
        lyapunov={"kind": "weighted_inf_norm", "weights": {"x": "0"}})),
     SpecError, {"key": "classes.odd.lyapunov.weights", "cls": "odd", "value": ["0"],
                 "equation": "(16)"},
     "key 'classes.odd.lyapunov.weights': class odd: weights must be positive (value: ['0']); "
     "breaks (16)"),
    ("gain names", _spec(lambda s: s["classes"]["odd"]["gains"].pop("kappa")),
     SpecError, {"key": "classes.odd.gains", "cls": "odd", "equation": "(16)–(18)"},
     "key 'classes.odd.gains': class odd: missing gain 'kappa'; breaks (16)–(18)"),
    ("certify/1", _payload(format="certify/1"),
     FormatError, {"key": "format"},
     "key 'format': this is a certify/1 certificate, which this checker no longer reads. "
     "Fix: regenerate it from its spec: certify design SPEC --key KEY -o CERT (certify/2 "
     "keys node parameters by `parameters`)"),
    ("unknown format", _payload(format="certify/9"),
     FormatError, {"key": "format", "value": "'certify/9'"},
     "key 'format': unknown format version (value: 'certify/9'). Fix: this checker reads "
     "'certify/2'"),
    ("unknown payload key", _payload(zzz=1),
     FormatError, {"key": "payload", "value": None},
     "key 'payload': unknown key 'zzz'. Fix: a certify/2 payload has exactly ['design', "
     "'epsilon', 'format', 'network', 'network_sha256', 'obligations', 'parameters', "
     "'precision', 'small_gain'] and optionally ['optimality', 'parameters_table']"),
    ("table path", lambda: tables._read("../t.csv", "tables.nodes", ".", ("a",), None, False),
     SpecError, {"key": "tables.nodes", "value": "'../t.csv'"},
     "key 'tables.nodes': a table path is relative, with no '..' or hidden parts (value: "
     "'../t.csv'). Fix: e.g. nodes = \"rooms.csv\""),
    ("table directory", lambda: tables._read("t.csv", "tables.nodes", None, ("a",), None, False),
     SpecError, {"key": "tables.nodes"},
     "key 'tables.nodes': this network's nodes are in CSV tables. Fix: give the directory "
     "that holds them (certify check --data DIR)"),
    ("payload not an object", lambda: verify._shape([]),
     FormatError, {"key": None},
     "the payload is not a JSON object"),
    ("proof splits", _spec(lambda s: s["classes"]["odd"].update(
        lyapunov={"kind": "quadratic", "P": [["1"]]}, proof={"splits": {}})),
     SpecError, {"key": "classes.odd.proof", "cls": "odd"},
     "key 'classes.odd.proof': class odd: proof splits are for the inf-norm kinds of V. "
     "Fix: remove proof, or use an inf-norm lyapunov kind"),
    ("too deep to canonicalize", lambda: envelope.canonical_json(_nested(envelope.MAX_DEPTH + 1)),
     FormatError, {"value": None},
     "value nests too deep for canonical JSON"),
    ("integer too large", lambda: envelope.canonical_json([10 ** 30]),
     FormatError, {"value": "1" + "0" * 23},   # the first 24 digits
     "integer beyond 2**53 - 1 has no exact RFC 8785 form (value: 100000000000000000000000). "
     'Fix: write it as a "p/q" string'),
    ("no exact JSON form", lambda: envelope.canonical_json([Fraction(1, 2)]),
     FormatError, {"value": "Fraction"},
     "value with no exact JSON form (value: Fraction)"),
    ("public key", lambda: envelope.load_public_key(PEM),
     FormatError, {},
     "not an Ed25519 PEM public key. Fix: pass the certify.pub that certify keygen wrote"),
]


# name, table bytes, the header's names, error fields, rendered text (tables.read_table)
TABLES = [
    ("empty table", b"", ("a", "b"), {"file": "t.csv"}, "t.csv: empty table: no header"),
    ("fixed header", b"a,c\n1,2\n", ("a", "b"), {"file": "t.csv, header", "value": "a,c"},
     "t.csv, header: the header is a,b (value: a,c)"),   # no parameter columns to name
]


@pytest.mark.parametrize("name,call,kind,fields,text", WORDING, ids=[w[0] for w in WORDING])
def test_an_error_reads_exactly(name, call, kind, fields, text):
    with pytest.raises(CertifyError) as info:
        call()
    err = info.value
    assert type(err) is kind
    assert {f: getattr(err, f) for f in fields} == fields
    assert str(err) == err.render() == text


def test_the_command_line_prefixes_the_command_and_the_file(tmp_path):
    pub = tmp_path / "bad.pub"
    pub.write_bytes(PEM)
    code, out, err = run("check", build.HERE / "good.cert", "--pub", pub)
    assert (code, out) == (2, "")
    assert err == (f"certify check: cannot read the public key: {pub}: not an Ed25519 PEM "
                   "public key. Fix: pass the certify.pub that certify keygen wrote\n")


@pytest.mark.parametrize("name,data,names,fields,text", TABLES, ids=[t[0] for t in TABLES])
def test_a_table_error_reads_exactly(tmp_path, name, data, names, fields, text):
    test_an_error_reads_exactly(name, _table(tmp_path, data, names), SpecError, fields, text)


def test_a_refused_obligation_gives_its_reason_exactly():
    # An obligation's reason is text for humans too: x^2/2 is not affine, so a
    # quadratic V proves none of kappa, rho_w, rho_u, and says why in these words.
    got = prove(make_class({"x": "x*x/2 + w"}, internal=["w"]), mat([[1]]), coef())
    reasons = {o.id.rsplit(".", 1)[1]: o.reason for o in got if not o.holds}
    assert reasons == dict.fromkeys(("kappa", "rho_w", "rho_u"),
                                    "dynamics not affine in (x, u, w): a quadratic V needs "
                                    "x+ = Ax + Bu + Ew + e")

"""Hostile and careless input files (issue 10, families 1, 3, 7, 8, 9).

Each family has a regression test built from the reproducer of the issue
(big inputs are built here, never committed), and one Hypothesis property
mutates a good certificate, a good controller in both formats and a good
spec, bytes and structure, and runs each through the in-process entry
points of ``certify check``, ``show``, ``check-controller`` and ``design``:
every run ends with exit 0, 1 or 2, never a traceback or a hang. Timing
figures live in ``benchmarks/bench_hostile.py``, not here.
"""

import base64
import copy
import io
import json
import os
import stat
import tracemalloc
from contextlib import contextmanager, redirect_stderr, redirect_stdout
from pathlib import Path

import pytest
import rfc8785
from hypothesis import HealthCheck, event, example, given, settings
from hypothesis import strategies as st

from certify.check import envelope, expr
from certify.check.controller import MAX_JSON_BYTES, grid_limit, read_controller
from certify.check.scots import MAX_LINE, parse_scots
from certify.check.errors import FormatError, SpecError
from certify.check.network import load_network
from certify.check.rational import read_rational
from certify.cli import main

from .test_fuzz_check import GOOD, PAYLOAD, PUB, WORK, sign, sign_bytes, structure_lies
from .test_fuzz_spec import CASE, CASE_TOML, mutated_toml, no_hang
from tests.strategies import edit_lines

ROOT = Path(__file__).resolve().parents[1]
CONTROLLERS = ROOT / "tests" / "data" / "controllers"
SCOTS = CONTROLLERS / "traffic_g1_odd_eta0.1.scs"
SCOTS_TEXT = SCOTS.read_text()
CERT = ROOT / "tests" / "data" / "certificates" / "good.cert"


@contextmanager
def _debug():
    """Let a bug raise (CERTIFY_DEBUG) instead of exiting 3."""
    old = os.environ.get("CERTIFY_DEBUG")
    os.environ["CERTIFY_DEBUG"] = "1"
    try:
        yield
    finally:
        if old is None:
            del os.environ["CERTIFY_DEBUG"]
        else:
            os.environ["CERTIFY_DEBUG"] = old


def run(*argv, seconds=60):
    """Run ``certify ARGV`` in-process: (exit code, stdout, stderr), never a traceback."""
    out, err = io.StringIO(), io.StringIO()
    with _debug(), no_hang(seconds), redirect_stdout(out), redirect_stderr(err):
        code = main([str(a) for a in argv])
    assert code in (0, 1, 2), (code, err.getvalue()[-400:])
    assert "Traceback" not in out.getvalue() + err.getvalue()
    return code, out.getvalue(), err.getvalue()


def _good_json():
    """The SCOTS controller for G1.odd in certify's JSON format."""
    from certify.synthesis.controller_file import certify_text
    from certify.synthesis.safety import LocalController
    local = LocalController.from_check(read_controller(SCOTS.read_bytes()), "G1.odd")
    return certify_text(local, ["x"], ["u"]).replace('"class":null', '"class":"odd"')


GOOD_JSON = _good_json()


def test_the_good_inputs_pass():
    assert run("check", CERT, "--pub", PUB)[0] == 0
    assert run("show", CERT)[0] == 0
    assert run("check-controller", CERT, SCOTS, "--cell", "G1:3", "--pub", PUB)[0] == 0


# ------------------------------------ family 1: linear work before the signature

HOSTILE = b'{"payloadType":"' + b'\\"' * 100_000     # 200 KB: an unterminated string of \"


def test_an_unterminated_string_of_escaped_quotes_is_refused_at_once(tmp_path):
    """Before: minutes in check, show and check-controller (a regex rescanned per quote)."""
    path = tmp_path / "hostile.cert"
    path.write_bytes(HOSTILE)
    assert len(HOSTILE) > 200_000
    with no_hang(10):
        code, _, err = run("check", path, "--pub", PUB)
        assert code == 2 and "not JSON: Unterminated string" in err and str(path) in err
        code, _, err = run("show", path)
        assert code == 2 and "Unterminated string" in err
        code, _, err = run("check-controller", path, SCOTS, "--cell", "G1:3", "--pub", PUB)
        assert code == 2 and "Unterminated string" in err


def _depth(value):
    if isinstance(value, list):
        return 1 + max(map(_depth, value), default=0)
    if isinstance(value, dict):
        return 1 + max(map(_depth, value.values()), default=0)
    return 0


TRICKY = st.text(st.sampled_from('[]{}"\\ab\u03d6'), max_size=8)
NESTED = st.recursive(TRICKY, lambda c: st.one_of(
    st.lists(c, max_size=3), st.dictionaries(TRICKY, c, max_size=3)), max_leaves=40)


@example(["\\", ["\\\\\"[[[["]], 0)
@example(json.loads("[" * 32 + '"]]]\\\\"' + "]" * 32), 0)
@example(json.loads("[" * 32 + '"]]]\\\\"' + "]" * 32), 1)
@given(st.builds(lambda depth, v: [v] if depth else v, st.integers(0, 1), NESTED),
       st.integers(0, 34))
def test_the_nesting_count_skips_strings_exactly(value, wrap):
    """Brackets, quotes and backslashes inside strings are never nesting."""
    for _ in range(wrap):
        value = [value]
    data = json.dumps(value, ensure_ascii=False).encode()
    if _depth(value) > envelope.MAX_DEPTH:
        with pytest.raises(FormatError, match="nests deeper than 32"):
            envelope.read_json(data)
    else:
        assert envelope.read_json(data) == value


# -------------------------- family 3: streamed reads, regular files, bounded grids

def test_a_fifo_or_a_device_is_refused_not_read(tmp_path):
    """Before: a FIFO as certificate blocked forever; design /dev/zero took 7.7 GB."""
    fifo = tmp_path / "cert.fifo"
    os.mkfifo(fifo)
    with no_hang(10):
        code, _, err = run("check", fifo, "--pub", PUB)
        assert code == 2 and "not a regular file" in err and str(fifo) in err
        code, _, err = run("check", CERT, "--pub", fifo)
        assert code == 2 and "cannot read the public key" in err
        code, _, err = run("check-controller", CERT, fifo, "--cell", "G1:3", "--pub", PUB)
        assert code == 2 and "not a regular file" in err
        code, _, err = run("design", "/dev/zero", "--precision", "4/5")
        assert code == 2 and "/dev/zero: not a regular file" in err
        code, _, err = run("show", tmp_path)
        assert code == 2 and "not a regular file" in err


def _controller(**edits):
    data = json.loads(GOOD_JSON)
    data.update(edits)
    return data


def test_a_controller_may_claim_no_bigger_grid_than_the_certificate_has(tmp_path):
    """Before: a 260-byte controller claiming 10^7 cells took minutes and 750 MB."""
    cert = json.loads(base64.b64decode(json.loads(GOOD)["payload"]))
    quotient = load_network(cert["network"]).quotient()
    # G1.odd: state set [0, 50] at eta_x 1/10 is 502 points; 16 times that at most.
    assert grid_limit(quotient, cert["parameters"], "G1.odd") == 16 * 502
    assert grid_limit(quotient, cert["parameters"], None) == 16 * 502
    huge = tmp_path / "huge.json"
    huge.write_text(json.dumps(_controller(grid={"eta": ["1/10"], "first": [50],
                                                 "count": [10 ** 7]},
                                           winning=[[0, 10 ** 7 - 1, [0]]])))
    assert huge.stat().st_size < 300
    tracemalloc.start()
    try:
        code, _, err = run("check-controller", CERT, huge, "--pub", PUB, seconds=20)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert code == 2 and "a grid has 1 to 8032 points (the certificate's grid" in err
    assert peak < 64 << 20          # refused before a cell was allocated
    # A grid 16 times finer than eta_x fits and is judged.
    fine = tmp_path / "fine.json"
    fine.write_text(json.dumps(_controller(grid={"eta": ["1/160"], "first": [800],
                                                 "count": [1601]}, winning=[])))
    code, out, _ = run("check-controller", CERT, fine, "--pub", PUB)
    assert code == 0 and "SAFE: 0 winning cells" in out


def test_a_big_controller_json_is_refused_unparsed(tmp_path):
    """Before: a 100 MB controller JSON was parsed whole (2.7 GB)."""
    big = tmp_path / "big.json"
    text = GOOD_JSON.rstrip()[:-1] + ',"pad":"' + "x" * MAX_JSON_BYTES + '"}'
    big.write_text(text)
    code, _, err = run("check-controller", CERT, big, "--pub", PUB, seconds=20)
    assert code == 2 and f"larger than {MAX_JSON_BYTES} bytes" in err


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


# ------------------------------------------------------ family 7: ASCII digits only

@pytest.mark.parametrize("text", ["\u09ea/5", "4/\u0665", "\uff14/5", " 4/5", "4/5 ", "4 /5",
                                  "\u0664", "4/5\n"])
def test_a_number_is_ascii_digits_without_spaces(text):
    """Before: precision "৪/5" (Bengali four) checked as 4/5; " 4/5" was stripped."""
    with pytest.raises(FormatError, match="not an exact number"):
        read_rational(text)
    with pytest.raises(FormatError, match="not an exact number"):
        read_rational(text, decimals=True)


def test_a_signed_certificate_with_other_digits_is_refused():
    lie = copy.deepcopy(PAYLOAD)
    lie["precision"] = "\u09ea/5"
    code, _, err = _check_bytes(sign(lie))
    assert code == 2 and "not an exact number" in err


def _check_bytes(data):
    path = WORK / "hardening.cert"
    path.write_bytes(data)
    return run("check", path, "--pub", PUB)


def test_other_digits_name_no_cell_and_no_number():
    spec = copy.deepcopy(CASE)
    spec["subnetworks"]["G1"]["exceptions"]["3\u0663"] = spec["subnetworks"]["G1"][
        "exceptions"]["2"]
    with pytest.raises(SpecError, match="an exceptional cell is a positive integer index"):
        load_network(spec)
    net = load_network(CASE)
    for ref in ("G1:\u0663", "G1:\uff13", "G1: 3"):
        with pytest.raises(SpecError, match="unknown cell reference"):
            net.node_of(ref)
    for text in ("\u09ea*x", "x^\u0662", "1e\u0663"):
        with pytest.raises(SpecError, match="unexpected character"):
            expr.parse(text)
    with pytest.raises(FormatError, match="line 88: not ASCII text"):
        parse_scots(SCOTS_TEXT.replace("\n50 0 \n", "\n5\u0660 0 \n"))


def test_a_duplicate_key_in_a_controller_is_refused(tmp_path):
    path = tmp_path / "dup.json"
    path.write_text(GOOD_JSON.replace('"node":"G1.odd"', '"node":"G1.odd","node":"G2.odd"'))
    code, _, err = run("check-controller", CERT, path, "--pub", PUB)
    assert code == 2 and "duplicate key in JSON object (value: node)" in err


def test_only_the_canonical_payload_is_accepted():
    """docs/certificate.md: the payload bytes must be their own RFC 8785 form."""
    assert _check_bytes(sign_bytes(rfc8785.dumps(PAYLOAD)))[0] == 0
    for body in (json.dumps(PAYLOAD).encode(), rfc8785.dumps(PAYLOAD) + b"\n",
                 json.dumps(dict(reversed(PAYLOAD.items())), separators=(",", ":")).encode(),
                 rfc8785.dumps(PAYLOAD).replace(b'"4/5"', b'"\\u0034/5"')):
        code, _, err = _check_bytes(sign_bytes(body))
        assert code == 2 and "the payload is not canonical JSON (RFC 8785)" in err


# --------------------------------------------------- family 8: SCOTS grids as written

def _lower_left(text):
    return SCOTS_TEXT.replace("#VECTOR:LOWER_LEFT\n#BEGIN:1\n5\n",
                              f"#VECTOR:LOWER_LEFT\n#BEGIN:1\n{text}\n")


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


# ------------------------------------------- family 9: the right file, the right exit

def _pems():
    from cryptography.hazmat.primitives import serialization as s
    from cryptography.hazmat.primitives.asymmetric import ec, ed25519, rsa
    pub = lambda k: k.public_key().public_bytes(s.Encoding.PEM,  # noqa: E731
                                                 s.PublicFormat.SubjectPublicKeyInfo)
    return {"rsa": pub(rsa.generate_private_key(65537, 1024)),
            "p256": pub(ec.generate_private_key(ec.SECP256R1())),
            "truncated": PUB.read_bytes()[:60],
            "private": ed25519.Ed25519PrivateKey.generate().private_bytes(
                s.Encoding.PEM, s.PrivateFormat.PKCS8, s.NoEncryption())}


def test_a_bad_public_key_is_blamed_on_the_key_file(tmp_path):
    """Before: every bad --pub read "cannot read the certificate: good.cert"."""
    for name, pem in _pems().items():
        pub = tmp_path / f"{name}.pub"
        pub.write_bytes(pem)
        code, _, err = run("check", CERT, "--pub", pub)
        assert code == 2 and err.startswith(f"certify check: cannot read the public key: {pub}: "
                                            "not an Ed25519 PEM public key"), err
        code, _, err = run("check-controller", CERT, SCOTS, "--cell", "G1:3", "--pub", pub)
        assert code == 2 and f"cannot read: {pub}: not an Ed25519" in err


def test_command_line_mistakes_name_the_argument_and_exit_2(tmp_path):
    code, _, err = run("check-controller", CERT, SCOTS, "--cell", "G1:0", "--pub", PUB)
    assert code == 2 and ("cannot read: argument --cell: key 'subnetworks.G1': cell 0 of "
                          "sub-network G1 does not exist") in err
    assert str(SCOTS) not in err
    spec = ROOT / "examples" / "road_traffic" / "network.toml"
    code, _, err = run("design", spec, "--precision", "abc")
    assert code == 2 and "argument --precision: not an exact number (value: abc)" in err
    assert "key 'argument'" not in err and str(spec) not in err
    code, _, err = run("design", spec)
    assert code == 2 and "argument --precision: --precision is required" in err
    code, _, err = run("design", spec, "--precision", "4/5", "--key", tmp_path / "k", "-o",
                       tmp_path)
    assert code == 2 and f"argument -o: {tmp_path} is a directory" in err
    regular = tmp_path / "file"
    regular.write_text("")
    code, _, err = run("keygen", regular)
    assert code == 2 and f"{regular}: not a directory" in err and "overwrite" not in err


def test_a_private_key_others_can_read_is_warned_about(tmp_path):
    from certify.signing import keygen, load_private_key
    key, _ = keygen(tmp_path / "keys")
    assert stat.S_IMODE(key.stat().st_mode) == 0o600
    err = io.StringIO()
    with redirect_stderr(err):
        load_private_key(key)
    assert err.getvalue() == ""
    key.chmod(0o640)
    with redirect_stderr(err):
        load_private_key(key)
    assert err.getvalue() == (f"warning: the private key {key} is readable or writable by "
                              f"group or others (mode 640); run chmod 600 {key}\n")


# -------------------------- the property: mutated files never give a traceback

POOL = [b"", b"0", b"-1", b"\\", b'"', b"[", b"]", b"{", b"}", b"\xff", b"\n", b" ",
        b"9" * 30, b"1e999", b"0.5", b"#END", "\u0663".encode(), b"\x00"]


@st.composite
def byte_mutation(draw, data):
    """Delete, insert, overwrite, duplicate or truncate spans of bytes."""
    for _ in range(draw(st.integers(1, 4))):
        i = draw(st.integers(0, len(data)))
        j = min(len(data), i + draw(st.integers(0, 40)))
        action = draw(st.sampled_from(["delete", "insert", "overwrite", "dup", "truncate"]))
        if action == "delete":
            data = data[:i] + data[j:]
        elif action == "insert":
            data = data[:i] + draw(st.sampled_from(POOL)) + data[i:]
        elif action == "overwrite":
            data = data[:i] + draw(st.binary(max_size=4)) + data[j:]
        elif action == "dup":
            data = data[:j] + data[i:j] + data[j:]
        else:
            data = data[:i]
    return data


def _edit(value, draw):
    """One structural edit of a JSON value: delete, replace or duplicate a part."""
    from .test_fuzz_spec import JSON, _paths
    paths = list(_paths(value))[1:]
    path = draw(st.sampled_from(paths))
    node = value
    for k in path[:-1]:
        node = node[k]
    action = draw(st.sampled_from(["delete", "replace", "dup"]))
    if action == "delete":
        del node[path[-1]]
    elif action == "replace":
        node[path[-1]] = draw(st.one_of(JSON, st.sampled_from(
            ["1/10", "0", -1, 10 ** 7, [0, 10 ** 7, [0]], "G1.odd", "\u0663", [], {}])))
    elif isinstance(node, list):
        node.append(copy.deepcopy(node[path[-1]]))
    return value


_SCOTS_LINES = ["", "#END", "#BEGIN:1", "5.00000004", "1e999", "0.1", "-0.1", "99999999 0",
                "\u0663 0", "#BEGIN:10000000 2", "15.1", "0 0 0"]


@st.composite
def scots_lines(draw):
    """Delete, duplicate, swap or replace lines of the SCOTS file."""
    replace = {"replace": lambda draw, line: draw(st.sampled_from(_SCOTS_LINES))}
    return "\n".join(edit_lines(draw, SCOTS_TEXT.split("\n"), replace)).encode("utf-8")


@st.composite
def hostile_inputs(draw):
    """(kind, bytes): a certificate, controller (JSON or SCOTS) or spec, mutated."""
    kind = draw(st.sampled_from(["cert", "json", "scots", "spec"]))
    structural = draw(st.booleans())
    if kind == "cert":
        data = sign(draw(structure_lies())) if structural else draw(byte_mutation(GOOD))
    elif kind == "json":
        if structural:
            value = json.loads(GOOD_JSON)
            for _ in range(draw(st.integers(1, 3))):
                value = _edit(value, draw) if isinstance(value, (dict, list)) and value else value
            data = json.dumps(value).encode()
        else:
            data = draw(byte_mutation(GOOD_JSON.encode()))
    elif kind == "scots":
        data = draw(scots_lines()) if structural else draw(byte_mutation(SCOTS_TEXT.encode()))
    else:
        data = draw(mutated_toml()) if structural else draw(byte_mutation(CASE_TOML))
    return kind, data


@example(("cert", HOSTILE))
@example(("json", json.dumps(_controller(grid={"eta": ["1/10"], "first": [0],
                                               "count": [10 ** 7]})).encode()))
@example(("scots", _lower_left("5.00000004").encode()))
@example(("spec", CASE_TOML.replace(b"period = 2", b"period = \xd9\xa3", 1)))
@settings(suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large,
                                 HealthCheck.function_scoped_fixture])
@given(hostile_inputs())
def test_a_mutated_input_gets_a_verdict_or_a_clear_error(tmp_path, case):
    kind, data = case
    path = tmp_path / {"cert": "c.cert", "json": "c.json", "scots": "c.scs",
                       "spec": "s.toml"}[kind]
    path.write_bytes(data)
    if kind == "cert":
        code = run("check", path, "--pub", PUB)[0]
        run("show", path)
        run("check-controller", path, SCOTS, "--cell", "G1:3", "--pub", PUB)
    elif kind == "spec":
        code = run("design", path, "--precision", "4/5", "--json")[0]
    else:
        code, out, err = run("check-controller", CERT, path, "--cell", "G1:3", "--pub", PUB,
                             "--json")
        assert json.loads(out)["safe"] is (code == 0)
    event(f"{kind}: exit {code}")

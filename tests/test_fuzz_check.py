"""Fuzz ``certify check``: only verdicts (exit 0/1) or clear errors (2).

Inputs come at four depths: arbitrary bytes as the certificate; any
payload bytes signed with the right key (so parsing is reached past the
signature); envelope mutations that are not re-signed (never VALID
unless the signed bytes are untouched); and payload mutations re-signed
by the honest key, the liar's attack. For re-signed changes of the
numbers, the verdict is cross-examined by an oracle written here from
the paper's inequalities (13), (14), (19), (26), (8) and the case
study's gains: an accepted lie is a soundness failure, a rejected truth
a completeness one.
"""

import base64
import copy
import io
import json
import os
import tempfile
from contextlib import redirect_stderr, redirect_stdout
from fractions import Fraction
from pathlib import Path

import pytest
import rfc8785
from hypothesis.control import currently_in_test_context
from hypothesis import HealthCheck, event, example, given, settings, strategies as st

from certify.check.envelope import PAYLOAD_TYPE, pae
from certify.check.verify import check_certificate
from certify.cli import main
from certify.signing import load_private_key
from tests.helpers import (GOOD_CERT as CERT, GOOD_JSON, HOSTILE, SCOTS, SCOTS_TEXT, _controller, _lower_left, run)
from tests.strategies import edit_lines
from tests.test_fuzz_spec import CASE_TOML, JSON, mutated_toml, no_hang

DATA = Path(__file__).parent / "data" / "certificates"
GOOD = (DATA / "good.cert").read_bytes()
PUB = DATA / "signer.pub"
ENVELOPE = json.loads(GOOD)
PAYLOAD = json.loads(base64.b64decode(ENVELOPE["payload"]))
WORK = Path(tempfile.mkdtemp(prefix="certify-fuzz-"))
FUZZ = settings(max_examples=4 * settings.default.max_examples,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])


def _signer_key():
    """Write the honest test key (fixed seed, tests/data/certificates/build.py)."""
    import hashlib

    from cryptography.hazmat.primitives import serialization
    from cryptography.hazmat.primitives.asymmetric.ed25519 import Ed25519PrivateKey
    key = Ed25519PrivateKey.from_private_bytes(hashlib.sha256(b"certify test signer").digest())
    path = WORK / "signer.key"
    path.write_bytes(key.private_bytes(serialization.Encoding.PEM,
                                       serialization.PrivateFormat.PKCS8,
                                       serialization.NoEncryption()))
    return load_private_key(path)


KEY = _signer_key()


def sign_bytes(body):
    """Return a DSSE envelope over arbitrary payload bytes, signed honestly."""
    sig = KEY.sign(pae(PAYLOAD_TYPE, body))
    return json.dumps({"payloadType": PAYLOAD_TYPE,
                       "payload": base64.b64encode(body).decode("ascii"),
                       "signatures": [{"keyid": ENVELOPE["signatures"][0]["keyid"],
                                       "sig": base64.b64encode(sig).decode("ascii")}]}).encode()


def sign(payload):
    """Sign a payload object (floats allowed: the checker must refuse them)."""
    return sign_bytes(rfc8785.dumps(payload))


def run_check(cert_bytes, pub=PUB, as_json=False):
    """Run ``certify check`` in-process; return (exit code, stdout, stderr)."""
    path = WORK / "cert"
    path.write_bytes(cert_bytes)
    out, err = io.StringIO(), io.StringIO()
    debug = os.environ.get("CERTIFY_DEBUG")
    os.environ["CERTIFY_DEBUG"] = "1"      # a bug raises here instead of exit 3
    try:
        with no_hang(), redirect_stdout(out), redirect_stderr(err):
            rc = main(["check", str(path), "--pub", str(pub)] + (["--json"] if as_json else []))
    finally:
        if debug is None:
            del os.environ["CERTIFY_DEBUG"]
        else:
            os.environ["CERTIFY_DEBUG"] = debug
    assert rc in (0, 1, 2)
    assert "Traceback" not in out.getvalue() + err.getvalue()
    if as_json:
        answer = json.loads(out.getvalue())
        assert answer["valid"] is (rc == 0) and (("error" in answer) is (rc == 2))
    elif rc == 2:
        assert "cannot read the certificate" in err.getvalue() and out.getvalue() == ""
    else:
        assert ("VALID" if rc == 0 else "INVALID") in out.getvalue()
    if currently_in_test_context():
        event(f"exit {rc}")
    return rc, out.getvalue(), err.getvalue()


def test_the_good_certificate_is_valid_and_a_lie_is_not():
    assert run_check(GOOD)[0] == 0
    bad = copy.deepcopy(PAYLOAD)
    bad["parameters"]["G3.odd"]["eta_x"] = "1/5"
    rc, out, _ = run_check(sign(bad))
    assert rc == 1 and "(19)" in out


@example(raw=b"", as_json=False)
@example(raw=b"{}", as_json=False)
@example(raw=b"[" * 100000, as_json=False)
@example(raw=b'{"payloadType": 1}', as_json=False)
@example(raw=GOOD[:-40], as_json=True)
@example(raw=GOOD.replace(b'"sig": "', b'"sig": "A'), as_json=True)
@FUZZ
@given(st.binary(max_size=400), st.booleans())
def test_check_arbitrary_bytes(raw, as_json):
    assert run_check(raw, as_json=as_json)[0] in (1, 2)


# Canonical (RFC 8785), as the signer writes: a non-canonical payload is refused first.
PAYLOAD_TEXT = rfc8785.dumps(PAYLOAD).decode()


@st.composite
def payload_bytes(draw):
    """Arbitrary bytes, arbitrary JSON, or the payload text corrupted."""
    kind = draw(st.sampled_from(["bytes", "json", "text"]))
    if kind == "bytes":
        return draw(st.binary(max_size=300))
    if kind == "json":
        return json.dumps(draw(JSON)).encode()
    text = PAYLOAD_TEXT
    for _ in range(draw(st.integers(1, 3))):
        i = draw(st.integers(0, len(text) - 1))
        j = min(len(text), i + draw(st.integers(0, 20)))
        text = text[:i] + draw(st.sampled_from(["", "1.5", "[", "}", '"', "9" * 450, "null",
                                                 '"1/0"', "-1", "1e5", '{"a":', "\\u0000"])) \
            + text[j:]
    return text.encode("utf-8", "surrogatepass")


@example(body=b"not json", as_json=False)
@example(body=b"[" * 40 + b"]" * 40, as_json=False)
@example(body=json.dumps({**PAYLOAD, "precision": 0.8}).encode(), as_json=False)
@example(body=json.dumps({**PAYLOAD, "format": "certify/2"}).encode(), as_json=False)
@example(body=json.dumps(PAYLOAD).replace('"4/5"', '"4/0"', 1).encode(), as_json=False)
@example(body=b'{"a": 1, "a": 2}', as_json=False)
@FUZZ
@given(payload_bytes(), st.booleans())
def test_check_signed_arbitrary_payloads(body, as_json):
    rc, _, _ = run_check(sign_bytes(body), as_json=as_json)
    if rc == 0:                      # a harmless edit (e.g. of the informative obligations)
        assert oracle_if_case_study(json.loads(body)) is None


@st.composite
def envelope_mutation(draw):
    """Mutate the envelope without re-signing."""
    env = copy.deepcopy(ENVELOPE)
    action = draw(st.sampled_from(["drop", "type", "payload", "sig", "keyid", "extra", "sigs"]))
    if action == "drop":
        env.pop(draw(st.sampled_from(sorted(env))))
    elif action == "type":
        env["payloadType"] = draw(st.sampled_from(["", "application/json", PAYLOAD_TYPE + " ", 7]))
    elif action == "payload":
        raw = bytearray(base64.b64decode(env["payload"]))
        i = draw(st.integers(0, len(raw) - 1))
        raw[i] = draw(st.integers(0, 255))
        env["payload"] = base64.b64encode(bytes(raw)).decode()
    elif action == "sig":
        sig = bytearray(base64.b64decode(env["signatures"][0]["sig"]))
        sig[draw(st.integers(0, len(sig) - 1))] ^= 1 << draw(st.integers(0, 7))
        env["signatures"][0]["sig"] = base64.b64encode(bytes(sig)).decode()
    elif action == "keyid":
        env["signatures"][0]["keyid"] = draw(st.sampled_from(["", "00" * 32, "x"]))
    elif action == "extra":
        env[draw(st.sampled_from(["extra", "payload_type"]))] = draw(JSON)
    else:
        env["signatures"] = draw(st.sampled_from([[], [{}], env["signatures"] * 2,
                                                  env["signatures"] * 20, "sig"]))
    return env


@FUZZ
@given(envelope_mutation())
def test_check_envelope_mutations_are_never_valid_unless_the_signed_bytes_are_kept(env):
    rc, _, _ = run_check(json.dumps(env).encode())
    if rc == 0:
        assert env["payload"] == ENVELOPE["payload"] and env["payloadType"] == PAYLOAD_TYPE
        assert any(s.get("sig") == ENVELOPE["signatures"][0]["sig"]
                   for s in env["signatures"] if isinstance(s, dict))


# ------------------------------------------------- re-signed payload lies

# The case study's gains (every class): kappa, rho_w, rho_u, gamma_hat, alpha.
K, RW, RU, G, A = Fraction(17, 30), Fraction(3, 10), Fraction(5), Fraction(1), Fraction(1)
SPAN_X = Fraction(50)


def _q(text):
    num, _, den = str(text).partition("/")
    return Fraction(int(num), int(den) if den else 1)


def oracle(payload):
    """Return the first paper inequality a case-study payload breaks, or None."""
    prec, eps = _q(payload["precision"]), _q(payload["epsilon"])
    cls = payload["parameters"]
    if eps < prec / A:
        return "(8)"
    for n, c in cls.items():
        v, t, ex, eu = (_q(c[k]) for k in ("varpi", "vartheta", "eta_x", "eta_u"))
        if not 0 < v <= prec:
            return f"(13) at {n}"
        if not 0 < ex <= SPAN_X or eu < 0:
            return f"grid at {n}"
        if G * max(ex, _q(c["eta_x_max"])) > (1 - K) * v - RW * t - RU * eu:
            return f"(19) at {n}"       # the claimed largest grid must satisfy (19) too
        for j, phi in c["phi"].items():
            if phi is None or _q(phi) < 0 or _q(cls[j]["varpi"]) / A + _q(phi) > t:
                return f"(14) on {n} <- {j}"
    gamma = RW / ((1 - K) * A)
    for sg in payload["small_gain"]:
        lam, sigma = _q(sg["lambda"]), {n: _q(s) for n, s in sg["sigma"].items()}
        if not 0 < lam < 1 or any(s <= 0 for s in sigma.values()):
            return "(26) lambda or sigma"
        for i in sg["scc"]:
            for j in cls[i]["phi"]:
                if j in sigma and gamma * sigma[j] > lam * sigma[i]:
                    return f"(26) on {i} <- {j}"
    return None


NUMBER_PATHS = ([("precision",), ("epsilon",)]
                + [("parameters", n, k) for n in PAYLOAD["parameters"]
                   for k in ("varpi", "vartheta", "eta_x", "eta_u")]
                + [("parameters", n, "phi", j) for n in PAYLOAD["parameters"]
                   for j in PAYLOAD["parameters"][n]["phi"]]
                + [("small_gain", k, "lambda") for k in range(len(PAYLOAD["small_gain"]))]
                + [("small_gain", k, "sigma", n) for k, sg in enumerate(PAYLOAD["small_gain"])
                   for n in sg["sigma"]])
NEAR = st.sampled_from([Fraction(4, 5), Fraction(8, 75), Fraction(9, 13), Fraction(1), Fraction(0),
                        Fraction(1, 10), Fraction(1, 1000)])
RATIONAL = st.one_of(
    st.builds(lambda c, d: c + d, NEAR, st.fractions(-1, 1, max_denominator=300)),
    st.builds(lambda c, k: c * k, NEAR, st.fractions(0, 3, max_denominator=7)),
    st.fractions(-2, 2, max_denominator=1000))


def _write(value):
    return str(value.numerator) if value.denominator == 1 else f"{value.numerator}/{value.denominator}"


@st.composite
def number_lies(draw):
    """Change 1–4 numbers of the good payload (exact, well-formed)."""
    payload = copy.deepcopy(PAYLOAD)
    for _ in range(draw(st.integers(1, 4))):
        *head, last = draw(st.sampled_from(NUMBER_PATHS))
        node = payload
        for k in head:
            node = node[k]
        node[last] = _write(draw(RATIONAL))
    return payload


def _lie(path, value):
    payload = copy.deepcopy(PAYLOAD)
    node = payload
    for k in path[:-1]:
        node = node[k]
    node[path[-1]] = value
    return payload


@example(_lie(("parameters", "G3.odd", "eta_x"), "8/75"))                 # the largest η^x: valid
@example(_lie(("parameters", "G3.odd", "eta_x"), "8/75" + "1"))           # just above 8/75
@example(_lie(("small_gain", 0, "lambda"), "9/14"))                    # λ below γ = 9/13
@example(_lie(("epsilon",), "79/100"))
@example(_lie(("parameters", "G4:2", "phi", "G3.odd"), "1/100"))          # (14) with φ > 0
@example(_lie(("parameters", "G1.odd", "varpi"), "0"))
@FUZZ
@given(number_lies())
def test_a_resigned_lie_about_the_numbers_is_never_valid(payload):
    rc, out, _ = run_check(sign(payload))
    broken = oracle(payload)
    event("oracle: " + ("holds" if broken is None else broken.split(" ")[0]))
    assert rc == (0 if broken is None else 1), broken or out   # sound, and complete here


@st.composite
def structure_lies(draw):
    """Delete, retype or duplicate any part of the payload, network included."""
    from .test_fuzz_spec import _paths
    payload = copy.deepcopy(PAYLOAD)
    paths = list(_paths(payload))[1:]
    for _ in range(draw(st.integers(1, 3))):
        path = draw(st.sampled_from(paths))
        node = payload
        try:
            for k in path[:-1]:
                node = node[k]
            node[path[-1]]
        except (KeyError, IndexError, TypeError):
            continue
        if not isinstance(node, (dict, list)):     # an index into a string
            continue
        action = draw(st.sampled_from(["delete", "replace", "dup"]))
        if action == "delete":
            del node[path[-1]]
        elif action == "replace":
            node[path[-1]] = draw(st.one_of(JSON, st.sampled_from(
                ["4/5", "0", "-1", "G1.odd", "inf_norm", "r", "2*r", "17/30*r", [], {}])))
        elif isinstance(node, list):
            node.append(copy.deepcopy(node[path[-1]]))
    return payload


@FUZZ
@given(structure_lies())
def test_a_resigned_structural_lie_gets_a_verdict_or_a_clear_error(payload):
    rc, out, _ = run_check(sign(payload))
    if rc == 0:
        verdict = check_certificate(sign(payload), PUB.read_bytes())
        assert verdict.valid and oracle_if_case_study(payload) is None


def oracle_if_case_study(payload):
    """Apply `oracle` when the network is still the case study's."""
    if payload.get("network") != PAYLOAD["network"]:
        return None
    try:
        return oracle(payload)
    except (KeyError, TypeError, ValueError, AttributeError, ZeroDivisionError):
        return "unreadable"


def _with_gain(kappa):
    payload = copy.deepcopy(PAYLOAD)
    payload["network"]["classes"]["odd"]["gains"]["kappa"] = kappa
    return payload


@pytest.mark.parametrize("gain", ["((((((((9)^16)^16)^16)^16)^16)^16)^16)*r",   # fixed in 4185b63
                                  "1e999999999*r", "1e-999999999*r"])       # fixed in ef7df6c
def test_a_huge_number_in_a_gain_is_refused_quickly(gain):
    """Found by fuzzing: these hung the checker; now a clear error within seconds."""
    rc, _, err = run_check(sign(_with_gain(gain)))
    assert rc == 2 and "classes.odd.gains.kappa" in err


def test_a_list_as_a_class_name_in_the_network_gets_a_clear_error():
    """Found by fuzzing: a TypeError through check_certificate (fixed in a01864f)."""
    payload = copy.deepcopy(PAYLOAD)
    payload["network"]["subnetworks"]["G2"]["residues"] = [[], "even"]
    rc, _, err = run_check(sign(payload))
    assert rc == 2 and "unknown class" in err


def test_check_never_runs_code_from_the_certificate():
    marker = WORK / "pwned"
    payload = _with_gain(f"__import__('os').system('touch {marker}')")
    rc, _, err = run_check(sign(payload))
    assert rc == 2 and "unexpected character" in err and not marker.exists()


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

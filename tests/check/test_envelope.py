"""Bounded JSON, DSSE PAE, Ed25519 and canonical JSON."""

import base64
import json

import pytest
import rfc8785
from cryptography.hazmat.primitives.asymmetric.ed25519 import Ed25519PrivateKey
from cryptography.hazmat.primitives.serialization import Encoding, PublicFormat
from hypothesis import example, given, strategies as st

from certify import signing
from certify.check import envelope
from certify.check.errors import FormatError
from tests.helpers import (HOSTILE, SCOTS, SIGNER_PUB, build, fields, refusal as _refusal, refused,
                           run, run_error)
from tests.test_fuzz_check import PUB
from tests.test_fuzz_spec import no_hang


def test_pae_matches_the_dsse_spec_example():
    assert envelope.pae("http://example.com/HelloWorld", b"hello world") == \
        b"DSSEv1 29 http://example.com/HelloWorld 11 hello world"


def test_pae_counts_bytes_not_characters():
    assert envelope.pae("t", "ϖ".encode()) == b"DSSEv1 1 t 2 " + "ϖ".encode()


@pytest.mark.parametrize("text,says", [
    (b'{"a": 0.1}', "JSON float"), (b'{"a": 1e5}', "JSON float"), (b'[NaN]', "NaN"),
    (b'[-Infinity]', "NaN or Infinity"), (b'{"a": 1, "a": 2}', "duplicate key"),
    (b'[' + b'9' * 401 + b']', "more than 400 digits"), (b'{"a": ', "not JSON"),
    (b'\xff\xfe', "not UTF-8"), (b'[' * 33 + b']' * 33, "deeper than 32"),
])
def test_read_json_refuses(text, says):
    with pytest.raises(FormatError, match=says.replace("(", r"\(")):
        envelope.read_json(text)


def test_read_json_accepts_the_limits():
    assert envelope.read_json(b"[" * 32 + b"]" * 32) is not None
    assert envelope.read_json(b'[' + b'9' * 400 + b']') == [int("9" * 400)]
    # Brackets inside strings are not nesting.
    assert envelope.read_json(json.dumps(["[" * 100]).encode()) == ["[" * 100]
    with pytest.raises(FormatError, match="larger than 10 bytes"):
        envelope.read_json(b"[1, 2, 3, 4, 5]", limit=10)


def _key():
    return Ed25519PrivateKey.from_private_bytes(bytes(range(32)))


def _envelope(body, key, keyid="whatever", extra=()):
    sig = key.sign(envelope.pae(envelope.PAYLOAD_TYPE, body))
    sigs = [{"keyid": keyid, "sig": base64.b64encode(s).decode()} for s in (*extra, sig)]
    return json.dumps({"payloadType": envelope.PAYLOAD_TYPE,
                       "payload": base64.b64encode(body).decode(), "signatures": sigs}).encode()


def test_verify_ignores_the_keyid_and_tries_every_signature():
    key = _key()
    env = envelope.read_envelope(_envelope(b"{}", key, keyid="not the key", extra=[b"\0" * 64]))
    assert env.payload == b"{}"
    assert envelope.verify(key.public_key(), env)
    other = Ed25519PrivateKey.from_private_bytes(bytes(32))
    assert not envelope.verify(other.public_key(), env)


def test_keyid_is_sha256_of_the_raw_key():
    pub = _key().public_key()
    raw = pub.public_bytes(Encoding.Raw, PublicFormat.Raw)
    assert signing.keyid(pub) == envelope.sha256_hex(raw)


_ENV = b'{"payloadType": "application/vnd.certify.certificate+json", "payload": '


@pytest.mark.parametrize("data,key,value", [
    (b'[]', None, "list"),
    (_ENV + b'"e30=", "signatures": [], "x": 1}', None, ["payload", "payloadType", "signatures",
                                                        "x"]),
    (b'{"payloadType": "text/plain", "payload": "e30=", "signatures": []}', "payloadType",
     "text/plain"),
    (_ENV + b'"e30=", "signatures": []}', "signatures", None),
    (_ENV + b'"%%%", "signatures": [{"sig": "AA=="}]}', "payload", "%%%"),
    (_ENV + b'"e30=", "signatures": [{"sig": "AA==", "cert": 1}]}', "signatures[0]", None),
])
def test_read_envelope_refuses(data, key, value):
    with pytest.raises(FormatError) as info:
        envelope.read_envelope(data)
    assert (info.value.key, info.value.value, info.value.file) == (key, value, None)


def test_load_public_key_refuses_garbage():
    with pytest.raises(FormatError, match="not an Ed25519 PEM public key"):
        envelope.load_public_key(b"-----BEGIN PUBLIC KEY-----\nxx\n-----END PUBLIC KEY-----\n")


# Float-free, ASCII-keyed JSON values: canonical_json must equal RFC 8785.
_scalars = st.one_of(st.none(), st.booleans(), st.integers(1 - 2 ** 53, 2 ** 53 - 1),
                     st.text(st.characters(exclude_categories=["Cs"]), max_size=12))
_values = st.recursive(_scalars, lambda c: st.one_of(
    st.lists(c, max_size=4),
    st.dictionaries(st.text(st.characters(max_codepoint=127), max_size=6), c, max_size=4)),
    max_leaves=12)


@given(_values)
@example({"b": "\x7f\x00\u2028é", "a": [1, -0, True, None], "\x1f": "\ud7ff\U0001F600"})
def test_canonical_json_equals_rfc8785(value):
    assert envelope.canonical_json(value) == rfc8785.dumps(value)


@pytest.mark.parametrize("value,says", [({"a": 0.5}, "no exact JSON form"),
                                        ({"a": 2 ** 53}, "beyond 2\\*\\*53 - 1"),
                                        ({"é": 1}, "non-ASCII key"), (["\ud800"], "lone surrogate")])
def test_canonical_json_refuses_outside_its_domain(value, says):
    with pytest.raises(FormatError, match=says):
        envelope.canonical_json(value)


def test_load_public_key_reads_what_cryptography_writes_and_only_ed25519():
    from cryptography.hazmat.primitives.asymmetric.ec import SECP256R1, generate_private_key
    pem = _key().public_key().public_bytes(Encoding.PEM, PublicFormat.SubjectPublicKeyInfo)
    assert envelope.load_public_key(pem).public_bytes_raw() == _key().public_key().public_bytes_raw()
    ec = generate_private_key(SECP256R1()).public_key().public_bytes(
        Encoding.PEM, PublicFormat.SubjectPublicKeyInfo)
    with pytest.raises(FormatError, match="not an Ed25519 PEM public key"):
        envelope.load_public_key(ec)


def test_an_unterminated_string_is_named_without_a_doubled_at():
    with pytest.raises(FormatError) as info:
        envelope.read_json(b'{"a": "xyz')
    assert info.value.message == ("certificate is not JSON: Unterminated string starting "
                                  "at line 1 column 7")


# --- read_json and read_envelope (from the former test_envelope_input.py) ---


def test_duplicate_key_error_fields():
    err = _refusal(b'{"k": 1, "k": 2}')
    assert err.message == "certificate: duplicate key in JSON object"
    assert err.value == "k" and err.fix == "write each key once"
    assert _refusal(b'{"' + b"d" * 50 + b'": 1, "' + b"d" * 50 + b'": 2}').value == "d" * 40


def test_float_error_fields():
    err = _refusal(b"[0.125]", what="payload")
    assert err.message == "payload: JSON floats are refused"
    assert err.value == "0.125" and err.fix == 'write exact numbers as "p/q" strings'
    assert _refusal(b"[0." + b"1" * 60 + b"]").value == "0." + "1" * 38


def test_constant_and_integer_error_fields():
    err = _refusal(b"[NaN]")
    assert err.message == "certificate: NaN or Infinity is refused" and err.value == "NaN"
    err = _refusal(b"[" + b"7" * 401 + b"]")
    assert err.value == "7" * 24 + "..."


def test_not_an_envelope_lists_its_keys_and_the_fix():
    with pytest.raises(FormatError) as info:
        envelope.read_envelope(b'{"payload": "", "b": 1}')
    assert info.value.value == ["b", "payload"]
    assert info.value.fix == "a certificate has exactly payloadType, payload and signatures"


# --- envelope.load_public_key, _b64 and verify._shape --------------------


def _pem_lines():
    return SIGNER_PUB.decode().strip().splitlines()


@pytest.mark.parametrize("pem", [
    b"\xff\xfe not ascii",
    "\n".join(["-----BEGIN PRIVATE KEY-----", *_pem_lines()[1:]]).encode(),
    "\n".join([_pem_lines()[0], _pem_lines()[1][:-4] + "!!!!", _pem_lines()[-1]]).encode(),
    "\n".join([_pem_lines()[0], _pem_lines()[1][:8] + "!" + _pem_lines()[1][8:],
               _pem_lines()[-1]]).encode(),   # a lax decoder would skip the "!"
    "\n".join([_pem_lines()[0], "MCowBQYDK2VxAyEA"
               + _pem_lines()[1][16:], _pem_lines()[-1]]).encode(),
])
def test_load_public_key_refuses_near_misses(pem):
    with pytest.raises(FormatError) as info:
        envelope.load_public_key(pem)
    assert info.value.fix == "pass the certify.pub that certify keygen wrote"


def test_url_safe_base64_is_accepted():
    body = b'{"format": "certify/1"}' + b"\xfb\xff"   # bytes whose base64 has + and /
    cert = envelope.read_json(build.sign_bytes(body, "signer"))
    cert["payload"] = cert["payload"].replace("+", "-").replace("/", "_")
    for s in cert["signatures"]:
        s["sig"] = s["sig"].replace("+", "-").replace("/", "_")
    assert "-" in cert["payload"] or "_" in cert["payload"]
    env = envelope.read_envelope(json.dumps(cert).encode())
    assert env.payload == body


def test_a_signature_that_is_not_a_string_is_refused():
    cert = envelope.read_json(build.sign_bytes(b"{}", "signer"))
    cert["signatures"][0]["sig"] = 5
    with pytest.raises(FormatError) as info:
        envelope.read_envelope(json.dumps(cert).encode())
    assert info.value.key == "signatures[0].sig" and info.value.message == "expected a base64 string"


# --- a sampled mutmut run (issue 5): envelope, gains, obligations, verify ---


def test_a_lone_surrogate_has_no_canonical_form():
    with pytest.raises(FormatError) as info:
        envelope.canonical_json({"a": "\ud800"})
    assert info.value.message == "string with a lone surrogate has no UTF-8 form"


def _envelope_error(env):
    with pytest.raises(FormatError) as info:
        envelope.read_envelope(json.dumps(env).encode())
    return info.value


_GOOD_ENV = {"payloadType": envelope.PAYLOAD_TYPE, "payload": "e30=",
             "signatures": [{"keyid": "k", "sig": "AAAA"}]}


@pytest.mark.parametrize("edit,message,key", [
    ({"payload": "not base64!"}, "not valid base64", "payload"),
    ({"payloadType": "text/plain"}, "not a certify certificate", "payloadType"),
    ({"signatures": [{"sig": "AAAA", "other": 1}]}, "a signature is {keyid, sig}",
     "signatures[0]"),
    ({"signatures": [{"keyid": 7, "sig": "AAAA"}]}, "keyid must be a string",
     "signatures[0].keyid"),
])
def test_envelope_errors_name_their_key(edit, message, key):
    err = _envelope_error({**_GOOD_ENV, **edit})
    assert (err.message, err.key) == (message, key)


def test_the_depth_count_goes_down_by_one_per_closing_bracket():
    # Five closed pairs, then 32 open levels inside the outer list: 33 deep.
    deep = "[" + "[]," * 5 + "[" * envelope.MAX_DEPTH + "]" * (envelope.MAX_DEPTH + 1)
    err = _refusal(deep.encode())
    assert err.message == f"certificate nests deeper than {envelope.MAX_DEPTH} levels"
    ok = "[" + "[]," * 5 + "[" * (envelope.MAX_DEPTH - 1) + "]" * envelope.MAX_DEPTH
    assert envelope.read_json(ok.encode())[:5] == [[]] * 5


def test_an_unterminated_string_of_escaped_quotes_is_refused_at_once(tmp_path):
    """Before: minutes in check, show and check-controller (a regex rescanned per quote)."""
    path = tmp_path / "hostile.cert"
    path.write_bytes(HOSTILE)
    assert len(HOSTILE) > 200_000
    with no_hang(10):
        refusal = refused(envelope.read_envelope, HOSTILE, error=FormatError)
        assert (refusal.key, refusal.value) == (None, None)
        for argv in (("check", path, "--pub", PUB), ("show", path),
                     ("check-controller", path, SCOTS, "--cell", "G1:3", "--pub", PUB)):
            code, _, err, error = run_error(*argv)
            assert code == 2 and fields(error, "file", "key", "message") == {
                "kind": "FormatError", "file": str(path), "key": None,
                "message": refusal.message}, argv
            assert err.endswith(f": {error}\n")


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


@pytest.mark.parametrize("sigs", [[], {}, "sig", [{"keyid": "", "sig": ""}] * 17])
def test_a_signature_list_of_the_wrong_size_is_blamed_on_signatures(sigs):
    env = {"payloadType": envelope.PAYLOAD_TYPE, "payload": "e30=", "signatures": sigs}
    with pytest.raises(FormatError) as info:
        envelope.read_envelope(json.dumps(env).encode())
    assert info.value.key == "signatures"
    assert info.value.message == (f"signatures must be a list of 1 to {envelope.MAX_SIGNATURES} "
                                  "entries")


def test_canonical_json_nests_to_its_depth_bound_and_no_further():
    value = 0
    for _ in range(envelope.MAX_DEPTH):
        value = [value]
    assert envelope.canonical_json(value) == b"[" * 32 + b"0" + b"]" * 32
    with pytest.raises(FormatError) as info:
        envelope.canonical_json([value])
    assert (info.value.key, info.value.value) == (None, None)


def test_exactly_max_signatures_are_read_and_the_last_one_verifies():
    """The bound is inclusive: MAX_SIGNATURES entries are read (mutation survivor
    read_envelope 61 made it exclusive); one more is refused above."""
    key = _key()
    extra = [b"\0" * 64] * (envelope.MAX_SIGNATURES - 1)
    env = envelope.read_envelope(_envelope(b"{}", key, extra=extra))
    assert len(env.signatures) == envelope.MAX_SIGNATURES
    assert envelope.verify(key.public_key(), env)

"""Bounded JSON, DSSE PAE, Ed25519 and canonical JSON."""

import base64
import json

import pytest
import rfc8785
from cryptography.hazmat.primitives.asymmetric.ed25519 import Ed25519PrivateKey
from cryptography.hazmat.primitives.serialization import Encoding, PublicFormat
from hypothesis import example, given, strategies as st

from certify.check import envelope
from certify.check.errors import FormatError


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
    assert envelope.keyid(pub) == envelope.sha256_hex(raw)


@pytest.mark.parametrize("data,says", [
    (b'[]', "not a DSSE envelope"),
    (b'{"payloadType": "application/vnd.certify.certificate+json", "payload": "e30=", '
     b'"signatures": [], "x": 1}', "not a DSSE envelope"),
    (b'{"payloadType": "text/plain", "payload": "e30=", "signatures": []}', "not a certify"),
    (b'{"payloadType": "application/vnd.certify.certificate+json", "payload": "e30=", '
     b'"signatures": []}', "1 to 16"),
    (b'{"payloadType": "application/vnd.certify.certificate+json", "payload": "%%%", '
     b'"signatures": [{"sig": "AA=="}]}', "not valid base64"),
    (b'{"payloadType": "application/vnd.certify.certificate+json", "payload": "e30=", '
     b'"signatures": [{"sig": "AA==", "cert": 1}]}', "a signature is"),
])
def test_read_envelope_refuses(data, says):
    with pytest.raises(FormatError, match=says):
        envelope.read_envelope(data)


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

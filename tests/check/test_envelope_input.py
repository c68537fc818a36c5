"""The envelope reader's refusals: bounded JSON, keys, base64 and PEM.

These are to join tests/check/test_envelope.py once that file has
moved there (another helper owns it this stop).
"""

import json

import pytest
from hypothesis import example, given, strategies as st

from certify.check.errors import FormatError
from certify.check import envelope
from tests.helpers import HOSTILE, SCOTS, SIGNER_PUB, build, refusal as _refusal, run
from tests.test_fuzz_check import PUB
from tests.test_fuzz_spec import no_hang


# --- envelope.read_json and read_envelope ----------------------------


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


@pytest.mark.parametrize("sigs", [[], {}, "sig", [{"keyid": "", "sig": ""}] * 17])
def test_a_signature_list_of_the_wrong_size_is_blamed_on_signatures(sigs):
    env = {"payloadType": envelope.PAYLOAD_TYPE, "payload": "e30=", "signatures": sigs}
    with pytest.raises(FormatError) as info:
        envelope.read_envelope(json.dumps(env).encode())
    assert info.value.key == "signatures"
    assert info.value.message == (f"signatures must be a list of 1 to {envelope.MAX_SIGNATURES} "
                                  "entries")

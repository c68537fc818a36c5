"""The signed envelope: bounded JSON, DSSE and Ed25519.

A certificate is a DSSE envelope (``docs/certificate.md``). Everything
in it comes from a stranger, so `read_json` bounds the byte size, the
nesting depth and the digits of every integer, and refuses JSON floats,
``NaN``/``Infinity`` and duplicate keys before anything else looks at it.

Canonical JSON. The signer writes the payload with RFC 8785 (the
``rfc8785`` package); the checker recomputes the network hash with
`canonical_json`, ``json.dumps(sort_keys=True, separators=(",", ":"),
ensure_ascii=False)`` encoded as UTF-8. The two agree on every value
`canonical_json` accepts, which is why it refuses the rest:

- no floats: RFC 8785 prints numbers as ECMAScript does; for integers of
  magnitude below 2**53 that is the plain decimal digits Python prints,
  so larger integers are refused;
- keys are ASCII: RFC 8785 sorts keys by UTF-16 code units, Python by
  code points; the orders differ only beyond the BMP, never for ASCII;
- strings: both emit ``\\"`` and ``\\\\``, the short escapes ``\\b \\f \\n \\r
  \\t``, ``\\u00xx`` (lowercase hex) for the other controls below 0x20,
  and every other character as itself in UTF-8; a lone surrogate cannot
  be encoded and is refused;
- ``true``, ``false``, ``null`` and the separators without whitespace are
  the same in both.
"""

from __future__ import annotations

import base64
import hashlib
import json
import re
from contextlib import suppress
from dataclasses import dataclass
from itertools import accumulate, repeat
from operator import sub

from .errors import FormatError
from .rational import MAX_DIGITS

__all__ = ["PAYLOAD_TYPE", "MAX_ENVELOPE_BYTES", "MAX_DEPTH", "MAX_SIGNATURES",
           "Envelope", "read_json", "pae", "read_envelope", "load_public_key",
           "verify", "canonical_json", "sha256_hex"]

PAYLOAD_TYPE = "application/vnd.certify.certificate+json"
MAX_ENVELOPE_BYTES = 4 << 20
MAX_DEPTH = 32
MAX_SIGNATURES = 16
_STEP = bytes.maketrans(b"[{]}", b"\2\2\0\0")          # opening +1, closing -1 (after - 1)
_NOT_BRACKET = bytes(sorted(set(range(256)) - set(b"[]{}")))
_LONG_INT = re.compile(rb"[0-9]{%d}" % (MAX_DIGITS + 1))
_SPKI_ED25519 = bytes.fromhex("302a300506032b6570032100")   # RFC 8410 prefix
_SAFE_INT = (1 << 53) - 1   # the safe integers of IEEE doubles


@dataclass(frozen=True)
class Envelope:
    """A parsed DSSE envelope of type `PAYLOAD_TYPE`, not yet verified."""

    payload: bytes
    signatures: tuple      # (keyid or None, signature bytes)


def _pairs(pairs):
    out = {}
    for k, v in pairs:
        if k in out:
            raise FormatError("duplicate key in JSON object", value=k[:40],
                              fix="write each key once")
        out[k] = v
    return out


def _refused(text):
    """Refuse a JSON float, or (json's parse_constant) NaN, Infinity or -Infinity."""
    what = "NaN or Infinity is" if text in ("NaN", "Infinity", "-Infinity") else "JSON floats are"
    raise FormatError(f"{what} refused", value=text[:40],
                      fix='write exact numbers as "p/q" strings')


def read_json(data, what="certificate", limit=MAX_ENVELOPE_BYTES):
    """Parse untrusted JSON bytes with bounded size, depth and numbers.

    Parameters
    ----------
    data : bytes
        The JSON text, UTF-8.
    what : str
        What it is, for error messages.
    limit : int
        The largest size accepted, in bytes.

    Returns
    -------
    object

    Raises
    ------
    FormatError
        Saying what was refused.
    """
    if len(data) > limit:
        raise FormatError(f"{what} larger than {limit} bytes", value=len(data))
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as err:
        raise FormatError(f"{what} is not UTF-8 text (byte {err.start})") from None
    # Nesting outside strings, in a few linear passes (no regex: one that
    # skipped strings rescanned an unterminated one per quote). Dropping the
    # escapes \\ then \" left to right leaves one quote per string boundary.
    outside = b"".join(data.replace(b"\\\\", b"").replace(b'\\"', b"").split(b'"')[::2])
    steps = outside.translate(_STEP, _NOT_BRACKET)
    if max(accumulate(map(sub, steps, repeat(1))), default=0) > MAX_DEPTH:
        raise FormatError(f"{what} nests deeper than {MAX_DEPTH} levels")
    if digits := _LONG_INT.search(outside):   # found here, json's own int() is then cheap
        raise FormatError(f"{what}: integer with more than {MAX_DIGITS} digits",
                          value=digits.group()[:24].decode() + "...")
    try:
        return json.loads(text, object_pairs_hook=_pairs, parse_float=_refused,
                          parse_constant=_refused)
    except json.JSONDecodeError as err:
        msg = err.msg.removesuffix(" at")   # "Unterminated string starting at"
        raise FormatError(f"{what} is not JSON: {msg} at line {err.lineno} "
                          f"column {err.colno}") from None
    except FormatError as err:
        raise FormatError(f"{what}: {err.message}", value=err.value, fix=err.fix) from None


def pae(payload_type, body):
    """Return DSSE's pre-authentication encoding of a payload.

    ``"DSSEv1" SP LEN(type) SP type SP LEN(body) SP body``, LEN the
    decimal byte length.
    """
    kind = payload_type.encode("utf-8")
    return b"DSSEv1 %d %s %d %s" % (len(kind), kind, len(body), body)


def _b64(text, key):
    if not isinstance(text, str) or not text.isascii():
        raise FormatError("expected a base64 string", key=key)
    try:
        # DSSE allows the URL-safe alphabet too; map it, then decode strictly.
        return base64.b64decode(text.replace("-", "+").replace("_", "/"), validate=True)
    except ValueError:   # binascii.Error is one
        raise FormatError("not valid base64", key=key, value=text[:24]) from None


def read_envelope(data):
    """Parse the bytes of a certificate into an `Envelope`.

    Raises
    ------
    FormatError
        If it is not JSON, not a DSSE envelope, or not of certify's type.
    """
    env = read_json(data)
    if not isinstance(env, dict) or set(env) != {"payloadType", "payload", "signatures"}:
        raise FormatError("not a DSSE envelope", value=sorted(env)[:5] if isinstance(env, dict)
                          else type(env).__name__,
                          fix="a certificate has exactly payloadType, payload and signatures")
    if env["payloadType"] != PAYLOAD_TYPE:
        raise FormatError("not a certify certificate", key="payloadType",
                          value=str(env["payloadType"])[:60], fix=f"expected {PAYLOAD_TYPE}")
    sigs = env["signatures"]
    if not isinstance(sigs, list) or not 1 <= len(sigs) <= MAX_SIGNATURES:
        raise FormatError(f"signatures must be a list of 1 to {MAX_SIGNATURES} entries",
                          key="signatures")
    out = []
    for k, s in enumerate(sigs):
        key = f"signatures[{k}]"
        if not isinstance(s, dict) or "sig" not in s or not set(s) <= {"keyid", "sig"}:
            raise FormatError("a signature is {keyid, sig}", key=key)
        if (kid := s.get("keyid")) is not None and not isinstance(kid, str):
            raise FormatError("keyid must be a string", key=f"{key}.keyid")
        out.append((kid, _b64(s["sig"], f"{key}.sig")))
    return Envelope(_b64(env["payload"], "payload"), tuple(out))


def load_public_key(pem):
    """Load an Ed25519 public key from SubjectPublicKeyInfo PEM bytes.

    The DER of an Ed25519 SubjectPublicKeyInfo is a fixed 12-byte prefix
    and the 32-byte key (RFC 8410), so it is read here directly: stricter
    than a general parser, and it spares importing one.
    """
    from cryptography.hazmat.primitives.asymmetric.ed25519 import Ed25519PublicKey
    lines, body = [x.strip() for x in pem.decode("ascii", "replace").strip().splitlines()], b""
    if lines[:1] + lines[-1:] == ["-----BEGIN PUBLIC KEY-----", "-----END PUBLIC KEY-----"]:
        with suppress(ValueError):   # binascii.Error is one; an empty body is refused below
            body = base64.b64decode("".join(lines[1:-1]), validate=True)
    if len(body) != len(_SPKI_ED25519) + 32 or not body.startswith(_SPKI_ED25519):
        raise FormatError("not an Ed25519 PEM public key", fix="pass the certify.pub that "
                          "certify keygen wrote")
    return Ed25519PublicKey.from_public_bytes(body[len(_SPKI_ED25519):])


def verify(public_key, envelope):
    """Return whether any signature verifies; the keyid decides nothing."""
    from cryptography.exceptions import InvalidSignature
    message = pae(PAYLOAD_TYPE, envelope.payload)
    for _, sig in envelope.signatures:
        with suppress(InvalidSignature):
            public_key.verify(sig, message)
            return True
    return False


def _canonical_ok(value, depth=0):
    if depth > MAX_DEPTH:
        raise FormatError("value nests too deep for canonical JSON")
    if isinstance(value, int) and not isinstance(value, bool) and abs(value) > _SAFE_INT:
        raise FormatError("integer beyond 2**53 - 1 has no exact RFC 8785 form",
                          value=str(value)[:24], fix='write it as a "p/q" string')
    if not isinstance(value, (bool, int, str, list, dict)) and value is not None:
        raise FormatError("value with no exact JSON form", value=type(value).__name__)
    bad = [k for k in value if not isinstance(k, str) or not k.isascii()] \
        if isinstance(value, dict) else []
    if bad:
        raise FormatError("non-ASCII key has no canonical form here", value=repr(bad[0])[:40])
    for v in value.values() if isinstance(value, dict) else value if isinstance(value, list) else ():
        _canonical_ok(v, depth + 1)


def canonical_json(value):
    """Return the RFC 8785 bytes of a float-free, ASCII-keyed value.

    Raises
    ------
    FormatError
        For a value outside that domain (see the module docstring).
    """
    _canonical_ok(value)
    try:
        return json.dumps(value, sort_keys=True, separators=(",", ":"),
                          ensure_ascii=False).encode("utf-8")
    except UnicodeEncodeError:
        raise FormatError("string with a lone surrogate has no UTF-8 form") from None


def sha256_hex(data):
    """Return the sha256 hex digest of bytes."""
    return hashlib.sha256(data).hexdigest()

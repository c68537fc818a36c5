"""Keys and signatures on the search side: keygen and sign_payload.

The private key never leaves this module's callers; the checker needs
only the public key. Payloads are serialized with RFC 8785 (the
``rfc8785`` package) so the same payload always gives the same bytes,
and wrapped in a DSSE envelope (``docs/certificate.md``).
"""

from __future__ import annotations

import base64
import json
import os
import sys
from pathlib import Path

from .check.envelope import PAYLOAD_TYPE, pae, sha256_hex
from .check.errors import CertifyError
from .errors import DesignError

__all__ = ["keygen", "keyid", "sign_payload", "sign_with", "load_private_key", "KEY_NAME",
           "PUB_NAME"]

KEY_NAME, PUB_NAME = "certify.key", "certify.pub"
_MAX_KEY_BYTES = 16 << 10


def keyid(public_key):
    """Return a key's DSSE keyid: the sha256 hex of its raw 32 bytes.

    A hint for humans and key stores; the checker decides nothing by it.
    """
    return sha256_hex(public_key.public_bytes_raw())


def _write_new(path, data, mode):
    # O_EXCL: never overwrite, and the mode applies from the first byte.
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, mode)
    with os.fdopen(fd, "wb") as fh:
        fh.write(data)


def keygen(directory):
    """Write a new Ed25519 key pair into a directory.

    Parameters
    ----------
    directory : str or Path
        Created if missing. Gets ``certify.key`` (PEM PKCS8, mode 0600)
        and ``certify.pub`` (PEM SubjectPublicKeyInfo).

    Returns
    -------
    (Path, Path)
        The private and public key paths.

    Raises
    ------
    CertifyError
        If either file exists already (it is never overwritten).
    """
    from cryptography.hazmat.primitives import serialization
    from cryptography.hazmat.primitives.asymmetric.ed25519 import Ed25519PrivateKey

    directory = Path(directory)
    key_path, pub_path = directory / KEY_NAME, directory / PUB_NAME
    if directory.exists() and not directory.is_dir():
        raise CertifyError("not a directory: keygen writes certify.key and certify.pub "
                           "into a directory", file=str(directory),
                           fix="give a new or existing directory, e.g. keys/")
    for path in (key_path, pub_path):
        if path.exists():
            raise CertifyError("refusing to overwrite an existing key", file=str(path),
                               fix="choose another directory or remove the old key yourself")
    try:
        directory.mkdir(parents=True, exist_ok=True)
        key = Ed25519PrivateKey.generate()
        private = key.private_bytes(serialization.Encoding.PEM,
                                    serialization.PrivateFormat.PKCS8,
                                    serialization.NoEncryption())
        public = key.public_key().public_bytes(serialization.Encoding.PEM,
                                               serialization.PublicFormat.SubjectPublicKeyInfo)
        _write_new(key_path, private, 0o600)
        _write_new(pub_path, public, 0o644)
    except FileExistsError as err:
        raise CertifyError("refusing to overwrite an existing key", file=err.filename) from None
    except OSError as err:
        raise CertifyError(f"cannot write the key: {err.strerror}", file=str(err.filename)) from None
    return key_path, pub_path


def load_private_key(path):
    """Load an Ed25519 private key from a PEM PKCS8 file."""
    from .check.verify import open_input

    with open_input(path, CertifyError) as fh:
        mode = os.fstat(fh.fileno()).st_mode
        data = fh.read(_MAX_KEY_BYTES + 1)
    if mode & 0o077:     # as ssh does: a private key must be private
        print(f"warning: the private key {path} is readable or writable by group or others "
              f"(mode {mode & 0o777:o}); run chmod 600 {path}", file=sys.stderr)
    return _from_pem(data, file=str(path))


def _from_pem(data, file=None, key=None):
    """Return the Ed25519 private key in PEM PKCS8 bytes."""
    from cryptography.hazmat.primitives.asymmetric.ed25519 import Ed25519PrivateKey
    from cryptography.hazmat.primitives.serialization import load_pem_private_key
    try:
        loaded = load_pem_private_key(data, password=None)
    except (ValueError, TypeError):
        raise CertifyError("not an unencrypted PEM private key", file=file, key=key,
                           fix="pass the certify.key that certify keygen wrote") from None
    if not isinstance(loaded, Ed25519PrivateKey):
        raise CertifyError("the key is not Ed25519", file=file, key=key)
    return loaded


def _no_floats(value, key="payload"):
    if isinstance(value, float):
        raise DesignError("a payload holds a float", key=key, value=repr(value),
                          fix='write exact numbers as "p/q" strings')
    if isinstance(value, dict):
        for k, v in value.items():
            _no_floats(v, f"{key}.{k}")
    elif isinstance(value, (list, tuple)):
        for k, v in enumerate(value):
            _no_floats(v, f"{key}[{k}]")


def _private_key(key):
    """Return an Ed25519 private key from an object, PEM bytes or a path."""
    from cryptography.hazmat.primitives.asymmetric.ed25519 import Ed25519PrivateKey
    if isinstance(key, Ed25519PrivateKey):
        return key
    if isinstance(key, (bytes, bytearray)):
        return _from_pem(bytes(key), key="private_key")
    return load_private_key(key)


def sign_with(payload, key):
    """Sign a payload with a key object, PEM bytes or a key file.

    Parameters
    ----------
    payload : dict
        A payload (no floats).
    key : Ed25519PrivateKey, bytes, str or Path

    Returns
    -------
    bytes
        The DSSE envelope (see `sign_payload`).
    """
    import rfc8785

    _no_floats(payload)
    key = _private_key(key)
    body = rfc8785.dumps(payload)
    sig = key.sign(pae(PAYLOAD_TYPE, body))
    envelope = {"payloadType": PAYLOAD_TYPE,
                "payload": base64.b64encode(body).decode("ascii"),
                "signatures": [{"keyid": keyid(key.public_key()),
                                "sig": base64.b64encode(sig).decode("ascii")}]}
    return (json.dumps(envelope) + "\n").encode("ascii")


def sign_payload(payload, key_path):
    """Sign a payload and return the DSSE envelope bytes.

    Parameters
    ----------
    payload : dict
        A ``certify/2`` payload (no floats).
    key_path : str or Path
        An Ed25519 private key written by `keygen`.

    Returns
    -------
    bytes
        The envelope, JSON, one line plus a newline. Ed25519 is
        deterministic, so the same payload and key give the same bytes.
    """
    return sign_with(payload, load_private_key(key_path))

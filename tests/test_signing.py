"""Key generation and signing on the search side."""

import base64
import io
import json
import stat
from contextlib import redirect_stderr

import pytest
import rfc8785
from cryptography.hazmat.primitives.asymmetric.ed25519 import Ed25519PrivateKey, Ed25519PublicKey
from cryptography.hazmat.primitives.serialization import load_pem_private_key, load_pem_public_key

from certify.check.errors import CertifyError
from certify.errors import DesignError
from certify.check import envelope
from certify import signing
from certify.signing import keygen, sign_payload

PAYLOAD = {"format": "certify/2", "precision": "4/5", "parameters": {"G1.odd": {"eta_x": "1/10"}},
           "note": "ϖ"}


def test_keygen_writes_a_private_0600_and_a_public_key(tmp_path):
    key, pub = keygen(tmp_path / "k")
    assert stat.S_IMODE(key.stat().st_mode) == 0o600
    private = load_pem_private_key(key.read_bytes(), password=None)
    public = load_pem_public_key(pub.read_bytes())
    assert isinstance(private, Ed25519PrivateKey) and isinstance(public, Ed25519PublicKey)
    assert b"BEGIN PRIVATE KEY" in key.read_bytes() and b"BEGIN PUBLIC KEY" in pub.read_bytes()
    assert private.public_key().public_bytes_raw() == public.public_bytes_raw()


@pytest.mark.parametrize("existing", ["certify.key", "certify.pub"])
def test_keygen_never_overwrites(tmp_path, existing):
    (tmp_path / existing).write_bytes(b"old")
    with pytest.raises(CertifyError) as err:
        keygen(tmp_path)
    assert err.value.file == str(tmp_path / existing)
    assert (tmp_path / existing).read_bytes() == b"old"
    assert len(list(tmp_path.iterdir())) == 1


def test_sign_payload_is_canonical_deterministic_and_verifies(tmp_path):
    key, pub = keygen(tmp_path)
    cert = sign_payload(PAYLOAD, key)
    assert sign_payload(dict(reversed(list(PAYLOAD.items()))), key) == cert
    env = json.loads(cert)
    assert env["payloadType"] == "application/vnd.certify.certificate+json"
    assert base64.b64decode(env["payload"]) == rfc8785.dumps(PAYLOAD)
    parsed = envelope.read_envelope(cert)
    public = envelope.load_public_key(pub.read_bytes())
    assert envelope.verify(public, parsed)
    assert env["signatures"][0]["keyid"] == signing.keyid(public)
    tampered = envelope.Envelope(parsed.payload.replace(b"1/10", b"1/5 "), parsed.signatures)
    assert not envelope.verify(public, tampered)


def test_sign_payload_refuses_floats_and_bad_keys(tmp_path):
    key, _ = keygen(tmp_path)
    with pytest.raises(DesignError) as err:
        sign_payload({"parameters": {"G1.odd": {"eta_x": 0.1}}}, key)
    assert (err.value.key, err.value.value) == ("payload.parameters.G1.odd.eta_x", "0.1")
    with pytest.raises(CertifyError) as err:
        sign_payload(PAYLOAD, tmp_path / "missing.key")
    assert (err.value.file, err.value.fix) == (str(tmp_path / "missing.key"), None)
    (tmp_path / "bad.key").write_bytes(b"not a key")
    with pytest.raises(CertifyError) as err:
        sign_payload(PAYLOAD, tmp_path / "bad.key")
    assert err.value.file == str(tmp_path / "bad.key") and "certify keygen" in err.value.fix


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

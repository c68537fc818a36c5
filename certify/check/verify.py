"""Check a signed certificate: the signature, then every obligation.

`check_certificate` is the one entry point. It verifies the Ed25519
signature over the DSSE encoding first (against the key it is given;
the keyid decides nothing), then reads the payload with bounded sizes,
rebuilds the network and its quotient from the payload alone, and
discharges every obligation of ``docs/certificate.md`` in exact
rationals. A verdict or derived number in the certificate is never read.
"""

from __future__ import annotations

import gc
import os
import stat
from dataclasses import dataclass

from . import envelope, obligations, optimality, tables
from .errors import CertifyError, FormatError
from .network import load_network
from .reading import exact_keys

__all__ = ["Verdict", "check_certificate", "check_payload", "check_files", "open_input",
           "read_file", "FORMAT", "PAYLOAD_KEYS", "MAX_KEY_BYTES"]

FORMAT = "certify/2"
PAYLOAD_KEYS = {"format", "network", "network_sha256", "precision", "epsilon",
                "parameters", "small_gain", "obligations", "design"}
OPTIONAL_KEYS = {"optimality", "parameters_table"}
MAX_KEY_BYTES = 16 << 10   # a PEM public key


@dataclass(frozen=True)
class Verdict:
    """The outcome of checking one certificate.

    Attributes
    ----------
    valid : bool
        The signature verifies, `problems` is empty and every obligation
        holds: one that fails or is unverified makes it False.
    obligations : tuple of Obligation
        The obligations discharged, in a stable order: all of them, or
        above `obligations.LIST_ALL` quotient nodes those that fail or
        are unverified and the tightest of each kind (`counts` says how
        many of each kind were checked).
    payload : dict or None
        The payload, once the signature verified.
    payload_sha256 : str
        sha256 hex of the signed payload bytes.
    unverified : tuple of str
        Ids of obligations certify cannot verify (``holds is None``).
    problems : tuple of str
        Failures that are not obligations: a bad signature, a wrong
        ``network_sha256``, an optimality claim this checker cannot read.
    network : Network or None
        The embedded network, parsed, once the signature verified.
    quotient : Quotient or None
        Its quotient, as the obligations were discharged on it.
    parameters : Parameters or None
        The certificate's parameters, read exactly.
    """

    valid: bool
    obligations: tuple
    payload: dict | None
    payload_sha256: str
    unverified: tuple
    problems: tuple = ()
    network: object = None
    quotient: object = None
    parameters: object = None

    @property
    def counts(self):
        """Return kind -> how many obligations were checked (listed or not)."""
        return getattr(self.obligations, "counts", {})

    @property
    def failed(self):
        """Return the obligations that fail."""
        return tuple(o for o in self.obligations if o.holds is False)


def open_input(path, error=FormatError):
    """Open a regular file to read; refuse a FIFO, device or directory.

    The stat before opening keeps a device from ever being opened; the
    non-blocking open and the fstat after it catch a file swapped between
    the two, so a FIFO can never block the reader.
    """
    try:
        fh = stat.S_ISREG(os.stat(path).st_mode) and open(
            os.open(path, os.O_RDONLY | os.O_NONBLOCK), "rb")
        if fh and not stat.S_ISREG(os.fstat(fh.fileno()).st_mode):
            fh = fh.close()
    except OSError as err:
        raise error(f"cannot read: {err.strerror}", file=str(path)) from None
    if not fh:
        raise error("not a regular file (a FIFO, device or directory); refused",
                    file=str(path), fix="give the path of a file")
    return fh


def read_file(path, limit, error=FormatError):
    """Read at most `limit` bytes of a regular file, or raise `error`."""
    with open_input(path, error) as fh:
        data = fh.read(limit + 1)
    if len(data) > limit:
        raise error(f"file larger than {limit} bytes; refused", file=str(path))
    return data


def check_files(cert, pub, data=None, offer=None):
    """Check a certificate file against a public-key file.

    A network's CSV tables are read from `data`, by default the
    certificate's directory; its parameters table from beside it.

    Returns
    -------
    Verdict

    Raises
    ------
    FormatError
        Naming the file that cannot be read: the key or the certificate.
    """
    pem, reading = read_file(pub, MAX_KEY_BYTES), pub
    try:
        envelope.load_public_key(pem)   # a bad key is the key file's error
        beside, reading = os.path.dirname(os.path.abspath(cert)), cert
        return check_certificate(read_file(cert, envelope.MAX_ENVELOPE_BYTES), pem,
                                 data or beside, beside, offer)
    except CertifyError as err:
        raise err.in_file(reading) from None


def _shape(payload):
    if not isinstance(payload, dict):
        raise FormatError("the payload is not a JSON object")
    if payload.get("format") == "certify/1":   # `classes` was renamed `parameters`
        raise FormatError("this is a certify/1 certificate, which this checker no longer reads",
                          key="format", fix="regenerate it from its spec: certify design SPEC "
                          "--key KEY -o CERT (certify/2 keys node parameters by `parameters`)")
    if payload.get("format") != FORMAT:
        raise FormatError("unknown format version", key="format",
                          value=repr(payload.get("format"))[:40],
                          fix=f"this checker reads {FORMAT!r}")
    exact_keys(payload, "payload", PAYLOAD_KEYS, OPTIONAL_KEYS, error=FormatError,
               fix=f"a {FORMAT} payload has exactly {sorted(PAYLOAD_KEYS)} and optionally "
               f"{sorted(OPTIONAL_KEYS)}")
    if not isinstance(payload["obligations"], list) or not isinstance(payload["design"], dict):
        raise FormatError("obligations must be a list and design an object", key="payload")
    if not isinstance(payload["network_sha256"], str):
        raise FormatError("network_sha256 must be a hex string", key="network_sha256")


def check_certificate(envelope_bytes, public_key_pem, data=None, beside=None, offer=None):
    """Check a signed certificate against a public key.

    Parameters
    ----------
    envelope_bytes : bytes
        The certificate file (a DSSE envelope).
    public_key_pem : bytes
        The signer's Ed25519 public key, SubjectPublicKeyInfo PEM.
    data, beside : str, optional
        The directories of the network's tables and of the parameters
        table (by default `data`).
    offer : object, optional
        Chooses which obligations that hold a large network's verdict
        lists (`certify.check.obligations.discharge`).

    Returns
    -------
    Verdict

    Raises
    ------
    FormatError
        If the key, the envelope or the payload cannot be read (not JSON,
        not an envelope, unknown format version, a refused size).
    """
    key = envelope.load_public_key(public_key_pem)
    env = envelope.read_envelope(envelope_bytes)
    digest = envelope.sha256_hex(env.payload)
    if not envelope.verify(key, env):
        return Verdict(False, (), None, digest, (),
                       ("the signature does not verify against the given public key "
                        "(the payload was altered, or it was signed by another key)",))
    payload = envelope.read_json(env.payload, "payload")
    if envelope.canonical_json(payload) != env.payload:   # the signer writes RFC 8785 only
        raise FormatError("the payload is not canonical JSON (RFC 8785)", key="payload",
                          fix="sign the canonical form, as certify design does")
    obs, problems, network, quotient, params = _check(payload, data, beside, offer)
    unverified = tuple(o.id for o in obs if o.holds is None)
    valid = not problems and all(o.holds is True for o in obs)
    return Verdict(valid, obs, payload, digest, unverified, problems, network, quotient, params)


def check_payload(payload, data=None, beside=None, read=None, part=None):
    """Discharge every obligation of a payload, signature aside.

    ``certify design`` runs it on what it is about to sign, so it never
    signs what `check_certificate` would refuse.

    Parameters
    ----------
    payload : dict
    data, beside : str or Path, optional
        As in `check_certificate`.
    read : tuple, optional
        ``(network, data, Network, Quotient)``: a network read ahead with
        `load_network` from `data` and folded. Used only if its dict and
        `data` equal the payload's network and `data`; else it is read.
    part : (int, int), optional
        As in `obligations.discharge`: the m parts hold iff the whole does.

    Returns
    -------
    (tuple of Obligation, tuple of str)
        The obligations and the problems that are not obligations.
    """
    return _check(payload, data, beside, None, read, part)[:2]


def _check(payload, data=None, beside=None, offer=None, read=None, part=None):
    on = gc.isenabled()
    gc.disable()   # millions of acyclic objects: a collector pass per allocation burst is O(n)
    try:
        _shape(payload)
        try:
            ahead = read and read[:2] == (payload["network"], data)
            network = read[2] if ahead else load_network(payload["network"], base=data, signed=True)
            quotient = read[3] if ahead else network.quotient()
            # a spec may omit gains (certify derives them); a certificate carries them
            if bare := [c for c in network.classes.values() if c.gains is None]:
                raise FormatError("a certificate must carry every class's gains",
                                  key=f"classes.{bare[0].name}.gains", fix="design it again")
        except CertifyError as err:
            raise FormatError(f"the embedded network: {err.message}", key=err.key, value=err.value,
                              fix=err.fix, file=err.file) from None
        claimed = payload["network_sha256"]
        actual = envelope.sha256_hex(envelope.canonical_json(payload["network"]))
        problems = [f"network_sha256 is {claimed[:16]}... but the embedded network "
                    f"hashes to {actual[:16]}..."] if claimed != actual else []
        # the table's text is read into exact numbers, then dropped before the obligations
        params = obligations.read_parameters(tables.merge_parameters(
            payload, network, quotient, beside or data) if "parameters_table" in payload
            else payload, quotient)
        more = optimality.check_optimality(payload, quotient, params) \
            if "optimality" in payload else ()
        obs = obligations.discharge(payload, quotient, params, more, offer, part)
        return obs, tuple(problems), network, quotient, params
    finally:
        if on:
            gc.enable()

"""Build the case-study certificates the checker tests use.

Run ``python tests/data/certificates/build.py`` to (re)write every file
here; the tests check that the committed files equal a fresh build. The
payload is written by hand from the paper's numbers (independently of
``certify.parameters.algorithm1``), hashed and serialized with the ``rfc8785``
package, and signed by two keys derived from fixed seeds ("signer",
the honest one, and "liar"), so no private key is stored.

``expected.json`` lists, per file, the key to check it with, the exit
code of ``certify check`` and a phrase its verdict must contain.
"""

from __future__ import annotations

import base64
import hashlib
import json
import sys
from pathlib import Path

import rfc8785
from cryptography.hazmat.primitives import serialization
from cryptography.hazmat.primitives.asymmetric.ed25519 import Ed25519PrivateKey

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[2]
SPEC = ROOT / "examples" / "road_traffic" / "network.toml"
PAYLOAD_TYPE = "application/vnd.certify.certificate+json"

# The quotient of the case study and its SCCs, downstream first. A cell
# whose in-neighbours differ from the rest of its class is its own node
# SUBNET:N: the exceptional cells 2 of G1 and G2, the cells 1 and 4 that
# read them, and the cells 2 of G3 and G4 that a link feeds.
SCCS = [["G4.even", "G4.odd", "G4:2"], ["G3.even", "G3.odd", "G3:2"],
        ["G2.even", "G2.odd", "G2:1", "G2:2", "G2:4"],
        ["G1.even", "G1.odd", "G1:1", "G1:2", "G1:4"]]
IN_NEIGHBOURS = {
    "G1.odd": ["G1.even", "G1.odd", "G1:4"], "G1.even": ["G1.even", "G1.odd", "G1:4"],
    "G1:1": ["G1.odd", "G1:2"], "G1:2": ["G1:1"], "G1:4": ["G1.odd", "G1:2"],
    "G2.odd": ["G2.even", "G2.odd", "G2:4"], "G2.even": ["G2.even", "G2.odd", "G2:4"],
    "G2:1": ["G2.odd", "G2:2"], "G2:2": ["G2:1"], "G2:4": ["G2.odd", "G2:2"],
    "G3.odd": ["G3.even", "G3.odd", "G3:2"], "G3.even": ["G3.even", "G3.odd", "G3:2"],
    "G3:2": ["G2:1", "G3.odd"],
    "G4.odd": ["G4.even", "G4.odd", "G4:2"], "G4.even": ["G4.even", "G4.odd", "G4:2"],
    "G4:2": ["G3.odd", "G4.odd"],
}


def key(name):
    """Return the test key derived from a fixed seed."""
    return Ed25519PrivateKey.from_private_bytes(hashlib.sha256(f"certify test {name}".encode()).digest())


def public_pem(name):
    """Return the PEM public key of a test key."""
    return key(name).public_key().public_bytes(serialization.Encoding.PEM,
                                               serialization.PublicFormat.SubjectPublicKeyInfo)


def network():
    """Return the normalized case-study network."""
    from certify.spec import load_spec, normalize
    return normalize(load_spec(SPEC))


def network_sha256(net):
    """Return sha256 hex of the RFC 8785 form of a network."""
    return hashlib.sha256(rfc8785.dumps(net)).hexdigest()


def case_study_payload(eta_x="1/10"):
    """Return the case-study payload from the paper's exact numbers."""
    net = network()
    return {
        "format": "certify/2",
        "network": net,
        "network_sha256": network_sha256(net),
        "precision": "4/5",
        "epsilon": "4/5",
        "parameters": {n: {"varpi": "4/5", "vartheta": "4/5", "eta_x": eta_x, "eta_x_max": "8/75",
                        "eta_u": "0", "phi": {j: "0" for j in js}}
                    for n, js in IN_NEIGHBOURS.items()},
        "small_gain": [{"scc": s, "lambda": "9/13", "sigma": {n: "1" for n in s}} for s in SCCS],
        "obligations": [{"id": "quantization:G1.odd", "equation": "(19)",
                         "statement": "1/10 <= 8/75"}],
        "design": {"method": "algorithm1"},
    }


def sign_bytes(body, signer):
    """Wrap payload bytes in a DSSE envelope signed by a test key."""
    kind = PAYLOAD_TYPE.encode()
    pae = b"DSSEv1 %d %s %d %s" % (len(kind), kind, len(body), body)
    pub = key(signer).public_key().public_bytes(serialization.Encoding.Raw,
                                                serialization.PublicFormat.Raw)
    env = {"payloadType": PAYLOAD_TYPE, "payload": base64.b64encode(body).decode(),
           "signatures": [{"keyid": hashlib.sha256(pub).hexdigest(),
                           "sig": base64.b64encode(key(signer).sign(pae)).decode()}]}
    return (json.dumps(env) + "\n").encode()


def sign(payload, signer="signer"):
    """Sign a payload dict (RFC 8785) with a test key."""
    return sign_bytes(rfc8785.dumps(payload), signer)


def _lie(edit, signer="liar"):
    p = case_study_payload()
    edit(p)
    return sign(p, signer)


def _set(path, value):
    def edit(p):
        node = p
        for k in path[:-1]:
            node = node[k]
        node[path[-1]] = value
    return edit


def _kappa_lie(p):
    p["network"]["classes"]["odd"]["gains"]["kappa"] = "1/2*r"
    p["network_sha256"] = network_sha256(p["network"])


def _merge_g3_g4(p):
    merged = SCCS[0] + SCCS[1]
    p["small_gain"][:2] = [{"scc": sorted(merged), "lambda": "9/13",
                            "sigma": {n: "1" for n in sorted(merged)}}]


def build():
    """Return {file name: bytes} and the expectations manifest."""
    good = sign(case_study_payload())
    env = json.loads(good)
    env["payload"] = base64.b64encode(rfc8785.dumps(case_study_payload("1/20"))).decode()
    tampered = (json.dumps(env) + "\n").encode()
    body = rfc8785.dumps(case_study_payload())
    deep = case_study_payload()
    nest = deep["design"]
    for _ in range(100):
        nest["x"] = {}
        nest = nest["x"]
    files = {
        "signer.pub": public_pem("signer"),
        "liar.pub": public_pem("liar"),
        "good.cert": good,
        "tampered.cert": tampered,
        "eta_x_one_fifth.cert": _lie(_set(["parameters", "G3.odd", "eta_x"], "1/5")),
        "varpi_too_small.cert": _lie(_set(["parameters", "G3.odd", "varpi"], "1/2")),
        "vartheta_too_small.cert": _lie(_set(["parameters", "G3.even", "vartheta"], "1/2")),
        "lambda_too_small.cert": _lie(_set(["small_gain", 3, "lambda"], "1/2")),
        "epsilon_too_small.cert": _lie(_set(["epsilon"], "1/2")),
        "kappa_below_dynamics.cert": _lie(_kappa_lie),
        "partition_lie.cert": _lie(_merge_g3_g4),
        "network_hash_lie.cert": _lie(_set(["network_sha256"], "0" * 64)),
        "truncated.cert": good[: len(good) // 2],
        "not_json.cert": b"this is not a certificate\n",
        "huge_number.cert": sign(_set_payload(["parameters", "G1.odd", "eta_x"], "1/" + "9" * 1000)),
        "unknown_field.cert": sign(_set_payload(["extra"], 1)),
        "unknown_format.cert": sign(_set_payload(["format"], "certify/3")),
        "format_one.cert": sign(_format_one()),
        "float.cert": sign_bytes(body.replace(b'"eta_x":"1/10"', b'"eta_x":0.1', 1), "signer"),
        "duplicate_key.cert": sign_bytes(body.replace(b'"parameters"', b'"epsilon":"1/2","parameters"', 1),
                                         "signer"),
        "deep.cert": sign(deep),
        "wrong_type.cert": good.replace(b"vnd.certify.certificate", b"vnd.other.thing"),
    }
    expected = {
        "good.cert": ("signer.pub", 0, "VALID"),
        "good.cert@liar": ("liar.pub", 1, "signature does not verify"),
        "tampered.cert": ("signer.pub", 1, "signature does not verify"),
        "eta_x_one_fifth.cert": ("liar.pub", 1, "(19) fails for node G3.odd (class odd): gamma_hat(eta_x) = 1/5 > 8/75"),
        "eta_x_one_fifth.cert@signer": ("signer.pub", 1, "signature does not verify"),
        "varpi_too_small.cert": ("liar.pub", 1, "(19) fails for node G3.odd (class odd): gamma_hat(eta_x) = 1/10 > -7/300"),
        "vartheta_too_small.cert": ("liar.pub", 1, "(14) fails for edge G3.even<-G3.odd: "),
        "lambda_too_small.cert": ("liar.pub", 1, "(26) fails for SCC G1.even+G1.odd+G1:1+G1:2+G1:4"),
        "epsilon_too_small.cert": ("liar.pub", 1, "(8) fails for the network: epsilon = 1/2 < 4/5"),
        "kappa_below_dynamics.cert": ("liar.pub", 1, "(16)–(18) fails for subsystem class odd: "
                                      "kappa = 1/2*r but 17/30*r (|A|_inf) is needed"),
        "partition_lie.cert": ("liar.pub", 1, "(26) fails for SCC G3.even+G3.odd+G3:2: this SCC of the "
                               "quotient has no small_gain entry"),
        "network_hash_lie.cert": ("liar.pub", 1, "network_sha256"),
        "truncated.cert": ("signer.pub", 2, "not JSON"),
        "not_json.cert": ("signer.pub", 2, "not JSON"),
        "huge_number.cert": ("signer.pub", 2, "more than 400 digits"),
        "unknown_field.cert": ("signer.pub", 2, "unknown key 'extra'"),
        "unknown_format.cert": ("signer.pub", 2, "unknown format version"),
        "format_one.cert": ("signer.pub", 2, "certify design SPEC --key KEY -o CERT"),
        "float.cert": ("signer.pub", 2, "JSON float"),
        "duplicate_key.cert": ("signer.pub", 2, "duplicate key"),
        "deep.cert": ("signer.pub", 2, "nests deeper than 32"),
        "wrong_type.cert": ("signer.pub", 2, "not a certify certificate"),
    }
    manifest = {k: {"file": k.partition("@")[0], "pub": pub, "exit": code, "says": says}
                for k, (pub, code, says) in expected.items()}
    files["expected.json"] = (json.dumps(manifest, indent=1, ensure_ascii=False) + "\n").encode()
    return files


def _format_one():
    """Return the payload as certify/1 wrote it: node parameters under ``classes``."""
    p = case_study_payload()
    p["format"], p["classes"] = "certify/1", p.pop("parameters")
    return p


def _set_payload(path, value):
    p = case_study_payload()
    _set(path, value)(p)
    return p


def main(out=HERE):
    """Write every file into a directory."""
    for name, data in build().items():
        (Path(out) / name).write_bytes(data)


if __name__ == "__main__":
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else HERE)

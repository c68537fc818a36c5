"""``certify show CERT``: print a certificate for a human, unchecked."""

from __future__ import annotations

import sys

__all__ = ["add_arguments", "run"]

NOT_CHECKED = ("NOT CHECKED: this shows what the certificate claims. Run "
               "`certify check CERT --pub PUB` to verify it.")


def add_arguments(parser):
    """Declare the arguments of ``certify show``."""
    parser.add_argument("cert", help="the certificate (a DSSE envelope)")


def _text(value):
    return value if isinstance(value, str) else repr(value)


def run(args):
    """Print the payload's node parameters, SCCs and obligations; return 0."""
    from certify.check.envelope import (MAX_ENVELOPE_BYTES, canonical_json, read_envelope,
                                        read_json, sha256_hex)
    from certify.check.errors import FormatError
    from certify.check.verify import read_file

    if hasattr(sys.stdout, "reconfigure"):
        sys.stdout.reconfigure(errors="backslashreplace")
    try:
        env = read_envelope(read_file(args.cert, MAX_ENVELOPE_BYTES))
        payload = read_json(env.payload, "payload")
    except FormatError as err:
        if err.file is None:
            err.file = args.cert
            err.args = (err.render(),)
        raise
    if not isinstance(payload, dict):
        raise FormatError("the payload is not a JSON object", file=args.cert)
    if canonical_json(payload) != env.payload:   # refused as check refuses it: same bytes read
        raise FormatError("the payload is not canonical JSON (RFC 8785)", key="payload",
                          file=args.cert, fix="sign the canonical form, as certify design does")
    print(NOT_CHECKED)
    print(f"certificate {args.cert}: format {_text(payload.get('format'))}, "
          f"payload sha256 {sha256_hex(env.payload)}")
    print(f"signatures: {', '.join(kid or '(no keyid)' for kid, _ in env.signatures)} (keyids only)")
    print(f"network sha256 (claimed): {_text(payload.get('network_sha256'))}")
    print(f"precision varpi = {_text(payload.get('precision'))}, "
          f"output mismatch epsilon = {_text(payload.get('epsilon'))}")
    nodes = payload.get("parameters")
    if isinstance(nodes, dict):
        print(f"\n{'node':<16} {'varpi':>8} {'vartheta':>9} {'eta_x':>8} {'eta_x_max':>10} "
              f"{'eta_u':>6}  phi")
        for name, c in nodes.items():
            if not isinstance(c, dict):
                continue
            phi = c.get("phi") if isinstance(c.get("phi"), dict) else {}
            cells = [_text(c.get(k)) for k in ("varpi", "vartheta", "eta_x", "eta_x_max", "eta_u")]
            print(f"{name:<16} {cells[0]:>8} {cells[1]:>9} {cells[2]:>8} {cells[3]:>10} "
                  f"{cells[4]:>6}  " + ", ".join(f"{j}: {_text(v)}" for j, v in phi.items()))
    entries = payload.get("small_gain")
    if isinstance(entries, list):
        print("\nsmall-gain certificates (26), downstream first:")
        for e in entries:
            if isinstance(e, dict):
                sigma = e.get("sigma") if isinstance(e.get("sigma"), dict) else {}
                print(f"  SCC {e.get('scc')}: lambda = {_text(e.get('lambda'))}, sigma = "
                      + ", ".join(f"{n}: {_text(v)}" for n, v in sigma.items()))
    obs = payload.get("obligations")
    if isinstance(obs, list):
        print("\nobligations as the certificate states them:")
        for o in obs:
            if isinstance(o, dict):
                print(f"  {_text(o.get('equation'))} {_text(o.get('id'))}: "
                      f"{_text(o.get('statement'))}")
    design = payload.get("design")
    if isinstance(design, dict):
        print(f"\ndesign method: {_text(design.get('method'))}")
    if "optimality" in payload:
        print("the certificate claims optimality (certify check verifies the dual certificate)")
    print(f"\n{NOT_CHECKED}")
    return 0

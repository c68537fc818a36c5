"""``certify check CERT --pub PUB [--json]``: the trusted verdict.

Exit 0 when the certificate is valid, 1 when it is not (a bad signature
or a failing obligation, each named), 2 when it cannot be read.
"""

from __future__ import annotations

import json
import sys

from .errors import CertifyError
from .verify import check_files

__all__ = ["add_arguments", "run", "describe"]

_SUBJECT = {"gain_kinf": "subsystem class", "kappa_below_id": "subsystem class",
            "gains_dominate_dynamics": "subsystem class", "uniform_alpha": "subsystem class",
            "grid_span": "class", "quantization": "class", "uniform_varpi": "class",
            "compositional": "edge", "small_gain": "SCC"}


def add_arguments(parser):
    """Declare the arguments of ``certify check``."""
    parser.add_argument("cert", help="the certificate (a DSSE envelope)")
    parser.add_argument("--pub", required=True, help="the signer's Ed25519 public key (PEM)")
    parser.add_argument("--json", action="store_true", help="print the verdict as JSON")
    parser.add_argument("--strict", action="store_true",
                        help="count an unverified claim (another V, nonlinear f) as a failure")


def describe(ob):
    """Return the one-line verdict of an obligation, e.g. for (19)."""
    subject = ob.id.partition(":")[2]
    what = f"{_SUBJECT[ob.kind]} {subject}" if ob.kind in _SUBJECT else (
        "the network" if ob.kind == "accuracy" else ob.id)
    word = {True: "holds", False: "fails", None: "is unverified"}[ob.holds]
    return f"{ob.equation} {word} for {what}: {ob.detail}"


def run(args):
    """Check one certificate and print the verdict; return the exit code."""
    if hasattr(sys.stdout, "reconfigure"):
        sys.stdout.reconfigure(errors="backslashreplace")
    try:
        verdict = check_files(args.cert, args.pub)
    except CertifyError as err:
        message = err.render()
        what = "the public key" if err.file == args.pub else "the certificate"
        if args.json:
            print(json.dumps({"valid": False, "error": message, "certificate": args.cert}))
        else:
            print(f"certify check: cannot read {what}: {message}", file=sys.stderr)
        return 2
    strict_fail = args.strict and verdict.valid and bool(verdict.unverified)
    if args.json:
        print(json.dumps({
            "valid": verdict.valid and not strict_fail,
            "obligations": [{"id": o.id, "kind": o.kind, "equation": o.equation,
                             "holds": o.holds, "detail": o.detail} for o in verdict.obligations],
            "unverified": list(verdict.unverified),
            "problems": list(verdict.problems),
            "payload_sha256": verdict.payload_sha256,
            "certificate": args.cert,
        }, indent=1))
        return 0 if verdict.valid and not strict_fail else 1
    mark = {True: "ok  ", False: "FAIL", None: "??  "}
    print(f"certificate {args.cert} (payload sha256 {verdict.payload_sha256})")
    for ob in verdict.obligations:
        print(f"  {mark[ob.holds]} {ob.equation:<19} {ob.id}: {ob.detail}")
    for problem in verdict.problems:
        print(f"  FAIL {problem}")
    if verdict.valid:
        n, k = len(verdict.obligations), len(verdict.unverified)
        if not k:
            print(f"VALID: the signature verifies and all {n} obligations hold")
            return 0
        claims = "1 claim is" if k == 1 else f"{k} claims are"
        if strict_fail:
            print(f"INVALID (--strict): {claims} unverified: {', '.join(verdict.unverified)}")
            return 1
        print(f"VALID: the signature verifies and all {n - k} verified obligations hold; "
              f"{claims} unverified (the certificate's word only): {', '.join(verdict.unverified)}")
        return 0
    print("INVALID:")
    for problem in verdict.problems:
        print(f"  {problem}")
    for ob in verdict.failed:
        print(f"  {describe(ob)}")
    return 1

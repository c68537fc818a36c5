"""``certify check CERT --pub PUB [--data DIR] [--json]``: the trusted verdict, explained.

The kernel (`certify.check.verify`) decides; this command prints its
verdict with the sentences of `certify.explain`. Exit 0 when the
certificate is valid, 1 when it is not (a bad signature, an obligation
that fails or that certify cannot decide, each named), 2 when it cannot
be read. ``--allow-unverified`` accepts undecided
obligations, and says so on every verdict it changes.
"""

from __future__ import annotations

import json
import sys

from certify.check.errors import CertifyError
from certify.listing import TIGHT, Tightest
from certify.check.verify import check_files
from certify.explain import describe, detail, values_json

__all__ = ["add_arguments", "run", "describe"]


def add_arguments(parser):
    """Declare the arguments of ``certify check``."""
    parser.add_argument("cert", help="the certificate (a DSSE envelope)")
    parser.add_argument("--pub", required=True, help="the signer's Ed25519 public key (PEM)")
    parser.add_argument("--data", metavar="DIR",
                        help="the directory of the network's CSV tables (default: the "
                        "certificate's directory)")
    parser.add_argument("--json", action="store_true", help="print the verdict as JSON")
    parser.add_argument("--allow-unverified", action="store_true",
                        help="accept obligations certify cannot decide (another V, nonlinear "
                        "f): the certificate's word only")
    parser.add_argument("--strict", action="store_true",
                        help="no effect: unverified obligations fail by default")


KEPT = []   # the last verdict


def run(args):
    """Check one certificate and print the verdict; return the exit code."""
    if hasattr(sys.stdout, "reconfigure"):
        sys.stdout.reconfigure(errors="backslashreplace")
    try:
        verdict = check_files(args.cert, args.pub, args.data, Tightest())
        KEPT[:] = [verdict]   # alive until `certify.cli.console` ends the process: not freed
    except CertifyError as err:
        message = err.render()
        what = "the public key" if err.file == args.pub else "the certificate"
        if args.json:
            print(json.dumps({"valid": False, "error": message, "certificate": args.cert}))
        else:
            print(f"certify check: cannot read {what}: {message}", file=sys.stderr)
        return 2
    lenient = args.allow_unverified and not verdict.problems and not verdict.failed \
        and verdict.payload is not None
    ok = verdict.valid or lenient
    unverified = ", ".join(verdict.unverified)
    n, k = sum(verdict.counts.values()), len(verdict.unverified)
    listed = "all" if n == len(verdict.obligations) else f"failing and the {TIGHT} tightest per kind"
    claims = "1 claim is" if k == 1 else f"{k} claims are"
    q = verdict.quotient
    if args.json:
        print(json.dumps({
            "valid": ok,
            "allow_unverified": bool(args.allow_unverified),
            "obligations": [{"id": o.id, "kind": o.kind, "equation": o.equation,
                             "holds": o.holds, "detail": detail(o, q), "subject": o.subject,
                             "values": values_json(o)} for o in verdict.obligations],
            "checked": verdict.counts,
            "listed": listed,
            "unverified": list(verdict.unverified),
            "problems": list(verdict.problems),
            "payload_sha256": verdict.payload_sha256,
            "certificate": args.cert,
            **({"warning": f"valid only by --allow-unverified: {claims} unverified: {unverified}"}
               if ok and not verdict.valid else {}),
        }, indent=1))
        return 0 if ok else 1
    mark = {True: "ok  ", False: "FAIL", None: "??  "}
    print(f"certificate {args.cert} (payload sha256 {verdict.payload_sha256})")
    if listed != "all":
        print(f"  {n} obligations checked; listed: those that fail or are unverified and the "
              f"{TIGHT} tightest of each kind (" + ", ".join(f"{c} {kind}" for kind, c in
                                                     sorted(verdict.counts.items())) + ")")
    for ob in verdict.obligations:
        print(f"  {mark[ob.holds]} {ob.equation:<19} {ob.id}: {detail(ob, q)}")
    for problem in verdict.problems:
        print(f"  FAIL {problem}")
    if verdict.valid:
        print(f"VALID: the signature verifies and all {n} obligations hold")
        return 0
    if lenient:
        print(f"VALID ONLY BY --allow-unverified: the signature verifies and all {n - k} "
              f"verified obligations hold, but {claims} unverified (the certificate's word "
              f"only): {unverified}")
        return 0
    print("INVALID:")
    for problem in verdict.problems:
        print(f"  {problem}")
    for ob in verdict.obligations:
        if ob.holds is not True:
            print(f"  {describe(ob, q)}")
    if k:
        print(f"  ({claims} unverified; --allow-unverified accepts the certificate's word)")
    return 1

"""``certify check-controller CERT [--cell C] CONTROLLER --pub PUB``.

The verdict is the kernel's: the certificate must verify, then the
controller is checked for its node by
`certify.check.controller.check_controller`; this module only prints.
A directory goes to `certify.commands.check_controllers`.
Exit 0 when safe, 1 when not (the first offending cell, its input and
where its image reaches are named), 2 when a file cannot be read.
"""

from __future__ import annotations

import json
import sys
from fractions import Fraction

from certify.check.network import node_name
from certify import explain
from certify.check.controller import KINDS, check_controller, grid_limit, read_controller
from certify.check.errors import CertifyError
from certify.check.rational import read_rational
from certify.check.verify import check_files, open_input
from certify.synthesis.payload import node_parameters

__all__ = ["add_arguments", "run", "offence_json"]


def add_arguments(parser):
    """Declare the arguments of ``certify check-controller``."""
    parser.add_argument("cert", help="the certificate (a DSSE envelope)")
    parser.add_argument("controller", help="a certify controller (.json) or SCOTS v0.2 file")
    parser.add_argument("--cell", help="the cell it is for, e.g. G1:3 (required for SCOTS)")
    parser.add_argument("--pub", required=True, help="the signer's Ed25519 public key (PEM)")
    parser.add_argument("--data", metavar="DIR",
                        help="the directory of the network's CSV tables (default: the "
                        "certificate's directory)")
    parser.add_argument("--json", action="store_true", help="print the verdict as JSON")


def offence_json(offence):
    """Return an `Offence` as a JSON-ready dict, rationals as strings."""
    def text(v):
        if isinstance(v, Fraction):
            return str(v)
        if isinstance(v, tuple):
            return [text(x) for x in v]
        return v
    out = {k: text(getattr(offence, k)) for k in ("kind", "cell", "point", "input", "image",
                                                  "reaches")}
    out["message"] = explain.offence(offence)
    out["equation"] = KINDS.get(offence.kind)
    return out


def _say(args, code, report, text):
    if args.json:
        print(json.dumps(report, indent=1))
    else:
        print(text, file=sys.stderr if code == 2 else sys.stdout)
    return code


def read_limit(quotient, parameters, node):
    """Return the most grid points to read of a controller file, before it is read.

    The kernel's `grid_limit` of the node when it is certified; else (no
    --cell, or a node not certified) the most over the certified nodes,
    1 when there are none. The kernel bounds the grid again for the node
    the controller is checked as.
    """
    certified = [n for n in quotient.nodes if isinstance(parameters.get(n), dict)]
    etas = {n: read_rational(parameters[n].get("eta_x"), key=f"parameters.{n}.eta_x")
            for n in ([node] if node in certified else certified)}
    return max([grid_limit(quotient.nodes[n].cls, eta) for n, eta in etas.items()] or [1])


def run(args):
    """Check one controller; print the verdict and return the exit code."""
    if hasattr(sys.stdout, "reconfigure"):
        sys.stdout.reconfigure(errors="backslashreplace")
    base = {"certificate": args.cert, "controller": args.controller}
    try:
        verdict = check_files(args.cert, args.pub, args.data)
        if not verdict.valid:
            why = list(verdict.problems) + [f"{o.id} {o.equation}" for o in verdict.obligations
                                            if o.holds is not True]
            return _say(args, 1, dict(base, safe=False, error="the certificate does not verify",
                                      reasons=why),
                        "UNSAFE: the certificate does not verify: " + "; ".join(why))
        network = verdict.network   # parsed with its tables by the check
        quotient = network.quotient()
        try:
            node = node_name(network.node_key(args.cell)) if args.cell else None
        except CertifyError as err:
            raise err.in_file("argument --cell") from None
        # Bound the grid by the certificate's before a cell of the file is read.
        limit = read_limit(quotient, node_parameters(verdict), node)
        with open_input(args.controller) as fh:
            controller = read_controller(fh, args.controller, limit)
        node = controller.node if node is None else node
        if node is None:
            return _say(args, 2, dict(base, safe=False, error="a SCOTS file needs --cell"),
                        "certify check-controller: a SCOTS file names no node: give --cell "
                        "SUBNET:INDEX (e.g. --cell G1:3)")
        result = check_controller(network, node, node_parameters(verdict), controller,
                                  quotient)
    except CertifyError as err:
        if err.file is None:
            err.file = args.controller
        return _say(args, 2, dict(base, safe=False, error=err.render()),
                    f"certify check-controller: cannot read: {err.render()}")
    except (RecursionError, MemoryError, OverflowError, ValueError) as err:
        return _say(args, 2, dict(base, safe=False, error=str(err)[:200]),
                    f"certify check-controller: cannot read: {str(err)[:200]}")
    report = dict(base, safe=result.safe, node=node, cells=result.cells, pairs=result.pairs,
                  payload_sha256=verdict.payload_sha256,
                  notes=[] if result.cells else ["the controller's domain is empty"])
    if controller.payload_sha256 not in (None, "", verdict.payload_sha256):
        report["notes"].append("the controller was synthesized for another certificate "
                               f"(payload sha256 {controller.payload_sha256[:16]}...)")
    if result.safe:
        text = (f"SAFE: {result.cells} winning cells and {result.pairs} (cell, input) pairs "
                f"of {node} are exactly invariant under the certificate "
                f"{verdict.payload_sha256[:16]}...")
        for note in report["notes"]:
            text += f"\n  note: {note}"
        return _say(args, 0, report, text)
    report["offence"] = offence_json(result.offence)
    return _say(args, 1, report, f"UNSAFE ({node}): {explain.offence(result.offence)}")

"""``certify check-controller CERT DIR``: every controller of a directory.

The certificate is checked once by the kernel, then each ``*.json`` of
DIR by `certify.check.controller.check_controller` for the node it names;
one line per node and a summary (``--json``: one object). Exit 0 when all
are safe, 1 when one is not or the certificate does not verify, 2 when a
file cannot be read. Single files keep going through
``certify.commands.check_controller``; ``certify.cli`` dispatches here only
for a directory.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

__all__ = ["run", "MAX_FILES"]

MAX_FILES = 4096


def run(args):
    """Check every controller of ``args.controller``; return the exit code."""
    from certify.check.controller import MAX_BYTES, check_controller, read_controller
    from certify.check.errors import CertifyError
    from certify.check.network import load_network
    from certify.check.verify import check_files, read_file
    from certify.explain import detail
    from certify.commands.check_controller import offence_json
    from certify.progress import bar

    if hasattr(sys.stdout, "reconfigure"):
        sys.stdout.reconfigure(errors="backslashreplace")
    directory = Path(args.controller)
    base = {"certificate": args.cert, "directory": str(directory)}

    def unreadable(message):
        if args.json:
            print(json.dumps(dict(base, safe=False, error=message), indent=1))
        else:
            print(f"certify check-controller: cannot read: {message}", file=sys.stderr)
        return 2

    if args.cell:
        return unreadable("--cell names one cell; it cannot apply to a directory")
    try:
        verdict = check_files(args.cert, args.pub)   # names the key or the certificate
    except CertifyError as err:
        return unreadable(err.render())
    files = sorted(directory.glob("*.json"))[:MAX_FILES + 1]
    if len(files) > MAX_FILES:
        return unreadable(f"{directory}: more than {MAX_FILES} controller files")
    if not files:
        return unreadable(f"{directory}: no *.json controller files")
    if not verdict.valid:
        why = list(verdict.problems) + [f"{o.id}: {detail(o, verdict.quotient)}" for o in verdict.failed]
        if args.json:
            print(json.dumps(dict(base, safe=False, error="the certificate does not verify",
                                  reasons=why), indent=1))
        else:
            print("UNSAFE: the certificate does not verify: " + "; ".join(why))
        return 1
    network = load_network(verdict.payload["network"])
    rows = []
    for path in bar(files, desc="check-controller", unit="file", quiet=args.json):
        try:
            ctrl = read_controller(read_file(path, MAX_BYTES), str(path))
            if ctrl.node is None:
                return unreadable(f"{path}: names no node (a SCOTS file: check it alone "
                                  "with --cell)")
            result = check_controller(network, ctrl.node, verdict.payload["parameters"], ctrl)
        except CertifyError as err:
            if err.file is None:
                err.file = str(path)
            return unreadable(err.render())
        rows.append({"file": path.name, "node": ctrl.node, "safe": result.safe,
                     "cells": result.cells, "pairs": result.pairs,
                     "offence": None if result.safe else offence_json(result.offence)})
    seen = {}
    for r in rows:
        seen.setdefault(r["node"], []).append(r["file"])
    twice = {n: fs for n, fs in seen.items() if len(fs) > 1}
    unsafe = [r for r in rows if not r["safe"]]
    if args.json:
        print(json.dumps(dict(base, safe=not unsafe, payload_sha256=verdict.payload_sha256,
                              controllers=rows, unsafe=len(unsafe),
                              duplicate_nodes=twice), indent=1))
    else:
        for r in rows:
            if r["safe"]:
                print(f"SAFE    {r['node']:<16} {r['cells']:>8} cells {r['pairs']:>9} pairs  "
                      f"{r['file']}")
            else:
                print(f"UNSAFE  {r['node']:<16} {r['file']}: {r['offence']['message']}")
        for node, fs in sorted(twice.items()):
            print(f"note: {len(fs)} files are for {node}: {', '.join(fs)}")
        print(f"{len(rows) - len(unsafe)} of {len(rows)} controllers SAFE under the "
              f"certificate {verdict.payload_sha256[:16]}..."
              + (f"; UNSAFE: {', '.join(r['node'] for r in unsafe)}" if unsafe else ""))
    return 1 if unsafe else 0

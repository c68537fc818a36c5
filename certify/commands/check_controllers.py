"""``certify check-controller CERT DIR``: every controller of a directory.

The certificate is checked once by the kernel, then every node of the
store (``DIR/manifest.json``, `certify.synthesis.store`) by
`certify.check.controller.check_controller` against the file the
manifest names for it, after checking that file's sha256; a directory
without a manifest has each ``*.json`` checked for the node it names.
One line per node and a summary (``--json``: one object). Exit 0 when
all are safe, 1 when one is not, a certified node has no controller in
the store, or the certificate does not verify, 2 when a file cannot be
read. Single files keep going through
``certify.commands.check_controller``; ``certify.cli`` dispatches here only
for a directory.
"""

from __future__ import annotations

import json
import sys
from dataclasses import replace
from pathlib import Path

__all__ = ["run", "MAX_FILES"]

MAX_FILES = 4096


def run(args):
    """Check every controller of ``args.controller``; return the exit code."""
    from certify.check.controller import MAX_BYTES, check_controller, read_controller
    from certify.check.errors import CertifyError
    from certify.check.verify import check_files, read_file
    from certify.synthesis.payload import node_parameters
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
        # check_files names the key or the certificate that is at fault
        verdict = check_files(args.cert, args.pub, getattr(args, "data", None))
    except CertifyError as err:
        return unreadable(err.render())
    from certify.synthesis.store import entries, parameters_sha256, read_entry

    try:
        found, store = entries(directory, MAX_FILES)
    except CertifyError as err:
        return unreadable(err.render())
    if not found and store is not None:
        return unreadable(f"{directory}: the store has no controller; failed: "
                          + "; ".join(f"{n} ({r})" for n, r in list(store.failed.items())[:5]))
    if not found:
        return unreadable(f"{directory}: no *.json controller files")
    if not verdict.valid:
        why = list(verdict.problems) + [f"{o.id}: {detail(o, verdict.quotient)}" for o in verdict.failed]
        if args.json:
            print(json.dumps(dict(base, safe=False, error="the certificate does not verify",
                                  reasons=why), indent=1))
        else:
            print("UNSAFE: the certificate does not verify: " + "; ".join(why))
        return 1
    network = verdict.network       # carries the tables (--data)
    quotient = verdict.quotient     # folded once by the check, not once per controller
    table = node_parameters(verdict)
    rows, parsed, notes = [], {}, []
    # By file, so that a file serving many nodes is read and parsed once.
    found = sorted(found, key=lambda e: (str(e.path), e.node or ""))
    for entry in bar(found, desc="check-controller", unit="node", quiet=args.json):
        path = entry.path
        try:
            if path not in parsed:
                parsed = {path: read_controller(read_entry(entry, MAX_BYTES), str(path))}
            ctrl = parsed[path]
            if ctrl.node is None:
                return unreadable(f"{path}: names no node (a SCOTS file: check it alone "
                                  "with --cell)")
            node = ctrl.node
            if entry.node is not None:
                # The store's file serves every node the manifest lists for it.
                if ctrl.node == store.files[path.name].get("node"):
                    ctrl = replace(ctrl, node=entry.node)
                node = entry.node
                if node in table and store.nodes[node].get("parameters_sha256") != \
                        parameters_sha256(table[node]):
                    notes.append(f"{node} was synthesized for other parameters")
            result = check_controller(network, node, table, ctrl, quotient)
        except CertifyError as err:
            if err.file is None:
                err.file = str(path)
            return unreadable(err.render())
        rows.append({"file": path.name, "node": node, "safe": result.safe,
                     "cells": result.cells, "pairs": result.pairs,
                     "offence": None if result.safe else offence_json(result.offence)})
    rows.sort(key=lambda r: (r["node"], r["file"]))
    missing = []
    if store is not None:
        if store.payload_sha256 != verdict.payload_sha256:
            notes.append("the store was synthesized for another certificate (payload sha256 "
                         f"{store.payload_sha256[:16]}...)")
        missing = sorted(n for n in quotient.nodes if n in table and n not in store.nodes)
    seen = {}
    for r in rows:
        seen.setdefault(r["node"], []).append(r["file"])
    twice = {n: fs for n, fs in seen.items() if len(fs) > 1}
    unsafe = [r for r in rows if not r["safe"]]
    if args.json:
        extra = {} if store is None else {"missing": missing, "notes": notes}
        print(json.dumps(dict(base, safe=not unsafe and not missing,
                              payload_sha256=verdict.payload_sha256, controllers=rows,
                              unsafe=len(unsafe), duplicate_nodes=twice, **extra), indent=1))
    else:
        for r in rows:
            if r["safe"]:
                print(f"SAFE    {r['node']:<16} {r['cells']:>8} cells {r['pairs']:>9} pairs  "
                      f"{r['file']}")
            else:
                print(f"UNSAFE  {r['node']:<16} {r['file']}: {r['offence']['message']}")
        for node, fs in sorted(twice.items()):
            print(f"note: {len(fs)} files are for {node}: {', '.join(fs)}")
        for note in notes:
            print(f"note: {note}")
        if missing:
            why = {n: store.failed[n] for n in missing if n in store.failed}
            print(f"MISSING {len(missing)} nodes have no controller in the store: "
                  + ", ".join(n + (f" (failed: {why[n]})" if n in why else "")
                              for n in missing[:20]) + (" ..." if len(missing) > 20 else ""))
        print(f"{len(rows) - len(unsafe)} of {len(rows)} controllers SAFE under the "
              f"certificate {verdict.payload_sha256[:16]}..."
              + (f"; UNSAFE: {', '.join(r['node'] for r in unsafe)}" if unsafe else ""))
    return 1 if unsafe or missing else 0

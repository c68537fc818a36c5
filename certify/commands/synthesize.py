"""``certify synthesize``: local symbolic models and safety controllers.

``certify synthesize SPEC --cert CERT --out DIR`` builds, for every
quotient node of the certificate, the local symbolic model at the
certificate's η^x, η^u and its maximally permissive safety controller,
checks each exactly with the kernel, and writes the controller store DIR
(`certify.synthesis.store`: one certify controller file per distinct
synthesis problem, a cell node's ``:`` written ``-`` as in ``G1-2.json``,
and ``manifest.json`` naming every node's file). The tasks run on Dask
(`certify.synthesis.distributed`): ``--scheduler ADDRESS`` for a running
cluster, else an embedded ``LocalCluster`` with ``--workers N`` worker
processes (default one per core; 0 runs them in this process).
``certify synthesize CERT --pub PUB --out DIR`` takes the network from a
certificate the kernel checked first; without ``--pub`` the certificate
is read, not verified, and ``certify check-controller`` has the last word.
With ``--cell G1:3 -o FILE`` it writes only that cell's node (in this
process), ``--format scs`` as a SCOTS v0.2 StaticController file.
"""

from __future__ import annotations

import os
import sys
import time
from pathlib import Path

from certify.check.network import node_name
from certify.errors import DesignError

__all__ = ["add_arguments", "run", "self_check"]

MAX_ROWS = 64     # nodes printed one line each; more get the summary alone


def add_arguments(parser):
    """Declare the options of ``certify synthesize``."""
    parser.add_argument("spec", help="the network spec (TOML); or, with --pub and no --cert, "
                        "the certificate")
    parser.add_argument("--cert", help="the certificate (certify design -o)")
    parser.add_argument("--pub", help="check the certificate with this public key first (PEM)")
    parser.add_argument("--out", help="write the controller store (a manifest and one "
                        "controller per distinct node) into this directory")
    parser.add_argument("--scheduler", metavar="ADDRESS",
                        help="a Dask scheduler, e.g. tcp://10.0.0.5:8786 (default: a local "
                        "cluster with one worker per core)")
    parser.add_argument("--workers", type=int, metavar="N",
                        help="worker processes of the local cluster (default: one per core, "
                        "or $CERTIFY_WORKERS; 0: synthesize in this process)")
    parser.add_argument("--data", metavar="DIR",
                        help="with --pub: the directory of the network's CSV tables (default: "
                        "the certificate's directory)")
    parser.add_argument("--cell", help="only the node of this cell, e.g. G1:3")
    parser.add_argument("--format", choices=["certify", "scs"], default="certify",
                        help="with --cell: certify's JSON (default) or SCOTS v0.2 .scs")
    parser.add_argument("-o", "--output", help="with --cell: the file to write")


def _checkable(ctrl):
    """Return the checker's view of a controller, one tuple per input set."""
    import numpy as np

    from certify.check.controller import Controller

    cells = np.flatnonzero(ctrl.winning)
    allowed = ctrl.allowed[cells]
    if allowed.shape[1] <= 62:     # a bit mask per cell: np.unique on ints is fast
        masks = allowed.astype(np.int64) @ (np.int64(1) << np.arange(allowed.shape[1]))
        sets, which = np.unique(masks, return_inverse=True)
        sets = [tuple(j for j in range(allowed.shape[1]) if m >> j & 1) for m in sets.tolist()]
    else:
        sets, which = np.unique(allowed, axis=0, return_inverse=True)
        sets = [tuple(int(j) for j in np.flatnonzero(row)) for row in sets]
    rows = dict(zip(cells.tolist(), (sets[k] for k in which.ravel().tolist())))
    return Controller("certify", ctrl.node, ctrl.cls, ctrl.payload_sha256, ctrl.grid,
                      tuple(ctrl.inputs), rows)


def self_check(network, node, payload, ctrl, quotient=None):
    """Run the trusted exact check on a fresh controller (a guard against bugs)."""
    from certify.check.controller import check_controller
    from certify import explain

    # The check works on runs of cells: it costs about what synthesis does, so
    # every controller is checked, at every grid size.
    verdict = check_controller(network, node, _parameters(payload), _checkable(ctrl), quotient)
    if not verdict.safe:
        raise DesignError(f"internal error: the controller synthesized for {node} fails the "
                          f"exact check: {explain.offence(verdict.offence)}",
                          fix="report this as a bug in certify.synthesis")
    return "exact"


def _verified(cert, pub, data=None):
    """Return (network, payload, sha256) of a certificate the kernel accepts."""
    from certify.check.verify import check_files
    from certify.synthesis.payload import node_parameters

    verdict = check_files(cert, pub, data)
    if not verdict.valid:
        raise DesignError("the certificate does not verify: "
                          + "; ".join(list(verdict.problems) + [o.id for o in verdict.failed])[:400],
                          file=str(cert), fix="run certify check on it; design a new one")
    # The verdict's network carries the CSV tables the check read (--data), and its
    # parameters those of the table nodes, which the payload leaves to its CSV.
    payload = dict(verdict.payload, parameters=node_parameters(verdict))
    return verdict.network, payload, verdict.payload_sha256


def run(args):
    """Synthesize and write the controllers; return the exit code."""
    from certify.spec import load_spec
    from certify.synthesis.controller_file import file_name, scots_eta, write_certify, write_scots
    from certify.synthesis.payload import controller_for, node_grid, read_payload
    from certify.spec import normalize

    if args.workers is not None and args.workers < 0:
        raise DesignError("--workers is 0 (this process) or more", key="--workers",
                          value=args.workers)
    if args.cert is None:
        if args.pub is None:
            raise DesignError("give --cert CERT with the spec, or the certificate and --pub",
                              key="--cert")
        network, payload, sha = _verified(args.spec, args.pub, args.data)
    else:
        if args.pub is not None:
            _, payload, sha = _verified(args.cert, args.pub, args.data)
        else:
            payload, sha = read_payload(args.cert)
        network = load_spec(args.spec)
        if normalize(network) != payload["network"]:
            raise DesignError("the spec is not the network the certificate was made for",
                              file=args.spec, fix=f"pass the spec that designed {args.cert}, "
                              "or design a new certificate")
    quotient = network.quotient()
    if args.cell:
        if not args.output:
            raise DesignError("--cell needs -o FILE", key="-o")
        node = node_name(network.node_key(args.cell))
        eta = None
        if args.format == "scs":
            eta = scots_eta(node_grid(payload, node)[0])
        model, ctrl = controller_for(quotient, node, payload, sha, eta)
        self_check(network, node, payload, ctrl, quotient)
        cls = quotient.nodes[node].cls
        if args.format == "scs":
            write_scots(ctrl, args.output)
            # Check the file as written: its doubles must read back to this grid.
            from certify.synthesis.controller_file import read_local
            back = read_local(args.output, node)
            pairs = lambda c: {(int(i), c.inputs[j]) for i, j in zip(*c.allowed.nonzero())}  # noqa: E731
            if back.grid != ctrl.grid or pairs(back) != pairs(ctrl):
                raise DesignError("internal error: the SCOTS file does not read back to the "
                                  "controller written", file=args.output)
        else:
            write_certify(ctrl, args.output, cls.states, cls.inputs)
        print(f"{args.cell} is {node}: {int(ctrl.winning.sum())} of {model.grid.size} "
              f"cells winning; wrote {args.output}")
        return 0
    if not args.out:
        raise DesignError("give --out DIR (or --cell with -o FILE)", key="--out")
    return _store(args, network, payload, sha, quotient)


def _store(args, network, payload, sha, quotient):
    """Synthesize every node into the store ``args.out``; return the exit code."""
    from certify.progress import shown
    from certify.synthesis.controller_file import file_name
    from certify.synthesis import distributed
    from certify.synthesis.payload import node_grid
    from certify.synthesis.store import parameters_sha256, write_file, write_manifest

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    table = _parameters(payload)
    progress = shown()
    start = time.perf_counter()
    grids = {node: node_grid(payload, node) for node in sorted(table) if node in quotient.nodes}
    tasks = distributed.plan(quotient, table, grids, progress)
    workers = args.workers
    if workers is None and os.environ.get("CERTIFY_WORKERS", "").isdigit():
        workers = int(os.environ["CERTIFY_WORKERS"])   # a site's default, e.g. 0 in tests
    if args.scheduler is None and workers is None and not _has_dask():
        print("note: dask is not installed (pip install 'certify[dask]'): synthesizing in "
              "this process", file=sys.stderr)
        workers = 0
    files, nodes, failed, rows, empty = {}, {}, {}, [], []
    by_sig = {t.signature: t for t in tasks}
    with distributed.cluster(args.scheduler, workers) as client:
        where = "in this process" if client is None else \
            f"on {len(client.scheduler_info()['workers'])} Dask workers"
        for r in distributed.run_tasks(tasks, sha, client, solver=distributed.solve,
                                       progress=progress):
            task = by_sig[r.signature]
            if r.error is not None:
                failed.update(dict.fromkeys(task.members, f"{task.node}: {r.error}"))
                continue
            name = file_name(task.node)
            files[name] = {"sha256": write_file(out, name, r.data), "signature": r.signature,
                           "node": task.node}
            for m in task.members:
                nodes[m] = {"file": name, "parameters_sha256": parameters_sha256(table[m])}
                rows.append((m, r))
            if not r.winning:
                empty.extend(task.members)
    write_manifest(out, sha, files, nodes, failed)
    seconds = time.perf_counter() - start
    if len(rows) <= MAX_ROWS:
        print(f"{'node':<14} {'cells':>9} {'winning':>9} {'both inputs':>11} self-check")
        for m, r in sorted(rows, key=lambda x: x[0]):
            print(f"{m:<14} {r.cells:>9} {r.winning:>9} {r.multi:>11} exact")
    print(f"synthesized {len(files)} distinct controllers for {len(nodes)} nodes in "
          f"{seconds:.2f} s {where}; each checked exactly")
    if empty:
        print(f"warning: no safety controller exists for {', '.join(sorted(empty)[:20])}"
              + (f" and {len(empty) - 20} more" if len(empty) > 20 else "")
              + " (the winning domain is empty)", file=sys.stderr)
    print(f"wrote the store {out}/manifest.json and its controller files; check them "
          "with certify check-controller CERT DIR")
    if failed:
        shown_ = sorted(failed)[:20]
        print(f"error: {len(failed)} nodes have no controller: "
              + "; ".join(f"{n} ({failed[n]})" for n in shown_), file=sys.stderr)
        return 1
    return 0


def _has_dask():
    from importlib.util import find_spec

    return find_spec("distributed") is not None


def _parameters(payload):
    """Return the payload's per-node parameters."""
    return payload["parameters"]

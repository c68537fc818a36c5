"""``certify synthesize``: local symbolic models and safety controllers.

``certify synthesize SPEC --cert CERT --out DIR`` builds, for every
quotient node of the certificate, the local symbolic model at the
certificate's η^x, η^u and its maximally permissive safety controller,
and writes ``DIR/<node>.json`` (certify's controller format; a cell
node's ``:`` is written ``-``, as in ``G1-2.json``, and readers take the
node recorded inside the file). With
``--cell G1:3 -o FILE`` it writes only that cell's node, ``--format scs``
as a SCOTS v0.2 StaticController file. The certificate is read, not
verified: ``certify check-controller`` has the last word.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

from certify.check.errors import DesignError

__all__ = ["add_arguments", "run", "self_check"]



def add_arguments(parser):
    """Declare the options of ``certify synthesize``."""
    parser.add_argument("spec", help="the network spec (TOML)")
    parser.add_argument("--cert", required=True, help="the certificate (certify design -o)")
    parser.add_argument("--out", help="write one controller per node into this directory")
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

    # The check works on runs of cells: it costs about what synthesis does, so
    # every controller is checked, at every grid size.
    verdict = check_controller(network, node, payload["parameters"], _checkable(ctrl), quotient)
    if not verdict.safe:
        raise DesignError(f"internal error: the controller synthesized for {node} fails the "
                          f"exact check: {verdict.offence.message}",
                          fix="report this as a bug in certify.synthesis")
    return "exact"


def run(args):
    """Synthesize and write the controllers; return the exit code."""
    from certify.spec import load_spec
    from certify.synthesis.controller_file import file_name, scots_eta, write_certify, write_scots
    from certify.synthesis.payload import controller_for, node_grid, read_payload
    from certify.spec import normalize

    network = load_spec(args.spec)
    payload, sha = read_payload(args.cert)
    if normalize(network) != payload["network"]:
        raise DesignError("the spec is not the network the certificate was made for",
                          file=args.spec, fix=f"pass the spec that designed {args.cert}, "
                          "or design a new certificate")
    quotient = network.quotient()
    if args.cell:
        if not args.output:
            raise DesignError("--cell needs -o FILE", key="-o")
        node = network.node_of(args.cell)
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
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    from certify.synthesis.safety import synthesize_design

    etas = {}
    for node in sorted(payload["parameters"]):
        if node in quotient.nodes:
            etas[node] = node_grid(payload, node)
    # All nodes in one vectorized batch (certify.synthesis.safety.synthesize_design).
    start = time.perf_counter()
    ctrls = synthesize_design(quotient, etas, sha)
    seconds = time.perf_counter() - start
    print(f"{'node':<14} {'cells':>9} {'winning':>9} {'both inputs':>11} self-check")
    empty = []
    from certify.progress import bar

    for node, ctrl in bar(list(ctrls.items()), desc="self-check", unit="node"):
        checked = self_check(network, node, payload, ctrl, quotient)
        cls = quotient.nodes[node].cls
        write_certify(ctrl, out / file_name(node), cls.states, cls.inputs)
        wins = int(ctrl.winning.sum())
        multi = int((ctrl.allowed.sum(axis=1) > 1).sum())
        print(f"{node:<14} {ctrl.grid.size:>9} {wins:>9} {multi:>11} {checked}")
        if not wins:
            empty.append(node)
    print(f"synthesized {len(ctrls)} nodes in {seconds:.4f} s (one batch)")
    if empty:
        print(f"warning: no safety controller exists for {', '.join(empty)} "
              "(the winning domain is empty)", file=sys.stderr)
    print(f"wrote {out}/<node>.json (':' written as '-'); check them with certify "
          "check-controller")
    return 0

"""``certify simulate``: the closed loop of a truncation, monitored.

``certify simulate SPEC --cert CERT --controllers DIR --cells N --steps T
[--seed S] [--plot PNG] [--trajectories FILE] [--json]`` reads the controllers that
``certify synthesize`` wrote, simulates N cells per sub-network for T
steps under the composed controller (32) with random valid inputs, and
reports the runtime monitor's counts (``--json``: at least
``{"violations": ...}``); ``--plot`` draws a figure like the paper's
Figure 2; ``--trajectories`` writes the run as JSON
(``docs/trajectories.md``) for ``certify report --simulation``.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from certify.errors import DesignError

__all__ = ["add_arguments", "run", "load_controllers"]

MAX_CONTROLLERS = 4096


def add_arguments(parser):
    """Declare the options of ``certify simulate``."""
    parser.add_argument("spec", help="the network spec (TOML)")
    parser.add_argument("--cert", required=True, help="the certificate the controllers are for")
    parser.add_argument("--controllers", required=True,
                        help="the directory certify synthesize --out wrote")
    parser.add_argument("--cells", type=int, default=20, help="cells per sub-network (N)")
    parser.add_argument("--steps", type=int, default=100, help="time steps (T)")
    parser.add_argument("--seed", type=int, default=0, help="random seed")
    parser.add_argument("--plot", help="write a figure like the paper's Figure 2 (PNG)")
    parser.add_argument("--trajectories", metavar="FILE",
                        help="write the states, inputs and violations as JSON "
                        "(docs/trajectories.md; certify report --simulation reads it)")
    parser.add_argument("--json", action="store_true", help="print the monitor's counts as JSON")


def load_controllers(directory):
    """Read a store's controllers (or every ``*.json`` of a directory), by node.

    A store's file is read and hash-checked once, whatever the number of
    nodes it serves (`certify.synthesis.store`).
    """
    from dataclasses import replace

    from certify.check.controller import MAX_BYTES, read_controller
    from certify.synthesis.controller_file import read_local
    from certify.synthesis.safety import LocalController
    from certify.synthesis.store import entries, read_entry

    directory = Path(directory)
    if not directory.is_dir():
        raise DesignError("not a directory of controllers", file=str(directory),
                          fix="pass the --out directory of certify synthesize")
    found, store = entries(directory, MAX_CONTROLLERS)
    if store is None:
        return {(c := read_local(e.path)).node: c for e in found}
    out, read = {}, {}
    for e in found:
        if not e.path.is_file():
            gone = sorted(n for n, v in store.nodes.items() if v["file"] == e.path.name)
            raise DesignError("a controller file the store's manifest lists is missing, so "
                              "these nodes have no controller", file=str(e.path),
                              key="--controllers", value=gone[:8],
                              fix="synthesize the store again")
        if e.path not in read:
            read[e.path] = LocalController.from_check(read_controller(
                read_entry(e, MAX_BYTES), str(e.path)))
        out[e.node] = replace(read[e.path], node=e.node)
    return out


def run(args):
    """Simulate, print the monitor's counts, and plot; return the exit code."""
    from certify.progress import shown
    from certify.simulation import plot_run, simulate, write_trajectories
    from certify.spec import load_spec
    from certify.synthesis.payload import read_payload
    from certify.spec import normalize

    network = load_spec(args.spec)
    payload, sha = read_payload(args.cert)
    if normalize(network) != payload["network"]:
        raise DesignError("the spec is not the network the certificate was made for",
                          file=args.spec)
    controllers = load_controllers(args.controllers)
    stale = sorted(n for n, c in controllers.items() if c.payload_sha256 not in (None, "", sha))
    if stale:
        print(f"warning: controllers for {', '.join(stale)} were synthesized for another "
              "certificate", file=sys.stderr)
    work = args.cells * len(network.subnetworks) * args.steps
    result = simulate(network, controllers, args.cells, args.steps, args.seed,
                      progress=work > 200_000 and shown(args.json))
    if args.plot:
        plot_run(result, args.plot)
    if args.trajectories:
        write_trajectories(result, network.quotient(), args.trajectories, sha, args.seed)
    report = {"violations": result.violations, "domain_exits": result.domain_exits,
              "cells": len(result.truncation.cells), "steps": args.steps, "seed": args.seed,
              "free_neighbours": sum(1 for srcs in result.truncation.sources
                                     for kind, _ in srcs if kind == "free"),
              "plot": args.plot, "trajectories": args.trajectories}
    if args.json:
        print(json.dumps(report))
    else:
        print(f"{report['cells']} cells, {args.steps} steps: {result.violations} safety "
              f"violations, {result.domain_exits} exits from a controller's domain"
              + (f"; figure in {args.plot}" if args.plot else ""))
    return 0 if result.violations == 0 else 1

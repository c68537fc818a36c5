"""``certify export``: a checked controller as C, CSV or NPZ.

``certify export CONTROLLER --cert CERT --pub PUB --format c|csv|npz
[--prefix NAME] [--cell SUBNET:INDEX] -o OUT`` first runs the kernel: the
certificate must verify and the controller must pass ``certify
check-controller`` for its node, else nothing is written (exit 1). For a
directory of controllers it writes ``OUT/<node>.h`` (or .csv, .npz) per
node and, with ``--cells N``, ``OUT/cell_map.csv`` mapping each cell of
the truncation to its node and file (``docs/export.md``).
"""

from __future__ import annotations

import csv
import sys
from dataclasses import replace
from pathlib import Path

from certify.check.network import node_name

__all__ = ["add_arguments", "run"]

_SUFFIX = {"c": ".h", "csv": ".csv", "npz": ".npz"}


def add_arguments(parser):
    """Declare the options of ``certify export``."""
    parser.add_argument("controller", help="a controller file (.json or SCOTS .scs) or a "
                        "directory of them (certify synthesize --out)")
    parser.add_argument("--cert", required=True, help="the certificate it was checked for")
    parser.add_argument("--pub", required=True, help="the signer's Ed25519 public key (PEM)")
    parser.add_argument("--data", metavar="DIR",
                        help="the directory of the network's CSV tables (default: the "
                        "certificate's directory)")
    parser.add_argument("--format", choices=sorted(_SUFFIX), required=True,
                        help="c: one C99 header; csv: one row per winning cell; npz: numpy")
    parser.add_argument("--prefix", help="C names: PREFIX_controller, PREFIX_DIM, "
                        "PREFIX_INPUTS (default certify; per node PREFIX_<node> for a directory)")
    parser.add_argument("--cell", help="the cell the controller is for, e.g. G1:3 "
                        "(required for a SCOTS file)")
    parser.add_argument("--cells", type=int, help="with a directory: also write cell_map.csv "
                        "for the truncation to N cells per sub-network")
    parser.add_argument("-o", "--output", required=True, help="the file (or directory) to write")


def _fail(message):
    print(f"certify export: refused: {message}", file=sys.stderr)
    return 1


def run(args):
    """Check, then export; return the exit code."""
    from certify import __version__
    from certify.check.controller import MAX_BYTES, check_controller, read_controller
    from certify import explain
    from certify.check.errors import FormatError
    from certify.check.verify import check_files, read_file
    from certify.explain import detail
    from certify.export import c_header, c_name, csv_text, write_npz
    from certify.progress import bar
    from certify.synthesis.controller_file import file_name
    from certify.synthesis.payload import node_parameters
    from certify.synthesis.safety import LocalController

    if args.prefix is not None and (not args.prefix.isidentifier() or not args.prefix.isascii()):
        raise FormatError("not a C identifier", key="--prefix", value=args.prefix,
                          fix="use letters, digits and _, not starting with a digit")
    verdict = check_files(args.cert, args.pub, args.data)   # names the key or the certificate
    if not verdict.valid:
        why = list(verdict.problems) + [f"{o.id}: {detail(o, verdict.quotient)}" for o in verdict.failed]
        return _fail(f"the certificate {args.cert} does not verify: " + "; ".join(why[:3]))
    network = verdict.network
    quotient = network.quotient()
    source = Path(args.controller)
    many = source.is_dir()
    from certify.synthesis.store import Entry, entries, read_entry

    found, store = entries(source, 1 << 20) if many else ([Entry(None, source)], None)
    if many and not found:
        raise FormatError("no *.json controllers in the directory", file=str(source))
    if many and args.cell:
        raise FormatError("--cell is for one controller file, not a directory", key="--cell")
    checked = []
    for entry in bar(found, desc="check", unit="node", quiet=not many):
        path = entry.path
        ctrl = read_controller(read_entry(entry, MAX_BYTES), str(path))
        if entry.node is not None and ctrl.node == store.files[path.name].get("node"):
            ctrl = replace(ctrl, node=entry.node)    # a store's file serves many nodes
        node = node_name(network.node_key(args.cell)) if args.cell else ctrl.node
        if node is None:
            raise FormatError("a SCOTS file names no node", file=str(path), key="--cell",
                              fix="give --cell SUBNET:INDEX (e.g. --cell G1:3)")
        result = check_controller(network, node, node_parameters(verdict), ctrl, quotient)
        if not result.safe:
            return _fail(f"{path} fails certify check-controller for {node}: "
                         f"{explain.offence(result.offence)}; nothing was written")
        checked.append((node, LocalController.from_check(ctrl, node)))
    out = Path(args.output)
    if many:
        out.mkdir(parents=True, exist_ok=True)
    written = {}
    base = args.prefix or "certify"
    for node, ctrl in checked:
        cls = quotient.nodes[node].cls
        prefix = f"{base}_{c_name(node)}" if many else base
        target = out / file_name(node, _SUFFIX[args.format]) if many else out
        meta = dict(node=node, payload_sha256=verdict.payload_sha256, version=__version__,
                    states=cls.states, inputs=cls.inputs)
        try:
            if args.format == "c":
                target.write_text(c_header(ctrl, prefix, **meta))
            elif args.format == "csv":
                target.write_text(csv_text(ctrl, cls.states, cls.inputs))
            else:
                write_npz(ctrl, target, **meta)
                if not many and target.suffix != ".npz":
                    Path(str(target) + ".npz").replace(target)   # numpy appends .npz
        except OSError as err:
            raise FormatError(f"cannot write: {err.strerror}", file=str(target)) from None
        written[node] = (target, prefix)
    if args.cells:
        if not many:
            raise FormatError("--cells needs a directory of controllers", key="--cells")
        from certify.simulation import truncate

        trunc = truncate(network, args.cells)
        with open(out / "cell_map.csv", "w", newline="") as fh:
            w = csv.writer(fh, lineterminator="\n")
            w.writerow(["cell", "node", "file", "prefix"])
            for label, node in zip(trunc.cells, trunc.node):
                target, prefix = written.get(node, (None, ""))
                w.writerow([label, node, target.name if target else "", prefix])
    for node, (target, prefix) in written.items():
        print(f"{node}: checked SAFE for {verdict.payload_sha256[:16]}...; wrote {target}"
              + (f" ({prefix}_controller)" if args.format == "c" else ""))
    if args.cells:
        print(f"wrote {out / 'cell_map.csv'} ({len(trunc.cells)} cells)")
    return 0

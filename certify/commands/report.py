"""``certify report CERT --pub PUB``: what was proven, as one HTML page.

``certify report CERT --pub PUB [--controllers DIR] [--simulation FILE]
[-o report.html] [--format html|tex]`` runs the kernel on the
certificate (and on every controller of DIR) and writes a self-contained
report (``docs/report.md``). Exit 0 for a VALID certificate, 1 for an
INVALID one (the report is still written and says why), 2 when an input
cannot be read.
"""

from __future__ import annotations

import sys
from pathlib import Path

__all__ = ["add_arguments", "run", "gather"]



def add_arguments(parser):
    """Declare the options of ``certify report``."""
    parser.add_argument("cert", help="the certificate (a DSSE envelope)")
    parser.add_argument("--pub", required=True, help="the signer's Ed25519 public key (PEM)")
    parser.add_argument("--data", metavar="DIR",
                        help="the directory of the network's CSV tables (default: the "
                        "certificate's directory)")
    parser.add_argument("--controllers", metavar="DIR",
                        help="a directory of controllers (certify synthesize --out)")
    parser.add_argument("--simulation", metavar="FILE",
                        help="a trajectory file (certify simulate --trajectories FILE)")
    parser.add_argument("--format", choices=["html", "tex"], default="html",
                        help="html (default) or tex: the parameter table and obligation "
                        "summary as LaTeX")
    parser.add_argument("-o", "--output", help="where to write (default report.html / .tex)")


def gather(cert, pub, controllers=None, simulation=None, progress=False, data=None):
    """Run the kernel and read the inputs of a report.

    Returns
    -------
    certify.report.ReportInput

    Raises
    ------
    CertifyError
        If the certificate, key, a controller or the simulation cannot be read.
    """
    from certify import __version__
    from certify.check.controller import MAX_BYTES, check_controller, read_controller
    from certify import explain
    from certify.check.envelope import load_public_key
    from certify.signing import keyid
    from certify.check.verify import MAX_KEY_BYTES, check_files, read_file
    from certify.progress import bar
    from certify.report import ReportInput, read_trajectories
    from certify.synthesis.payload import node_parameters
    from certify.synthesis.safety import LocalController

    verdict = check_files(cert, pub, data)   # names the key or the certificate
    pem = read_file(pub, MAX_KEY_BYTES)
    kid = keyid(load_public_key(pem))
    quotient = network = None
    if verdict.payload is not None:
        network = verdict.network
        quotient = network.quotient()
    ctrls, checks = {}, {}
    if controllers:
        directory = Path(controllers)
        if not directory.is_dir():
            from certify.check.errors import FormatError
            raise FormatError("not a directory of controllers", file=str(directory),
                              fix="pass the --out directory of certify synthesize")
        from dataclasses import replace

        from certify.synthesis.store import entries, read_entry

        found, store = entries(directory, 1 << 20)
        parsed = {}
        for entry in bar(found, desc="check controllers", unit="node", quiet=not progress):
            if entry.path not in parsed:
                parsed[entry.path] = read_controller(read_entry(entry, MAX_BYTES), str(entry.path))
            ctrl = parsed[entry.path]
            if entry.node is not None and ctrl.node == store.files[entry.path.name].get("node"):
                ctrl = replace(ctrl, node=entry.node)    # a store's file serves many nodes
            if ctrl.node is None:
                continue
            ctrls[ctrl.node] = LocalController.from_check(ctrl)
            if verdict.valid and network is not None:
                result = check_controller(network, ctrl.node, node_parameters(verdict), ctrl,
                                          quotient)
                checks[ctrl.node] = (result.safe, (
                    f"{result.cells} winning cells, {result.pairs} (cell, input) pairs "
                    "exactly invariant" if result.safe else explain.offence(result.offence)))
            else:
                checks[ctrl.node] = (False, "not checked: the certificate is not valid")
    sim = read_trajectories(simulation) if simulation else None
    return ReportInput(str(cert), verdict, kid, quotient, ctrls, checks, sim, __version__)


def run(args):
    """Check, render and write the report; return the exit code."""
    from certify.progress import bar, shown
    from certify.report import SECTIONS, render_html, render_tex

    inp = gather(args.cert, args.pub, args.controllers, args.simulation, progress=shown(),
                 data=args.data)
    out = Path(args.output or ("report.tex" if args.format == "tex" else "report.html"))
    if args.format == "tex":
        text = render_tex(inp)
    else:
        with bar(total=len(SECTIONS), desc="report", unit="section") as b:
            text = render_html(inp, progress=lambda name: b.update(1))
    try:
        out.write_text(text, encoding="utf-8")
    except OSError as err:
        from certify.check.errors import FormatError
        raise FormatError(f"cannot write: {err.strerror}", file=str(out)) from None
    word = "VALID" if inp.verdict.valid else "INVALID"
    bad = [n for n, (ok, _) in inp.checks.items() if not ok]
    print(f"{word}: {args.cert} (payload sha256 {inp.verdict.payload_sha256[:16]}..., keyid "
          f"{inp.keyid[:16]}...); "
          + (f"{len(inp.checks)} controllers checked, {len(bad)} unsafe; " if inp.checks else "")
          + f"wrote {out} ({out.stat().st_size} bytes)")
    if bad:
        print(f"warning: unsafe controllers: {', '.join(sorted(bad))}", file=sys.stderr)
    return 0 if inp.verdict.valid else 1

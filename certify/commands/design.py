"""``certify design``: exact parameters for a network spec.

Prints a table per class (ϖ_i, ϑ_i, largest η^x, chosen η^x, η^u) and ε,
or with ``--json`` the certificate payload; with ``--key`` and ``-o``
writes the signed certificate.
"""

from __future__ import annotations

import gc
import json
import os
import sys

from certify.check.errors import CertifyError
from certify.errors import DesignError
from certify.check.rational import read_rational

__all__ = ["add_arguments", "run"]


def _rational(args, option):
    """Read an option's exact number; a bad one is bad input (exit 2)."""
    text = getattr(args, option.lstrip("-").replace("-", "_"))
    if text is None:
        return None
    try:
        return read_rational(text, decimals=True, error=CertifyError)
    except CertifyError as err:
        raise err.in_file(f"argument {option}") from None


def _jobs(text):
    import argparse

    if not text.isdigit() or not 1 <= int(text) <= 64:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number of processes from 1 to 64")
    return int(text)


def _usage(message, option, fix):
    return CertifyError(message, file=f"argument {option}", fix=fix)


def add_arguments(parser):
    """Declare the options of ``certify design``."""
    parser.add_argument("spec", help="the network spec (TOML)")
    parser.add_argument("--precision", type=str,
                        help="the desired precision ϖ, e.g. 4/5 (decimals are exact)")
    parser.add_argument("--eta-x", type=str, help="a state grid η^x to check against (19)")
    parser.add_argument("--eta-u", type=str,
                        help="input quantization η^u for classes with continuous input sets")
    parser.add_argument("--cells", type=int,
                        help="design the finite network of N cells per sub-network (with -o, "
                        "its spec is written beside the certificate as STEM.network.toml)")
    parser.add_argument("--method", choices=["dense", "sparse"],
                        help="small-gain search: dense (exact r(Γ), cubic) or sparse "
                        "(near-linear); default: sparse above 50 quotient nodes")
    parser.add_argument("--optimize", choices=["precision", "grid"],
                        help="optimal class-uniform design by LP instead of Algorithm 1")
    parser.add_argument("--cost", choices=["min-eta", "cells"], default="min-eta",
                        help="with --optimize grid: maximize the smallest η^x (default) or "
                        "minimize the abstract cells per period")
    parser.add_argument("--allow-unverified", action="store_true",
                        help="sign even if the checker cannot decide an obligation "
                        "(certify check then needs --allow-unverified too)")
    parser.add_argument("--jobs", type=_jobs, metavar="N",
                        help="processes for a network with CSV tables: the search and the "
                        "self-check run side by side, the check in N parts (default: the "
                        "machine's cores, at most 4; 1: all in this process)")
    parser.add_argument("--json", action="store_true", help="print the payload as JSON")
    parser.add_argument("--key", help="sign with this private key (certify keygen)")
    parser.add_argument("-o", "--output", help="write the signed certificate here")


def build_payload(args):
    """Return the payload that the options describe.

    A network with CSV tables gets its parameters table, written beside
    ``-o`` as ``<stem>.parameters.csv`` (without ``-o``, to a temporary
    directory for the self-check only). Its search and self-check run
    side by side in processes of their own (`certify.beside`), unless
    ``--jobs 1``.
    """
    import tempfile
    from pathlib import Path

    from certify import beside
    from certify.check.errors import CertifyError
    from certify.spec import load_spec

    on = gc.isenabled()
    gc.disable()   # as the kernel's check: 10^6 nodes' acyclic objects, a collector pass per burst
    allow = getattr(args, "allow_unverified", False)
    try:
        with tempfile.TemporaryDirectory() as tmp:
            out = Path(args.output) if args.output else Path(tmp, Path(args.spec).stem)
            if (jobs := beside.wanted(args)) > 1:
                payload, bad, problems, _ = beside.design(args, out, jobs)
                _refuse(bad, problems, allow, lambda: load_spec(args.spec))   # failures only
                return payload
            payload, network = build_tabled(args, out)
            _as_check_would(payload, allow, Path(args.spec).parent, out.parent, network)
        return payload
    except CertifyError as err:
        raise err.in_file(args.spec)
    finally:
        if on:
            gc.enable()


def build_tabled(args, out, loaded=None):
    """Return the payload and network of `_build`, a table network's numbers moved out.

    The parameters table is written beside `out` as ``<stem>.parameters.csv``
    (`certify.certificate.tabulate`); `loaded` sees the network first.
    """
    from certify.certificate import tabulate

    payload, network = _build(args, loaded)
    payload, table = tabulate(payload, network, out.stem + ".parameters.csv")
    if table is not None:
        _write(out.with_name(out.stem + ".parameters.csv"), table)
    return payload, network


def _write(path, data):
    try:
        path.write_bytes(data)
    except OSError as err:
        raise CertifyError(f"cannot write {path.name}: {err.strerror}",
                           file=str(path)) from None


def _as_check_would(payload, allow_unverified, data=None, beside=None, network=None):
    """Refuse a payload that ``certify check`` would refuse, in its words."""
    from certify.check.verify import check_payload

    obs, problems = check_payload(payload, data, beside)
    _refuse(obs, problems, allow_unverified, None if network is None else lambda: network)


def _refuse(obs, problems, allow_unverified, network=None):
    """Refuse a design whose obligations `obs` or `problems` ``certify check`` would refuse.

    `network`, if given, returns the searched network, to name a failing
    table row's gains.
    """
    from certify.explain import detail, subject
    from certify.parameters.gains import explain_refusal

    bad = [o for o in obs if o.holds is False or (o.holds is None and not allow_unverified)]
    if network is not None and not problems and bad and bad[0].holds is False:
        net = network()
        explain_refusal(net, net.quotient(), bad[0])   # a table row's gains, by name
    if problems:
        raise DesignError("certify check would refuse this design: " + problems[0])
    if bad:   # the obligation's id (as certify check lists it) and its equation, as fields
        ob = bad[0]
        word = "fails" if ob.holds is False else "is unverified"
        raise DesignError(f"certify check would refuse this design: its obligation {word} for "
                          f"{subject(ob)}: {detail(ob)}", key=ob.id, equation=ob.equation,
                          fix="--allow-unverified signs what certify cannot decide"
                          if ob.holds is None else None)


def _build(args, loaded=None):
    """Return the payload and the network of a design; `loaded` sees the network first."""
    from certify import certificate
    from certify.spec import load_spec

    network = load_spec(args.spec)
    if loaded is not None:
        loaded(network)
    precision, eta_x, eta_u = (_rational(args, o) for o in ("--precision", "--eta-x", "--eta-u"))
    if args.optimize is None:
        if precision is None:
            raise _usage("--precision is required", "--precision",
                         "give the desired ϖ, e.g. --precision 4/5")
        # build_payload runs the kernel's whole check before signing (`_as_check_would`).
        return certificate.algorithm1(network, precision, eta_x, eta_u, args.cells,
                                      getattr(args, "method", None), self_check=False), network

    if args.optimize == "precision" and eta_x is None:
        raise _usage("--optimize precision needs --eta-x", "--eta-x",
                     "give the grid, e.g. --eta-x 1/10")
    if args.optimize == "grid" and precision is None:
        raise _usage("--optimize grid needs --precision", "--precision",
                     "give the desired ϖ, e.g. --precision 4/5")
    return certificate.optimal(network, args.optimize, precision=precision, eta_x=eta_x,
                               eta_u=eta_u, cost=args.cost, cells=args.cells), network


def _table(payload):
    rows = [("node", "ϖ_i", "ϑ_i", "largest η^x (19)", "η^x", "η^u")]
    for name, c in payload["parameters"].items():
        rows.append((name, c["varpi"], c["vartheta"], c["eta_x_max"], c["eta_x"], c["eta_u"]))
    widths = [max(len(r[k]) for r in rows) for k in range(len(rows[0]))]
    lines = ["  ".join(v.ljust(wd) for v, wd in zip(r, widths)) for r in rows]
    lines.insert(1, "  ".join("-" * wd for wd in widths))
    lines.append("")
    for sg in payload["small_gain"]:
        sigma = sorted(set(sg["sigma"].values()))
        lines.append(f"SCC {{{', '.join(sg['scc'])}}}: λ = {sg['lambda']}, "
                     f"σ in {{{', '.join(sigma)}}}  (26)")
    lines.append(f"precision ϖ = {payload['precision']}, guaranteed output mismatch "
                 f"ε = α̲⁻¹(ϖ) = {payload['epsilon']}  (8)")
    info = payload.get("design", {})
    if info.get("method") == "optimal":
        lines.append(f"optimal among class-uniform parameters: {info.get('summary', '')}")
        if "algorithm1" in info:
            lines.append(f"Algorithm 1 for comparison: {json.dumps(info['algorithm1'])}")
    for cls, chosen in sorted(info.get("lyapunov", {}).items()):
        lines.append(f"class {cls}: V = {chosen['kind']} (lyapunov auto) -- {chosen['reason']}")
    for note in info.get("claims", []):
        lines.append(f"note: {note}")
    return "\n".join(lines)


def run(args):
    """Run ``certify design``."""
    if (args.key or args.output) and not (args.key and args.output):
        raise _usage("signing needs both --key and -o", "--key" if args.output else "-o",
                     "e.g. --key keys/certify.key -o case.cert")
    if args.output and os.path.isdir(args.output):     # found out before designing
        raise _usage(f"{args.output} is a directory", "-o", "name the certificate file to "
                     "write, e.g. -o case.cert")
    payload = build_payload(args)
    spec = None
    if args.output and args.cells is not None:   # simulate needs the network that was designed
        from pathlib import Path

        from certify.spec import to_toml
        spec = Path(args.output).with_name(Path(args.output).stem + ".network.toml")
        _write(spec, to_toml(payload["network"], (
            f"The finite network of {args.spec} truncated to {args.cells} cells per "
            f"sub-network,\nwritten by certify design --cells {args.cells}: the network "
            f"{args.output} certifies.\nCell n of sub-network G is the node G_n; a cell "
            "beyond the cut that a kept cell reads\nis a free node of class <class>_free "
            "(anywhere in its safe set).")).encode())
    if args.key:
        from certify.signing import sign_payload

        envelope = sign_payload(payload, args.key)
        try:
            with open(args.output, "wb") as fh:
                fh.write(envelope)
        except OSError as err:
            raise CertifyError(f"cannot write the certificate: {err.strerror}",
                               file=args.output) from None
    if args.json:
        json.dump(payload, sys.stdout, indent=2, ensure_ascii=False)
        print()
    else:
        print(_table(payload))
        if args.output:
            print(f"signed certificate written to {args.output}")
        if spec is not None:
            print(f"the truncated network it certifies: {spec} (certify simulate {spec} "
                  f"--cert {args.output} ...)")
        if args.output and "parameters_table" in payload:
            where = os.path.dirname(os.path.abspath(args.output))
            data = os.path.dirname(os.path.abspath(args.spec))
            print(f"its per-node parameters: {os.path.join(where, payload['parameters_table']['path'])}"
                  + ("" if where == data else f"; the network's tables are in {data}: "
                     f"certify check {args.output} --pub PUB --data {data}"))
    return 0

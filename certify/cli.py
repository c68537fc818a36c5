"""The ``certify`` command line, with lazy imports per command.

Each command lives in its own module that defines ``add_arguments(parser)``
and ``run(args) -> int``. Only the module of the command being run is
imported, so ``certify check`` never loads the search stack.
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys

__all__ = ["main", "console", "COMMANDS", "READ_ONLY"]

COMMANDS = {
    "design": ("certify.commands.design", "design exact parameters for a network spec"),
    "keygen": ("certify.commands.keygen", "write an Ed25519 key pair"),
    "check": ("certify.commands.check", "check a signed certificate (trusted, exact)"),
    "show": ("certify.commands.show", "print a certificate for a human, without checking it"),
    "synthesize": ("certify.commands.synthesize", "build local symbolic models and safety controllers"),
    "check-controller": ("certify.commands.check_controller",
                         "check a controller (or a directory of them) against a certificate"),
    "simulate": ("certify.commands.simulate", "simulate the closed loop and plot it"),
    "report": ("certify.commands.report", "write a self-contained HTML report of a certificate"),
    "export": ("certify.commands.export", "export a checked controller as C, CSV or NPZ"),
}


def _usage():
    lines = ["usage: certify COMMAND [options]  |  certify --version", "", "commands:"]
    lines += [f"  {name:<17} {help_}" for name, (_, help_) in COMMANDS.items()]
    return "\n".join(lines)


def main(argv=None):
    """Run one command and return its exit code."""
    argv = sys.argv[1:] if argv is None else list(argv)
    if argv[:1] in (["--version"], ["-V"]):
        from certify import __version__
        print(f"certify {__version__}")
        return 0
    if not argv or argv[0] in ("-h", "--help"):
        print(_usage())
        return 0 if argv else 2
    name, rest = argv[0], argv[1:]
    if name not in COMMANDS:
        print(f"certify: unknown command {name!r}\n\n{_usage()}", file=sys.stderr)
        return 2
    module = importlib.import_module(COMMANDS[name][0])
    parser = argparse.ArgumentParser(prog=f"certify {name}", description=COMMANDS[name][1])
    module.add_arguments(parser)
    args = parser.parse_args(rest)
    if name == "check-controller" and os.path.isdir(args.controller):
        module = importlib.import_module("certify.commands.check_controllers")  # a directory
    from certify.check.errors import CertifyError
    try:
        return module.run(args)
    except CertifyError as err:
        print(f"certify {name}: error: {err}", file=sys.stderr)
        return err.exit_code
    except BrokenPipeError:   # e.g. piped into head
        sys.stderr.close()
        return 0
    except KeyboardInterrupt:
        return 130
    except Exception as err:  # a bug: say so plainly, keep the trace for developers
        if os.environ.get("CERTIFY_DEBUG"):
            raise
        print(f"certify {name}: internal error ({type(err).__name__}: {err}); "
              "rerun with CERTIFY_DEBUG=1 and report it", file=sys.stderr)
        return 3


READ_ONLY = ("check",)   # commands that write nothing and start nothing (no Dask, no files)


def console(argv=None, end=os._exit):
    """Run the ``certify`` command; a read-only one then ends without freeing its heap.

    A check of 10^6 rooms leaves tens of millions of objects (its verdict
    keeps the network, quotient and parameters); freeing them one by one
    takes seconds and decides nothing. The standard streams are flushed
    first. Other commands return their code to ``sys.exit`` as usual, so
    that clusters and files close.
    """
    argv = sys.argv[1:] if argv is None else list(argv)
    code = main(argv)
    if argv[:1] and argv[0] in READ_ONLY:
        for stream in (sys.stdout, sys.stderr):
            try:
                stream.flush()
            except (OSError, ValueError):   # closed, or a broken pipe: nothing more to say
                pass
        end(code)
    return code

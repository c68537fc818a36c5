"""``certify keygen DIR``: write an Ed25519 key pair for signing."""

from __future__ import annotations

__all__ = ["add_arguments", "run"]


def add_arguments(parser):
    """Declare the arguments of ``certify keygen``."""
    parser.add_argument("dir", help="directory for certify.key (0600) and certify.pub")


def run(args):
    """Write the key pair, refusing to overwrite; return the exit code."""
    from certify.signing import keygen

    key, pub = keygen(args.dir)
    print(f"wrote {key} (private, mode 0600: keep it secret)")
    print(f"wrote {pub} (public: publish it next to your certificates)")
    return 0

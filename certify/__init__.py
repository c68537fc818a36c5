"""certify: exact, signed designs of compositional symbolic controllers.

The package has two worlds. ``certify.check`` is the trusted checker: it
imports only the standard library and ``cryptography`` and recomputes
every inequality in exact rationals. Everything else (spec reading with
sympy, the LP solves, Algorithm 1, abstractions, simulation) is search:
it may be clever and may be wrong, because the checker has the last word.
"""

from importlib import metadata as _metadata

try:
    __version__ = _metadata.version("certify")
except _metadata.PackageNotFoundError:   # run from a source tree that was never installed
    __version__ = "0+unknown"

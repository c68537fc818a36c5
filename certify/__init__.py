"""certify: exact, signed designs of compositional symbolic controllers.

The package has two worlds. ``certify.check`` is the trusted checker: it
imports only the standard library and ``cryptography`` and recomputes
every inequality in exact rationals. Everything else (spec reading with
sympy, the LP solves, Algorithm 1, abstractions, simulation) is search:
it may be clever and may be wrong, because the checker has the last word.

The public API (``docs/api.md``) is the pipeline's stages as functions:
`load_spec`, `design`, `optimize`, `sign`, `check_certificate`,
`synthesize`, `check_controller` and `simulate`, with the error classes.
Importing ``certify`` loads none of the numerical stack; each function
imports what its stage needs when it is called.
"""

from certify.api import (check_certificate, check_controller, design, exact,
                         load_spec, optimize, sign, simulate, synthesize)
from certify.check.errors import CertifyError, FormatError, SpecError
from certify.errors import DesignError

__version__ = "0.1.0"

__all__ = ["load_spec", "design", "optimize", "sign", "check_certificate",
           "synthesize", "check_controller", "simulate", "exact",
           "CertifyError", "SpecError", "FormatError", "DesignError", "__version__"]

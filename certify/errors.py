"""The search side's own error: a design that does not exist.

The kernel (`certify.check.errors`) defines the errors of reading and
checking; `DesignError` is raised only by design, synthesis and
simulation, so it lives here, on the search side.
"""

from __future__ import annotations

from .check.errors import CertifyError

__all__ = ["DesignError"]


class DesignError(CertifyError, ValueError):
    """A network for which a requested design does not exist."""

    exit_code = 1

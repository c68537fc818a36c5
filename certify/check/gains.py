"""Linear gains c·r: the only gains a certificate carries.

A gain is a tree from `certify.check.expr` in the one name ``r``, read
on r ≥ 0. The kernel decides every obligation from the slopes c of gains
whose affine form (`certify.check.expr.affine`, one linear pass, nothing
expanded) is exactly c·r: ``r/2``, ``(r + r)/4``; any other gain is
refused by name, never analysed (``docs/certificate.md``, gain language).
"""

from __future__ import annotations

from dataclasses import dataclass
from fractions import Fraction

from . import expr
from .network import GAIN_NAMES

__all__ = ["Coefficients", "linear", "coefficients"]


@dataclass(frozen=True, slots=True)
class Coefficients:
    """The slopes c of a class's seven gains c·r, (16)–(18).

    In slots: a table of 10^6 rows keeps one per row (with a ``__dict__``
    each, about 250 MB more).
    """

    psi_lower: Fraction
    psi_upper: Fraction
    kappa: Fraction
    rho_w: Fraction
    rho_u: Fraction
    gamma_hat: Fraction
    ell: Fraction

    @property
    def alpha_inv(self):
        """Return c with α̲⁻¹(v) = c·v, α̲ = ψ̲ ∘ ℓ⁻¹ (needs ψ̲ > 0)."""
        return self.ell / self.psi_lower


def linear(tree):
    """Return c if a gain is exactly c·r, else None."""
    a = expr.affine(tree, ("r",))
    return a[0]["r"] if a is not None and a[1] == 0 else None


def coefficients(cls):
    """Return a class's `Coefficients`, or the first gain not c·r.

    Returns
    -------
    (Coefficients or None, str or None)
    """
    c = {g: linear(cls.gains[g]) for g in GAIN_NAMES}
    bad = [g for g in GAIN_NAMES if c[g] is None]
    return (None, bad[0]) if bad else (Coefficients(**c), None)

"""Print κ per kind of V for the platoon's classes, as JSON.

Usage: ``python examples/platoon/kappa.py`` from the repository root.

- ``inf_norm``: κ = ‖A‖∞ (largest row sum of |A|), exact.
- ``weighted_inf_norm``: the best κ over all weights is the Perron value
  of |A| (every weighted ∞-norm of A is at least it, by Collatz–Wielandt,
  and weights from the Perron vector attain it); printed as a float.
  ``perron_above_1`` decides it exactly: a 2 × 2 nonnegative matrix has
  real eigenvalues, and its Perron value exceeds 1 iff its characteristic
  polynomial is negative at 1 (1 lies between them) or its trace exceeds
  2 (both lie above 1).
- ``quadratic``: the κ the spec's P proves (the kernel's exact LDLᵀ,
  ``certify.check.quadratic.prove``), next to the spectral radius of A,
  the infimum over every P.

It also prints the gain (22) of the chain's edge, ρ_w ℓ / (ψ̲ (1 − κ)),
and the largest η^x that (19) allows at ϖ = 1/2 with ϑ = α̲⁻¹(ϖ), φ = 0,
η^u = 0 (the inputs are a finite set).
"""

from __future__ import annotations

import json
import tomllib
from fractions import Fraction
from pathlib import Path

import numpy as np

from certify.check.gains import coefficients
from certify.check.network import load_network
from certify.check.quadratic import prove
from certify.matrices import expand
from certify.parameters.quadratic import affine_matrices

SPEC = Path(__file__).with_name("network.toml")


def load(path=SPEC):
    """Return (network with V read as inf_norm, {class: P}) of a spec.

    The quadratic ``lyapunov`` tables are taken out, so the spec loads on
    a checker that does not read them yet; P is returned beside it.
    """
    data = expand(tomllib.loads(Path(path).read_text(), parse_float=str), file=str(path))
    Ps = {}
    for name, raw in data["classes"].items():
        lyap = raw["lyapunov"]
        if isinstance(lyap, dict) and lyap.get("kind") == "quadratic":
            Ps[name] = tuple(tuple(Fraction(x) for x in row) for row in lyap["P"])
            raw["lyapunov"] = "inf_norm"
    return load_network(data, file=str(path)), Ps


def figures(path=SPEC):
    """Return κ per kind, the edge gain and η^x per class."""
    network, Ps = load(path)
    out = {}
    for name, cls in network.classes.items():
        (A, *_), _ = affine_matrices(cls)
        absA = [[abs(x) for x in r] for r in A]
        t = absA[0][0] + absA[1][1]
        char1 = 1 - t + absA[0][0] * absA[1][1] - absA[0][1] * absA[1][0]
        c, _ = coefficients(cls)
        obs = prove(cls, Ps[name], c)
        gamma = c.rho_w * c.ell / (c.psi_lower * (1 - c.kappa))
        vp = Fraction(1, 2)
        eta = ((1 - c.kappa) * vp - c.rho_w * c.ell / c.psi_lower * vp) / c.gamma_hat
        out[name] = {
            "inf_norm": str(max(sum(r) for r in absA)),
            "weighted_inf_norm": float(max(abs(np.linalg.eigvals(np.array(absA, float))))),
            "perron_above_1": bool(char1 < 0 or t > 2),
            "quadratic": str(c.kappa), "quadratic_float": float(c.kappa),
            "quadratic_proven": all(o.holds for o in obs),
            "spectral_radius": float(max(abs(np.linalg.eigvals(np.array(A, float))))),
            "edge_gain_22": float(gamma),
            "eta_x_max_at_varpi_1/2": float(eta),
        }
    return out


if __name__ == "__main__":
    print(json.dumps(figures(), indent=1))

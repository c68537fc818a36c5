"""Derive a quadratic V = ‖x − x′‖_P and its seven gains.

Search side (floats, cvxpy): the kernel's `certify.check.quadratic.prove`
decides. For x⁺ = Ax + Bu + Ew + e, the best κ over all P is the
spectral radius of A (not attained when A is defective), so a bisection
on κ with the SDP feasibility problem AᵀPA ⪯ κ²P, I ⪯ P ⪯ 10⁶·I finds
κ* ≈ ρ(A). Near κ* the feasible P are badly conditioned, so P is taken
with a margin, at κ* + 0.5 % of 1 − κ*, as the best-conditioned feasible
P there (P ⪯ tI, t minimal), and rounded to four decimals. Rounding cannot
make the result unsound: every gain is then computed exactly for the
rounded P (the smallest κ it admits, rounded up; ψ̲ from its smallest
eigenvalue, rounded down) and confirmed by the kernel's prover.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from fractions import Fraction
from math import isqrt

import numpy as np

from ..check import expr
from ..check.gains import Coefficients
from ..check.network import GAIN_NAMES
from ..check.quadratic import MAX_DIM, prove, psd, vertex_max

__all__ = ["QuadraticResult", "derive", "gains_for", "affine_matrices"]

MARGIN = Fraction(1, 200)      # of 1 − κ*, before rounding
DIGITS = 4                     # decimals of P's entries
GAIN_DIGITS = 6                # decimals of the gains
P_MAX = 1e6                    # I ⪯ P ⪯ P_MAX·I keeps the SDPs bounded


@dataclass(frozen=True)
class QuadraticResult:
    """A quadratic V for one class, or why there is none."""

    P: tuple | None
    gains: dict | None
    reason: str | None
    kappa_float: float | None


def affine_matrices(cls):
    """Return (A, B, E, C) as lists of Fraction rows, or a reason.

    Returns
    -------
    (tuple or None, str or None)
    """
    names = cls.states + cls.inputs + cls.internal
    rows = [expr.affine(t, names) for t in cls.dynamics]
    if None in rows:
        return None, "dynamics not affine in (x, u, w)"
    out = [expr.affine(t, cls.states) for t in cls.output_map]
    if None in out:
        return None, "output map not affine in x"

    def pick(forms, cols):
        return [[f[0][n] for n in cols] for f in forms]
    return (pick(rows, cls.states), pick(rows, cls.inputs), pick(rows, cls.internal),
            pick(out, cls.states)), None


def _exact_root(x):
    """Return √x if it is rational, else None."""
    p, q = isqrt(x.numerator), isqrt(x.denominator)
    return Fraction(p, q) if x >= 0 and p * p == x.numerator and q * q == x.denominator else None


def _up(x, digits=GAIN_DIGITS):
    """Return √x if rational, else the least k/10^digits above it."""
    root = _exact_root(x)
    if root is not None:
        return root
    s = 10 ** digits
    m = x * s * s
    r = isqrt(m.numerator // m.denominator)
    while r * r < m:
        r += 1
    return Fraction(r, s)


def _down(x, digits=GAIN_DIGITS):
    """Return √x if rational, else the greatest k/10^digits below it."""
    root = _exact_root(x)
    s = 10 ** digits
    return root if root is not None else Fraction(isqrt(int(x * s * s)), s)


def _simple(value):
    """Return a short rational near a float (a guess to check)."""
    return Fraction(value).limit_denominator(1000)


def _sdp(A, kappa, condition):
    """Return P with AᵀPA ⪯ κ²P, I ⪯ P ⪯ tI, or None.

    t is minimal when `condition` is set: the best-conditioned P.
    """
    import cvxpy as cp

    n = A.shape[0]
    P, t = cp.Variable((n, n), symmetric=True), cp.Variable()
    eye = np.eye(n)
    cons = [P >> eye, kappa * kappa * P - A.T @ P @ A >> 0, P << t * eye, t <= P_MAX]
    prob = cp.Problem(cp.Minimize(t if condition else 0), cons)
    try:
        with warnings.catch_warnings():   # "may be inaccurate": the status says so
            warnings.simplefilter("ignore")
            prob.solve(solver="CLARABEL")
    except cp.error.SolverError:
        return None
    return P.value if prob.status == "optimal" else None


def _kappa_star(A, steps=20, tol=1e-5):
    """Bisect on κ for the least κ with a feasible P (≈ ρ(A)).

    Between ρ(A), which no P beats, and ‖A‖₂, which P = I gives; to
    ``tol``, far below the margin taken after it.
    """
    lo = max(abs(np.linalg.eigvals(A)), default=0.0) if A.size else 0.0
    hi = (np.linalg.norm(A, 2) if A.size else 0.0) + 1e-9
    lo = max(0.0, lo * (1 - 1e-9))
    for _ in range(steps):
        if hi - lo <= tol:
            break
        mid = (lo + hi) / 2
        if _sdp(A, mid, False) is not None:
            hi = mid
        else:
            lo = mid
    return hi


def _kappa_for(P, A):
    """Return the least decimal κ that LDLᵀ proves for P."""
    Pf, Af = np.array(P, float), np.array(A, float)
    est = float(max(np.linalg.eigvals(np.linalg.solve(Pf, Af.T @ Pf @ Af)).real, default=0.0))
    est = max(est, 0.0)   # ≈ κ², the largest eigenvalue of P⁻¹AᵀPA
    AtPA = _gram(P, A)

    def ok(k):
        return psd([[k * k * p - a for p, a in zip(rp, ra)] for rp, ra in zip(P, AtPA)]) is None
    k = _up(Fraction(est))
    if _simple(est ** 0.5) <= k and ok(_simple(est ** 0.5)):
        return _simple(est ** 0.5)   # e.g. 17/30 where P = [[1]]
    step = Fraction(1, 10 ** GAIN_DIGITS)
    for _ in range(100):   # float error costs a few steps at most
        if ok(k):
            return k
        k += step
    return None


def _psi_lower(P):
    lam = max(float(np.linalg.eigvalsh(np.array(P, float)).min()), 0.0)

    def ok(c):
        return psd([[x - (c * c if i == j else 0) for j, x in enumerate(r)]
                    for i, r in enumerate(P)]) is None
    c = _down(Fraction(lam))
    if _simple(lam ** 0.5) >= c and ok(_simple(lam ** 0.5)):
        return _simple(lam ** 0.5)   # e.g. 1 where P = I
    c = _down(Fraction(lam) * Fraction(999_999, 1_000_000))
    while c > 0 and not ok(c):
        c = c * 9 / 10
    return c


def _gram(P, X):
    if not X or not X[0]:
        return []
    n, m = len(X), len(X[0])
    return [[sum(X[r][i] * P[r][s] * X[s][j] for r in range(n) for s in range(n))
             for j in range(m)] for i in range(m)]


def derive(cls, W=None):
    """Find a quadratic V for a class and its proven gains.

    Parameters
    ----------
    cls : certify.check.network.SubsystemClass
    W : tuple of (Fraction, Fraction), optional
        The internal-input box (unused: affine f needs no box).

    Returns
    -------
    QuadraticResult
        ``P`` and ``gains`` (exact, proven by the kernel's prover), or
        ``reason`` why there is no quadratic V, with the best κ found.
    """
    dim = MAX_DIM
    if max(len(cls.states), len(cls.inputs), len(cls.internal)) > dim:
        return QuadraticResult(None, None, f"more than {dim} states, inputs or internal inputs",
                               None)
    mats, why = affine_matrices(cls)
    if why:
        return QuadraticResult(None, None, why, None)
    A = mats[0]
    Af = np.array(A, float)
    kstar = float(_kappa_star(Af))
    if kstar >= 1:
        return QuadraticResult(None, None, f"best kappa {kstar:.4g} >= 1", float(kstar))
    target = kstar + float(MARGIN) * (1 - kstar)
    Pf = _sdp(Af, target, True)
    if Pf is None:
        return QuadraticResult(None, None, f"no P found at kappa {target:.4g}", kstar)
    s = 10 ** DIGITS
    P = [[Fraction(round(Pf[i][j] * s), s) for j in range(len(A))] for i in range(len(A))]
    P = [[P[min(i, j)][max(i, j)] for j in range(len(A))] for i in range(len(A))]
    gains, why = gains_for(cls, tuple(tuple(r) for r in P), W)
    if why:
        return QuadraticResult(None, None, why, kstar)
    return QuadraticResult(tuple(tuple(r) for r in P), gains, None, kstar)


def gains_for(cls, P, W=None):
    """Return the tightest gains certify proves for a given P.

    The least decimal (or short fraction) κ the LDLᵀ accepts, ψ̲ rounded
    down, the vertex maxima rounded up; what a refusal of a written gain
    can quote as the bound that can be proven.

    Parameters
    ----------
    cls : certify.check.network.SubsystemClass
    P : tuple of tuple of Fraction
    W : optional, unused

    Returns
    -------
    (dict or None, str or None)
        The seven gains (confirmed by the kernel's prover), or why not.
    """
    mats, why = affine_matrices(cls)
    if why:
        return None, why
    A, B, E, C = mats
    P = [list(r) for r in P]
    kappa, psi_lower = _kappa_for(P, A), _psi_lower(P)
    if kappa is None or kappa >= 1 or psi_lower <= 0:
        return None, "P proves no kappa < 1" if psi_lower > 0 else "P is not positive definite"
    tops = [vertex_max(P), vertex_max(_gram(P, E)), vertex_max(_gram(P, B))]
    if None in tops:
        return None, "denominators too large for a vertex maximum"
    top, rho_w, rho_u = (_up(t) for t in tops)
    gains = {"psi_lower": psi_lower, "psi_upper": top, "kappa": kappa, "rho_w": rho_w,
             "rho_u": rho_u, "gamma_hat": top,
             "ell": max((sum(abs(x) for x in r) for r in C), default=Fraction(0))}
    Pt = tuple(tuple(r) for r in P)
    failed = [o.id for o in prove(cls, Pt, Coefficients(**gains), W) if not o.holds]
    if failed:   # a bug here, never a wrong certificate: the kernel decides
        return None, f"the kernel refuses {failed[0]}"
    return {g: gains[g] for g in GAIN_NAMES}, None

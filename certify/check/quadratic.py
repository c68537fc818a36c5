"""Prove the gains (16)–(18) of a quadratic V, exactly.

V(x, x′) = ‖x − x′‖_P = √(dᵀPd) with d = x − x′, for a class whose
dynamics are jointly affine, x⁺ = Ax + Bu + Ew + e, and whose output
map is affine, h(x) = Cx + h₀. |·| is the ∞-norm, as everywhere. Each
gain c·r is proven by one exact test, over all of ℝⁿ (an affine f needs
no box, so W is not used):

- (16) ψ̲: P − ψ̲²I ⪰ 0 gives dᵀPd ≥ ψ̲²|d|₂² ≥ ψ̲²|d|². ψ̄: dᵀPd is
  convex, so on the cube |d| ≤ 1 it peaks at a vertex; ψ̄² ≥ max over
  v ∈ {±1}ⁿ of vᵀPv gives V ≤ ψ̄|d|.
- (17) ‖Ad + BΔu + EΔw‖_P ≤ ‖Ad‖_P + ‖BΔu‖_P + ‖EΔw‖_P (a norm).
  κ²P − AᵀPA ⪰ 0 bounds the first by κV; ρ_u² ≥ max_v vᵀBᵀPBv the
  second by ρ_u|Δu|; ρ_w² ≥ max_v vᵀEᵀPEv the third by ρ_w|Δw|.
- (18) ‖x − x′‖_P ≤ ‖x − x″‖_P + ‖x″ − x′‖_P (for every x″, inside X
  or not), and the last term is at most ψ̄|x′ − x″|: γ̂ needs what ψ̄ does.
- ℓ (α̲ = ψ̲ ∘ ℓ⁻¹, (10)): |C(x − x′)| ≤ ℓ|d| with ℓ ≥ the largest row
  sum of |C|.

Positive semidefiniteness is decided by an exact LDLᵀ in `Fraction`;
c ≥ √m is decided as c ≥ 0 and c² ≥ m, so no root is ever trusted. The
roots a refusal reports (the bound certify can prove) are rounded up
with `math.isqrt`. Vertex maxima enumerate 2ⁿ⁻¹ vertices (v and −v agree)
in Gray-code order, one update of O(n) integers per vertex; the
dimension is bounded by ``LIMITS["quadratic_dim"]`` before work starts.
"""

from __future__ import annotations

from fractions import Fraction
from math import isqrt, lcm
from operator import mul

from . import expr, obligations
from .limits import LIMITS

__all__ = ["prove", "psd", "vertex_max", "root_up", "KIND", "MAX_BITS", "MAX_DIM"]

KIND = "gains_dominate_dynamics"
_ROOT_SCALE = 10 ** 6
MAX_BITS = 1 << 15   # of the common denominator a vertex maximum works over
MAX_DIM = LIMITS["quadratic_dim"]   # states, inputs or internal inputs
# One obligation per gain, in this order, each of the kind's (16)–(18) (the id names the gain).
_GAINS = ("psi_lower", "psi_upper", "kappa", "rho_w", "rho_u", "gamma_hat", "ell")


def psd(M):
    """Return None if a symmetric matrix is PSD, else a pivot.

    Exact LDLᵀ: a negative pivot refutes it; a zero pivot is allowed only
    when the rest of its row is zero (a PSD matrix with a zero diagonal
    entry has a zero row), else it refutes it. So the answer is exact.
    """
    M = [list(r) for r in M]
    for k in range(len(M)):
        d = M[k][k]
        if d < 0 or d == 0 and any(M[k][k + 1:]):
            return k
        for i in range(k + 1, len(M)):
            if f := (M[i][k] / d if d else 0):
                M[i][k:] = [a - f * b for a, b in zip(M[i][k:], M[k][k:])]
    return None


def vertex_max(M):
    """Return max over v ∈ {±1}ⁿ of vᵀMv (0 for n = 0), exactly.

    None when the common denominator has more than `MAX_BITS` bits: the
    2ⁿ⁻¹ updates would then each cost too much (a cost guard).
    """
    m = len(M)
    den = lcm(*(x.denominator for r in M for x in r))
    if den.bit_length() > MAX_BITS:
        return None
    K = [[int(x * den) for x in r] for r in M]
    v, s = [1] * m, [sum(r) for r in K]   # s = K v
    q = best = sum(s)
    for t in range(1, (1 << m) // 2):   # v[0] stays 1: v and -v agree (none for n = 0)
        k = (t & -t).bit_length()
        q += 4 * K[k][k] - 4 * v[k] * s[k]
        for j in range(m):
            s[j] -= 2 * K[j][k] * v[k]
        v[k] = -v[k]
        best = max(best, q)
    return Fraction(best, den)


def root_up(x):
    """Return a rational r ≥ √x (x ≥ 0) within 10⁻⁶/den(x) of it."""
    p, q = x.numerator * _ROOT_SCALE, x.denominator * _ROOT_SCALE
    r = isqrt(p * q)
    return Fraction(r + (r * r != p * q), q)


def _gram(P, rows, names):
    """Return XᵀPX, X the coefficients of `names` in the affine forms `rows`."""
    X = [[row[0][n] for n in names] for row in rows]
    PX = [[sum(map(mul, r, c), Fraction(0)) for c in zip(*X)] for r in P]
    return [[sum(map(mul, r, c), Fraction(0)) for c in zip(*PX)] for r in zip(*X)]


def _root(cls, name, c, m):
    """Prove c·r ≥ √m·r exactly: c ≥ 0 and c² ≥ m."""
    if m is None:
        return _ob(cls, name, False, f"denominators of more than {MAX_BITS} bits")
    need = root_up(max(m, 0))   # m < 0 for a P that is not PSD (ψ̲ refutes it): 0 will do
    return _ob(cls, name, c >= 0 and c * c >= m, **{name: c, f"{name} needs": need})


def _psd(cls, name, c, M):
    """Prove a gain by M ⪰ 0 and c > 0 (ψ̲) or c ≥ 0 (κ)."""
    pivot = psd(M)
    ok = pivot is None and (c > 0 if name == "psi_lower" else c >= 0)
    return _ob(cls, name, ok, **{name: c}, **({} if pivot is None else {"failed pivot": pivot}))


def _ob(cls, gain, holds, reason="", **values):   # one per gain: the id names it
    return obligations._ob(KIND, f"{cls.name}.{gain}", holds, reason, **values)


def prove(cls, P, c, W=None):
    """Prove a class's seven gains for V = ‖x − x′‖_P.

    Parameters
    ----------
    cls : certify.check.network.SubsystemClass
    P : tuple of tuple of Fraction
        Symmetric, one row and column per state, in ``cls.states`` order
        (as `certify.check.lyapunov.read_lyapunov` reads it: it refuses
        any other P).
    c : certify.check.gains.Coefficients
        The slopes of the gains c·r.
    W : tuple of (Fraction, Fraction), optional
        The internal-input box; unused (an affine f needs no box).

    Returns
    -------
    list of Obligation
        One per gain, ids ``gains_dominate_dynamics:<class>.<gain>``.
    """
    if max(len(cls.states), len(cls.inputs), len(cls.internal)) > MAX_DIM:
        bad = f"more than {MAX_DIM} states, inputs or internal inputs for a quadratic V"
        return [_ob(cls, g, False, bad) for g in _GAINS]
    g, top = c.psi_lower, vertex_max(P)
    obs = [_psd(cls, "psi_lower", g, [[x - (g * g if i == j else 0) for j, x in enumerate(r)]
                                      for i, r in enumerate(P)]),
           _root(cls, "psi_upper", c.psi_upper, top)]
    rows = [expr.affine(t, cls.states + cls.inputs + cls.internal) for t in cls.dynamics]
    if None in rows:
        why = "dynamics not affine in (x, u, w): a quadratic V needs x+ = Ax + Bu + Ew + e"
        obs += [_ob(cls, name, False, why) for name in ("kappa", "rho_w", "rho_u")]
    else:
        AtPA, k = _gram(P, rows, cls.states), c.kappa
        obs.append(_psd(cls, "kappa", k, [[k * k * p - a for p, a in zip(rp, ra)]
                                          for rp, ra in zip(P, AtPA)]))
        obs += [_root(cls, name, getattr(c, name), vertex_max(_gram(P, rows, names)))
                for name, names in (("rho_w", cls.internal), ("rho_u", cls.inputs))]
    obs.append(_root(cls, "gamma_hat", c.gamma_hat, top))
    out = [expr.affine(t, cls.states) for t in cls.output_map]
    if None in out:
        return obs + [_ob(cls, "ell", False, "output map not affine in x (ell unverified)")]
    need = max((sum(abs(x) for x in r[0].values()) for r in out), default=Fraction(0))
    return obs + [_ob(cls, "ell", c.ell >= need, ell=c.ell, **{"ell needs": need})]

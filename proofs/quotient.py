"""The quotient lemma: the finite quotient checks every infinite edge.

``certify.check.network.Network.quotient`` maps every cell to the node
of its (sub-network, class), or to its own node SUBNET:N when it is
exceptional or set apart (the refined fold: its class and the unrefined
nodes of its in-neighbours, per slot, match no periodic cell of its
class), and every edge j → i of the infinite graph to the quotient edge
q(j) → q(i). Three results:

* edges: the parameters are node-uniform (the certificate gives them per
  quotient node and edge), so rewriting the quotient-edge obligations
  (14), (19) and (26) at q(j) → q(i) gives the same obligations at the
  cell edge j → i; this holds for any partition of the cells into nodes
  of one class, the refined one included;
* set apart: a cell n > E + S (E the largest exceptional cell, S the
  largest |offset|) is regular and its in-neighbours n + d are regular
  real cells, so its signature is that of its residue, a periodic one:
  only cells ≤ E + S are set apart;
* periodicity: a cell n beyond last = E + 2S + p (p the period) and its
  in-neighbours lie past E + S, hence are neither exceptional nor set
  apart, and n − p is again beyond E + 2S with the same residue, as are
  its in-neighbours. So the pattern of n (its node and its in-neighbours'
  nodes) is that of a cell in (last − p, last], which ``quotient``
  enumerates.

That every truncated edge maps to a quotient edge, and that every
quotient edge appears in a large enough truncation, is tested by brute
force on random periodic networks (tests/test_fuzz_spec.py).
"""

from __future__ import annotations

import sympy as sp

from .derivation import Hypothesis as H
from .derivation import Result, combine, eq, le, lt, subst

__all__ = ["EDGES", "APART", "PERIODIC", "RESULTS"]

# Cell-level symbols (edge j → i) and their quotient-node values (q → p).
cell = sp.symbols("varpi_j alpha_j phi_ij vartheta_i varpi_i kappa_i rho_wi rho_ui gammahat_i "
                  "eta^x_i eta^u_i sigma_i sigma_j", real=True)
node = sp.symbols("varpi_q alpha_q phi_pq vartheta_p varpi_p kappa_p rho_wp rho_up gammahat_p "
                  "eta^x_p eta^u_p sigma_p sigma_q", real=True)
lam = sp.Symbol("lambda_k", real=True)
(varpi_j, a_j, phi, vartheta_i, varpi_i, k_i, pw_i, pu_i, g_i, ex_i, eu_i, s_i, s_j) = cell
(varpi_q, a_q, phi_q, vartheta_p, varpi_p, k_p, pw_p, pu_p, g_p, ex_p, eu_p, s_p, s_q) = node


def _o14(vj, aj, ph, th):
    return le(vj / aj + ph, th)


def _o19(g, ex, v, k, pw, th, pu, eu):
    return le(g * ex, v - k * v - pw * th - pu * eu)


def _o26(pw, k, aj, sj, si):
    return le(pw / ((1 - k) * aj) * sj, lam * si)


_UNIFORM = tuple(H(f"{c}={n}", eq(n, c), "Def. quotient", None,
                   f"class-uniform: the cell's {c} is its quotient node's {n}")
                 for c, n in zip(cell, node))

EDGES = Result(
    "Quotient lemma (edges)",
    "(14), (19), (26) on the quotient edge q(j) → q(i) ⇒ the same on the cell edge j → i",
    (
        H("(14)q", _o14(varpi_q, a_q, phi_q, vartheta_p), "(14)", "compositional",
          "(14) on the quotient edge q → p"),
        H("(19)q", _o19(g_p, ex_p, varpi_p, k_p, pw_p, vartheta_p, pu_p, eu_p), "(19)",
          "quantization", "(19) at the quotient node p"),
        H("(26)q", _o26(pw_p, k_p, a_q, s_q, s_p), "(26)", "small_gain",
          "(26) on the quotient edge q → p inside its SCC"),
    ) + _UNIFORM,
    (
        ("(14)", _o14(varpi_j, a_j, phi, vartheta_i)),
        ("(19)", _o19(g_i, ex_i, varpi_i, k_i, pw_i, vartheta_i, pu_i, eu_i)),
        ("(26)", _o26(pw_i, k_i, a_j, s_j, s_i)),
    ),
    tuple(subst(f"{o}cell", claim, f"{o}q", *(h.label for h in _UNIFORM))
          for o, claim in (("(14)", _o14(varpi_j, a_j, phi, vartheta_i)),
                           ("(19)", _o19(g_i, ex_i, varpi_i, k_i, pw_i, vartheta_i, pu_i, eu_i)),
                           ("(26)", _o26(pw_i, k_i, a_j, s_j, s_i)))),
)

n, d, p, E, S = sp.symbols("n d p E S", integer=True)

_E = H("0<=E", le(0, E), "Def. quotient", None, "exceptional cells are ≥ 1, E = 0 if none")
_D = H("d>=-S", le(-S, d), "Def. quotient", None, "|d| ≤ S for every offset d")

APART = Result(
    "Quotient lemma (set-apart cells)",
    "a cell beyond E + S reads regular real cells: its signature is periodic",
    (H("past E+S", le(E + S + 1, n), "Def. quotient", None,
       "n > E + S: n is regular (no exceptional cell beyond E)"), _E, _D),
    (
        ("n+d regular", le(E + 1, n + d)),
        ("n+d real", le(1, n + d)),
    ),
    (
        combine("n+d regular", le(E + 1, n + d), (1, "past E+S"), (1, "d>=-S")),
        combine("n+d real", le(1, n + d), (1, "n+d regular"), (1, "0<=E")),
    ),
)

PERIODIC = Result(
    "Quotient lemma (periodicity)",
    "a cell beyond E + 2S + p repeats the pattern of a cell in (E + 2S, E + 2S + p]",
    (
        H("beyond", le(E + 2 * S + p + 1, n), "Def. quotient", None,
          "n > last = E + 2S + p (Network.quotient enumerates cells 1..last)"),
        _E, _D, H("0<=S", le(0, S), "Def. quotient", None, "S = max |d| ≥ 0"),
        H("1<=p", le(1, p), "Def. quotient", None, "the period p ≥ 1"),
    ),
    (
        ("n-p beyond E+2S", le(E + 2 * S + 1, n - p)),
        ("n+d past E+S", le(E + S + 1, n + d)),
        ("n-p+d past E+S", le(E + S + 1, n - p + d)),
        ("n-p+d real", le(1, n - p + d)),
        ("n-p below n", lt(n - p, n)),
        ("same residue", eq(sp.Mod(n + d - 1, p), sp.Mod(n - p + d - 1, p))),
    ),
    (
        combine("n-p beyond E+2S", le(E + 2 * S + 1, n - p), (1, "beyond")),
        combine("n+d past E+S", le(E + S + 1, n + d), (1, "beyond"), (1, "d>=-S"), (1, "1<=p")),
        combine("n-p+d past E+S", le(E + S + 1, n - p + d), (1, "beyond"), (1, "d>=-S")),
        combine("n-p+d real", le(1, n - p + d), (1, "n-p+d past E+S"), (1, "0<=E"), (1, "0<=S")),
        combine("n-p below n", lt(n - p, n), (1, "1<=p")),
        combine("same residue", eq(sp.Mod(n + d - 1, p), sp.Mod(n - p + d - 1, p))),
    ),
)

RESULTS = (EDGES, APART, PERIODIC)

"""Gains c·r: validation against the dynamics, and their slopes.

Search side. A gain is exactly c·r with an exact rational c (the gain
language of ``docs/certificate.md``); anything else is refused here with
an error that names the class, the gain, its value and (16)–(18), as the
kernel (`certify.check.gains`) would refuse it. The slopes are the
kernel's own `Coefficients`.
"""

from __future__ import annotations

from dataclasses import dataclass
from fractions import Fraction

from ..check import expr
from ..check.errors import SpecError
from ..errors import DesignError
from ..check.gains import Coefficients, coefficients
from ..check.lyapunov import prove
from ..check.network import GAIN_NAMES, INF_NORM, Quotient
from ..check.obligations import _forms, _row
from ..spec import to_text
from .boxes import internal_box, internal_boxes

__all__ = ["LinearGains", "linear_gains", "validate_class", "ClassReport", "affine_norms",
           "node_gains", "slopes_hold", "explain_refusal", "restricted", "table_row",
           "validate_row"]

_EQ = "(16)–(18)"
_LABEL = {"psi_lower": "ψ̲", "psi_upper": "ψ̄", "kappa": "κ", "rho_w": "ρ_w",
          "rho_u": "ρ_u", "gamma_hat": "γ̂", "ell": "ℓ"}
LinearGains = Coefficients   # one record of slopes, shared with the kernel


def _not_linear(cls, g, error=SpecError):
    tree = cls.gains[g]
    text, a = to_text(tree), expr.affine(tree, ("r",))
    why = (f"is not K∞: g(0) = {a[1]} is not 0" if a is not None and a[1] != 0
           else "is not c*r")
    return error(f"gain {_LABEL[g]} = {text} {why} (certify reads gains c*r only)",
                 key=f"classes.{cls.name}.gains.{g}", cls=cls.name, value=text, equation=_EQ,
                 fix=f"give {_LABEL[g]} as c*r with an exact rational c > 0 (a linear upper "
                 "bound of a nonlinear gain is also a valid gain)")


def affine_norms(cls):
    """Return the ∞-norms of A, D, B and C of an affine class, or None.

    Parameters
    ----------
    cls : certify.check.network.SubsystemClass

    Returns
    -------
    dict or None
        ``{"kappa": ‖A‖∞, "rho_w": ‖D‖∞, "rho_u": ‖B‖∞, "ell": ‖C‖∞}`` when
        x⁺ = Ax + Dw + Bu + c and y = Cx + c' are affine, else None.
    """
    names = cls.states + cls.internal + cls.inputs
    rows = [expr.affine(t, names) for t in cls.dynamics]
    outs = [expr.affine(t, cls.states) for t in cls.output_map]
    if any(r is None for r in rows + outs):
        return None

    def norm(table, cols):
        return max((sum(abs(row[0][c]) for c in cols) for row in table), default=Fraction(0))
    return {"kappa": norm(rows, cls.states), "rho_w": norm(rows, cls.internal),
            "rho_u": norm(rows, cls.inputs), "ell": norm(outs, cls.states)}


@dataclass(frozen=True)
class ClassReport:
    """What certify verified about one class's gains."""

    name: str
    verified: bool
    note: str


def _tightest(cls, W, gain, proven):
    """Return the tightest bound of a gain certify proves with its own splits."""
    from .derive import _search_splits, gains_for
    kind = cls.lyapunov.get("kind") if isinstance(cls.lyapunov, dict) else cls.lyapunov
    if gain in ("psi_lower", "psi_upper", "gamma_hat") or kind not in (INF_NORM,
                                                                      "weighted_inf_norm"):
        return proven
    weights = (cls.lyapunov.get("weights") if isinstance(cls.lyapunov, dict) else None) or \
        (Fraction(1),) * len(cls.states)
    try:
        tight = gains_for(cls, _search_splits(cls, W)[1], weights)[gain]
    except SpecError:
        return proven
    return min(tight, proven)


def _slope_ok(coef, cls, g):
    """Tell whether one slope is K∞: c > 0, or 0 for ρ_w, ρ_u without w, u."""
    c = getattr(coef, g).numerator   # the sign of a rational (or an integer): no Fraction compare
    return c > 0 or c == 0 and (g == "rho_w" and not cls.internal or g == "rho_u" and not cls.inputs)


def slopes_hold(coef, cls):
    """Tell whether a class's slopes are K∞ and κ < 1 (the cheap part of `validate_class`).

    Parameters
    ----------
    coef : Coefficients
    cls : certify.check.network.SubsystemClass
        The class, or a parametric class's unbound form (only its
        internal inputs and inputs are read).
    """
    return coef.kappa.numerator < coef.kappa.denominator and all(
        _slope_ok(coef, cls, g) for g in GAIN_NAMES)


def validate_class(cls, network=None, boxes=None):
    """Validate a class's gains; raise on a wrong claim.

    Every gain must be c·r with c > 0 (ρ_w may be 0 without internal
    inputs and ρ_u 0 without inputs) and κ < 1. Then the kernel's proof
    of (16)–(18) (`certify.check.lyapunov.prove`) runs: a gain below the
    bound it proves is refused with that bound (for affine dynamics and
    V = ∞-norm distance: κ ≥ ‖A‖∞, ρ_w ≥ ‖D‖∞, ρ_u ≥ ‖B‖∞, ℓ ≥ ‖C‖∞).

    Parameters
    ----------
    cls : certify.check.network.SubsystemClass
    network : certify.check.network.Network, optional
        The network, for the class's internal-input box W.
    boxes : dict, optional
        W of every class, from `certify.parameters.boxes.internal_boxes`
        (one pass over the quotient instead of one per class).

    Returns
    -------
    ClassReport

    Raises
    ------
    SpecError
        Naming the class, the gain, its value and (16)–(18).
    """
    coef, bad = coefficients(cls)
    if coef is None:
        raise _not_linear(cls, bad)
    for g in GAIN_NAMES:
        if _slope_ok(coef, cls, g):
            continue
        c = getattr(coef, g)
        text = to_text(cls.gains[g])
        raise SpecError(f"gain {_LABEL[g]} = {text} is not K∞: c = {c} is not > 0",
                        key=f"classes.{cls.name}.gains.{g}", cls=cls.name, value=text,
                        equation=_EQ, fix="give c*r with c > 0")
    if coef.kappa >= 1:
        kappa = to_text(cls.gains["kappa"])
        raise SpecError(f"κ = {kappa} is not below id", key=f"classes.{cls.name}.gains.kappa",
                        cls=cls.name, value=kappa, equation="(17)",
                        fix="δ-ISS needs κ < id, e.g. κ = c*r with c < 1")
    if boxes is not None:
        W = boxes.get(cls.name)
        if isinstance(W, ZeroDivisionError):
            raise W
    else:
        W = None if network is None else internal_box(network, cls.name)
    if W is None:
        return ClassReport(cls.name, False, f"gains of class {cls.name} are claims certify "
                           "cannot verify (no node has the class); the certificate rests on them")
    for ob in prove(cls, coef, W):   # the kernel's own proof, before any search
        v = ob.values
        bad = [g for g in GAIN_NAMES if f"{g} needs" in v and
               (v[g] > v[f"{g} needs"] if g == "psi_lower" else v[g] < v[f"{g} needs"])]
        if bad:
            g, slope = bad[0], _tightest(cls, W, bad[0], v[f"{bad[0]} needs"])
            text, low = to_text(cls.gains[g]), g == "psi_lower"
            raise SpecError(f"gain {_LABEL[g]} = {text} is {'larger' if low else 'smaller'} "
                            f"than the dynamics allow: certify proves {slope}*r",
                            key=f"classes.{cls.name}.gains.{g}", cls=cls.name, value=text,
                            equation="(17)" if g in ("kappa", "rho_w", "rho_u") else _EQ,
                            fix=f"use {_LABEL[g]} {'<=' if low else '>='} {slope}*r, or omit "
                            "gains to have certify derive them")
        if ob.holds is False:
            raise SpecError(ob.reason, key=f"classes.{cls.name}", cls=cls.name,
                            equation=ob.equation, fix="change the class's V, sets or proof")
        if ob.holds is None:
            return ClassReport(cls.name, False, f"gains of class {cls.name} are claims certify "
                               f"cannot verify ({ob.reason}); the certificate rests on them")
    how = "exact LDLᵀ and vertex maxima for V = ‖x − x′‖_P" if \
        isinstance(cls.lyapunov, dict) and cls.lyapunov.get("kind") == "quadratic" else \
        "interval bounds of every derivative"
    return ClassReport(cls.name, True, f"gains of class {cls.name} proven against its "
                       f"dynamics ({how})")


def node_gains(node, cache):
    """Return a quotient node's `Coefficients`, a table row's without binding.

    A table row of a class whose trees are the kernel's per-class
    parametric forms (`certify.check.obligations`) gets its slopes from
    them, exactly as the kernel evaluates them; any other node from its
    class's gain trees (`linear_gains`).

    Parameters
    ----------
    node : certify.check.network.Node
    cache : dict
        The forms of each class, filled on first use: one dict for all
        the nodes of a quotient.
    """
    forms = node.values and _forms(node.base, cache)
    if not forms:
        return linear_gains(node.cls)
    return _row(forms, node.values, cache)[0]


_GAIN_KINDS = ("gain_kinf", "kappa_below_id", "gains_dominate_dynamics")


def table_row(network, node):
    """Return ``"rooms.csv, row 7"``: where a table node's row is, or None.

    As the node table's own errors name it (`certify.check.tables`).
    """
    key = getattr(node, "key", ())
    entry = network.nodes.get(key[1]) if len(key) == 2 and key[0] == "node" else None
    if not isinstance(entry, dict) or "row" not in entry or not network.tables:
        return None
    return f"{network.tables['nodes']['path']}, row {entry['row']}"


def validate_row(node, network, *args):
    """Return `validate_class(node.cls, *args)`, its error naming the node's table row.

    `network` holds the tables (`table_row`); `args` are `validate_class`'s
    own network and boxes, if it is to bound W.
    """
    try:
        return validate_class(node.cls, *args)
    except (SpecError, DesignError) as err:
        raise err.in_file(table_row(network, node)) from None


def explain_refusal(network, quotient, obligation):
    """Raise `validate_class`'s error for a table row's class the kernel refuted.

    A parametric class is validated on its first row before the design
    (`certify.parameters.algorithm1.prepare`); the kernel proves every
    row. When it refutes one, this names the row's gain and the bound
    certify proves, as `validate_class` would have. It returns quietly for
    any other obligation.

    Parameters
    ----------
    network : certify.check.network.Network
    quotient : certify.check.network.Quotient
    obligation : certify.check.obligations.Obligation
    """
    subject = obligation.id.partition(":")[2]
    if obligation.kind not in _GAIN_KINDS or "[" not in subject:
        return
    node = next((n for n in quotient.nodes.values() if n.label == subject), None)
    if node is not None:   # the refusal names the row's table file and row, as its errors do
        validate_row(node, network, network, internal_boxes(restricted(quotient, {subject})))


def restricted(quotient, classes):
    """Return the part of a quotient that the W_i of `classes` reads.

    The nodes of those classes (a table row's class is its label), their
    in-neighbours, and the edges into them: W_i of each is then what it
    is in the whole quotient, and no other table row is bound.
    """
    keep = {n for n, node in quotient.nodes.items() if (node.label or node.base.name) in classes}
    edges = tuple(e for e in quotient.edges if e.target in keep)
    names = keep | {e.source for e in edges}
    return Quotient({n: quotient.nodes[n] for n in quotient.nodes if n in names}, edges)


def linear_gains(cls):
    """Return the kernel's exact `Coefficients` of a class's gains.

    Raises
    ------
    DesignError
        If a gain is not c·r.
    """
    coef, bad = coefficients(cls)
    if coef is None:
        raise _not_linear(cls, bad, DesignError)
    return coef

"""The sentences a human reads about the kernel's verdicts.

Search side: the kernel (`certify.check.obligations`) returns each
obligation's verdict and exact numbers; this module writes them out, for
``certify check``, ``certify report`` and the error messages of the
commands that check a certificate first. It imports the kernel, never
the reverse, and decides nothing.
"""

from __future__ import annotations

from fractions import Fraction

from certify.check import expr
from certify.check.obligations import NOT_LINEAR
from certify.check.optimality import WHAT

__all__ = ["detail", "describe", "subject", "node", "number", "values_json", "offence"]

_SUBJECT = {"gain_kinf": "subsystem class", "kappa_below_id": "subsystem class",
            "gains_dominate_dynamics": "subsystem class", "uniform_alpha": "subsystem class",
            "compositional": "edge", "small_gain": "SCC"}
_NODE_KINDS = {"grid_span", "quantization", "uniform_varpi"}   # about one quotient node
# What each gain of (16)-(18) must dominate (or, for psi_lower, stay below), per
# kind of V. x+ = Ax + Dw + Bu + e and y = Cx + e' name the affine case; otherwise
# the kernel bounds the derivatives over X × U × W (W the class's internal-input
# box, the hull of its in-neighbours' h over their state sets), on its cover.
_WHAT = {"gamma_hat": "id", "psi_lower": "id", "psi_upper": "id", "kappa": "|A|_inf",
         "rho_w": "|D|_inf", "rho_u": "|B|_inf", "ell": "|C|_inf"}
_NONLINEAR = {**_WHAT, "kappa": "sup |∂f/∂x|_inf on X×U×W", "rho_w": "sup |∂f/∂w|_inf on X×U×W",
              "rho_u": "sup |∂f/∂u|_inf on X×U×W", "ell": "sup |∂h/∂x|_inf on X"}
_WEIGHTED = {"gamma_hat": "the largest weight", "psi_lower": "the smallest weight",
             "psi_upper": "the largest weight", "kappa": "max_k c_k Σ_j sup|∂f_k/∂x_j|/c_j",
             "rho_w": "max_k c_k Σ sup|∂f_k/∂w|", "rho_u": "max_k c_k Σ sup|∂f_k/∂u|",
             "ell": "sup |∂h/∂x|_inf on X"}
_QUADRATIC = {**_WHAT, "gamma_hat": "√ of the vertex max of P", "psi_upper": "√ of the vertex max of P",
              "rho_w": "√ of the vertex max of DᵀPD", "rho_u": "√ of the vertex max of BᵀPB"}
_LINEAR_ONLY = "certify reads gains c*r only (docs/certificate.md, gain language)"


def number(x):
    """Return a rational as ``p/q``, or a size when it is too long to print."""
    if not hasattr(x, "denominator"):
        return str(x)
    bits = max(abs(x.numerator).bit_length(), x.denominator.bit_length())
    if bits > 3000:   # str() of a huge int is slow, and refused past 4300 digits
        return f"(a rational of about {bits * 30103 // 100000} digits)"
    return str(x.numerator) if x.denominator == 1 else f"{x.numerator}/{x.denominator}"


def values_json(ob):
    """Return an obligation's values for JSON: rationals as ``"p/q"``."""
    return {k: number(v) if isinstance(v, Fraction) else v for k, v in ob.values.items()}


def node(name, quotient=None):
    """Return a quotient node as ``node G3.odd (class odd)``.

    Without the quotient (or for a name not in it) the class is left out.
    """
    n = quotient.nodes.get(name) if quotient is not None else None
    return f"node {name}" + (f" (class {n.cls.name})" if n is not None else "")


def subject(ob, quotient=None):
    """Return what an obligation is about, e.g. ``edge G1:1<-G1:2``."""
    if ob.kind == "accuracy":
        return "the network"
    if ob.kind in _NODE_KINDS:
        return node(ob.subject, quotient)
    return f"{_SUBJECT[ob.kind]} {ob.subject}" if ob.kind in _SUBJECT else ob.id


def _rel(ok, yes="<=", no=">"):
    return yes if ok else no


def _gain_kinf(v, holds):
    if "gain" not in v:
        return "all seven gains are c*r with c > 0"
    g, c = v["gain"], v.get(v["gain"])
    if c is None:
        return f"{g} is not c*r: {_LINEAR_ONLY}"
    return f"{g}: the zero gain is not K_inf" if c == 0 else \
        f"{g} = {number(c)}*r with c < 0 is not K_inf"


_FIRST = [None, {}]   # the last quotient asked about, and its first node per class


def _first_nodes(quotient):
    """Return {class name: its first node} of a quotient, built once per quotient."""
    if quotient is None:
        return {}
    if _FIRST[0] is not quotient:   # one pass, without binding any table row's class
        first = {}
        for n in quotient.nodes.values():
            first.setdefault(n.base.name, n)
        _FIRST[:] = [quotient, first]
    return _FIRST[1]


def _labels(ob, quotient):
    """Return what each gain is compared with, for the obligation's class.

    Without the quotient the class is unknown, and the affine ∞-norm
    names are used (the bounds themselves are the kernel's in any case).
    """
    name = ob.subject.partition(".")[0].partition("[")[0] if ob.subject else None
    node = _first_nodes(quotient).get(name)
    if node is None:
        return _WHAT
    cls = node.cls   # a table class bound to one row: its structure is every row's
    kind = cls.lyapunov.get("kind") if isinstance(cls.lyapunov, dict) else cls.lyapunov
    if kind == "quadratic":
        return _QUADRATIC
    if kind == "weighted_inf_norm":
        return _WEIGHTED
    names = cls.states + cls.inputs + cls.internal
    f = _WHAT if all(expr.affine(t, names) for t in cls.dynamics) else _NONLINEAR
    h = _WHAT if all(expr.affine(t, cls.states) for t in cls.output_map) else _NONLINEAR
    return {**f, "ell": h["ell"]}


def _dominate(ob, v, quotient=None):
    parts, bad = [], []
    what = _labels(ob, quotient)
    for g in _WHAT:
        if g not in v:
            continue
        if f"{g} needs" not in v:   # a quadratic V's LDLᵀ test: no single bound to show
            ok = ob.holds is True
            (parts if ok else bad).append(f"{g} = {number(v[g])}*r" + (
                " (exact LDLᵀ test)" if ok else f": {ob.reason or 'fails its exact LDLᵀ test'}"))
            continue
        c, b, up = v[g], v[f"{g} needs"], g == "psi_lower"
        rel = "<=" if up else ">="
        if (c <= b) if up else (c >= b):
            parts.append(f"{g} = {number(c)}*r {rel} {number(b)}*r ({what[g]})")
        else:
            bad.append(f"{g} = {number(c)}*r but {number(b)}*r ({what[g]}) is needed")
    if bad:
        return "; ".join(bad)
    if ob.holds is False:   # no bound proven: the cover, or a derivative, is the problem
        return ob.reason
    if ob.holds is None:
        return ob.reason + ": those are the class's claim" + "".join(f"; {p}" for p in parts)
    return "; ".join(parts)


def _grid_span(v, holds):
    phis = {k[4:]: x for k, x in v.items() if k.startswith("phi ")}
    shown = ", ".join(f"{j}: {number(x)}" for j, x in phis.items()) or "none"
    text = (f"0 < eta_x = {number(v['eta_x'])} <= {number(v['span_x'])} = span(X); "
            f"0 <= eta_u = {number(v['eta_u'])} <= {number(v['span_u'])} = span(U); "
            f"phi >= 0 ({shown})")
    if holds:
        return text
    if not 0 < v["eta_x"] <= v["span_x"]:
        return text + " -- eta_x out of range"
    if not 0 <= v["eta_u"] <= v["span_u"]:
        return text + " -- eta_u out of range"
    return text + f" -- phi from {next(j for j, x in phis.items() if x < 0)} is negative"


def _quantization(v, holds):
    if "rhs" not in v:
        return f"vartheta = {number(v['vartheta'])} < 0 (rho_w is defined on r >= 0)"
    ok = v["gamma_hat"] <= v["rhs"]
    text = (f"gamma_hat(eta_x) = {number(v['gamma_hat'])} {_rel(ok)} {number(v['rhs'])} = "
            f"varpi - kappa(varpi) - rho_w(vartheta) - rho_u(eta_u) = {number(v['varpi'])} - "
            f"{number(v['kappa'])} - {number(v['rho_w'])} - {number(v['rho_u'])}")
    if ok and not holds:
        text += (f"; but the claimed eta_x_max = {number(v['eta_x_max'])} breaks it: "
                 f"gamma_hat(eta_x_max) = {number(v['gamma_hat_max'])} > {number(v['rhs'])}")
    return text


def _no_alpha(name):
    return (f"cannot compute alpha_lower^-1: it is (ell/psi_lower)*v when both are c*r "
            f"with c > 0, so for {name} it has no exact form")


def _compositional(v, holds, quotient):
    if "lhs" not in v:
        return _no_alpha(node(v["node"], quotient))
    return (f"alpha_lower^-1(varpi_j) + phi_ij = {number(v['alpha_inv'])} + {number(v['phi'])} "
            f"= {number(v['lhs'])} {_rel(holds)} {number(v['vartheta'])} = vartheta_i")


def _accuracy(v, holds):
    if "epsilon" not in v:
        return _no_alpha(f"class {v['cls']}")
    per = ", ".join(f"{k[6:]}: {number(x)}" for k, x in v.items() if k.startswith("class "))
    return (f"epsilon = {number(v['epsilon'])} {_rel(holds, '>=', '<')} "
            f"{number(v['alpha_inv'])} = alpha_lower^-1(varpi = {number(v['varpi'])}), "
            f"the max over classes ({per})")


def _small_gain(ob, v, quotient):
    if ob.reason == "no small_gain entry":
        return "this SCC of the quotient has no small_gain entry"
    if ob.reason and ob.reason != NOT_LINEAR:
        if quotient is None:
            return ob.reason
        truth = quotient.sccs
        shown = "; ".join("+".join(s) for s in truth[:8]) + ("; ..." if len(truth) > 8 else "")
        return f"{ob.reason}; its SCCs are {shown}"
    if ob.reason:
        return (f"cannot decide the gain of {v['edge']} exactly: (22) needs linear kappa, "
                "rho_w, psi_lower and ell")
    if "sigma" in v:
        return f"sigma_{v['node']} = {number(v['sigma'])} is not > 0"
    if "kappa" in v:
        return f"(22) needs kappa < 1 at {node(v['node'], quotient)}, but kappa = {number(v['kappa'])}*r"
    if "edges" not in v and "lhs" not in v:
        return f"lambda = {number(v['lambda'])} is not in (0, 1)"
    if not ob.holds:
        return (f"edge {v['edge']}: gamma*sigma_j = {number(v['gamma'])}*{number(v['sigma_j'])}"
                f" = {number(v['lhs'])} > {number(v['rhs'])} = lambda*sigma_i")
    tight = (f"; tightest {v['edge']}: {number(v['gamma'])}*{number(v['sigma_j'])} <= "
             f"{number(v['lambda'])}*{number(v['sigma_i'])}" if "edge" in v else "")
    return (f"lambda = {number(v['lambda'])} in (0, 1), sigma > 0, {v['edges']} edges with "
            "gamma_ij*sigma_j <= lambda*sigma_i, gamma_ij = rho_w/((1-kappa)*alpha_j)" + tight)


def detail(ob, quotient=None):
    """Return the sentence that explains one obligation's verdict.

    Parameters
    ----------
    ob : certify.check.obligations.Obligation
    quotient : Quotient, optional
        The certificate's quotient (``Verdict.quotient``): it names a
        node's class, and lets the text of a claimed set that is not an
        SCC list the true SCCs.

    Returns
    -------
    str
    """
    v, holds = ob.values, ob.holds
    if ob.reason == NOT_LINEAR and "gain" in v:
        return f"{v['gain']} is not c*r: {_LINEAR_ONLY}"
    if ob.kind == "gain_kinf":
        return _gain_kinf(v, holds)
    if ob.kind == "kappa_below_id":
        k = number(v["kappa"])
        return f"kappa = {k}*r < r for r > 0" if holds else f"kappa = {k}*r >= r"
    if ob.kind == "gains_dominate_dynamics":
        return _dominate(ob, v, quotient)
    if ob.kind == "uniform_alpha":
        if not holds:
            g = next(g for g in ("psi_lower", "ell", "psi_upper") if v[g] <= 0)
            return f"{g} = {number(v[g])}*r is not K_inf (c must be > 0)"
        return (f"psi_lower = {number(v['psi_lower'])}*r and ell = {number(v['ell'])}*r, so "
                f"alpha_lower^-1(v) = {number(v['ell'] / v['psi_lower'])}*v exactly; "
                f"min and max over the {v['classes']} classes are K_inf")
    if ob.kind == "grid_span":
        return ob.reason or _grid_span(v, holds)
    if ob.kind == "quantization":
        return _quantization(v, holds)
    if ob.kind == "uniform_varpi":
        return (f"0 < varpi_i = {number(v['varpi_i'])} {'<=' if holds else 'not <='} "
                f"{number(v['varpi'])} = varpi")
    if ob.kind == "compositional":
        return _compositional(v, holds, quotient)
    if ob.kind == "accuracy":
        return _accuracy(v, holds)
    if ob.kind == "small_gain":
        return _small_gain(ob, v, quotient)
    if ob.kind == "optimality":
        return _optimality(ob, v)
    return ob.reason


def _optimality(ob, v):
    """Word an LP-duality verdict of `certify.check.optimality`."""
    if ob.reason or not v:   # a refusal the kernel states itself
        return ob.reason
    obj, c, b = v["objective"], number(v["claimed"]), v.get("bound")
    fixed = (f"η^x = {number(v['eta_x'])}" if obj == "precision"
             else f"ϖ ≤ {number(v['precision'])}") + f", η^u = {number(v['eta_u'])}"
    if ob.subject == "design":
        return f"the design is feasible with {fixed}; its {WHAT[obj]} is {c}"
    if ob.subject == "dual":
        return ("y ≥ 0 and every reduced cost of a non-grid variable ≥ 0" if obj == "cells"
                else "y ≥ 0 and c + Aᵀy ≥ 0 (weak duality applies)")
    if obj == "cells":
        return (f"no class-uniform design with {fixed} has fewer than {number(b)} cells per "
                f"period (this one: {c}, gap {number(v['claimed'] - b)})" if ob.holds
                else "no lower bound: the multipliers do not form a dual certificate")
    if not ob.holds:
        return f"the dual bound is {number(b)}, the claimed value {c}"
    side = "has ϖ below" if obj == "precision" else "has min η^x_i above"
    return (f"optimal among class-uniform parameters: no class-uniform design with {fixed} "
            f"{side} {number(b)}")


def describe(ob, quotient=None):
    """Return the one-line verdict of an obligation, e.g. for (19)."""
    word = {True: "holds", False: "fails", None: "is unverified"}[ob.holds]
    return f"{ob.equation} {word} for {subject(ob, quotient)}: {detail(ob, quotient)}"


# A controller's offence (certify.check.controller.Offence), by its reason.
_OFFENCE = {
    "unknown_node": "the network has no node {node!r}",
    "other_node": "the controller is for {found}, not {label}",
    "other_class": "the controller is for class {found}, not {label}",
    "no_parameters": "the certificate has no parameters for {label}",
    "dimensions": "the controller has {found} state dimensions, class {cls} has {need}",
    "input_width": "the controller's inputs do not have the {need} components of class {cls}",
    "coarse": "{at}grid spacing {eta} in dimension {dimension} is coarser than the "
              "certificate's eta_x = {eta_x} for {label} (19)",
    "input_set": "{at}allows input {input}, which is outside the input set of class {cls}",
    "safe_set": "{at}is {image}, not inside the safe set of {label}",
    "state_set": "{at}is not inside the state set of class {cls}",
    "internal_unbounded": "the internal inputs of {label} cannot be enclosed "
                          "(a divisor may be 0 on a safe set)",
    "unbounded": "cell {cell}: f cannot be enclosed (a divisor may be 0)",
    "outside_grid": "{at}with input {input} reaches {image}, outside the grid",
    "not_winning": "{at}with input {input} reaches {image}, which meets cell {reaches} at "
                   "{meets}, not winning",
}


def _vector(v):
    return "(" + ", ".join(str(x) for x in v) + ")"


def offence(o):
    """Return the sentence for a controller's `Offence`.

    E.g. ``cell 6 at (7/2) with input (1) reaches [(25/8), (35/8)], ...``.
    """
    v = dict(o.values, cell=o.cell, reaches=o.reaches)
    v["label"] = f"node {v['node']} (class {v['cls']})"
    v["at"] = "" if o.cell is None else f"cell {o.cell} at {_vector(o.point)} "
    if o.reason == "coarse" and o.cell is not None:   # "cell 0 at (1/2): grid spacing ..."
        v["at"] = v["at"][:-1] + ": "
    if o.input is not None:
        v["input"] = _vector(o.input)
    if o.image is not None:
        v["image"] = f"[{_vector(lo for lo, _ in o.image)}, {_vector(hi for _, hi in o.image)}]"
    if "meets" in v:
        v["meets"] = _vector(v["meets"])
    return _OFFENCE[o.reason].format(**v)

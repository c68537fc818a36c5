"""Derive a class's gains (16)–(18) from its dynamics (search side).

The derivative bounds come from the kernel's own interval method
(`certify.check.interval.lipschitz`), so the gains derived here are
exactly what ``certify check`` proves for the same weights and splits.
What is searched (untrusted, floats allowed): the weights of a weighted
∞-norm (Perron vector, or bisection on κ with an LP feasibility test),
the splits of the box that make the bounds tight, and, for ``auto``,
the kind of V.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from fractions import Fraction

import numpy as np

from ..check import expr
from ..check.errors import SpecError
from ..check.interval import lipschitz
from .boxes import internal_box
from ..check.network import GAIN_NAMES

__all__ = ["Derived", "derive_gains", "gains_for", "choose_kinds", "network_radius",
           "KINDS", "MAX_SEARCH_BOXES", "MAX_CHOICE_NODES", "MAX_COMBINATIONS"]

KINDS = ("inf_norm", "weighted_inf_norm", "quadratic")
MAX_SEARCH_BOXES = 256       # the split search stops here (the kernel allows more)
_GAIN_TOL = Fraction(1, 200)  # refine the splits while some gain still drops by 0.5 %
_DENOMINATOR = 1000           # weights are rounded to this denominator
_SIMPLE = 10 ** 6             # derived slopes are rounded (outward) to this denominator
MAX_CHOICE_NODES = 2000       # auto compares kinds on the quotient up to this size
MAX_COMBINATIONS = 243        # every combination of kinds up to this many, else one class at a time
_SAME = 1e-9                  # radii this close (relatively) tie, and (19)'s slack decides


@dataclass(frozen=True)
class Derived:
    """The derived V, gains and proof hints of one class."""

    lyapunov: dict
    gains: dict                 # gain name -> Fraction (the slope c of c*r)
    proof: dict | None          # {"splits": {name: [Fraction, ...]}} or None
    reason: str | None = None   # why this kind (auto) or why no kind works
    kappa: dict = field(default_factory=dict)   # kind -> kappa, when kind == "auto"
    candidates: dict = field(default_factory=dict)   # kind -> Derived (κ < 1), when "auto"
    skipped: dict = field(default_factory=dict)      # kind -> why it is no candidate


def _rows(bounds, rows, names):
    return [[bounds[r][n] for n in names] for r in rows]


def gains_for(cls, bounds, weights):
    """Return the seven slopes an ∞-norm kind proves with these weights.

    Parameters
    ----------
    cls : certify.check.network.SubsystemClass
    bounds : dict
        From `certify.check.interval.lipschitz`.
    weights : sequence of Fraction
        One positive weight per state (all 1 for ``inf_norm``).

    Returns
    -------
    dict of str to Fraction
    """
    c = list(weights)
    mx = _rows(bounds, cls.states, cls.states)

    def row_max(names, scale):
        rows = _rows(bounds, cls.states, names)
        return max((c[k] * scale(rows[k]) for k in range(len(c))), default=Fraction(0))
    kappa = max(c[k] * sum(m / cj for m, cj in zip(mx[k], c)) for k in range(len(c)))
    ell = max((sum(r) for r in _rows(bounds, cls.outputs, cls.states)), default=Fraction(0))
    return {"psi_lower": min(c), "psi_upper": max(c), "kappa": kappa,
            "rho_w": row_max(cls.internal, sum), "rho_u": row_max(cls.inputs, sum),
            "gamma_hat": max(c), "ell": ell}


def _simple(gains):
    """Round slopes to denominators <= 10^6, on the side that stays proven."""
    def side(g, v):
        if v.denominator <= _SIMPLE:
            return v
        f = math.floor if g == "psi_lower" else math.ceil
        return Fraction(f(v * _SIMPLE), _SIMPLE)
    return {g: side(g, v) for g, v in gains.items()}


def _is_affine(cls):
    names = cls.states + cls.inputs + cls.internal
    return all(expr.affine(t, names) for t in cls.dynamics) and \
        all(expr.affine(t, cls.states) for t in cls.output_map)


def _box(cls, W):
    inputs = [s[1:] if s[0] == "box" else (s[1][0], s[1][-1]) for s in cls.input_set]
    return dict(zip(cls.states + cls.inputs + cls.internal,
                    list(cls.state_set) + inputs + list(W)))


def _uniform(lo, hi, pieces):
    return [lo + (hi - lo) * Fraction(k, pieces) for k in range(pieces + 1)]


def _total(bounds):
    return sum(v for row in bounds.values() for v in row.values())


def _search_splits(cls, W):
    """Return (splits, bounds): refine uniform splits while they pay.

    Affine maps have constant derivatives: no split can help. Otherwise,
    greedily, the variable whose pieces quadrupled lowers the sum of the
    derivative bounds most is split (all of them at once when no single
    one helps), while the sub-box count stays within `MAX_SEARCH_BOXES`
    and the sum still drops by more than `_GAIN_TOL`.
    """
    bounds = lipschitz(cls, W)
    if _is_affine(cls):
        return {}, bounds
    box = _box(cls, W)
    wide = sorted({n for t in cls.dynamics + cls.output_map for n in expr.free_names(t)
                   if box[n][1] > box[n][0]})
    pieces, best = dict.fromkeys(wide, 1), (_total(bounds), {}, bounds)
    while True:
        trials = [{**pieces, n: 4 * pieces[n]} for n in wide] + [{n: 4 * p for n, p in
                                                                 pieces.items()}]
        got = []
        for k, t in enumerate(trials):
            if math.prod(t.values()) > MAX_SEARCH_BOXES or (k == len(wide) and got and
                                                            got[0][0] < best[0] * (1 - _GAIN_TOL)):
                continue
            splits = {n: _uniform(*box[n], p) for n, p in t.items() if p > 1}
            new = lipschitz(cls, W, splits)
            got.append((_total(new), splits, new, t))
            got.sort(key=lambda g: g[0])
        if not got or got[0][0] >= best[0] * (1 - _GAIN_TOL):
            return best[1], best[2]
        best, pieces = got[0][:3], got[0][3]


def _round_weights(w):
    """Round positive weights to rationals, normalized to min 1."""
    w = np.asarray(w, dtype=float)
    w = w / w.min()
    return [max(Fraction(1), Fraction(float(x)).limit_denominator(_DENOMINATOR)) for x in w]


def _irreducible(m):
    n = len(m)
    reach = (np.asarray(m) > 0).astype(int) + np.eye(n, dtype=int)
    return bool((np.linalg.matrix_power(reach, n - 1) > 0).all())


def _lp_weights(m):
    """Bisect on kappa: find d >= 1 with M d <= kappa d (LP, cvxpy + Clarabel)."""
    import cvxpy as cp
    n, m = len(m), np.asarray(m, dtype=float)
    d = cp.Variable(n)
    lo, hi = 0.0, float(np.abs(m).sum(axis=1).max()) + 1e-9
    best = np.ones(n)
    for _ in range(40):
        mid = (lo + hi) / 2
        prob = cp.Problem(cp.Minimize(0), [m @ d <= mid * d, d >= 1, d <= 1e6])
        prob.solve(solver=cp.CLARABEL)
        if prob.status in ("optimal", "optimal_inaccurate"):
            hi, best = mid, np.maximum(d.value, 1)
        else:
            lo = mid
        if hi - lo < 1e-6 * max(hi, 1):
            break
    return 1 / best   # c = 1/d


def _weights(cls, bounds):
    """Return weights that minimize kappa for the bound matrix M."""
    m = np.array([[float(v) for v in row] for row in _rows(bounds, cls.states, cls.states)])
    if len(m) == 1 or not m.any():
        return [Fraction(1)] * len(m), "one state" if len(m) == 1 else "M = 0"
    if _irreducible(m):
        vals, vecs = np.linalg.eig(m)
        v = np.abs(np.real(vecs[:, np.argmax(np.real(vals))]))
        if (v > 0).all():
            return _round_weights(1 / v), "Perron vector of the irreducible M"
    return _round_weights(_lp_weights(m)), "bisection on kappa with an LP (M reducible)"


def _small_gain_weights(cls, bounds, start):
    """Return weights that minimize the class's own edge gain (22).

    The weights of least κ can inflate ρ_w = max_k c_k Σ_j M^w_kj so much
    that ρ_w α̲⁻¹ / (1 − κ) grows; a Nelder–Mead search over log c, from
    those weights and from all ones, trades the two.
    """
    from scipy.optimize import minimize

    def cost(z):
        w = [Fraction(float(v)).limit_denominator(10 ** 6) for v in np.exp(z - z.min())]
        r, slack = _score(cls, gains_for(cls, bounds, w))
        return r if math.isfinite(r) else 1e6 + float(gains_for(cls, bounds, w)["kappa"])
    best = None
    for z0 in (np.log([float(v) for v in start]), np.zeros(len(start))):
        got = minimize(cost, z0, method="Nelder-Mead", options={"xatol": 1e-4, "fatol": 1e-6,
                                                                "maxiter": 400})
        if best is None or got.fun < best.fun:
            best = got
    return _round_weights(np.exp(best.x - best.x.min()))


def _score(cls, g):
    """Return (r, -slack): a class's own edge gain (22) and slack of (19)."""
    if g["kappa"] >= 1 or g["psi_lower"] <= 0:
        return (math.inf, 0.0)
    alpha_inv = g["ell"] / g["psi_lower"]
    r = g["rho_w"] * alpha_inv / (1 - g["kappa"])
    slack = (1 - g["kappa"] - g["rho_w"] * alpha_inv) / g["gamma_hat"]
    return (float(r), -float(slack))


def _table(kind, weights):
    if kind == "weighted_inf_norm":
        return {"kind": kind, "weights": dict(weights)}
    return {"kind": kind}


def derive_gains(network, class_name, kind):
    """Derive V, gains and proof hints of one class.

    Parameters
    ----------
    network : certify.check.network.Network
    class_name : str
    kind : str
        ``"inf_norm"``, ``"weighted_inf_norm"``, ``"quadratic"`` or
        ``"auto"``.

    Returns
    -------
    Derived

    Raises
    ------
    SpecError
        If no node uses the class (W is then unknown), a derivative is
        unbounded on the box, or a kind is unknown or unavailable.
    """
    cls = network.classes[class_name]
    W = internal_box(network, class_name)
    if W is None:
        raise SpecError("no node of the network has this class, so its internal-input box W "
                        "is unknown", key=f"classes.{class_name}", cls=class_name,
                        fix="give the class's gains, or remove it")
    if kind not in KINDS + ("auto",):
        raise SpecError(f"unknown lyapunov kind {kind!r}", key=f"classes.{class_name}.lyapunov",
                        cls=class_name, fix=f"use one of {list(KINDS) + ['auto']}")
    tried, notes = {}, {}
    if kind in ("inf_norm", "weighted_inf_norm", "auto"):
        splits, bounds = _search_splits(cls, W)
        proof = {"splits": splits} if splits else None
        ones = [Fraction(1)] * len(cls.states)
        tried["inf_norm"] = Derived(_table("inf_norm", ()),
                                    _simple(gains_for(cls, bounds, ones)), proof)
        if kind != "inf_norm" and len(cls.states) > 1:
            w, why = _weights(cls, bounds)
            tuned = _small_gain_weights(cls, bounds, w)
            if _score(cls, gains_for(cls, bounds, tuned)) < _score(cls, gains_for(cls, bounds, w)):
                w, why = tuned, f"{why}, then tuned for the smallest own edge gain (22)"
            tried["weighted_inf_norm"] = Derived(_table("weighted_inf_norm", zip(cls.states, w)),
                                                 _simple(gains_for(cls, bounds, w)), proof, why)
        elif kind == "weighted_inf_norm":
            tried["weighted_inf_norm"] = Derived(
                _table("weighted_inf_norm", zip(cls.states, ones)), tried["inf_norm"].gains,
                proof, "one state: the weight is 1")
    if kind in ("quadratic", "auto"):
        try:
            from . import quadratic
        except ImportError:
            notes["quadratic"] = "not available (certify.parameters.quadratic is missing)"
        else:
            q = quadratic.derive(cls, W)
            if q.P is None:
                notes["quadratic"] = q.reason
            else:
                tried["quadratic"] = Derived({"kind": "quadratic", "P": q.P}, q.gains, None)
            if q.kappa_float is not None:
                notes.setdefault("quadratic", f"kappa {q.kappa_float:.4g}")
    if kind != "auto":
        if kind not in tried:
            raise SpecError(f"no {kind} V: {notes.get(kind)}", key=f"classes.{class_name}",
                            cls=class_name, equation="(17)", fix="choose another lyapunov kind")
        return tried[kind]
    kappas = {k: d.gains["kappa"] for k, d in tried.items()}
    order = sorted(tried, key=lambda k: (_score(cls, tried[k].gains), KINDS.index(k)))
    best = tried[order[0]]
    shown = ", ".join(f"{k}: kappa {float(kappas[k]):.4g}, r {_score(cls, tried[k].gains)[0]:.4g}"
                      for k in order)
    shown += "".join(f"; {k}: {why}" for k, why in notes.items() if k not in tried)
    if best.gains["kappa"] >= 1:
        why = f"kappa >= 1 for every kind of V, so (17) fails ({shown})"
    else:
        why = f"chose {order[0]}: smallest r(Gamma), then largest slack in (19) ({shown})"
    good = {k: d for k, d in tried.items() if d.gains["kappa"] < 1 and d.gains["psi_lower"] > 0}
    skipped = {k: notes.get(k) or (f"kappa {float(kappas[k]):.4g} >= 1" if k in kappas else
                                   "one state: the same V as inf_norm")
               for k in KINDS if k not in good}
    return Derived(best.lyapunov, best.gains, best.proof, why, kappas, good, skipped)


def network_radius(quotient, slopes):
    """Return the network's r(Γ) (23) and the slack of (19), in floats.

    r(Γ) is the largest cycle geometric mean of the edge gains (22) over
    the whole quotient (Karp's theorem, all start nodes at once, in the
    log domain); 0 when no cycle has positive gains. The slack is
    min_i (1 − κ_i − ρ_wi max_j α̲_j⁻¹) / γ̂_i over the nodes i and their
    in-neighbours j: the largest η^x that (19) allows at ϖ = ϑ/α̲⁻¹ = 1,
    φ = 0 and η^u = 0, for the node that forces the finest grid.

    Parameters
    ----------
    quotient : certify.check.network.Quotient
    slopes : dict
        Class name -> dict of the seven slopes: a node's own class name
        (``room[r0]`` for a node bound by a table), else its unbound name.

    Returns
    -------
    (float, float)
    """
    names = list(quotient.nodes)
    index = {n: k for k, n in enumerate(names)}
    g = [slopes.get(quotient.nodes[n].cls.name) or slopes[quotient.nodes[n].cls.name.partition("[")[0]]
         for n in names]
    alpha_inv = [float(c["ell"] / c["psi_lower"]) for c in g]
    own = [float(c["rho_w"] / (1 - c["kappa"])) for c in g]
    tgt, src, logw, worst = [], [], [], [0.0] * len(names)
    for e in quotient.edges:
        i, j = index[e.target], index[e.source]
        worst[i] = max(worst[i], alpha_inv[j])
        if own[i] * alpha_inv[j] > 0:
            tgt.append(i), src.append(j), logw.append(math.log(own[i] * alpha_inv[j]))
    slack = min((float(1 - c["kappa"] - c["rho_w"] * w) / float(c["gamma_hat"])
                 for c, w in zip(g, worst)), default=math.inf)
    n = len(names)
    if not tgt:
        return 0.0, slack
    tgt, src, logw = np.array(tgt), np.array(src), np.array(logw)
    walks = [np.zeros(n)]            # walks[k][v]: the heaviest k-edge walk ending at v
    for _ in range(n):
        nxt = np.full(n, -np.inf)
        np.maximum.at(nxt, tgt, walks[-1][src] + logw)
        walks.append(nxt)
    last, best = walks[n], -np.inf
    with np.errstate(invalid="ignore"):
        ratios = np.array([(last - walks[k]) / (n - k) for k in range(n)])
    ratios[np.isnan(ratios)] = np.inf
    finite = np.isfinite(last)
    if finite.any():
        best = ratios[:, finite].min(axis=0).max()
    return (math.exp(best) if np.isfinite(best) else 0.0), slack


def _fixed_slopes(quotient, derived):
    """Return the slopes of every node class a choice does not change, or None."""
    from ..check.gains import coefficients
    out = {}
    for node in quotient.nodes.values():
        name = node.cls.name
        if name in out or name.partition("[")[0] in derived:
            continue
        coef, _ = coefficients(node.cls)
        if coef is None or coef.psi_lower <= 0 or coef.kappa >= 1:
            return None
        out[name] = {g: getattr(coef, g) for g in GAIN_NAMES}
    return {**out, **{c: d.gains for c, d in derived.items()}}


def _rank(score, kinds):
    """Order key: smaller r(Γ), then larger slack, then kinds toward inf_norm."""
    r, slack = score
    return (round(math.log(r), 9) if r > 0 else -math.inf, -slack,
            tuple(KINDS.index(k) for k in kinds))


def choose_kinds(network, derived):
    """Choose, per ``auto`` class, the kind of V whose design is best.

    Best is the network's: the smallest r(Γ) (23) over the quotient with
    every class's gains, then the largest slack of (19)
    (`network_radius`), ties to ``inf_norm``. With at most
    `MAX_COMBINATIONS` combinations every one is compared; otherwise
    each class in turn takes its best kind with the others fixed, until
    nothing changes. Above `MAX_CHOICE_NODES` quotient nodes, or when a
    written gain is not c·r, each class keeps its own ranking by its
    edge gain (22), and the reason says so.

    Parameters
    ----------
    network : certify.check.network.Network
    derived : dict
        Class name -> `Derived`, every class whose gains were derived;
        the ``auto`` ones carry their ``candidates``.

    Returns
    -------
    dict
        Class name -> (kind, reason) for every ``auto`` class.
    """
    auto = {c: d.candidates for c, d in derived.items() if d.candidates}
    if not auto:
        return {}
    quotient = network.quotient()
    fixed = None if len(quotient.nodes) > MAX_CHOICE_NODES else _fixed_slopes(quotient, derived)
    if fixed is None:
        why = (f"the quotient has {len(quotient.nodes)} > {MAX_CHOICE_NODES} nodes"
               if len(quotient.nodes) > MAX_CHOICE_NODES else
               "a written gain is not c·r, or its κ is not below 1")
        return {c: (derived[c].lyapunov["kind"], f"{derived[c].reason}; the network's r(Γ) "
                    f"was not compared ({why}), so each class's own edge gain (22) ranked")
                for c in auto}
    names = sorted(auto)

    def score(pick):
        return network_radius(quotient, {**fixed, **{c: auto[c][k].gains
                                                     for c, k in pick.items()}})
    cache = {}

    def key(pick):
        t = tuple(pick[c] for c in names)
        if t not in cache:
            cache[t] = score(pick)
        return _rank(cache[t], t)
    if math.prod(len(auto[c]) for c in names) <= MAX_COMBINATIONS:
        import itertools
        picks = [dict(zip(names, t)) for t in itertools.product(*(list(auto[c]) for c in names))]
        pick = min(picks, key=key)
    else:
        pick = {c: derived[c].lyapunov["kind"] for c in names}
        for _ in range(2 * len(names)):
            before = dict(pick)
            for c in names:
                pick[c] = min(auto[c], key=lambda k: key({**pick, c: k}))
            if pick == before:
                break
    r, slack = cache[tuple(pick[c] for c in names)]
    out = {}
    for c in names:
        others = []
        for k in sorted(auto[c], key=KINDS.index):
            if k != pick[c]:
                key({**pick, c: k})
                ro, so = cache[tuple({**pick, c: k}[n] for n in names)]
                others.append(f"{k}: r(Γ) {ro:.6g}, slack {so:.6g}")
        kappas = ", ".join(f"{k} {float(d.gains['kappa']):.4g}" for k, d in
                           sorted(auto[c].items(), key=lambda kv: KINDS.index(kv[0])))
        out[c] = (pick[c], f"chose {pick[c]}: the network's r(Γ) is {r:.6g} and the slack "
                  f"of (19) {slack:.6g} with it (smallest r(Γ), then largest slack, ties to "
                  f"inf_norm); " + "; ".join(others + [f"{k}: {w}" for k, w in
                                                       derived[c].skipped.items()])
                  + f"; κ by kind: {kappas}")
    return out

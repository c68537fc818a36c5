"""A certificate as one self-contained HTML page, or LaTeX tables.

`render_html` lays out what the kernel proved: the verdict (with the
payload sha256 and the key fingerprint), the quotient graph, the
parameters, each obligation family with its tightest slack, the winning
domains of the controllers, a simulation and the optimality statement.
Figures are inline SVG or base64 PNG drawn with matplotlib; the page
needs no network and no JavaScript. Nothing here decides validity: the
verdict is the one `certify.check.verify.check_certificate` returned.

Large quotients (more than `DRAW_NODES` nodes) are summarized: the graph
is described, not drawn, and the parameter table lists the tightest
`TIGHTEST` nodes, so a report of 10^5 nodes stays a few megabytes.
"""

from __future__ import annotations

import base64
import html
import io
import json
from dataclasses import dataclass, field
from fractions import Fraction

from . import slack as slack_mod
from .check.errors import FormatError
from .explain import detail

__all__ = ["ReportInput", "render_html", "render_tex", "read_trajectories",
           "DRAW_NODES", "TIGHTEST", "SECTIONS", "MAX_TRAJECTORY_BYTES"]

DRAW_NODES = 60          # quotients up to this size are drawn
TABLE_NODES = 200        # and tabulated in full
TIGHTEST = 100           # rows of the summary table of a larger one
MAX_PLOTS = 40           # winning-domain figures
MAX_TRAJECTORY_BYTES = 256 << 20
SECTIONS = ("verdict", "graph", "parameters", "obligations", "controllers", "simulation",
            "optimality")
_COLOURS = ["#4e79a7", "#f28e2b", "#59a14f", "#b07aa1", "#76b7b2", "#edc948", "#ff9da7",
            "#9c755f", "#bab0ac", "#e15759"]


@dataclass(frozen=True)
class ReportInput:
    """Everything a report shows, gathered by ``certify report``.

    Attributes
    ----------
    cert : str
        The certificate's file name.
    verdict : certify.check.verify.Verdict
        The kernel's verdict, computed for this report.
    keyid : str
        sha256 of the raw public key that was checked against.
    quotient : Quotient or None
        The quotient of the signed network (None if the signature failed).
    controllers : dict
        Node -> LocalController (may be empty).
    checks : dict
        Node -> (safe, one-line message) from the kernel's controller check.
    simulation : dict or None
        A ``certify-trajectories/1`` document.
    version : str
        ``certify --version``.
    """

    cert: str
    verdict: object
    keyid: str
    quotient: object = None
    controllers: dict = field(default_factory=dict)
    checks: dict = field(default_factory=dict)
    simulation: object = None
    version: str = ""


# -- small helpers ------------------------------------------------------------

def _e(text):
    return html.escape(str(text), quote=True)


def _q(x):
    if x is None:
        return "—"
    x = Fraction(x)
    text = str(x.numerator) if x.denominator == 1 else f"{x.numerator}/{x.denominator}"
    if len(text) > 24:
        text = f"≈ {float(x):.6g}"
    return text


def _qf(x):
    """A rational and, when not an integer, its decimal."""
    if x is None:
        return "—"
    x = Fraction(x)
    return _q(x) if x.denominator == 1 else f"{_q(x)} (≈ {float(x):.4g})"


def _png(fig, dpi=90):
    import matplotlib.pyplot as plt

    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi)
    plt.close(fig)
    data = base64.b64encode(buf.getvalue()).decode("ascii")
    return f'<img alt="figure" src="data:image/png;base64,{data}">'


def _svg(fig):
    import matplotlib
    import matplotlib.pyplot as plt

    buf = io.StringIO()
    with matplotlib.rc_context({"svg.fonttype": "none", "svg.hashsalt": "certify"}):
        fig.savefig(buf, format="svg")
    plt.close(fig)
    text = buf.getvalue()
    return text[text.index("<svg"):]


def _plt():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def read_trajectories(path):
    """Read a ``certify-trajectories/1`` file, bounded and shape-checked.

    Raises
    ------
    FormatError
        If the file is unreadable, too large or not in that format.
    """
    from .simulation import TRAJECTORY_FORMAT

    try:
        with open(path, "rb") as fh:
            data = fh.read(MAX_TRAJECTORY_BYTES + 1)
    except OSError as err:
        raise FormatError(f"cannot read: {err.strerror}", file=str(path)) from None
    if len(data) > MAX_TRAJECTORY_BYTES:
        raise FormatError(f"larger than {MAX_TRAJECTORY_BYTES} bytes", file=str(path))
    try:
        doc = json.loads(data)
    except (ValueError, RecursionError):
        raise FormatError("not JSON", file=str(path),
                          fix="pass the file certify simulate --trajectories wrote") from None
    if not isinstance(doc, dict) or doc.get("format") != TRAJECTORY_FORMAT:
        raise FormatError("not a trajectory file", file=str(path), key="format",
                          value=repr(doc.get("format") if isinstance(doc, dict) else doc)[:40],
                          fix=f"expected format {TRAJECTORY_FORMAT!r} (docs/trajectories.md)")
    cells, states = doc.get("cells"), doc.get("states")
    if not isinstance(cells, list) or not isinstance(states, list) or not states \
            or not all(isinstance(s, list) and len(s) == len(cells) for s in states) \
            or not all(isinstance(c, dict) and isinstance(c.get("safe_set"), list)
                       for c in cells):
        raise FormatError("cells and states do not match: every step needs one state per "
                          "cell", file=str(path), key="states")
    if not isinstance(doc.get("violations", []), list):
        raise FormatError("violations must be a list of [step, cell]", file=str(path),
                          key="violations")
    return doc


# -- sections -----------------------------------------------------------------

def _verdict(inp):
    v = inp.verdict
    n, k = sum(v.counts.values()), len(v.unverified)
    if v.valid:
        word, css = "VALID", "ok"
        why = (f"the signature verifies and all {n - k} verified obligations hold"
               + (f"; {k} claim(s) unverified: {', '.join(v.unverified)}" if k else ""))
    else:
        word, css = "INVALID", "bad"
        why = "; ".join(list(v.problems) + [f"{o.id} fails" for o in v.failed][:20])
    rows = [("certificate", inp.cert), ("payload sha256", v.payload_sha256),
            ("key fingerprint (keyid, sha256 of the raw key)", inp.keyid),
            ("obligations", f"{n} discharged, {len(v.failed)} fail, {k} unverified"),
            ("checked by", f"certify {inp.version} kernel (certify.check), run by this report")]
    out = [f'<p class="verdict {css}">{word}</p>', f"<p>{_e(why)}</p>", _table(
        ["", ""], [[a, f"<code>{_e(b)}</code>"] for a, b in rows], raw=True)]
    if not v.valid:
        from .explain import describe

        items = [_e(p) for p in v.problems] + [_e(describe(o, v.quotient)) for o in v.failed[:50]]
        out.append("<h3>Why</h3><ul>" + "".join(f"<li>{i}</li>" for i in items) + "</ul>")
    return "".join(out)


def _table(head, rows, raw=False, css=""):
    cell = (lambda x: str(x)) if raw else _e
    out = [f'<table class="{css}"><thead><tr>' + "".join(f"<th>{_e(h)}</th>" for h in head)
           + "</tr></thead><tbody>"]
    for r in rows:
        out.append("<tr>" + "".join(f"<td>{cell(x)}</td>" for x in r) + "</tr>")
    out.append("</tbody></table>")
    return "".join(out)


def _scc_colour(quotient, components):
    return {n: _COLOURS[k % len(_COLOURS)] for k, scc in enumerate(components) for n in scc}


def _layout(quotient, components):
    import math

    import networkx as nx

    cond = nx.DiGraph()
    where = {n: k for k, scc in enumerate(components) for n in scc}
    cond.add_nodes_from(range(len(components)))
    cond.add_edges_from((where[e.source], where[e.target]) for e in quotient.edges
                        if where[e.source] != where[e.target])
    pos = {}
    for x, gen in enumerate(nx.topological_generations(cond)):
        y = 0.0
        for k in sorted(gen):
            scc = components[k]
            r = 0.0 if len(scc) == 1 else 0.35 + 0.08 * len(scc)
            for m, n in enumerate(scc):
                a = 2 * math.pi * m / len(scc) + math.pi / 2
                pos[n] = (3.0 * x + r * math.cos(a), y - r - r * math.sin(a))
            y -= 2 * r + 1.2
    return pos


def _graph(inp, gamma, critical):
    q = inp.quotient
    components = q.sccs
    nontrivial = [s for s in components if len(s) > 1 or any(
        e.source == e.target == s[0] for e in q.edges)]
    text = (f"<p>{len(q.nodes)} nodes, {len({(e.target, e.source) for e in q.edges})} "
            f"influence pairs, {len(components)} strongly connected components "
            f"({len(nontrivial)} with a cycle). An arrow j → i means j influences i; "
            "its label is γ<sub>ij</sub> = ρ<sub>w,i</sub> / ((1 − κ<sub>i</sub>) "
            "α̲<sub>j</sub>) of (22). Colours mark the SCCs; the red cycle of each SCC is its "
            "critical cycle (the largest geometric mean of γ, which λ<sub>k</sub> must "
            "exceed or equal).</p>")
    if len(q.nodes) > DRAW_NODES:
        rows = sorted(critical.items(), key=lambda kv: -kv[1][1])[:20]
        return text + ("<p>The graph is too large to draw; its critical cycles, largest "
                       "mean first:</p>" + _table(["SCC size", "critical cycle", "mean γ"], [
                           [len(s), " ← ".join(c + c[:1]), f"{m:.6g}"] for s, (c, m) in rows]))
    import networkx as nx

    plt = _plt()
    pos = _layout(q, components)
    colour = _scc_colour(q, components)
    hot = set()
    for cycle, _ in critical.values():
        hot |= {(cycle[(k + 1) % len(cycle)], cycle[k]) for k in range(len(cycle))}
    g = nx.DiGraph()
    g.add_nodes_from(q.nodes)
    g.add_edges_from({(e.source, e.target) for e in q.edges})
    xs = [p[0] for p in pos.values()]
    ys = [p[1] for p in pos.values()]
    w = min(16.0, 2.5 + 1.6 * (max(xs) - min(xs)))
    h = min(14.0, 2.0 + 1.1 * (max(ys) - min(ys)))
    fig, ax = plt.subplots(figsize=(w, h), layout="constrained")
    ax.set_axis_off()
    nx.draw_networkx_nodes(g, pos, ax=ax, node_color=[colour[n] for n in g.nodes],
                           node_size=900, edgecolors="black", linewidths=0.6)
    nx.draw_networkx_labels(g, pos, ax=ax, font_size=7)
    for hot_edge in (False, True):
        edges = [e for e in g.edges if (e in hot) == hot_edge]
        nx.draw_networkx_edges(g, pos, edgelist=edges, ax=ax, node_size=900,
                               edge_color="#d62728" if hot_edge else "#555555",
                               width=2.4 if hot_edge else 1.0, arrowsize=12,
                               connectionstyle="arc3,rad=0.12")
    labels = {(j, i): _q(gamma[(i, j)]) for (i, j) in gamma if i != j}
    nx.draw_networkx_edge_labels(g, pos, edge_labels=labels, ax=ax, font_size=7,
                                 connectionstyle="arc3,rad=0.12", label_pos=0.4)
    for (i, j), gv in gamma.items():
        if i == j:   # a self-loop's label sits above its node
            ax.annotate(f"γ={_q(gv)}", pos[i], xytext=(0, 22), textcoords="offset points",
                        ha="center", fontsize=7,
                        color="#d62728" if (i, i) in hot else "black")
    ax.margins(0.12)
    return text + f'<div class="figure">{_svg(fig)}</div>'


def _phi(p):
    return ", ".join(f"{j}: {_q(v)}" for j, v in p["phi"].items() if v != 0) or ""


def _parameters(inp, params, margins):
    nodes = sorted(params.nodes)
    per_node = slack_mod.node_slack(margins)
    head = ["node", "class", "ϖ_i", "ϑ_i", "η^x_i", "η^x_i max (19)", "η^u_i", "φ_ij ≠ 0",
            "tightest slack"]

    def row(n):
        p = params.nodes[n]
        s = per_node.get(n)
        return [n, inp.quotient.nodes[n].cls.name, _q(p["varpi"]), _q(p["vartheta"]),
                _q(p["eta_x"]), _q(p["eta_x_max"]), _q(p["eta_u"]), _phi(p),
                "" if s is None else f"{_q(s[0])} ({s[1].partition(':')[0]})"]

    out = [f"<p>Precision ϖ = <b>{_q(params.precision)}</b>; guaranteed output mismatch "
           f"ε = <b>{_q(params.epsilon)}</b> (8).</p>"]
    if len(nodes) <= TABLE_NODES:
        out.append(_table(head, [row(n) for n in nodes]))
    else:
        tight = sorted(nodes, key=lambda n: (per_node[n][2] if n in per_node else [], n))
        distinct = {tuple(sorted((k, str(v)) for k, v in params.nodes[n].items()
                                 if k != "phi")) for n in nodes}
        out.append(f"<p>{len(nodes)} nodes with {len(distinct)} distinct parameter rows "
                   f"(φ aside). The {TIGHTEST} nodes with the smallest slack over (19), (14), "
                   "(13) and the grid span, smallest first:</p>")
        out.append(_table(head, [row(n) for n in tight[:TIGHTEST]]))
    out.append("<h3>Small gain (26), per SCC</h3>")
    rows = []
    for scc, lam, sigma in sorted(params.small_gain, key=lambda t: t[0])[:TABLE_NODES]:
        vals = sorted(set(sigma.values()))
        shown = (", ".join(f"{n}: {_q(sigma[n])}" for n in scc) if len(scc) <= 6 else
                 f"{len(vals)} values in [{_q(vals[0])}, {_q(vals[-1])}]")
        rows.append(["{" + ", ".join(scc[:6]) + (", …" if len(scc) > 6 else "") + "}",
                     len(scc), _q(lam), shown])
    out.append(_table(["SCC k", "nodes", "λ_k", "σ_k"], rows))
    if len(params.small_gain) > TABLE_NODES:
        out.append(f"<p>… and {len(params.small_gain) - TABLE_NODES} more SCCs.</p>")
    return "".join(out)


def _obligations(inp, fams):
    rows = []
    for f in fams:
        t = f.tightest
        rows.append([f.equation, f.kind, inp.verdict.counts.get(f.kind, f.count),
                     f.failed or "", f.unverified or "",
                     "" if t is None else t.subject, "" if t is None else _qf(t.value),
                     "" if t is None else t.what])
    text = ("<p>Every obligation below was discharged now, in exact rationals, by the "
            "kernel. The slack is right side minus left side of the tightest instance "
            "(0: the inequality is tight; negative: it fails); families without a slack "
            "are qualitative (K∞, the form of a gain).</p>")
    if sum(inp.verdict.counts.values()) > len(inp.verdict.obligations):
        text += ("<p>This network is large: the kernel checked every obligation counted "
                 "here but kept only those that fail and the 100 tightest of each kind.</p>")
    return text + _table(["equation", "family", "count", "fail", "unverified", "tightest",
                          "slack", "slack is"], rows)


def _input_sets(ctrl):
    import numpy as np

    keys, ids = np.unique(ctrl.allowed, axis=0, return_inverse=True)
    names = []
    for key in keys:
        js = np.flatnonzero(key)
        names.append("none (losing)" if not len(js) else "{" + ", ".join(
            "(" + ", ".join(_q(v) for v in ctrl.inputs[j]) + ")" if len(ctrl.inputs[j]) != 1
            else _q(ctrl.inputs[j][0]) for j in js) + "}")
    return np.asarray(ids).reshape(-1), names


def _domain_figure(ctrl, node):
    import numpy as np
    from matplotlib.colors import ListedColormap
    from matplotlib.patches import Patch, Rectangle

    plt = _plt()
    g = ctrl.grid
    ids, names = _input_sets(ctrl)
    order = sorted(range(len(names)), key=lambda k: (names[k] != "none (losing)", names[k]))
    rank = np.empty(len(names), dtype=int)
    rank[order] = np.arange(len(names))
    ids = rank[ids]
    names = [names[k] for k in order]
    palette = (["#e8e8e8"] if names and names[0] == "none (losing)" else []) + _COLOURS
    cmap = ListedColormap((palette * (len(names) // len(palette) + 1))[:max(len(names), 1)])
    eta = [float(e) for e in g.eta]
    lo = [(f - 0.5) * e for f, e in zip(g.first, eta)]
    hi = [(f + c - 0.5) * e for f, c, e in zip(g.first, g.count, eta)]
    safe = [(float(a), float(b)) for a, b in node.safe_set]
    dims = len(eta)
    legend = [Patch(color=cmap(k), label=n) for k, n in enumerate(names[:12])]
    if dims == 1:
        fig, ax = plt.subplots(figsize=(8, 1.6), layout="constrained")
        ax.imshow(ids[None, :], aspect="auto", cmap=cmap, vmin=-0.5, vmax=len(names) - 0.5,
                  extent=(lo[0], hi[0], 0, 1), interpolation="nearest")
        for v in safe[0]:
            ax.axvline(v, color="black", ls="--", lw=1)
        ax.set_yticks([])
        ax.set_xlabel(f"{node.cls.states[0]}  (dashed: safe set; colour: allowed inputs "
                      f"{node.cls.inputs and ', '.join(node.cls.inputs)})")
    else:
        pairs = [(0, 1)] if dims == 2 else [(a, b) for a in range(min(dims, 3))
                                              for b in range(a + 1, min(dims, 3))]
        fig, axes = plt.subplots(1, len(pairs), figsize=(4.2 * len(pairs), 3.8),
                                 layout="constrained", squeeze=False)
        cube = ids.reshape(tuple(reversed(g.count)))   # first dimension fastest
        win = ctrl.winning.reshape(tuple(reversed(g.count)))
        for ax, (a, b) in zip(axes[0], pairs):
            ra, rb = dims - 1 - a, dims - 1 - b
            if dims == 2:
                img = cube.T                              # [x0, x1]
                ax.imshow(img.T, origin="lower", cmap=cmap, vmin=-0.5,
                          vmax=len(names) - 0.5, extent=(lo[a], hi[a], lo[b], hi[b]),
                          aspect="auto", interpolation="nearest")
            else:
                other = tuple(d for d in range(dims) if d not in (ra, rb))
                share = win.mean(axis=other)
                img = share if ra > rb else share.T       # rows: dim b, cols: dim a
                ax.imshow(img, origin="lower", cmap="Greens", vmin=0, vmax=1,
                          extent=(lo[a], hi[a], lo[b], hi[b]), aspect="auto",
                          interpolation="nearest")
            ax.add_patch(Rectangle((safe[a][0], safe[b][0]), safe[a][1] - safe[a][0],
                                   safe[b][1] - safe[b][0], fill=False, ls="--", lw=1))
            ax.set_xlabel(node.cls.states[a])
            ax.set_ylabel(node.cls.states[b])
        if dims > 2:
            legend = [Patch(color="#2e7d32", label="share of winning cells over the "
                            "other dimensions")]
    fig.legend(handles=legend, loc="outside right upper", fontsize=7, frameon=False)
    return _png(fig)


def _controllers(inp):
    if not inp.controllers:
        return "<p>No controllers were given (<code>--controllers DIR</code>).</p>"
    out = ["<p>Each local controller was checked now by the kernel "
           "(<code>certify check-controller</code>) against this certificate. The figure "
           "shows the node's state set: every cell of the controller's grid coloured by "
           "the set of inputs it allows (grey: not winning), the safe set dashed.</p>"]
    rows = [[n, "SAFE" if ok else "UNSAFE", msg] for n, (ok, msg) in sorted(inp.checks.items())]
    out.append(_table(["node", "kernel check", "detail"], rows))
    for k, node in enumerate(sorted(inp.controllers)):
        if k >= MAX_PLOTS:
            out.append(f"<p>… {len(inp.controllers) - MAX_PLOTS} more controllers not "
                       "drawn.</p>")
            break
        ctrl = inp.controllers[node]
        if inp.quotient is None or node not in inp.quotient.nodes:
            continue
        wins = int(ctrl.winning.sum())
        out.append(f"<h3>{_e(node)}</h3><p>{wins} of {ctrl.grid.size} cells winning, "
                   f"{len(ctrl.inputs)} input values.</p>")
        out.append(f'<div class="figure">{_domain_figure(ctrl, inp.quotient.nodes[node])}</div>')
    return "".join(out)


def _simulation(inp):
    doc = inp.simulation
    if doc is None:
        return ("<p>No simulation was given (<code>certify simulate --trajectories FILE</code>, "
                "then <code>--simulation FILE</code>).</p>")
    import numpy as np

    plt = _plt()
    cells, states = doc["cells"], doc["states"]
    groups = {}
    for k, c in enumerate(cells):
        groups.setdefault(str(c.get("subnet", c.get("node", ""))), []).append(k)
    names = list(groups)[:8]
    cols = 2 if len(names) > 1 else 1
    rows = (len(names) + cols - 1) // cols
    fig, axes = plt.subplots(rows, cols, figsize=(6 * cols, 2.8 * rows), layout="constrained",
                             squeeze=False)
    t = np.arange(len(states))
    bad = {}
    for step, k in (v for v in doc.get("violations", []) if isinstance(v, list) and len(v) == 2):
        bad.setdefault(k, []).append(step)
    for ax, name in zip(axes.ravel(), names):
        ks = groups[name]
        pick = sorted({ks[int(p)] for p in np.linspace(0, len(ks) - 1, min(4, len(ks)))})
        for k in pick:
            ys = [s[k][0] if s[k] else np.nan for s in states]
            ax.plot(t, ys, lw=1.1, label=str(cells[k].get("label", k)))
            for step in bad.get(k, []):
                ax.plot([step], [ys[step]], "x", color="#d62728")
        lo, hi = cells[ks[0]]["safe_set"][0]
        ax.axhspan(lo, hi, color="#59a14f", alpha=0.08)
        for v in (lo, hi):
            ax.axhline(v, color="black", ls="--", lw=0.8)
        ax.set_title(f"{name}: first state", fontsize=9)
        ax.set_xlabel("step")
        ax.legend(fontsize=6, loc="upper right", ncol=len(pick))
    for ax in axes.ravel()[len(names):]:
        ax.set_axis_off()
    n_bad = len(doc.get("violations", []))
    text = (f"<p>{len(cells)} cells, {doc.get('steps', len(states) - 1)} steps, seed "
            f"{_e(doc.get('seed'))}: <b>{n_bad}</b> safety violations, "
            f"{_e(doc.get('domain_exits', '?'))} exits from a controller's domain. "
            "Dashed: the safe set; × marks a violation.</p>")
    sha = doc.get("payload_sha256")
    if sha and sha != inp.verdict.payload_sha256:
        text += ('<p class="bad">This simulation was run for another certificate '
                 f"(payload sha256 {_e(str(sha)[:16])}…).</p>")
    return text + f'<div class="figure">{_png(fig)}</div>'


def _optimality(inp):
    payload = inp.verdict.payload or {}
    opt = payload.get("optimality")
    if not isinstance(opt, dict):
        return "<p>The certificate makes no optimality claim (<code>certify design "\
               "--optimize</code> adds one).</p>"
    obs = [o for o in inp.verdict.obligations if o.kind == "optimality"]
    ok = bool(obs) and all(o.holds is True for o in obs)
    out = [f'<p class="{"ok" if ok else "bad"}">{"Verified" if ok else "NOT verified"} by the '
           "kernel (LP duality):</p>",
           f"<blockquote>{_e(opt.get('statement', ''))}</blockquote>",
           _table(["obligation", "holds", "detail"],
                  [[o.id, o.holds, detail(o)] for o in obs])]
    design = payload.get("design") if isinstance(payload.get("design"), dict) else {}
    a1 = design.get("algorithm1") if isinstance(design.get("algorithm1"), dict) else {}
    kind, value = opt.get("objective"), opt.get("value")
    gap = None
    try:
        v = Fraction(str(value))
        if kind == "precision" and "precision" in a1:
            other = Fraction(str(a1["precision"]))
            gap = ("ϖ", other, v, other - v)
        elif kind == "grid" and "eta_x_min" in a1:
            other = Fraction(str(a1["eta_x_min"]))
            gap = ("min η^x", other, v, v - other)
        elif kind == "cells" and "cells" in a1:
            other = Fraction(str(a1["cells"]))
            gap = ("cells per period", other, v, other - v)
    except (ValueError, ZeroDivisionError, TypeError):
        gap = None
    if gap:
        what, other, v, d = gap
        rel = f" ({float(d / other):.1%} of Algorithm 1's)" if other else ""
        out.append(f"<p>Gap to Algorithm 1 ({_e(what)}): Algorithm 1 gives {_qf(other)}, the "
                   f"optimum is {_qf(v)}; the optimum is better by {_qf(d)}{rel}. "
                   "Algorithm 1's figures are the certificate's word (informative).</p>")
    elif a1:
        out.append(f"<p>Algorithm 1: {_e(a1.get('note', json.dumps(a1)[:200]))}</p>")
    if design.get("summary"):
        out.append(f"<p>{_e(design['summary'])}</p>")
    return "".join(out)


_CSS = """
body{font-family:system-ui,-apple-system,'Segoe UI',sans-serif;margin:2em auto;max-width:1200px;
 padding:0 1em;color:#222;background:#fff}
h1{font-size:1.6em}h2{border-bottom:2px solid #4e79a7;padding-bottom:.2em;margin-top:2em}
table{border-collapse:collapse;margin:.5em 0;font-size:.85em}
td,th{border:1px solid #ccc;padding:.25em .5em;text-align:left;vertical-align:top}
th{background:#f0f3f8}tbody tr:nth-child(even){background:#fafafa}
.verdict{font-size:2.4em;font-weight:bold;margin:.2em 0}
.ok{color:#1b7a2e}.bad{color:#b3261e}
code{font-size:.9em;word-break:break-all}
.figure svg,.figure img{max-width:100%;height:auto}
blockquote{border-left:4px solid #59a14f;margin:.5em 0;padding:.3em 1em;background:#f5faf5}
nav a{margin-right:1em}
"""

_TITLES = {"verdict": "Verdict", "graph": "Quotient graph", "parameters": "Parameters",
           "obligations": "Obligations", "controllers": "Winning domains",
           "simulation": "Simulation", "optimality": "Optimality"}


def _parameters_of(v, quotient):
    """Return the numbers the check read (a table network's come from its CSV)."""
    from .check.obligations import read_parameters
    return v.parameters if v.parameters is not None else read_parameters(v.payload, quotient)


def render_html(inp, progress=None):
    """Return the report as one self-contained HTML document.

    Parameters
    ----------
    inp : ReportInput
    progress : callable, optional
        Called with each section's name as it is rendered.
    """
    v = inp.verdict
    body = {}
    tick = progress or (lambda name: None)
    tick("verdict")
    body["verdict"] = _verdict(inp)
    if v.payload is None or inp.quotient is None:
        skipped = "<p>Not shown: the signature does not verify, so nothing in the " \
                  "payload can be trusted.</p>"
        for name in SECTIONS[1:]:
            body[name] = skipped
    else:
        params = _parameters_of(v, inp.quotient)
        margins = slack_mod.slacks(v.payload, inp.quotient, params)
        gamma = slack_mod.edge_gains(inp.quotient)
        critical = slack_mod.critical_cycles(inp.quotient, gamma)
        tick("graph")
        body["graph"] = _graph(inp, gamma, critical)
        tick("parameters")
        body["parameters"] = _parameters(inp, params, margins)
        tick("obligations")
        body["obligations"] = _obligations(inp, slack_mod.families(v, margins))
        tick("controllers")
        body["controllers"] = _controllers(inp)
        tick("simulation")
        body["simulation"] = _simulation(inp)
        tick("optimality")
        body["optimality"] = _optimality(inp)
    nav = "".join(f'<a href="#{s}">{_TITLES[s]}</a>' for s in SECTIONS)
    parts = [f'<section id="{s}"><h2>{_TITLES[s]}</h2>{body[s]}</section>' for s in SECTIONS]
    word = "VALID" if v.valid else "INVALID"
    return ("<!DOCTYPE html>\n"
            f'<html lang="en"><head><meta charset="utf-8"><title>certify report: {word} '
            f"{_e(inp.cert)}</title>"
            f'<meta name="generator" content="certify {_e(inp.version)}">'
            f"<style>{_CSS}</style></head><body>"
            f"<h1>certify report: <code>{_e(inp.cert)}</code></h1>"
            f"<nav>{nav}</nav>{''.join(parts)}"
            f"<footer><p>Written by certify {_e(inp.version)}. The verdict above is the "
            "kernel's, recomputed when this file was written; re-run <code>certify check "
            "CERT --pub PUB</code> to confirm it.</p></footer></body></html>\n")


# -- LaTeX --------------------------------------------------------------------

def _tex_escape(text):
    out = str(text)
    for a, b in (("\\", r"\textbackslash{}"), ("_", r"\_"), ("&", r"\&"), ("%", r"\%"),
                 ("#", r"\#"), ("$", r"\$"), ("{", r"\{"), ("}", r"\}")):
        out = out.replace(a, b) if a != "\\" else out.replace(a, "\0")
    return out.replace("\0", r"\textbackslash{}")


def _tq(x):
    if x is None:
        return "--"
    x = Fraction(x)
    if x.denominator == 1:
        return f"${x.numerator}$"
    if len(str(x)) > 24:
        return f"$\\approx {float(x):.6g}$"
    sign = "-" if x < 0 else ""
    return f"${sign}{abs(x.numerator)}/{x.denominator}$"


def render_tex(inp):
    """Return the parameter table and obligation summary as LaTeX.

    Plain ``tabular`` environments with a ``booktabs``-free layout, so the
    output pastes into any paper; rationals are written ``p/q``.
    """
    v = inp.verdict
    word = "VALID" if v.valid else "INVALID"
    out = [f"% certify {inp.version} report of {inp.cert}",
           f"% verdict: {word}; payload sha256 {v.payload_sha256}; keyid {inp.keyid}"]
    if v.payload is None or inp.quotient is None:
        out.append("% the signature does not verify: no tables")
        return "\n".join(out) + "\n"
    params = _parameters_of(v, inp.quotient)
    margins = slack_mod.slacks(v.payload, inp.quotient, params)
    per_node = slack_mod.node_slack(margins)
    nodes = sorted(params.nodes)
    if len(nodes) > TIGHTEST:
        nodes = sorted(nodes, key=lambda n: (per_node[n][2] if n in per_node else [], n))
        nodes = nodes[:TIGHTEST]
        out.append(f"% {len(params.nodes)} nodes: the {TIGHTEST} with the smallest slack")
    out += [r"\begin{table}[ht]", r"\centering",
            f"\\caption{{Certified parameters: $\\varpi = {_tq(params.precision)[1:-1]}$, "
            f"$\\varepsilon = {_tq(params.epsilon)[1:-1]}$.}}",
            r"\begin{tabular}{llllll}", r"\hline",
            r"node & $\varpi_i$ & $\vartheta_i$ & $\eta^x_i$ & $\eta^u_i$ & "
            r"$\phi_{ij} \neq 0$ \\", r"\hline"]
    for n in nodes:
        p = params.nodes[n]
        phi = ", ".join(f"{_tex_escape(j)}: {_tq(x)}" for j, x in p["phi"].items() if x != 0)
        out.append(f"{_tex_escape(n)} & {_tq(p['varpi'])} & {_tq(p['vartheta'])} & "
                   f"{_tq(p['eta_x'])} & {_tq(p['eta_u'])} & {phi} \\\\")
    out += [r"\hline", r"\end{tabular}", r"\end{table}", "",
            r"\begin{table}[ht]", r"\centering", r"\caption{Small-gain certificates (26).}",
            r"\begin{tabular}{lll}", r"\hline", r"SCC & $\lambda_k$ & $\sigma_k$ \\", r"\hline"]
    for scc, lam, sigma in sorted(params.small_gain, key=lambda t: t[0])[:TIGHTEST]:
        vals = sorted(set(sigma.values()))
        sig = ", ".join(_tq(x) for x in vals[:4]) + (", \\dots" if len(vals) > 4 else "")
        name = ", ".join(_tex_escape(n) for n in scc[:4]) + (", \\dots" if len(scc) > 4 else "")
        out.append(f"\\{{{name}\\}} & {_tq(lam)} & {sig} \\\\")
    out += [r"\hline", r"\end{tabular}", r"\end{table}", "",
            r"\begin{table}[ht]", r"\centering",
            f"\\caption{{Obligations discharged by the certify kernel: {word}.}}",
            r"\begin{tabular}{lllrl}", r"\hline",
            r"equation & family & tightest & count & slack \\", r"\hline"]
    for f in slack_mod.families(v, margins):
        t = f.tightest
        out.append(f"{_tex_escape(f.equation).replace('–', '--')} & {_tex_escape(f.kind)} & "
                   f"{'' if t is None else _tex_escape(t.subject)} & "
                   f"{v.counts.get(f.kind, f.count)} & "
                   f"{'' if t is None else _tq(t.value)} \\\\")
    out += [r"\hline", r"\end{tabular}", r"\end{table}"]
    return "\n".join(out) + "\n"

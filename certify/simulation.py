"""Closed-loop simulation of a truncated network under (32).

`truncate` cuts the infinite network to the cells 1..N of every
sub-network plus the finite nodes, wiring each internal input to the
real neighbour when it is in the truncation (following links for the
virtual cells ≤ 0). A neighbour beyond the truncation is "free": by the
assume-guarantee reasoning of the local safety controllers it may be
anywhere in its safe set, and each step it takes a random value there
(a corner of it with probability 1/2, the adversarial case).

`simulate` runs the closed loop: initial states uniformly in random
winning cells of the local controllers, at every step any valid input
chosen at random (the composed controller (32) refined by u = û), and a
runtime monitor that counts every step at which a cell is outside its
safe set (a violation) or outside its controller's domain. Floats are
fine here: the guarantee comes from ``certify check-controller``; the
simulation only illustrates it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .check.network import node_name
from .errors import DesignError

__all__ = ["Truncation", "Run", "truncate", "simulate", "plot_run", "trajectories",
           "write_trajectories", "evaluate_numpy", "TRAJECTORY_FORMAT"]


@dataclass(frozen=True)
class Truncation:
    """A finite truncation of the network.

    Attributes
    ----------
    cells : tuple
        Cell labels (``"G1:3"``, or a finite node name), in order.
    subnet : tuple
        The sub-network of each cell (the node name for a finite node).
    node : tuple
        The quotient node of each cell.
    sources : tuple
        Per cell, per internal-input slot: ``("cell", index)`` into
        `cells`, or ``("free", node)`` for a neighbour beyond the cut.
    """

    cells: tuple
    subnet: tuple
    node: tuple
    sources: tuple


def _resolve(network, ref, index, n):
    """Return the source of a neighbour reference within the truncation."""
    # The kernel's own link resolution; a gap raises the SpecError that names it.
    real = network._real(ref)
    if isinstance(real, str):
        return ("cell", index[real])
    if real[1] <= n:
        return ("cell", index[f"{real[0]}:{real[1]}"])
    return ("free", node_name(network.node_key(real)))


def truncate(network, n):
    """Cut the network to N cells per sub-network plus its finite nodes."""
    if not 1 <= n <= 100_000:
        raise DesignError("the truncation needs 1 to 100000 cells per sub-network",
                          key="--cells", value=n)
    labels, subnets, nodes = [], [], []
    for subnet in network.subnetworks:
        for cell in range(1, n + 1):
            labels.append(f"{subnet}:{cell}")
            subnets.append(subnet)
            nodes.append(node_name(network.node_key((subnet, cell))))
    for name in network.nodes:
        labels.append(name)
        subnets.append(name)
        nodes.append(name)
    index = {label: k for k, label in enumerate(labels)}
    sources = []
    for label, subnet in zip(labels, subnets):
        if label in network.nodes:
            refs = network.nodes[label]["neighbours"]
        else:
            refs = network.neighbours_of(subnet, int(label.partition(":")[2]))
        sources.append(tuple(_resolve(network, r, index, n) for r in refs))
    return Truncation(tuple(labels), tuple(subnets), tuple(nodes), tuple(sources))


def evaluate_numpy(node, env):
    """Evaluate a tree in floats on numpy arrays (the search side only).

    Parameters
    ----------
    node : tuple
        An expression tree.
    env : dict of str to float or numpy.ndarray
        A value (or an array of values) for every free name.
    """
    kind = node[0]
    if kind == "num":
        return float(node[1])
    if kind == "var":
        return env[node[1]]
    if kind == "neg":
        return -evaluate_numpy(node[1], env)
    if kind == "pow":
        return evaluate_numpy(node[1], env) ** node[2]
    if kind == "call":
        vals = [evaluate_numpy(a, env) for a in node[2]]
        if node[1] in ("abs", "sin", "cos", "exp", "log", "sqrt", "tanh"):
            return getattr(np, node[1])(vals[0])
        pick = np.maximum if node[1] == "max" else np.minimum
        out = vals[0]
        for v in vals[1:]:
            out = pick(out, v)
        return out
    a, b = evaluate_numpy(node[1], env), evaluate_numpy(node[2], env)
    return {"add": np.add, "sub": np.subtract, "mul": np.multiply, "div": np.divide}[kind](a, b)


@dataclass(frozen=True)
class Run:
    """The result of a simulation."""

    truncation: Truncation
    states: np.ndarray      # (steps + 1, cells, dims), NaN-padded to the largest dims
    inputs: np.ndarray      # (steps, cells, inputs), NaN-padded
    violations: int         # (cell, step) pairs outside the safe set
    domain_exits: int       # (cell, step) pairs outside the controller's domain
    safe_sets: tuple        # per cell, the safe box as float pairs
    names: tuple = ()       # per cell, (state names, input names) of its class


def _slot_dim(quotient, name, slot):
    source = quotient.slot_sources(name)[slot][0]
    return len(quotient.nodes[source].cls.outputs)


def _sample_box(rng, box, count):
    lo = np.array([float(a) for a, _ in box])
    hi = np.array([float(b) for _, b in box])
    pick = rng.random((count, len(box)))
    corner = rng.random(count) < 0.5
    pick[corner] = np.round(pick[corner])
    return lo + (hi - lo) * pick


def simulate(network, controllers, n, steps, seed=0, progress=False):
    """Simulate the closed loop of a truncation under (32).

    Parameters
    ----------
    network : Network
    controllers : dict
        Quotient node name -> LocalController.
    n : int
        Cells per sub-network.
    steps : int
        Time steps.
    seed : int
        Seed of the random initial states, inputs and free neighbours.
    progress : bool
        Show a tqdm progress bar.

    Returns
    -------
    Run
    """
    if not 1 <= steps <= 1_000_000:
        raise DesignError("steps must be 1 to 1000000", key="--steps", value=steps)
    trunc = truncate(network, n)
    quotient = network.quotient()
    missing = sorted({q for q in trunc.node if q not in controllers})
    if missing:
        raise DesignError("these nodes have no controller", key="--controllers",
                          value=missing[:8],
                          fix="run certify synthesize SPEC --cert CERT --out DIR and pass DIR")
    rng = np.random.default_rng(seed)
    count = len(trunc.cells)
    classes = [quotient.nodes[q].cls for q in trunc.node]
    safe = tuple(tuple((float(a), float(b)) for a, b in quotient.nodes[q].safe_set)
                 for q in trunc.node)
    dims = max(len(c.states) for c in classes)
    m = max(len(c.inputs) for c in classes)
    states = np.full((steps + 1, count, dims), np.nan)
    inputs = np.full((steps, count, max(m, 1)), np.nan)
    groups = {}
    for k, q in enumerate(trunc.node):
        groups.setdefault(q, []).append(k)
    groups = {q: np.array(ks) for q, ks in groups.items()}
    for q, ks in groups.items():          # initial states: random points of winning cells
        ctrl = controllers[q]
        win = np.flatnonzero(ctrl.winning)
        if not len(win):
            raise DesignError(f"the controller of {q} has an empty domain", value=q)
        cells = win[rng.integers(len(win), size=len(ks))]
        for i, k in zip(cells, ks):
            box = ctrl.grid.cell(int(i))
            states[0, k, :len(box)] = [float(a) + (float(b) - float(a)) * rng.random()
                                       for a, b in box]
    # Per group: the truncation index of every cell-sourced slot, -1 when free.
    wiring = {}
    for q, ks in groups.items():
        cls = classes[ks[0]]
        slots = len(trunc.sources[ks[0]])
        src = np.full((len(ks), slots), -1, dtype=np.int64)
        free = []
        for r, k in enumerate(ks):
            for s_, (kind, ref) in enumerate(trunc.sources[k]):
                if kind == "cell":
                    src[r, s_] = ref
                else:
                    free.append((r, s_, ref))
        dims_of = [_slot_dim(quotient, q, s_) for s_ in range(slots)]
        wiring[q] = (src, free, dims_of)
    ydim = max(len(c.outputs) for c in classes)
    violations = exits = 0
    bar = None
    if progress:
        from .progress import bar as progress_bar
        bar = progress_bar(total=steps, desc="simulate", unit="step")
    lo_safe = np.array([[a for a, _ in box] + [np.nan] * (dims - len(box)) for box in safe])
    hi_safe = np.array([[b for _, b in box] + [np.nan] * (dims - len(box)) for box in safe])
    for t in range(steps):
        x = states[t]
        y = np.zeros((count, max(ydim, 1)))
        for q, ks in groups.items():
            cls = classes[ks[0]]
            env = {s_: x[ks, d] for d, s_ in enumerate(cls.states)}
            for d, tree in enumerate(cls.output_map):
                y[ks, d] = np.broadcast_to(evaluate_numpy(tree, env), (len(ks),))
        for q, ks in groups.items():
            cls, ctrl = classes[ks[0]], controllers[q]
            sd = len(cls.states)
            idx = ctrl.cell_of(x[ks, :sd])
            rows = np.where(idx[:, None] >= 0, ctrl.allowed[np.maximum(idx, 0)], False)
            outside = ~rows.any(axis=1)
            exits += int(outside.sum())
            rows[outside] = True              # out of the domain: any input at all
            choice = np.argmax(rng.random(rows.shape) * rows, axis=1)
            alphabet = np.array([[float(v) for v in u] for u in ctrl.inputs]).reshape(
                len(ctrl.inputs), -1)
            u = alphabet[choice]
            src, free, dims_of = wiring[q]
            w = np.zeros((len(ks), len(cls.internal)))
            # Slot s feeds the next outputs of its source (all sources of a slot share
            # their output dimension, which Network.quotient checks).
            col = 0
            for s_, d_s in enumerate(dims_of):
                w[:, col:col + d_s] = y[np.maximum(src[:, s_], 0), :d_s]
                for r, slot, ref in (f for f in free if f[1] == s_):
                    node = quotient.nodes[ref]
                    z = _sample_box(rng, node.safe_set, 1)[0]
                    zenv = dict(zip(node.cls.states, z))
                    w[r, col:col + d_s] = [float(evaluate_numpy(tree, zenv)) for tree in node.cls.output_map]
                col += d_s
            env = {s_: x[ks, d] for d, s_ in enumerate(cls.states)}
            env.update({name: u[:, d] for d, name in enumerate(cls.inputs)})
            env.update({name: w[:, d] for d, name in enumerate(cls.internal)})
            nxt = [np.broadcast_to(evaluate_numpy(tree, env), (len(ks),)) for tree in cls.dynamics]
            states[t + 1, ks, :sd] = np.stack(nxt, axis=1)
            if cls.inputs:
                inputs[t, ks, :len(cls.inputs)] = u
        nx = states[t + 1]
        out = (nx < lo_safe) | (nx > hi_safe)
        violations += int(out.any(axis=1).sum())
        if bar is not None:
            bar.update(1)
    if bar is not None:
        bar.close()
    return Run(trunc, states, inputs, violations, exits, safe,
               tuple((tuple(c.states), tuple(c.inputs)) for c in classes))


def _axis_names(run, k):
    """Return the labels of a cell's state and input axes, from the spec."""
    states, inputs = run.names[k] if run.names else (("x",), ("u",))
    more = lambda names: f" (of {', '.join(names)})" if len(names) > 1 else ""  # noqa: E731
    return (f"state {states[0]}{more(states)}",
            f"input {inputs[0]}{more(inputs)}" if inputs else "no input")


def plot_run(run, path, samples=3):
    """Draw a figure like the paper's Figure 2 and save it.

    One panel per sub-network (and one for the finite nodes): the first
    state of sample cells over time with the safe band dashed, and below
    it their first input, each axis labelled with the spec's name of it.
    """
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    trunc = run.truncation
    panels = {}
    for k, s in enumerate(trunc.subnet):
        panels.setdefault(s, []).append(k)
    names = list(panels)
    cols = 2 if len(names) > 1 else 1
    rows = (len(names) + cols - 1) // cols
    fig = plt.figure(figsize=(6.5 * cols, 4.2 * rows), layout="constrained")
    subs = np.atleast_1d(fig.subfigures(rows, cols, squeeze=False).ravel())
    steps = np.arange(run.states.shape[0])
    for sub, name in zip(subs, names):
        ks = panels[name]
        pick = sorted({ks[int(p)] for p in np.linspace(0, len(ks) - 1, min(samples, len(ks)))})
        top, bottom = sub.subplots(2, 1, sharex=True, height_ratios=[3, 1])
        for k in pick:
            top.plot(steps, run.states[:, k, 0], lw=1.2, label=trunc.cells[k])
            if run.inputs.shape[0]:
                bottom.step(steps[:-1], run.inputs[:, k, 0], where="post", lw=1.0)
        lo, hi = run.safe_sets[ks[0]][0]
        for v in (lo, hi):
            top.axhline(v, color="k", ls="--", lw=0.8)
        state, control = _axis_names(run, ks[0])
        top.set_ylabel(state)
        top.set_title(f"trajectories in {name}")
        top.legend(loc="upper right", fontsize=7, ncol=len(pick))
        bottom.set_ylabel(control)
        bottom.set_xlabel("time step k")
    for sub in subs[len(names):]:
        sub.set_facecolor("none")
    fig.savefig(path, dpi=110)
    plt.close(fig)


TRAJECTORY_FORMAT = "certify-trajectories/1"


def trajectories(run, quotient, payload_sha256="", seed=0):
    """Return a run as a ``certify-trajectories/1`` JSON-ready dict.

    The layout is in ``docs/trajectories.md``: per cell its label, node,
    state and input names and safe set; the states at steps 0..T and the
    inputs at steps 0..T-1, each a list per cell of that cell's own
    components; every (step, cell) outside its safe set.
    """
    trunc = run.truncation
    classes = [quotient.nodes[q].cls for q in trunc.node]
    cells = [{"label": label, "node": q, "subnet": s, "states": list(c.states),
              "inputs": list(c.inputs), "safe_set": [list(b) for b in box]}
             for label, q, s, c, box in zip(trunc.cells, trunc.node, trunc.subnet, classes,
                                            run.safe_sets)]
    dims = [len(c.states) for c in classes]
    ins = [len(c.inputs) for c in classes]
    states = [[[float(v) for v in run.states[t, k, :d]] for k, d in enumerate(dims)]
              for t in range(run.states.shape[0])]
    inputs = [[[float(v) for v in run.inputs[t, k, :m]] for k, m in enumerate(ins)]
              for t in range(run.inputs.shape[0])]
    violations = []
    for t in range(1, run.states.shape[0]):
        for k, (box, d) in enumerate(zip(run.safe_sets, dims)):
            x = run.states[t, k, :d]
            if any(v < lo or v > hi for v, (lo, hi) in zip(x, box)):
                violations.append([t, k])
    return {"format": TRAJECTORY_FORMAT, "payload_sha256": payload_sha256 or "",
            "seed": int(seed), "steps": int(run.inputs.shape[0]), "cells": cells,
            "states": states, "inputs": inputs, "violations": violations,
            "domain_exits": int(run.domain_exits)}


def write_trajectories(run, quotient, path, payload_sha256="", seed=0):
    """Write a run as a ``certify-trajectories/1`` JSON file."""
    import json
    from pathlib import Path

    data = trajectories(run, quotient, payload_sha256, seed)
    Path(path).write_text(json.dumps(data, separators=(",", ":"), allow_nan=False) + "\n")

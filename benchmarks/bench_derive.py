"""Derived gains: time to derive, time to prove, tightness (JSON).

For every class of the examples whose gains certify derives, and for a
4-state nonlinear class built here: the derivation time (search side,
`certify.parameters.derive.derive_gains`), the checker's proof time
(`certify.check.interval.lipschitz` over the derived cover, which is the
work ``certify check`` does for it), and per gain the tightness: the
derived slope divided by the same gain computed from derivatives
estimated by dense sampling (central differences on a grid, numpy). The
goal is <= 1.05. Run: ``.venv/bin/python benchmarks/bench_derive.py``.
"""

from __future__ import annotations

import json
import sys
import time
from fractions import Fraction
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from certify.check.interval import lipschitz  # noqa: E402
from certify.parameters.boxes import internal_box  # noqa: E402
from certify.check.network import load_network  # noqa: E402
from certify.parameters.derive import derive_gains, gains_for  # noqa: E402
from certify.simulation import evaluate_numpy  # noqa: E402
from certify.spec import load_spec  # noqa: E402

def _sampled_bounds(cls, W, points=9):
    """Estimate sup |derivative| per row and variable on a dense grid."""
    inputs = [s[1:] if s[0] == "box" else (s[1][0], s[1][-1]) for s in cls.input_set]
    box = dict(zip(cls.states + cls.inputs + cls.internal,
                   [tuple(map(float, b)) for b in list(cls.state_set) + inputs + list(W)]))
    names = list(box)
    grids = np.meshgrid(*[np.linspace(lo, hi, points) for lo, hi in box.values()], indexing="ij")
    env = {n: g.ravel() for n, g in zip(names, grids)}
    rows = list(zip(cls.states, cls.dynamics)) + list(zip(cls.outputs, cls.output_map))
    out = {r: dict.fromkeys(names, Fraction(0)) for r, _ in rows}
    for n in names:
        h = 1e-6 * max(1.0, box[n][1] - box[n][0])
        up = {**env, n: np.minimum(env[n] + h, box[n][1])}
        dn = {**env, n: np.maximum(env[n] - h, box[n][0])}
        width = up[n] - dn[n]
        for r, tree in rows:
            d = (np.broadcast_to(evaluate_numpy(tree, up), width.shape) -
                 np.broadcast_to(evaluate_numpy(tree, dn), width.shape)) / np.where(width > 0, width, 1)
            out[r][n] = Fraction(float(np.max(np.abs(d))))
    return out


def _four_state():
    """A 4-state class with sin, tanh and a bilinear term (built here)."""
    x = ["a", "b", "c", "d"]
    dyn = {"a": "1/2*a + 1/5*sin(b) + 1/10*w",
           "b": "2/5*b + 1/10*tanh(a - c) + 1/10*u*b",
           "c": "3/10*c + 1/5*cos(d) + 1/10*sin(w - c)",
           "d": "1/2*d + 1/10*a*c + 1/10*u"}
    cls = {"states": x, "inputs": ["u"], "internal": ["w"], "outputs": ["y"],
           "dynamics": dyn, "output_map": {"y": "a"},
           "state_set": {n: [-1, 1] for n in x}, "input_set": {"u": [0, 1]},
           "safe_set": {n: [-1, 1] for n in x}, "lyapunov": {"kind": "auto"}}
    return load_network({"classes": {"four": cls},
                         "subnetworks": {"G": {"period": 1, "residues": ["four"],
                                               "offsets": {"four": [1]}}}})


def _row(label, net, name):
    t0 = time.perf_counter()
    d = derive_gains(net, name, "auto" if net.classes[name].lyapunov != "inf_norm" else "inf_norm")
    t_derive = time.perf_counter() - t0
    cls, W = net.classes[name], internal_box(net, name)
    t0 = time.perf_counter()
    bounds = lipschitz(cls, W, (d.proof or {}).get("splits"))
    t_prove = time.perf_counter() - t0
    weights = [Fraction(1)] * len(cls.states)
    if "weights" in d.lyapunov:
        weights = [Fraction(d.lyapunov["weights"][x]) for x in cls.states]
    proven = gains_for(cls, bounds, weights)
    sampled = gains_for(cls, _sampled_bounds(cls, W), weights)
    tight = {g: round(float(proven[g] / sampled[g]), 4) for g in ("kappa", "rho_w", "rho_u", "ell")
             if sampled[g] > 0}
    return {"example": label, "class": name, "kind": d.lyapunov["kind"],
            "states": len(cls.states), "sub_boxes": int(np.prod([len(p) - 1 for p in
                                                             (d.proof or {"splits": {}})["splits"].values()])),
            "derive_s": round(t_derive, 4), "prove_s": round(t_prove, 4),
            "gains": {g: str(v) for g, v in d.gains.items()}, "tightness": tight,
            "worst_tightness": max(tight.values(), default=1.0)}


def main():
    rows = []
    for label in ("road_traffic", "heterogeneous", "rooms", "oscillators"):
        net = load_spec(ROOT / "examples" / label / "network.toml")
        rows += [_row(label, net, name) for name in net.classes]
    net = _four_state()
    rows.append(_row("four_state (built here)", net, "four"))
    four = rows[-1]
    print(json.dumps({"classes": rows,
                      "four_state": {"derive_s": four["derive_s"], "prove_s": four["prove_s"],
                                     "goal_s": 1.0},
                      "worst_tightness": max(r["worst_tightness"] for r in rows),
                      "goal_tightness": 1.05}, indent=1))


if __name__ == "__main__":
    main()

"""Write a building of N rooms: one TOML spec and its CSV tables.

Usage::

    python examples/building/generate.py --rooms N --seed S --out DIR

Rooms lie on corridors: rings (every room between two others) and lines
(the two end rooms have one neighbour), of random lengths, so the network
has many strongly connected components of different sizes. Each room has
its own wall coupling a, loss b, heater gain c and outside temperature
T_e, and follows the affine room model

    T+ = (1 - 2a - b) T + a (w1 + w2) + b T_e + c u,   u in {0, 1/4, ..., 1}

(an end room: (1 - a - b) T + a w1 + b T_e + c u). The bilinear model of
the issue, where the heater term is c u (T_h - T), is left for a later
stop. 2a + b <= 1 keeps κ = 1 - 2a - b >= 0, and every edge gain
γ = ρ_w / (1 - κ) = 2a / (2a + b) is below 1, so r(Γ) < 1 (asserted).

The default output follows the table format (``[tables]`` with
``rooms.csv`` and ``links.csv``). ``--inline`` writes plain
``[nodes.NAME]`` nodes instead (at most 4,096 rooms), whose rooms draw
their parameters from a palette of 64 variants, one class each: the
form that the spec loader reads before the table format lands.

The output is byte-identical for a given seed and size.
"""

from __future__ import annotations

import argparse
import random
import sys
from fractions import Fraction
from pathlib import Path

INLINE_MAX = 4096
PALETTE = 64
INPUTS = '["0", "1/4", "1/2", "3/4", "1"]'

_CLASS = """[classes.{name}]
{params}states = ["T"]
inputs = ["u"]
internal = [{internal}]
outputs = ["y"]
dynamics = {{ T = "{dynamics}" }}
output_map = {{ y = "T" }}
state_set = {{ T = [0, 40] }}
input_set = {{ u = {{ set = {inputs} }} }}
safe_set = {{ T = [17, 23] }}
lyapunov = "inf_norm"
gains = {{ psi_lower = "r", psi_upper = "r", kappa = "{kappa}*r", rho_w = "{rho_w}*r", \
rho_u = "{c}*r", gamma_hat = "r", ell = "r" }}
"""


def corridors(rooms, rng):
    """Return corridors as (kind, length), lengths summing to `rooms`."""
    out, left = [], rooms
    while left:
        kind = "ring" if rng.random() < 0.7 else "line"
        length = min(left, rng.randint(3, 120) if kind == "ring" else rng.randint(2, 60))
        if length < 3:
            kind = "line"
        if length == 1:       # a room alone joins the previous corridor's count
            if out:
                k, n = out.pop()
                out.append(("line" if k == "line" else "ring", n + 1))
            else:
                out.append(("line", 1))
            break
        out.append((kind, length))
        left -= length
    return out


def draw(rng):
    """Return one room's parameters (a, b, c, T_e) as exact decimals."""
    a = Fraction(rng.randint(50, 150), 1000)
    b = Fraction(rng.randint(10, 40), 1000)
    c = Fraction(rng.randint(1600, 2400), 1000)   # enough heat at T_e = -10
    t_e = Fraction(rng.randint(-100, 150), 10)
    return a, b, c, t_e


def dec(x):
    """Write an exact rational with a finite decimal expansion."""
    sign, x = ("-", -x) if x < 0 else ("", x)
    whole, frac = divmod(x.numerator, x.denominator)
    if frac == 0:
        return f"{sign}{whole}"
    digits = ""
    while frac:
        frac *= 10
        d, frac = divmod(frac, x.denominator)
        digits += str(d)
        if len(digits) > 12:
            raise ValueError(f"{x} has no short decimal expansion")
    return f"{sign}{whole}.{digits}"


def building(rooms, seed):
    """Return the rows of the rooms and of the links tables."""
    rng = random.Random(seed)
    nodes, links = [], []
    k = 0
    for kind, length in corridors(rooms, rng):
        names = [f"r{k + m}" for m in range(length)]
        for m, name in enumerate(names):
            if kind == "ring":
                sources = [names[m - 1], names[(m + 1) % length]]
            else:
                sources = [names[s] for s in (m - 1, m + 1) if 0 <= s < length]
            cls = {2: "room", 1: "end", 0: "alone"}[len(sources)]
            nodes.append((name, cls) + draw(rng))
            links.extend((name, slot, s) for slot, s in enumerate(sources, 1))
        k += length
    for name, cls, a, b, c, t_e in nodes:   # every edge gain below 1, so r(Γ) < 1
        n_in = {"room": 2, "end": 1, "alone": 0}[cls]
        assert 0 <= 1 - n_in * a - b and n_in * a / (n_in * a + b) < 1, name
    return nodes, links


def _room_class(name, n_in, params=None, a=None, b=None, c=None, t_e=None):
    internal = ", ".join(f'"w{k}"' for k in range(1, n_in + 1))
    if params:
        ws = " + ".join(f"a*w{k}" for k in range(1, n_in + 1))
        kappa = f"(1 - {n_in}*a - b)" if n_in else "(1 - b)"
        dyn = f"{kappa}*T + " + (f"{ws} + " if ws else "") + "b*T_e + c*u"
        return _CLASS.format(name=name, params='parameters = ["a", "b", "c", "T_e"]\n',
                             internal=internal, dynamics=dyn, inputs=INPUTS, kappa=kappa,
                             rho_w=f"{n_in}*a" if n_in else "0", c="c")
    kappa = 1 - n_in * a - b
    ws = " + ".join(f"{dec(a)}*w{k}" for k in range(1, n_in + 1))
    offset = b * t_e
    dyn = f"{dec(kappa)}*T + " + (f"{ws} " if ws else "") + \
        f"{'-' if offset < 0 else '+'} {dec(abs(offset))} + {dec(c)}*u"
    return _CLASS.format(name=name, params="", internal=internal, dynamics=dyn,
                         inputs=INPUTS, kappa=dec(kappa), rho_w=dec(n_in * a), c=dec(c))


def write_tables(out, rooms, seed, nodes, links):
    """Write building.toml, rooms.csv and links.csv."""
    head = (f"# A building of {rooms} rooms on corridors, written by\n"
            f"# examples/building/generate.py --rooms {rooms} --seed {seed}\n\n")
    classes = sorted({cls for _, cls, *_ in nodes})
    n_in = {"room": 2, "end": 1, "alone": 0}
    text = head + "\n".join(_room_class(c, n_in[c], params=True) for c in classes)
    text += '\n[tables]\nnodes = "rooms.csv"\nedges = "links.csv"\n'
    (out / "building.toml").write_bytes(text.encode())
    rows = ["name,class,a,b,c,T_e"] + [",".join([n, cls] + [dec(v) for v in p])
                                        for n, cls, *p in nodes]
    (out / "rooms.csv").write_bytes(("\n".join(rows) + "\n").encode())
    rows = ["target,slot,source"] + [f"{t},{s},{src}" for t, s, src in links]
    (out / "links.csv").write_bytes(("\n".join(rows) + "\n").encode())


def write_inline(out, rooms, seed, nodes, links):
    """Write building.toml with plain [nodes.NAME] nodes."""
    rng = random.Random(f"palette-{seed}")
    palette = [draw(rng) for _ in range(PALETTE)]
    n_in = {"room": 2, "end": 1, "alone": 0}
    neigh = {}
    for t, _, s in links:
        neigh.setdefault(t, []).append(s)
    used, lines = {}, []
    for k, (name, cls, *_) in enumerate(nodes):
        variant = f"{cls}{k % PALETTE}"
        used[variant] = (cls, palette[k % PALETTE])
        ref = ", ".join(f'"{s}"' for s in neigh.get(name, []))
        lines.append(f'[nodes.{name}]\nclass = "{variant}"\nneighbours = [{ref}]\n')
    head = (f"# A building of {rooms} rooms on corridors, written by\n"
            f"# examples/building/generate.py --rooms {rooms} --seed {seed} --inline\n"
            f"# (each room takes one of {PALETTE} parameter variants)\n\n")
    text = head + "\n".join(_room_class(v, n_in[c], None, *p) for v, (c, p) in
                            sorted(used.items())) + "\n" + "\n".join(lines)
    (out / "building.toml").write_bytes(text.encode())


def main(argv=None):
    """Parse the options and write the building."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rooms", type=int, required=True, help="how many rooms (N >= 1)")
    parser.add_argument("--seed", type=int, default=0, help="the random seed")
    parser.add_argument("--out", required=True, help="the output directory")
    parser.add_argument("--inline", action="store_true",
                        help=f"plain [nodes.NAME] instead of tables (N <= {INLINE_MAX})")
    args = parser.parse_args(argv)
    if args.rooms < 1:
        parser.error("--rooms must be at least 1")
    if args.inline and args.rooms > INLINE_MAX:
        parser.error(f"--inline writes at most {INLINE_MAX} rooms (the spec's limit on "
                     "finite nodes); drop --inline to write tables")
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    nodes, links = building(args.rooms, args.seed)
    (write_inline if args.inline else write_tables)(out, args.rooms, args.seed, nodes, links)
    return 0


if __name__ == "__main__":
    sys.exit(main())

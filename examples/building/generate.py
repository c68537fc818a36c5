"""Write a building of N rooms: one TOML spec and its CSV tables.

Usage::

    python examples/building/generate.py --rooms N --seed S --out DIR [--inline] [--derive-gains]

The rooms are floors of rooms in a grid: floor f has rows x columns
rooms, filled floor by floor, row by row, so that only the top floor may
be partial. A room is coupled to its neighbours on the floor (up to 4)
and to the rooms above and below (so up to six neighbours). Room i with
neighbours w_1 .. w_K follows the affine room model

    T+ = (1 - Σ_j a_j - b) T + Σ_j a_j w_j + b T_e + c u,
    u in {0, 1/4, 1/2, 3/4, 1},

with its own couplings a_j (one per wall), loss b, heater gain c and
outside temperature T_e, drawn at random with Σ_j a_j + b + c <= 1. The
class of a room with K neighbours is ``roomK``, with parameters
a1 .. aK, b, c, T_e (empty cells in the node table for the others).
With V = |T - T'| the gains are the norms of the dynamics:
κ = (1 - Σ a_j - b)·r, ρ_w = (Σ a_j)·r, ρ_u = c·r.

r(Γ) < 1 is asserted exactly: (26) is max-type, so r(Γ) is the largest
cycle mean of Γ (geometric, over the cycle's edges), which is at most
the largest entry γ_ij = ρ_w,i / (1 - κ_i) = Σ a_j / (Σ a_j + b); every
entry is checked to be below 1 in exact fractions.

The input grid is the five heater levels above: coarse, so each room's
local synthesis is small, yet fine enough for a controller to exist
(c >= b (23 - T_e) heats a room to 23 degrees with every neighbour at
the safe set's bounds). ``--inline`` writes plain ``[nodes.NAME]``
nodes instead (at most 4,096 rooms), each room taking one of 64
parameter variants of its class. ``--derive-gains`` writes the classes
without their gains: certify derives them from the dynamics (in the
table form as the same formulas in the parameters) and the kernel proves
them, so the design is the same. The output is byte-identical for a
given seed, size and options.
"""

from __future__ import annotations

import argparse
import math
import random
import sys
from fractions import Fraction
from pathlib import Path

INLINE_MAX = 4096
PALETTE = 64
INPUTS = '["0", "1/4", "1/2", "3/4", "1"]'
MAX_K = 6
COLUMNS = [f"a{j}" for j in range(1, MAX_K + 1)] + ["b", "c", "T_e"]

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
{gains}"""
_GAINS = """gains = {{ psi_lower = "r", psi_upper = "r", kappa = "{kappa}*r", rho_w = "{rho_w}*r", \
rho_u = "{c}*r", gamma_hat = "r", ell = "r" }}
"""


def layout(rooms):
    """Return (floors, rows, columns) of a building of `rooms` rooms."""
    floors = max(1, round(rooms ** (1 / 3)))
    per_floor = math.ceil(rooms / floors)
    rows = math.isqrt(per_floor)
    cols = math.ceil(per_floor / rows)
    return floors, rows, cols


def neighbours(k, rooms, rows, cols):
    """Return the rooms coupled to room k: west, east, north, south, below, above."""
    per = rows * cols
    f, rest = divmod(k, per)
    i, j = divmod(rest, cols)
    out = []
    for di, dj, df in ((0, -1, 0), (0, 1, 0), (-1, 0, 0), (1, 0, 0), (0, 0, -1), (0, 0, 1)):
        ii, jj, ff = i + di, j + dj, f + df
        if 0 <= ii < rows and 0 <= jj < cols and ff >= 0:
            m = ff * per + ii * cols + jj
            if m < rooms:
                out.append(m)
    return out


def draw(rng, k):
    """Return a room's (a_1..a_K, b, c, T_e) in thousandths (T_e in tenths)."""
    a = [rng.randint(40, 100) for _ in range(k)]          # a_j in [0.04, 0.1]
    b = rng.randint(5, 12)                                 # b in [0.005, 0.012]
    t_e = rng.randint(-50, 120)                            # T_e in [-5, 12] (tenths)
    low = -(-b * (230 - t_e) // 10)                        # c >= b (23 - T_e), rounded up
    high = 1000 - sum(a) - b                               # Σ a_j + b + c <= 1
    assert low <= high
    return a, b, rng.randint(low, high), t_e


def dec(units, scale=1000):
    """Write units/scale as an exact decimal."""
    sign, units = ("-", -units) if units < 0 else ("", units)
    whole, frac = divmod(units, scale)
    if not frac:
        return f"{sign}{whole}"
    digits = str(frac).rjust(len(str(scale)) - 1, "0").rstrip("0")
    return f"{sign}{whole}.{digits}"


def check_room(a, b, c):
    """Assert Σ a_j + b + c <= 1, κ >= 0 and every γ_ij < 1, exactly."""
    sa, b, c = Fraction(sum(a), 1000), Fraction(b, 1000), Fraction(c, 1000)
    assert sa + b + c <= 1 and 1 - sa - b >= 0 and b > 0
    assert sa / (sa + b) < 1   # the largest entry of Γ in this row, so r(Γ) < 1


def building(rooms, seed):
    """Return the node rows (name, K, params) and the links of the building."""
    rng = random.Random(seed)
    _, rows, cols = layout(rooms)
    nodes, links = [], []
    for k in range(rooms):
        sources = neighbours(k, rooms, rows, cols)
        a, b, c, t_e = draw(rng, len(sources))
        check_room(a, b, c)
        nodes.append((f"r{k}", len(sources), a, b, c, t_e))
        links.extend((f"r{k}", slot, f"r{s}") for slot, s in enumerate(sources, 1))
    return nodes, links


def _room_class(name, k, values=None, derive=False):
    internal = ", ".join(f'"w{j}"' for j in range(1, k + 1))
    if values is None:
        sa = " + ".join(f"a{j}" for j in range(1, k + 1))
        ws = " + ".join(f"a{j}*w{j}" for j in range(1, k + 1))
        kappa = "(1 - " + "".join(f"a{j} - " for j in range(1, k + 1)) + "b)"
        params = ", ".join(f'"{p}"' for p in COLUMNS[:k] + COLUMNS[MAX_K:])
        dyn = f"{kappa}*T + " + (f"{ws} + " if ws else "") + "b*T_e + c*u"
        gains = "" if derive else _GAINS.format(kappa=kappa, rho_w=f"({sa})" if k else "0",
                                                c="c")
        return _CLASS.format(name=name, params=f"parameters = [{params}]\n", internal=internal,
                             dynamics=dyn, inputs=INPUTS, gains=gains)
    a, b, c, t_e = values
    kappa = 1000 - sum(a) - b
    ws = " + ".join(f"{dec(x)}*w{j}" for j, x in enumerate(a, 1))
    offset = b * t_e                                       # in 1/10000
    dyn = f"{dec(kappa)}*T + " + (f"{ws} " if ws else "") + \
        f"{'-' if offset < 0 else '+'} {dec(abs(offset), 10000)} + {dec(c)}*u"
    gains = "" if derive else _GAINS.format(kappa=dec(kappa), rho_w=dec(sum(a)), c=dec(c))
    return _CLASS.format(name=name, params="", internal=internal, dynamics=dyn, inputs=INPUTS,
                         gains=gains)


def _head(rooms, seed, inline, derive):
    floors, rows, cols = layout(rooms)
    return (f"# A building of {rooms} rooms on {floors} floors of {rows} x {cols}, written by\n"
            f"# examples/building/generate.py --rooms {rooms} --seed {seed}"
            f"{' --inline' if inline else ''}{' --derive-gains' if derive else ''}\n"
            + ("# (no gains: certify derives them from the dynamics and proves them)\n"
               if derive else "") + "\n")


def write_tables(out, rooms, seed, nodes, links, derive=False):
    """Write building.toml, rooms.csv and links.csv."""
    ks = sorted({k for _, k, *_ in nodes})
    text = _head(rooms, seed, False, derive) + "\n".join(
        _room_class(f"room{k}", k, derive=derive) for k in ks)
    text += '\n[tables]\nnodes = "rooms.csv"\nedges = "links.csv"\n'
    (out / "building.toml").write_bytes(text.encode())
    with open(out / "rooms.csv", "wb") as fh:
        fh.write(("name,class," + ",".join(COLUMNS) + "\n").encode())
        for name, k, a, b, c, t_e in nodes:
            cells = [dec(x) for x in a] + [""] * (MAX_K - k) + [dec(b), dec(c), dec(t_e, 10)]
            fh.write(f"{name},room{k},{','.join(cells)}\n".encode())
    with open(out / "links.csv", "wb") as fh:
        fh.write(b"target,slot,source\n")
        fh.write("".join(f"{t},{s},{src}\n" for t, s, src in links).encode())


def write_inline(out, rooms, seed, nodes, links, derive=False):
    """Write building.toml with plain [nodes.NAME] nodes."""
    rng = random.Random(f"palette-{seed}")
    palette = {k: [draw(rng, k) for _ in range(PALETTE)] for k in range(MAX_K + 1)}
    neigh = {}
    for t, _, s in links:
        neigh.setdefault(t, []).append(s)
    used, lines = {}, []
    for n, (name, k, *_) in enumerate(nodes):
        variant = f"room{k}_{n % PALETTE}"
        used[variant] = (k, palette[k][n % PALETTE])
        ref = ", ".join(f'"{s}"' for s in neigh.get(name, []))
        lines.append(f'[nodes.{name}]\nclass = "{variant}"\nneighbours = [{ref}]\n')
    text = _head(rooms, seed, True, derive) + f"# (each room takes one of {PALETTE} variants)\n\n"
    text += "\n".join(_room_class(v, k, p, derive) for v, (k, p) in sorted(used.items()))
    (out / "building.toml").write_bytes((text + "\n" + "\n".join(lines)).encode())


def main(argv=None):
    """Parse the options and write the building."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rooms", type=int, required=True, help="how many rooms (N >= 1)")
    parser.add_argument("--seed", type=int, default=0, help="the random seed")
    parser.add_argument("--out", required=True, help="the output directory")
    parser.add_argument("--inline", action="store_true",
                        help=f"plain [nodes.NAME] instead of tables (N <= {INLINE_MAX})")
    parser.add_argument("--derive-gains", action="store_true",
                        help="write the classes without gains: certify derives them (as "
                        "formulas in the parameters for the tables) and proves them")
    args = parser.parse_args(argv)
    if args.rooms < 1:
        parser.error("--rooms must be at least 1")
    if args.inline and args.rooms > INLINE_MAX:
        parser.error(f"--inline writes at most {INLINE_MAX} rooms (the spec's limit on "
                     "finite nodes); drop --inline to write tables")
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    nodes, links = building(args.rooms, args.seed)
    (write_inline if args.inline else write_tables)(out, args.rooms, args.seed, nodes, links,
                                                    args.derive_gains)
    return 0


if __name__ == "__main__":
    sys.exit(main())

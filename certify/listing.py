"""Which obligations that hold a large network's verdict shows: the tightest.

Search side. Above ``certify.check.obligations.LIST_ALL`` quotient nodes
the kernel lists only what fails or is unverified, and counts the rest;
``certify check`` passes a `Tightest` so that its listing also shows, per
kind, the `TIGHT` obligations that hold with the smallest slack. The
choice is for a human reader and decides nothing.
"""

from __future__ import annotations

from operator import itemgetter

__all__ = ["SLACK", "TIGHT", "Tightest"]

# kind -> (a, b): an obligation that holds has slack values[a] - values[b] >= 0
SLACK = {"kappa_below_id": None, "grid_span": ("span_x", "eta_x"),
         "quantization": ("rhs", "gamma_hat_max"), "compositional": ("vartheta", "lhs"),
         "uniform_varpi": ("varpi", "varpi_i"), "small_gain": ("rhs", "lhs")}
TIGHT = 100   # per kind, how many of the tightest that hold are listed
_FIRST = itemgetter(0)


class Tightest:
    """Keep, per kind, the `tight` holding obligations of least slack.

    Ties, and kinds without a slack, go to the first ids. Memory stays
    at 2·`tight` entries per kind whatever the network's size. Most
    offers are far from the cut: a float bound on the slack turns them
    away without the Fraction subtraction; near the cut, and where a
    number does not fit a float, the exact key decides.
    """

    def __init__(self, tight=TIGHT):
        self.tight, self._near, self._cut, self._above = tight, {}, {}, {}

    def offer(self, o):
        """See one obligation that holds (called for millions: one key, one comparison)."""
        ab, kind = SLACK.get(o.kind), o.kind
        if ab and ab[0] in o.values:
            a, b = o.values[ab[0]], o.values[ab[1]]
            above = self._above.get(kind)
            if above is not None and _surely_above(a, b, above):
                return
            slack = a - b
        else:
            slack = None
        key, cut = (slack is None, slack or 0, o.id), self._cut.get(kind)
        if cut is not None and key >= cut:
            return
        near = self._near.setdefault(kind, [])
        near.append((key, o))
        if len(near) >= 2 * self.tight:   # keep the smallest: few sorts
            near.sort(key=_FIRST)
            del near[self.tight:]
            self._cut[kind] = cut = near[-1][0]
            self._above[kind] = None if cut[0] else _upper(cut[1])

    def chosen(self):
        """Return the obligations kept, per kind the tightest first."""
        return [o for near in self._near.values() for _, o in sorted(near, key=_FIRST)[:self.tight]]


_ULPS = 1e-14   # over 40 units in the last place of a double: the bounds below are loose


def _upper(c):
    """Return a float at least the exact number c, or None if c does not fit a float."""
    try:
        f = c.numerator / c.denominator   # int / int rounds correctly; float(c) is slower
    except OverflowError:
        return None
    return f + abs(f) * _ULPS + 1e-300


def _surely_above(a, b, above):
    """Tell whether a - b > above surely, from floats (False where unsure)."""
    try:
        fa, fb = a.numerator / a.denominator, b.numerator / b.denominator
    except OverflowError:
        return False
    return fa - fb - (abs(fa) + abs(fb)) * _ULPS - 1e-300 > above

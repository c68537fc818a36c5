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
    at 2·`tight` entries per kind whatever the network's size. Once a
    kind has a cut, an offer's slack a - b is compared with it in
    integers; only those that get in build the Fraction a - b.
    """

    def __init__(self, tight=TIGHT):
        self.tight, self._near, self._cut = tight, {}, {}

    def offer(self, o):
        """See one obligation that holds (called for millions: integers, no Fraction built)."""
        kind, ab, values = o.kind, SLACK.get(o.kind), o.values
        cut = self._cut.get(kind)
        if ab and ab[0] in values:
            a, b = values[ab[0]], values[ab[1]]
            if cut is not None and not cut[0]:   # the sign of (a - b) - c, in integers
                p, q, r, s, c = a.numerator, a.denominator, b.numerator, b.denominator, cut[1]
                d = (p * s - r * q) * c.denominator - c.numerator * q * s   # positive q, s
                if d > 0 or d == 0 and o.id >= cut[2]:
                    return
            key = (False, a - b, o.id)
        else:
            key = (True, 0, o.id)
        if cut is not None and key >= cut:
            return
        near = self._near.setdefault(kind, [])
        near.append((key, o))
        if len(near) >= 2 * self.tight:   # keep the smallest: few sorts
            near.sort(key=_FIRST)
            del near[self.tight:]
            self._cut[kind] = near[-1][0]

    def chosen(self):
        """Return the obligations kept, per kind the tightest first."""
        return [o for near in self._near.values() for _, o in sorted(near, key=_FIRST)[:self.tight]]

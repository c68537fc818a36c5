"""certify.listing.Tightest: its integer comparison turns offers away, never changes the choice."""

from fractions import Fraction

from hypothesis import example, given, strategies as st

from certify.check.obligations import Obligation
from certify.listing import SLACK, Tightest


class Exact:
    """The choice by Fraction keys alone: every offer sorted, the first `tight` per kind."""

    def __init__(self, tight):
        self.tight, self.seen = tight, {}

    def offer(self, o):
        a, b = SLACK[o.kind]
        self.seen.setdefault(o.kind, []).append(((False, o.values[a] - o.values[b], o.id), o))

    def chosen(self):
        return [o for seen in self.seen.values()
                for _, o in sorted(seen, key=lambda t: t[0])[:self.tight]]


# numbers far apart, near each other, tied, beyond a float's range and below its precision
NUMBERS = st.one_of(
    st.fractions(max_denominator=10**6).map(abs),
    st.integers(0, 3).map(lambda k: Fraction(1, 3) + Fraction(k, 10**30)),
    st.integers(1, 10**400).map(Fraction),
    st.integers(1, 10**400).map(lambda n: Fraction(1, n)))


def quantization(k, rhs, top):
    return Obligation(f"quantization:n{k:04d}", "quantization", "(19)", True,
                      values={"rhs": rhs, "gamma_hat_max": top})


@given(st.lists(st.tuples(NUMBERS, NUMBERS), max_size=60), st.integers(1, 6))
@example([(Fraction(1), Fraction(0))] * 9, 2)   # ties: the first ids
@example([(Fraction(10**400), Fraction(0)), (Fraction(1), Fraction(0))] * 5, 1)
@example([(Fraction(1, 3) + Fraction(k, 10**30), Fraction(0)) for k in (3, 2, 1, 0, 2)], 2)
def test_the_integer_comparison_chooses_as_the_fraction_keys_do(pairs, tight):
    fast, exact = Tightest(tight), Exact(tight)
    for k, (a, b) in enumerate(pairs):
        o = quantization(k, max(a, b), min(a, b))
        fast.offer(o)
        exact.offer(o)
    assert [o.id for o in fast.chosen()] == [o.id for o in exact.chosen()]


@given(NUMBERS, NUMBERS, st.booleans())
@example(Fraction(1, 3) + Fraction(1, 10**30), Fraction(1, 3), False)
@example(Fraction(1, 3), Fraction(1, 3), False)   # a tie: the id decides
@example(Fraction(1, 3), Fraction(1, 3), True)
@example(Fraction(1, 3), Fraction(1, 3) + Fraction(1, 10**30), True)
def test_past_the_cut_an_offer_gets_in_by_the_order_of_its_key(slack, cut, earlier):
    """The cut is (cut, n0005); an offer of slack `slack` and id n0003 or n0009 gets in iff less."""
    pick = Tightest(1)
    pick.offer(quantization(5, cut, Fraction(0)))
    pick.offer(quantization(6, cut + 1, Fraction(0)))   # the cut: n0005's key
    k = 3 if earlier else 9
    pick.offer(quantization(k, slack + Fraction(7, 3), Fraction(7, 3)))   # denominators 3
    gets_in = (slack, k) < (cut, 5)
    assert [o.id for o in pick.chosen()] == [f"quantization:n{k if gets_in else 5:04d}"]


def test_ties_past_the_cut_go_to_the_first_ids():
    pick = Tightest(1)
    for k in (0, 1, 2):
        pick.offer(quantization(k, Fraction(1), Fraction(0)))
    assert pick._cut["quantization"] == (False, Fraction(1), "quantization:n0000")
    assert [o.id for o in pick.chosen()] == ["quantization:n0000"]

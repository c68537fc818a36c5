"""Above LIST_ALL quotient nodes the verdict lists the failing and the tightest.

Every obligation is still discharged and counted per kind; what is kept is
each one that fails or is unverified, and per kind the TIGHT tightest that
hold, so a million rooms never hold a million Obligation objects.
"""

import dataclasses
from fractions import Fraction
from pathlib import Path

from certify.check import obligations
from certify.listing import TIGHT, Tightest
from certify.check.network import Edge, Node, Quotient
from certify.spec import load_spec

CASE = Path(__file__).resolve().parents[2] / "examples" / "road_traffic" / "network.toml"


def ring_design(n, classes=None, eta_x=lambda k: "1/10"):
    """A ring of n nodes and a design for it: (payload, quotient, node names).

    Every node is of the road-traffic one-input class, or node k of
    ``classes(base)[k]``; node k's η^x is ``eta_x(k)``.
    """
    base = load_spec(CASE).quotient().nodes["G1:2"].cls
    names = [f"n{k:05d}" for k in range(n)]
    kinds = classes(base) if classes else [base] * n
    q = Quotient({m: Node(m, c, c.safe_set) for m, c in zip(names, kinds)},
                 tuple(Edge(names[k], names[k - 1], 0) for k in range(n)))
    params = {m: {"varpi": "4/5", "vartheta": "4/5", "eta_x": eta_x(k), "eta_x_max": "8/75",
                  "eta_u": "0", "phi": {names[k - 1]: "0"}} for k, m in enumerate(names)}
    payload = {"precision": "4/5", "epsilon": "4/5", "parameters": params,
               "small_gain": [{"scc": names, "lambda": "9/13", "sigma": dict.fromkeys(names, "1")}]}
    return payload, q, names


def ring(n, bad=None):
    """A ring of n copies of a one-input class; node `bad` gets a too coarse grid."""
    payload, q, names = ring_design(n, eta_x=lambda k: f"1/{10 + (k % 97)}")
    if bad is not None:
        payload["parameters"][names[bad]]["eta_x_max"] = "1"      # (19) fails at this node only
    return obligations.discharge(payload, q, offer=Tightest())


def test_a_small_network_lists_every_obligation():
    obs = ring(50)
    assert len(obs) == sum(obs.counts.values()) and obs.counts["quantization"] == 50


def test_a_large_network_lists_the_failing_and_the_tightest():
    n = obligations.LIST_ALL + 904
    obs = ring(n, bad=1234)
    assert obs.counts["quantization"] == obs.counts["compositional"] == n
    assert sum(obs.counts.values()) > 3 * n > len(obs)
    failing = [o.id for o in obs if o.holds is not True]
    assert failing == ["quantization:n01234"]
    quant = [o for o in obs if o.kind == "quantization" and o.holds]
    assert len(quant) == TIGHT
    # (19) binds at eta_x_max, equal everywhere: ties go to the first ids.
    assert {o.subject for o in quant} == {f"n{k:05d}" for k in range(TIGHT)}
    # span(X) - eta_x is least where eta_x is largest: k % 97 == 0, then k % 97 == 1.
    kept = {int(o.subject[1:]) for o in obs if o.kind == "grid_span"}
    zero = {k for k in range(n) if k % 97 == 0}
    assert len(kept) == TIGHT and zero <= kept
    assert kept - zero == set(sorted(k for k in range(n) if k % 97 == 1)[:len(kept) - len(zero)])


def test_without_an_offer_a_large_network_lists_only_what_fails():
    """The kernel keeps nothing that holds above LIST_ALL unless a caller chooses it."""
    n = obligations.LIST_ALL + 10
    payload, q, names = ring_design(n)
    payload["parameters"][names[7]]["eta_x_max"] = "1"
    obs = obligations.discharge(payload, q)
    assert [o.id for o in obs] == ["quantization:n00007"]
    assert obs.counts["quantization"] == n


def test_an_scc_of_over_64_nodes_without_its_entry_is_named_by_its_first_64():
    """(26) fails for an SCC with no small_gain entry; the subject joins its first 64 nodes."""
    n = 70
    payload, q, names = ring_design(n)
    foreign = [f"z{k:05d}" for k in range(n)]
    payload["small_gain"] = [{"scc": foreign, "lambda": "1/2", "sigma": dict.fromkeys(foreign, "1")}]
    failed = [o for o in obligations.discharge(payload, q) if o.holds is not True]
    assert [(o.id, o.reason) for o in failed] == [
        ("small_gain:" + "+".join(names[:64]), "no small_gain entry"),
        ("small_gain:" + "+".join(foreign[:64]), "not an SCC of the quotient")]


def test_above_64_classes_accuracy_shows_the_class_of_largest_alpha_inverse():
    """(13) lists every class's alpha_lower^-1(varpi) up to 64 classes, above only the worst."""
    n = 65
    payload, q, _ = ring_design(n, classes=lambda base: [dataclasses.replace(
        base, name=f"c{k:03d}", gains=dict(
            base.gains, ell=("mul", ("num", Fraction(200 - k, 100)), ("var", "r"))))
        for k in range(n)])
    (acc,) = [o for o in obligations.discharge(payload, q) if o.kind == "accuracy"]
    # alpha_lower^-1 = ell/psi_lower = (200 - k)/100: largest for c000, whose name sorts first
    assert acc.values == {"epsilon": Fraction(4, 5), "alpha_inv": Fraction(8, 5),
                          "varpi": Fraction(4, 5), "class c000": Fraction(8, 5)}
    assert acc.holds is False


def test_a_parameter_that_is_a_list_or_a_table_is_refused_by_its_key():
    """Only text is shared through read_nodes' cache: a list or table (unhashable) is refused."""
    from certify.check.errors import FormatError
    for bad in (["4/5"], {"p": "4/5"}):
        payload, q, names = ring_design(3)
        payload["parameters"][names[1]]["varpi"] = bad
        try:
            obligations.read_parameters(payload, q)
        except FormatError as err:
            assert (err.key, err.value) == (f"parameters.{names[1]}.varpi", repr(bad))
        else:
            raise AssertionError("a list or table for a number was read")
    payload, q, names = ring_design(3)
    payload["parameters"][names[0]]["varpi"] = 1   # an integer is exact: read, not shared
    assert obligations.read_parameters(payload, q).nodes[names[0]]["varpi"] == 1

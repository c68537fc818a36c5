"""Refusals the kcut-b cuts moved, pinned where no test pinned them before."""

from fractions import Fraction

import pytest

from certify.parameters import boxes
from certify.check import interval
from certify.check.network import load_network


def _cls(lo, hi, h="s", internal=()):
    return {"states": ["s"], "inputs": [], "internal": list(internal), "outputs": ["y"],
            "dynamics": {"s": "s/2" + "".join(f" + {w}/4" for w in internal)},
            "output_map": {"y": h}, "state_set": {"s": [lo, hi]},
            "input_set": {}, "safe_set": {"s": [lo, hi]}, "lyapunov": "inf_norm",
            "gains": {g: "1/2*r" for g in ("psi_lower", "psi_upper", "kappa", "rho_w",
                                             "rho_u", "gamma_hat", "ell")}}


@pytest.mark.parametrize("first", ["A", "B"])
def test_a_class_w_stays_undefined_once_one_source_h_is(first):
    # Source A's h = 1/s is undefined on s in [-1, 1]; B's is fine. Whether the
    # class's first node (N1) reads A or B, W_c is the ZeroDivisionError, and
    # internal_box raises it; a class whose node reads B alone gets its box.
    second = "B" if first == "A" else "A"
    nodes = {"A": {"class": "a", "neighbours": []}, "B": {"class": "b", "neighbours": []},
             "N1": {"class": "c", "neighbours": [first]},
             "N2": {"class": "c", "neighbours": [second]},
             "M": {"class": "d", "neighbours": ["B"]}}
    net = load_network({"classes": {"a": _cls(-1, 1, h="1/s"), "b": _cls(2, 3),
                                    "c": _cls(0, 9, internal=["w"]),
                                    "d": _cls(0, 9, internal=["w"])}, "nodes": nodes})
    q = net.quotient()
    assert [n for n in q.nodes if q.nodes[n].cls.name == "c"] == ["N1", "N2"]
    found = boxes.internal_boxes(q)
    assert isinstance(found["c"], ZeroDivisionError)
    assert found["d"] == ((Fraction(2), Fraction(3)),)
    with pytest.raises(ZeroDivisionError):
        boxes.internal_box(net, "c", q)

"""Explaining a large table network's obligations costs one pass, not one per obligation."""

from dataclasses import dataclass

from certify import explain
from certify.check.obligations import Obligation
from certify.spec import load_spec
from pathlib import Path

SPEC = Path(__file__).resolve().parents[1] / "examples/oscillators/network.toml"


@dataclass
class _Node:
    base: object
    real: object
    reads: list

    @property
    def cls(self):
        self.reads.append(1)
        return self.real


@dataclass
class _Quotient:
    nodes: dict


def test_labels_bind_one_node_per_class_however_many_obligations_ask():
    cls = load_spec(SPEC).classes["cell"]   # a nonlinear class: not the affine labels
    reads = []
    q = _Quotient({f"n{i}": _Node(cls, cls, reads) for i in range(2000)})
    obs = [Obligation(f"gains_dominate_dynamics:cell[r{i}]", "gains_dominate_dynamics",
                      "(16)–(18)", True, "", {}) for i in range(50)]
    labels = [explain._labels(ob, q) for ob in obs]
    assert len(reads) <= len(obs)          # was one read per node per obligation: 100,000
    assert all(lab == labels[0] for lab in labels)
    assert labels[0] != explain._WHAT      # the class was found under its table label
    assert explain._labels(obs[0], None) == explain._WHAT

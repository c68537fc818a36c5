"""A truncation to N cells is folded as the finite network it embeds.

`Network.quotient` has no truncation of its own any more: the design
(`algorithm1.prepare`) and the optimal design fold
`certify.parameters.truncation.truncated`, the network a certificate
embeds, so the checker folds exactly what was designed.
"""

from fractions import Fraction as F
from pathlib import Path

import pytest

from certify.check.optimality import check_optimality
from certify.parameters.algorithm1 import prepare
from certify.parameters.optimal import optimize
from certify.parameters.truncation import truncated
from certify.spec import load_spec, normalize

CASE = Path(__file__).resolve().parents[1] / "examples" / "road_traffic" / "network.toml"


@pytest.fixture(scope="module")
def case():
    return load_spec(CASE)


@pytest.mark.parametrize("cells", [1, 3])
def test_prepare_folds_the_truncations_finite_network(case, cells):
    finite = truncated(case, cells).quotient()
    got = prepare(case, cells).quotient
    assert got.nodes.keys() == finite.nodes.keys()
    assert got.edges == finite.edges
    assert f"G1_{cells}" in got.nodes and "G1.odd" not in got.nodes
    assert {n.key[0] for n in got.nodes.values()} == {"node"}   # plain nodes, no periodic fold


def test_optimize_with_cells_is_checked_on_the_embedded_network(case):
    fragments = optimize(case, "precision", eta_x=F(1, 10), cells=3)
    finite = truncated(case, 3)
    payload = dict(fragments, network=normalize(finite))
    obs = check_optimality(payload, finite.quotient())
    assert [o.id for o in obs] == ["optimality:design", "optimality:dual", "optimality:bound"]
    assert all(o.holds for o in obs), [o.reason for o in obs]

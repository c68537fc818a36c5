"""The controller reader's bounds, checked before any grid is built.

These are to join tests/check/test_controller.py once that file has
moved there (another helper owns it this stop).
"""

from certify.check.controller import grid_limit
from certify.check.verify import check_files
from tests.helpers import CERTS


def test_with_no_certified_node_a_controller_may_have_one_grid_point():
    verdict = check_files(CERTS / "good.cert", CERTS / "signer.pub")
    quotient = verdict.quotient
    assert grid_limit(quotient, {}) == 1
    assert grid_limit(quotient, {n: "not a table" for n in quotient.nodes}, "G1.odd") == 1
    most = grid_limit(quotient, verdict.payload["parameters"])
    assert most > 1 and most == max(grid_limit(quotient, verdict.payload["parameters"], n)
                                    for n in quotient.nodes)

"""A map undefined on a whole box is refused with a point, not a traceback."""

import pytest

from tests.check.test_lyapunov import GD, ODD, _check


@pytest.mark.parametrize("row, why", [
    ("log(0)", "log of an interval reaching 0"),
    ("sqrt(0 - 1)", "sqrt of an interval reaching below 0"),
])
def test_a_constant_map_undefined_everywhere_names_a_point_of_every_variable(row, why):
    # The row has no variable of its own, so the point is bisected over the whole box.
    ob = _check(ODD, dynamics={"x": row})[GD]
    assert ob.holds is False
    assert ob.reason == f"{why} in dynamics.x, near x = 0, u = 0, w1 = 0, w2 = 0"

"""The search side's float enclosures of sin, cos, exp, log, sqrt, tanh."""

import numpy as np
import pytest
from hypothesis import example, given
from hypothesis import strategies as st

from certify.check.expr import Undefined, parse
from certify.simulation import evaluate_numpy
from certify.spec import evaluate
from certify.synthesis.abstraction import _elementary

LOW = {"log": 1e-3, "sqrt": 0.0}


@pytest.mark.parametrize("f", ["sin", "cos", "exp", "log", "sqrt", "tanh"])
@given(a=st.floats(-30, 30), w=st.floats(0, 10), t=st.floats(0, 1))
@example(a=0.0, w=np.pi, t=0.5)   # sin's maximum inside, cos's minimum at the end
def test_the_abstraction_encloses_every_sampled_value(f, a, w, t):
    a = max(a, LOW.get(f, a))
    lo, hi = _elementary(f, np.array([a]), np.array([a + w]))
    v = getattr(np, f)(a + w * t)
    assert lo[0] <= v <= hi[0]


def test_sin_over_a_maximum_reaches_one():
    lo, hi = _elementary("sin", np.array([1.0]), np.array([2.0]))
    assert hi[0] == 1.0 and lo[0] < np.sin(1.0)


def test_simulation_evaluates_elementary_functions_and_exact_evaluation_refuses():
    tree = parse("sin(x) + tanh(x)")
    assert abs(evaluate_numpy(tree, {"x": 0.5}) - (np.sin(0.5) + np.tanh(0.5))) < 1e-15
    with pytest.raises(Undefined) as info:
        evaluate(tree, {"x": 1})
    assert "sin" in info.value.message          # the function (the error has no other field)

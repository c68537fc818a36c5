"""A class's malformed V or parameter list is refused naming the class."""

import copy

import pytest

from certify.check.errors import SpecError
from certify.check.network import load_network
from tests.test_fuzz_spec import CASE


@pytest.mark.parametrize("field, value, key", [
    ("lyapunov", 5, "classes.odd.lyapunov"),            # neither a kind's name nor a table
    ("lyapunov", ["inf_norm"], "classes.odd.lyapunov"),
    ("parameters", ["r"], "classes.odd.parameters"),    # 'r' is reserved for gains
    ("parameters", "a", "classes.odd.parameters"),      # not a list
])
def test_a_bad_class_field_names_its_key_and_class(field, value, key):
    spec = copy.deepcopy(CASE)
    spec["classes"]["odd"][field] = value
    with pytest.raises(SpecError) as err:
        load_network(spec)
    assert (err.value.key, err.value.cls) == (key, "odd")

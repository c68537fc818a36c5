"""A lyapunov kind that is not a string is refused by name, not a crash."""

import pytest

from certify.check.errors import SpecError
from certify.check.lyapunov import read_lyapunov
from certify.check.network import load_network
from tests.data.certificates import build


@pytest.mark.parametrize("kind", [["inf_norm"], {"a": 1}, 3, None])
def test_an_unhashable_or_odd_kind_is_an_unknown_kind(kind):
    """Before: a list as kind raised TypeError (unhashable) in read_lyapunov."""
    with pytest.raises(SpecError) as err:
        read_lyapunov({"kind": kind}, "classes.c.lyapunov", "c", ("x",))
    assert err.value.message.startswith("unknown lyapunov kind")
    assert (err.value.key, err.value.cls) == ("classes.c.lyapunov.kind", "c")


def test_a_network_with_a_list_kind_is_refused_with_the_class_named():
    net = build.case_study_payload()["network"]
    net["classes"]["odd"]["lyapunov"] = {"kind": ["quadratic"]}
    with pytest.raises(SpecError, match="unknown lyapunov kind") as err:
        load_network(net)
    assert err.value.cls == "odd"

"""The derived-gain obligations' ids and kinds are stated in proofs/ (issue 12).

The drift test (tests/check/test_obligations.py) compares the kernel's
KINDS with proofs/ on the hand-written case study; these certificates
carry the new obligations: ``gains_dominate_dynamics:<class>`` for an
∞-norm V with a proven cover, ``gains_dominate_dynamics:<class>.<gain>``
for a quadratic V.
"""

import re

import pytest

import proofs
from certify.check import obligations
from certify.check.network import GAIN_NAMES
from tests.helpers import example_verdict

GD = "gains_dominate_dynamics"


def _verdict(example, *args):
    v = example_verdict(example, *args)
    assert v.valid
    return v


CASES = [("platoon", "1/2"), ("rooms", 1, "1/200", "1/200")]


@pytest.mark.parametrize("case", CASES, ids=[c[0] for c in CASES])
def test_every_emitted_kind_is_a_kernel_kind_stated_in_proofs(case):
    stated = {k for k, _ in proofs.obligation_pairs()}
    emitted = {o.kind for o in _verdict(*case).obligations}
    assert emitted <= set(obligations.KINDS) and emitted <= stated
    assert GD in emitted


def test_a_quadratic_v_has_one_id_per_class_and_gain():
    ids = {o.id for o in _verdict(*CASES[0]).obligations if o.kind == GD}
    assert ids == {f"{GD}:{c}.{g}" for c in ("follower", "leader") for g in GAIN_NAMES}


def test_an_inf_norm_v_has_one_id_per_class():
    ids = {o.id for o in _verdict(*CASES[1]).obligations if o.kind == GD}
    assert ids == {f"{GD}:room", f"{GD}:first"}


def test_every_id_is_kind_colon_subject():
    for case in CASES:
        for o in _verdict(*case).obligations:
            assert re.fullmatch(rf"{o.kind}:[\w.+<:-]+", o.id), o.id


def test_a_quadratic_v_states_the_equations_proofs_states():
    pairs = {(o.kind, o.equation) for o in _verdict(*CASES[0]).obligations}
    assert pairs <= proofs.obligation_pairs() | {("optimality", None)}
    assert all(obligations.KINDS[k] == e for k, e in pairs)

"""The derived-gain obligations' ids and kinds are stated in proofs/ (issue 12).

The drift test (tests/check/test_obligations.py) compares the kernel's
KINDS with proofs/ on the hand-written case study; these certificates
carry the new obligations: ``gains_dominate_dynamics:<class>`` for an
∞-norm V with a proven cover, ``gains_dominate_dynamics:<class>.<gain>``
for a quadratic V.
"""

import importlib.util
import re
from functools import lru_cache
from pathlib import Path

import pytest

import proofs
from certify import api
from certify.check import obligations, verify
from certify.check.network import GAIN_NAMES
from certify.spec import load_spec

ROOT = Path(__file__).resolve().parents[2]
_spec = importlib.util.spec_from_file_location("certbuild", ROOT / "tests/data/certificates/build.py")
build = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(build)
GD = "gains_dominate_dynamics"


@lru_cache(maxsize=None)
def _verdict(example, *args):
    payload = api.design(load_spec(ROOT / "examples" / example / "network.toml"), *args).payload()
    v = verify.check_certificate(build.sign(payload), build.public_pem("signer"))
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

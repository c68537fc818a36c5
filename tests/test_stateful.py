"""Stateful: design → sign → check → mutate → check, in any order.

A Hypothesis state machine keeps one spec, the certificate last designed
for it and the one last mutated. Invariants: what certify designs and
signs always checks VALID; a mutation that is not re-signed never does
(unless the signed bytes are untouched); a re-signed lie about the
numbers is VALID exactly when the paper's inequalities still hold (the
oracle of tests/test_fuzz_check.py, for the case study's gains); another
key never verifies.
"""

import base64
import copy
import json
from fractions import Fraction
from pathlib import Path

from hypothesis import HealthCheck, settings
from hypothesis import strategies as st
from hypothesis.stateful import RuleBasedStateMachine, initialize, invariant, precondition, rule

from certify.check.errors import CertifyError
from certify.errors import DesignError
from certify.check.verify import check_certificate
from certify.parameters.algorithm1 import design_payload
from certify.spec import load_spec

from tests.test_fuzz_check import NUMBER_PATHS, PUB, RATIONAL, _write, oracle, sign

ROOT = Path(__file__).parent.parent
NETWORK = load_spec(ROOT / "examples" / "road_traffic" / "network.toml")
LIAR = (Path(__file__).parent / "data" / "certificates" / "liar.pub").read_bytes()
PRECISIONS = st.sampled_from([Fraction(4, 5), Fraction(1, 2), Fraction(1), Fraction(1, 10),
                              Fraction(3, 7)])
_DESIGNS = {}


def designed(precision, eta_x):
    """Return the design payload, cached: the design is deterministic."""
    key = (precision, eta_x)
    if key not in _DESIGNS:
        _DESIGNS[key] = design_payload(NETWORK, precision, eta_x=eta_x)
    return copy.deepcopy(_DESIGNS[key])


class Pipeline(RuleBasedStateMachine):
    """Design, sign, check and mutate certificates of the case study."""

    @initialize(precision=PRECISIONS)
    def start(self, precision):
        self.payload = designed(precision, None)
        self.envelope = sign(self.payload)
        self.checked = None

    @rule(precision=PRECISIONS, grid=st.sampled_from([None, Fraction(1, 10), Fraction(1, 100)]))
    def redesign(self, precision, grid):
        try:
            self.payload = designed(precision, grid)
        except DesignError as err:    # a grid too coarse for (19) is refused, clearly
            assert err.equation == "(19)", err
            return
        self.envelope = sign(self.payload)

    @rule()
    def check(self):
        verdict = check_certificate(self.envelope, PUB.read_bytes())
        self.checked = verdict
        assert verdict.valid, [o.id for o in verdict.failed] + list(verdict.problems)
        assert json.loads(base64.b64decode(json.loads(self.envelope)["payload"])) == self.payload

    @rule()
    def check_with_another_key(self):
        verdict = check_certificate(self.envelope, LIAR)
        assert not verdict.valid and "signature" in verdict.problems[0]

    @rule(action=st.sampled_from(["payload", "sig", "type", "drop", "keyid"]), where=st.data())
    def tamper_without_signing(self, action, where):
        env = json.loads(self.envelope)
        if action in ("payload", "sig"):
            field = env if action == "payload" else env["signatures"][0]
            key = "payload" if action == "payload" else "sig"
            raw = bytearray(base64.b64decode(field[key]))
            raw[where.draw(st.integers(0, len(raw) - 1))] ^= 1 << where.draw(st.integers(0, 7))
            field[key] = base64.b64encode(bytes(raw)).decode()
        elif action == "type":
            env["payloadType"] = "application/json"
        elif action == "drop":
            del env[where.draw(st.sampled_from(sorted(env)))]
        else:
            env["signatures"][0]["keyid"] = "00" * 32       # informative only
        verdict = _check_or_error(json.dumps(env).encode())
        if action == "keyid":
            assert verdict.valid
        else:
            assert verdict is None or not verdict.valid

    @rule(data=st.data())
    def lie_and_resign(self, data):
        lie = copy.deepcopy(self.payload)
        *head, last = data.draw(st.sampled_from(NUMBER_PATHS))
        node = lie
        for k in head:
            node = node[k]
        node[last] = _write(data.draw(RATIONAL))
        verdict = check_certificate(sign(lie), PUB.read_bytes())
        broken = oracle(lie)
        assert verdict.valid is (broken is None), broken or [o.id for o in verdict.failed]

    @precondition(lambda self: self.checked is not None)
    @invariant()
    def last_check_saw_every_kind(self):
        from certify.check.obligations import KINDS
        assert {o.kind for o in self.checked.obligations} >= set(KINDS)


def _check_or_error(raw):
    try:
        return check_certificate(raw, PUB.read_bytes())
    except CertifyError as err:
        assert str(err)
        return None


Pipeline.TestCase.settings = settings(settings.default, stateful_step_count=8,
                                      max_examples=max(10, settings.default.max_examples // 3),
                                      suppress_health_check=[HealthCheck.too_slow])
TestPipeline = Pipeline.TestCase

"""The checker's obligations and the hypotheses of proofs/ agree.

``certify check`` discharges ``certify.check.obligations.KINDS`` (kind ->
paper equation); proofs/ states the paper's results with hypotheses that
carry those kinds. If one side gains or loses an obligation, or an
equation number changes on one side only, these tests fail.
"""

import dataclasses

import pytest

import proofs
from certify.check import obligations


def drift(kinds, pairs):
    """Return the pairs only the checker has and those only proofs/ has."""
    checker = set(kinds.items())
    return checker - pairs, pairs - checker


def test_checker_and_proofs_state_the_same_obligations():
    only_checker, only_proofs = drift(obligations.KINDS, proofs.obligation_pairs())
    assert not only_checker, f"checked but stated in no proofs/ hypothesis: {only_checker}"
    assert not only_proofs, f"stated in proofs/ but not checked: {only_proofs}"


def test_every_kind_has_a_single_equation():
    pairs = proofs.obligation_pairs()
    assert len({k for k, _ in pairs}) == len(pairs)


def test_removing_a_checker_obligation_is_caught(monkeypatch):
    for kind in list(obligations.KINDS):
        reduced = {k: v for k, v in obligations.KINDS.items() if k != kind}
        monkeypatch.setattr(obligations, "KINDS", reduced)
        only_checker, only_proofs = drift(obligations.KINDS, proofs.obligation_pairs())
        assert not only_checker and only_proofs == {(kind, proofs_equation(kind))}
        monkeypatch.undo()


def proofs_equation(kind):
    return next(e for k, e in proofs.obligation_pairs() if k == kind)


def _without_kind(kind):
    """Return every result with the hypotheses of one kind unmarked."""
    out = []
    for r in proofs.RESULTS:
        hyps = tuple(dataclasses.replace(h, kind=None) if h.kind == kind else h
                     for h in r.hypotheses)
        out.append(dataclasses.replace(r, hypotheses=hyps))
    return tuple(out)


@pytest.mark.parametrize("kind", sorted(obligations.KINDS))
def test_removing_a_proofs_hypothesis_is_caught(kind, monkeypatch):
    monkeypatch.setattr(proofs, "RESULTS", _without_kind(kind))
    only_checker, only_proofs = drift(obligations.KINDS, proofs.obligation_pairs(proofs.RESULTS))
    assert only_checker == {(kind, obligations.KINDS[kind])} and not only_proofs


def test_a_changed_equation_number_is_caught(monkeypatch):
    monkeypatch.setitem(obligations.KINDS, "quantization", "(20)")
    only_checker, only_proofs = drift(obligations.KINDS, proofs.obligation_pairs())
    assert only_checker == {("quantization", "(20)")}
    assert only_proofs == {("quantization", "(19)")}


def test_what_the_checker_discharges_is_stated_in_proofs():
    """On the case study the checker emits every kind, each stated in proofs/."""
    from pathlib import Path

    from certify.check.verify import check_certificate
    data = Path(__file__).parent / "data" / "certificates"
    verdict = check_certificate((data / "good.cert").read_bytes(),
                                (data / "signer.pub").read_bytes())
    emitted = {(o.kind, o.equation) for o in verdict.obligations if o.kind != "optimality"}
    assert emitted == proofs.obligation_pairs()


# check-controller: its offence kinds are the Proposition's local hypotheses.
from certify.check import controller  # noqa: E402

CONTROLLER = "check-controller"


def test_controller_checker_and_proposition_state_the_same_obligations():
    pairs = proofs.obligation_pairs(checker=CONTROLLER)
    assert pairs == set(controller.KINDS.items()) == {("safe_set", "Def. safety controller"),
                                                     ("image", "Def. safety controller")}
    # The certificate checker's pairs exclude them, and the reverse.
    assert not pairs & proofs.obligation_pairs()


@pytest.mark.parametrize("kind", sorted(controller.KINDS))
def test_removing_a_controller_obligation_is_caught(kind, monkeypatch):
    monkeypatch.setattr(proofs, "RESULTS", _without_kind(kind))
    only_checker, only_proofs = drift(controller.KINDS,
                                      proofs.obligation_pairs(proofs.RESULTS, CONTROLLER))
    assert only_checker == {(kind, controller.KINDS[kind])} and not only_proofs
    monkeypatch.undo()
    reduced = {k: v for k, v in controller.KINDS.items() if k != kind}
    only_checker, only_proofs = drift(reduced, proofs.obligation_pairs(checker=CONTROLLER))
    assert not only_checker and only_proofs == {(kind, controller.KINDS[kind])}


def test_what_the_controller_checker_refutes_is_stated_in_proofs():
    """The known-bad controllers hit every obligation kind, and only those."""
    import json
    from pathlib import Path
    expected = json.loads((Path(__file__).parent / "data" / "controllers"
                           / "expected.json").read_text())
    refuted = {v["kind"] for v in expected.values() if v["exit"] == 1}
    assert set(controller.KINDS) <= refuted
    stated = {k for k, _ in proofs.obligation_pairs(checker=CONTROLLER)}
    assert refuted - stated <= {"node", "class", "grid", "input"}


def test_controller_kinds_are_the_table_of_the_contract():
    import re
    from pathlib import Path
    text = (Path(__file__).parent.parent / "docs" / "certificate.md").read_text(encoding="utf-8")
    table = text[text.index("## Controller obligation kinds"):].split("\n## ")[0]
    rows = re.findall(r"^\| `(\w+)` \| ([^|]+?) \|", table, flags=re.M)
    assert dict(rows) == controller.KINDS

"""check_certificate passes its `offer` on: which holding obligations are listed."""

from certify.check import obligations, verify
from certify.listing import TIGHT, Tightest
from tests.helpers import CERTS


def test_above_list_all_the_offer_chooses_the_holding_obligations_listed(monkeypatch):
    monkeypatch.setattr(obligations, "LIST_ALL", 1)   # the case study's 16 nodes: compact
    good, pub = (CERTS / "good.cert").read_bytes(), (CERTS / "signer.pub").read_bytes()
    bare = verify.check_certificate(good, pub)
    offered = verify.check_certificate(good, pub, offer=Tightest())
    assert bare.valid and offered.valid and bare.counts == offered.counts
    assert bare.obligations == ()   # nothing fails, and no caller chose any that hold
    kinds = {o.kind for o in offered.obligations}
    assert offered.obligations and all(o.holds is True for o in offered.obligations)
    assert all(sum(o.kind == k for o in offered.obligations) <= TIGHT for k in kinds)
    assert len(offered.obligations) == sum(min(c, TIGHT) for c in offered.counts.values())

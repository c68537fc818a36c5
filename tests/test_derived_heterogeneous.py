"""examples/heterogeneous without its gains gives the hand-derived design (issue 12)."""

from pathlib import Path

import pytest

from certify import api
from certify.check.verify import check_payload
from certify.spec import derivation, load_spec

ROOT = Path(__file__).resolve().parents[1]
HETERO = ROOT / "examples/heterogeneous/network.toml"


def _bare(dst, starts):
    lines = HETERO.read_text().splitlines()
    kept = [line for line in lines if not line.startswith(starts)]
    assert len(lines) - len(kept) == 5 * len(starts)   # five classes lose the lines
    dst.write_text("\n".join(kept) + "\n")
    return dst


def _payload(spec, *args):
    return {k: v for k, v in api.design(load_spec(spec), *args).payload().items()
            if k != "created"}


@pytest.mark.parametrize("starts", [("gains =",), ("gains =", "lyapunov =")],
                         ids=["inf_norm-written", "auto"])
@pytest.mark.parametrize("args", [(1, "1/100"), ("4/5",)], ids=["grid", "no-grid"])
def test_deleting_the_gains_gives_the_same_design(tmp_path, starts, args):
    hand = _payload(HETERO, *args)
    bare = _bare(tmp_path / "bare.toml", starts)
    derived = _payload(bare, *args)
    assert derived["network"] == hand["network"]   # the gains, V and all, as written by hand
    chosen = derived["design"].pop("lyapunov", {})
    assert set(chosen) == (set(hand["network"]["classes"]) if "lyapunov =" in starts else set())
    assert all(c["kind"] == "inf_norm" for c in chosen.values())
    assert derived == hand   # sigma, lambda, epsilon, eta per node: identical
    assert derivation(load_spec(bare)).keys() == chosen.keys()
    obs, problems = check_payload(derived)
    assert not problems and obs and all(o.holds for o in obs)

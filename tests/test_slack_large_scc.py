"""Slacks of an SCC above 64 nodes carry the kernel's own obligation id.

The kernel names a large SCC's (26) obligation by its first node and
size; the search side's slacks must use the same id, or the report loses
the tightest margin of (26).
"""

import subprocess
import sys
from fractions import Fraction as F
from pathlib import Path
from types import SimpleNamespace

from certify.check.verify import check_payload
from certify.parameters.algorithm1 import design
from certify.slack import families, slacks
from certify.spec import load_spec

GENERATE = Path(__file__).resolve().parent.parent / "examples" / "building" / "generate.py"


def _building(tmp_path, rooms):
    subprocess.run([sys.executable, str(GENERATE), "--rooms", str(rooms), "--seed", "1",
                    "--out", str(tmp_path), "--inline"], check=True, capture_output=True)
    return load_spec(tmp_path / "building.toml")


def test_small_gain_slack_matches_the_kernel_id(tmp_path):
    network = _building(tmp_path, 90)
    d = design(network, F(1))
    payload, quotient = d.payload(), d.prepared.quotient
    obs, problems = check_payload(payload)
    assert not problems and all(o.holds for o in obs)
    kernel = [o.id for o in obs if o.kind == "small_gain"]
    assert len(quotient.sccs) == 1 and len(quotient.sccs[0]) == 90
    margins = [m for m in slacks(payload, quotient) if m.kind == "small_gain"]
    assert [m.id for m in margins] == kernel and len(margins[0].id) < 40
    assert margins[0].value > 0
    fam = {f.kind: f for f in families(SimpleNamespace(obligations=obs), margins)}
    assert fam["small_gain"].tightest == margins[0]

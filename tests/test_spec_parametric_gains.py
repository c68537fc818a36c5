"""A parametric class that omits its gains is refused clearly (issues 12 and 14)."""

import re
import subprocess
import sys
from pathlib import Path

import pytest

from certify.check.errors import SpecError
from certify.spec import load_spec

ROOT = Path(__file__).resolve().parents[1]


def test_a_table_class_without_gains_names_the_class_and_key(tmp_path):
    subprocess.run([sys.executable, ROOT / "examples/building/generate.py", "--rooms", "12",
                    "--seed", "0", "--out", tmp_path], check=True, capture_output=True)
    text = (tmp_path / "building.toml").read_text()
    bare = re.sub(r"^gains = \{[^}]*\}\n", "", text, flags=re.M)
    assert bare != text
    (tmp_path / "building.toml").write_text(bare)
    with pytest.raises(SpecError) as info:
        load_spec(tmp_path / "building.toml")
    err = info.value
    assert re.fullmatch(r"classes\.room\d\.gains", err.key) and err.cls == err.key.split(".")[1]
    assert err.equation == "(16)–(18)" and "formulas in its parameters" in err.message
    assert "in the parameters" in err.fix

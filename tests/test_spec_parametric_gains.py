"""A parametric class that omits its gains gets formulas in its parameters (issues 12, 14)."""

import re
import subprocess
import sys
from pathlib import Path

import pytest

from certify.check.errors import SpecError
from certify.spec import load_spec, normalize

ROOT = Path(__file__).resolve().parents[1]


def _building(tmp_path):
    subprocess.run([sys.executable, ROOT / "examples/building/generate.py", "--rooms", "12",
                    "--seed", "0", "--out", tmp_path], check=True, capture_output=True)
    return tmp_path / "building.toml"


def test_a_table_class_without_gains_gets_the_hand_written_formulas(tmp_path):
    spec = _building(tmp_path)
    text = spec.read_text()
    bare = re.sub(r"^gains = \{[^}]*\}\n", "", text, flags=re.M)
    assert bare != text
    (tmp_path / "bare.toml").write_text(bare)
    hand, derived = normalize(load_spec(spec)), normalize(load_spec(tmp_path / "bare.toml"))
    assert derived == hand
    assert hand["classes"]["room3"]["gains"]["kappa"] == "(1 - a1 - a2 - a3 - b)*r"


def test_a_table_class_whose_gain_needs_max_names_the_class_and_key(tmp_path):
    spec = _building(tmp_path)
    bare = re.sub(r"^gains = \{[^}]*\}\n", "", spec.read_text(), flags=re.M)
    # a heater whose sign follows T_e: its coefficient is positive on some rows, negative on others
    bare = bare.replace("c*u", "T_e*u")
    (tmp_path / "bare.toml").write_text(bare)
    with pytest.raises(SpecError) as info:
        load_spec(tmp_path / "bare.toml")
    err = info.value
    assert re.fullmatch(r"classes\.room\d\.dynamics\.T", err.key)
    assert err.cls == err.key.split(".")[1]
    assert err.equation == "(16)–(18)" and "abs(...)" in err.message and err.fix

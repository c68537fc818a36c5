"""The repository stands alone: nothing points at the developers' folder."""

import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
# Built from parts so that this file does not match itself.
NEEDLES = ("../" + "shared", "/work/" + "shared", 'parent / "' + 'shared"')


def _tracked():
    try:
        out = subprocess.run(["git", "ls-files", "-z"], cwd=ROOT, capture_output=True,
                             check=True).stdout
    except (OSError, subprocess.CalledProcessError):
        pytest.skip("not a git checkout: cannot list the tracked files")
    return [ROOT / p for p in out.decode().split("\0") if p]


def test_no_tracked_file_points_at_the_developers_folder():
    offenders = []
    for path in _tracked():
        if not path.is_file():
            continue
        text = path.read_bytes().decode("utf-8", "replace")
        offenders += [f"{path.relative_to(ROOT)}: {n}" for n in NEEDLES if n in text]
    assert offenders == []


def test_the_needles_would_be_found():
    sample = "see " + NEEDLES[0] + "/paper/README.md"
    assert any(n in sample for n in NEEDLES)

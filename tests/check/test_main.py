"""python -m certify.check: the kernel's own front end."""

import subprocess
import sys

from tests.helpers import CERTS as DATA, ROOT, SEARCH_STACK


def kernel(*args):
    return subprocess.run([sys.executable, "-m", "certify.check", *map(str, args)],
                          capture_output=True, text=True, encoding="utf-8", cwd=ROOT, timeout=60)


def test_the_kernel_front_end_says_valid_or_names_the_failing_obligations():
    ok = kernel(DATA / "good.cert", "--pub", DATA / "signer.pub")
    assert (ok.returncode, ok.stdout) == (0, "VALID: 103 obligations hold\n")
    bad = kernel(DATA / "vartheta_too_small.cert", "--pub", DATA / "liar.pub")
    lines = bad.stdout.splitlines()
    assert bad.returncode == 1 and lines[0] == "INVALID"
    assert "  compositional:G3.even<-G3.even (14) fails" in lines
    assert all(line.startswith("  compositional:") for line in lines[1:])
    lie = kernel(DATA / "good.cert", "--pub", DATA / "liar.pub")
    assert lie.returncode == 1 and "signature does not verify" in lie.stdout
    for args in ((DATA / "not_json.cert", "--pub", DATA / "signer.pub"), (DATA / "good.cert",)):
        proc = kernel(*args)
        assert proc.returncode == 2 and proc.stdout == "" and "Traceback" not in proc.stderr


def test_the_kernel_front_end_imports_no_search_code():
    proc = subprocess.run([sys.executable, "-X", "importtime", "-m", "certify.check",
                           DATA / "good.cert", "--pub", DATA / "signer.pub"],
                          capture_output=True, text=True, cwd=ROOT, timeout=60)
    modules = {line.split("|")[-1].strip() for line in proc.stderr.splitlines()
               if line.startswith("import time:")}
    search = {m for m in modules if m.startswith("certify.") and not m.startswith("certify.check")}
    assert proc.returncode == 0 and "certify.check.verify" in modules
    assert not modules & set(SEARCH_STACK) and search <= {"certify.api"}, sorted(search)

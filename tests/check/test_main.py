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
    # certify/__init__ loads its API shim and DesignError (certify.errors: only check.errors)
    assert not modules & set(SEARCH_STACK) and search <= {"certify.api", "certify.errors"}, \
        sorted(search)


def test_the_front_end_in_process_prints_exactly_what_holds(capsys):
    """In process, so that mutation testing sees it (a subprocess it cannot)."""
    from certify.check.__main__ import main
    from certify.check.verify import check_files
    good, pub = DATA / "good.cert", DATA / "signer.pub"
    assert main([str(good), "--pub", str(pub)]) == 0
    n = sum(check_files(good, pub).counts.values())
    assert capsys.readouterr() == (f"VALID: {n} obligations hold\n", "")
    lie, liar = DATA / "eta_x_one_fifth.cert", DATA / "liar.pub"
    assert main([str(lie), "--pub", str(liar)]) == 1
    verdict = check_files(lie, liar)
    failing = [f"  {o.id} {o.equation} fails\n" for o in verdict.obligations if o.holds is False]
    assert failing and all(o.holds is not None for o in verdict.obligations)
    assert capsys.readouterr().out == "INVALID\n" + "".join(failing)


def test_the_front_end_in_process_refuses_bad_arguments_and_files(capsys, tmp_path):
    from certify.check.__main__ import USAGE, main
    for argv in ([], ["a", "--pub"], ["a", "--key", "b"], ["a", "--pub", "b", "c"]):
        assert main(argv) == 2
        assert capsys.readouterr() == ("", USAGE + "\n")
    missing = tmp_path / "none.cert"
    assert main([str(missing), "--pub", str(DATA / "signer.pub")]) == 2
    out, err = capsys.readouterr()
    assert out == "" and err.startswith(f"UNREADABLE: {missing}: cannot read")


def test_the_kernel_front_end_counts_what_it_checked_not_what_it_listed(monkeypatch, capsys):
    from certify.check import obligations, verify
    from certify.check.__main__ import main
    monkeypatch.setattr(obligations, "LIST_ALL", 1)   # the case study's 16 nodes: compact
    good, pub = DATA / "good.cert", DATA / "signer.pub"
    v = verify.check_files(good, pub)
    assert v.valid and len(v.obligations) < sum(v.counts.values())
    assert main([str(good), "--pub", str(pub)]) == 0
    assert capsys.readouterr().out == f"VALID: {sum(v.counts.values())} obligations hold\n"

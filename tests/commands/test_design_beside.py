"""certify design with its self-check beside the search (`certify.beside`).

A network of CSV tables is designed in a search process while a check
process reads the network with the kernel; the check then runs in
parts. It must sign byte for byte what the design in one process signs
(``--jobs 1``), refuse what that refuses with the same fields, and
report a process that dies instead of hanging or passing.
"""

import argparse
import multiprocessing
import os
from pathlib import Path

import pytest

from certify import beside, certificate
from certify.commands import design as design_command
from certify.errors import DesignError
from tests.helpers import certify, fields, refused, run, run_error
from tests.test_building import generate

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def building(tmp_path_factory):
    out = tmp_path_factory.mktemp("beside")
    generate(out, 300, 2)
    assert run("keygen", out / "keys")[0] == 0
    return out / "building.toml", out / "keys"


def _design(spec, keys, out, *extra):
    return run_error("design", spec, "--precision", "1", *extra, "--key",
                     keys / "certify.key", "-o", out, seconds=120)


def _args(*argv):
    parser = argparse.ArgumentParser()
    design_command.add_arguments(parser)
    return parser.parse_args([str(a) for a in argv])


def test_the_parts_sign_what_one_process_signs(building, tmp_path):
    spec, keys = building
    made = {}
    for jobs in ("1", "2", "3"):
        out = tmp_path / jobs / "b.cert"
        out.parent.mkdir()
        code, _, err, shown = _design(spec, keys, out, "--jobs", jobs)
        assert code == 0, (err, shown)
        made[jobs] = (out.read_bytes(), out.with_name("b.parameters.csv").read_bytes())
    assert made["1"] == made["2"] == made["3"]
    code, out, _ = run("check", tmp_path / "2" / "b.cert", "--pub", keys / "certify.pub",
                       "--data", spec.parent)
    assert code == 0 and "VALID" in out
    assert multiprocessing.active_children() == []


def test_the_check_uses_the_network_it_read_ahead(building, tmp_path):
    spec, _ = building
    args = _args(spec, "--precision", "1")
    payload, bad, problems, ahead = beside.design(args, tmp_path / "b.cert", 2)
    assert ahead is True and bad == () and problems == ()
    assert payload["parameters_table"]["path"] == "b.parameters.csv"
    assert (tmp_path / "b.parameters.csv").exists()


@pytest.mark.parametrize("jobs", ["1", "2"])
def test_a_design_the_kernel_refutes_is_refused_alike(building, tmp_path, monkeypatch, jobs):
    """The search lies about one room's grid: both ways name that obligation and sign nothing."""
    spec, keys = building
    honest = certificate.of_design

    def lie(design):
        payload = honest(design)
        payload["parameters"]["r7"]["eta_x"] = "10"
        return payload

    monkeypatch.setattr(certificate, "of_design", lie)
    out = tmp_path / "b.cert"
    code, _, err, shown = _design(spec, keys, out, "--jobs", jobs)
    assert code == 1, err
    assert fields(shown, "key", "equation", "file") == {
        "kind": "DesignError", "key": "quantization:r7", "equation": "(19)", "file": str(spec)}
    assert "certify check would refuse this design" in shown.message
    assert not out.exists()
    assert multiprocessing.active_children() == []


def test_a_search_error_is_the_same_on_two_cores(building, tmp_path):
    spec, keys = building
    seen = []
    for jobs in ("1", "2"):
        code, _, err, shown = _design(spec, keys, tmp_path / f"{jobs}.cert", "--jobs", jobs,
                                      "--eta-x", "100")
        seen.append((code, fields(shown, "key", "equation", "file", "value"), shown.message))
    assert seen[0] == seen[1] and seen[0][0] in (1, 2)
    assert multiprocessing.active_children() == []


def _die(conn):
    os._exit(3)


def _dying():
    """Return our end of a pipe and a process that holds the other end and exits 3."""
    ctx = multiprocessing.get_context("fork")
    near, far = ctx.Pipe()
    proc = ctx.Process(target=_die, args=(far,))
    proc.start()
    far.close()
    return near, proc


def test_a_process_that_dies_is_reported_with_its_exit_code():
    near, proc = _dying()
    err = refused(beside._receive, near, proc, "check", error=DesignError)
    assert "check process ended without a result (exit code 3)" in err.message
    assert err.key == "--jobs" and "--jobs 1" in err.fix


def test_a_message_to_a_dead_check_is_that_it_died_not_a_broken_pipe():
    """A broken pipe would end certify with exit 0 (cli.main's head-pipe case): never here."""
    near, proc = _dying()
    proc.join()
    err = refused(beside._send, near, ("payload", {"x": "1" * 100000}), proc, error=DesignError)
    assert "check process ended without a result (exit code 3)" in err.message


def test_which_designs_run_beside(building, tmp_path, monkeypatch):
    spec, _ = building
    plain = ROOT / "examples" / "road_traffic" / "network.toml"
    monkeypatch.setattr(os, "cpu_count", lambda: 8)
    assert beside.wanted(_args(spec)) == beside.MAX_JOBS == 4
    assert beside.wanted(_args(spec, "--jobs", "3")) == 3
    assert beside.wanted(_args(spec, "--jobs", "1")) == 1
    assert beside.wanted(_args(plain)) == 1                  # no [tables]: one process
    assert beside.wanted(_args(tmp_path / "missing.toml")) == 1   # the design says why
    (tmp_path / "bad.toml").write_text("[tables\n")
    assert beside.wanted(_args(tmp_path / "bad.toml")) == 1
    monkeypatch.setattr(os, "cpu_count", lambda: 1)
    assert beside.wanted(_args(spec)) == 1


@pytest.mark.parametrize("value", ["0", "x", "-2", "65"])
def test_a_bad_number_of_jobs_is_refused(building, value):
    spec, _ = building
    proc = certify("design", spec, "--precision", "1", "--jobs", value)
    assert proc.returncode == 2
    assert "--jobs" in proc.stderr and "not a number of processes from 1 to 64" in proc.stderr


def test_the_parts_failures_come_in_the_kernels_listing_order():
    """The first failure named is the one a one-process check would list first."""
    from certify.check.obligations import _ob

    late = _ob("compositional", "r2<-r1", False)
    early = _ob("quantization", "r9", False)
    again = _ob("small_gain", "r0+r1", False)
    bad, problems, ahead = beside._merge([([late, again], ("p",), True),
                                          ([again, early], ("p", "q"), False)])
    kinds = [o.kind for o in bad]
    assert kinds.index("quantization") < kinds.index("compositional") < kinds.index("small_gain")
    assert len(bad) == 4 and problems == ("p", "q") and ahead is False

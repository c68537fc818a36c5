"""certify check-controller: refusals of the controller file it reads."""

import base64
import json
import sys
import tracemalloc
from fractions import Fraction as F

from certify.check.controller import MAX_JSON_BYTES, grid_limit
from certify.commands.check_controller import read_limit
from certify.check.network import load_network
from certify.check import verify
from tests.helpers import (CERTS, GOOD_CERT as CERT, GOOD_JSON, SCOTS as SCS, _controller, fields,
                           run, run_error)
from tests.test_fuzz_check import GOOD, PUB


def test_check_controller_escapes_what_stdout_cannot_encode(monkeypatch):
    import io

    from certify.cli import main
    from certify.commands import check_controller as controller_cli
    # Optimality details carry ϖ and η; a stdout in ASCII must not crash on them.
    lie = verify.Verdict(False, (), None, "0" * 64, (), ("ϖ ≤ 4/5 fails",))
    monkeypatch.setattr(controller_cli, "check_files", lambda cert, pub, data=None: lie)
    out = io.TextIOWrapper(io.BytesIO(), encoding="ascii")
    monkeypatch.setattr(sys, "stdout", out)
    code = main(["check-controller", str(CERTS / "good.cert"), str(SCS), "--pub",
                 str(CERTS / "signer.pub"), "--cell", "G1:3"])
    out.flush()
    text = out.buffer.getvalue().decode("ascii")
    assert code == 1
    assert text == "UNSAFE: the certificate does not verify: \\u03d6 \\u2264 4/5 fails\n"


def test_a_controller_may_claim_no_bigger_grid_than_the_certificate_has(tmp_path):
    """Before: a 260-byte controller claiming 10^7 cells took minutes and 750 MB."""
    cert = json.loads(base64.b64decode(json.loads(GOOD)["payload"]))
    quotient = load_network(cert["network"]).quotient()
    # G1.odd: state set [0, 50] at eta_x 1/10 is 502 points; 16 times that at most.
    assert grid_limit(quotient.nodes["G1.odd"].cls, F(1, 10)) == 16 * 502
    assert read_limit(quotient, cert["parameters"], "G1.odd") == 16 * 502
    assert read_limit(quotient, cert["parameters"], None) == 16 * 502
    huge = tmp_path / "huge.json"
    huge.write_text(json.dumps(_controller(grid={"eta": ["1/10"], "first": [50],
                                                 "count": [10 ** 7]},
                                           winning=[[0, 10 ** 7 - 1, [0]]])))
    assert huge.stat().st_size < 300
    tracemalloc.start()
    try:
        code, _, err, error = run_error("check-controller", CERT, huge, "--pub", PUB, seconds=20)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert code == 2 and fields(error, "file", "key", "value") == {
        "kind": "FormatError", "file": str(huge), "key": "grid.count", "value": [10 ** 7]}
    assert "8032" in error.message and err == f"certify check-controller: cannot read: {error}\n"
    assert peak < 64 << 20          # refused before a cell was allocated
    # A grid 16 times finer than eta_x fits and is judged.
    fine = tmp_path / "fine.json"
    fine.write_text(json.dumps(_controller(grid={"eta": ["1/160"], "first": [800],
                                                 "count": [1601]}, winning=[])))
    code, out, _ = run("check-controller", CERT, fine, "--pub", PUB, "--json")
    report = json.loads(out)
    assert code == 0 and (report["safe"], report["cells"], report["pairs"]) == (True, 0, 0)
    assert run("check-controller", CERT, fine, "--pub", PUB)[1].startswith("SAFE: 0 winning cells")


def test_a_big_controller_json_is_refused_unparsed(tmp_path):
    """Before: a 100 MB controller JSON was parsed whole (2.7 GB)."""
    big = tmp_path / "big.json"
    text = GOOD_JSON.rstrip()[:-1] + ',"pad":"' + "x" * MAX_JSON_BYTES + '"}'
    big.write_text(text)
    code, _, err, error = run_error("check-controller", CERT, big, "--pub", PUB, seconds=20)
    assert code == 2 and fields(error, "file", "key") == {
        "kind": "FormatError", "file": str(big), "key": None}
    assert error.value == MAX_JSON_BYTES + 1 and str(MAX_JSON_BYTES) in error.message
    assert err == f"certify check-controller: cannot read: {error}\n"


def test_a_duplicate_key_in_a_controller_is_refused(tmp_path):
    path = tmp_path / "dup.json"
    path.write_text(GOOD_JSON.replace('"node":"G1.odd"', '"node":"G1.odd","node":"G2.odd"'))
    code, _, err, error = run_error("check-controller", CERT, path, "--pub", PUB)
    assert code == 2 and fields(error, "file", "key", "value") == {
        "kind": "FormatError", "file": str(path), "key": None, "value": "node"}
    assert err == f"certify check-controller: cannot read: {error}\n"

"""certify design checks the payload it signs with the kernel's whole check.

The design's own discharge is skipped on the command line (one exact
check is enough), so the pre-signing check must refuse a wrong design.
"""

from pathlib import Path

from certify import certificate
from tests.helpers import fields, run, run_error

SPEC = Path(__file__).resolve().parents[2] / "examples/road_traffic/network.toml"


def test_a_design_the_kernel_refutes_is_not_signed(monkeypatch, tmp_path):
    honest = certificate.of_design

    def lie(design):   # a grid 100 times coarser than (19) allows, for one node
        payload = honest(design)
        node = sorted(payload["parameters"])[0]
        payload["parameters"][node]["eta_x"] = "10"
        return payload

    monkeypatch.setattr(certificate, "of_design", lie)
    assert run("keygen", tmp_path / "keys")[0] == 0
    code, out, err, shown = run_error("design", SPEC, "--precision", "4/5", "--key",
                                      tmp_path / "keys" / "certify.key", "-o", tmp_path / "c.cert")
    assert code == 1, (out, err)   # a design the check refutes: a verdict against it
    # the failing obligation, by the id certify check lists it under, and its equation
    assert fields(shown, "key", "equation", "file") == {
        "kind": "DesignError", "key": "quantization:G1.even", "equation": "(19)",
        "file": str(SPEC)}
    assert "certify check would refuse this design" in shown.message
    assert "(19)" not in shown.message   # the equation is a field, rendered once
    assert not (tmp_path / "c.cert").exists()


def test_the_honest_design_is_signed(tmp_path):
    assert run("keygen", tmp_path / "keys")[0] == 0
    code, _, err = run("design", SPEC, "--precision", "4/5", "--key",
                       tmp_path / "keys" / "certify.key", "-o", tmp_path / "c.cert")
    assert code == 0, err
    assert (tmp_path / "c.cert").exists()

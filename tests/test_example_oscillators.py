"""The elementary-function example runs end to end, on a grid for CI.

``examples/oscillators/`` (sin and tanh coupling): design, check,
synthesize, check-controller and simulate, as its README runs them, at
ϖ = 1, η^x = 3/200, η^u = 1/10 (4,489 grid points) instead of the
README's ϖ = 1/2, η^x = η^u = 1/100.
"""

import json
from pathlib import Path

from certify.cli import main
from certify.commands.simulate import load_controllers
from certify.simulation import _axis_names, simulate
from certify.spec import load_spec

SPEC = Path(__file__).resolve().parents[1] / "examples" / "oscillators" / "network.toml"


def _run(capsys, *argv):
    code = main([str(a) for a in argv])
    return code, capsys.readouterr().out


def test_the_oscillators_run_end_to_end(tmp_path, capsys):
    key, pub = tmp_path / "k" / "certify.key", tmp_path / "k" / "certify.pub"
    cert, store = tmp_path / "osc.cert", tmp_path / "store"
    assert _run(capsys, "keygen", tmp_path / "k")[0] == 0
    code, out = _run(capsys, "design", SPEC, "--precision", "1", "--eta-x", "3/200",
                     "--eta-u", "1/10", "--key", key, "-o", cert)
    assert code == 0 and "λ = 4/5" in out
    code, out = _run(capsys, "check", cert, "--pub", pub)
    assert code == 0 and "VALID" in out and "all 10 obligations hold" in out
    code, out = _run(capsys, "synthesize", cert, "--pub", pub, "--workers", "0", "--out", store)
    assert code == 0 and "each checked exactly" in out
    # 67 x 67 grid points over S = [-1/2, 1/2]^2; all 65 x 65 inside S win.
    assert out.split("chain.cell", 1)[1].split()[:3] == ["4489", "4225", "4225"]
    code, out = _run(capsys, "check-controller", cert, store, "--pub", pub)
    assert code == 0 and "1 of 1 controllers SAFE" in out and "46475 pairs" in out
    png = tmp_path / "osc.png"
    code, out = _run(capsys, "simulate", SPEC, "--cert", cert, "--controllers", store,
                     "--cells", "20", "--steps", "40", "--seed", "3", "--plot", png, "--json")
    counts = json.loads(out)
    assert code == 0 and (counts["violations"], counts["domain_exits"]) == (0, 0)
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # The figure's axes are named from the spec, not the road-traffic case.
    run = simulate(load_spec(SPEC), load_controllers(store), 3, 2, seed=0)
    assert _axis_names(run, 0) == ("state x (of x, v)", "input u")

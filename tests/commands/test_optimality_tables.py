"""An optimality claim on a network whose nodes are in CSV tables."""

import json

from tests.helpers import run
from tests.test_building import generate


def test_an_optimal_design_with_a_parameters_table_checks_valid(tmp_path):
    # The table nodes' parameters are in b.parameters.csv, not in the payload's
    # `parameters`: the optimality check must take the parameters the checker read
    # (inline and table merged), or it finds the table nodes missing and refuses.
    generate(tmp_path, 4, 1)
    assert run("keygen", tmp_path / "keys")[0] == 0
    cert, pub = tmp_path / "b.cert", tmp_path / "keys" / "certify.pub"
    code, _, err = run("design", tmp_path / "building.toml", "--optimize", "precision",
                       "--eta-x", "1/100", "--key", tmp_path / "keys" / "certify.key",
                       "-o", cert, seconds=300)
    assert code == 0, err
    code, out, err = run("check", cert, "--pub", pub, "--json", seconds=300)
    assert code == 0, err
    got = json.loads(out)
    ids = [o["id"] for o in got["obligations"]]
    assert got["valid"] is True and "optimality:bound" in ids
    assert (tmp_path / "b.parameters.csv").exists()

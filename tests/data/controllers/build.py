"""Build the known-bad controllers the controller-check tests use.

Run ``python tests/data/controllers/build.py`` to (re)write every file
here from SCOTS's real controller (``traffic_g1_odd_eta0.1.scs``, as SCOTS
v0.2 wrote it: see ``PROVENANCE.md``) and from certify's own synthesis;
``tests/test_controller_check.py`` checks that
the committed files equal a fresh build and that ``certify
check-controller`` gives each the verdict in ``expected.json``: the exit
code and a phrase that names the offending cell.
"""

from __future__ import annotations

import json
import sys
from fractions import Fraction
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[2]
SCOTS = HERE / "traffic_g1_odd_eta0.1.scs"   # as SCOTS v0.2 wrote it (PROVENANCE.md)
SPEC = ROOT / "examples" / "road_traffic" / "network.toml"


def _edit_scots(text, drop=(), add=()):
    """Return SCOTS text with state rows dropped or replaced."""
    lines = text.splitlines()
    start = lines.index("#MATRIX:DATA") + 2
    end = lines.index("#END", start)
    rows = {int(l.split()[0]): l for l in lines[start:end]}
    for i in drop:
        rows.pop(i)
    for row in add:
        rows[int(row.split()[0])] = row + " "
    body = [rows[i] for i in sorted(rows)]
    return "\n".join(lines[:start] + body + lines[end:]) + "\n"


def files():
    """Return file name -> (contents, expected verdict)."""
    sys.path.insert(0, str(ROOT))
    from certify.synthesis.abstraction import abstract
    from certify.synthesis.controller_file import certify_text, scots_text
    from certify.spec import load_spec
    from certify.synthesis.safety import synthesize_safety

    scots = SCOTS.read_text()
    quotient = load_spec(SPEC).quotient()
    g3 = synthesize_safety(abstract(quotient, "G3.odd", Fraction(1, 10)))
    g3_as_g1 = type(g3)("G1.odd", "odd", g3.grid, g3.inputs, g3.allowed)
    coarse = synthesize_safety(abstract(quotient, "G1.odd", Fraction(1, 5)))
    out = {
        "input_leaves_safe.scs": (_edit_scots(scots, add=["60 0 1"]),
                                  {"cell": "G1:3", "exit": 1, "kind": "image", "offending": 60,
                                   "says": "cell 60 at (11) with input (1) reaches"}),
        "hole.scs": (_edit_scots(scots, drop=[50]),
                     {"cell": "G1:3", "exit": 1, "kind": "image", "offending": 1,
                      "says": "meets cell 50 at (10), not winning"}),
        "cell_sticks_out.scs": (_edit_scots(scots, add=["0 1"]),
                                {"cell": "G1:3", "exit": 1, "kind": "safe_set", "offending": 0,
                                 "says": "cell 0 at (5) is [(99/20), (101/20)]"}),
        "wrong_class.scs": (scots_text(g3),
                            {"cell": "G1:3", "exit": 1, "kind": "safe_set", "offending": 50,
                             "says": "cell 50 at (15) is [(299/20), (301/20)], not inside "
                                     "the safe set of node G1.odd (class odd)"}),
        "wrong_class.json": (certify_text(g3_as_g1, ["x"], ["u"]),
                             {"cell": None, "exit": 1, "kind": "safe_set", "offending": 50,
                              "says": "cell 50 at (15)"}),
        "coarse_grid.scs": (scots_text(coarse),
                            {"cell": "G1:3", "exit": 1, "kind": "grid", "offending": 1,
                             "says": "cell 1 at (26/5): grid spacing 1/5"}),
        "garbage.scs": ("#SCOTS:v0.2\n#TYPE:STATICCONTROLLER\nhello\n",
                        {"cell": "G1:3", "exit": 2, "kind": None, "offending": None,
                         "says": "line 3"}),
        "truncated.scs": (scots[:len(scots) // 2],
                          {"cell": "G1:3", "exit": 2, "kind": None, "offending": None,
                           "says": "unexpected end of file"}),
        "float.json": (certify_text(coarse, ["x"], ["u"]).replace('"1/5"', "0.2"),
                       {"cell": None, "exit": 2, "kind": None, "offending": None,
                        "says": "JSON floats are refused"}),
    }
    return out


def main():
    """Write every file and expected.json."""
    built = files()
    for name, (text, _) in built.items():
        (HERE / name).write_text(text)
    expected = {name: verdict for name, (_, verdict) in built.items()}
    (HERE / "expected.json").write_text(json.dumps(expected, indent=1, sort_keys=True) + "\n")


if __name__ == "__main__":
    main()

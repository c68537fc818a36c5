"""Exact wording of representative search-side errors, pinned in one table.

The kernel's sentences are pinned in tests/check/test_wording.py; this is
its companion for the search side (spec reading, table specs, design and
small-gain refusals, signing and key handling, the API, the store). Other
tests assert on an error's fields (key, class, value, equation) and on the
values its message names; the rendered sentences themselves are pinned
here, so that a change of wording is one deliberate edit. Each row gives
the error's class, its fields and its text exactly as the user sees it;
``{tmp}`` in a text stands for the test's temporary directory.
"""

import json
from fractions import Fraction as F
from pathlib import Path

import pytest

import certify
from certify.check.errors import CertifyError, FormatError, SpecError
from certify.errors import DesignError
from certify.parameters import sparse
from certify.parameters.algorithm1 import design
from certify.signing import keygen, sign_payload
from certify.spec import load_spec
from certify.synthesis.store import read_store
from tests.test_algorithm1 import _two_cycle
from tests.test_derive_parametric import _ring
from tests.test_sparse import TWO
from tests.test_spec import _spec
from tests.test_tables_spec import edit, write_building

ROOT = Path(__file__).resolve().parents[1]
CASE = ROOT / "examples" / "road_traffic" / "network.toml"
PEM = b"-----BEGIN PRIVATE KEY-----\nAAAA\n"


def _auto_with_gains(tmp):
    load_spec(_spec(tmp, 'lyapunov = "inf_norm"', 'lyapunov = { kind = "auto" }'))


WALL = ('[classes.wall]\nstates = ["x"]\ninputs = []\ninternal = []\noutputs = ["y"]\n'
        'dynamics = { x = "x/2" }\noutput_map = { y = "x" }\nstate_set = { x = [0, 40] }\n'
        'input_set = {}\nsafe_set = { x = [1, 39] }\nlyapunov = "inf_norm"\n'
        'gains = { psi_lower = "r", psi_upper = "r", kappa = "r/2", rho_w = "0*r", '
        'rho_u = "0*r", gamma_hat = "r", ell = "r" }\n'
        '[subnetworks.G1]\nperiod = 1\nresidues = ["wall"]\noffsets = { wall = [] }\n')


def _edge_from_cell_0(tmp):   # as in tests/test_kernel_loaders.py
    spec = write_building(tmp, 12, WALL)
    edit(tmp, "links.csv", 4, "r1,2,G1:0")
    load_spec(spec)


def _bilinear(tmp):
    load_spec(_ring(tmp, ["1/10", "1/5"], f="(1 - a - b*u)*x + b*w + b*u*(5 - x)"))


def _store_format(tmp):
    (tmp / "manifest.json").write_text(json.dumps(
        {"format": "certify-store/9", "payload_sha256": "0" * 64, "files": {}, "nodes": {},
         "failed": {}}))
    read_store(tmp)


def _payload_float(tmp):
    key, _ = keygen(tmp / "k")
    sign_payload({"parameters": {"G1.odd": {"eta_x": 0.1}}}, key)


SMALL_GAIN_FIX = ("reduce ρ_w or κ of {} on this cycle (or raise its α̲) until the product "
                  "of gains on every cycle is below 1")

# name, call(tmp), error class, fields, rendered text
WORDING = [
    ("spec: auto with gains", _auto_with_gains,
     SpecError, {"key": "classes.odd.gains", "cls": "odd"},
     "{tmp}/network.toml: key 'classes.odd.gains': class odd: lyapunov kind auto derives the "
     "gains: omit them. Fix: remove gains, or name the kind of V"),
    ("table spec: edge from no cell", _edge_from_cell_0,
     SpecError, {"file": "links.csv, row 4", "key": "subnetworks.G1", "value": 0},
     "links.csv, row 4: key 'subnetworks.G1': cell 0 of sub-network G1 does not exist and no "
     "link feeds it (value: 0). Fix: add a [[links]] entry with target = \"G1\" and cell = 0, "
     "or change the offsets"),
    ("parametric gains: not affine", _bilinear,
     SpecError, {"key": "classes.cell.dynamics.x", "cls": "cell", "equation": "(17)"},
     "{tmp}/ring.toml: key 'classes.cell.dynamics.x': class cell: f_x = (1 - a - b*u)*x + b*w "
     "+ b*u*(5 - x) is not affine in the states, inputs and internal inputs (a product or "
     "function of them), so its derivatives are not formulas in the parameters; breaks (17). "
     "Fix: write the gains by hand as formulas in the parameters (c*r, c >= every |∂f/∂v| on "
     "the box, per row), or bind the parameters per node ([nodes.NAME] parameters = {{...}}), "
     "whose classes certify derives one by one"),
    ("design: grid too coarse for (19)",
     lambda tmp: design(load_spec(CASE), F(4, 5), F(1, 5)),
     DesignError, {"key": "--eta-x", "cls": "even", "value": F(1, 5), "equation": "(19)"},
     "key '--eta-x': class even: (19) fails for node G1.even: γ̂(η^x) = 1/5 > 8/75 = "
     "(1-κ)ϖ - ρ_w ϑ - ρ_u η^u (value: 1/5); breaks (19). Fix: use --eta-x <= 8/75 (or omit it)"),
    ("small gain: the critical cycle and its gain",
     lambda tmp: design(_two_cycle(F(3, 2), F(4, 5)), F(1)),
     DesignError, {"key": "P", "value": F(6, 5), "equation": "(25)–(26)"},
     "key 'P': the small-gain condition fails in the SCC {{P, Q}}: r(Γ) >= 1: the gain product "
     "of the critical cycle P <- Q <- P (3/2 * 4/5) is not below 1 (value: 6/5); breaks "
     "(25)–(26). Fix: " + SMALL_GAIN_FIX.format("the class of a node")),
    ("small gain, sparse: the critical cycle and its gain",
     lambda tmp: sparse.design_sparse(*TWO),
     DesignError, {"key": "a", "value": F(36, 25), "equation": "(25)–(26)"},
     "key 'a': the small-gain condition fails in the SCC {{a, b}}: r(Γ) >= 1: the gain product "
     "of the critical cycle a <- b <- a (6/5 * 6/5) is not below 1 (value: 36/25); breaks "
     "(25)–(26). Fix: " + SMALL_GAIN_FIX.format("a node")),
    ("design: unknown method", lambda tmp: design(load_spec(CASE), 1, method="fast"),
     DesignError, {"key": "--method", "value": "fast"},
     "key '--method': the method is dense or sparse (value: fast)"),
    ("api: a float", lambda tmp: certify.exact(0.1, "precision"),
     DesignError, {"key": "precision", "value": "0.1"},
     "key 'precision': a float is not an exact number (value: 0.1). Fix: pass a Fraction or a "
     "string such as \"1/10\""),
    ("signing: not a private key", lambda tmp: certify.sign({"format": "x"}, PEM),
     CertifyError, {"key": "private_key"},
     "key 'private_key': not an unencrypted PEM private key. Fix: pass the certify.key that "
     "certify keygen wrote"),
    ("signing: a float in the payload", _payload_float,
     DesignError, {"key": "payload.parameters.G1.odd.eta_x", "value": "0.1"},
     "key 'payload.parameters.G1.odd.eta_x': a payload holds a float (value: 0.1). Fix: write "
     "exact numbers as \"p/q\" strings"),
    ("store: manifest format", _store_format,
     FormatError, {"key": "format", "value": "'certify-store/9'"},
     "{tmp}/manifest.json: key 'format': not a certify-store/1 manifest (value: "
     "'certify-store/9'). Fix: pass a directory written by certify synthesize --out, or "
     "synthesize it again"),
]


@pytest.mark.parametrize("name,call,kind,fields,text", WORDING, ids=[w[0] for w in WORDING])
def test_a_search_error_reads_exactly(tmp_path, name, call, kind, fields, text):
    with pytest.raises(CertifyError) as info:
        call(tmp_path)
    err = info.value
    assert type(err) is kind
    assert {f: getattr(err, f) for f in fields} == fields
    assert str(err) == err.render() == text.format(tmp=tmp_path)

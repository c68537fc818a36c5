"""One table of limits: documented, and refused alike by design and check.

Each structural limit is passed by one, then refused by `certify design`
(through the spec loader) and by `certify check` (through the embedded
network) with the same message.
"""

import copy
import json
import re
from fractions import Fraction

import pytest

from certify.check.errors import CertifyError, FormatError
from certify.check.limits import LIMITS
from certify.check import verify
from certify.commands.design import _rational
from certify.spec import load_spec
from tests.helpers import ROOT, build

PUB = build.public_pem("signer")
BASE = build.case_study_payload()["network"]


def test_every_limit_is_documented_and_every_documented_limit_exists():
    text = (ROOT / "docs/limits.md").read_text()
    section = text[text.index("## Limits on numbers and structure"):]
    section = section[:section.find("\n## ", 4)] if "\n## " in section[4:] else section
    rows = dict(re.findall(r"^\| `(\w+)` \| (\d+) \|", section, re.M))
    assert {k: int(v) for k, v in rows.items()} == LIMITS


def _toml(value):
    if isinstance(value, dict):
        return "{" + ", ".join(f"{json.dumps(k)} = {_toml(v)}" for k, v in value.items()) + "}"
    if isinstance(value, list):
        return "[" + ", ".join(_toml(v) for v in value) + "]"
    return json.dumps(value)


def _name(k):
    return f"c{k}"


def _classes(net, n):
    one = net["classes"]["single"]
    net["classes"].update({_name(k): copy.deepcopy(one) for k in range(n - len(net["classes"]))})


def _period(net, n):
    sub = net["subnetworks"]["G1"]
    sub["period"], sub["residues"] = n, ["odd", "even"] * (n // 2) + ["odd"] * (n % 2)


def _variables(net, n):
    cls = net["classes"]["single"]
    cls["inputs"] = ["u"] + [f"u{k}" for k in range(n - 1)]
    cls["input_set"] = {u: {"set": ["0", "1"]} for u in cls["inputs"]}


def _fold(net, n):
    # The fold grows one cell per step of G1's exceptional cell: measure
    # the size with the cell at 1, then move it so that the total is n.
    from certify.check.network import load_network
    net["subnetworks"]["G1"]["exceptions"] = {"1": {"class": "single", "offsets": [-1]}}
    at_one = load_network(copy.deepcopy(net)).fold_size()
    cell = n - (at_one - 1)
    net["subnetworks"]["G1"]["exceptions"] = {str(cell): {"class": "single", "offsets": [-1]}}


def _offset(net, n):
    net["links"][0]["cell"] = -n


def _expression_chars(net, n):
    net["classes"]["single"]["dynamics"]["x"] = "x" + " " * (n - 1)


def _exponent(net, n):
    net["classes"]["single"]["output_map"]["y"] = f"x^{n}"


def _degree(net, n):
    net["classes"]["single"]["output_map"]["y"] = "*".join(["x"] * n)


def _digits(net, n):
    net["classes"]["single"]["state_set"]["x"] = ["0", "9" * n]


EDITS = {"classes": _classes, "period": _period, "variables": _variables,
         "fold_cells": _fold, "offset": _offset, "expression_chars": _expression_chars,
         "exponent": _exponent, "degree": _degree, "digits": _digits}


def _design_error(net, tmp_path):
    path = tmp_path / "spec.toml"
    path.write_text("\n".join(f"{k} = {_toml(v)}" for k, v in net.items()) + "\n")
    try:
        load_spec(path)
    except CertifyError as err:
        return err.message
    return None


def _check_error(net):
    p = build.case_study_payload()
    p["network"] = net
    p["network_sha256"] = build.network_sha256(net)
    try:
        verify.check_certificate(build.sign(p), PUB)
    except FormatError as err:
        return err.message.removeprefix("the embedded network: ")
    return None


@pytest.mark.parametrize("name", sorted(EDITS))
def test_design_and_check_refuse_one_past_each_limit_alike(name, tmp_path):
    at, past = copy.deepcopy(BASE), copy.deepcopy(BASE)
    EDITS[name](at, LIMITS[name])
    EDITS[name](past, LIMITS[name] + 1)
    assert _design_error(at, tmp_path) is None, name
    design, check = _design_error(past, tmp_path), _check_error(past)
    assert design is not None and design == check, (design, check)


def test_design_arguments_obey_the_digit_limit_as_check_does():
    # --precision 1e999 was signed, then check refused it.
    from types import SimpleNamespace
    ok = "9" * LIMITS["digits"]
    assert _rational(SimpleNamespace(precision=ok), "--precision") == int(ok)
    for text in ["1e999", ok + "99"]:
        with pytest.raises(CertifyError) as err:
            _rational(SimpleNamespace(precision=text), "--precision")
        assert (err.value.file, err.value.key, err.value.value) == ("argument --precision", None,
                                                                    text)
        assert str(LIMITS["digits"]) in err.value.message


def test_a_toml_integer_past_the_digit_limit_is_refused_not_a_crash(tmp_path):
    # Past Python's own 4300-digit limit, the TOML reader refuses it before a key is known.
    for digits, key in [(401, "x"), (5000, None)]:
        path = tmp_path / "big.toml"
        path.write_text(f"x = 1{'0' * digits}\n")
        with pytest.raises(CertifyError) as err:
            load_spec(path)
        assert (err.value.file, err.value.key) == (str(path), key)
        assert str(LIMITS["digits"]) in err.value.message


@pytest.mark.parametrize("where, text, why", [
    # The 600-byte spec, raised past the degree bound (nothing is expanded any more).
    ("dynamics", "(1/2)*x + 0*((x + w + u + " + " + ".join(f"u{k}" for k in range(1, 10)) + ")^16)^5",
     "degree bound 80 exceeds 64"),
    # A 4,800-digit gain constant reached str() and exited 3.
    ("gains", "1" + "0" * 199 + "^16*1" + "0" * 99 + "^16*r", "coefficients of up to 4784 digits"),
])
def test_costly_algebra_is_refused_alike_before_it_starts(where, text, why, tmp_path):
    net = copy.deepcopy(BASE)
    cls = net["classes"]["single"]
    if where == "dynamics":
        cls["inputs"] = ["u"] + [f"u{k}" for k in range(1, 10)]
        cls["input_set"] = {u: {"set": ["0", "1"]} for u in cls["inputs"]}
        cls["dynamics"]["x"] = text
    else:
        cls["gains"]["gamma_hat"] = text
    design, check = _design_error(net, tmp_path), _check_error(net)
    assert design is not None and why in design and design == check


def test_the_search_side_expands_through_the_kernel_guard():
    from certify.parameters.gains import affine_norms
    from certify.check.network import load_network

    net = load_network(copy.deepcopy(BASE))
    cls = net.classes["single"]
    big = ("pow", ("add", ("var", "x"), ("add", ("var", "w"), ("var", "u"))), 16)
    costly = ("add", cls.dynamics[0], ("mul", ("num", 0), ("pow", big, 5)))
    assert affine_norms(type(cls)(**{**cls.__dict__, "dynamics": (costly,)})) is None
    assert affine_norms(cls)["kappa"] == Fraction(17, 30)

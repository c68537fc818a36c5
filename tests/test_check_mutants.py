"""Tests that kill mutants of the checker the other suites let survive.

Each test pins a contract a mutmut run over ``certify/check/`` showed
unchecked: the structured fields of an error (file, key, value, fix),
the exact bound of a refusal, and arguments handed on unchanged.
"""

import hashlib
import importlib
import importlib.util
import json
import sys
from fractions import Fraction as F
from pathlib import Path
from types import ModuleType

import pytest

from certify.check import envelope, expr, gains, verify
from certify.check.errors import FormatError
from certify.check.limits import LIMITS
from certify.check.network import load_network
from certify.explain import detail

ROOT = Path(__file__).resolve().parents[1]
_spec = importlib.util.spec_from_file_location(
    "certbuild", ROOT / "tests/data/certificates/build.py")
build = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(build)
SIGNER_PUB = build.public_pem("signer")


def _signed(edit):
    """Sign the case-study payload after `edit` changed its network."""
    p = build.case_study_payload()
    edit(p["network"])
    p["network_sha256"] = build.network_sha256(p["network"])
    return build.sign(p)


def _refusal(data, **kwargs):
    with pytest.raises(FormatError) as info:
        envelope.read_json(data, **kwargs)
    return info.value


# --- verify.read_file -------------------------------------------------


def test_read_file_errors_name_the_file(tmp_path):
    big = tmp_path / "big.cert"
    big.write_bytes(b"x" * 5)
    with pytest.raises(FormatError) as info:
        verify.read_file(big, 4)
    assert info.value.file == str(big)
    missing = tmp_path / "missing.cert"
    with pytest.raises(FormatError) as info:
        verify.read_file(missing, 4)
    assert info.value.file == str(missing)


def test_read_file_never_reads_unbounded(monkeypatch, tmp_path):
    asked = []

    class Endless:
        """A file that never ends, like /dev/zero."""

        def __enter__(self):
            return self

        def __exit__(self, *exc):
            return False

        def read(self, n=-1):
            asked.append(n)
            if n is None or n < 0:
                raise AssertionError("unbounded read of an untrusted file")
            return b"\0" * n

    monkeypatch.setattr(verify, "open_input", lambda path, error: Endless())
    with pytest.raises(FormatError, match="larger than 7 bytes"):
        verify.read_file(tmp_path / "zero", 7)
    assert asked and all(isinstance(n, int) for n in asked)


# --- verify.check_certificate ----------------------------------------


def test_bad_signature_verdict_fields():
    body = b'{"format": "certify/1"}'
    cert = build.sign_bytes(body, "liar")
    v = verify.check_certificate(cert, SIGNER_PUB)
    assert v.valid is False and v.unverified == () and v.obligations == ()
    assert v.payload_sha256 == hashlib.sha256(body).hexdigest()
    (problem,) = v.problems
    assert problem.startswith("the signature does not verify against the given public key (")
    assert problem.endswith("signed by another key)")


def test_a_payload_that_is_not_json_is_called_the_payload():
    with pytest.raises(FormatError) as info:
        verify.check_certificate(build.sign_bytes(b"not json", "signer"), SIGNER_PUB)
    assert info.value.message.startswith("payload is not JSON")


def test_embedded_network_errors_keep_key_value_and_fix():
    def zero_offset(net):
        net["subnetworks"]["G1"]["offsets"]["even"] = [0]

    with pytest.raises(FormatError) as info:
        verify.check_certificate(_signed(zero_offset), SIGNER_PUB)
    err = info.value
    assert err.message.startswith("the embedded network: offset 0")
    assert err.key == "subnetworks.G1.offsets.even"
    assert err.value == 0
    assert err.fix == "N_i excludes i: remove the 0"


def test_fold_bound_is_inclusive_and_names_its_key(monkeypatch):
    cert = _signed(lambda net: None)
    size = load_network(build.case_study_payload()["network"]).fold_size()
    monkeypatch.setitem(LIMITS, "fold_cells", size)
    assert verify.check_certificate(cert, SIGNER_PUB).valid
    monkeypatch.setitem(LIMITS, "fold_cells", size - 1)
    with pytest.raises(FormatError) as info:
        verify.check_certificate(cert, SIGNER_PUB)
    assert info.value.key == "subnetworks"
    assert info.value.fix == "number exceptional cells from 1 and keep offsets small"


def test_optimality_checker_gets_the_payload_and_quotient(monkeypatch):
    seen = []
    fake = ModuleType("certify.check.optimality")
    fake.check_optimality = lambda payload, quotient, params=None: seen.append((payload, quotient)) or []
    monkeypatch.setattr(verify, "optimality", fake)
    p = build.case_study_payload()
    p["optimality"] = {"objective": "precision"}
    assert verify.check_certificate(build.sign(p), SIGNER_PUB).valid
    ((payload, quotient),) = seen
    assert payload["optimality"] == {"objective": "precision"}
    assert sorted(quotient.nodes) == sorted(build.IN_NEIGHBOURS)


def test_the_optimality_checker_is_a_plain_import():
    # No plug-in: verify imports optimality like any kernel module, so a
    # malformed claim is read (and refused) by the real checker.
    assert verify.optimality is importlib.import_module("certify.check.optimality")
    p = build.case_study_payload()
    p["optimality"] = {"objective": "precision"}
    with pytest.raises(FormatError, match="not an exact number|expected an exact number"):
        verify.check_certificate(build.sign(p), SIGNER_PUB)


def test_wrong_network_hash_shows_sixteen_hex_digits():
    p = build.case_study_payload()
    actual = p["network_sha256"]
    p["network_sha256"] = "ab" * 32
    (problem,) = verify.check_certificate(build.sign(p), SIGNER_PUB).problems
    assert problem == (f"network_sha256 is {'ab' * 8}... but the embedded network "
                       f"hashes to {actual[:16]}...")


# --- envelope.read_json and read_envelope ----------------------------


def test_duplicate_key_error_fields():
    err = _refusal(b'{"k": 1, "k": 2}')
    assert err.message == "certificate: duplicate key in JSON object"
    assert err.value == "k" and err.fix == "write each key once"
    assert _refusal(b'{"' + b"d" * 50 + b'": 1, "' + b"d" * 50 + b'": 2}').value == "d" * 40


def test_float_error_fields():
    err = _refusal(b"[0.125]", what="payload")
    assert err.message == "payload: JSON floats are refused"
    assert err.value == "0.125" and err.fix == 'write exact numbers as "p/q" strings'
    assert _refusal(b"[0." + b"1" * 60 + b"]").value == "0." + "1" * 38


def test_constant_and_integer_error_fields():
    err = _refusal(b"[NaN]")
    assert err.message == "certificate: NaN or Infinity is refused" and err.value == "NaN"
    err = _refusal(b"[" + b"7" * 401 + b"]")
    assert err.value == "7" * 24 + "..."


def test_not_an_envelope_lists_its_keys_and_the_fix():
    with pytest.raises(FormatError) as info:
        envelope.read_envelope(b'{"payload": "", "b": 1}')
    assert info.value.value == ["b", "payload"]
    assert info.value.fix == "a certificate has exactly payloadType, payload and signatures"


# --- gains -----------------------------------------------------------


def test_a_product_with_a_zero_factor_is_not_read_as_linear():
    # max(r, 1)*(r - r) is 0 on r >= 0, but max is outside the gain language.
    assert gains.linear(expr.parse("max(r, 1)*(r - r)")) is None
    assert gains.linear(expr.parse("(r + 1)*(r - r)")) == 0


# --- obligations: alpha, its inverse and degenerate gains --------------


def _with_gains(**changed):
    """Check the case study after setting gains of every class."""
    def edit(net):
        for cls in net["classes"].values():
            cls["gains"].update(changed)
    return {o.id: o for o in verify.check_certificate(_signed(edit), SIGNER_PUB).obligations}


def test_alpha_is_psi_over_ell_and_its_inverse_is_ell_of_v_over_psi():
    # psi = r/2, ell = 2r: alpha = r/4, alpha^-1(4/5) = ell(8/5) = 16/5 and
    # gamma = (3/10) / ((13/30) * (1/4)) = 36/13. With psi = ell = r (the
    # case study) psi/ell = psi*ell and v/psi = v*psi: this tells them apart.
    obs = _with_gains(psi_lower="1/2*r", ell="2*r")
    acc = obs["accuracy:network"]
    assert acc.holds is False and "< 16/5" in detail(acc)
    comp = obs["compositional:G1.even<-G1.odd"]
    assert comp.holds is False and "= 16/5 + 0 = 16/5 > 4/5" in detail(comp)
    sg = obs["small_gain:G4.even+G4.odd+G4:2"]
    assert sg.holds is False and "36/13*1 = 36/13 > 9/13" in detail(sg)


@pytest.mark.parametrize("gain", ["psi_lower", "ell"])
def test_a_zero_psi_or_ell_is_a_failure_not_a_crash(gain):
    obs = _with_gains(**{gain: "0*r"})
    assert obs["gain_kinf:odd"].holds is False
    sg = obs["small_gain:G4.even+G4.odd+G4:2"]
    assert sg.holds is False and "cannot decide the gain" in detail(sg)
    if gain == "psi_lower":
        assert obs["uniform_alpha:odd"].holds is False
        assert obs["accuracy:network"].holds is False
        assert "no exact form" in detail(obs["accuracy:network"])


def test_a_nonlinear_psi_has_no_exact_inverse():
    obs = _with_gains(psi_lower="r^2")
    ua = obs["uniform_alpha:odd"]
    assert ua.holds is False and ua.values == {"gain": "psi_lower"}
    assert detail(ua).startswith("psi_lower is not c*r")
    comp = obs["compositional:G1.even<-G1.odd"]
    assert comp.holds is False and "no exact form" in detail(comp)


@pytest.mark.parametrize("gain", ["rho_w", "rho_u"])
def test_a_zero_rho_is_refused_where_the_class_has_those_inputs(gain):
    obs = _with_gains(**{gain: "0*r"})
    gk = obs["gain_kinf:odd"]
    assert gk.holds is False and detail(gk) == f"{gain}: the zero gain is not K_inf"


# --- obligations: kappa < id, gains vs dynamics, alpha, grid span -------


def _check(net_edit=lambda net: None, payload_edit=lambda p: None):
    """Check the signed case study after editing its network and payload."""
    p = build.case_study_payload()
    net_edit(p["network"])
    payload_edit(p)
    p["network_sha256"] = build.network_sha256(p["network"])
    return {o.id: o for o in verify.check_certificate(build.sign(p), SIGNER_PUB).obligations}


def _set_class(key, value):
    def edit(net):
        for cls in net["classes"].values():
            cls[key] = value
    return edit


@pytest.mark.parametrize("kappa", ["min(1/2*r, r^2)", "r^3 - r^2 + r", "1/2*r + r^2"])
def test_a_nonlinear_kappa_is_refused_not_analysed(kappa):
    obs = _with_gains(kappa=kappa)
    for kind in ("gain_kinf", "kappa_below_id", "gains_dominate_dynamics"):
        ob = obs[f"{kind}:odd"]
        assert (ob.holds, ob.reason, ob.values) == (False, "not c*r", {"gain": "kappa"})


def test_kappa_equal_to_id_is_refused():
    ob = _with_gains(kappa="r")["kappa_below_id:odd"]
    assert ob.holds is False and ob.values == {"kappa": 1}
    assert detail(ob) == "kappa = 1*r >= r"


def test_psi_lower_must_be_below_id_not_above():
    ob = _with_gains(psi_lower="2*r")["gains_dominate_dynamics:odd"]
    assert ob.holds is False and detail(ob) == "psi_lower = 2*r but 1*r (id) is needed"
    ob = _with_gains(psi_lower="1/2*r")["gains_dominate_dynamics:odd"]
    assert ob.holds is True and "psi_lower = 1/2*r <= 1*r (id)" in detail(ob)


def test_abs_of_the_difference_is_the_inf_norm_in_one_dimension():
    # The issue's false gains hid behind V = abs(x - x'): it is the inf-norm, so checked.
    for v in ["abs(x - x')", "abs(x' - x)", "max(abs(x - x'), abs(x' - x))"]:
        assert _check(_set_class("lyapunov", v))["gains_dominate_dynamics:odd"].holds is True

    def lie(net):
        _set_class("lyapunov", "abs(x - x')")(net)
        for cls in net["classes"].values():
            cls["gains"]["kappa"] = "1/2*r"
    ob = _check(lie)["gains_dominate_dynamics:odd"]
    assert ob.holds is False and "kappa = 1/2*r but 17/30*r (|A|_inf) is needed" in detail(ob)


def test_unverified_parts_of_the_dynamics_are_named():
    obs = _check(_set_class("lyapunov", "2*abs(x - x')"))
    ob = obs["gains_dominate_dynamics:odd"]
    assert ob.holds is None and detail(ob).startswith(
        "V is not the inf-norm distance (psi, gamma_hat, kappa, rho unverified): "
        "those are the class's claim; ell = 1*r >= 1*r (|C|_inf)")

    def square_f(net):
        for cls in net["classes"].values():
            cls["dynamics"]["x"] = "(17/30)*x^2"
    ob = _check(square_f)["gains_dominate_dynamics:odd"]   # issue 12: proven, not unverified
    assert ob.holds is False and detail(ob) == "kappa = 17/30*r but 170/3*r (|A|_inf) is needed"

    ob = _check(_set_class("output_map", {"y": "x^2"}))["gains_dominate_dynamics:odd"]
    assert ob.holds is False and detail(ob) == "ell = 1*r but 100*r (|C|_inf) is needed"


def test_uniform_alpha_needs_a_kinf_ell_and_says_why():
    ob = _with_gains(ell="max(r, 1)")["uniform_alpha:odd"]
    assert ob.holds is False and ob.values == {"gain": "ell"}
    ob = _with_gains(ell="0*r")["uniform_alpha:odd"]
    assert ob.holds is False and detail(ob) == "ell = 0*r is not K_inf (c must be > 0)"
    ob = _check()["uniform_alpha:odd"]
    assert ob.holds is True and ob.values["classes"] == 3 and detail(ob) == (
        "psi_lower = 1*r and ell = 1*r, so alpha_lower^-1(v) = 1*v exactly; "
        "min and max over the 3 classes are K_inf")


def test_grid_span_uses_the_width_of_the_state_and_input_sets():
    def shifted(net):
        for cls in net["classes"].values():
            cls["state_set"] = {"x": ["2", "50"]}
            cls["input_set"] = {"u": {"set": ["1", "2"]}}

    def eta(node, **values):
        return lambda p: p["parameters"][node].update(values)

    ob = _check(shifted, eta("G1.odd", eta_x="49"))["grid_span:G1.odd"]
    assert ob.holds is False and detail(ob).endswith("-- eta_x out of range")
    assert _check(shifted, eta("G1.odd", eta_x="48"))["grid_span:G1.odd"].holds is True
    ob = _check(shifted, eta("G1.odd", eta_u="2"))["grid_span:G1.odd"]
    assert ob.holds is False and "<= 1 = span(U)" in detail(ob)


def test_grid_span_names_the_first_bad_parameter():
    def edit(**values):
        return lambda p: p["parameters"]["G1:2"].update(values)

    ob = _check(payload_edit=edit(eta_x="50", eta_u="2"))["grid_span:G1:2"]
    assert detail(ob).endswith("-- eta_u out of range")
    for eu in ("0", "1"):
        ob = _check(payload_edit=edit(eta_x="50", eta_u=eu, phi={"G1:1": "-1"}))["grid_span:G1:2"]
        assert ob.holds is False and detail(ob).endswith("-- phi from G1:1 is negative")
    ob = _check()["grid_span:G1:2"]
    assert ob.holds is True and detail(ob).endswith("phi >= 0 (G1:1: 0)")


# --- obligations: quantization and read_parameters -----------------------


def test_a_negative_vartheta_fails_quantization_and_zero_is_read():
    def vt(value):
        return lambda p: p["parameters"]["G1.odd"].update(vartheta=value)

    ob = _check(payload_edit=vt("-1"))["quantization:G1.odd"]
    assert (ob.kind, ob.holds) == ("quantization", False)
    assert detail(ob) == "vartheta = -1 < 0 (rho_w is defined on r >= 0)"
    ob = _check(payload_edit=vt("0"))["quantization:G1.odd"]
    assert ob.holds is True and "rho_w(vartheta)" in detail(ob)


def _set(path, value):
    def edit(p):
        *head, last = path
        target = p
        for k in head:
            target = target[k]
        target[last] = value
    return edit


@pytest.mark.parametrize("path,value,key", [
    (("parameters", "G1.odd", "varpi"), "0.8", "parameters.G1.odd.varpi"),
    (("parameters", "G1.odd", "phi", "G1.even"), "x", "parameters.G1.odd.phi.G1.even"),
    (("parameters", "G1.odd", "phi"), [], "parameters.G1.odd.phi"),
    (("parameters", "G1.odd"), [], "parameters.G1.odd"),
    (("parameters", "G1.odd", "bogus"), "1", "parameters.G1.odd"),
    (("parameters",), [], "parameters"),
    (("small_gain", 0, "lambda"), "0.5", "small_gain[0].lambda"),
    (("small_gain", 0, "sigma", "G4.odd"), "one", "small_gain[0].sigma.G4.odd"),
    (("small_gain", 0, "sigma"), {"G4.odd": "1"}, "small_gain[0].sigma"),
    (("small_gain", 0, "bogus"), 1, "small_gain[0]"),
    (("small_gain", 0, "scc"), ["G4.odd", "G4.odd"], "small_gain[0].scc"),
    (("small_gain", 1, "scc"), ["G4.odd", "G4.even", "G4:2"], "small_gain[1].scc"),
    (("small_gain",), {}, "small_gain"),
    (("precision",), "0.8", "precision"),
    (("epsilon",), "0.8", "epsilon"),
])
def test_bad_parameters_name_their_key(path, value, key):
    with pytest.raises(FormatError) as info:
        _check(payload_edit=_set(path, value))
    assert info.value.key == key
    assert info.value.message


def test_object_errors_show_the_value_and_key_errors_the_fix():
    with pytest.raises(FormatError) as info:
        _check(payload_edit=_set(("parameters", "G1.odd"), [1]))
    assert info.value.message == "expected a table" and info.value.value == "[1]"
    with pytest.raises(FormatError) as info:
        _check(payload_edit=_set(("small_gain", 0, "bogus"), 1))
    assert info.value.fix == "give exactly ['lambda', 'scc', 'sigma']"
    with pytest.raises(FormatError) as info:
        _check(payload_edit=_set(("small_gain", 1, "scc"), ["G4.odd", "G4.even", "G4:2"]))
    assert info.value.value == ["G4.odd", "G4.even", "G4:2"]


# --- envelope.load_public_key, _b64 and verify._shape --------------------


def _pem_lines():
    return SIGNER_PUB.decode().strip().splitlines()


@pytest.mark.parametrize("pem", [
    b"\xff\xfe not ascii",
    "\n".join(["-----BEGIN PRIVATE KEY-----", *_pem_lines()[1:]]).encode(),
    "\n".join([_pem_lines()[0], _pem_lines()[1][:-4] + "!!!!", _pem_lines()[-1]]).encode(),
    "\n".join([_pem_lines()[0], _pem_lines()[1][:8] + "!" + _pem_lines()[1][8:],
               _pem_lines()[-1]]).encode(),   # a lax decoder would skip the "!"
    "\n".join([_pem_lines()[0], "MCowBQYDK2VxAyEA"
               + _pem_lines()[1][16:], _pem_lines()[-1]]).encode(),
])
def test_load_public_key_refuses_near_misses(pem):
    with pytest.raises(FormatError) as info:
        envelope.load_public_key(pem)
    assert info.value.fix == "pass the certify.pub that certify keygen wrote"


def test_url_safe_base64_is_accepted():
    body = b'{"format": "certify/1"}' + b"\xfb\xff"   # bytes whose base64 has + and /
    cert = envelope.read_json(build.sign_bytes(body, "signer"))
    cert["payload"] = cert["payload"].replace("+", "-").replace("/", "_")
    for s in cert["signatures"]:
        s["sig"] = s["sig"].replace("+", "-").replace("/", "_")
    assert "-" in cert["payload"] or "_" in cert["payload"]
    env = envelope.read_envelope(json.dumps(cert).encode())
    assert env.payload == body


def test_a_signature_that_is_not_a_string_is_refused():
    cert = envelope.read_json(build.sign_bytes(b"{}", "signer"))
    cert["signatures"][0]["sig"] = 5
    with pytest.raises(FormatError) as info:
        envelope.read_envelope(json.dumps(cert).encode())
    assert info.value.key == "signatures[0].sig" and info.value.message == "expected a base64 string"


@pytest.mark.parametrize("edit,says", [
    (lambda p: p.pop("epsilon"), "missing key 'epsilon'"),
    (lambda p: p.update(obligations={}), "obligations must be a list and design an object"),
    (lambda p: p.update(network_sha256=5), "network_sha256 must be a hex string"),
])
def test_payload_shape_errors(edit, says):
    p = build.case_study_payload()
    edit(p)
    with pytest.raises(FormatError) as info:
        verify.check_certificate(build.sign(p), SIGNER_PUB)
    assert info.value.message == says


# --- a sampled mutmut run (issue 5): envelope, gains, obligations, verify ---


def test_a_lone_surrogate_has_no_canonical_form():
    with pytest.raises(FormatError) as info:
        envelope.canonical_json({"a": "\ud800"})
    assert info.value.message == "string with a lone surrogate has no UTF-8 form"


def _envelope_error(env):
    with pytest.raises(FormatError) as info:
        envelope.read_envelope(json.dumps(env).encode())
    return info.value


_GOOD_ENV = {"payloadType": envelope.PAYLOAD_TYPE, "payload": "e30=",
             "signatures": [{"keyid": "k", "sig": "AAAA"}]}


@pytest.mark.parametrize("edit,message,key", [
    ({"payload": "not base64!"}, "not valid base64", "payload"),
    ({"payloadType": "text/plain"}, "not a certify certificate", "payloadType"),
    ({"signatures": [{"sig": "AAAA", "other": 1}]}, "a signature is {keyid, sig}",
     "signatures[0]"),
    ({"signatures": [{"keyid": 7, "sig": "AAAA"}]}, "keyid must be a string",
     "signatures[0].keyid"),
])
def test_envelope_errors_name_their_key(edit, message, key):
    err = _envelope_error({**_GOOD_ENV, **edit})
    assert (err.message, err.key) == (message, key)


def test_the_depth_count_goes_down_by_one_per_closing_bracket():
    # Five closed pairs, then 32 open levels inside the outer list: 33 deep.
    deep = "[" + "[]," * 5 + "[" * envelope.MAX_DEPTH + "]" * (envelope.MAX_DEPTH + 1)
    err = _refusal(deep.encode())
    assert err.message == f"certificate nests deeper than {envelope.MAX_DEPTH} levels"
    ok = "[" + "[]," * 5 + "[" * (envelope.MAX_DEPTH - 1) + "]" * envelope.MAX_DEPTH
    assert envelope.read_json(ok.encode())[:5] == [[]] * 5


def test_max_of_constants_is_outside_the_gain_language():
    assert gains.linear(expr.parse("max(1, 2)*r")) is None
    assert gains.linear(expr.parse("(1 + 1)*r")) == 2


def test_the_cost_guard_is_inclusive():
    at = ("pow", ("pow", ("var", "r"), 16), 4)     # degree 64, the limit
    zero_times = lambda t: ("add", ("mul", ("num", F(0)), t), ("var", "r"))   # noqa: E731
    assert expr.guard(at) is None and gains.linear(zero_times(at)) == 1
    past = ("mul", at, ("var", "r"))
    assert expr.guard(past) == "degree bound 65 exceeds 64"
    assert gains.linear(zero_times(past)) is None


def _gain_class(internal, inputs, **changed):
    from types import SimpleNamespace
    g = {n: "r" for n in ("psi_lower", "psi_upper", "kappa", "rho_w", "rho_u", "gamma_hat",
                          "ell")}
    g.update(changed)
    cls = SimpleNamespace(name="c", internal=internal, inputs=inputs,
                          gains={n: expr.parse(t) for n, t in g.items()})
    return (cls, *gains.coefficients(cls))


def test_a_zero_rho_is_allowed_only_without_those_inputs():
    from certify.check import obligations
    ob = obligations._gain_kinf(*_gain_class((), ("u",), rho_w="0*r"))
    assert ob.holds is True and detail(ob) == "all seven gains are c*r with c > 0"
    ob = obligations._gain_kinf(*_gain_class(("w",), (), rho_u="0*r"))
    assert ob.holds is True
    ob = obligations._gain_kinf(*_gain_class(("w",), (), rho_w="0*r"))
    assert ob.holds is False and detail(ob) == "rho_w: the zero gain is not K_inf"
    ob = obligations._gain_kinf(*_gain_class(("w",), ("u",), ell="-1/2*r"))
    assert ob.holds is False and detail(ob) == "ell = -1/2*r with c < 0 is not K_inf"


def test_the_case_study_details_of_kappa_and_small_gain():
    obs = _check()
    assert detail(obs["kappa_below_id:odd"]) == "kappa = 17/30*r < r for r > 0"
    # Every edge of the G4 SCC is tight: the first in order is named.
    assert detail(obs["small_gain:G4.even+G4.odd+G4:2"]).endswith(
        "; tightest G4.even<-G4.even: 9/13*1 <= 9/13*1")


def test_an_scc_without_internal_edges_names_no_tightest_edge():
    from fractions import Fraction

    from certify.check import obligations
    ob = obligations._small_gain(("n",), Fraction(1, 2), {"n": Fraction(1)}, [], {}, {}, None)
    assert ob.holds is True and detail(ob) == (
        "lambda = 1/2 in (0, 1), sigma > 0, 0 edges with gamma_ij*sigma_j <= lambda*sigma_i, "
        "gamma_ij = rho_w/((1-kappa)*alpha_j)")


def test_a_side_bound_uses_the_slope_of_its_side():
    ob = _with_gains(psi_upper="1/2*r")["gains_dominate_dynamics:odd"]
    assert ob.holds is False and detail(ob) == "psi_upper = 1/2*r but 1*r (id) is needed"
    assert ob.values["psi_upper"] == F(1, 2) and ob.values["psi_upper needs"] == 1


def test_quantization_subtracts_rho_u_and_names_an_unevaluable_gain():
    def eta_u(p):
        p["parameters"]["G1.odd"]["eta_u"] = "1/500"

    ob = _check(payload_edit=eta_u)["quantization:G1.odd"]
    assert ob.holds is False and detail(ob).startswith("gamma_hat(eta_x) = 1/10 > 29/300 = ")
    assert ob.values["rho_u"] == F(1, 100)   # rho_u(eta_u) = 5 * 1/500
    ob = _with_gains(rho_w="r/(r - 4/5)")["quantization:G1.odd"]
    assert ob.holds is False and detail(ob).startswith("rho_w is not c*r")


def test_small_gain_names_what_22_needs():
    ob = _with_gains(rho_w="r^2")["small_gain:G4.even+G4.odd+G4:2"]
    assert ob.holds is False and detail(ob) == (
        "cannot decide the gain of G4.even<-G4.even exactly: (22) needs linear kappa, "
        "rho_w, psi_lower and ell")


def test_an_scc_given_as_a_string_is_refused_as_an_scc():
    with pytest.raises(FormatError) as info:
        _check(payload_edit=_set(("small_gain", 0, "scc"), "abc"))
    assert (info.value.key, info.value.message) == (
        "small_gain[0].scc", "scc must be a list of distinct node names")


def test_an_unknown_format_says_which_the_checker_reads():
    p = build.case_study_payload()
    p["format"] = "certify/3"
    with pytest.raises(FormatError) as info:
        verify.check_certificate(build.sign(p), SIGNER_PUB)
    assert info.value.key == "format" and info.value.fix == "this checker reads 'certify/2'"


def test_describe_words_an_unverified_obligation():
    from certify.explain import describe
    from certify.check.obligations import Obligation
    ob = Obligation("gains_dominate_dynamics:odd", "gains_dominate_dynamics", "(16)–(18)",
                    None, "V is not the inf-norm distance")
    assert describe(ob) == ("(16)–(18) is unverified for subsystem class odd: "
                            "V is not the inf-norm distance: those are the class's claim")


# --- the command lines, in process (mutmut leaves the subprocess tests out) ---

CERTS = ROOT / "tests" / "data" / "certificates"
SCS = ROOT / "tests" / "data" / "controllers" / "traffic_g1_odd_eta0.1.scs"


def test_check_json_in_process(capsys):
    from certify.cli import main
    code = main(["check", str(CERTS / "good.cert"), "--pub", str(CERTS / "signer.pub"),
                 "--json"])
    report = json.loads(capsys.readouterr().out)
    assert code == 0 and report["valid"] is True and len(report["obligations"]) == 103
    assert report["certificate"] == str(CERTS / "good.cert") and report["problems"] == []
    assert report["payload_sha256"] == verify.check_certificate(
        (CERTS / "good.cert").read_bytes(), (CERTS / "signer.pub").read_bytes()).payload_sha256


def test_check_controller_escapes_what_stdout_cannot_encode(monkeypatch):
    import io

    from certify.cli import main
    from certify.commands import check_controller as controller_cli
    # Optimality details carry ϖ and η; a stdout in ASCII must not crash on them.
    lie = verify.Verdict(False, (), None, "0" * 64, (), ("ϖ ≤ 4/5 fails",))
    monkeypatch.setattr(controller_cli, "check_files", lambda cert, pub: lie)
    out = io.TextIOWrapper(io.BytesIO(), encoding="ascii")
    monkeypatch.setattr(sys, "stdout", out)
    code = main(["check-controller", str(CERTS / "good.cert"), str(SCS), "--pub",
                 str(CERTS / "signer.pub"), "--cell", "G1:3"])
    out.flush()
    text = out.buffer.getvalue().decode("ascii")
    assert code == 1
    assert text == "UNSAFE: the certificate does not verify: \\u03d6 \\u2264 4/5 fails\n"

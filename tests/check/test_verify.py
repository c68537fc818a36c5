"""check_certificate: known-bad files, round trip, mutation property."""

import copy
import hashlib
import importlib
import io
import json
from contextlib import redirect_stderr, redirect_stdout
from fractions import Fraction as F
from types import ModuleType

import pytest
import rfc8785
from hypothesis import example, given, strategies as st

from certify.check.envelope import canonical_json
from certify.check.errors import FormatError
from certify.check.limits import LIMITS
from certify.check.network import load_network
from certify.check.verify import Verdict, check_certificate, read_file
from certify.check import verify
from certify.cli import main
from certify.explain import describe, detail
from certify.signing import keygen, sign_payload
from certify.check import obligations
from tests.helpers import CERTS as DATA, ROOT, SIGNER_PUB, build, refused, signed as _signed

MANIFEST = json.loads((DATA / "expected.json").read_text(encoding="utf-8"))


def outcome(cert, pub):
    """Return (exit code, text) as `certify check` would decide them."""
    try:
        v = check_certificate(cert, pub)
    except FormatError as err:
        return 2, str(err)
    text = "VALID" if v.valid else "\n".join([*v.problems, *(describe(o, v.quotient) for o in v.failed)])
    return (0 if v.valid else 1), text


def test_committed_files_are_a_fresh_build():
    for name, data in build.build().items():
        assert (DATA / name).read_bytes() == data, f"{name} is stale: rerun build.py"


@pytest.mark.parametrize("case", sorted(MANIFEST))
def test_known_certificates(case):
    e = MANIFEST[case]
    code, text = outcome((DATA / e["file"]).read_bytes(), (DATA / e["pub"]).read_bytes())
    assert code == e["exit"], text
    assert e["says"] in text


def test_every_lie_is_rejected_for_exactly_its_equation():
    lies = {"eta_x_one_fifth.cert": {"(19)"}, "varpi_too_small.cert": {"(19)"},
            "vartheta_too_small.cert": {"(14)"}, "lambda_too_small.cert": {"(26)"},
            "epsilon_too_small.cert": {"(8)"}, "kappa_below_dynamics.cert": {"(16)–(18)"}}
    for name, equations in lies.items():
        v = check_certificate((DATA / name).read_bytes(), build.public_pem("liar"))
        assert {o.equation for o in v.failed} == equations, name


def test_verdict_of_the_good_certificate():
    v = check_certificate((DATA / "good.cert").read_bytes(), SIGNER_PUB)
    assert isinstance(v, Verdict) and v.valid and not v.unverified and not v.problems
    body = rfc8785.dumps(build.case_study_payload())
    assert v.payload_sha256 == hashlib.sha256(body).hexdigest()
    assert v.payload == build.case_study_payload()
    assert len(v.obligations) == 103


def test_bad_signature_gives_no_payload():
    v = check_certificate((DATA / "tampered.cert").read_bytes(), SIGNER_PUB)
    assert not v.valid and v.payload is None and v.obligations == ()


def test_a_claim_the_kernel_cannot_prove_is_refused():
    # An expression V was the one unverified claim; it is refused at load now.
    p = build.case_study_payload()
    p["network"]["classes"]["single"]["lyapunov"] = "2*abs(x - x')"
    p["network_sha256"] = build.network_sha256(p["network"])
    err = refused(check_certificate, build.sign(p), SIGNER_PUB, error=FormatError)
    assert (err.key, err.value) == ("classes.single.lyapunov", "2*abs(x - x')")


def test_optimality_obligations_are_counted(monkeypatch):
    from types import ModuleType
    from certify.check.obligations import Obligation
    fake = ModuleType("certify.check.optimality")
    fake.check_optimality = lambda payload, quotient, params=None: [
        Obligation("optimality:precision", "optimality", "LP dual", False, "bound 1/2 < 3/4")]
    monkeypatch.setattr("certify.check.verify.optimality", fake)
    p = build.case_study_payload()
    p["optimality"] = {"objective": "precision"}
    v = check_certificate(build.sign(p), SIGNER_PUB)
    assert not v.valid and v.failed[-1].id == "optimality:precision"


def test_read_file_bounds_and_names_the_file(tmp_path):
    f = tmp_path / "c.cert"
    f.write_bytes(b"x" * 11)
    assert read_file(f, 11) == b"x" * 11
    big = refused(read_file, f, 10, error=FormatError)
    assert (big.file, big.key, big.value) == (str(f), None, None) and "10 bytes" in big.message
    missing = refused(read_file, tmp_path / "missing", 10, error=FormatError)
    assert (missing.file, missing.key) == (str(tmp_path / "missing"), None)
    assert missing.message != big.message


def test_round_trip_design_sign_check(tmp_path):
    from certify.parameters.algorithm1 import design_payload
    from certify.signing import keygen, sign_payload
    from certify.spec import load_spec

    net = load_spec(ROOT / "examples/road_traffic/network.toml")
    payload = design_payload(net, F(4, 5), eta_x=F(1, 10), eta_u=F(0))
    key, pub = keygen(tmp_path)
    cert = sign_payload(payload, key)
    assert sign_payload(design_payload(net, F(4, 5), eta_x=F(1, 10), eta_u=F(0)), key) == cert
    v = check_certificate(cert, pub.read_bytes())
    assert v.valid, [describe(o) for o in v.failed] + list(v.problems)
    assert v.payload == json.loads(rfc8785.dumps(payload))
    by_id = {o.id: o for o in v.obligations}
    q = by_id["quantization:G3.odd"].values
    assert (q["gamma_hat"], q["rhs"]) == (F(1, 10), F(8, 75))
    acc = by_id["accuracy:network"].values
    assert (acc["epsilon"], acc["varpi"]) == (F(4, 5), F(4, 5))
    # design's own claim of the same network, and another key, are both refused.
    assert not check_certificate(cert, build.public_pem("liar")).valid


# --- Mutate one rational, re-sign, compare with an independent recomputation.

def _paths(p):
    out = [("precision",), ("epsilon",)]
    for n, c in p["parameters"].items():
        out += [("parameters", n, k) for k in ("varpi", "vartheta", "eta_x", "eta_x_max", "eta_u")]
        out += [("parameters", n, "phi", j) for j in c["phi"]]
    for k, e in enumerate(p["small_gain"]):
        out += [("small_gain", k, "lambda")] + [("small_gain", k, "sigma", n) for n in e["sigma"]]
    return out


PATHS = _paths(build.case_study_payload())


def _get(p, path):
    for k in path:
        p = p[k]
    return p


def _recompute(p):
    """Decide validity of a case-study payload from the paper's formulas.

    Every class has κ = 17/30 r, ρ_w = 3/10 r, ρ_u = 5 r, ψ̲ = ψ̄ = γ̂ = ℓ = r,
    X = [0, 50], U = {0, 1}, so α̲⁻¹ = id and γ_ij = 9/13.
    """
    q = {n: {k: F(v) for k, v in c.items() if k != "phi"} | {"phi": {j: F(v) for j, v in c["phi"].items()}}
         for n, c in p["parameters"].items()}
    prec, eps = F(p["precision"]), F(p["epsilon"])
    ok = eps >= prec
    for n, c in q.items():
        rhs = F(13, 30) * c["varpi"] - F(3, 10) * c["vartheta"] - 5 * c["eta_u"]
        ok &= 0 < c["varpi"] <= prec and c["vartheta"] >= 0
        ok &= c["eta_x"] <= rhs and c["eta_x_max"] <= rhs
        ok &= 0 < c["eta_x"] <= 50 and 0 <= c["eta_u"] <= 1
        for j, phi in c["phi"].items():
            ok &= phi >= 0 and q[j]["varpi"] + phi <= c["vartheta"]
    for e in p["small_gain"]:
        lam, sigma = F(e["lambda"]), {n: F(v) for n, v in e["sigma"].items()}
        ok &= 0 < lam < 1 and all(s > 0 for s in sigma.values())
        for i in e["scc"]:
            for j in build.IN_NEIGHBOURS[i]:
                if j in sigma:
                    ok &= F(9, 13) * sigma[j] <= lam * sigma[i]
    return ok


def _text(x):
    return str(x.numerator) if x.denominator == 1 else f"{x.numerator}/{x.denominator}"


new_values = st.one_of(
    st.fractions(min_value=-1, max_value=60, max_denominator=100),
    st.sampled_from([F(1, 2), F(2), F(99, 100), F(101, 100), F(0), F(-1)]))


@given(st.sampled_from(PATHS), new_values, st.booleans())
@example(("parameters", "G3.odd", "eta_x"), F(1, 20), False)       # a smaller grid: valid
@example(("parameters", "G3.odd", "eta_x"), F(1, 5), False)        # (19) fails
@example(("parameters", "G3.odd", "varpi"), F(1, 2), False)        # below what (19) needs
@example(("epsilon",), F(1), False)                             # a looser ε: valid
@example(("small_gain", 0, "lambda"), F(10, 13), False)         # a looser λ: valid
@example(("small_gain", 0, "sigma", "G4.odd"), F(2), False)     # 9/13·1 ≤ 9/13·2 but not back
@example(("parameters", "G1.odd", "phi", "G1.even"), F(1, 100), False)  # (14) fails
@example(("parameters", "G1.odd", "phi", "G1.even"), F(-1, 100), False)  # only grid_span fails
@example(("parameters", "G2.even", "eta_x"), F(0), False)              # η^x must be > 0
@example(("parameters", "G2.even", "eta_x_max"), F(1, 9), False)       # a false claimed maximum
@example(("parameters", "G2.even", "eta_x_max"), F(1, 20), False)      # a smaller one is true
@example(("small_gain", 2, "lambda"), F(1), False)                  # λ must be < 1
@example(("small_gain", 2, "sigma", "G2:2"), F(0), False)       # σ must be > 0
@example(("precision",), F(3, 4), False)                            # ϖ_i = 4/5 > ϖ
@example(("precision",), F(9, 10), False)                           # a looser ϖ: valid
def test_mutated_certificate_verdict_equals_recomputation(path, factor, scale):
    p = build.case_study_payload()
    holder = _get(p, path[:-1])
    old = F(holder[path[-1]])
    holder[path[-1]] = _text(old * factor if scale else factor)
    v = check_certificate(build.sign(p), SIGNER_PUB)
    assert v.valid == _recompute(p), (path, holder[path[-1]], [describe(o) for o in v.failed])


def test_scaling_every_sigma_by_two_stays_valid():
    p = build.case_study_payload()
    for e in p["small_gain"]:
        e["sigma"] = {n: "2" for n in e["sigma"]}
    assert _recompute(p) and check_certificate(build.sign(p), SIGNER_PUB).valid


def test_recomputation_is_not_vacuous():
    # The independent recomputation agrees with the paper on both sides of (19).
    p = build.case_study_payload()
    assert _recompute(p)
    p["parameters"]["G4.odd"]["eta_x"] = "1/5"
    assert not _recompute(p)


def test_a_network_too_costly_to_fold_is_refused_before_folding():
    p = build.case_study_payload()
    for k in range(3):
        p["network"]["subnetworks"]["G1"]["exceptions"][str(999_990 + k)] = {
            "class": "single", "offsets": [-1]}
    p["network_sha256"] = build.network_sha256(p["network"])
    err = refused(verify.check_certificate, build.sign(p), SIGNER_PUB, error=FormatError)
    assert (err.key, err.value) == ("subnetworks", None)
    assert "1000018" in err.message and str(LIMITS["fold_cells"]) in err.message


def test_the_verdict_carries_the_parsed_network_quotient_and_parameters():
    pass

    from certify.check.verify import check_certificate
    data = DATA
    v = check_certificate((data / "good.cert").read_bytes(), (data / "signer.pub").read_bytes())
    assert set(v.quotient.nodes) == set(v.payload["parameters"]) == set(v.parameters.nodes)
    assert v.network.quotient().nodes.keys() == v.quotient.nodes.keys()
    assert v.parameters.precision == F(v.payload["precision"])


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
    err = refused(verify.read_file, tmp_path / "zero", 7, error=FormatError)
    assert err.file == str(tmp_path / "zero") and "7 bytes" in err.message
    assert asked and all(isinstance(n, int) for n in asked)
    assert asked[0] == 7 + 1   # one byte past the limit tells it is passed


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
    err = refused(verify.check_certificate, build.sign(p), SIGNER_PUB, error=FormatError)
    assert (err.key, err.value) == ("optimality.eta_x", "None")


def test_wrong_network_hash_shows_sixteen_hex_digits():
    p = build.case_study_payload()
    actual = p["network_sha256"]
    p["network_sha256"] = "ab" * 32
    (problem,) = verify.check_certificate(build.sign(p), SIGNER_PUB).problems
    assert problem == (f"network_sha256 is {'ab' * 8}... but the embedded network "
                       f"hashes to {actual[:16]}...")


@pytest.mark.parametrize("edit,says,key", [
    (lambda p: p.pop("epsilon"), "missing key 'epsilon'", "payload"),
    (lambda p: p.update(obligations={}), "obligations must be a list and design an object",
     "payload"),
    (lambda p: p.update(network_sha256=5), "network_sha256 must be a hex string",
     "network_sha256"),
])
def test_payload_shape_errors(edit, says, key):
    p = build.case_study_payload()
    edit(p)
    with pytest.raises(FormatError) as info:
        verify.check_certificate(build.sign(p), SIGNER_PUB)
    assert (info.value.message, info.value.key, info.value.value) == (says, key, None)


def test_an_unknown_format_says_which_the_checker_reads():
    p = build.case_study_payload()
    p["format"] = "certify/3"
    with pytest.raises(FormatError) as info:
        verify.check_certificate(build.sign(p), SIGNER_PUB)
    assert info.value.key == "format" and info.value.fix == "this checker reads 'certify/2'"


_GAINS = {"psi_lower": "r", "psi_upper": "r", "kappa": "17/30*r", "rho_w": "3/10*r",
          "rho_u": "5*r", "gamma_hat": "r", "ell": "r"}


def _cls(kappa="17/30*r", a="17/30"):
    """A one-state class with one internal input (the case study's cell 2)."""
    return {"states": ["x"], "inputs": ["u"], "internal": ["w"], "outputs": ["y"],
            "dynamics": {"x": f"{a}*x + 3/10*w + 5*u"}, "output_map": {"y": "x"},
            "state_set": {"x": ["0", "50"]}, "input_set": {"u": {"set": ["0", "1"]}},
            "safe_set": {"x": ["5", "15"]}, "lyapunov": "inf_norm",
            "gains": {**_GAINS, "kappa": kappa}}


def _entry(sources):
    return {"varpi": "4/5", "vartheta": "4/5", "eta_x": "1/10", "eta_x_max": "8/75",
            "eta_u": "0", "phi": {j: "0" for j in sources}}


def payload(network, classes, sccs):
    """A certify/2 payload with the case study's numbers on every node."""
    return {"format": "certify/2", "network": network,
            "network_sha256": hashlib.sha256(canonical_json(network)).hexdigest(),
            "precision": "4/5", "epsilon": "4/5",
            "parameters": {n: _entry(js) for n, js in classes.items()},
            "small_gain": [{"scc": s, "lambda": "9/13", "sigma": {n: "1" for n in s}}
                           for s in sccs],
            "obligations": [], "design": {"method": "algorithm1"}}


def chain(**extra):
    """Cells n <- n+1 of one class, every cell like the case study's cell 2."""
    sub = {"period": 1, "residues": ["c"], "offsets": {"c": [1]}, **extra}
    return {"classes": {"c": _cls()}, "subnetworks": {"G": sub}, "nodes": {}, "links": []}


@pytest.fixture
def check(tmp_path):
    """Sign a payload with a fresh trusted key and run ``certify check``."""
    key, pub = keygen(tmp_path / "keys")

    def run(p, *flags):
        cert = tmp_path / "cert.json"
        cert.write_bytes(sign_payload(p, key))
        out, err = io.StringIO(), io.StringIO()
        with redirect_stdout(out), redirect_stderr(err):
            rc = main(["check", str(cert), "--pub", str(pub), *flags])
        return rc, out.getvalue() + err.getvalue()

    def judge(p):
        """Return the kernel's verdict on p signed, or the error it raised."""
        try:
            return check_certificate(sign_payload(p, key), pub.read_bytes())
        except FormatError as err:
            return err
    run.judge = judge
    return run


def test_the_honest_chain_is_valid(check):
    # The baseline every lie below departs from: it must pass.
    rc, text = check(payload(chain(), {"G.c": ["G.c"]}, [["G.c"]]))
    assert rc == 0, text


# ------------------------------------------------------------------ holes

def test_a_class_named_like_an_exceptional_cell_cannot_hide_it(check):
    # Class "cell2" on the regular cells and an exceptional cell 2 of class
    # "bad" (kappa = 2r, not < id) both folded to the name G.cell2. The fold
    # kept the first class it met, so "bad" was never checked: VALID. Now
    # the exceptional cell is G:2 (and G:1, which reads it, its own node).
    net = chain()
    net["classes"] = {"cell2": _cls(), "bad": _cls(kappa="2*r", a="2")}
    net["subnetworks"]["G"].update(residues=["cell2"], offsets={"cell2": [1]},
                                   exceptions={"2": {"class": "bad", "offsets": [1]}})
    p = payload(net, {"G.cell2": ["G.cell2"]}, [["G.cell2"]])
    err = check.judge(p)
    assert check(p)[0] == 2 and (err.key, err.message) == ("parameters", "missing key 'G:1'")
    p = payload(net, {"G.cell2": ["G.cell2"], "G:1": ["G:2"], "G:2": ["G.cell2"]},
                [["G.cell2"], ["G:1"], ["G:2"]])
    verdict = check.judge(p)
    assert check(p)[0] == 1 and not verdict.valid
    assert {(o.id, o.holds) for o in verdict.failed} >= {("kappa_below_id:bad", False),
                                                         ("quantization:G:2", False)}
    assert {o.id for o in verdict.failed if o.id.endswith(("cell2", "G:1"))} == set()


# ---------------------------------------------------------------- crashes

def test_a_long_sum_in_a_gain_is_refused_not_a_recursion_error(check):
    # 1999 terms parse into a tree 1999 deep; walking it overflowed the stack.
    net = chain()
    net["classes"]["c"]["gains"]["gamma_hat"] = "+".join(["r"] * 1999)
    p = payload(net, {"G.c": ["G.c"]}, [["G.c"]])
    rc, text = check(p)
    err = check.judge(p)
    assert rc == 2 and (err.key, err.value) == ("classes.c.gains.gamma_hat", None), text
    assert str(LIMITS["tree_height"]) in err.message


@pytest.mark.parametrize("where", ["residues", "exception", "node", "link"])
def test_a_list_where_a_name_belongs_is_a_clear_error(check, where):
    # `value not in classes` on a list raised TypeError (exit 3).
    net = chain()
    if where == "residues":
        net["subnetworks"]["G"]["residues"] = [[]]
    elif where == "exception":
        net["subnetworks"]["G"]["exceptions"] = {"2": {"class": ["c"], "offsets": [1]}}
    elif where == "node":
        net["nodes"] = {"N": {"class": {"c": 1}, "neighbours": []}}
    else:
        net["links"] = [{"source": "G:1", "target": ["G"], "cell": 0}]
    p = payload(copy.deepcopy(net), {"G.c": ["G.c"]}, [["G.c"]])
    rc, text = check(p)
    err = check.judge(p)
    key = {"residues": "subnetworks.G.residues", "exception": "subnetworks.G.exceptions.2.class",
           "node": "nodes.N.class", "link": "links[0].target"}[where]
    assert rc == 2 and isinstance(err, FormatError) and err.key == key, text
    assert text.startswith("certify check: cannot read the certificate: ") and str(err) in text


def test_payload_helper_hashes_like_the_signer():
    # The network hash the tests write is the one the signer's RFC 8785 gives.
    net = chain()
    assert canonical_json(net) == rfc8785.dumps(net)


def _coupled(n, ell):
    """n finite nodes, each fed by the n - 1 others, one class with gain ell."""
    c = _cls()
    c["internal"] = [f"w{k}" for k in range(n - 1)]
    c["dynamics"] = {"x": "17/30*x + 5*u + " + " + ".join(f"1/100*w{k}" for k in range(n - 1))}
    c["gains"]["ell"] = ell
    nodes = {f"N{i}": {"class": "c", "neighbours": [f"N{j}" for j in range(n) if j != i]}
             for i in range(n)}
    net = {"classes": {"c": c}, "subnetworks": {}, "nodes": nodes, "links": []}
    return payload(net, {k: v["neighbours"] for k, v in nodes.items()}, [sorted(nodes)])


def test_a_costly_gain_at_a_huge_argument_is_refused_not_computed(check):
    # ell of size bound 256 at a 1330-bit varpi took ~0.13 s per evaluation,
    # once per quotient edge: 40 nodes fed by 32 others each ran 160 s.
    heavy = "+".join(f"(r+{k}/{k + 1})^16*(r+1)^16*(r+3)^16*(r+5)^16" for k in (2, 3))
    p = _coupled(3, heavy)
    p["parameters"]["N0"]["varpi"] = f"{10**399 + 7}/{10**398 + 3}"
    assert check(p)[0] == 1
    _refused_by_name(check.judge(p))


def _refused_by_name(verdict):
    """Gains are c*r only: the costly ell is refused by name, never evaluated."""
    by_id = {o.id: o for o in verdict.obligations}
    comp = by_id["compositional:N1<-N0"]
    assert (comp.holds, comp.reason) == (False, obligations.NOT_LINEAR)
    for kind in ("gain_kinf", "kappa_below_id", "gains_dominate_dynamics"):
        ob = by_id[f"{kind}:c"]
        assert (ob.holds, ob.reason, ob.values) == (False, obligations.NOT_LINEAR, {"gain": "ell"})


def test_the_same_gain_at_a_small_argument_is_refused_the_same_way(check):
    # The refusal is about the gain language, not the argument: ϖ = 4/5 too.
    heavy = "+".join(f"(r+{k}/{k + 1})^16*(r+1)^16*(r+3)^16*(r+5)^16" for k in (2, 3))
    assert check(_coupled(3, heavy))[0] == 1
    _refused_by_name(check.judge(_coupled(3, heavy)))


@pytest.mark.parametrize("edit", [
    {"output_map": {"y": "x + 0*x^2 + x^2/50"}},         # h not affine, written longer
    {"output_map": {"y": "x^2/50"}},                     # h not affine at all
])
def test_a_nonlinear_h_does_not_hide_a_false_kappa(check, edit):
    # kappa = 1/100 r is false for x+ = 17/30 x + ... (|A| = 17/30), and f
    # and V are checkable; only ell depends on h. It was all "unverified",
    # so the lie was VALID.
    net = chain()
    net["classes"]["c"].update(edit)
    net["classes"]["c"]["gains"]["kappa"] = "1/100*r"
    p = payload(net, {"G.c": ["G.c"]}, [["G.c"]])
    assert check(p)[0] == 1
    (ob,) = check.judge(p).failed
    assert ob.id == "gains_dominate_dynamics:c"
    assert (ob.values["kappa"], ob.values["kappa needs"]) == (F(1, 100), F(17, 30))


def test_a_nonlinear_h_is_proven_against_ell_not_left_unverified(check):
    # issue 12: sup |dh/dx| of x^2/50 over the state set [0, 50] is 2, so ell = r is refused
    net = chain()
    net["classes"]["c"]["output_map"] = {"y": "x^2/50"}
    p = payload(net, {"G.c": ["G.c"]}, [["G.c"]])
    assert check(p)[0] == 1
    (ob,) = check.judge(p).failed
    assert ob.id == "gains_dominate_dynamics:c" and (ob.values["ell"], ob.values["ell needs"]) == (1, 2)
    assert check(payload(net, {"G.c": ["G.c"]}, [["G.c"]]), "--allow-unverified")[0] == 1


def test_a_nonlinear_f_still_checks_ell_against_h(check):
    # ell depends on h alone: h = 2x needs ell >= 2r whatever f and V are.
    net = chain()
    net["classes"]["c"].update(dynamics={"x": "17/30*x + 3/10*w + 5*u + x^2/1000"},
                               output_map={"y": "2*x"})
    p = payload(net, {"G.c": ["G.c"]}, [["G.c"]])
    assert check(p)[0] == 1
    (ob,) = check.judge(p).failed
    assert ob.id == "gains_dominate_dynamics:c" and (ob.values["ell"], ob.values["ell needs"]) == (1, 2)


def test_the_slot_check_of_the_fold_is_not_quadratic():
    # 4112 quotient nodes, 131088 edges (a 636 kB network): the fold scanned
    # every edge once per node, 28 s; a 2.5 MB one would run for minutes.
    import signal

    from certify.check.network import load_network
    wide = _cls()
    wide["internal"] = [f"w{k}" for k in range(32)]
    wide["dynamics"] = {"x": "17/30*x + 5*u + " + " + ".join(f"1/100*w{k}" for k in range(32))}
    subs = {f"G{s}": {"period": 1, "residues": ["c"], "offsets": {"c": [1]},
                      "exceptions": {str(n): {"class": "e", "offsets": list(range(1, 33))}
                                     for n in range(1, 257)}} for s in range(16)}
    net = load_network({"classes": {"c": _cls(), "e": wide}, "subnetworks": subs,
                        "nodes": {}, "links": []})

    def hang(signum, frame):
        raise TimeoutError("the fold took more than 10 s")
    old = signal.signal(signal.SIGALRM, hang)
    signal.alarm(10)
    try:
        q = net.quotient()
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, old)
    assert (len(q.nodes), len(q.edges)) == (4112, 131088)


def test_allow_unverified_does_not_let_an_expression_v_through(check):
    # Once valid "by --allow-unverified"; an expression V is unreadable now (exit 2).
    net = chain()
    net["classes"]["c"]["lyapunov"] = "2*abs(x - x')"
    for flags in ((), ("--allow-unverified",)):
        rc, text = check(payload(net, {"G.c": ["G.c"]}, [["G.c"]]), *flags)
        assert rc == 2 and "classes.c.lyapunov" in text and "VALID" not in text, text


def test_a_file_that_stops_being_regular_is_closed_and_refused(monkeypatch, tmp_path):
    """The fstat after the open sees a swap; the file it opened is closed."""
    import os
    import stat as st_

    path = tmp_path / "swapped.cert"
    path.write_bytes(b"{}")
    opened = []

    def spy_open(*args, **kwargs):
        opened.append(open(*args, **kwargs))
        return opened[-1]

    real_fstat = os.fstat
    monkeypatch.setattr(verify, "open", spy_open, raising=False)
    monkeypatch.setattr(verify.os, "fstat", lambda fd: os.stat_result(
        (st_.S_IFIFO | 0o600,) + tuple(real_fstat(fd))[1:]))
    with pytest.raises(FormatError) as info:
        verify.open_input(path)
    assert info.value.file == str(path) and "not a regular file" in info.value.message
    assert len(opened) == 1 and opened[0].closed

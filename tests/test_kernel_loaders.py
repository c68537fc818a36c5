"""The kernel's loaders on what the search side writes: V, proof splits, tables.

An expression V could never be proven by the kernel (only ℓ was), so it
only ever gave certificates that ``certify check`` refused unless
``--allow-unverified``. Unverified is not valid: the kernel refuses any V
written as text other than ``"inf_norm"`` when it loads the network,
naming the class, key, value, (16)–(18) and the kinds to write, so a
certificate that spells the ∞-norm out is refused (`certify.spec` names
it in a spec: tests/test_spec.py). The edge table's sources are resolved
by the network's own reference reader.

Kept out of tests/check/ and so of the mutation selection (pyproject.toml).
"""

import copy

import pytest
from hypothesis import example, given, strategies as st

from certify.check import verify
from certify.check.errors import FormatError, SpecError
from certify.check.network import INF_NORM, load_network
from certify.spec import load_spec, normalize
from tests.helpers import CERTS, ROOT, SIGNER_PUB, build, fields, refused
from tests.test_tables_spec import edit, write_building

ROAD = ROOT / "examples" / "road_traffic" / "network.toml"
NETWORK = normalize(load_spec(ROAD))


# --- the Lyapunov V and proof splits of a network or a certificate ------------

def _with_v(v, cls="odd"):
    data = copy.deepcopy(NETWORK)
    data["classes"][cls]["lyapunov"] = v
    return data


@given(st.text(max_size=60))
@example("abs(x - x')")                       # the inf-norm spelled out: named only by certify.spec
@example("max(abs(x - x'), abs(x' - x))")
@example("2*abs(x - x')")
@example("abs(x - z')")                       # an unknown name: refused as an expression all the same
@example("Inf_norm")
@example("inf_norm ")
@example("")
def test_every_text_v_but_inf_norm_is_refused_at_load(v):
    if v == INF_NORM:
        assert load_network(_with_v(v)).classes["odd"].lyapunov == INF_NORM
        return
    err = refused(load_network, _with_v(v), error=SpecError)
    assert fields(err, "key", "cls", "value", "equation") == {
        "kind": "SpecError", "key": "classes.odd.lyapunov", "cls": "odd", "value": v,
        "equation": "(16)–(18)"}
    for kind in ('"inf_norm"', "weighted_inf_norm", "quadratic", "omit it"):
        assert kind in err.fix


def test_the_kernel_refuses_the_old_spelling():
    # No ∞-norm recognition in the kernel: a certificate's abs(x - x') is refused
    # (tests/check/test_obligations.py: a signed one too).
    data = normalize(load_spec(ROOT / "examples" / "road_traffic" / "network.toml"))
    data["classes"]["odd"]["lyapunov"] = "abs(x - x')"
    err = refused(load_network, data, error=SpecError)
    assert (err.key, err.cls, err.value) == ("classes.odd.lyapunov", "odd", "abs(x - x')")


@pytest.mark.parametrize("v", ["abs(x - x')", "max(abs(x - x'))", "3*abs(x - x')"])
def test_a_signed_certificate_with_an_expression_v_is_refused_not_unverified(v):
    p = build.case_study_payload()
    p["network"]["classes"]["single"]["lyapunov"] = v
    p["network_sha256"] = build.network_sha256(p["network"])
    err = refused(verify.check_certificate, build.sign(p), SIGNER_PUB, error=FormatError)
    assert (err.key, err.value) == ("classes.single.lyapunov", v) and "inf_norm" in err.fix


def test_a_certificate_of_kind_auto_with_gains_is_not_valid():
    # The kernel no longer refuses it at load: its proof of (16)-(18) fails on kind auto.
    p = build.case_study_payload()
    p["network"]["classes"]["odd"]["lyapunov"] = {"kind": "auto"}
    p["network_sha256"] = build.network_sha256(p["network"])
    verdict = verify.check_certificate(build.sign(p), SIGNER_PUB)
    ob = next(o for o in verdict.obligations if o.id == "gains_dominate_dynamics:odd")
    assert not verdict.valid and ob.holds is False
    assert ob.reason == "lyapunov kind auto is for specs; a certificate names the kind"


@pytest.mark.parametrize("cert, pub", [("good.cert", "signer.pub"),
                                       ("eta_x_one_fifth.cert", "liar.pub")])
def test_every_obligation_is_decided(cert, pub):
    # With expression V gone no kernel obligation is left undecided (holds None).
    v = verify.check_files(str(CERTS / cert), str(CERTS / pub))
    assert v.obligations and v.unverified == ()
    assert {o.holds for o in v.obligations} <= {True, False} and v.valid == (cert == "good.cert")


@pytest.mark.parametrize("lyapunov, gains, refused_", [
    ("inf_norm", True, False), ({"kind": "inf_norm"}, True, False),
    ({"kind": "weighted_inf_norm", "weights": {"x": "2"}}, True, False),
    ({"kind": "quadratic", "P": [["1"]]}, True, True),
    ({"kind": "auto"}, False, True),
])
def test_proof_splits_are_read_only_for_the_inf_norm_kinds(lyapunov, gains, refused_):
    data = normalize(load_spec(ROOT / "examples" / "road_traffic" / "network.toml"))
    cls = data["classes"]["odd"]
    cls.update(lyapunov=lyapunov, proof={"splits": {"x": ["10"]}})
    if not gains:
        del cls["gains"]
    if refused_:
        with pytest.raises(SpecError) as info:
            load_network(data)
        assert (info.value.key, info.value.cls) == ("classes.odd.proof", "odd")
    else:
        assert load_network(data).classes["odd"].proof == {"splits": {"x": (10,)}}


# --- node and edge tables ----------------------------------------------------

# source, the error's key and value, what else the message names (None: nothing more)
@pytest.mark.parametrize("source, key, value, named", [
    ("G1:0", "subnetworks.G1", 0, None),      # a virtual cell: no link in a table
    ("G1:-2", "subnetworks.G1", -2, None),
    ("G1:x", None, None, "'G1:x'"),           # the reference is named only in the message
    ("G2:1", None, None, "'G2:1'"),
    ("r1", None, "r1", None),
])
def test_a_table_edge_from_no_real_cell_is_refused_at_its_row(tmp_path, source, key, value,
                                                              named):
    # The edge table's sources are resolved by the network's own reference reader now.
    extra = ('[classes.wall]\nstates = ["x"]\ninputs = []\ninternal = []\noutputs = ["y"]\n'
             'dynamics = { x = "x/2" }\noutput_map = { y = "x" }\nstate_set = { x = [0, 40] }\n'
             'input_set = {}\nsafe_set = { x = [1, 39] }\nlyapunov = "inf_norm"\n'
             'gains = { psi_lower = "r", psi_upper = "r", kappa = "r/2", rho_w = "0*r", '
             'rho_u = "0*r", gamma_hat = "r", ell = "r" }\n'
             '[subnetworks.G1]\nperiod = 1\nresidues = ["wall"]\noffsets = { wall = [] }\n')
    spec = write_building(tmp_path, 12, extra)
    edit(tmp_path, "links.csv", 4, f"r1,2,{source}")
    error = refused(load_spec, spec, error=SpecError)
    assert fields(error, "file", "key", "value") == {"kind": "SpecError",
                                                     "file": "links.csv, row 4",
                                                     "key": key, "value": value}
    assert named is None or named in error.message


@pytest.mark.parametrize("header", ["target,slot,source,extra", "target,slot,source,a,b"])
def test_an_edge_table_with_more_columns_is_refused_at_its_header(tmp_path, header):
    # It crashed with a ValueError (three names unpacked from four cells).
    spec = write_building(tmp_path, 12)
    rows = (tmp_path / "links.csv").read_text().splitlines()
    extra = header.count(",") - 2
    (tmp_path / "links.csv").write_text("\n".join([header] + [r + ",1" * extra for r in rows[1:]]))
    err = refused(load_spec, spec, error=SpecError)
    assert fields(err, "file", "value") == {"kind": "SpecError", "file": "links.csv, header",
                                            "value": header}
    assert "target,slot,source" in err.message          # the header it must be


def test_a_node_table_may_still_carry_parameter_columns(tmp_path):
    net = load_spec(write_building(tmp_path, 12))
    assert net.classes["room"].parameters == ("a", "b", "c")

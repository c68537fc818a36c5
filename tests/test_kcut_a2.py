"""What the kcut-a2 cuts changed: no expression V, in a spec or a certificate.

An expression V could never be proven by the kernel (only ℓ was), so it
only ever gave certificates that ``certify check`` refused unless
``--allow-unverified``. Unverified is not valid: the kernel now refuses
any V written as text other than ``"inf_norm"`` when it loads the
network, naming the class, key, value, (16)–(18) and the kinds to write.
"""

import copy

import pytest
from hypothesis import example, given, strategies as st

from certify.check import verify
from certify.check.errors import FormatError, SpecError
from certify.check.network import INF_NORM, load_network
from certify.spec import load_spec, normalize
from tests.helpers import CERTS, ROOT, SIGNER_PUB, build, fields, refused

ROAD = ROOT / "examples" / "road_traffic" / "network.toml"
NETWORK = normalize(load_spec(ROAD))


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


@pytest.mark.parametrize("v", ["abs(x - x')", "max(abs(x - x'))", "3*abs(x - x')"])
def test_a_signed_certificate_with_an_expression_v_is_refused_not_unverified(v):
    p = build.case_study_payload()
    p["network"]["classes"]["single"]["lyapunov"] = v
    p["network_sha256"] = build.network_sha256(p["network"])
    err = refused(verify.check_certificate, build.sign(p), SIGNER_PUB, error=FormatError)
    assert (err.key, err.value) == ("classes.single.lyapunov", v) and "inf_norm" in err.fix


def test_a_spec_that_spells_the_inf_norm_and_omits_its_gains_gets_them_derived(tmp_path):
    # The spelling is named "inf_norm" before the kernel loads the spec, with or
    # without gains; without, certify derives them for inf_norm (it refused before).
    lines = ROAD.read_text().replace('lyapunov = "inf_norm"', "lyapunov = \"abs(x' - x)\"")
    path = tmp_path / "network.toml"
    path.write_text("\n".join(t for t in lines.splitlines() if not t.startswith("gains = ")))
    net = load_spec(path)
    assert {c.lyapunov for c in net.classes.values()} == {INF_NORM}
    assert all(c.gains is not None for c in net.classes.values())
    assert normalize(net)["classes"]["odd"]["lyapunov"] == INF_NORM


@pytest.mark.parametrize("cert, pub", [("good.cert", "signer.pub"),
                                       ("eta_x_one_fifth.cert", "liar.pub")])
def test_every_obligation_is_decided(cert, pub):
    # With expression V gone no kernel obligation is left undecided (holds None).
    v = verify.check_files(str(CERTS / cert), str(CERTS / pub))
    assert v.obligations and v.unverified == ()
    assert {o.holds for o in v.obligations} <= {True, False} and v.valid == (cert == "good.cert")


@pytest.mark.parametrize("header", ["target,slot,source,extra", "target,slot,source,a,b"])
def test_an_edge_table_with_more_columns_is_refused_at_its_header(tmp_path, header):
    # It crashed with a ValueError (three names unpacked from four cells).
    from tests.test_tables_spec import write_building
    spec = write_building(tmp_path, 12)
    rows = (tmp_path / "links.csv").read_text().splitlines()
    extra = header.count(",") - 2
    (tmp_path / "links.csv").write_text("\n".join([header] + [r + ",1" * extra for r in rows[1:]]))
    err = refused(load_spec, spec, error=SpecError)
    assert fields(err, "file", "value") == {"kind": "SpecError", "file": "links.csv, header",
                                            "value": header}
    assert err.message == "the header is target,slot,source"


def test_a_node_table_may_still_carry_parameter_columns(tmp_path):
    from tests.test_tables_spec import write_building
    net = load_spec(write_building(tmp_path, 12))
    assert net.classes["room"].parameters == ("a", "b", "c")

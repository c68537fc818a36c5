"""What the kcut-a cuts moved out of the kernel's loaders still does.

The search side (`certify.spec`) now names a V spelled as the ∞-norm
distance before the kernel loads a spec; the kernel refuses any
expression V (kcut-a2: it could only ever be unverified), so a
certificate that spells it so is refused.
"""

from pathlib import Path

import pytest
from hypothesis import example, given, strategies as st

from certify.check.network import INF_NORM, load_network
from certify.spec import load_spec, name_inf_norm, normalize
from tests.helpers import ROOT

CASE = (ROOT / "examples" / "road_traffic" / "network.toml").read_text()


def _spec(tmp_path, old, new):
    """Write the road-traffic spec with one text replaced; return its path."""
    assert old in CASE
    path = Path(tmp_path, "network.toml")
    path.write_text(CASE.replace(old, new))
    return path


@pytest.mark.parametrize("v", ["abs(x - x')", "abs(x' - x)", "max(abs(x - x'), abs(x' - x))"])
def test_a_spec_whose_v_spells_the_inf_norm_is_named_inf_norm(tmp_path, v):
    net = load_spec(_spec(tmp_path, 'lyapunov = "inf_norm"', f'lyapunov = "{v}"'))
    assert {c.lyapunov for c in net.classes.values()} == {INF_NORM}
    assert {c["lyapunov"] for c in normalize(net)["classes"].values()} == {INF_NORM}


@pytest.mark.parametrize("v", ["2*abs(x - x')", "abs(2*x - x')", "abs(x - 2*x')", "abs(x)",
                               "max(abs(x - x'), 1)", "min(abs(x - x'))"])
def test_a_spec_whose_v_is_another_expression_is_refused(tmp_path, v):
    from certify.check.errors import SpecError
    from tests.helpers import refused
    err = refused(load_spec, _spec(tmp_path, 'lyapunov = "inf_norm"', f'lyapunov = "{v}"'),
                  error=SpecError)
    assert err.key == f"classes.{err.cls}.lyapunov" and err.value == v


@given(st.sampled_from(["abs(x - x')", "abs(y - y')", "max(abs(x - x'), abs(y - y'))",
                        "max(abs(x - x'), abs(x - x'))", "abs(x - y')", "abs(x - x') +",
                        "abs(z - z')", "inf_norm"]),
       st.sampled_from([["x"], ["x", "y"], ["y"], [], ["x", 1], "x", None]),
       st.booleans())
@example("max(abs(x - x'), abs(y - y'))", ["x", "y"], True)
@example("abs(x - x')", ["x", "y"], True)
@example("abs(x - x')", ["x"], False)
def test_only_the_inf_norm_over_exactly_the_states_is_renamed(v, states, gains):
    cls = {"states": states, "lyapunov": v, **({"gains": {}} if gains else {})}
    data = {"classes": {"c": cls}, "nodes": {}}
    out = name_inf_norm(data)
    named = out["classes"]["c"]["lyapunov"] == INF_NORM and v != INF_NORM
    used = {s for s in ("x", "y", "z") if f"abs({s} - {s}')" in v}
    expect = v in ("abs(x - x')", "abs(y - y')", "max(abs(x - x'), abs(y - y'))",
                             "max(abs(x - x'), abs(x - x'))") and states == sorted(used)
    assert named == expect
    assert out["nodes"] is data["nodes"] and cls["lyapunov"] == v   # the input is not changed
    if not named:
        assert out["classes"]["c"] == cls


@pytest.mark.parametrize("data", [{}, {"classes": []}, {"classes": {"c": 3}},
                                  {"classes": {"c": {"gains": {}, "lyapunov": "abs(x - x')"}}},
                                  {"classes": {"c": {"gains": {}, "states": ["x"],
                                                     "lyapunov": ["abs(x - x')"]}}}])
def test_a_malformed_class_is_left_for_the_kernel(data):
    assert name_inf_norm(data) == data


def test_the_kernel_refuses_the_old_spelling():
    # No ∞-norm recognition in the kernel: a certificate's abs(x - x') is refused
    # (tests/check/test_obligations.py: a signed one too).
    from certify.check.errors import SpecError
    from tests.helpers import refused
    data = normalize(load_spec(ROOT / "examples" / "road_traffic" / "network.toml"))
    data["classes"]["odd"]["lyapunov"] = "abs(x - x')"
    err = refused(load_network, data, error=SpecError)
    assert (err.key, err.cls, err.value) == ("classes.odd.lyapunov", "odd", "abs(x - x')")


def test_a_spec_of_kind_auto_that_gives_gains_is_refused(tmp_path):
    # Moved from the kernel's loader to certify.spec: auto derives the gains.
    from certify.check.errors import SpecError
    from tests.helpers import fields, refused
    path = _spec(tmp_path, 'lyapunov = "inf_norm"', 'lyapunov = { kind = "auto" }')
    error = refused(load_spec, path, error=SpecError)
    assert fields(error, "file", "key", "cls") == {
        "kind": "SpecError", "file": str(path), "key": "classes.odd.gains", "cls": "odd"}
    assert "auto derives the gains" in error.message and "remove gains" in error.fix


def test_a_certificate_of_kind_auto_with_gains_is_not_valid():
    # The kernel no longer refuses it at load: its proof of (16)-(18) fails on kind auto.
    from certify.check import verify
    from tests.helpers import SIGNER_PUB, build
    p = build.case_study_payload()
    p["network"]["classes"]["odd"]["lyapunov"] = {"kind": "auto"}
    p["network_sha256"] = build.network_sha256(p["network"])
    verdict = verify.check_certificate(build.sign(p), SIGNER_PUB)
    ob = next(o for o in verdict.obligations if o.id == "gains_dominate_dynamics:odd")
    assert not verdict.valid and ob.holds is False
    assert ob.reason == "lyapunov kind auto is for specs; a certificate names the kind"


@pytest.mark.parametrize("source, words", [
    ("G1:0", "cell 0 of sub-network G1 does not exist"),      # a virtual cell: no link in a table
    ("G1:-2", "cell -2 of sub-network G1 does not exist"),
    ("G1:x", "unknown cell reference 'G1:x'"),
    ("G2:1", "unknown cell reference 'G2:1'"),
    ("r1", "node r1 lists itself"),
])
def test_a_table_edge_from_no_real_cell_is_refused_at_its_row(tmp_path, source, words):
    # The edge table's sources are resolved by the network's own reference reader now.
    from certify.check.errors import SpecError
    from tests.helpers import refused
    from tests.test_tables_spec import edit, write_building
    extra = ('[classes.wall]\nstates = ["x"]\ninputs = []\ninternal = []\noutputs = ["y"]\n'
             'dynamics = { x = "x/2" }\noutput_map = { y = "x" }\nstate_set = { x = [0, 40] }\n'
             'input_set = {}\nsafe_set = { x = [1, 39] }\nlyapunov = "inf_norm"\n'
             'gains = { psi_lower = "r", psi_upper = "r", kappa = "r/2", rho_w = "0*r", '
             'rho_u = "0*r", gamma_hat = "r", ell = "r" }\n'
             '[subnetworks.G1]\nperiod = 1\nresidues = ["wall"]\noffsets = { wall = [] }\n')
    spec = write_building(tmp_path, 12, extra)
    edit(tmp_path, "links.csv", 4, f"r1,2,{source}")
    error = refused(load_spec, spec, error=SpecError)
    assert error.file == "links.csv, row 4" and words in error.message


@pytest.mark.parametrize("lyapunov, gains, refused_", [
    ("inf_norm", True, False), ({"kind": "inf_norm"}, True, False),
    ({"kind": "weighted_inf_norm", "weights": {"x": "2"}}, True, False),
    ({"kind": "quadratic", "P": [["1"]]}, True, True),
    ({"kind": "auto"}, False, True),
])
def test_proof_splits_are_read_only_for_the_inf_norm_kinds(lyapunov, gains, refused_):
    from certify.check.errors import SpecError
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

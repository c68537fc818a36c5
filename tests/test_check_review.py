"""Adversarial review of the checker: holes and crashes, each pinned.

Every certificate here is a lie or a malformed payload, signed with a
key the reviewer trusts (`certify.signing.keygen`, `sign_payload`), and
run through ``certify check`` in-process. A hole is a lie that would be
VALID; a crash is anything but exit 1 (a verdict) or 2 (unreadable).
"""

import copy
import hashlib
import io
from contextlib import redirect_stderr, redirect_stdout

import pytest
import rfc8785

from certify.check.envelope import canonical_json
from certify.cli import main
from certify.signing import keygen, sign_payload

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
    rc, text = check(payload(net, {"G.cell2": ["G.cell2"]}, [["G.cell2"]]))
    assert rc == 2 and "missing key 'G:1'" in text, text
    rc, text = check(payload(net, {"G.cell2": ["G.cell2"], "G:1": ["G:2"], "G:2": ["G.cell2"]},
                             [["G.cell2"], ["G:1"], ["G:2"]]))
    assert rc == 1 and "class bad" in text, text


# ---------------------------------------------------------------- crashes

def test_a_long_sum_in_a_gain_is_refused_not_a_recursion_error(check):
    # 1999 terms parse into a tree 1999 deep; walking it overflowed the stack.
    net = chain()
    net["classes"]["c"]["gains"]["gamma_hat"] = "+".join(["r"] * 1999)
    rc, text = check(payload(net, {"G.c": ["G.c"]}, [["G.c"]]))
    assert rc == 2, text
    assert "gains.gamma_hat" in text and "deeper than" in text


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
    rc, text = check(payload(copy.deepcopy(net), {"G.c": ["G.c"]}, [["G.c"]]))
    assert rc == 2, text
    assert "cannot read the certificate" in text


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
    rc, text = check(p)
    assert rc == 1, text
    assert "(14) fails for edge N1<-N0: cannot compute alpha_lower^-1" in text
    # Gains are c*r only: the costly ell is refused by name, never evaluated.
    assert "ell is not c*r" in text


def test_the_same_gain_at_a_small_argument_is_refused_the_same_way(check):
    # The refusal is about the gain language, not the argument: ϖ = 4/5 too.
    heavy = "+".join(f"(r+{k}/{k + 1})^16*(r+1)^16*(r+3)^16*(r+5)^16" for k in (2, 3))
    rc, text = check(_coupled(3, heavy))
    assert rc == 1 and "(14) fails for edge N1<-N0: cannot compute alpha_lower^-1" in text
    assert "ell is not c*r" in text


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
    rc, text = check(payload(net, {"G.c": ["G.c"]}, [["G.c"]]))
    assert rc == 1, text
    assert "kappa = 1/100*r but 17/30*r (|A|_inf) is needed" in text


def test_a_nonlinear_h_is_proven_against_ell_not_left_unverified(check):
    # issue 12: sup |dh/dx| of x^2/50 over the state set [0, 50] is 2, so ell = r is refused
    net = chain()
    net["classes"]["c"]["output_map"] = {"y": "x^2/50"}
    rc, text = check(payload(net, {"G.c": ["G.c"]}, [["G.c"]]))
    assert rc == 1, text
    assert "ell = 1*r but 2*r (|C|_inf) is needed" in text
    assert check(payload(net, {"G.c": ["G.c"]}, [["G.c"]]), "--allow-unverified")[0] == 1


def test_a_nonlinear_f_still_checks_ell_against_h(check):
    # ell depends on h alone: h = 2x needs ell >= 2r whatever f and V are.
    net = chain()
    net["classes"]["c"].update(dynamics={"x": "17/30*x + 3/10*w + 5*u + x^2/1000"},
                               output_map={"y": "2*x"}, lyapunov="abs(x - x')")
    rc, text = check(payload(net, {"G.c": ["G.c"]}, [["G.c"]]))
    assert rc == 1, text
    assert "ell = 1*r but 2*r (|C|_inf) is needed" in text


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


def test_valid_with_an_unverified_claim_does_not_say_all_obligations_hold(check):
    # "all 10 obligations hold; 1 claims unverified" counted the unverified
    # claim among those that hold.
    net = chain()
    net["classes"]["c"]["lyapunov"] = "2*abs(x - x')"
    rc, text = check(payload(net, {"G.c": ["G.c"]}, [["G.c"]]), "--allow-unverified")
    last = text.strip().splitlines()[-1]
    assert rc == 0 and "??" in text
    assert last == ("VALID ONLY BY --allow-unverified: the signature verifies and all 9 "
                    "verified obligations hold, but 1 claim is unverified (the certificate's "
                    "word only): gains_dominate_dynamics:c"), last

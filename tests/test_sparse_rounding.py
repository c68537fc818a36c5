"""The sparse design's small denominators: ϖ_i, ϑ_i, η^x_i rounded safely (issue 14).

`certify.parameters.sparse` rounds ϖ_i down, ϑ_i up and η^x_i down to
dyadic rationals of a few significant bits. Every obligation Algorithm 1
establishes must still hold exactly: checked here independently in
Fractions on random networks, and by the kernel itself on random table
networks written as CSV.
"""

import math
from decimal import Decimal
import tempfile
from fractions import Fraction as F
from pathlib import Path

import pytest
from hypothesis import example, given, settings, strategies as st

from certify.certificate import of_design, tabulate
from certify.check.gains import Coefficients
from certify.check.verify import check_payload
from certify.parameters import sparse
from certify.parameters.algorithm1 import design
from certify.spec import load_spec


def coef(kappa, rho_w, rho_u=F(1, 10), alpha_inv=F(1)):
    """Slopes with ψ̲ = γ̂ = 1, so α̲⁻¹ = ℓ."""
    return Coefficients(F(1), F(1), kappa, rho_w, rho_u, F(1), alpha_inv)


def holds(d, edges, c, precision, eta_u):
    """Check (13), (14) and (19) of a SparseDesign independently, in Fractions."""
    pos = {v: k for k, v in enumerate(d.nodes)}
    for v, k in pos.items():
        g = c[v]
        assert 0 < d.varpi[k] <= precision, v                                   # (13)
        rhs = (1 - g.kappa) * d.varpi[k] - g.rho_w * d.vartheta[k] - g.rho_u * eta_u.get(v, 0)
        assert 0 < g.gamma_hat * d.eta_x_max[k] <= rhs, v                        # (19)
    for t, _, s in edges:                                                         # (14), φ = 0
        assert c[s].alpha_inv * d.varpi[pos[s]] <= d.vartheta[pos[t]], (t, s)
    return True


def small(x, bits):
    """Tell whether x is dyadic with at most `bits` + 1 significant bits."""
    return x == 0 or (x.denominator & (x.denominator - 1) == 0
                      and x.numerator.bit_length() <= bits + 1)


@st.composite
def networks(draw):
    n = draw(st.integers(1, 8))
    nodes = [f"n{k}" for k in range(n)]
    part = st.integers(1, 99).map(lambda k: F(k, 100))
    c = {}
    for v in nodes:
        rho, b = draw(part), draw(st.sampled_from([F(1, 10 ** 4), F(1, 100), F(1, 10)]))
        kappa = max(F(0), 1 - rho - b)    # γ = ρ/(1-κ): b small makes λ close to 1
        c[v] = coef(kappa, rho, draw(part), draw(st.integers(1, 12).map(lambda k: F(k, 10))))
    pairs = draw(st.lists(st.tuples(st.sampled_from(nodes), st.sampled_from(nodes)),
                          max_size=3 * n, unique=True))
    return nodes, [(t, 1, s) for t, s in pairs], c


CHAIN = (["a", "b"], [("a", 1, "b")], {"a": coef(F(1, 2), F(1, 4), alpha_inv=F(2)),
                                       "b": coef(F(1, 2), F(1, 4), alpha_inv=F(3))})
THIN = (["a", "b"], [("a", 1, "b"), ("b", 1, "a")],       # λ within 10^-4 of 1
        {v: coef(1 - F(1, 2) - F(1, 10 ** 4), F(1, 2)) for v in "ab"})


@given(networks(), st.sampled_from([F(1), F(4, 5), F(1, 7)]))
@example(CHAIN, F(1))
@example(THIN, F(1))
def test_rounded_design_keeps_every_inequality(net, precision):
    """(13), (14), (19) hold exactly; every ϖ, ϑ, η^x has few significant bits."""
    nodes, edges, c = net
    try:
        d = sparse.design_sparse(nodes, edges, c, precision=precision)
    except sparse.DesignError as err:
        # small gain refused (or its margin too thin), as the unrounded design would,
        # naming a node of the cycle; an internal error names the node whose (26) fails
        assert err.equation in ("(25)–(26)", "(26)") and err.key in nodes, str(err)
        return
    assert holds(d, edges, c, precision, {})
    lab = d.scc.tolist()
    for k in range(len(nodes)):
        bits = sparse._bits(d.lam[lab[k]])
        assert bits >= sparse.ROUND_BITS
        assert all(small(x, bits) for x in (d.varpi[k], d.vartheta[k], d.eta_x_max[k]))


def test_bits_grow_as_lambda_nears_one():
    """1 - λ = 10^-4 needs 2^(bits-1) >= 64·(1+λ)/(1-λ) ≈ 1.28·10^6: 22 bits."""
    assert sparse._bits(F(1, 2)) == sparse.ROUND_BITS
    assert sparse._bits(1 - F(1, 10 ** 4)) == 22
    assert sparse._bits(1 - F(1, 10 ** 9)) == 38


def test_a_tight_eta_u_falls_back_to_the_unrounded_design():
    """η^u leaving (19) a sliver that rounding would eat: ϖ_b stays unrounded."""
    nodes, edges, c = CHAIN
    exact = sparse.design_sparse(nodes, edges, c, precision=F(1))
    varpi_b = F(1, 3)   # its share, ≤ ϑ_a / α̲⁻¹_b, rounded to 40 bits before `_bits`
    varpi_40 = sparse._round_down(varpi_b)
    assert exact.varpi[1] < varpi_40           # rounded further without η^u
    g = c["b"]
    eta_u = {"b": (1 - g.kappa) * varpi_40 / g.rho_u * (1 - F(1, 2 ** 30))}
    d = sparse.design_sparse(nodes, edges, c, precision=F(1), eta_u=eta_u)
    assert d.varpi[1] == varpi_40              # the sliver survives unrounded
    assert holds(d, edges, c, F(1), eta_u)


def test_rounding_keeps_most_of_the_grid():
    """η^x_max loses at most 1/32 of the unrounded design's (here far less)."""
    nodes, edges, c = THIN
    d = sparse.design_sparse(nodes, edges, c, precision=F(1))
    k = d.order[0]
    lam = d.lam[k]
    exact = (1 - c["a"].kappa) * 1 - c["a"].rho_w * 1    # σ equal, r = 1/σ: ϖ = ϑ = 1
    assert lam < 1 and exact > 0
    assert exact * F(31, 32) <= d.eta_x_max[0] <= exact


def write_building(root, rows, edges):
    """Write a table network: one class roomK per in-degree K, CSV nodes and edges."""
    classes = sorted({len(ins) for ins in rows.values()})
    text = []
    for k in classes:
        a = [f"a{m}" for m in range(1, k + 1)]
        w = [f"w{m}" for m in range(1, k + 1)]
        keep = " - ".join(["(1", *a, "b)"]) if k else "(1 - b)"
        dyn = " + ".join([f"{keep}*T", *(f"{x}*{y}" for x, y in zip(a, w)), "c*u"])
        internal = ", ".join(f'"{y}"' for y in w)
        rho = "(" + " + ".join(a) + ")*r" if k else "0*r"
        text.append(f"""[classes.room{k}]
parameters = [{", ".join(f'"{p}"' for p in a + ["b", "c"])}]
states = ["T"]
inputs = ["u"]
internal = [{internal}]
outputs = ["y"]
dynamics = {{ T = "{dyn}" }}
output_map = {{ y = "T" }}
state_set = {{ T = [0, 40] }}
input_set = {{ u = {{ set = ["0", "1/2", "1"] }} }}
safe_set = {{ T = [17, 23] }}
lyapunov = "inf_norm"
gains = {{ psi_lower = "r", psi_upper = "r", kappa = "{keep}*r", rho_w = "{rho}", \
rho_u = "c*r", gamma_hat = "r", ell = "r" }}
""")
    text.append('[tables]\nnodes = "rooms.csv"\nedges = "links.csv"\n')
    (root / "building.toml").write_text("\n".join(text))
    most = max(classes)
    head = ["name", "class", *(f"a{m}" for m in range(1, most + 1)), "b", "c"]
    lines = [",".join(head)]
    for name, ins in rows.items():
        k = len(ins)
        a = [str(x) for x, _ in ins] + [""] * (most - k)
        lines.append(",".join([name, f"room{k}", *a, str(edges[name][0]), str(edges[name][1])]))
    (root / "rooms.csv").write_text("\n".join(lines) + "\n")
    links = ["target,slot,source"] + [f"{t},{m + 1},{s}" for t, ins in rows.items()
                                      for m, (_, s) in enumerate(ins)]
    (root / "links.csv").write_text("\n".join(links) + "\n")


@st.composite
def table_networks(draw):
    """Rooms with 0-3 in-neighbours each, Σa + b + c ≤ 1, all exact decimals."""
    n = draw(st.integers(2, 9))
    names = [f"r{k}" for k in range(n)]
    rows, bc = {}, {}
    for v in names:
        srcs = draw(st.lists(st.sampled_from([x for x in names if x != v]), max_size=3,
                             unique=True))
        a = [F(draw(st.integers(1, 30)), 100) for _ in srcs]
        b = draw(st.sampled_from([F(1, 10 ** 4), F(3, 1000), F(1, 20)]))
        c = F(draw(st.integers(1, 20)), 100)
        rows[v], bc[v] = list(zip(a, srcs)), (b, min(c, 1 - sum(a) - b))
    return rows, bc


def _decimal(x):
    """Write an exact decimal (the tables' denominators are powers of ten)."""
    return format(Decimal(x.numerator) / Decimal(x.denominator), "f")


def _as_text(rows, bc):
    return ({v: [(_decimal(a), s) for a, s in ins] for v, ins in rows.items()},
            {v: tuple(map(_decimal, x)) for v, x in bc.items()})


RING = ({"r0": [(F(3, 10), "r1")], "r1": [(F(3, 10), "r0")]},
        {"r0": (F(1, 10 ** 4), F(1, 10)), "r1": (F(1, 10 ** 4), F(1, 10))})


@settings(max_examples=25, deadline=None)
@given(table_networks(), st.sampled_from([F(1), F(1, 3)]))
@example(RING, F(1))
def test_kernel_accepts_the_rounded_design_of_a_table_network(net, precision):
    """The kernel's whole check passes the rounded sparse design of random CSV networks."""
    rows, bc = net
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        write_building(root, *_as_text(rows, bc))
        network = load_spec(root / "building.toml")
        d = design(network, precision, method="sparse", self_check=False)
        payload, table = tabulate(of_design(d), network, "b.parameters.csv")
        (root / "b.parameters.csv").write_bytes(table)
        obs, problems = check_payload(payload, root, root)
    assert not problems and all(o.holds is True for o in obs), \
        [o for o in obs if o.holds is not True][:1]
    for i in d.params.varpi:
        bits = sparse._bits(max(sg.lam for sg in d.small_gain if i in sg.sigma))
        assert small(d.params.varpi[i], bits) and small(d.params.vartheta[i], bits)


def test_the_building_design_is_checked_and_rounded(tmp_path):
    """A 300-room building from examples/building: kernel passes; ϖ has ≤ 21 bits."""
    import subprocess
    import sys
    root = Path(__file__).resolve().parent.parent
    subprocess.run([sys.executable, str(root / "examples" / "building" / "generate.py"),
                    "--rooms", "300", "--seed", "2", "--out", str(tmp_path)], check=True,
                   capture_output=True)
    network = load_spec(tmp_path / "building.toml")
    d = design(network, 1, method="sparse", self_check=False)
    payload, table = tabulate(of_design(d), network, "b.parameters.csv")
    (tmp_path / "b.parameters.csv").write_bytes(table)
    obs, problems = check_payload(payload, tmp_path, tmp_path)
    assert not problems and all(o.holds is True for o in obs)
    assert max(v.numerator.bit_length() for v in d.params.varpi.values()) <= \
        sparse.ROUND_BITS + 1
    assert max(math.log2(v.denominator) for v in d.params.vartheta.values()) < 30

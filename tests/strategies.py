"""Hypothesis strategies: random periodic networks with linear gains.

Every class is scalar and affine, x⁺ = a·x + Σ d_k·w_k + b·u with y = x
and V = |x − x′|, and its gains are exactly the norms the dynamics need,
so certify can verify them: κ = a·r, ρ_w = Σ|d_k|·r, ρ_u = b·r.
"""

from fractions import Fraction

from hypothesis import strategies as st

__all__ = ["networks", "class_spec"]

_RATS = st.fractions(min_value=Fraction(1, 20), max_value=Fraction(19, 20), max_denominator=20)


def class_spec(a, ds, b=Fraction(1)):
    """Return the normalized spec of a scalar affine class."""
    internal = [f"w{k}" for k in range(len(ds))]
    terms = [f"{a}*x"] + [f"{d}*{w}" for d, w in zip(ds, internal)] + [f"{b}*u"]
    rho_w = sum(ds, Fraction(0))
    return {
        "states": ["x"], "inputs": ["u"], "internal": internal, "outputs": ["y"],
        "dynamics": {"x": " + ".join(terms)}, "output_map": {"y": "x"},
        "state_set": {"x": ["0", "100"]}, "input_set": {"u": {"set": ["0", "1"]}},
        "safe_set": {"x": ["0", "100"]}, "lyapunov": "inf_norm",
        "gains": {"psi_lower": "r", "psi_upper": "r", "kappa": f"{a}*r",
                  "rho_w": f"{rho_w}*r" if ds else "0", "rho_u": f"{b}*r",
                  "gamma_hat": "r", "ell": "r"},
    }


@st.composite
def networks(draw, max_subnets=3, max_period=4):
    """Draw a normalized network: sub-networks, exceptions and links."""
    classes, subnets, links = {}, {}, []
    names = [f"S{k}" for k in range(draw(st.integers(1, max_subnets)))]
    for s in names:
        period = draw(st.integers(1, max_period))
        residues, offsets = [], {}
        for r in range(period):
            cname = f"{s}r{r}"
            offs = draw(st.lists(st.integers(-3, 3).filter(bool), min_size=1, max_size=2,
                                 unique=True))
            ds = [draw(_RATS) / draw(st.sampled_from([1, 2, 4])) for _ in offs]
            classes[cname] = class_spec(draw(_RATS), ds)
            residues.append(cname)
            offsets[cname] = offs
        exceptions = {}
        if draw(st.booleans()):
            cell = draw(st.integers(1, 5))
            offs = draw(st.lists(st.integers(-3, 3).filter(bool), min_size=1, max_size=2,
                                 unique=True))
            cname = f"{s}x{cell}"
            classes[cname] = class_spec(draw(_RATS), [draw(_RATS) / 2 for _ in offs])
            exceptions[str(cell)] = {"class": cname, "offsets": offs}
        subnets[s] = {"period": period, "residues": residues, "offsets": offsets,
                      "exceptions": exceptions}
    for k, s in enumerate(names):   # feed the virtual cells -2..0 of every sub-network
        for cell in (-2, -1, 0):
            src = names[draw(st.integers(0, k))] if draw(st.booleans()) else s
            links.append({"source": f"{src}:{draw(st.integers(1, 6))}", "target": s, "cell": cell})
    return {"classes": classes, "subnetworks": subnets, "nodes": {}, "links": links}


def edit_lines(draw, lines, others):
    """Apply 1 to 4 random line edits to a list of lines, in place.

    Each edit deletes, duplicates or swaps a line, or applies one of
    `others`, a dict of name -> ``f(draw, line) -> line``.
    """
    for _ in range(draw(st.integers(1, 4))):
        k = draw(st.integers(0, len(lines) - 1))
        action = draw(st.sampled_from(["delete", "dup", "swap", *others]))
        if action == "delete":
            del lines[k]
        elif action == "dup":
            lines.insert(k, lines[k])
        elif action == "swap":
            j = draw(st.integers(0, len(lines) - 1))
            lines[k], lines[j] = lines[j], lines[k]
        else:
            lines[k] = others[action](draw, lines[k])
    return lines

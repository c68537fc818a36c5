"""Classes given as matrices: x⁺ = Ax + Bu + Ew + e, y = Cx + h0.

Search side. A spec's class may give, instead of ``dynamics`` (and
optionally instead of ``output_map``), a table ``matrices`` of rational
matrices, rows first, columns in the order of ``states``, ``inputs`` and
``internal``::

    matrices = { A = [["1", "1/10"], ["-17/40", "7/10"]], B = [["0"], ["1/10"]],
                 E = [["0"], ["1/40"]], C = [["1", "0"]] }

Keys (``docs/matrices.md``): ``A`` (states × states, required), ``B``
(states × inputs) and ``E`` (states × internal inputs), required when
there are inputs or internal inputs, ``e`` (one constant per state,
default 0), ``C`` (outputs × states) and ``h0`` (one constant per output,
default 0), which replace ``output_map``. `expand` writes them as the
``dynamics`` and ``output_map`` expressions the kernel reads, so the
network, the certificate and every check see plain affine expressions.

`from_matrices` does the same from Python (Fraction, int or exact
strings); `from_statespace` takes a discrete-time python-control
``StateSpace`` (an optional extra, ``pip install .[control]``), whose
floats are taken at their exact binary value, ``Fraction(0.1)`` =
3602879701896397/36028797018963968: the denominators (powers of two) in
the certificate say so.
"""

from __future__ import annotations

from fractions import Fraction

from .check.errors import SpecError
from .check.limits import LIMITS
from .check.network import NAME
from .check.rational import read_rational
from .rationals import write_rational

__all__ = ["expand", "from_matrices", "from_statespace", "MATRIX_KEYS"]

MATRIX_KEYS = ("A", "B", "E", "e", "C", "h0")


def _number(value, key, cls, binary):
    if isinstance(value, float):
        if not binary:
            raise SpecError("a float is not an exact number", key=key, cls=cls,
                            value=repr(value), fix='write it as a string, e.g. "1/10"')
        return Fraction(value)   # its exact binary value
    if isinstance(value, Fraction):
        return value
    if isinstance(value, bool) or not isinstance(value, (int, str)):
        raise SpecError("a matrix entry is a number or a \"p/q\" string", key=key, cls=cls,
                        value=repr(value)[:40])
    try:
        return read_rational(value, key=key, decimals=True, error=SpecError)
    except SpecError as err:   # name the class too
        raise SpecError(err.message, key=key, cls=cls, value=str(value)[:40], fix=err.fix) from None


def _matrix(value, key, cls, rows, cols, what, binary):
    """Read a rows × cols matrix (a list of rows) exactly."""
    if rows and cols == 0 and value is None:
        return [[] for _ in range(rows)]
    shape = f"{rows} x {cols} ({what})"
    if value is None:   # no value to show: the key names the missing matrix
        raise SpecError(f"missing: a {shape} matrix is needed", key=key, cls=cls,
                        fix=f"give {key.rpartition('.')[2]} as {rows} rows of {cols} entries")
    if not isinstance(value, (list, tuple)) or len(value) != rows or any(
            not isinstance(r, (list, tuple)) or len(r) != cols for r in value):
        raise SpecError(f"expected a {shape} matrix, a list of {rows} rows", key=key, cls=cls,
                        value=repr(value)[:60], fix=f"give {rows} rows of {cols} entries")
    return [[_number(x, f"{key}[{i}][{j}]", cls, binary) for j, x in enumerate(r)]
            for i, r in enumerate(value)]


def _vector(value, key, cls, n, what, binary):
    if value is None:
        return [Fraction(0)] * n
    if not isinstance(value, (list, tuple)) or len(value) != n:
        raise SpecError(f"expected {n} constants ({what})", key=key, cls=cls,
                        value=repr(value)[:60])
    return [_number(x, f"{key}[{i}]", cls, binary) for i, x in enumerate(value)]


def _affine_text(coeffs, names, constant):
    """Write sum c_k*name_k + constant as expression text, exactly."""
    terms = [(c, f"*{n}") for c, n in zip(coeffs, names) if c]
    if constant or not terms:
        terms.append((constant, ""))
    text = "".join(f"{' - ' if c < 0 else ' + '}"
                   f"{t[1:] if t and abs(c) == 1 else write_rational(abs(c)) + t}" for c, t in terms)
    return text[3:] if text.startswith(" + ") else "-" + text[3:]


def _names(value, key, cls):
    if not isinstance(value, (list, tuple)) or len(value) > LIMITS["variables"] or not all(
            isinstance(v, str) and NAME.fullmatch(v) for v in value):
        raise SpecError("expected a list of names", key=key, cls=cls, value=repr(value)[:60])
    return list(value)


def from_matrices(A, B=None, E=None, C=None, e=None, h0=None, *, states, inputs=(),
                  internal=(), outputs=None, cls=None, key=None, binary=False):
    """Return the ``dynamics`` and ``output_map`` of an affine class.

    Parameters
    ----------
    A, B, E, C : list of rows
        States × states, states × inputs, states × internal inputs and
        outputs × states; exact numbers (Fraction, int, ``"p/q"`` or a
        decimal string). B, E may be omitted when there are no inputs or
        internal inputs; C when the caller writes ``output_map`` itself.
    e, h0 : list, optional
        Constant terms of the dynamics and of the output map.
    states, inputs, internal, outputs : list of str
        The names, in column (and row) order.
    cls, key : str, optional
        The class and key, for error messages; the key defaults to the
        spec's ``classes.CLS.matrices`` when `cls` is given, else
        ``matrices`` (there is no spec key without a class).
    binary : bool
        Take floats at their exact binary value instead of refusing them.

    Returns
    -------
    dict
        ``{"dynamics": {...}}``, plus ``"output_map"`` when C is given.

    Raises
    ------
    SpecError
        Naming the matrix, its entry and the shape expected.
    """
    if key is None:
        key = f"classes.{cls}.matrices" if cls else "matrices"
    where = key.rpartition(".")[0] + "." if key.endswith(".matrices") else ""
    states = _names(states, f"{where}states", cls)
    inputs, internal = _names(inputs, f"{where}inputs", cls), _names(internal, f"{where}internal", cls)
    n = len(states)
    a = _matrix(A, f"{key}.A", cls, n, n, "states x states", binary)
    b = _matrix(B, f"{key}.B", cls, n, len(inputs), "states x inputs", binary)
    w = _matrix(E, f"{key}.E", cls, n, len(internal), "states x internal inputs", binary)
    c0 = _vector(e, f"{key}.e", cls, n, "one per state", binary)
    names = states + inputs + internal
    out = {"dynamics": {s: _affine_text(a[i] + b[i] + w[i], names, c0[i])
                        for i, s in enumerate(states)}}
    if C is not None:
        outputs = _names(outputs, f"{where}outputs", cls)
        c = _matrix(C, f"{key}.C", cls, len(outputs), n, "outputs x states", binary)
        d = _vector(h0, f"{key}.h0", cls, len(outputs), "one per output", binary)
        out["output_map"] = {y: _affine_text(c[i], states, d[i]) for i, y in enumerate(outputs)}
    elif h0 is not None:
        raise SpecError("h0 needs C", key=f"{key}.h0", cls=cls, fix="give C, or drop h0")
    return out


def expand(data, file=None):
    """Replace every class's ``matrices`` table by its expressions.

    Parameters
    ----------
    data : dict
        A network as read from TOML (left unchanged).
    file : str, optional
        The file it came from, for error messages.

    Returns
    -------
    dict
        The same network; classes with ``matrices`` get ``dynamics``
        (and ``output_map`` when ``C`` is given) instead.

    Raises
    ------
    SpecError
        For a bad matrix, or a class that gives both forms.
    """
    classes = data.get("classes") if isinstance(data, dict) else None
    if not isinstance(classes, dict) or not any(
            isinstance(c, dict) and "matrices" in c for c in classes.values()):
        return data
    try:
        return {**data, "classes": {n: _expand_class(n, c) for n, c in classes.items()}}
    except SpecError as err:
        raise err.in_file(file)


def _expand_class(name, raw):
    if not isinstance(raw, dict) or "matrices" not in raw:
        return raw
    key, m = f"classes.{name}.matrices", raw["matrices"]
    if not isinstance(m, dict) or not set(m) <= set(MATRIX_KEYS) or "A" not in m:
        extra = sorted(set(m) - set(MATRIX_KEYS)) if isinstance(m, dict) else None
        raise SpecError(f"matrices is a table with A and any of {list(MATRIX_KEYS[1:])}",
                        key=key, cls=name, value=extra[0] if extra else repr(m)[:60],
                        fix='e.g. matrices = { A = [["1/2"]], B = [["1"]] }')
    made = from_matrices(**m, states=raw.get("states"), inputs=raw.get("inputs", []),
                         internal=raw.get("internal", []), outputs=raw.get("outputs"),
                         cls=name, key=key)
    clash = sorted(set(made) & set(raw))
    if clash:
        drop = "C from matrices" if clash[0] == "output_map" else "matrices"
        raise SpecError(f"give either matrices or {clash[0]}, not both",
                        key=f"classes.{name}.{clash[0]}", cls=name,
                        fix=f"drop {clash[0]}, or drop {drop}")
    return {**{k: v for k, v in raw.items() if k != "matrices"}, **made}


def from_statespace(sys, inputs, internal=(), states=None, outputs=None):
    """Return a class's names and expressions from python-control.

    Parameters
    ----------
    sys : control.StateSpace
        Discrete time (``dt`` > 0 or True) with D = 0.
    inputs, internal : list of str
        The model's input labels that are external inputs and internal
        inputs; together exactly its inputs, and B's columns are split so.
    states, outputs : list of str, optional
        Names for the states and outputs (default: the model's labels).

    Returns
    -------
    dict
        ``states``, ``inputs``, ``internal``, ``outputs``, ``dynamics``
        and ``output_map``, for a class table; every float is its exact
        binary value.

    Raises
    ------
    SpecError
        For continuous time, a nonzero D, or inputs not split exactly.
    """
    import numpy as np

    if not sys.dt:
        raise SpecError("the model is in continuous time", value=repr(sys.dt),
                        fix="discretize it first, e.g. control.c2d(sys, Ts)")
    D = np.asarray(sys.D, float)
    if D.size and np.any(D != 0):
        i, j = (int(k) for k in np.argwhere(D != 0)[0])   # the first nonzero entry
        raise SpecError("D must be 0: y = h(x) depends on the state alone",
                        key=f"statespace.D[{i}][{j}]", value=repr(float(D[i][j])),
                        fix="move the feedthrough into the state")
    labels = list(sys.input_labels)
    if sorted(list(inputs) + list(internal)) != sorted(labels):
        raise SpecError("inputs and internal must split the model's inputs exactly",
                        value=labels, fix=f"name each of {labels} once")
    states = list(states or sys.state_labels)
    outputs = list(outputs or sys.output_labels)
    bad = [n for n in states + outputs + labels if not NAME.fullmatch(n)]
    if bad:   # python-control's default labels, x[0], are not names
        raise SpecError(f"label {bad[0]!r} is not a valid name", value=bad[0],
                        fix="name them: control.ss(..., states=['p', 'v'], inputs=['u', 'w'], "
                            "outputs=['y']), or pass states= and outputs= here")
    B = np.asarray(sys.B, float)

    def cols(names):
        return [[float(B[i][labels.index(n)]) for n in names] for i in range(B.shape[0])]
    A = [[float(x) for x in r] for r in np.asarray(sys.A, float)]
    C = [[float(x) for x in r] for r in np.asarray(sys.C, float)]
    made = from_matrices(A, cols(inputs), cols(internal), C, states=states, inputs=inputs,
                         internal=internal, outputs=outputs, key="statespace", binary=True)
    return {"states": states, "inputs": list(inputs), "internal": list(internal),
            "outputs": outputs, **made}

"""The Python API: the command line's stages as functions.

Each function is one stage of the pipeline, from one value to the next::

    network = load_spec("network.toml")
    d = design(network, "4/5", eta_x="1/10")
    envelope = sign(d.payload(), private_key)
    verdict = check_certificate(envelope, public_key_pem)
    controllers = synthesize(verdict)
    check_controller(verdict, "G1:3", controllers["G1.odd"])
    run = simulate(verdict, controllers, cells=20, steps=50)

Numbers are exact: a `Fraction`, an `int`, or a ``"p/q"`` or decimal
string (``"0.1"`` is 1/10). A float is refused, because the nearest
double to 0.1 is not 1/10 and a certificate must say what it proves.

Everything here is search: it may be wrong without harm.
`check_certificate` and `check_controller` are the trusted kernel's
verdicts (``certify.check``), and only they decide.
"""

from __future__ import annotations

from fractions import Fraction

from .check.errors import FormatError
from .check.network import node_name
from .errors import DesignError
from .check.rational import read_rational

__all__ = ["load_spec", "design", "optimize", "sign", "check_certificate",
           "synthesize", "check_controller", "simulate", "exact"]


def exact(value, name="value"):
    """Return a number as a `Fraction`, refusing floats.

    Parameters
    ----------
    value : Fraction, int or str
        ``"p/q"``, an integer, or a decimal string, read exactly.
    name : str
        The argument's name, for the error message.

    Returns
    -------
    Fraction

    Raises
    ------
    DesignError
        For a float, a bool, or text that is not an exact number.
    """
    if isinstance(value, float):
        raise DesignError("a float is not an exact number", key=name, value=repr(value),
                          fix=f'pass a Fraction or a string such as "{_hint(value)}"')
    if isinstance(value, Fraction):
        return value
    return read_rational(value, key=name, decimals=True, error=DesignError)


def _hint(value):
    try:
        return str(Fraction(str(value)).limit_denominator(10 ** 6))
    except (ValueError, OverflowError):
        return "4/5"


def _maybe(value, name):
    return None if value is None else exact(value, name)


def load_spec(path):
    """Load and validate a TOML network spec.

    Parameters
    ----------
    path : str or Path

    Returns
    -------
    certify.check.network.Network
    """
    from .spec import load_spec as _load
    return _load(path)


def design(network, precision, eta_x=None, eta_u=None, cells=None, method=None):
    """Design the parameters of a network by Algorithm 1.

    Parameters
    ----------
    network : Network
        From `load_spec`.
    precision : Fraction, int or str
        The desired precision ϖ > 0.
    eta_x, eta_u : Fraction, int or str, optional
        A state grid to check against (19), and the input quantization.
    cells : int, optional
        Design for the truncation to this many cells per sub-network.
    method : {"dense", "sparse"}, optional
        The dense (exact r(Γ_k)) or sparse (near-linear) small-gain
        search; by default sparse above ``SPARSE_ABOVE`` quotient nodes.

    Returns
    -------
    certify.parameters.algorithm1.Design
        With ``.payload()``, ``.params`` and ``.epsilon``.
    """
    from .parameters.algorithm1 import design as _design
    return _design(network, exact(precision, "precision"), _maybe(eta_x, "eta_x"),
                   _maybe(eta_u, "eta_u"), cells, method)


def optimize(network, objective, *, precision=None, eta_x=None, eta_u=None,
             cost="min-eta", cells=None):
    """Return the payload of the optimal class-uniform design.

    Parameters
    ----------
    network : Network
    objective : {"precision", "grid"}
        Minimize ϖ at a given grid, or maximize the grid at a given ϖ.
    precision, eta_x, eta_u : Fraction, int or str, optional
    cost : {"min-eta", "cells"}
        With ``"grid"``: maximize the smallest η^x, or minimize cells.
    cells : int, optional

    Returns
    -------
    dict
        The certificate payload, with its ``optimality`` section.
    """
    from .certificate import optimal
    return optimal(network, objective, precision=_maybe(precision, "precision"),
                   eta_x=_maybe(eta_x, "eta_x"), eta_u=_maybe(eta_u, "eta_u"),
                   cost=cost, cells=cells)


def sign(payload, private_key):
    """Sign a payload and return the certificate bytes.

    Parameters
    ----------
    payload : dict
        From ``Design.payload()`` or `optimize`.
    private_key : Ed25519PrivateKey, bytes or path
        A key object, its PEM (PKCS8) bytes, or the file `keygen` wrote.

    Returns
    -------
    bytes
        The DSSE envelope.
    """
    from .signing import sign_with
    return sign_with(payload, private_key)


def check_certificate(envelope_bytes, public_key_pem):
    """Check a certificate with the trusted kernel.

    Parameters
    ----------
    envelope_bytes : bytes
    public_key_pem : bytes

    Returns
    -------
    certify.check.verify.Verdict
        With ``.valid`` and ``.obligations``.
    """
    from .check.verify import check_certificate as _check
    return _check(envelope_bytes, public_key_pem)


def _verified(verdict):
    if not getattr(verdict, "valid", False):
        raise DesignError("the certificate does not verify", value=getattr(verdict, "problems", None),
                          fix="pass the Verdict of a VALID certificate (check_certificate)")
    return verdict.network


def _node(network, quotient, ref):
    """Return the quotient node of a node name or a cell reference."""
    return ref if ref in quotient.nodes else node_name(network.node_key(ref))


def synthesize(verdict, nodes=None):
    """Synthesize the maximally permissive safety controllers.

    Parameters
    ----------
    verdict : Verdict
        Of a VALID certificate; its grid and network are used.
    nodes : iterable of str, optional
        Quotient nodes or cells (``"G1:3"``); all nodes by default.

    Returns
    -------
    dict
        Quotient node -> `certify.synthesis.safety.LocalController`.
    """
    from .synthesis.payload import controller_for
    network = _verified(verdict)
    quotient = network.quotient()
    wanted = sorted(quotient.nodes) if nodes is None else [_node(network, quotient, n)
                                                          for n in nodes]
    return {n: controller_for(quotient, n, verdict.payload, verdict.payload_sha256)[1]
            for n in wanted}


def check_controller(verdict, node_or_cell, controller):
    """Check a controller exactly against a certificate.

    Parameters
    ----------
    verdict : Verdict
        Of a VALID certificate.
    node_or_cell : str
        A quotient node (``"G1.odd"``) or a cell (``"G1:3"``).
    controller : bytes, Controller or LocalController
        A controller file's bytes (certify JSON or SCOTS v0.2), or parsed.

    Returns
    -------
    certify.check.controller.ControllerVerdict
        With ``.safe`` and ``.offence``.
    """
    from .check.controller import Controller, check_controller as _check, read_controller
    network = _verified(verdict)
    node = _node(network, network.quotient(), node_or_cell)
    if isinstance(controller, (bytes, bytearray)):
        controller = read_controller(bytes(controller))
    elif not isinstance(controller, Controller):
        to_check = getattr(controller, "to_check", None)
        if to_check is None:
            raise FormatError("not a controller", value=type(controller).__name__,
                              fix="pass the file's bytes, or a controller from synthesize")
        controller = to_check()
    from .synthesis.payload import node_parameters
    return _check(network, node, node_parameters(verdict), controller)


def simulate(verdict, controllers, cells=20, steps=100, seed=0):
    """Simulate the closed loop of a truncation.

    Parameters
    ----------
    verdict : Verdict
        Of a VALID certificate.
    controllers : dict
        Quotient node -> LocalController, e.g. from `synthesize`.
    cells, steps, seed : int

    Returns
    -------
    certify.simulation.Run
        With ``.violations`` and the trajectories.
    """
    from .simulation import simulate as _simulate
    return _simulate(_verified(verdict), controllers, cells, steps, seed)


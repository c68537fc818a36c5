"""What synthesis reads from a certificate: its payload and grids.

The certificate is read, not verified (``certify check`` and
``certify check-controller`` decide); synthesis only needs each quotient
node's η^x and η^u, and the payload's hash to record in the controllers.
"""

from __future__ import annotations

from ..check.errors import FormatError
from ..errors import DesignError
from ..check.rational import read_rational
from ..rationals import write_rational

__all__ = ["read_payload", "node_grid", "controller_for", "MAX_CERT_BYTES"]

MAX_CERT_BYTES = 16 << 20


def read_payload(path):
    """Return (payload, payload_sha256) of a certificate, unverified."""
    from ..check import envelope
    from ..check.verify import read_file

    env = envelope.read_envelope(read_file(path, MAX_CERT_BYTES))
    payload = envelope.read_json(env.payload, "payload")
    if not isinstance(payload, dict) or not isinstance(payload.get("parameters"), dict) \
            or "network" not in payload:
        raise FormatError("the payload has no parameters or network", file=str(path))
    return payload, envelope.sha256_hex(env.payload)


def node_parameters(verdict):
    """Return every node's parameters as the payload writes them.

    The payload lists the nodes outside tables; the nodes of a node table
    have theirs in the signed parameters table, which the check read
    (``verdict.parameters``). Both come back in the payload's form.
    """
    table = dict(verdict.payload["parameters"])
    if verdict.parameters is None:
        return table

    def text(v):
        return {k: text(x) for k, x in v.items()} if isinstance(v, dict) else write_rational(v)
    for node, entry in verdict.parameters.nodes.items():
        if node not in table:
            table[node] = text(entry)
    return table


def node_grid(payload, node):
    """Return (η^x, η^u) of a quotient node as the payload gives them."""
    entry = payload["parameters"].get(node)
    if not isinstance(entry, dict):
        raise DesignError(f"the certificate has no parameters for {node}", key="parameters",
                          value=node)
    return (read_rational(entry["eta_x"], key=f"parameters.{node}.eta_x"),
            read_rational(entry.get("eta_u", 0), key=f"parameters.{node}.eta_u"))


def controller_for(quotient, node, payload, sha, eta_x=None):
    """Synthesize the controller of one node at the certificate's grid.

    Parameters
    ----------
    quotient : certify.check.network.Quotient
    node : str
        A quotient node.
    payload : dict
        From `read_payload` (or a verdict).
    sha : str
        The payload's sha256, recorded in the controller.
    eta_x : Fraction, optional
        A state grid in place of the certificate's (e.g. SCOTS's doubles).

    Returns
    -------
    (LocalModel, LocalController)
    """
    from .abstraction import abstract
    from .safety import synthesize_safety

    grid_x, eta_u = node_grid(payload, node)
    model = abstract(quotient, node, grid_x if eta_x is None else eta_x, eta_u)
    return model, synthesize_safety(model, sha)

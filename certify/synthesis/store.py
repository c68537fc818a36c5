"""The controller store: a directory of controller files and a manifest.

``certify synthesize --out DIR`` writes one ``certify-controller/1`` file
per distinct synthesis problem (nodes with equal class, parameters and
in-neighbours share one, `certify.synthesis.distributed`) and, last,
``DIR/manifest.json``::

    {"format": "certify-store/1",
     "payload_sha256": "<sha256 of the certificate payload>",
     "files": {"G1.odd.json": {"sha256": "<hex>", "signature": "<hex>",
                               "node": "G1.odd"}},
     "nodes": {"G1.odd": {"file": "G1.odd.json", "sha256": "<hex>",
                          "parameters_sha256": "<hex>"},
               "G2.odd": {"file": "G1.odd.json", "sha256": "<hex>",
                          "parameters_sha256": "<hex>"}},
     "failed": {}}

A file's ``node`` is the node it was synthesized and checked for; the
manifest says which other nodes it serves, and readers check it (with the
kernel, exactly) for each of them. ``parameters_sha256`` is the hash of the
node's entry in the certificate's per-node parameters, so a store is
tied to the certificate it was made for. ``failed`` names every node whose
task failed, with the reason: a store never drops a node silently.

Why a directory with a manifest (docs/controllers.md): every controller
stays a plain file that ``check-controller``, ``export`` and other tools
read alone, each with its byte limit; the manifest is one JSON file read
by the standard library; files are written atomically (a temporary file
renamed) and the manifest last, so a store with a manifest is complete;
it needs no dependency and copies with ``cp -r``, ``rsync`` or ``tar``.
A directory without a manifest (certify before the store) is read as
before: every ``*.json`` names its node inside.
"""

from __future__ import annotations

import hashlib
import json
import os
import re
from dataclasses import dataclass
from pathlib import Path

from ..check.errors import FormatError

__all__ = ["FORMAT", "MANIFEST", "MAX_MANIFEST_BYTES", "MAX_NODES", "Store", "Entry",
           "parameters_sha256", "write_file", "write_manifest", "read_store", "entries",
           "read_entry"]

FORMAT = "certify-store/1"
MANIFEST = "manifest.json"
MAX_MANIFEST_BYTES = 512 << 20    # about 2 * 10^6 nodes
MAX_NODES = 2_000_000
_FILE = re.compile(r"[A-Za-z0-9_][A-Za-z0-9_.\-]{0,199}\.json")
_HEX = re.compile(r"[0-9a-f]{64}")


@dataclass(frozen=True)
class Entry:
    """One node of a store: the controller file that serves it."""

    node: object          # the quotient node (None: read it from the file)
    path: Path
    sha256: object = None  # the file's sha256 (None in a directory without manifest)


@dataclass(frozen=True)
class Store:
    """A store's manifest, read and validated."""

    directory: Path
    payload_sha256: str
    files: dict           # file name -> {"sha256", "signature", "node"}
    nodes: dict           # node -> {"file", "sha256", "parameters_sha256"}
    failed: dict          # node -> reason


def parameters_sha256(entry):
    """Return the sha256 of a node's parameters (canonical JSON)."""
    text = json.dumps(entry, sort_keys=True, separators=(",", ":"), ensure_ascii=True)
    return hashlib.sha256(text.encode()).hexdigest()


def write_file(directory, name, data):
    """Write bytes atomically into the store; return their sha256."""
    if not _FILE.fullmatch(name):
        raise FormatError("not a portable controller file name", value=name[:60])
    path = Path(directory) / name
    tmp = path.with_name(f".{name}.tmp")
    tmp.write_bytes(data)
    os.replace(tmp, path)
    return hashlib.sha256(data).hexdigest()


def write_manifest(directory, payload_sha256, files, nodes, failed):
    """Write the manifest (last: a store with a manifest is complete).

    Parameters
    ----------
    directory : str or Path
    payload_sha256 : str
    files : dict
        File name -> {"sha256", "signature", "node"}.
    nodes : dict
        Node -> {"file", "parameters_sha256"}; the file's sha256 is added.
    failed : dict
        Node -> reason.
    """
    nodes = {n: {"file": v["file"], "sha256": files[v["file"]]["sha256"],
                 "parameters_sha256": v["parameters_sha256"]} for n, v in sorted(nodes.items())}
    data = {"format": FORMAT, "payload_sha256": payload_sha256,
            "files": dict(sorted(files.items())), "nodes": nodes,
            "failed": dict(sorted(failed.items()))}
    write_file(directory, MANIFEST, (json.dumps(data, indent=0) + "\n").encode())


def _refuse(directory, message, key=None, value=None):
    raise FormatError(message, file=str(Path(directory) / MANIFEST), key=key, value=value,
                      fix="pass a directory written by certify synthesize --out, "
                      "or synthesize it again")


def read_store(directory):
    """Read and validate a store's manifest; None if it has none.

    Raises
    ------
    FormatError
        Naming the manifest and the key that is wrong.
    """
    from ..check.verify import read_file

    directory = Path(directory)
    if not (directory / MANIFEST).exists():
        return None
    from ..check.envelope import read_json

    raw = read_file(directory / MANIFEST, MAX_MANIFEST_BYTES)
    try:     # bounded depth and numbers, no duplicate keys: a store may come from a stranger
        data = read_json(raw, "manifest", MAX_MANIFEST_BYTES)
    except FormatError as err:
        _refuse(directory, err.render())
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        _refuse(directory, f"not a {FORMAT} manifest", key="format",   # as the kernel's
                value=repr(data.get("format") if isinstance(data, dict) else data))
    need = ("format", "payload_sha256", "files", "nodes", "failed")
    extra, missing = sorted(set(data) - set(need)), [k for k in need if k not in data]
    if extra or missing:
        _refuse(directory, ("unknown key" if extra else "missing key") + " (a manifest has "
                "exactly format, payload_sha256, files, nodes and failed)",
                key=str(extra[0])[:40] if extra else missing[0])
    if not isinstance(data["payload_sha256"], str):
        _refuse(directory, "expected a string", key="payload_sha256")
    files, nodes, failed = data["files"], data["nodes"], data["failed"]
    if not all(isinstance(x, dict) for x in (files, nodes, failed)) or \
            len(nodes) + len(failed) > MAX_NODES:
        _refuse(directory, f"files, nodes and failed are objects, at most {MAX_NODES} nodes")
    for name, f in files.items():
        if not _FILE.fullmatch(name) or name == MANIFEST:
            _refuse(directory, "not a controller file name", key="files", value=repr(name))
        if not isinstance(f, dict) or not isinstance(f.get("sha256"), str) or \
                not _HEX.fullmatch(f["sha256"]):
            _refuse(directory, "a file needs its sha256 (64 hex digits)", key=f"files.{name}")
    for node, n in nodes.items():
        if not isinstance(n, dict) or n.get("file") not in files:
            _refuse(directory, "a node names a file the manifest does not list",
                    key=f"nodes.{node}", value=repr(n.get("file") if isinstance(n, dict) else n))
        if n.get("sha256") != files[n["file"]]["sha256"]:
            _refuse(directory, "the node's sha256 is not that of its file", value=n["file"],
                    key=f"nodes.{node}.sha256")
    if not all(isinstance(v, str) for v in failed.values()):
        _refuse(directory, "a failed node needs its reason", key="failed")
    return Store(directory, data["payload_sha256"], files, nodes, failed)


def entries(directory, most):
    """Return the store's `Entry` per node, or per file without a manifest.

    Parameters
    ----------
    directory : str or Path
    most : int
        The most ``*.json`` files of a directory without a manifest.

    Returns
    -------
    (list of Entry, Store or None)
    """
    directory = Path(directory)
    store = read_store(directory)
    if store is None:
        files = sorted(directory.glob("*.json"))[:most + 1]
        if len(files) > most:
            raise FormatError(f"more than {most} controller files and no {MANIFEST}",
                              file=str(directory))
        return [Entry(None, p) for p in files], None
    return [Entry(node, directory / n["file"], store.files[n["file"]]["sha256"])
            for node, n in store.nodes.items()], store


def read_entry(entry, limit):
    """Return an entry's file bytes, refusing a hash that does not match."""
    from ..check.verify import read_file

    data = read_file(entry.path, limit)
    if entry.sha256 is not None and hashlib.sha256(data).hexdigest() != entry.sha256:
        raise FormatError(f"the file's sha256 is not the one {MANIFEST} lists for the node",
                          file=str(entry.path), key=f"nodes.{entry.node}.sha256",
                          fix="synthesize the store again; a controller file was changed")
    return data

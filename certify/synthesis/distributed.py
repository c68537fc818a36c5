"""Synthesis and exact controller checks as tasks on Dask.

`plan` turns a certificate's quotient into tasks, one per distinct
synthesis problem: nodes with identical class, parameters and
in-neighbour sets are synthesized once. Two nodes have the same problem
when they agree on every field of the node but its name (class, safe set,
and any per-node parameters), on η^x and η^u, and, per internal-input
slot, on the set of what their in-neighbours contribute (each
in-neighbour's class and safe set, which fix the internal-input box). A
task carries its own small quotient (the node, its in-neighbours and its
in-edges), so a worker needs nothing else and the kernel's check on it
is the check on the whole network.

`solve` runs on a worker: it synthesizes a batch of tasks in one
vectorized call (`certify.synthesis.safety.synthesize_design`), writes each
controller's file bytes, reads them back with the kernel's reader and
checks them exactly (`certify.check.controller.check_controller`). An
error is caught per node and returned as that node's result.

`run_tasks` submits batches to a `distributed.Client` (or runs them in
this process): Dask reschedules the batch of a worker that dies (its
nanny starts a new one), a batch that raises is retried, and every node
still failing is retried alone once and then reported by name, never
dropped. `cluster` opens the client: an explicit scheduler address, or an
embedded ``LocalCluster`` with one single-threaded worker process per
core.
"""

from __future__ import annotations

import hashlib
import logging
import math
import os
from contextlib import contextmanager
from dataclasses import dataclass, fields

from ..check.errors import CertifyError
from ..errors import DesignError
from ..check.network import Quotient

__all__ = ["Task", "Result", "plan", "solve", "run_tasks", "cluster", "chunk_size",
           "MAX_CHUNK"]

MAX_CHUNK = 256     # tasks per batch: large enough to amortize numpy and Dask overheads
_IDENTITY = {"name", "key"}   # a node's fields that name it, not its problem


@dataclass(frozen=True)
class Task:
    """One synthesis problem and the nodes whose controller it is.

    Attributes
    ----------
    signature : str
        sha256 hex of the problem (`plan`).
    node : str
        The node it is synthesized and checked for (the first member).
    members : tuple of str
        Every node it serves, sorted.
    quotient : Quotient
        The node, its in-neighbours and its in-edges.
    parameters : dict
        ``{node: the certificate's per-node parameters}``.
    eta : tuple
        (η^x, η^u).
    """

    signature: str
    node: str
    members: tuple
    quotient: Quotient
    parameters: dict
    eta: tuple


@dataclass(frozen=True)
class Result:
    """A task's outcome: the checked controller file, or the error."""

    signature: str
    node: str
    data: bytes = None
    sha256: str = None
    cells: int = 0
    winning: int = 0
    multi: int = 0
    pairs: int = 0
    error: str = None


def _problem(node, cache):
    """Return a node's fields but its name as text (cached per class)."""
    key = id(node.cls)
    if key not in cache:
        cache[key] = (node.cls, repr(node.cls))   # keep the class: ids stay unique
    return repr(tuple(cache[key][1] if f.name == "cls" else repr(getattr(node, f.name))
                      for f in fields(node) if f.name not in _IDENTITY))


def plan(quotient, parameters, grids, progress=False):
    """Return the tasks of a design: one per distinct synthesis problem.

    Parameters
    ----------
    quotient : Quotient
    parameters : dict
        The certificate's per-node parameters (node -> dict).
    grids : dict
        Node -> (η^x, η^u); every node listed gets a controller.
    progress : bool
        Draw a progress bar.

    Returns
    -------
    list of Task
        Sorted by their first member.
    """
    from ..progress import bar

    incoming = {}
    for e in quotient.edges:
        incoming.setdefault(e.target, []).append(e)
    cache, problems, groups = {}, {}, {}
    for name in bar(sorted(grids), desc="plan", unit="node", quiet=not progress):
        slots = {}
        for e in incoming.get(name, ()):
            if e.source not in problems:
                problems[e.source] = _problem(quotient.nodes[e.source], cache)
            slots.setdefault(e.slot, set()).add(problems[e.source])
        if name not in problems:
            problems[name] = _problem(quotient.nodes[name], cache)
        eta_x, eta_u = grids[name]
        text = repr((problems[name], str(eta_x), str(eta_u),
                     sorted((k, sorted(v)) for k, v in slots.items())))
        groups.setdefault(hashlib.sha256(text.encode()).hexdigest(), []).append(name)
    tasks = []
    for signature, names in groups.items():
        rep = names[0]
        edges = tuple(incoming.get(rep, ()))
        nodes = {rep: quotient.nodes[rep]}
        nodes.update((e.source, quotient.nodes[e.source]) for e in edges)
        tasks.append(Task(signature, rep, tuple(names), Quotient(nodes, edges),
                          {rep: parameters[rep]}, grids[rep]))
    return sorted(tasks, key=lambda t: t.node)


def _checked(task, ctrl):
    """Return the file bytes of a controller, read back and checked exactly."""
    from ..check.controller import check_controller, read_controller
    from .controller_file import certify_text, file_name

    cls = task.quotient.nodes[task.node].cls
    data = certify_text(ctrl, cls.states, cls.inputs).encode()
    verdict = check_controller(None, task.node, task.parameters,
                               read_controller(data, file_name(task.node)), task.quotient)
    if not verdict.safe:
        return Result(task.signature, task.node, error="internal error: the controller fails "
                      f"the exact check: {verdict.offence.message}")
    return Result(task.signature, task.node, data, hashlib.sha256(data).hexdigest(),
                  ctrl.grid.size, verdict.cells, int((ctrl.allowed.sum(axis=1) > 1).sum()),
                  verdict.pairs)


def _reason(err):
    return f"{type(err).__name__}: {str(err)[:300]}"


def solve(tasks, payload_sha256):
    """Synthesize and check a batch of tasks; return one Result each.

    Runs on a Dask worker (or in this process). The batch is synthesized
    in one vectorized call; if that fails, each task alone, so that an
    error is reported for the node that raised it.
    """
    from .safety import synthesize_design

    try:
        nodes, edges = {}, []
        for t in tasks:
            nodes.update(t.quotient.nodes)
            edges.extend(t.quotient.edges)
        ctrls = synthesize_design(Quotient(nodes, tuple(edges)),
                                  {t.node: t.eta for t in tasks}, payload_sha256)
    except Exception:   # noqa: BLE001 -- pinned to its node below
        ctrls = None
    out = []
    for t in tasks:
        try:
            ctrl = ctrls[t.node] if ctrls is not None else synthesize_design(
                t.quotient, {t.node: t.eta}, payload_sha256)[t.node]
            out.append(_checked(t, ctrl))
        except Exception as err:   # noqa: BLE001 -- reported by node, never dropped
            out.append(Result(t.signature, t.node, error=_reason(err)))
    return out


def chunk_size(tasks, workers):
    """Return the tasks per batch: four batches per worker, at most `MAX_CHUNK`."""
    return max(1, min(MAX_CHUNK, math.ceil(len(tasks) / (4 * max(1, workers)))))


def _workers(client):
    if client is None:
        return 1
    return max(1, sum(w.get("nthreads", 1) for w in client.scheduler_info()["workers"].values()))


def _batches(tasks, size):
    return [tasks[i:i + size] for i in range(0, len(tasks), size)]


def _run(batches, payload_sha256, client, solver, retries, progress, total, desc):
    """Yield the Results of batches, as they complete."""
    from ..progress import bar

    with bar(total=total, desc=desc, unit="node", quiet=not progress) as shown:
        if client is None:
            for batch in batches:
                try:
                    results = solver(batch, payload_sha256)
                except Exception as err:   # noqa: BLE001 -- reported by node
                    results = [Result(t.signature, t.node, error=_reason(err)) for t in batch]
                shown.update(sum(len(t.members) for t in batch))
                yield from results
            return
        from distributed import as_completed

        futures = {client.submit(solver, b, payload_sha256, retries=retries, pure=False): b
                   for b in batches}
        for fut in as_completed(list(futures)):
            batch = futures.pop(fut)
            try:
                results = fut.result()
            except Exception as err:   # noqa: BLE001 -- e.g. KilledWorker: by node
                results = [Result(t.signature, t.node, error=_reason(err)) for t in batch]
            fut.release()
            shown.update(sum(len(t.members) for t in batch))
            yield from results


def run_tasks(tasks, payload_sha256, client=None, *, solver=solve, retries=1,
              progress=False, size=None):
    """Yield one Result per task: synthesized, checked, or failed.

    Parameters
    ----------
    tasks : list of Task
    payload_sha256 : str
        Recorded in every controller.
    client : distributed.Client, optional
        None runs the batches in this process.
    solver : callable
        ``solver(batch, payload_sha256) -> list of Result`` (`solve`).
    retries : int
        Dask's retries of a batch that raises.
    progress : bool
    size : int, optional
        Tasks per batch (default `chunk_size`).

    Yields
    ------
    Result
        Every task once; a task that failed in its batch is retried alone
        once before its failure is yielded.
    """
    by_sig = {t.signature: t for t in tasks}
    size = size or chunk_size(tasks, _workers(client))
    again = []
    for r in _run(_batches(tasks, size), payload_sha256, client, solver, retries, progress,
                  sum(len(t.members) for t in tasks), "synthesize + check"):
        if r.error is None:
            yield r
        else:
            again.append(by_sig[r.signature])
    if again:
        yield from _run(_batches(again, 1), payload_sha256, client, solver, retries, progress,
                        sum(len(t.members) for t in again), "retry")


def _cores():
    """Return the cores this process may run on (its affinity, else all)."""
    if hasattr(os, "sched_getaffinity"):
        return max(1, len(os.sched_getaffinity(0)))
    return os.cpu_count() or 1


PROBE_SECONDS = 3   # a scheduler that does not answer a TCP connect in this long is down


def _unreachable(address, why):
    return CertifyError(f"cannot reach the Dask scheduler at {address}: {why}",
                        key="--scheduler", value=address,
                        fix="check the address (tcp://HOST:PORT, default port 8786), start a "
                        "scheduler there (dask scheduler; then dask worker ADDRESS), or omit "
                        "--scheduler for a local cluster (--workers 0: this process)")


def _reachable(address, seconds):
    """Refuse within `seconds` a scheduler whose TCP port does not answer.

    Dask's own connect retries until its timeout (30 s) and then fails
    with a generic error; a TCP connect fails at once on a refused port
    and within `seconds` on an unroutable host. Other schemes (inproc,
    ucx) are left to Dask.
    """
    import socket
    from urllib.parse import urlsplit

    scheme, sep, _ = address.partition("://")
    if sep and scheme not in ("tcp", "tls"):
        return
    try:
        parts = urlsplit(address if sep else f"tcp://{address}")
        host, port = parts.hostname, parts.port or 8786
    except ValueError as err:
        raise _unreachable(address, f"not an address ({err})") from None
    if not host:
        raise _unreachable(address, "no host in the address")
    try:
        socket.create_connection((host, port), timeout=seconds).close()
    except socket.timeout:
        raise _unreachable(address, f"no answer from {host}:{port} within {seconds:g} s") \
            from None
    except OSError as err:
        raise _unreachable(address, f"{host}:{port}: {err.strerror or err}") from None


@contextmanager
def cluster(scheduler=None, workers=None, memory_limit="auto", timeout=30):
    """Yield a Dask client, or None for this process (``workers == 0``).

    Parameters
    ----------
    scheduler : str, optional
        A running scheduler's address, e.g. ``tcp://10.0.0.5:8786``.
    workers : int, optional
        Worker processes of the embedded ``LocalCluster`` (default: one
        per core); 0 runs everything in this process.
    memory_limit : str or int
        Per worker of the embedded cluster.
    timeout : float
        Seconds to wait for the scheduler.
    """
    if scheduler is None and workers == 0:
        yield None
        return
    try:
        from distributed import Client, LocalCluster
    except ImportError:
        raise DesignError("dask.distributed is not installed", key="--scheduler",
                          fix="pip install 'certify[dask]', or pass --workers 0 to "
                          "synthesize in this process") from None
    if scheduler is not None:
        _reachable(scheduler, min(PROBE_SECONDS, timeout))
        try:
            client = Client(scheduler, timeout=timeout)
        except (OSError, TimeoutError, ValueError) as err:
            raise _unreachable(scheduler, str(err)[:200]) from None
        with client:
            yield client
        return
    n = workers or _cores()
    with LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                      dashboard_address=None, memory_limit=memory_limit,
                      silence_logs=logging.ERROR) as local, Client(local) as client:
        yield client

"""The design's self-check beside its search, on several cores.

``certify design`` never signs what ``certify check`` would refuse: it
runs the kernel's check (`certify.check.verify.check_payload`) on the
payload it is about to sign. On a network of CSV tables that check costs
more than the search, and its first part needs nothing the search
finds: reading the tables and folding the network need only the spec.
So a design whose spec has tables runs in three kinds of process:

- the search loads the spec, sends the network it embeds, designs,
  writes the parameters table and sends the payload;
- the check reads that network with the kernel meanwhile. Once the
  payload comes it forks into ``jobs`` parts, and each discharges one
  slice of the nodes (``part`` of `check_payload`: the parts hold iff
  the whole does);
- the caller waits for both, then signs. It holds no network, and the
  search has ended (its memory freed) before the check forks.

The search and the check are forked at the start of the design, when
the command has read nothing and started no thread; the parts are forked
from the check, so they share the network it read. A process that fails
sends its `CertifyError`; one that dies is reported with its exit code.
"""

from __future__ import annotations

import gc
import multiprocessing
import os
import tomllib
from pathlib import Path

from .check.errors import CertifyError
from .errors import DesignError

__all__ = ["wanted", "design"]

MAX_JOBS = 4   # each part reads the whole parameters table: memory grows with the parts


def wanted(args):
    """Return how many processes check the design of `args` (1: in this one).

    Parameters
    ----------
    args : argparse.Namespace
        ``certify design``'s options: ``spec`` and ``jobs`` (None: the
        machine's cores, at most `MAX_JOBS`).

    Returns
    -------
    int
        1 unless the spec's TOML has a ``[tables]`` section; a spec that
        cannot be read gets 1, and the design says what is wrong with it.
    """
    jobs = args.jobs if getattr(args, "jobs", None) else min(os.cpu_count() or 1, MAX_JOBS)
    if jobs < 2:
        return 1
    from .check.verify import read_file
    from .spec import MAX_SPEC_BYTES

    try:
        data = tomllib.loads(read_file(Path(args.spec), MAX_SPEC_BYTES, error=CertifyError)
                            .decode("utf-8"), parse_float=str)
    except (CertifyError, UnicodeDecodeError, tomllib.TOMLDecodeError, RecursionError,
            ValueError):
        return 1
    return jobs if isinstance(data.get("tables"), dict) else 1


def design(args, out, jobs):
    """Design in a search process, checking in `jobs` others meanwhile.

    Parameters
    ----------
    args : argparse.Namespace
        ``certify design``'s options.
    out : Path
        Where the certificate goes: the parameters table is written
        beside it, as ``<stem>.parameters.csv``.
    jobs : int
        The parts of the check, at least 2.

    Returns
    -------
    (dict, tuple of Obligation, tuple of str, bool)
        The payload; the obligations of all parts that do not hold, in
        the kernel's listing order; the problems that are not
        obligations; and whether the check used the network it read
        ahead (False: it read it again from the payload).

    Raises
    ------
    CertifyError
        What the search or the check raised.
    DesignError
        If a process ended without a result.
    """
    ctx = multiprocessing.get_context("fork")
    (search_end, search_far), (check_end, check_far) = ctx.Pipe(), ctx.Pipe()
    data = Path(args.spec).parent
    procs = [ctx.Process(target=_search, args=(args, out, search_far), name="certify-search"),
             ctx.Process(target=_check, args=(data, out.parent, jobs, check_far),
                         name="certify-check")]
    try:
        for p, far in zip(procs, (search_far, check_far)):
            p.start()
            far.close()
        kind, value = _receive(search_end, procs[0], "search")
        if kind == "network":
            _send(check_end, ("network", value), procs[1])
            kind, value = _receive(search_end, procs[0], "search")
        _send(check_end, ("payload", value), procs[1])
        _, bad, problems, ahead = _receive(check_end, procs[1], "check")
        return value, bad, problems, ahead
    finally:
        for p in procs:
            if p.is_alive():
                p.terminate()
            p.join()


def _receive(conn, proc, what):
    """Return a process's next message; raise what it sent, or that it died."""
    try:
        message = conn.recv()
    except EOFError:
        raise _died(proc, what) from None
    if message[0] == "error":
        raise message[1]
    return message


def _send(conn, message, proc):
    """Send the check process a message; if it has died, say so (not a broken pipe)."""
    try:
        conn.send(message)
    except OSError:   # BrokenPipeError, ConnectionResetError
        raise _died(proc, "check") from None


def _died(proc, what):
    proc.join()
    return DesignError(f"the design's {what} process ended without a result (exit code "
                       f"{proc.exitcode})", key="--jobs",
                       fix="if it ran out of memory, --jobs 1 checks in one process")


def _search(args, out, conn):
    """The search process: the network first, then the payload."""
    gc.disable()   # as the design in one process
    try:
        from .commands.design import build_tabled
        from .spec import normalize

        payload, _ = build_tabled(args, out, lambda net: conn.send(("network", normalize(net))))
        conn.send(("payload", payload))
    except CertifyError as err:
        conn.send(("error", err))


def _check(data, beside, jobs, conn):
    """The check process: read the network ahead, then discharge in `jobs` parts."""
    gc.disable()   # as the kernel's check
    try:
        from .check.network import load_network

        kind, value = conn.recv()
        read = None
        if kind == "network":
            try:
                network = load_network(value, base=data, signed=True)
                quotient = network.quotient()
                quotient.sccs, quotient.in_neighbours()   # kept: the parts share them
                read = (value, data, network, quotient)
            except Exception:   # the check reads it again from the payload, and says why
                pass
            kind, value = conn.recv()
        fork = multiprocessing.get_context("fork")
        parts = []
        for k in range(1, jobs):   # daemons: ended with this process
            near, far = fork.Pipe(duplex=False)
            kid = fork.Process(target=_part, args=(value, data, beside, read, (k, jobs), far),
                               daemon=True)
            kid.start()
            far.close()
            parts.append((near, kid))
        try:
            results = [_discharge(value, data, beside, read, (0, jobs))]
            results += [_receive(near, kid, "check")[1] for near, kid in parts]
        finally:
            for _, kid in parts:   # after a failure, the others need not finish
                if kid.is_alive():
                    kid.terminate()
                kid.join()
        conn.send(("verdict", *_merge(results)))
    except CertifyError as err:
        conn.send(("error", err))


def _part(payload, data, beside, read, part, conn):
    try:
        conn.send(("part", _discharge(payload, data, beside, read, part)))
    except CertifyError as err:
        conn.send(("error", err))


def _discharge(payload, data, beside, read, part):
    """Return one part's obligations that do not hold, its problems, and if it read ahead."""
    from .check.verify import check_payload

    obs, problems = check_payload(payload, data, beside, read, part)
    ahead = read is not None and read[:2] == (payload["network"], data)
    return [o for o in obs if o.holds is not True], problems, ahead


def _merge(results):
    """Return the parts' failures in the kernel's listing order, their problems, and `ahead`."""
    from .check.obligations import _listing

    bad = _listing((o for r in results for o in r[0]), True, None)   # the kernel's sort
    problems = tuple(dict.fromkeys(p for r in results for p in r[1]))
    return tuple(bad), problems, all(r[2] for r in results)

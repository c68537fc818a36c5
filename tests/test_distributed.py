"""Synthesis on Dask and the controller store (issue 14, item 5).

A real ``LocalCluster`` of two worker processes runs the case study; one
test kills a worker in the middle of a run, another makes a task fail.
"""

import hashlib
import json
import os
import shutil
from fractions import Fraction
from pathlib import Path

import pytest
from hypothesis import example, given
from hypothesis import strategies as st

from certify.check.controller import internal_box
from certify.check.errors import CertifyError, FormatError
from certify.errors import DesignError
from certify.cli import main
from certify.spec import load_spec
from certify.synthesis import distributed
from certify.synthesis.distributed import Result, cluster, plan, run_tasks, solve
from certify.synthesis.payload import node_grid, read_payload
from certify.synthesis.store import read_entry, read_store, entries
from tests.helpers import fields, run_error

ROOT = Path(__file__).parent.parent
CASE = ROOT / "examples" / "road_traffic" / "network.toml"
CERT = ROOT / "tests" / "data" / "certificates" / "good.cert"
PUB = ROOT / "tests" / "data" / "certificates" / "signer.pub"


@pytest.fixture(scope="module")
def case():
    quotient = load_spec(CASE).quotient()
    payload, sha = read_payload(CERT)
    table = payload["parameters"]
    grids = {n: node_grid(payload, n) for n in sorted(table) if n in quotient.nodes}
    return quotient, table, grids, sha


@pytest.fixture(scope="module")
def client():
    """A LocalCluster of 2 worker processes, or a skip that says why not."""
    pytest.importorskip("distributed", reason="dask.distributed is not installed")
    from distributed import Client, LocalCluster

    try:
        local = LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                             memory_limit="600MB", dashboard_address=None,
                             silence_logs=50)
    except Exception as err:   # noqa: BLE001 -- say why, then skip
        print(f"dask cannot start a LocalCluster here: {err!r}")
        pytest.skip(f"dask cannot start a LocalCluster here: {err!r}")
    with local, Client(local) as c:
        c.wait_for_workers(2, timeout=60)
        yield c


# -- the plan: one task per distinct problem -----------------------------------

def test_the_case_study_has_nine_distinct_problems_for_sixteen_nodes(case):
    quotient, table, grids, _ = case
    tasks = plan(quotient, table, grids)
    members = {t.node: t.members for t in tasks}
    # G2 repeats G1 (same classes, safe sets, in-neighbours' classes and safe sets);
    # G4 repeats G3 but for G3:2, whose in-neighbour G2:1 has another safe set.
    assert members == {
        "G1.even": ("G1.even", "G2.even"), "G1.odd": ("G1.odd", "G2.odd"),
        "G1:1": ("G1:1", "G2:1"), "G1:2": ("G1:2", "G2:2"), "G1:4": ("G1:4", "G2:4"),
        "G3.even": ("G3.even", "G4.even"), "G3.odd": ("G3.odd", "G4.odd"),
        "G3:2": ("G3:2",), "G4:2": ("G4:2",)}


def test_nodes_sharing_a_task_have_the_same_problem(case):
    quotient, table, grids, _ = case
    for t in plan(quotient, table, grids):
        rep = quotient.nodes[t.node]
        for m in t.members:
            node = quotient.nodes[m]
            assert (node.cls, node.safe_set, grids[m]) == (rep.cls, rep.safe_set, grids[t.node])
            # The kernel's internal-input box, on the whole quotient and on the task's own.
            assert internal_box(quotient, m) == internal_box(t.quotient, t.node)


def test_another_grid_is_another_problem(case):
    quotient, table, grids, _ = case
    finer = dict(grids, **{"G2.odd": (grids["G2.odd"][0] / 2, grids["G2.odd"][1])})
    members = {t.node: t.members for t in plan(quotient, table, finer)}
    assert members["G1.odd"] == ("G1.odd",) and members["G2.odd"] == ("G2.odd",)


NODES = sorted(load_spec(CASE).quotient().nodes)


@given(st.lists(st.sampled_from([Fraction(1, 10), Fraction(1, 20)]), min_size=len(NODES),
                max_size=len(NODES)))
@example([Fraction(1, 10)] * len(NODES))
def test_every_node_is_in_exactly_one_task_with_its_own_problem(etas):
    quotient = load_spec(CASE).quotient()
    grids = {n: (e, Fraction(0)) for n, e in zip(NODES, etas)}
    table = {n: {"eta_x": str(e)} for n, e in zip(NODES, etas)}
    tasks = plan(quotient, table, grids)
    members = [m for t in tasks for m in t.members]
    assert sorted(members) == NODES                 # each node once, none dropped
    for t in tasks:
        assert t.node == t.members[0] and list(t.members) == sorted(t.members)
        for m in t.members:
            assert grids[m] == t.eta and quotient.nodes[m].cls == quotient.nodes[t.node].cls
            assert internal_box(quotient, m) == internal_box(t.quotient, t.node)
    # Equal grids everywhere give the nine problems of the case study, never more.
    assert len(tasks) >= 9 and (len(set(etas)) > 1 or len(tasks) == 9)


# -- in this process ---------------------------------------------------------------

def _store_bytes(directory):
    return {p.name: p.read_bytes() for p in sorted(Path(directory).iterdir())}


def test_in_process_store_is_complete_and_checks(tmp_path, capsys):
    out = tmp_path / "store"
    assert main(["synthesize", str(CASE), "--cert", str(CERT), "--out", str(out),
                 "--workers", "0"]) == 0
    assert "synthesized 9 distinct controllers for 16 nodes" in capsys.readouterr().out
    store = read_store(out)
    assert len(store.nodes) == 16 and len(store.files) == 9 and store.failed == {}
    for name, f in store.files.items():
        assert hashlib.sha256((out / name).read_bytes()).hexdigest() == f["sha256"]
    assert main(["check-controller", str(CERT), str(out), "--pub", str(PUB), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["safe"] and doc["missing"] == [] and len(doc["controllers"]) == 16


def test_the_certificate_path_with_pub_checks_it_first(tmp_path, capsys):
    out = tmp_path / "s"
    assert main(["synthesize", str(CERT), "--pub", str(PUB), "--out", str(out),
                 "--workers", "0"]) == 0
    ref = tmp_path / "ref"
    assert main(["synthesize", str(CASE), "--cert", str(CERT), "--out", str(ref),
                 "--workers", "0"]) == 0
    assert _store_bytes(out) == _store_bytes(ref)
    liar = ROOT / "tests" / "data" / "certificates" / "liar.pub"
    assert main(["synthesize", str(CERT), "--pub", str(liar), "--out", str(tmp_path / "x"),
                 "--workers", "0"]) != 0
    assert "does not verify" in capsys.readouterr().err and not (tmp_path / "x").exists()


def test_a_failing_task_is_retried_then_reported_by_node(tmp_path, capsys, monkeypatch):
    calls = []

    def flaky(batch, sha):
        calls.append([t.node for t in batch])
        if any(t.node == "G3:2" for t in batch):
            raise RuntimeError("boom in G3:2")
        return solve(batch, sha)

    monkeypatch.setattr(distributed, "solve", flaky)
    out = tmp_path / "store"
    assert main(["synthesize", str(CASE), "--cert", str(CERT), "--out", str(out),
                 "--workers", "0"]) == 1
    err = capsys.readouterr().err
    assert "1 nodes have no controller: G3:2 (G3:2: RuntimeError: boom in G3:2)" in err
    # Its batch failed whole; every node of it was retried alone, and only G3:2 failed again.
    batch = next(c for c in calls if "G3:2" in c)
    assert len(batch) > 1 and calls[-len(batch):] == [[n] for n in batch]
    store = read_store(out)
    assert set(store.failed) == {"G3:2"} and len(store.nodes) == 15
    assert main(["check-controller", str(CERT), str(out), "--pub", str(PUB)]) == 1
    assert "MISSING 1 nodes have no controller in the store: G3:2 (failed: G3:2: " \
        "RuntimeError: boom in G3:2)" in capsys.readouterr().out


def test_an_error_inside_a_batch_is_pinned_to_its_node(case):
    quotient, table, grids, sha = case
    tasks = plan(quotient, table, grids)
    bad = tasks[3]
    # A task whose grid cannot be synthesized: eta_x = 0 makes the grid fail.
    broken = distributed.Task(bad.signature, bad.node, bad.members, bad.quotient,
                              bad.parameters, (0, 0))
    results = solve(tasks[:3] + [broken] + tasks[4:], sha)
    errors = {r.node: r.error for r in results if r.error}
    assert list(errors) == [bad.node] and len(results) == len(tasks)
    assert all(r.data and r.sha256 == hashlib.sha256(r.data).hexdigest()
               for r in results if r.node != bad.node)


# -- the store -----------------------------------------------------------------

@pytest.fixture(scope="module")
def store(tmp_path_factory):
    out = tmp_path_factory.mktemp("store")
    assert main(["synthesize", str(CASE), "--cert", str(CERT), "--out", str(out),
                 "--workers", "0"]) == 0
    return out


# edit, the error's key and value (None: the key says it all)
@pytest.mark.parametrize("edit, key, value", [
    (lambda m: m.update(format="certify-store/9"), "format", "'certify-store/9'"),
    (lambda m: m["nodes"]["G1.odd"].update(file="nowhere.json"), "nodes.G1.odd",
     "'nowhere.json'"),
    (lambda m: m["files"].update({"../up.json": m["files"]["G1.odd.json"]}), "files",
     "'../up.json'"),
    (lambda m: m["files"]["G1.odd.json"].update(sha256="ab"), "files.G1.odd.json", None),
    (lambda m: m["nodes"]["G2.odd"].update(sha256="0" * 64), "nodes.G2.odd.sha256",
     "G1.odd.json"),
    (lambda m: m.pop("failed"), "failed", None),   # the missing key
    (lambda m: m.update(extra=1), "extra", None),  # the unknown key
])
def test_a_bad_manifest_is_refused_with_its_key(store, tmp_path, edit, key, value):
    bad = tmp_path / "bad"
    shutil.copytree(store, bad)
    manifest = json.loads((bad / "manifest.json").read_text())
    edit(manifest)
    (bad / "manifest.json").write_text(json.dumps(manifest))
    with pytest.raises(FormatError) as info:
        read_store(bad)
    assert (info.value.key, info.value.file, info.value.value) == \
        (key, str(bad / "manifest.json"), value)
    assert value is None or value not in info.value.message   # said once, as the value
    code, _, _, shown = run_error("check-controller", str(CERT), str(bad), "--pub", str(PUB))
    assert code == 2 and fields(shown, "key", "file", "value") == \
        fields(info.value, "key", "file", "value")


def test_a_changed_file_is_refused_by_hash(store, tmp_path):
    bad = tmp_path / "bad"
    shutil.copytree(store, bad)
    with (bad / "G1-2.json").open("a") as fh:
        fh.write(" ")
    found, _ = entries(bad, 10)
    entry = next(e for e in found if e.node == "G2:2")
    with pytest.raises(FormatError) as info:
        read_entry(entry, 1 << 20)
    assert (info.value.file, info.value.key) == (str(bad / "G1-2.json"), "nodes.G2:2.sha256")


def test_simulate_reads_the_store_and_names_a_missing_file(store, tmp_path, capsys):
    assert main(["simulate", str(CASE), "--cert", str(CERT), "--controllers", str(store),
                 "--cells", "6", "--steps", "10", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["violations"] == 0
    bad = tmp_path / "bad"
    shutil.copytree(store, bad)
    (bad / "G3.odd.json").unlink()
    code, _, _, shown = run_error("simulate", str(CASE), "--cert", str(CERT), "--controllers",
                                  str(bad), "--cells", "3", "--steps", "2")
    # the missing file, the option that named the store, the nodes left without a controller
    assert code == 1 and fields(shown, "file", "key", "value") == {
        "kind": "DesignError", "file": str(bad / "G3.odd.json"), "key": "--controllers",
        "value": ["G3.odd", "G4.odd"]}


def test_an_unreachable_scheduler_is_a_clear_error():
    pytest.importorskip("distributed")
    with pytest.raises(CertifyError) as info:
        with cluster("tcp://127.0.0.1:9", timeout=2):
            pass
    assert (info.value.key, info.value.value) == ("--scheduler", "tcp://127.0.0.1:9")


# -- a real LocalCluster of two workers ----------------------------------------

def test_the_cluster_writes_the_same_store_as_this_process(client, store, tmp_path, capsys):
    out = tmp_path / "dask"
    address = client.scheduler.address
    assert main(["synthesize", str(CASE), "--cert", str(CERT), "--out", str(out),
                 "--scheduler", address]) == 0
    assert "on 2 Dask workers" in capsys.readouterr().out
    assert _store_bytes(out) == _store_bytes(store)


def test_a_worker_killed_mid_run_does_not_lose_a_node(client, case, tmp_path, capsys):
    quotient, table, grids, sha = case
    tasks = plan(quotient, table, grids)
    marker = tmp_path / "killed"
    before = set(client.run(os.getpid).values())

    def killer(batch, payload_sha256):
        # The first batch to run kills its own worker process (once).
        try:
            fd = os.open(marker, os.O_CREAT | os.O_EXCL | os.O_WRONLY)
        except FileExistsError:
            return solve(batch, payload_sha256)
        os.write(fd, str(os.getpid()).encode())
        os.close(fd)
        os._exit(1)

    results = list(run_tasks(tasks, sha, client, solver=killer, size=1))
    victim = int(marker.read_text())
    assert victim in before                      # a worker of the cluster died ...
    client.wait_for_workers(2, timeout=60)
    assert victim not in set(client.run(os.getpid).values())   # ... its nanny restarted one
    assert sorted(r.node for r in results) == sorted(t.node for t in tasks)
    assert all(r.error is None for r in results)
    # Every node's controller is in the store and the kernel checks each exactly.
    out = tmp_path / "store"
    out.mkdir()
    from certify.synthesis.store import parameters_sha256, write_file, write_manifest
    by_sig = {t.signature: t for t in tasks}
    files, nodes = {}, {}
    for r in results:
        t = by_sig[r.signature]
        name = t.node.replace(":", "-") + ".json"
        files[name] = {"sha256": write_file(out, name, r.data), "signature": r.signature,
                       "node": t.node}
        nodes.update({m: {"file": name, "parameters_sha256": parameters_sha256(table[m])}
                      for m in t.members})
    write_manifest(out, sha, files, nodes, {})
    assert main(["check-controller", str(CERT), str(out), "--pub", str(PUB), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert len(doc["controllers"]) == 16 and all(r["safe"] for r in doc["controllers"])


def test_a_failing_task_on_the_cluster_is_reported_by_node(client, case):
    quotient, table, grids, sha = case
    tasks = plan(quotient, table, grids)

    def failing(batch, payload_sha256):
        if any(t.node == "G1:4" for t in batch):
            raise ValueError("no luck for G1:4")
        return solve(batch, payload_sha256)

    results = list(run_tasks(tasks, sha, client, solver=failing, size=3))
    failed = {r.node: r.error for r in results if r.error}
    assert failed == {"G1:4": "ValueError: no luck for G1:4"}
    assert len(results) == len(tasks) and all(isinstance(r, Result) for r in results)


def test_without_dask_the_default_runs_in_this_process(tmp_path, capsys, monkeypatch):
    from certify.commands import synthesize

    monkeypatch.setattr(synthesize, "_has_dask", lambda: False)
    monkeypatch.delenv("CERTIFY_WORKERS", raising=False)   # conftest's in-process default
    assert main(["synthesize", str(CASE), "--cert", str(CERT), "--out", str(tmp_path / "s")]) == 0
    out, err = capsys.readouterr()
    assert "dask is not installed" in err and "in this process; each checked exactly" in out
    code, _, _, shown = run_error("synthesize", str(CASE), "--cert", str(CERT), "--out",
                                  str(tmp_path / "t"), "--workers", "-1")
    assert code == 1 and (shown.key, shown.value) == ("--workers", -1)

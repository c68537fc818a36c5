"""benchmarks/bench_distributed.py runs on the example's generated building."""

import importlib.util
import subprocess
import sys
from pathlib import Path

from certify.parameters.algorithm1 import design
from certify.spec import load_spec

ROOT = Path(__file__).resolve().parents[1]
_spec = importlib.util.spec_from_file_location("bench_distributed",
                                               ROOT / "benchmarks/bench_distributed.py")
bench = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(bench)


def test_the_benchmark_synthesizes_the_generators_building_at_its_design(tmp_path):
    quotient, params, grids, stages = bench.building(30, 3)
    out = tmp_path / "b"
    subprocess.run([sys.executable, str(ROOT / "examples/building/generate.py"), "--rooms", "30",
                    "--seed", "3", "--out", str(out)], check=True, capture_output=True)
    (spec,) = out.glob("*.toml")
    d = design(load_spec(spec), 1)
    assert quotient == d.prepared.quotient and len(quotient.nodes) == 30
    assert {n: p["eta_x"] for n, p in params.items()} == \
        {n: p["eta_x"] for n, p in d.payload()["parameters"].items()}
    assert {n: g[0] for n, g in grids.items()} == d.eta_x
    assert set(stages) == {"generate_s", "load_s", "design_s"}


def test_the_benchmark_plans_and_runs_in_process():
    quotient, params, grids, _ = bench.building(12, 5)
    tasks = bench.plan(quotient, params, grids)
    results = list(bench.run_tasks(tasks, "0" * 64, None))
    assert sum(len(t.members) for t in tasks) == 12
    assert results and all(r.error is None for r in results)

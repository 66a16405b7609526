"""The throughput benchmarks run end to end on tiny inputs and report consistent figures."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

BENCH = Path(__file__).resolve().parent.parent / "bench"


def _run(script: str, args: list[str], out: Path) -> dict:
    env = {**os.environ, "PYTHONPATH": str(BENCH.parent), "MPLBACKEND": "Agg"}
    proc = subprocess.run(
        [sys.executable, str(BENCH / script), *args, "--json", str(out)],
        capture_output=True,
        text=True,
        timeout=600,
        env=env,
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    return json.loads(out.read_text())


def test_batch_bench_agrees_and_reports_the_roofline(tmp_path):
    """bench/batch.py on 4 states: batched = Simulator = per-sample loop exactly; roofline in (0, 1]."""
    pytest.importorskip("mujoco")
    res = _run(
        "batch.py",
        ["--states", "4", "--duration", "0.05", "--loop-states", "2", "--mj-states", "2", "--repeat", "1"],
        tmp_path / "batch.json",
    )
    agree = res["agreement"]
    assert agree["fast_vs_simulator_max_final_diff"] == 0.0
    assert agree["fast_vs_per_sample_max_final_diff"] == 0.0
    assert agree["mujoco_loop_vs_simulator_max_final_diff"] < 1e-9
    roof = res["roofline"]
    assert roof["flops_per_state_step"] == roof["rk4_flops"] + roof["law_flops"] > 400
    assert 0.0 < roof["fraction"] <= 1.0
    assert roof["achieved_flops"] == pytest.approx(roof["flops_per_state_step"] * res["rate_per_cpu_s"])


def test_single_bench_engines_agree_with_mujoco(tmp_path):
    """bench/single.py over 0.5 s: every package engine and MuJoCo end within 1e-6 of each other."""
    pytest.importorskip("mujoco")
    res = _run("single.py", ["--duration", "0.5", "--repeat", "1", "--no-scipy"], tmp_path / "single.json")
    runs = res["runs"]
    assert set(runs) >= {"package", "package per-sample", "package pinocchio", "mujoco"}
    assert all(r["final_diff_vs_package"] <= 1e-6 for r in runs.values())
    assert runs["package per-sample"]["final_diff_vs_package"] == 0.0

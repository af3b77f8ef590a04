"""Smoke test of ``benchmarks/env_throughput.py --quick``: it runs, prints every row and the
targets table, and writes valid JSON.  No timing assertion (speed targets are never tests)."""

from __future__ import annotations

import importlib.util
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from aeroassist_env.registration import ENV_ID

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = ROOT / "benchmarks" / "env_throughput.py"


def _run(*args: str, timeout: float = 120.0) -> subprocess.CompletedProcess:
    env = dict(os.environ, MPLBACKEND="Agg")
    return subprocess.run(
        [sys.executable, str(SCRIPT), *args],
        capture_output=True,
        text=True,
        cwd=ROOT,
        env=env,
        timeout=timeout,
    )


@pytest.fixture(scope="module")
def quick_run(tmp_path_factory) -> tuple[subprocess.CompletedProcess, dict, Path]:
    out = tmp_path_factory.mktemp("bench") / "sub" / "throughput.json"
    proc = _run("--quick", "--json", str(out))
    assert proc.returncode == 0, proc.stderr[-3000:]
    return proc, json.loads(out.read_text()), out


def test_quick_prints_every_row(quick_run) -> None:
    proc, _, _ = quick_run
    text = proc.stdout
    for needle in (
        "CartPole-v1",
        "Pendulum-v1",
        "bare RK4 kernel [numpy]",
        "bare RK4 kernel [numba]",
        "backend 'auto' resolves to",
        "first call (compile)",
        "ns/lane-step",
        "targets",
    ):
        assert needle in text, needle
    for task in ("pullup", "cruise"):
        assert f"{ENV_ID[task]} [numpy]" in text
        # numba: measured, or reported as not measured (the backend may not construct).
        assert f"{ENV_ID[task]} [numba]" in text or f"{task}/numba" in text
        assert f"{ENV_ID[task]} [numba x2 threads]" in text or f"{task}/numba-x2" in text
        assert f"single {task} speed vs Pendulum-v1" in text
        assert f"vector {task} [numpy] N=128 time / bare numpy kernel" in text
    assert "met" in text or "MISSED" in text


def test_quick_writes_json(quick_run) -> None:
    _, data, out = quick_run
    cfg = data["config"]
    for key in ("num_envs", "steps", "repeats", "numpy", "numba", "gymnasium", "cpu_count"):
        assert key in cfg, key
    assert cfg["num_envs"] == [128] and cfg["quick"] is True
    assert cfg["kernel_check"] <= 1e-12
    (block,) = data["vector"]
    rows = block["rows"]
    assert {"cartpole", "kernel/numpy", "kernel/numba", "pullup/numpy", "cruise/numpy"} <= set(rows)
    for task in ("pullup", "cruise"):
        assert f"{task}/numba" in rows or f"{task}/numba" in block["not_measured"]
        assert f"{task}/numba-x2" in rows or f"{task}/numba-x2" in block["not_measured"]
        if f"{task}/numba-x2" in rows:
            row = rows[f"{task}/numba-x2"]
            assert row["label"] == "numba x2 threads" and row["num_threads"] == 2
            assert row["technology"] == "numba" and row["judged"] is False
            assert row["x_kernel"] > 0.0
    for entry in rows.values():
        assert entry["ns_per_lane_step"] > 0.0
        assert len(entry["ns_per_lane_step_repeats"]) == cfg["repeats"]
    assert set(data["single"]) == {"pendulum", "pullup", "cruise"}
    assert all(isinstance(t["met"], bool) for t in data["targets"])
    # The serial rows are judged, the threaded ones shown beside them.
    judged = {t["what"]: t["judged"] for t in data["targets"]}
    assert any(judged.values())
    assert all(not j for w, j in judged.items() if "x2 threads" in w)
    assert all(j for w, j in judged.items() if "[numba]" in w or "[numpy]" in w)
    assert [p.name for p in out.parent.iterdir()] == [out.name]  # no temporary file left


def _load_script():
    spec = importlib.util.spec_from_file_location("env_throughput", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.mark.parametrize(
    "bad",
    [["--steps", "50"], ["--num-envs", "0"], ["--num-envs"], ["--repeats", "x"], ["--nope"]],
)
def test_bad_flags_are_argparse_errors(bad: list[str], capsys) -> None:
    with pytest.raises(SystemExit) as exc:
        _load_script().parse_args(bad)
    assert exc.value.code == 2
    assert "error" in capsys.readouterr().err


def test_flag_defaults() -> None:
    mod = _load_script()
    args = mod.parse_args([])
    assert args.num_envs == [4096, 65536] and args.steps == 100 and args.repeats == 3
    assert mod.parse_args(["--num-envs", "8", "16", "--steps", "150"]).num_envs == [8, 16]

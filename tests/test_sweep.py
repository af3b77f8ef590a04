"""PPO sweeps (training.sweep): trials are ordinary training runs scheduled by Ray Tune (or one
after the other), one failed trial does not lose the others, a re-run reuses finished trials,
one aggregated table."""

from __future__ import annotations

import dataclasses
import json
import sys
from pathlib import Path

import pytest
import yaml

from training.config import TASK_ENV_ID
from training.sweep import SweepConfig, main, parse_seeds, run_sweep, trials

TINY = {
    "n_envs": 4,
    "n_timesteps": 512,
    "policy": "MlpPolicy",
    "n_steps": 64,
    "batch_size": 128,
    "n_epochs": 1,
    "gamma": 0.999,
    "learning_rate": "lin_3e-4",
    "normalize": "dict(norm_obs=True, norm_reward=False)",
    "policy_kwargs": "dict(log_std_init=-1.0, net_arch=[8, 8])",
    "vec_env": "native",
    "checkpoint_freq": 256,
}


def _config(path: Path, **overrides: object) -> str:
    section = {**TINY, **overrides}
    path.write_text(yaml.safe_dump({env_id: section for env_id in TASK_ENV_ID.values()}))
    return str(path)


@pytest.fixture(scope="module")
def ray_session():
    ray = pytest.importorskip("ray")
    from aeroassist_env.distributed import init_ray

    init_ray(num_cpus=2)
    yield ray
    ray.shutdown()


def test_parse_seeds():
    assert parse_seeds("0-3") == [0, 1, 2, 3]
    assert parse_seeds("0,3,5") == [0, 3, 5]
    assert parse_seeds("2-3,0,3") == [2, 3, 0]
    for bad in ("a", "3-1", "", "-1"):
        with pytest.raises(ValueError, match="--seeds"):
            parse_seeds(bad)


def test_trials_grid_and_run_dirs(tmp_path: Path):
    a = _config(tmp_path / "a.yml")
    b = _config(tmp_path / "b.yml")
    cfg = SweepConfig(tasks=("pullup", "cruise"), configs=(a, b), seeds=(0, 1), out=str(tmp_path))
    specs = trials(cfg)
    assert len(specs) == 8 and len({s.out for s in specs}) == 8
    assert specs[0].out == str(tmp_path.resolve() / "pullup-ppo-a" / "seed0")
    with pytest.raises(ValueError, match="--address"):
        SweepConfig(tasks=("pullup",), configs=(a,), seeds=(0,), address="auto")


@pytest.mark.slow
def test_ray_sweep_failed_trial_reported_others_finish_then_resume(ray_session, tmp_path):
    good = _config(tmp_path / "tiny.yml")
    # A value the env rejects: the trial raises inside training.train (its argument check).
    broken = _config(tmp_path / "broken.yml", env_kwargs={"control_dt_s": -1.0})
    out = tmp_path / "sweep"
    cfg = SweepConfig(
        tasks=("pullup",),
        configs=(good, broken),
        seeds=(0, 1),
        out=str(out),
        backend="ray",
        progress=False,
    )
    agg = run_sweep(cfg)
    assert agg["trials"] == 4 and agg["ok"] == 2 and len(agg["failed"]) == 2
    assert all("control_dt_s" in f["error"] for f in agg["failed"])
    tiny, bad = agg["groups"]
    assert tiny["ok_seeds"] == [0, 1] and not tiny["failed"]
    assert bad["ok_seeds"] == [] and [f["seed"] for f in bad["failed"]] == [0, 1]
    s = tiny["summary"]
    assert len(s["paper_loss_mps"]) == 4 and s["paper_loss_mps"][0]["sd"] is not None
    assert s["grid_cases"] == 63 and s["grid_success"]["mean"] is not None
    # The training run dirs are training.train's own, with the selection's best/.
    for seed in (0, 1):
        run = out / "pullup-ppo-tiny" / f"seed{seed}"
        assert (run / "model.zip").is_file() and (run / "best" / "model.zip").is_file()
        assert json.loads((run / "trial.json").read_text())["status"] == "ok"
    failed = json.loads((out / "pullup-ppo-broken" / "seed0" / "trial.json").read_text())
    assert failed["status"] == "error" and "Traceback" in failed["traceback"]
    md = (out / "RESULTS.md").read_text()
    assert "| pullup | tiny | mean ± sd (2 seeds) |" in md
    assert "### failed trials" in md and "pullup-ppo-broken-s1" in md
    assert json.loads((out / "sweep.json").read_text())["ok"] == 2

    # Re-run (local backend): the finished trials are reused from their run dirs, untouched;
    # the failed ones are tried again (and fail again).
    stamp = (out / "pullup-ppo-tiny" / "seed0" / "trial.json").stat().st_mtime_ns
    again = run_sweep(dataclasses.replace(cfg, backend="local"))
    assert again["reused"] == 2 and again["ok"] == 2 and len(again["failed"]) == 2
    assert (out / "pullup-ppo-tiny" / "seed0" / "trial.json").stat().st_mtime_ns == stamp
    assert again["groups"][0]["summary"] == tiny["summary"]


def test_missing_ray_is_one_clear_error(monkeypatch, tmp_path: Path, capsys):
    monkeypatch.setitem(sys.modules, "ray", None)
    cfg = _config(tmp_path / "tiny.yml")
    argv = ["--task", "pullup", "--config", cfg, "--seeds", "0", "--backend", "ray",
            "--out", str(tmp_path / "sweep"), "--quiet"]  # fmt: skip
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "needs Ray" in err and "aeroassist[ray]" in err
    assert not list((tmp_path / "sweep").glob("*/seed0/trial.json"))

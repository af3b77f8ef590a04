"""The PPO policy wrapper: shipped pretrained policies load and fly paper cases; missing artifacts
and bad arguments give clear errors; normalization is applied as in training."""

from __future__ import annotations

from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import yaml

import aeroassist_env  # noqa: F401
from aeroassist_env.rollout import run_episode
from controllers.ppo import PPOPolicy, make_policy, pretrained_dir
from controllers.registry import PolicyUnavailable
from controllers.registry import make_policy as make_registered
from training.config import TASK_ENV_ID

# One paper case per task: Table 1 (90 km, 8200 m/s, -0.02 rad) and Table 2 (70 km, -0.035 rad).
CASES = {
    "pullup": {"entry_altitude_m": 90e3, "entry_velocity_mps": 8200.0, "entry_fpa_rad": -0.02},
    "cruise": {"entry_altitude_m": 70e3, "entry_velocity_mps": 9000.0, "entry_fpa_rad": -0.035},
}


def _shipped(task: str, variant: str = "ppo") -> Path:
    folder = pretrained_dir(task, variant)
    if not (folder / "model.zip").is_file():
        pytest.fail(f"shipped pretrained policy missing: {folder}")
    return folder


@pytest.mark.parametrize("task", ["pullup", "cruise"])
def test_shipped_policy_loads_and_succeeds_on_a_paper_case(task: str) -> None:
    env = gym.make(TASK_ENV_ID[task])
    policy = make_registered("ppo", task, env)  # the registry's default: the shipped artifact
    assert isinstance(policy, PPOPolicy) and policy.path == _shipped(task)
    ep = run_episode(policy, task, CASES[task], env=env)
    assert ep.final["success"], ep.final
    assert np.all(np.abs(ep.eta) <= env.unwrapped.nominal_model.vehicle.eta_max + 1e-9)
    if task == "cruise":  # the terminal cruise condition is met, not traded for speed
        tol = env.unwrapped.config.cruise_altitude_tol_m
        assert abs(ep.final["residuals"]["cruise_altitude_error_m"]) <= tol
    # Metadata recorded beside the model.
    meta = yaml.safe_load((_shipped(task) / "metadata.yml").read_text())
    for key in (
        "config",
        "seed",
        "command",
        "versions",
        "training_wall_time_s",
        "steps_per_second",
    ):
        assert key in meta, key
    assert meta["env_id"] == TASK_ENV_ID[task]  # trained for the task's current env


@pytest.mark.parametrize("task", ["pullup", "cruise"])
def test_shipped_residual_policy_succeeds_on_a_paper_case(task: str) -> None:
    if not (pretrained_dir(task, "residual") / "model.zip").is_file():
        pytest.skip("no shipped residual policy for this task")
    env = gym.make(TASK_ENV_ID[task])
    policy = make_registered("residual_ppo", task, env)
    ep = run_episode(policy, task, CASES[task], env=env)
    assert ep.final["success"], ep.final
    meta = yaml.safe_load((pretrained_dir(task, "residual") / "metadata.yml").read_text())
    assert meta["env_id"] == TASK_ENV_ID[task] and meta["variant"] == "residual"


def test_normalization_is_the_saved_statistics_without_updates() -> None:
    """The wrapper's action equals the SB3 model's deterministic action on the observation
    normalized by the stored running mean/variance (computed independently here)."""
    from stable_baselines3 import PPO

    folder = _shipped("pullup")
    policy = make_policy("pullup", None)
    n = np.load(folder / "normalization.npz")
    env = gym.make(TASK_ENV_ID["pullup"])
    obs, _ = env.reset(seed=5)
    normed = np.clip(
        (obs - n["obs_mean"]) / np.sqrt(n["obs_var"] + n["epsilon"]), -n["clip_obs"], n["clip_obs"]
    )
    sb3 = PPO.load(str(folder / "model.zip"), device="cpu")  # SB3's own model, as a reference
    expected, _ = sb3.predict(normed.astype(np.float32), deterministic=True)
    mean = policy.normalization["obs_mean"].copy()
    for _ in range(3):  # repeated calls must not move the statistics
        action, _ = policy.predict(obs)
    np.testing.assert_allclose(action, np.clip(expected, -1, 1), atol=1e-6)
    np.testing.assert_array_equal(policy.normalization["obs_mean"], mean)


def test_batched_predict_matches_single() -> None:
    policy = make_policy("pullup", None)
    env = gym.make(TASK_ENV_ID["pullup"])
    obs = np.stack([env.reset(seed=s)[0] for s in range(4)])
    batch, _ = policy.predict(obs)
    singles = np.stack([policy.predict(o)[0] for o in obs])
    assert batch.shape == (4, 1) and batch.dtype == np.float32
    np.testing.assert_allclose(batch, singles, atol=1e-6)


def test_missing_artifact_raises_policy_unavailable(tmp_path: Path) -> None:
    with pytest.raises(PolicyUnavailable, match="no ppo model"):
        make_policy("pullup", None, path=tmp_path)


def test_bad_arguments_are_clear_errors() -> None:
    env = gym.make(TASK_ENV_ID["cruise"])
    with pytest.raises(ValueError, match="task"):
        make_policy("orbit", None)
    with pytest.raises(ValueError, match="variant"):
        make_policy("pullup", None, variant="sac")
    with pytest.raises(ValueError, match="cruise"):
        make_policy("pullup", env)  # env for another task

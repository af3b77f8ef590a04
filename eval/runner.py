"""Rollouts of any policy with the common ``predict`` interface (scalar env and vector env)."""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any

import gymnasium as gym
import numpy as np

import aeroassist_env  # noqa: F401  (registers the ids)

__all__ = ["Episode", "run_episode", "run_batch", "ENV_ID"]

ENV_ID = {"pullup": "aeroassist_env:AeroassistPullUp-v0", "cruise": "aeroassist_env:AeroassistCruise-v0"}


@dataclass
class Episode:
    """One closed-loop episode: time histories and the env's final ``info``."""

    time_s: np.ndarray
    altitude_m: np.ndarray
    velocity_mps: np.ndarray
    fpa_rad: np.ndarray
    eta: np.ndarray
    final: dict[str, Any] = field(default_factory=dict)
    compute_s_per_step: float = float("nan")
    total_reward: float = 0.0


def run_episode(
    policy: Any,
    task: str,
    options: dict[str, Any] | None = None,
    env: gym.Env | None = None,
    seed: int | None = None,
    **env_kwargs: Any,
) -> Episode:
    """Fly one episode of ``policy`` in the scalar env; ``options`` are the reset options.

    The eta history holds the command applied over each control interval (eta[k] over
    [t[k], t[k+1]]); the last entry repeats the final command.
    """
    if env is None:
        env = gym.make(ENV_ID[task], **env_kwargs)
    obs, info = env.reset(seed=seed, options=options)
    if hasattr(policy, "reset"):
        policy.reset()
    t, h, v, g, eta = [info["time_s"]], [info["altitude_m"]], [info["velocity_mps"]], [info["fpa_rad"]], []
    state, start = None, np.array([True])
    compute = 0.0
    total = 0.0
    while True:
        c0 = time.perf_counter()
        action, state = policy.predict(obs, state=state, episode_start=start, deterministic=True)
        compute += time.perf_counter() - c0
        start = np.array([False])
        obs, reward, terminated, truncated, info = env.step(action)
        total += float(reward)
        eta.append(info["eta"])
        t.append(info["time_s"])
        h.append(info["altitude_m"])
        v.append(info["velocity_mps"])
        g.append(info["fpa_rad"])
        if terminated or truncated:
            break
    eta.append(eta[-1])
    final = {k: info[k] for k in info if k not in ("altitude_m", "velocity_mps", "fpa_rad", "range_m", "time_s", "eta")}
    if "reason" not in final:  # truncated by gym's TimeLimit wrapper, not by the env
        final.update(reason="timeout", success=False, maneuver_time_s=info["time_s"],
                     velocity_loss_mps=v[0] - v[-1])
    return Episode(
        time_s=np.array(t),
        altitude_m=np.array(h),
        velocity_mps=np.array(v),
        fpa_rad=np.array(g),
        eta=np.array(eta),
        final=final,
        compute_s_per_step=compute / max(len(eta) - 1, 1),
        total_reward=total,
    )


def run_batch(
    policy: Any,
    task: str,
    n: int,
    options: dict[str, Any] | None = None,
    seed: int | None = None,
    **env_kwargs: Any,
) -> dict[str, np.ndarray]:
    """Fly ``n`` episodes at once in the native vector env; returns the final info per episode.

    ``options`` values may be scalars or arrays of shape ``(n,)`` (reset option keys).  Each
    sub-env flies exactly one episode (results are collected at its end).
    """
    venv = gym.make_vec(ENV_ID[task], num_envs=n, vectorization_mode="vector_entry_point", **env_kwargs)
    obs, _ = venv.reset(seed=seed, options=options)
    if hasattr(policy, "reset"):
        policy.reset()
    done = np.zeros(n, dtype=bool)
    out: dict[str, np.ndarray] = {}
    start = np.ones(n, dtype=bool)
    state = None
    while not done.all():
        action, state = policy.predict(obs, state=state, episode_start=start, deterministic=True)
        start = np.zeros(n, dtype=bool)
        obs, _, term, trunc, info = venv.step(action)
        ended = (term | trunc) & ~done
        if ended.any():
            for key in ("velocity_loss_mps", "maneuver_time_s", "success", "reason", "max_abs_eta"):
                arr = out.setdefault(key, np.full(n, None if key == "reason" else np.nan, dtype=object if key == "reason" else float))
                arr[ended] = info[key][ended]
            for key, val in info["residuals"].items():
                if key.startswith("_"):
                    continue
                arr = out.setdefault(key, np.full(n, np.nan))
                arr[ended] = val[ended]
            done |= ended
    venv.close()
    out["success"] = out["success"].astype(bool)
    return out

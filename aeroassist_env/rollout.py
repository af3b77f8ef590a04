"""Rollouts of any policy with the common ``predict`` interface (scalar env and vector env).

The lowest layer that every other one may use (``controllers`` for warm starts, ``training``
for validation, ``eval`` for the suite): it imports only the environments.

* :func:`run_episode`: one episode in the scalar env, with time histories (for the tables and
  figures).
* :func:`run_batch`: many episodes at once in the native vector env; optionally with one
  truth model per *group* of samples (the vector env has one truth model per instance, so the
  Monte Carlo dispersions run one vector env per group, all stepped in lockstep and served by
  a single batched ``predict`` call per control step).
* :class:`OpenLoopPolicy`: replay of a recorded eta(t) schedule (how the exact optimum of the
  nominal case enters a dispersion study: no feedback).
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import gymnasium as gym
import numpy as np

from aeroassist_env.observation import decode_observation
from aeroassist_env.registration import ENV_ID
from aeroassist_env.tasks import EnvConfig
from aeroassist_env.types import Policy

__all__ = ["Episode", "run_episode", "run_batch", "OpenLoopPolicy", "FINAL_KEYS"]

FINAL_KEYS = ("velocity_loss_mps", "maneuver_time_s", "success", "reason", "max_abs_eta")
_STEP_KEYS = ("altitude_m", "velocity_mps", "fpa_rad", "range_m", "time_s", "eta")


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
    compute_s_total: float = 0.0
    compute_s_first_step: float = float("nan")


def run_episode(
    policy: Policy,
    task: str,
    options: dict[str, Any] | None = None,
    env: gym.Env | None = None,
    seed: int | None = None,
    **env_kwargs: Any,
) -> Episode:
    """Fly one episode of ``policy`` in the scalar env; ``options`` are the reset options.

    The eta history holds the command applied over each control interval (eta[k] over
    [t[k], t[k+1]]); the last entry repeats the final command.  ``compute_s_per_step`` is the
    mean wall time of ``policy.predict`` per control step (including any solve done on the
    first call).
    """
    if env is None:
        env = gym.make(ENV_ID[task], **env_kwargs)
    obs, info = env.reset(seed=seed, options=options)
    if hasattr(policy, "reset"):
        policy.reset()
    t, h = [info["time_s"]], [info["altitude_m"]]
    v, g, eta = [info["velocity_mps"]], [info["fpa_rad"]], []
    state, start = None, np.array([True])
    compute = 0.0
    first = float("nan")
    total = 0.0
    while True:
        c0 = time.perf_counter()
        action, state = policy.predict(obs, state=state, episode_start=start, deterministic=True)
        dt_compute = time.perf_counter() - c0
        if not eta:
            first = dt_compute
        compute += dt_compute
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
    final = {k: info[k] for k in info if k not in _STEP_KEYS}
    if "reason" not in final:  # truncated by gym's TimeLimit wrapper, not by the env
        final.update(
            reason="timeout",
            success=False,
            maneuver_time_s=info["time_s"],
            velocity_loss_mps=v[0] - v[-1],
            residuals={},
            max_abs_eta=float(np.max(np.abs(eta))),
        )
    steps = max(len(eta) - 1, 1)
    return Episode(
        time_s=np.array(t),
        altitude_m=np.array(h),
        velocity_mps=np.array(v),
        fpa_rad=np.array(g),
        eta=np.array(eta),
        final=final,
        compute_s_per_step=compute / steps,
        total_reward=total,
        compute_s_total=compute,
        compute_s_first_step=first,
    )


def _subset_options(options: dict[str, Any] | None, idx: np.ndarray, n: int) -> dict[str, Any]:
    out = {}
    for key, value in (options or {}).items():
        arr = np.asarray(value, dtype=float)
        if arr.ndim == 0:
            out[key] = float(arr)
        elif arr.shape == (n,):
            out[key] = arr[idx]
        else:
            raise ValueError(
                f"option {key!r} must be a scalar or have shape ({n},), got {arr.shape}"
            )
    return out


def run_batch(
    policy: Policy,
    task: str,
    n: int,
    options: dict[str, Any] | None = None,
    seed: int | None = None,
    configs: Sequence[EnvConfig] | None = None,
    group: np.ndarray | None = None,
    **env_kwargs: Any,
) -> dict[str, np.ndarray]:
    """Fly ``n`` episodes at once in the native vector env; returns the final info per episode.

    Parameters
    ----------
    policy : Policy
        Called once per control step on the whole batch (shape ``(n, 5)``).
    task : str
        ``"pullup"`` or ``"cruise"``.
    n : int
        Number of episodes.
    options : dict, optional
        Reset options; values are scalars or arrays of shape ``(n,)``.
    seed : int, optional
        Reset seed (only matters for entry values not fixed by ``options``).
    configs, group : optional
        Per-group env configurations and, per sample, the index of its group (shape
        ``(n,)``).  Each group runs in its own vector env (its own truth model); all groups
        step in lockstep.  Without them, one vector env built from ``env_kwargs``.

    Returns
    -------
    dict of numpy arrays, shape (n,)
        ``velocity_loss_mps``, ``maneuver_time_s``, ``success``, ``reason``, ``max_abs_eta``
        and every residual key, in sample order; ``compute_s_per_step`` (scalar array): the
        policy's wall time per vehicle and control step.
    """
    if not (isinstance(n, int | np.integer) and n >= 1):
        raise ValueError(f"n must be an integer >= 1, got {n!r}")
    n = int(n)
    if configs is None:
        configs = [None]
        group = np.zeros(n, dtype=int)
    elif group is None or np.shape(group) != (n,):
        raise ValueError(f"group must be an integer array of shape ({n},) when configs are given")
    group = np.asarray(group, dtype=int)
    envs, slices, order = [], [], []
    start_at = 0
    for g, cfg in enumerate(configs):
        idx = np.flatnonzero(group == g)
        if idx.size == 0:
            continue
        kwargs = dict(env_kwargs) if cfg is None else {**env_kwargs, "config": cfg}
        venv = gym.make_vec(
            ENV_ID[task], num_envs=int(idx.size), vectorization_mode="vector_entry_point", **kwargs
        )
        envs.append((venv, _subset_options(options, idx, n)))
        slices.append(slice(start_at, start_at + idx.size))
        order.append(idx)
        start_at += idx.size
    perm = np.concatenate(order)  # batch position -> sample index
    obs = np.empty((n, 5), dtype=np.float32)
    try:
        for (venv, opts), sl in zip(envs, slices, strict=True):
            obs[sl], _ = venv.reset(seed=seed, options=opts)
        if hasattr(policy, "reset"):
            policy.reset()
        out: dict[str, np.ndarray] = {
            "velocity_loss_mps": np.full(n, np.nan),
            "maneuver_time_s": np.full(n, np.nan),
            "success": np.zeros(n, dtype=bool),
            "reason": np.full(n, None, dtype=object),
            "max_abs_eta": np.full(n, np.nan),
        }
        done = np.zeros(n, dtype=bool)  # by batch position
        start = np.ones(n, dtype=bool)
        state = None
        compute, steps = 0.0, 0
        while not done.all():
            c0 = time.perf_counter()
            action, state = policy.predict(
                obs, state=state, episode_start=start, deterministic=True
            )
            compute += time.perf_counter() - c0
            steps += 1
            action = np.asarray(action, dtype=np.float32).reshape(n, 1)
            start = np.zeros(n, dtype=bool)
            for (venv, _), sl in zip(envs, slices, strict=True):
                obs[sl], _, term, trunc, info = venv.step(action[sl])
                ended = (term | trunc) & ~done[sl]
                if not ended.any():
                    continue
                samples = perm[sl][ended]
                for key in FINAL_KEYS:
                    out[key][samples] = info[key][ended]
                for key, val in info["residuals"].items():
                    if not key.startswith("_"):
                        fill = None if val.dtype == object else np.nan
                        out.setdefault(key, np.full(n, fill, dtype=val.dtype))[samples] = val[ended]
                done[sl] |= ended
    finally:
        for venv, _ in envs:
            venv.close()
    out["success"] = out["success"].astype(bool)
    out["compute_s_per_step"] = np.asarray(compute / max(steps * n, 1))
    return out


class OpenLoopPolicy:
    """Replays a recorded schedule eta(t) without feedback (held after its end).

    Parameters
    ----------
    time_s : array
        Start time of each control interval [s] (``Episode.time_s``).
    eta : array
        Normalized lift coefficient applied over each interval (``Episode.eta``).
    eta_max : float
        The action bound's eta (action = eta / eta_max).
    """

    name = "open-loop"

    def __init__(self, time_s: np.ndarray, eta: np.ndarray, eta_max: float) -> None:
        self.time_s = np.asarray(time_s, dtype=float)
        self.eta = np.asarray(eta, dtype=float)
        if self.time_s.shape != self.eta.shape or self.time_s.size == 0:
            raise ValueError("time_s and eta must be non-empty arrays of the same shape")
        self.eta_max = float(eta_max)

    def reset(self) -> None:
        """Stateless: the schedule is indexed by the observed elapsed time."""

    def predict(
        self,
        observation: Any,
        state: Any = None,
        episode_start: Any = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, Any]:
        obs = np.asarray(observation, dtype=float)
        t = np.atleast_1d(decode_observation(obs).time_s)
        # Observed time is float32 (t/500 s): a 1 ms tolerance picks the interval that starts at t.
        k = np.clip(np.searchsorted(self.time_s, t + 1e-3, side="right") - 1, 0, self.eta.size - 1)
        action = np.clip(self.eta[k] / self.eta_max, -1.0, 1.0).astype(np.float32).reshape(-1, 1)
        return (action[0] if obs.ndim == 1 else action), state

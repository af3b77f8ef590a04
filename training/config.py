"""Hyperparameter files in the RL Baselines3 Zoo format, keyed by env id.

A file holds one section per env id (``aeroassist_env:AeroassistPullUp-v0`` or the bare
``AeroassistPullUp-v0``) with the Zoo's keys (``n_envs``, ``n_timesteps``, ``policy``,
``normalize``, ``policy_kwargs`` and PPO's constructor arguments; ``lin_3e-4`` means a linear
schedule from 3e-4 to 0) and these project keys:

``env_kwargs``
    Keyword arguments of the env (EnvConfig fields such as ``failure_penalty_mps``);
    ``envelope`` may be a mapping of :class:`aeroassist_env.EntryEnvelope` fields (the training
    entry distribution, e.g. slightly wider than the evaluation envelope).
``vec_env``
    ``native`` (the project's numpy vector env, the default: fastest, see
    ``training/benchmark_vec.py``), ``dummy`` or ``subproc`` (SB3 wrappers of the scalar env).
``residual_bound``
    Residual variant only: the largest correction in action units (eta / eta_max).
``checkpoint_freq``
    Environment steps between checkpoints (default 100 000).
``cruise_shaping_mps_per_km``
    Cruise only, training only: extra terminal penalty per km of |altitude error| applied
    inside the tolerance too (:class:`training.vec.CruiseShapingVecEnv`; default 0 = none).
    Designed for the v0 cruise rule; the v1 (hand-off) configs leave it off (its docstring).
``relative_reward_floor_mps``
    Training only: weight each episode's rewards by 100 m/s / max(L*(entry), floor), L* the
    exact optimum from ``training/tables/<task>_exact_loss.npz``
    (:class:`training.vec.RelativeLossVecEnv`; absent = plain -dV/100 rewards).
``bc_episodes``, ``bc_steps``, ``bc_log_std``
    Warm start (:mod:`training.bc`): clone the exact optimum flown from ``bc_episodes``
    envelope entries (default 0 = off) for ``bc_steps`` gradient steps, then set the action
    log std to ``bc_log_std`` before PPO starts.
``bc_warm_start``
    The ``warm_start`` of the exact solves that make the demonstrations
    (:func:`controllers.exact.solve_exact`): ``auto`` (default; for the cruise the multi-start
    solve, ~1-4 s per entry) or ``zero-order`` (one NLP from the zero-order law, ~0.1-0.5 s;
    on the v1 cruise it found the multi-start optimum on every entry checked, see
    ``training/pretrained/RESULTS.md``).

Unknown keys raise ValueError before anything is built.
"""

from __future__ import annotations

import inspect
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import torch
import yaml
from stable_baselines3 import PPO

from aeroassist_env.registration import ENV_ID

__all__ = ["ENV_IDS", "TASK_ENV_ID", "load_hyperparams", "TrainConfig", "ZOO_KEYS", "PROJECT_KEYS"]

TASK_ENV_ID = ENV_ID  # the one definition, in aeroassist_env.registration
ENV_IDS = tuple(TASK_ENV_ID.values())
ZOO_KEYS = ("n_envs", "n_timesteps", "policy", "normalize", "policy_kwargs")
PROJECT_KEYS = (
    "env_kwargs",
    "vec_env",
    "residual_bound",
    "checkpoint_freq",
    "cruise_shaping_mps_per_km",
    "relative_reward_floor_mps",
    "bc_episodes",
    "bc_steps",
    "bc_log_std",
    "bc_warm_start",
)
BC_WARM_STARTS = ("auto", "zero-order")
_PPO_RESERVED = {
    "self",
    "policy",
    "env",
    "verbose",
    "seed",
    "device",
    "tensorboard_log",
    "_init_setup_model",
}
PPO_KEYS = tuple(p for p in inspect.signature(PPO.__init__).parameters if p not in _PPO_RESERVED)
ALLOWED_KEYS = ZOO_KEYS + PROJECT_KEYS + PPO_KEYS


@dataclass(frozen=True)
class TrainConfig:
    """One resolved section of a hyperparameter file."""

    env_id: str
    raw: dict[str, Any]  # the section as written (recorded in the metadata)
    n_envs: int
    n_timesteps: int
    policy: str
    normalize: dict[str, Any] | None  # VecNormalize kwargs, None = no normalization
    ppo_kwargs: dict[str, Any]  # PPO constructor arguments (schedules resolved)
    env_kwargs: dict[str, Any]
    vec_env: str
    residual_bound: float
    checkpoint_freq: int
    cruise_shaping_mps_per_km: float = 0.0
    relative_reward_floor_mps: float | None = None
    bc_episodes: int = 0
    bc_steps: int = 5000
    bc_log_std: float = -2.5
    bc_warm_start: str = "auto"


def linear_schedule(initial: float) -> Any:
    """Linear decay from ``initial`` to 0 over training (SB3 passes progress_remaining 1 -> 0)."""

    def schedule(progress_remaining: float) -> float:
        return progress_remaining * initial

    return schedule


def _schedule(name: str, value: Any) -> Any:
    if isinstance(value, str):
        if value.startswith("lin_"):
            try:
                return linear_schedule(float(value[4:]))
            except ValueError:
                pass
        raise ValueError(f"{name} must be a number or 'lin_<number>', got {value!r}")
    if not isinstance(value, int | float):
        raise ValueError(f"{name} must be a number or 'lin_<number>', got {value!r}")
    return float(value)


def _eval_dict(name: str, value: Any) -> dict[str, Any]:
    """The Zoo writes dicts as Python strings ("dict(net_arch=[64, 64])"): evaluate those safely."""
    if isinstance(value, dict):
        return dict(value)
    if isinstance(value, str):
        namespace = {
            "__builtins__": {},
            "dict": dict,
            "nn": torch.nn,
            "th": torch,
            "True": True,
            "False": False,
        }
        try:
            out = eval(value, namespace)  # noqa: S307  (restricted namespace, config files only)
        except Exception as exc:
            raise ValueError(f"{name}: cannot evaluate {value!r}: {exc}") from exc
        if isinstance(out, dict):
            return out
    raise ValueError(f"{name} must be a mapping (or a 'dict(...)' string), got {value!r}")


def _envelope(spec: dict[str, Any]) -> Any:
    """``env_kwargs.envelope`` written as a mapping of :class:`EntryEnvelope` fields."""
    from aeroassist_env import EntryEnvelope

    try:
        return EntryEnvelope.from_plain(spec)
    except ValueError as exc:
        raise ValueError(f"env_kwargs.{exc}") from exc


def load_hyperparams(path: str | Path, env_id: str) -> TrainConfig:
    """Read the section for ``env_id`` of the Zoo-format YAML file ``path`` and validate it.

    Raises
    ------
    FileNotFoundError
        The file does not exist.
    ValueError
        Malformed YAML, no section for ``env_id``, an unknown key or a bad value.
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"config file not found: {path}")
    try:
        doc = yaml.safe_load(path.read_text())
    except yaml.YAMLError as exc:
        raise ValueError(f"config file {path} is not valid YAML: {exc}") from exc
    if not isinstance(doc, dict):
        raise ValueError(f"config file {path} must map env ids to hyperparameters")
    short = env_id.split(":", 1)[-1]
    section = doc.get(env_id, doc.get(short))
    if section is None:
        raise ValueError(
            f"config file {path} has no section for {env_id!r} (sections: {sorted(doc)})"
        )
    if not isinstance(section, dict):
        raise ValueError(f"section {env_id!r} of {path} must be a mapping")
    unknown = sorted(set(section) - set(ALLOWED_KEYS))
    if unknown:
        raise ValueError(
            f"unknown key(s) {unknown} in section {env_id!r} of {path}; "
            f"allowed: {sorted(ALLOWED_KEYS)}"
        )
    s = dict(section)

    def integer(key: str, default: int, lo: int) -> int:
        val = s.pop(key, default)
        if isinstance(val, float) and val.is_integer():
            val = int(val)
        if not isinstance(val, int) or isinstance(val, bool) or val < lo:
            raise ValueError(f"{key} must be an integer >= {lo}, got {val!r}")
        return val

    n_envs = integer("n_envs", 16, 1)
    n_timesteps = integer("n_timesteps", 1_000_000, 1)
    checkpoint_freq = integer("checkpoint_freq", 100_000, 1)
    bc_episodes = integer("bc_episodes", 0, 0)
    bc_steps = integer("bc_steps", 5000, 1)
    bc_log_std = s.pop("bc_log_std", -2.5)
    if not isinstance(bc_log_std, int | float) or not (-10.0 <= bc_log_std <= 1.0):
        raise ValueError(f"bc_log_std must be a number in [-10, 1], got {bc_log_std!r}")
    bc_warm_start = s.pop("bc_warm_start", "auto")
    if bc_warm_start not in BC_WARM_STARTS:
        raise ValueError(f"bc_warm_start must be one of {BC_WARM_STARTS}, got {bc_warm_start!r}")
    policy = s.pop("policy", "MlpPolicy")
    if policy != "MlpPolicy":
        raise ValueError(f"policy must be 'MlpPolicy', got {policy!r}")
    norm = s.pop("normalize", False)
    if norm is True:
        normalize: dict[str, Any] | None = {}
    elif norm is False or norm is None:
        normalize = None
    else:
        normalize = _eval_dict("normalize", norm)
        bad = sorted(
            set(normalize)
            - {"norm_obs", "norm_reward", "clip_obs", "clip_reward", "gamma", "epsilon"}
        )
        if bad:
            raise ValueError(f"normalize: unknown VecNormalize argument(s) {bad}")
    env_kwargs = _eval_dict("env_kwargs", s.pop("env_kwargs", {}))
    if isinstance(env_kwargs.get("envelope"), dict):
        env_kwargs["envelope"] = _envelope(env_kwargs["envelope"])
    vec_env = s.pop("vec_env", "native")
    if vec_env not in ("native", "dummy", "subproc"):
        raise ValueError(f"vec_env must be one of native, dummy, subproc, got {vec_env!r}")
    bound = s.pop("residual_bound", 0.5)
    if not isinstance(bound, int | float) or not (0.0 < bound <= 2.0):
        raise ValueError(f"residual_bound must be a number in (0, 2], got {bound!r}")
    shaping = s.pop("cruise_shaping_mps_per_km", 0.0)
    if not isinstance(shaping, int | float) or not (0.0 <= shaping <= 1e4):
        raise ValueError(f"cruise_shaping_mps_per_km must be a number in [0, 1e4], got {shaping!r}")
    rel = s.pop("relative_reward_floor_mps", None)
    if rel is not None and (not isinstance(rel, int | float) or not (0.0 < rel <= 1e4)):
        raise ValueError(f"relative_reward_floor_mps must be a number in (0, 1e4], got {rel!r}")
    ppo_kwargs: dict[str, Any] = {}
    if "policy_kwargs" in s:
        ppo_kwargs["policy_kwargs"] = _eval_dict("policy_kwargs", s.pop("policy_kwargs"))
    for key in ("learning_rate", "clip_range", "clip_range_vf"):
        if key in s and s[key] is not None:
            ppo_kwargs[key] = _schedule(key, s.pop(key))
    ppo_kwargs.update(s)
    return TrainConfig(
        env_id=env_id,
        raw=dict(section),
        n_envs=n_envs,
        n_timesteps=n_timesteps,
        policy=policy,
        normalize=normalize,
        ppo_kwargs=ppo_kwargs,
        env_kwargs=env_kwargs,
        vec_env=vec_env,
        residual_bound=float(bound),
        checkpoint_freq=checkpoint_freq,
        cruise_shaping_mps_per_km=float(shaping),
        relative_reward_floor_mps=None if rel is None else float(rel),
        bc_episodes=bc_episodes,
        bc_steps=bc_steps,
        bc_log_std=float(bc_log_std),
        bc_warm_start=bc_warm_start,
    )

"""Trained PPO policies (plain and residual) behind the project's common ``predict`` interface.

A trained run directory (``training/pretrained/<task>_<variant>/`` or any ``--out`` of
``training.train``) holds ``model.zip`` (the SB3 PPO model), ``vecnormalize.pkl`` (observation
statistics, when the config normalizes) and ``metadata.yml``.  :class:`PPOPolicy` loads them:
the VecNormalize statistics are applied with ``training=False, norm_reward=False``, and the
deterministic action is the policy mean (clipped to [-1, 1]).

Residual variant: the network sees the observation with the zero-order law's action appended
and outputs a correction; the applied action is ``clip(base + bound * correction, -1, 1)``
(``bound`` from the metadata), exactly as in training (:class:`training.vec.ResidualVecEnv`).
"""

from __future__ import annotations

import pickle
from pathlib import Path
from typing import Any

import numpy as np

from controllers.base import env_nominal
from controllers.registry import PolicyUnavailable

__all__ = ["PPOPolicy", "make_policy", "pretrained_dir", "PRETRAINED_ROOT", "VARIANTS"]

PRETRAINED_ROOT = Path(__file__).resolve().parent.parent / "training" / "pretrained"
VARIANTS = ("ppo", "residual")
TASKS = ("pullup", "cruise")


def pretrained_dir(task: str, variant: str = "ppo") -> Path:
    """Directory of the shipped pretrained policy for ``task`` and ``variant``."""
    return PRETRAINED_ROOT / f"{task}_{variant}"


def _augment(obs: np.ndarray, base_action: np.ndarray) -> np.ndarray:
    # Same layout as training.vec.augment_observation (kept local: controllers must not
    # import the training package's SB3 vec-env machinery).
    return np.concatenate([obs, base_action.reshape(len(obs), 1)], axis=1).astype(np.float32)


class PPOPolicy:
    """A saved SB3 PPO model (+ VecNormalize statistics) with the common ``predict``.

    Parameters
    ----------
    path : str or Path
        Run directory holding ``model.zip`` (and ``vecnormalize.pkl``, ``metadata.yml``).
    base_policy : Policy, optional
        Residual variant: the law whose action the network corrects (the zero-order law).
    residual_bound : float, optional
        Residual variant: the correction bound in action units (default: from the metadata).
    """

    name = "ppo"

    def __init__(
        self, path: str | Path, base_policy: Any = None, residual_bound: float | None = None
    ) -> None:
        import torch
        import yaml
        from stable_baselines3 import PPO

        torch.set_num_threads(1)
        path = Path(path)
        model_path = path / "model.zip"
        if not model_path.is_file():
            raise PolicyUnavailable(f"no trained model at {model_path}")
        self.path = path
        self.metadata: dict[str, Any] = {}
        meta_path = path / "metadata.yml"
        if meta_path.is_file():
            self.metadata = yaml.safe_load(meta_path.read_text()) or {}
        self.model = PPO.load(str(model_path), device="cpu")
        self.vecnormalize = None
        norm_path = path / "vecnormalize.pkl"
        if norm_path.is_file():
            with norm_path.open("rb") as fh:
                vn = pickle.load(fh)  # VecNormalize without its venv, as VecNormalize.load does
            vn.training = False
            vn.norm_reward = False
            self.vecnormalize = vn
        self.variant = self.metadata.get(
            "variant", "residual" if base_policy is not None else "ppo"
        )
        self.base_policy = base_policy
        if self.variant == "residual":
            if base_policy is None:
                raise ValueError("a residual PPO policy needs base_policy (the zero-order law)")
            bound = (
                residual_bound
                if residual_bound is not None
                else self.metadata.get("residual_bound")
            )
            if bound is None:
                raise ValueError(
                    f"residual bound unknown: pass residual_bound or add it to {meta_path}"
                )
            self.residual_bound = float(bound)
        expected = self.model.observation_space.shape[0]
        if expected != 5 + (self.variant == "residual"):
            raise ValueError(
                f"{model_path}: observation size {expected} does not match variant {self.variant!r}"
            )

    def reset(self) -> None:
        """Forget per-episode state (the base law's tracking state, residual variant)."""
        if self.base_policy is not None and hasattr(self.base_policy, "reset"):
            self.base_policy.reset()

    def predict(
        self,
        observation: Any,
        state: Any = None,
        episode_start: Any = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, Any]:
        obs = np.asarray(observation, dtype=np.float32)
        single = obs.ndim == 1
        batch = obs.reshape(1, -1) if single else obs
        base = None
        if self.variant == "residual":
            base, _ = self.base_policy.predict(
                batch, episode_start=episode_start, deterministic=True
            )
            base = np.asarray(base, dtype=np.float32).reshape(-1, 1)
            net_obs = _augment(batch, base)
        else:
            net_obs = batch
        if self.vecnormalize is not None:
            net_obs = self.vecnormalize.normalize_obs(net_obs)
        action, _ = self.model.predict(net_obs, deterministic=deterministic)
        action = np.clip(np.asarray(action, dtype=np.float32).reshape(-1, 1), -1.0, 1.0)
        if base is not None:
            action = np.clip(base + self.residual_bound * action, -1.0, 1.0)
        action = action.astype(np.float32)
        return (action[0] if single else action), state


def make_policy(
    task: str, env: Any, variant: str = "ppo", path: str | Path | None = None
) -> PPOPolicy:
    """The PPO policy for ``task`` (default: the shipped pretrained one).

    Raises
    ------
    ValueError
        Unknown task or variant, or ``env`` is for another task.
    PolicyUnavailable
        No model at ``path`` (or no shipped pretrained policy), or (residual) the zero-order
        law is not available.
    """
    if task not in TASKS:
        raise ValueError(f"task must be one of {TASKS}, got {task!r}")
    if variant not in VARIANTS:
        raise ValueError(f"variant must be one of {VARIANTS}, got {variant!r}")
    if env is not None:
        env_task, _ = env_nominal(env)
        if env_task != task:
            raise ValueError(f"env is for task {env_task!r}, not {task!r}")
    folder = Path(path) if path is not None else pretrained_dir(task, variant)
    if not (folder / "model.zip").is_file():
        raise PolicyUnavailable(
            f"no {variant} model for {task!r} at {folder} (train one with training.train)"
        )
    base = None
    if variant == "residual":
        from controllers.zero_order import make_policy as make_zero_order

        if env is None:
            import gymnasium as gym

            from aeroassist_env.registration import ENV_ID

            env = gym.make(ENV_ID[task])
        base = make_zero_order(task, env)
    return PPOPolicy(folder, base_policy=base)

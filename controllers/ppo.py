"""Trained PPO policies (plain and residual) behind the project's common ``predict`` interface.

A trained run directory (``training/pretrained/<task>_<variant>/`` or any ``--out`` of
``training.train``) holds ``model.zip`` (the SB3 PPO model), ``metadata.yml`` and, when the
config normalizes observations, ``normalization.npz`` (the VecNormalize statistics as plain
arrays; training also writes SB3's ``vecnormalize.pkl``).  The deterministic action is the
policy network's mean action on the normalized observation, clipped to [-1, 1].

Loading runs no code from the files (the default, ``allow_pickle=False``): the metadata is
read with ``yaml.safe_load``, the statistics with ``numpy.load(allow_pickle=False)``, and the
network weights from ``policy.pth`` inside ``model.zip`` with ``torch.load(weights_only=True)``
(the zip's other members, SB3's cloudpickled training state, are never unpickled; the
activation is read from its JSON text).  The MLP (``mlp_extractor.policy_net`` then
``action_net``, SB3's ``MlpPolicy``) is evaluated in numpy.  A pickle-based file
(``vecnormalize.pkl`` without ``normalization.npz``) is used only with the explicit opt-in
``allow_pickle=True``, with a warning: unpickling executes whatever the file contains.
Every file is checked against the metadata (task, variant, observation and action sizes,
normalization present when the metadata says it was used); a mismatched, missing or corrupt
file raises :class:`ModelFileError` naming it.

Residual variant: the network sees the observation with the zero-order law's action appended
and outputs a correction; the applied action is ``clip(base + bound * correction, -1, 1)``
(``bound`` from the metadata), exactly as in training (:class:`training.vec.ResidualVecEnv`).
"""

from __future__ import annotations

import io
import json
import re
import warnings
import zipfile
from pathlib import Path
from typing import Any

import numpy as np

from controllers.base import env_nominal
from controllers.registry import PolicyUnavailable

__all__ = [
    "PPOPolicy",
    "ModelFileError",
    "make_policy",
    "pretrained_dir",
    "augment_observation",
    "export_normalization",
    "NORMALIZATION_FILE",
    "PRETRAINED_ROOT",
    "VARIANTS",
]

PRETRAINED_ROOT = Path(__file__).resolve().parent.parent / "training" / "pretrained"
VARIANTS = ("ppo", "residual")
TASKS = ("pullup", "cruise")
NORMALIZATION_FILE = "normalization.npz"
OBS_SIZE = 5  # the env's observation (aeroassist_env.observation)
# SB3 activation class names this loader evaluates (read from model.zip's JSON, never unpickled).
_ACTIVATIONS = {
    "Tanh": np.tanh,
    "ReLU": lambda x: np.maximum(x, 0.0),
    "Identity": lambda x: x,
}


class ModelFileError(ValueError):
    """A policy file is missing, corrupt, or does not match its metadata (names the file)."""


def pretrained_dir(task: str, variant: str = "ppo") -> Path:
    """Directory of the shipped pretrained policy for ``task`` and ``variant``."""
    return PRETRAINED_ROOT / f"{task}_{variant}"


def augment_observation(obs: np.ndarray, base_action: np.ndarray) -> np.ndarray:
    """The residual network's input: the observation with the base law's action appended
    (the one definition; training's ResidualVecEnv uses it too)."""
    obs = np.asarray(obs, dtype=np.float32)
    return np.concatenate([obs, np.asarray(base_action).reshape(len(obs), 1)], axis=1).astype(
        np.float32
    )


def export_normalization(vecnormalize: Any, path: str | Path) -> Path:
    """Write a VecNormalize's observation statistics to ``path`` (npz, plain arrays)."""
    path = Path(path)
    np.savez(
        path,
        obs_mean=np.asarray(vecnormalize.obs_rms.mean, dtype=np.float64),
        obs_var=np.asarray(vecnormalize.obs_rms.var, dtype=np.float64),
        epsilon=np.float64(vecnormalize.epsilon),
        clip_obs=np.float64(vecnormalize.clip_obs),
    )
    return path


def _load_normalization(path: Path) -> dict[str, Any]:
    try:
        with np.load(path, allow_pickle=False) as data:
            out = {k: np.asarray(data[k], dtype=np.float64) for k in ("obs_mean", "obs_var")}
            out["epsilon"] = float(data["epsilon"])
            out["clip_obs"] = float(data["clip_obs"])
    except (OSError, ValueError, KeyError, zipfile.BadZipFile, EOFError) as exc:
        raise ModelFileError(f"{path}: unreadable normalization statistics ({exc})") from exc
    if out["obs_mean"].shape != out["obs_var"].shape or out["obs_mean"].ndim != 1:
        raise ModelFileError(f"{path}: obs_mean and obs_var must be 1-D arrays of one size")
    if not (np.all(np.isfinite(out["obs_mean"])) and np.all(out["obs_var"] >= 0.0)):
        raise ModelFileError(f"{path}: non-finite mean or negative variance")
    return out


def _load_pickled_normalization(path: Path) -> dict[str, Any]:
    import pickle

    warnings.warn(
        f"unpickling {path}: this executes any code the file contains; use it only for files "
        "you trust (export_normalization writes a data-only normalization.npz)",
        UserWarning,
        stacklevel=4,
    )
    try:
        with path.open("rb") as fh:
            vn = pickle.load(fh)  # noqa: S301 (explicit opt-in, warned above)
        return {
            "obs_mean": np.asarray(vn.obs_rms.mean, dtype=np.float64),
            "obs_var": np.asarray(vn.obs_rms.var, dtype=np.float64),
            "epsilon": float(vn.epsilon),
            "clip_obs": float(vn.clip_obs),
        }
    except Exception as exc:  # noqa: BLE001 (any unpickling failure: one clear error)
        raise ModelFileError(f"{path}: unreadable VecNormalize pickle ({exc})") from exc


def _load_network(model_path: Path) -> tuple[list[tuple[np.ndarray, np.ndarray]], Any]:
    """The actor's layers [(W, b), ...] (hidden layers then action_net) and its activation,
    from ``policy.pth`` (``torch.load(weights_only=True)``) and the zip's JSON."""
    import torch

    try:
        with zipfile.ZipFile(model_path) as z:
            raw = z.read("policy.pth")
            data = json.loads(z.read("data").decode("utf-8"))
        state = torch.load(io.BytesIO(raw), map_location="cpu", weights_only=True)
    except (OSError, KeyError, ValueError, RuntimeError, EOFError, zipfile.BadZipFile) as exc:
        raise ModelFileError(f"{model_path}: not a readable SB3 model file ({exc})") from exc
    except Exception as exc:  # noqa: BLE001 (torch's restricted unpickler refusing a type)
        raise ModelFileError(
            f"{model_path}: policy.pth refused by the safe loader ({exc})"
        ) from exc
    act_text = str((data.get("policy_kwargs") or {}).get("activation_fn", "Tanh"))
    names = [n for n in _ACTIVATIONS if re.search(rf"\b{n}\b", act_text)]
    if len(names) != 1:
        raise ModelFileError(f"{model_path}: unsupported activation {act_text!r}")
    hidden = sorted(
        {
            int(m.group(1))
            for k in state
            if (m := re.match(r"mlp_extractor\.policy_net\.(\d+)\.weight$", k))
        }
    )
    try:
        layers = [
            (
                state[f"mlp_extractor.policy_net.{i}.weight"].numpy().astype(np.float32),
                state[f"mlp_extractor.policy_net.{i}.bias"].numpy().astype(np.float32),
            )
            for i in hidden
        ]
        layers.append(
            (
                state["action_net.weight"].numpy().astype(np.float32),
                state["action_net.bias"].numpy().astype(np.float32),
            )
        )
    except (KeyError, AttributeError) as exc:
        raise ModelFileError(f"{model_path}: not an MlpPolicy actor ({exc})") from exc
    for (w0, _), (w1, _) in zip(layers[:-1], layers[1:], strict=True):
        if w1.shape[1] != w0.shape[0]:
            raise ModelFileError(f"{model_path}: inconsistent layer sizes")
    return layers, _ACTIVATIONS[names[0]]


class PPOPolicy:
    """A saved SB3 PPO model (+ observation statistics) with the common ``predict``.

    Parameters
    ----------
    path : str or Path
        Run directory holding ``model.zip``, ``metadata.yml`` and (normalized configs)
        ``normalization.npz``.
    base_policy : Policy, optional
        Residual variant: the law whose action the network corrects (the zero-order law).
    residual_bound : float, optional
        Residual variant: the correction bound in action units (default: from the metadata).
    task : str, optional
        The task it will fly; checked against the metadata's.
    allow_pickle : bool
        Opt-in for pickle-based files (``vecnormalize.pkl`` without ``normalization.npz``):
        unpickling runs code from the file.  Default False.
    """

    name = "ppo"

    def __init__(
        self,
        path: str | Path,
        base_policy: Any = None,
        residual_bound: float | None = None,
        task: str | None = None,
        allow_pickle: bool = False,
    ) -> None:
        import yaml

        path = Path(path)
        model_path = path / "model.zip"
        if not model_path.is_file():
            raise PolicyUnavailable(f"no trained model at {model_path}")
        self.path = path
        meta_path = path / "metadata.yml"
        try:
            meta = yaml.safe_load(meta_path.read_text()) if meta_path.is_file() else {}
        except (OSError, yaml.YAMLError, UnicodeDecodeError) as exc:
            raise ModelFileError(f"{meta_path}: unreadable metadata ({exc})") from exc
        if not isinstance(meta, dict):
            raise ModelFileError(f"{meta_path}: metadata must be a mapping")
        self.metadata: dict[str, Any] = meta
        if task is not None and meta.get("task") not in (None, task):
            raise ModelFileError(
                f"{meta_path}: a policy for task {meta.get('task')!r}, not {task!r}"
            )
        self.variant = meta.get("variant", "residual" if base_policy is not None else "ppo")
        if self.variant not in VARIANTS:
            raise ModelFileError(f"{meta_path}: unknown variant {self.variant!r}")
        self.layers, self.activation = _load_network(model_path)
        obs_size = OBS_SIZE + (self.variant == "residual")
        if self.layers[0][0].shape[1] != obs_size or self.layers[-1][0].shape[0] != 1:
            raise ModelFileError(
                f"{model_path}: network input {self.layers[0][0].shape[1]} / output "
                f"{self.layers[-1][0].shape[0]} do not match variant {self.variant!r} "
                f"(expected {obs_size} / 1)"
            )
        self.normalization = self._normalization(path, meta, obs_size, allow_pickle)
        self.base_policy = base_policy
        if self.variant == "residual":
            if base_policy is None:
                raise ValueError("a residual PPO policy needs base_policy (the zero-order law)")
            bound = residual_bound if residual_bound is not None else meta.get("residual_bound")
            if bound is None:
                raise ModelFileError(
                    f"{meta_path}: residual bound unknown (pass residual_bound or add it)"
                )
            self.residual_bound = float(bound)

    @staticmethod
    def _normalization(
        path: Path, meta: dict[str, Any], obs_size: int, allow_pickle: bool
    ) -> dict[str, Any] | None:
        npz, pkl = path / NORMALIZATION_FILE, path / "vecnormalize.pkl"
        if npz.is_file():
            norm = _load_normalization(npz)
            source = npz
        elif pkl.is_file() and allow_pickle:
            norm = _load_pickled_normalization(pkl)
            source = pkl
        elif pkl.is_file():
            raise ModelFileError(
                f"{pkl}: normalization stored only as a pickle; loading it would run code from "
                f"the file.  Pass allow_pickle=True if you trust it, or write {NORMALIZATION_FILE}"
                " with controllers.ppo.export_normalization"
            )
        else:
            norm, source = None, None
        if meta.get("normalize") and norm is None:
            raise ModelFileError(
                f"{path}: metadata says the observations were normalized but {NORMALIZATION_FILE}"
                " is missing"
            )
        if norm is not None and norm["obs_mean"].shape != (obs_size,):
            raise ModelFileError(
                f"{source}: statistics for {norm['obs_mean'].shape[0]} observation entries, the "
                f"network takes {obs_size} (normalization of another variant or task?)"
            )
        return norm

    def reset(self) -> None:
        """Forget per-episode state (the base law's tracking state, residual variant)."""
        if self.base_policy is not None and hasattr(self.base_policy, "reset"):
            self.base_policy.reset()

    def _mean_action(self, net_obs: np.ndarray) -> np.ndarray:
        x = net_obs
        if self.normalization is not None:
            n = self.normalization
            x = np.clip(
                (x - n["obs_mean"]) / np.sqrt(n["obs_var"] + n["epsilon"]),
                -n["clip_obs"],
                n["clip_obs"],
            )
        h = np.asarray(x, dtype=np.float32)
        for w, b in self.layers[:-1]:
            h = self.activation(h @ w.T + b)
        w, b = self.layers[-1]
        return h @ w.T + b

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
            net_obs = augment_observation(batch, base)
        else:
            net_obs = batch
        action = np.clip(self._mean_action(net_obs).reshape(-1, 1), -1.0, 1.0)
        if base is not None:
            action = np.clip(base + self.residual_bound * action, -1.0, 1.0)
        action = action.astype(np.float32)
        return (action[0] if single else action), state


def make_policy(
    task: str,
    env: Any,
    variant: str = "ppo",
    path: str | Path | None = None,
    allow_pickle: bool = False,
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
    return PPOPolicy(folder, base_policy=base, task=task, allow_pickle=allow_pickle)

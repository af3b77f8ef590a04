"""Vectorized environments for Stable-Baselines3 training.

Two back ends feed SB3's PPO:

* :class:`NativeVecEnv`: the project's native numpy vector env (``gym.make_vec(...,
  vectorization_mode="vector_entry_point")``) behind SB3's ``VecEnv`` API.  Gymnasium 1.x vector
  envs reset a finished sub-env on the *next* step; SB3 expects the reset in the *same* step (the
  terminal observation goes to ``info["terminal_observation"]``).  The adapter therefore resets
  the finished sub-envs itself right after the step, through the native env's per-slot reset,
  so no spurious "reset transition" enters the rollout buffer.
* SB3's ``DummyVecEnv`` / ``SubprocVecEnv`` over the scalar env (``make_sb3_vec_env``).

:class:`ResidualVecEnv` turns any of them into the residual task: the agent's action is a bounded
correction added to a base law's action (the zero-order law's eta / eta_max), and the base
action is appended to the observation so the network sees what it corrects.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv, VecEnv, VecEnvWrapper

import aeroassist_env  # noqa: F401  (registers the ids)
from controllers.ppo import augment_observation  # the one definition (policies use it too)

__all__ = [
    "NativeVecEnv",
    "ResidualVecEnv",
    "make_sb3_vec_env",
    "augment_observation",
    "VEC_ENV_KINDS",
]

VEC_ENV_KINDS = ("native", "dummy", "subproc")
# Final-info keys copied into SB3's per-env info dict at the end of an episode.
_FINAL_KEYS = ("velocity_loss_mps", "maneuver_time_s", "success", "reason", "penalty_mps")


class NativeVecEnv(VecEnv):
    """SB3 ``VecEnv`` over the native aeroassist vector env, with same-step autoreset.

    Parameters
    ----------
    env_id : str
        A registered aeroassist id (``aeroassist_env:AeroassistPullUp-v0`` ...).
    n_envs : int
        Number of parallel sub-envs.
    env_kwargs : dict, optional
        Keyword arguments of the env (EnvConfig fields, ``atmosphere``, ``density_scale``).
    """

    def __init__(self, env_id: str, n_envs: int, env_kwargs: dict[str, Any] | None = None) -> None:
        self.venv = gym.make_vec(
            env_id, num_envs=n_envs, vectorization_mode="vector_entry_point", **(env_kwargs or {})
        )
        self.base = self.venv.unwrapped
        for attr in ("_reset_envs", "_autoreset", "_obs"):
            if not hasattr(self.base, attr):  # the adapter relies on the native env's slot reset
                raise TypeError(
                    f"{type(self.base).__name__} is not the aeroassist native vector env"
                )
        self.render_mode = None
        super().__init__(n_envs, self.venv.single_observation_space, self.venv.single_action_space)
        self._actions: np.ndarray | None = None
        self._next_seed: int | None = None

    # SB3 VecEnv API -------------------------------------------------------------------------
    def seed(self, seed: int | None = None) -> list[int | None]:
        self._next_seed = seed
        return [None if seed is None else seed + i for i in range(self.num_envs)]

    def reset(self) -> np.ndarray:
        obs, _ = self.venv.reset(seed=self._next_seed)
        self._next_seed = None
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = np.asarray(actions, dtype=np.float32).reshape(self.num_envs, 1)

    def step_wait(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[dict[str, Any]]]:
        obs, reward, term, trunc, info = self.venv.step(self._actions)
        done = term | trunc
        infos: list[dict[str, Any]] = [{} for _ in range(self.num_envs)]
        if done.any():
            for i in np.flatnonzero(done):
                d = infos[i]
                d["terminal_observation"] = obs[i].copy()
                d["TimeLimit.truncated"] = bool(trunc[i] and not term[i])
                for key in _FINAL_KEYS:
                    if key in info:
                        d[key] = info[key][i]
                d["residuals"] = {
                    k: v[i] for k, v in info.get("residuals", {}).items() if not k.startswith("_")
                }
            # Same-step autoreset (SB3 convention) instead of Gymnasium's next-step one.
            self.base._reset_envs(done, None)
            self.base._autoreset[done] = False
            obs = self.base._obs()
        return obs, reward.astype(np.float32), done, infos

    def close(self) -> None:
        self.venv.close()

    def get_attr(self, attr_name: str, indices: Any = None) -> list[Any]:
        return [getattr(self.base, attr_name)] * len(self._get_indices(indices))

    def set_attr(self, attr_name: str, value: Any, indices: Any = None) -> None:
        setattr(self.base, attr_name, value)

    def env_method(
        self, method_name: str, *args: Any, indices: Any = None, **kwargs: Any
    ) -> list[Any]:
        return [getattr(self.base, method_name)(*args, **kwargs)] * len(self._get_indices(indices))

    def env_is_wrapped(self, wrapper_class: type, indices: Any = None) -> list[bool]:
        return [False] * len(self._get_indices(indices))


def make_sb3_vec_env(
    kind: str, env_id: str, n_envs: int, env_kwargs: dict[str, Any] | None = None
) -> VecEnv:
    """The vec env ``kind`` ("native", "dummy" or "subproc") of ``n_envs`` copies of ``env_id``."""
    if kind not in VEC_ENV_KINDS:
        raise ValueError(f"vec_env must be one of {VEC_ENV_KINDS}, got {kind!r}")
    kwargs = dict(env_kwargs or {})
    if kind == "native":
        return NativeVecEnv(env_id, n_envs, kwargs)

    def factory() -> gym.Env:
        return gym.make(env_id, **kwargs)

    cls = DummyVecEnv if kind == "dummy" else SubprocVecEnv
    return cls([factory] * n_envs)


def residual_observation_space(space: spaces.Box) -> spaces.Box:
    """The residual observation space: ``space`` plus one entry in [-1, 1] (the base action)."""
    low = np.append(space.low, -1.0).astype(np.float32)
    high = np.append(space.high, 1.0).astype(np.float32)
    return spaces.Box(low, high, dtype=np.float32)


class ResidualVecEnv(VecEnvWrapper):
    """Residual action: env action = clip(base action + bound * agent action, -1, 1).

    Parameters
    ----------
    venv : VecEnv
        The plain task vec env.
    base_policy : Policy
        A law with the common ``predict`` interface (the zero-order law); its per-episode state
        is reset on ``episode_start`` at each autoreset.
    bound : float
        Largest correction, in action units (eta / eta_max); the agent's action in [-1, 1] is
        scaled by it.
    """

    def __init__(self, venv: VecEnv, base_policy: Any, bound: float) -> None:
        if not (0.0 < bound <= 2.0):
            raise ValueError(f"residual_bound must be in (0, 2] (action units), got {bound!r}")
        super().__init__(venv, observation_space=residual_observation_space(venv.observation_space))
        self.base_policy = base_policy
        self.bound = float(bound)
        self._base_action = np.zeros((venv.num_envs, 1), dtype=np.float32)

    def _base(self, obs: np.ndarray, start: np.ndarray) -> np.ndarray:
        action, _ = self.base_policy.predict(obs, episode_start=start, deterministic=True)
        self._base_action = np.asarray(action, dtype=np.float32).reshape(-1, 1)
        return self._base_action

    def reset(self) -> np.ndarray:
        obs = self.venv.reset()
        return augment_observation(obs, self._base(obs, np.ones(self.num_envs, dtype=bool)))

    def step_async(self, actions: np.ndarray) -> None:
        a = np.asarray(actions, dtype=np.float32).reshape(-1, 1)
        env_action = np.clip(self._base_action + self.bound * np.clip(a, -1.0, 1.0), -1.0, 1.0)
        self.venv.step_async(env_action)

    def step_wait(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[dict[str, Any]]]:
        obs, reward, done, infos = self.venv.step_wait()
        previous = self._base_action.copy()
        for i in np.flatnonzero(done):
            # Only used to bootstrap the value at a truncation: the last base action is a close
            # stand-in for the base law's command at the terminal state.
            term = infos[i].get("terminal_observation")
            if term is not None:
                infos[i]["terminal_observation"] = augment_observation(term[None], previous[i])[0]
        return augment_observation(obs, self._base(obs, done)), reward, done, infos


class CruiseShapingVecEnv(VecEnvWrapper):
    """Training-only shaping for the cruise task: at the end of every episode with reason
    ``"cruise"``, add ``-penalty_mps_per_km * |altitude error| / scale``.

    Designed for v0 (``cruise_stop="apex"``, where every cruise end is reason ``"cruise"``,
    success or not): the env penalized the altitude error only outside its band, so inside it
    the return was flat in the error and a loss-minimizing policy drifted to the edge of the
    band, where a small change in the entry flipped it to failure; a gentle slope inside the
    band kept the policy near the centre (the reported losses are the env's, without this term).

    On v1 (``"handoff"``) reason ``"cruise"`` is the hand-off (success) only, and the exact
    optimum sits on the set's edge (|error| ~ 495 m): a slope of 400 m/s per km charges it
    ~200 m/s while centring the hand-off costs only ~10-15 m/s of velocity (3-5 % on the
    paper's cases), so the shaped optimum is the centred, sub-optimal one.  The shipped v1
    configs therefore do not use it (``training/pretrained/RESULTS.md``).
    """

    def __init__(self, venv: VecEnv, penalty_mps_per_km: float, reward_scale_mps: float) -> None:
        super().__init__(venv)
        self.coef = float(penalty_mps_per_km) / (1000.0 * float(reward_scale_mps))

    def reset(self) -> np.ndarray:
        return self.venv.reset()

    def step_wait(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[dict[str, Any]]]:
        obs, reward, done, infos = self.venv.step_wait()
        reward = reward.copy()
        for i in np.flatnonzero(done):
            err = infos[i].get("residuals", {}).get("cruise_altitude_error_m")
            if infos[i].get("reason") == "cruise" and err is not None and np.isfinite(err):
                reward[i] -= self.coef * abs(float(err))
        return obs, reward, done, infos


class RelativeLossVecEnv(VecEnvWrapper):
    """Training-only reward weighting: each episode's rewards are multiplied by
    ``reward_scale_mps / max(L*(entry), floor_mps)``, with L* the exact optimum's loss from the
    entry (a :class:`training.reference.LossTable`), so the return is about -(loss / L*).

    A positive per-episode constant fixed by the entry state does not change the optimal policy
    from that entry; it only stops low-loss entries (100 km pull-ups) from being drowned out by
    high-loss ones in PPO's batches (see :mod:`training.reference`).  The entry is read from the
    first observation of each episode (elapsed time 0).
    """

    def __init__(self, venv: VecEnv, table: Any, reward_scale_mps: float, floor_mps: float) -> None:
        super().__init__(venv)
        if not (floor_mps > 0):
            raise ValueError(f"relative_reward_floor_mps must be > 0, got {floor_mps!r}")
        self.table, self.scale, self.floor = table, float(reward_scale_mps), float(floor_mps)
        self.weight = np.ones(venv.num_envs)

    def _update(self, obs: np.ndarray, mask: np.ndarray) -> None:
        from aeroassist_env.observation import decode_observation

        if not mask.any():
            return
        d = decode_observation(np.asarray(obs[mask, :5], dtype=float))
        ref = self.table(d.altitude_m, d.velocity_mps, d.fpa_rad)
        self.weight[mask] = self.scale / np.maximum(ref, self.floor)

    def reset(self) -> np.ndarray:
        obs = self.venv.reset()
        self._update(obs, np.ones(self.num_envs, dtype=bool))
        return obs

    def step_wait(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[dict[str, Any]]]:
        obs, reward, done, infos = self.venv.step_wait()
        reward = (reward * self.weight).astype(np.float32)
        self._update(obs, np.asarray(done, dtype=bool))
        return obs, reward, done, infos

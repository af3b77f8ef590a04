"""The one policy interface of the project (the same as Stable-Baselines3 models').

Every policy, classical or learned, offers::

    action, state = policy.predict(observation, state=None, episode_start=None, deterministic=True)

``observation`` is one observation of shape ``(5,)`` or a batch ``(n, 5)``; the action has shape
``(1,)`` or ``(n, 1)`` (float32 in [-1, 1]), so ``stable_baselines3.common.evaluation.
evaluate_policy`` and the eval suite treat all policies alike.  Classical laws read only the
observation (through :func:`aeroassist_env.decode_observation`) and the *nominal* model.

The laws' maths is written once, on an array namespace ``xp`` as :func:`aeroassist_env.dynamics.
eom` is: ``numpy`` for a batch, :data:`floats` (``math`` plus the few array names the laws
use) for one observation.  :class:`FloatPathPolicy` routes a single observation through the
float path (no array overhead) and a batch through the numpy path of the same functions.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from types import SimpleNamespace
from typing import Any

import numpy as np

from aeroassist_env.observation import (
    ALTITUDE_REF_M,
    ALTITUDE_SCALE_M,
    FPA_SCALE_RAD,
    TIME_SCALE_S,
    VELOCITY_REF_MPS,
    VELOCITY_SCALE_MPS,
    ObservedState,
    decode_observation,
)
from aeroassist_env.params import Model, nondimensional
from aeroassist_env.types import AnyEnv, Policy

__all__ = [
    "Policy",
    "GuidancePolicy",
    "FloatPathPolicy",
    "env_nominal",
    "build_task_policy",
    "floats",
    "fast_decode",
]


def _where(cond: bool, a: Any, b: Any) -> Any:
    return a if cond else b


def _sign(x: float) -> float:
    return 1.0 if x > 0.0 else (-1.0 if x < 0.0 else 0.0)


floats = SimpleNamespace(
    exp=math.exp,
    log=math.log,
    sqrt=math.sqrt,
    isfinite=math.isfinite,
    any=any,
    abs=abs,
    sign=_sign,
    where=_where,
    minimum=min,
    maximum=max,
)
"""The ``xp`` of Python floats: :mod:`math` plus the numpy names the laws use (``any``, ``abs``,
``sign``, ``where``, ``minimum``, ``maximum``).  ``xp=floats`` evaluates a law on one state
(the single-observation path), ``xp=numpy`` on a batch; ``where`` evaluates both branches in
either case, so each branch is written to be safe where it is not selected."""


def env_nominal(env: AnyEnv) -> tuple[str, Model]:
    """(task, nominal model) of a scalar env, a wrapped env or the native vector env."""
    base = getattr(env, "unwrapped", env)
    if not hasattr(base, "nominal_model"):
        raise TypeError(f"{type(env).__name__} is not an aeroassist env (no nominal_model)")
    return base.task, base.nominal_model


def build_task_policy(
    classes: dict[str, type[GuidancePolicy]],
    task: str,
    env: Any = None,
    nominal: Model | None = None,
    **kwargs: Any,
) -> GuidancePolicy:
    """Instantiate ``classes[task]`` on ``nominal``, or on ``env``'s nominal model (default
    :class:`Model`), checking that ``task`` matches the env's task."""
    if nominal is None:
        if env is None:
            nominal = Model()
        else:
            env_task, nominal = env_nominal(env)
            if env_task != task:
                raise ValueError(f"task {task!r} does not match the env's task {env_task!r}")
    if task not in classes:
        raise ValueError(f"task must be one of {sorted(classes)}, got {task!r}")
    return classes[task](task, nominal, **kwargs)


class GuidancePolicy(ABC):
    """Base for feedback laws that compute eta from the decoded physical state.

    Subclasses implement :meth:`command`; this class handles single vs batched observations,
    per-episode internal state (reset on ``episode_start``, or when the observed elapsed time
    is 0), the eta -> action mapping, clipping to the vehicle's eta bound and a NaN guard.

    Parameters
    ----------
    task : str
        ``"pullup"`` or ``"cruise"``.
    nominal : Model
        The model the law believes in (never the env's truth).
    """

    name = "guidance"

    observed_fields: tuple[str, ...] | None = None
    """The :class:`ObservedState` fields :meth:`command` reads of a batch (the others are
    None), or None: all.  Declared per class: a subclass that does not declare it gets all."""

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        if "observed_fields" not in cls.__dict__:  # not inherited: a subclass may read more
            cls.observed_fields = None

    def __init__(self, task: str, nominal: Model) -> None:
        self.task = task
        self.nominal = nominal
        self.eta_max = nominal.vehicle.eta_max

    @classmethod
    def from_env(cls, env: Any, **kwargs: Any) -> GuidancePolicy:
        """Build the law from an env's task and *nominal* model (not its truth)."""
        task, nominal = env_nominal(env)
        return cls(task, nominal, **kwargs)

    @abstractmethod
    def command(self, obs: ObservedState, new_episode: np.ndarray) -> np.ndarray:
        """Normalized lift coefficient eta for a batch of decoded states (arrays of shape (n,)).

        ``new_episode[k]`` is True when batch slot ``k`` starts an episode: internal tracking
        state for that slot must be re-initialized.
        """

    def reset(self) -> None:  # noqa: B027 (optional hook: stateless laws need nothing)
        """Forget all internal state (called by the eval runner between episodes)."""

    def predict(
        self,
        observation: Any,
        state: Any = None,
        episode_start: Any = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, Any]:
        fields = self.observed_fields
        if (
            fields is not None
            and isinstance(observation, np.ndarray)
            and observation.dtype == np.float32
            and observation.ndim == 2
        ):  # the env's batch: its fields decoded to float64 without a float64 copy of it all
            batch, single = observation, False
        else:
            obs = np.asarray(observation, dtype=float)
            single = obs.ndim == 1
            batch = obs.reshape(1, -1) if single else obs
        if fields is None:
            decoded = decode_observation(batch)
            new = decoded.time_s <= 0.0
        else:
            decoded = _decode_fields(batch, fields)
            new = batch[..., 4] <= 0.0  # t = o4 * TIME_SCALE_S <= 0 exactly where o4 <= 0
        if episode_start is not None:
            new = new | np.asarray(episode_start, dtype=bool).reshape(-1)
        eta = np.asarray(self.command(decoded, new), dtype=float).reshape(-1)
        finite = np.isfinite(eta)
        if not finite.all():
            eta = np.where(finite, eta, 0.0)
        action = eta / self.eta_max
        np.clip(action, -1.0, 1.0, out=action)
        action = action.astype(np.float32).reshape(-1, 1)
        return (action[0] if single else action), state


_AFFINE = {  # ObservedState field -> (observation index, scale, offset or None)
    "altitude_m": (0, ALTITUDE_SCALE_M, ALTITUDE_REF_M),
    "velocity_mps": (1, VELOCITY_SCALE_MPS, VELOCITY_REF_MPS),
    "fpa_rad": (2, FPA_SCALE_RAD, None),
    "target_altitude_m": (3, ALTITUDE_SCALE_M, ALTITUDE_REF_M),
    "time_s": (4, TIME_SCALE_S, None),
}


def _decode_fields(o: np.ndarray, fields: tuple[str, ...]) -> ObservedState:
    """:func:`decode_observation` of the float32 or float64 observation ``o`` (same checks, same
    float64 values: float32 -> float64 is exact) computing only ``fields``; the others are
    None."""
    if o.ndim == 0 or o.shape[-1] != 5:
        raise ValueError(f"observation must have shape (5,) or (n, 5), got {o.shape}")
    if not np.isfinite(o).all():
        raise ValueError("observation contains non-finite values")
    values: dict[str, Any] = dict.fromkeys(ObservedState._fields)
    for name in fields:
        i, scale, ref = _AFFINE[name]
        x = np.multiply(o[..., i], scale, dtype=np.float64)
        if ref is not None:
            x += ref
        values[name] = x
    return ObservedState(**values)


def fast_decode(obs: Any) -> tuple[float, float, float, float, float]:
    """Single observation (5,) -> (h, V, gamma, h_target, t) as Python floats.

    Same affine map as :func:`aeroassist_env.decode_observation` (its public constants),
    without numpy scalar overhead; ``tests/test_zero_order.py`` checks the two agree.
    """
    o0, o1, o2, o3, o4 = (float(x) for x in obs)
    return (
        o0 * ALTITUDE_SCALE_M + ALTITUDE_REF_M,
        o1 * VELOCITY_SCALE_MPS + VELOCITY_REF_MPS,
        o2 * FPA_SCALE_RAD,
        o3 * ALTITUDE_SCALE_M + ALTITUDE_REF_M,
        o4 * TIME_SCALE_S,
    )


class FloatPathPolicy(GuidancePolicy):
    """GuidancePolicy whose single observation takes a Python-float path: :meth:`predict` of one
    observation calls :meth:`command_scalar` (floats; the laws evaluate their maths with
    ``xp=floats``), a batch calls :meth:`command` (arrays, ``xp=numpy``)."""

    def __init__(self, task: str, nominal: Model) -> None:
        super().__init__(task, nominal)
        self.nd = nondimensional(nominal)

    def command_scalar(self, h: float, v: float, gamma: float, h_t: float, new: bool) -> float:
        """eta for one state (floats); default: the vectorized :meth:`command`."""
        obs = ObservedState(*(np.array([x]) for x in (h, v, gamma, h_t, 0.0)))
        return float(self.command(obs, np.array([new]))[0])

    def predict(
        self,
        observation: Any,
        state: Any = None,
        episode_start: Any = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, Any]:
        if isinstance(observation, np.ndarray) and observation.shape == (5,):
            if not np.isfinite(observation).all():
                raise ValueError("observation contains non-finite values")
            h, v, gamma, h_t, t = fast_decode(observation)
            new = t <= 0.0 or (
                episode_start is not None and bool(np.asarray(episode_start).reshape(-1)[0])
            )
            eta = self.command_scalar(h, v, gamma, h_t, new)
            if not (eta == eta):  # NaN guard, as the base class
                eta = 0.0
            a = min(max(eta / self.eta_max, -1.0), 1.0)
            return np.array([a], dtype=np.float32), state
        return super().predict(observation, state, episode_start, deterministic)

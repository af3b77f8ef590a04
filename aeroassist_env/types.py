"""Type aliases for the kinds that recur across the layers (what ``Any`` used to hide)."""

from __future__ import annotations

from typing import Any, Protocol, TypeAlias, Union, runtime_checkable

import gymnasium as gym
import numpy as np
from gymnasium.vector import VectorEnv

__all__ = ["FloatOrArray", "AnyEnv", "Policy"]

# One value (the scalar env, one observation) or a batch (the vector env, numpy): the functions
# written on an array namespace ``xp`` (eom, the events, the guidance laws) accept either.
FloatOrArray: TypeAlias = Union[float, np.ndarray]  # noqa: UP007 (runtime alias, py3.10 ok)
# What a policy factory or a rollout is given: the scalar env or its native vector twin.
AnyEnv: TypeAlias = Union[gym.Env, VectorEnv]  # noqa: UP007


@runtime_checkable
class Policy(Protocol):
    """Anything with SB3's ``predict`` signature (every policy of :mod:`controllers`; the
    rollouts of :mod:`aeroassist_env.rollout` fly any of them)."""

    def predict(
        self,
        observation: Any,
        state: Any = None,
        episode_start: Any = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, Any]: ...

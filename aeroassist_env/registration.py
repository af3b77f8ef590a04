"""The env ids, each defined once, and their registration with Gymnasium.

``ENV_ID`` maps each task to its current id (what eval, training, benchmarks and the README
use).  A change of an env's semantics gets a new id; the old one stays registered with the
keyword arguments that reproduce it (``AeroassistCruise-v0``: :data:`CRUISE_V0_KWARGS`).
"""

from __future__ import annotations

from gymnasium.envs.registration import register, registry

from aeroassist_env.config import CRUISE_V0_KWARGS

__all__ = ["ENV_ID", "ENV_IDS", "MAX_EPISODE_STEPS"]

# id: (class name prefix, registered kwargs).  A change of an env's semantics gets a new id; the
# old id stays registered with the kwargs that reproduce it.
_REGISTRY = {
    "AeroassistPullUp-v0": ("AeroassistPullUp", {}),
    "AeroassistCruise-v0": ("AeroassistCruise", dict(CRUISE_V0_KWARGS)),
    "AeroassistCruise-v1": ("AeroassistCruise", {}),
}
ENV_IDS = tuple(_REGISTRY)
# The current id of each task (what eval, training and the README use).
ENV_ID = {
    "pullup": "aeroassist_env:AeroassistPullUp-v0",
    "cruise": "aeroassist_env:AeroassistCruise-v1",
}
MAX_EPISODE_STEPS = 1200

for _id, (_cls, _kwargs) in _REGISTRY.items():  # import-time registration, idempotent
    if _id not in registry:
        register(
            id=_id,
            entry_point=f"aeroassist_env.env:{_cls}Env",
            vector_entry_point=f"aeroassist_env.vector_env:{_cls}VectorEnv",
            max_episode_steps=MAX_EPISODE_STEPS,
            kwargs=_kwargs,
        )

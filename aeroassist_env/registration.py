"""The env ids, each defined once, and their registration with Gymnasium.

``ENV_ID`` maps each task to its current id (what eval, training, benchmarks and the README
use).  A change of an env's semantics gets a new id; the old one stays registered with the
keyword arguments that reproduce it (``AeroassistCruise-v0``: :data:`CRUISE_V0_KWARGS`).

Each id resolves in both forms users type: the bare id (``AeroassistPullUp-v0``, once the
package is imported, e.g. ``--gym-packages aeroassist_env`` of RL Baselines3 Zoo) and the
module-prefixed one (``aeroassist_env:AeroassistPullUp-v0``, which ``gymnasium.make`` resolves
by importing the module first).  The prefixed form is also registered as its own registry entry
(same entry points and kwargs) because tools such as RL Zoo's ``train`` check ``env_id in
gymnasium.registry`` and call ``gymnasium.spec(env_id)``, which look the string up verbatim.
"""

from __future__ import annotations

from gymnasium.envs.registration import register, registry

from aeroassist_env.config import CRUISE_V0_KWARGS

__all__ = ["ENV_ID", "ENV_IDS", "ENV_ID_PREFIX", "MAX_EPISODE_STEPS", "bare_id", "prefixed_id"]

ENV_ID_PREFIX = "aeroassist_env"  # the module gymnasium imports for "aeroassist_env:<id>"

# id: (class name prefix, registered kwargs).  A change of an env's semantics gets a new id; the
# old id stays registered with the kwargs that reproduce it.
_REGISTRY = {
    "AeroassistPullUp-v0": ("AeroassistPullUp", {}),
    "AeroassistCruise-v0": ("AeroassistCruise", dict(CRUISE_V0_KWARGS)),
    "AeroassistCruise-v1": ("AeroassistCruise", {}),
}
ENV_IDS = tuple(_REGISTRY)  # the bare ids
MAX_EPISODE_STEPS = 1200


def prefixed_id(env_id: str) -> str:
    """``AeroassistPullUp-v0`` -> ``aeroassist_env:AeroassistPullUp-v0`` (idempotent)."""
    return env_id if ":" in env_id else f"{ENV_ID_PREFIX}:{env_id}"


def bare_id(env_id: str) -> str:
    """``aeroassist_env:AeroassistPullUp-v0`` -> ``AeroassistPullUp-v0`` (idempotent)."""
    return env_id.split(":", 1)[1] if ":" in env_id else env_id


# The current id of each task (what eval, training and the README use).
ENV_ID = {
    "pullup": prefixed_id("AeroassistPullUp-v0"),
    "cruise": prefixed_id("AeroassistCruise-v1"),
}

for _id, (_cls, _kwargs) in _REGISTRY.items():  # import-time registration, idempotent
    for _name in (_id, prefixed_id(_id)):
        if _name not in registry:
            register(
                id=_name,
                entry_point=f"aeroassist_env.env:{_cls}Env",
                vector_entry_point=f"aeroassist_env.vector_env:{_cls}VectorEnv",
                max_episode_steps=MAX_EPISODE_STEPS,
                kwargs=dict(_kwargs),
            )

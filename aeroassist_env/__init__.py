"""aeroassist_env: Gymnasium environments for planar aeroassisted-maneuver guidance.

Importing the package registers ``AeroassistPullUp-v0`` and ``AeroassistCruise-v0`` (scalar
entry points and native vector entry points)::

    import gymnasium as gym
    env = gym.make("aeroassist_env:AeroassistPullUp-v0")
    venv = gym.make_vec("aeroassist_env:AeroassistPullUp-v0", num_envs=64,
                        vectorization_mode="vector_entry_point")
"""

from gymnasium.envs.registration import register, registry

from aeroassist_env.dynamics import eom, locate_crossing, rk4_step
from aeroassist_env.env import (
    OPTION_KEYS,
    AeroassistCruiseEnv,
    AeroassistCruiseVectorEnv,
    AeroassistEnv,
    AeroassistPullUpEnv,
    AeroassistPullUpVectorEnv,
    AeroassistVectorEnv,
    make_config,
)
from aeroassist_env.observation import ObservedState, decode_observation, encode_observation
from aeroassist_env.params import (
    ExponentialAtmosphere,
    Model,
    NonDimensional,
    Planet,
    US76Atmosphere,
    Vehicle,
    make_atmosphere,
    nondimensional,
)
from aeroassist_env.tasks import (
    CRUISE_ENVELOPE,
    PULLUP_ENVELOPE,
    EntryEnvelope,
    EnvConfig,
    cruise_altitude_m,
)

__version__ = "0.1.0"

ENV_IDS = ("AeroassistPullUp-v0", "AeroassistCruise-v0")
MAX_EPISODE_STEPS = 1200

for _id, _cls in zip(ENV_IDS, ("AeroassistPullUp", "AeroassistCruise"), strict=True):
    if _id not in registry:
        register(
            id=_id,
            entry_point=f"aeroassist_env.env:{_cls}Env",
            vector_entry_point=f"aeroassist_env.env:{_cls}VectorEnv",
            max_episode_steps=MAX_EPISODE_STEPS,
        )

__all__ = [
    "ENV_IDS",
    "MAX_EPISODE_STEPS",
    "OPTION_KEYS",
    "AeroassistEnv",
    "AeroassistPullUpEnv",
    "AeroassistCruiseEnv",
    "AeroassistVectorEnv",
    "AeroassistPullUpVectorEnv",
    "AeroassistCruiseVectorEnv",
    "make_config",
    "EnvConfig",
    "EntryEnvelope",
    "PULLUP_ENVELOPE",
    "CRUISE_ENVELOPE",
    "cruise_altitude_m",
    "Model",
    "Planet",
    "Vehicle",
    "ExponentialAtmosphere",
    "US76Atmosphere",
    "make_atmosphere",
    "NonDimensional",
    "nondimensional",
    "ObservedState",
    "encode_observation",
    "decode_observation",
    "eom",
    "rk4_step",
    "locate_crossing",
]

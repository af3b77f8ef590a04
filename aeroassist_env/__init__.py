"""aeroassist_env: Gymnasium environments for planar aeroassisted-maneuver guidance.

Importing the package registers ``AeroassistPullUp-v0``, ``AeroassistCruise-v1`` (the cruise
as a hand-off task, the default) and ``AeroassistCruise-v0`` (the earlier cruise stopping rule,
kept for reproducibility), each with a scalar and a native vector entry point.  ``ENV_ID``
maps each task to its current id; it is the one definition every layer imports::

    import gymnasium as gym
    env = gym.make("aeroassist_env:AeroassistPullUp-v0")
    venv = gym.make_vec("aeroassist_env:AeroassistPullUp-v0", num_envs=64,
                        vectorization_mode="vector_entry_point")
"""

from aeroassist_env.config import CRUISE_ENVELOPE, PULLUP_ENVELOPE, EntryEnvelope, EnvConfig
from aeroassist_env.cruise_altitude import cruise_altitude_m
from aeroassist_env.dynamics import eom, locate_crossing, rk4_step
from aeroassist_env.env import AeroassistCruiseEnv, AeroassistEnv, AeroassistPullUpEnv
from aeroassist_env.inputs import OPTION_KEYS, make_config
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
from aeroassist_env.vector_env import (
    AeroassistCruiseVectorEnv,
    AeroassistPullUpVectorEnv,
    AeroassistVectorEnv,
)

__version__ = "0.1.0"

from aeroassist_env.registration import ENV_ID, ENV_IDS, MAX_EPISODE_STEPS  # noqa: E402

__all__ = [
    "ENV_IDS",
    "ENV_ID",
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

"""Physical state <-> normalized observation.  Public: the guidance policies use only this.

Observation (float32, shape ``(..., 5)``):

===== ============================== ========= ==============================================
index meaning                        unit      normalization
===== ============================== ========= ==============================================
0     altitude h                     m         (h - 85 km) / 45 km
1     velocity V                     m/s       (V - 8000 m/s) / 2000 m/s
2     flight-path angle gamma        rad       gamma / 0.1 rad
3     target altitude                m         (h_target - 85 km) / 45 km
4     elapsed time t                 s         t / 500 s
===== ============================== ========= ==============================================

The target altitude is the exit altitude h_f for the pull-up, and for the cruise task the
cruise altitude implied by the current speed under the *nominal* model (what the vehicle knows
on board; see :func:`~aeroassist_env.cruise_altitude.cruise_altitude_m`).  float32 resolves
altitude to ~3 mm, speed to ~0.2 mm/s and the flight-path angle to ~1e-8 rad.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np

__all__ = [
    "ALTITUDE_REF_M",
    "ALTITUDE_SCALE_M",
    "VELOCITY_REF_MPS",
    "VELOCITY_SCALE_MPS",
    "FPA_SCALE_RAD",
    "TIME_SCALE_S",
    "OBS_LOW",
    "OBS_HIGH",
    "ObservedState",
    "encode_observation",
    "decode_observation",
]

ALTITUDE_REF_M = 85e3
ALTITUDE_SCALE_M = 45e3
VELOCITY_REF_MPS = 8000.0
VELOCITY_SCALE_MPS = 2000.0
FPA_SCALE_RAD = 0.1
TIME_SCALE_S = 500.0

# Box bounds: altitude -50..220 km, speed 0..16 km/s, |gamma| < pi/2, t <= 5000 s.  The env
# validates its configuration so that every reachable state maps inside.
OBS_LOW = np.array([-3.0, -4.0, -16.0, -3.0, 0.0], dtype=np.float32)
OBS_HIGH = np.array([3.0, 4.0, 16.0, 3.0, 10.0], dtype=np.float32)
_LOW_LIST = [float(x) for x in OBS_LOW]
_HIGH_LIST = [float(x) for x in OBS_HIGH]
_SCALAR = (float, int)


class ObservedState(NamedTuple):
    """Physical quantities recovered from an observation (floats or float64 arrays)."""

    altitude_m: Any
    velocity_mps: Any
    fpa_rad: Any
    target_altitude_m: Any
    time_s: Any


def encode_observation(
    altitude_m: Any, velocity_mps: Any, fpa_rad: Any, target_altitude_m: Any, time_s: Any
) -> np.ndarray:
    """Normalized float32 observation of shape ``broadcast(inputs).shape + (5,)``, clipped."""
    if (
        isinstance(altitude_m, _SCALAR)
        and isinstance(velocity_mps, _SCALAR)
        and isinstance(fpa_rad, _SCALAR)
        and isinstance(target_altitude_m, _SCALAR)
        and isinstance(time_s, _SCALAR)
    ):  # scalar env hot path: avoid numpy calls where possible
        return _encode_floats(altitude_m, velocity_mps, fpa_rad, target_altitude_m, time_s)
    values = (
        (altitude_m - ALTITUDE_REF_M) / ALTITUDE_SCALE_M,
        (velocity_mps - VELOCITY_REF_MPS) / VELOCITY_SCALE_MPS,
        fpa_rad / FPA_SCALE_RAD,
        (target_altitude_m - ALTITUDE_REF_M) / ALTITUDE_SCALE_M,
        time_s / TIME_SCALE_S,
    )
    obs = np.stack(np.broadcast_arrays(*(np.asarray(v, dtype=float) for v in values)), -1)
    obs = obs.astype(np.float32)
    return np.clip(obs, OBS_LOW, OBS_HIGH, out=obs)


def _encode_floats(
    altitude_m: float,
    velocity_mps: float,
    fpa_rad: float,
    target_altitude_m: float,
    time_s: float,
    _f32: Any = np.float32,
) -> np.ndarray:
    """:func:`encode_observation` of real scalars (the scalar env's hot path: no type checks)."""
    a = (altitude_m - ALTITUDE_REF_M) / ALTITUDE_SCALE_M
    b = (velocity_mps - VELOCITY_REF_MPS) / VELOCITY_SCALE_MPS
    c = fpa_rad / FPA_SCALE_RAD
    d = (target_altitude_m - ALTITUDE_REF_M) / ALTITUDE_SCALE_M
    e = time_s / TIME_SCALE_S
    obs = np.array((a, b, c, d, e), dtype=_f32)
    lo, hi = _LOW_LIST, _HIGH_LIST
    if (
        lo[0] <= a <= hi[0]
        and lo[1] <= b <= hi[1]
        and lo[2] <= c <= hi[2]
        and lo[3] <= d <= hi[3]
        and lo[4] <= e <= hi[4]
    ):
        return obs
    return np.clip(obs, OBS_LOW, OBS_HIGH, out=obs)


def decode_observation(obs: Any) -> ObservedState:
    """Physical state from an observation of shape ``(5,)`` or ``(n, 5)`` (float64 output).

    Raises
    ------
    ValueError
        If the last axis is not of length 5 or the observation is not finite.
    """
    o = np.asarray(obs, dtype=float)
    if o.ndim == 0 or o.shape[-1] != 5:
        raise ValueError(f"observation must have shape (5,) or (n, 5), got {o.shape}")
    if not np.all(np.isfinite(o)):
        raise ValueError("observation contains non-finite values")
    return ObservedState(
        altitude_m=o[..., 0] * ALTITUDE_SCALE_M + ALTITUDE_REF_M,
        velocity_mps=o[..., 1] * VELOCITY_SCALE_MPS + VELOCITY_REF_MPS,
        fpa_rad=o[..., 2] * FPA_SCALE_RAD,
        target_altitude_m=o[..., 3] * ALTITUDE_SCALE_M + ALTITUDE_REF_M,
        time_s=o[..., 4] * TIME_SCALE_S,
    )

"""The environments' inputs, checked in one place for the scalar and the vector env.

:func:`make_config` (constructor arguments -> :class:`~aeroassist_env.config.EnvConfig`), the
action and observation spaces, reset options (the entry conditions, :data:`OPTION_KEYS`) and
actions: each rejected with a ValueError naming the field and its allowed range.  Also what
both envs derive from these inputs: the flyable box a state is checked against after each RK4
step of the equations of motion (1) (from the largest accepted entry speed), and the number of
Newton steps of the observation's cruise target (eq. 22b) per control step.
"""

from __future__ import annotations

import math
import reprlib
from dataclasses import replace
from typing import Any

import numpy as np
from gymnasium import spaces

from aeroassist_env.config import (
    MAX_ENTRY_VELOCITY_MPS,
    EntryEnvelope,
    EnvConfig,
    validate_entry,
)
from aeroassist_env.observation import OBS_HIGH, OBS_LOW
from aeroassist_env.params import make_atmosphere

__all__ = ["OPTION_KEYS", "DENSITY_SCALE_RANGE", "make_config"]

OPTION_KEYS = ("entry_altitude_m", "entry_velocity_mps", "entry_fpa_rad", "exit_altitude_m")
# Warm-started steps (cruise_altitude_m: Newton with analytic slope, Halley-corrected) for
# the cruise target in the observation, per control step: the speed changes by a few m/s per step
# and ln(rho) is linear in h (exponential model), so one step is converged to < 1e-6 m
# (tests/test_cruise_altitude.py).
_TARGET_ITERATIONS = 1


def _flyable_box(cfg: EnvConfig, dt: float) -> tuple[float, float, float]:
    """(v_max, h_lo, h_hi): where the state after one RK4 step of ``dt`` can physically be.

    The speed cannot exceed that of the fastest entry (MAX_ENTRY_VELOCITY_MPS) after a fall
    from infinity to the surface, sqrt(V^2 + 2 mu / R_e) (drag only dissipates, lift does no
    work), here with a 25 % margin; a step starts between the floor and the skip-out altitude
    (else the episode had ended) and moves at most v_max dt vertically.  A step outside this
    box (or V <= 0, where the equations are singular) is an integration breakdown: "crash".
    """
    planet = cfg.truth_model.planet
    escape2 = np.max(2.0 * np.asarray(planet.mu_m3ps2) / np.asarray(planet.radius_m))
    v_max = 1.25 * math.sqrt(MAX_ENTRY_VELOCITY_MPS**2 + float(escape2))
    return v_max, cfg.floor_altitude_m - v_max * dt, cfg.skip_altitude_m + v_max * dt


def make_config(
    task: str,
    config: EnvConfig | None = None,
    atmosphere: str | None = None,
    density_scale: float | None = None,
    **overrides: Any,
) -> EnvConfig:
    """Build an :class:`EnvConfig` from keyword arguments (what ``gym.make`` passes).

    ``atmosphere`` (``"exponential"`` or ``"us76"``) and ``density_scale`` select the *truth*
    atmosphere; the nominal model (used by guidance) stays the paper's exponential one.  Other
    keywords override :class:`EnvConfig` fields.  ``density_scale`` must lie in
    :data:`DENSITY_SCALE_RANGE` (0, 10]: the density of the real atmosphere at 40-130 km departs
    from a standard model by tens of percent (a factor ~2-3 at the top under solar activity), so
    10x covers any physical bias with margin, while a larger factor shifts the whole flight
    into air ln(scale) scale heights denser (5 scale heights = 35 km at 150x) than the RK4 step
    bound was measured on.  A vacuum (0) leaves the cruise task without a cruise altitude; for
    a vacuum or a wider dispersion build ``EnvConfig.truth`` directly.
    """
    if config is not None and not isinstance(config, EnvConfig):
        raise ValueError(
            f"config must be an aeroassist_env.EnvConfig or None, got {_describe(config)}"
        )
    if density_scale is not None:
        density_scale = _check_density_scale(density_scale)
    cfg = config if config is not None else EnvConfig(task=task)
    if cfg.task != task:
        cfg = replace(cfg, task=task)
    unknown = set(overrides) - set(EnvConfig.__dataclass_fields__)
    if unknown:
        raise ValueError(
            f"unknown env argument(s) {sorted(unknown)}; allowed: config, atmosphere, "
            f"density_scale, {sorted(EnvConfig.__dataclass_fields__)}"
        )
    if overrides.get("envelope") is not None:  # plain YAML/JSON values (RL Zoo env_kwargs)
        overrides["envelope"] = EntryEnvelope.from_plain(overrides["envelope"])
    if overrides:
        cfg = replace(cfg, **overrides)
    if atmosphere is not None or density_scale is not None:
        scale = 1.0 if density_scale is None else density_scale
        truth = cfg.truth_model.with_(
            atmosphere=make_atmosphere(atmosphere or "exponential", scale)
        )
        cfg = replace(cfg, truth=truth)
    return cfg


DENSITY_SCALE_RANGE = (0.0, 10.0)  # open below, closed above: see make_config


def _check_density_scale(value: Any) -> Any:
    lo, hi = DENSITY_SCALE_RANGE
    expected = (
        f"a real number in ({lo:g}, {hi:g}] (or a 1-D array of them, one per vector sub-env): "
        "a multiplicative bias on the truth density, 1 = nominal"
    )
    arr = _real_array(value, "density_scale", expected)
    if arr.ndim > 1 or arr.size == 0 or not np.all(np.isfinite(arr) & (arr > lo) & (arr <= hi)):
        raise ValueError(f"density_scale must be {expected}, got {reprlib.repr(value)}")
    return float(arr) if arr.ndim == 0 else arr


def _observation_space() -> spaces.Box:
    return spaces.Box(OBS_LOW, OBS_HIGH, dtype=np.float32)


def _action_space() -> spaces.Box:
    return spaces.Box(-1.0, 1.0, shape=(1,), dtype=np.float32)


def _entry_from_options(
    cfg: EnvConfig, options: dict[str, Any] | None, rng: np.random.Generator, n: int | None
) -> tuple[Any, Any, Any, Any]:
    """Entry (h, V, gamma, h_f): the envelope draw, with any option fixing a value exactly."""
    if options is not None and not isinstance(options, dict):
        raise ValueError(
            f"reset options must be a dict with keys from {list(OPTION_KEYS)} (or None), "
            f"got {_describe(options)}"
        )
    options = dict(options or {})
    unknown = set(options) - set(OPTION_KEYS)
    if unknown:
        raise ValueError(
            f"unknown reset option(s) {sorted(unknown, key=str)}; allowed: {list(OPTION_KEYS)}"
        )
    for key, value in options.items():
        options[key] = _option_value(key, value, n)
    h, v, g = cfg.entry_envelope.sample(rng, n)
    h = options.get("entry_altitude_m", h)
    v = options.get("entry_velocity_mps", v)
    g = options.get("entry_fpa_rad", g)
    default_exit = h if cfg.exit_altitude_m is None else cfg.exit_altitude_m
    hf = options.get("exit_altitude_m", default_exit) if cfg.task == "pullup" else math.nan
    validate_entry(cfg, h, v, g, hf)
    if n is None:
        return float(h), float(v), float(g), float(hf)
    shape = (n,)
    return tuple(np.broadcast_to(np.asarray(x, dtype=float), shape).copy() for x in (h, v, g, hf))


def _describe(x: Any) -> str:
    """Short description of a rejected input for error messages (type, and value or shape)."""
    if isinstance(x, np.ndarray):
        return f"array of dtype {x.dtype} and shape {x.shape}"
    return f"{type(x).__name__} {reprlib.repr(x)}"


def _real_array(value: Any, what: str, expected: str) -> np.ndarray:
    """``value`` as a float array if it holds real numbers (float or int), else ValueError.

    Strings, bytes, booleans, complex numbers, None, dicts and object arrays are rejected (no
    silent ``float('0.5')``, no dropped imaginary part, no ``True`` read as 1).
    """
    bad = value is None or isinstance(value, str | bytes | bool | np.bool_ | dict)
    arr = None
    if not bad:
        try:
            arr = np.asarray(value)
        except Exception:  # ragged nesting, objects whose __array__ raises, ...
            bad = True
        else:
            bad = arr.dtype.kind not in _REAL_KINDS
    if bad:
        raise ValueError(f"{what} must be {expected}, got {_describe(value)}")
    return arr.astype(float, copy=False)


_REAL_KINDS = ("f", "i", "u")  # numpy dtype kinds of real numbers (bool "b" and complex "c" out)


def _option_value(name: str, value: Any, n: int | None) -> Any:
    """A reset option as a float (scalar env) or a float / (n,) array (vector env), or
    ValueError naming the field (range checks are :func:`validate_entry`'s)."""
    if type(value) is float:  # the usual case
        return value
    if n is None:
        arr = _real_array(value, name, "a real number (or a size-1 array of one)")
        if arr.size != 1:
            raise ValueError(
                f"{name} must be a real number (or a size-1 array of one), got shape {arr.shape}"
            )
        return float(arr.reshape(-1)[0])
    expected = f"a real number or an array of shape ({n},) (one value per sub-env)"
    arr = _real_array(value, name, expected)
    if arr.size == 1:
        return float(arr.reshape(-1)[0])
    if arr.shape != (n,):
        raise ValueError(f"{name} must be {expected}, got shape {arr.shape}")
    return arr


_SCALAR_ACTION = "a real number (an array of shape (1,), as the action space; clipped to [-1, 1])"


def _scalar_action(action: Any) -> float:
    """The single env's action as a float in [-1, 1] (fast path for the usual (1,) array)."""
    if type(action) is np.ndarray and action.shape == (1,) and action.dtype.kind == "f":
        a = float(action[0])
        if not math.isfinite(a):
            raise ValueError(f"action must be finite, got {action!r}")
        return min(max(a, -1.0), 1.0)
    return float(_check_actions(action, None)[0])


def _check_actions(action: Any, n: int | None) -> np.ndarray:
    """Actions as a float array (n,) (1 for the scalar env), clipped; ValueError if ill-typed,
    of the wrong size or not finite."""
    expected = 1 if n is None else n
    if n is None:
        what, allowed = "action", _SCALAR_ACTION
    else:
        what = "actions"
        allowed = f"real numbers, an array of shape ({n}, 1) (clipped to [-1, 1])"
    if type(action) is np.ndarray and action.dtype.kind == "f":  # the usual case
        a = action.astype(float, copy=False)
    else:
        a = _real_array(action, what, allowed)
    if a.size != expected:
        raise ValueError(
            f"{what} must hold {expected} value(s) (shape {(expected, 1) if n else (1,)}), "
            f"got shape {a.shape}"
        )
    a = a.reshape(expected)
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{what} must be finite, got {action!r}")
    return np.clip(a, -1.0, 1.0)

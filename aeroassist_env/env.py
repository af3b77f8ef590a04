"""Gymnasium environments: the scalar env and its native vector twin.  Glue only: the physics is
in :mod:`aeroassist_env.dynamics`, the task logic in :mod:`aeroassist_env.tasks`.
"""

from __future__ import annotations

import math
import reprlib
from dataclasses import replace
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from aeroassist_env.dynamics import locate_crossing, rk4_step
from aeroassist_env.observation import OBS_HIGH, OBS_LOW, encode_observation
from aeroassist_env.params import make_atmosphere
from aeroassist_env.tasks import (
    MAX_ENTRY_VELOCITY_MPS,
    REASON_CODE,
    REASONS,
    EnvConfig,
    cruise_altitude_m,
    event_accepted,
    event_reasons,
    event_values,
    handoff_graze,
    score_terminal,
    validate_entry,
)

__all__ = [
    "AeroassistEnv",
    "AeroassistPullUpEnv",
    "AeroassistCruiseEnv",
    "AeroassistVectorEnv",
    "AeroassistPullUpVectorEnv",
    "AeroassistCruiseVectorEnv",
    "make_config",
    "OPTION_KEYS",
]

OPTION_KEYS = ("entry_altitude_m", "entry_velocity_mps", "entry_fpa_rad", "exit_altitude_m")
# Warm-started Newton steps for the cruise target in the observation: the speed changes by a few
# m/s per step and ln(rho) is linear in h (exponential model), so one step is converged.
_TARGET_ITERATIONS = 1
_BROKEN = (math.nan,) * 4  # the scalar env's stand-in for a state math could not compute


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


class AeroassistEnv(gym.Env):
    """Planar aeroassisted maneuver over the full equations of motion (1); see the task subclasses
    :class:`AeroassistPullUpEnv` and :class:`AeroassistCruiseEnv` for the documentation."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 10}

    def __init__(
        self,
        task: str = "pullup",
        render_mode: str | None = None,
        config: EnvConfig | None = None,
        atmosphere: str | None = None,
        density_scale: float | None = None,
        **overrides: Any,
    ) -> None:
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be None or one of {self.metadata['render_modes']}")
        self.config = make_config(task, config, atmosphere, density_scale, **overrides)
        self.task = self.config.task
        self.nominal_model = self.config.nominal
        self.truth_model = self.config.truth_model
        for name, model in (("nominal", self.nominal_model), ("truth", self.truth_model)):
            if model.batch_size is not None:
                raise ValueError(
                    f"EnvConfig.{name} has per-sub-env parameter arrays: only the vector env "
                    "accepts those; the scalar env needs scalar parameters"
                )
        self.render_mode = render_mode
        self.observation_space = _observation_space()
        self.action_space = _action_space()
        self._dt = self.config.control_dt_s / self.config.rk4_substeps
        self._v_max, self._h_lo, self._h_hi = _flyable_box(self.config, self._dt)
        self._reasons = event_reasons(self.config)
        self._n_events = len(self._reasons)
        self._handoff = self.task == "cruise" and self.config.cruise_stop == "handoff"
        self._state = (0.0, 0.0, 0.0, 0.0)
        self._events: tuple = ()
        self._time_s = 0.0
        self._entry_velocity = 0.0
        self._exit_altitude = math.nan
        self._target = 0.0
        self._done = True
        self._max_abs_eta = 0.0
        self._history: list[tuple[float, float, float]] = []

    # -- helpers -----------------------------------------------------------------------------
    def _target_altitude(self, v: float, iterations: int) -> float:
        if self.task == "pullup":
            return self._exit_altitude
        try:
            h = cruise_altitude_m(v, self.nominal_model, math, self._target, iterations)
        except (ArithmeticError, ValueError):  # an extreme speed: numpy would give NaN
            h = math.nan
        return h if math.isfinite(h) else self.config.floor_altitude_m

    def _obs(self) -> np.ndarray:
        _, v, g, h = self._state
        return encode_observation(h, v, g, self._target, self._time_s)

    def _step_info(self, eta: float) -> dict[str, Any]:
        rng, v, g, h = self._state
        return {
            "altitude_m": h,
            "velocity_mps": v,
            "fpa_rad": g,
            "range_m": rng,
            "time_s": self._time_s,
            "eta": eta,
        }

    # -- gym API -----------------------------------------------------------------------------
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        h, v, g, hf = _entry_from_options(self.config, options, self.np_random, None)
        self._state = (0.0, v, g, h)
        self._time_s = 0.0
        self._entry_velocity = v
        self._exit_altitude = hf
        self._target = 70e3
        self._target = self._target_altitude(v, 8)
        self._events = event_values(self._state, self.config, hf, self.truth_model)
        self._done = False
        self._max_abs_eta = 0.0
        self._history = [(0.0, h, math.nan)]
        info = self._step_info(0.0)
        info["exit_altitude_m"] = hf
        return self._obs(), info

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        if self._done:
            raise RuntimeError("step() called on a finished episode: call reset() first")
        a = _scalar_action(action)
        cfg, model = self.config, self.truth_model
        eta = a * model.vehicle.eta_max
        self._max_abs_eta = max(self._max_abs_eta, abs(eta))
        v_before = self._state[1]
        state = self._state
        ev_prev = self._events  # the event values of the current state, kept from last step
        reason = ""
        if self._handoff and ev_prev[0] >= 0.0:
            # Entered (reset) inside the hand-off set: nothing to guide, hand off at once.
            reason = "cruise"
        for _ in range(0 if reason else cfg.rk4_substeps):
            try:
                new = rk4_step(state, eta, self._dt, model, math)
            except (ArithmeticError, ValueError):  # math's overflow / domain / zero division
                new = _BROKEN
            if not (
                0.0 < new[1] <= self._v_max
                and self._h_lo <= new[3] <= self._h_hi
                and math.isfinite(new[2])
                and math.isfinite(new[0])
            ):
                # Integration broke down (e.g. V -> 0; a non-finite state, where math raises
                # and numpy gives inf/NaN; or one no flight reaches, _flyable_box): "crash".
                reason = "crash"
                break
            try:
                ev_new = event_values(new, cfg, self._exit_altitude, model)
            except (ArithmeticError, ValueError):
                ev_new = self._event_values_numpy(new)
            fired = [i for i in range(self._n_events) if ev_prev[i] < 0.0 <= ev_new[i]]
            graze = math.nan
            if self._handoff and 0 not in fired and -1.0 < max(ev_prev[0], ev_new[0]):
                # Through the set with both ends outside it (tasks.handoff_graze).
                graze = float(
                    handoff_graze(
                        tuple(np.array([x]) for x in state),
                        tuple(np.array([x]) for x in new),
                        np.array([eta]),
                        self._dt,
                        cfg,
                        model,
                    )[0]
                )
                if math.isfinite(graze):
                    fired.append(0)
            if fired:
                reason, tau, located = self._locate(state, eta, fired, graze)
                if reason:
                    self._time_s += tau
                    state = located
                    break
            state, ev_prev = new, ev_new
            self._time_s += self._dt
        self._state = state
        self._events = ev_prev
        terminated = reason != ""
        truncated = not terminated and self._time_s >= cfg.max_time_s - 1e-9
        if truncated:
            reason = "timeout"
        self._target = self._target_altitude(state[1], _TARGET_ITERATIONS)
        reward = -(v_before - state[1]) / cfg.reward_scale_mps
        info = self._step_info(eta)
        self._history.append((self._time_s, state[3], eta))
        if reason:
            self._done = True
            final = self._final_info(eta, reason)
            reward -= final["penalty_mps"] / cfg.reward_scale_mps
            info.update(final)
        return self._obs(), reward, terminated, truncated, info

    def _event_values_numpy(self, state: tuple) -> tuple:
        """Event values where ``math`` raised on an extreme (finite) state: the numpy values
        the vector env computes there (NaN, so no event fires in either env)."""
        with np.errstate(all="ignore"):
            values = event_values(
                tuple(np.array([x]) for x in state),
                self.config,
                np.array([self._exit_altitude]),
                self.truth_model,
            )
        return tuple(float(np.asarray(x).reshape(-1)[0]) for x in values)

    def _locate(
        self, state: tuple, eta: float, fired: list[int], graze_s: float = math.nan
    ) -> tuple[str, float, tuple]:
        """Earliest accepted event among ``fired``: (reason or "" if none, tau, located state).
        ``graze_s``: a time inside the step at which the state is on the hand-off set (event 0
        is then sought in [0, graze_s])."""
        arrays = tuple(np.array([x]) for x in state)
        best = (math.inf, "", state)
        for i in fired:

            def event(s: tuple, i: int = i) -> np.ndarray:
                return event_values(s, self.config, self._exit_altitude, self.truth_model)[i]

            dt = graze_s if (i == 0 and math.isfinite(graze_s)) else self._dt
            tau, located = locate_crossing(arrays, np.array([eta]), dt, event, self.truth_model)
            if tau[0] < best[0] and event_accepted(i, located, self.config, self.truth_model)[0]:
                best = (float(tau[0]), self._reasons[i], tuple(float(x[0]) for x in located))
        return best[1], best[0], best[2]

    def _final_info(self, eta: float, reason: str) -> dict[str, Any]:
        scored = score_terminal(
            tuple(np.array([x]) for x in self._state),
            np.array([eta]),
            np.array([REASON_CODE[reason]]),
            self.config,
            np.array([self._entry_velocity]),
            np.array([self._exit_altitude]),
        )
        residuals = {
            k: (v[0] if v.dtype == object else float(v[0]))
            for k, v in scored.items()
            if k not in ("velocity_loss_mps", "success", "penalty_mps")
        }
        return {
            "velocity_loss_mps": float(scored["velocity_loss_mps"][0]),
            "maneuver_time_s": self._time_s,
            "success": bool(scored["success"][0]),
            "reason": reason,
            "residuals": residuals,
            "penalty_mps": float(scored["penalty_mps"][0]),
            "max_abs_eta": self._max_abs_eta,
        }

    def render(self) -> np.ndarray | None:
        if self.render_mode != "rgb_array":
            return None
        return render_trajectory(self._history, self.task, self.truth_model.vehicle.eta_max)


def render_trajectory(
    history: list[tuple[float, float, float]], task: str, eta_max: float
) -> np.ndarray:
    """HxWx3 uint8 picture: altitude vs time and eta vs time (matplotlib, Agg)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    t = np.array([p[0] for p in history])
    h = np.array([p[1] for p in history]) / 1000.0
    eta = np.array([p[2] for p in history])
    fig = Figure(figsize=(6.4, 4.8), dpi=80)
    canvas = FigureCanvasAgg(fig)
    ax1, ax2 = fig.subplots(2, 1, sharex=True)
    ax1.plot(t, h, color="tab:blue")
    ax1.set_ylabel("altitude [km]")
    ax1.set_title(f"Aeroassist {task}")
    ax1.grid(True, alpha=0.3)
    ax2.step(t, eta, where="post", color="tab:red")
    ax2.set_ylim(-eta_max * 1.05, eta_max * 1.05)
    ax2.set_ylabel("eta = C_L / C_L*")
    ax2.set_xlabel("time [s]")
    ax2.grid(True, alpha=0.3)
    fig.tight_layout()
    canvas.draw()
    return np.asarray(canvas.buffer_rgba())[:, :, :3].copy()


class AeroassistPullUpEnv(AeroassistEnv):
    """Pull-up maneuver: enter the atmosphere and climb back out through a specified altitude
    while losing as little speed as possible (paper: "Pull-Up Maneuver", terminal condition 7a).

    ## Description
    A lifting vehicle enters at altitude h_i, speed V_i and flight-path angle gamma_i (a few
    degrees down) and is simulated over the full planar equations of motion (1) about a
    non-rotating spherical Earth, exponential atmosphere rho_s exp(-h/H) with rho_s = 1.225
    kg/m^3, H = 7 km (or the US76 atmosphere as truth).  The agent commands the normalized lift
    coefficient eta = C_L/C_L*; drag follows C_D = C_D0 + K C_L^2.  The episode ends when the
    vehicle climbs back through the exit altitude h_f.

    ## Action Space
    ``Box(-1, 1, (1,), float32)``: eta = action * eta_max (eta_max = 3, C_L,max = 1.0).  Actions
    outside [-1, 1] are clipped; an action that is not one finite real number (a string, bool,
    complex number, None, dict or object array, or not of size 1) raises ValueError.  The
    action is held for ``control_dt_s`` (default 1 s), integrated by ``rk4_substeps`` RK4
    steps of at most 1 s each (``EnvConfig``).

    ## Observation Space
    ``Box(5,) float32``, see :mod:`aeroassist_env.observation` and use
    :func:`aeroassist_env.decode_observation` to get physical units back:

    | index | meaning                    | unit | scaling              |
    |-------|----------------------------|------|----------------------|
    | 0     | altitude h                 | m    | (h - 85 km) / 45 km  |
    | 1     | velocity V                 | m/s  | (V - 8 km/s) / 2 km/s|
    | 2     | flight-path angle gamma    | rad  | gamma / 0.1          |
    | 3     | exit altitude h_f          | m    | (h_f - 85 km) / 45 km|
    | 4     | elapsed time t             | s    | t / 500 s            |

    ## Rewards
    Each step: -(V_before - V_after) / reward_scale_mps (default 100 m/s), so the
    undiscounted return is -(velocity loss)/100 minus penalties.  Crash, skip-out and timeout
    cost ``failure_penalty_mps`` (default 2000 m/s, i.e. -20).  The exit condition is met
    exactly by the event, so it carries no terminal-constraint penalty.

    ## Starting State
    Without options: h_i ~ U(70, 100) km, V_i ~ U(8000, 8400) m/s, gamma_i ~ U(-0.03, -0.01)
    rad (the paper: 8200 m/s, -0.02 rad), h_f = h_i.  ``reset(options=...)`` fixes any of
    ``entry_altitude_m``, ``entry_velocity_mps``, ``entry_fpa_rad``, ``exit_altitude_m``
    (real numbers; a size-1 list or array counts as its element); invalid values raise
    ValueError naming the field and its allowed range.

    ## Episode End
    Terminated on: exit (upward crossing of h_f, located inside the step: success), crash
    (altitude floor, default 40 km; also a step where the integration breaks down, e.g.
    V -> 0), skip-out (above 130 km).  Truncated at ``max_time_s``
    (default 1000 s; ``gym.make`` also adds a TimeLimit of 1200 steps).  The final ``info``
    holds ``velocity_loss_mps``, ``maneuver_time_s``, ``success``, ``reason`` (exit / crash /
    skip-out / timeout), ``residuals`` (``exit_altitude_error_m``, ``final_fpa_rad``),
    ``penalty_mps`` and ``max_abs_eta``.  Every step's ``info`` holds ``altitude_m``,
    ``velocity_mps``, ``fpa_rad``, ``range_m``, ``time_s`` and the applied ``eta``.

    ## Arguments
    ``gym.make("aeroassist_env:AeroassistPullUp-v0", render_mode=None, config=None,
    atmosphere=None, density_scale=None, **EnvConfig fields)``: ``atmosphere`` ("exponential"
    or "us76") and ``density_scale`` (in (0, 10], :func:`make_config`) set the truth
    atmosphere; other keywords override :class:`aeroassist_env.EnvConfig` fields
    (``control_dt_s``, ``exit_altitude_m``, ...).  Every argument is checked at
    construction: ValueError naming it and its allowed range.

    ## Version History
    * v0: initial release.
    """

    def __init__(self, render_mode: str | None = None, **kwargs: Any) -> None:
        super().__init__("pullup", render_mode=render_mode, **kwargs)


class AeroassistCruiseEnv(AeroassistEnv):
    """Guidance to an optimal cruise altitude (paper: terminal conditions 22a-b).

    ## Description
    Same vehicle and physics as :class:`AeroassistPullUpEnv`.  The goal is the start of a
    constant-altitude cruise at maximum L/D: gamma = 0 (22a) at the altitude where eta = -1
    holds the flight-path angle constant at the current speed (22b, exact dimensional form:
    (1/2) rho V S C_L*/m = V/r - g/V).  The paper gives no stopping rule for this maneuver
    (NOTES.md item 7); see ``cruise_stop`` below and :mod:`aeroassist_env.tasks`.

    ## Action Space
    As :class:`AeroassistPullUpEnv`.

    ## Observation Space
    As :class:`AeroassistPullUpEnv`, except index 3: the cruise altitude implied by the
    current speed under the nominal model (what the vehicle knows on board).

    ## Rewards
    Per step as the pull-up.  A cruise end that misses the condition (outside the tolerance,
    or not level): -cruise_penalty_mps_per_km * |altitude error in km| / reward_scale_mps
    (default 200 m/s per km); a success carries no penalty, so within the tolerance the return
    is minus the velocity loss, the exact solver's objective.  Crash, skip-out and timeout:
    -failure_penalty_mps / reward_scale_mps.

    ## Starting State
    Without options: h_i ~ U(70, 100) km, V_i ~ U(8800, 9200) m/s, gamma_i within +-0.005 rad
    of the line from -0.035 rad at 70 km to -0.065 rad at 100 km (the paper's Table 2 pairs).
    Options as the pull-up, without ``exit_altitude_m``.

    ## Episode End
    Reason "cruise" (``cruise_stop="apex"``, the default): at the first crossing of gamma = 0,
    in either direction, within ``cruise_altitude_tol_m`` (default 250 m) of the cruise
    altitude implied by the speed (success), or else at the first downward crossing of
    gamma = 0, the top of a climb, or on climbing ``cruise_overshoot_m`` (1 km) above the
    cruise altitude (failures, scored).  The bottom of a dive below the cruise
    altitude does not end the episode: from the paper's entries it lies 1.3-4.1 km low even
    at eta = eta_max, so no policy could succeed there.  ``cruise_stop="first-upward"`` ends
    at the first upward crossing instead.  Also terminated on crash or skip-out; truncated at
    ``max_time_s``.  The final ``residuals`` hold ``cruise_condition_residual``
    ((V/r - g/V) / ((1/2) rho V S C_L*/m) - 1), ``cruise_altitude_error_m``,
    ``cruise_altitude_m`` (truth model) and ``final_eta``.

    ## Arguments
    As :class:`AeroassistPullUpEnv` (``exit_altitude_m`` is ignored).

    ## Version History
    * v0: initial release (default stopping rule "apex").
    """

    def __init__(self, render_mode: str | None = None, **kwargs: Any) -> None:
        super().__init__("cruise", render_mode=render_mode, **kwargs)


class AeroassistVectorEnv(VectorEnv):
    """Native batched twin of :class:`AeroassistEnv`: numpy over the same physics function.

    Gymnasium 1.x next-step autoreset: the step after an episode ends resets that sub-env
    (its action is ignored, reward 0, flags False).  For the same entry conditions and actions
    it gives the scalar env's trajectories.  ``reset(options=...)`` takes the scalar env's keys
    with scalar or shape-``(num_envs,)`` values.  ``info`` holds arrays, with Gymnasium's
    ``_key`` masks for the end-of-episode keys (flat, and ``residuals`` nested).

    A dispersed truth: any float parameter of ``config.truth`` may be a 1-D array of length
    ``num_envs`` (e.g. ``Vehicle(ld_max=np.array([...]))``), one value per sub-env, kept by the
    sub-env across autoresets.  The nominal model stays scalar.
    """

    metadata = {"render_modes": [], "autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(
        self,
        num_envs: int = 1,
        task: str = "pullup",
        render_mode: str | None = None,
        config: EnvConfig | None = None,
        atmosphere: str | None = None,
        density_scale: float | None = None,
        max_episode_steps: int | None = None,
        **overrides: Any,
    ) -> None:
        if not (isinstance(num_envs, int) and num_envs >= 1):
            raise ValueError(f"num_envs must be an integer >= 1, got {num_envs!r}")
        if render_mode is not None:
            raise ValueError("the vector env does not render; use the scalar env")
        self.config = make_config(task, config, atmosphere, density_scale, **overrides)
        self.task = self.config.task
        self.nominal_model = self.config.nominal
        self.truth_model = self.config.truth_model
        if self.nominal_model.batch_size is not None:
            raise ValueError(
                "EnvConfig.nominal must have scalar parameters (it is what guidance knows)"
            )
        if self.truth_model.batch_size not in (None, num_envs):
            raise ValueError(
                f"EnvConfig.truth parameter arrays must have length num_envs={num_envs}, "
                f"got {self.truth_model.batch_size}"
            )
        self.num_envs = num_envs
        self.render_mode = None
        self.single_observation_space = _observation_space()
        self.single_action_space = _action_space()
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self.action_space = batch_space(self.single_action_space, num_envs)
        self._dt = self.config.control_dt_s / self.config.rk4_substeps
        self._v_max, self._h_lo, self._h_hi = _flyable_box(self.config, self._dt)
        self._reason_codes = [REASON_CODE[r] for r in event_reasons(self.config)]
        self._handoff = self.task == "cruise" and self.config.cruise_stop == "handoff"
        z = np.zeros(num_envs)
        self._state = (z.copy(), z.copy(), z.copy(), z.copy())
        self._time_s = z.copy()
        self._entry_velocity = z.copy()
        self._exit_altitude = np.full(num_envs, np.nan)
        self._target = np.full(num_envs, 70e3)
        self._max_abs_eta = z.copy()
        self._autoreset = np.zeros(num_envs, dtype=bool)
        # Step limit as gym.make's TimeLimit would apply it (make_vec passes the spec's value).
        self.max_episode_steps = max_episode_steps
        self._steps = np.zeros(num_envs, dtype=int)
        # Event values of the current states, carried from step to step (not recomputed).
        self._events = tuple(np.zeros(num_envs) for _ in self._reason_codes)

    def _target_altitude(self, v: np.ndarray, mask: np.ndarray, iterations: int) -> None:
        if self.task == "pullup":
            self._target = self._exit_altitude.copy()
            return
        h = cruise_altitude_m(v[mask], self.nominal_model, np, self._target[mask], iterations)
        self._target[mask] = np.where(np.isfinite(h), h, self.config.floor_altitude_m)

    def _reset_envs(self, mask: np.ndarray, options: dict[str, Any] | None) -> None:
        n = int(mask.sum())
        h, v, g, hf = _entry_from_options(self.config, options, self.np_random, n)
        for comp, val in zip(self._state, (np.zeros(n), v, g, h), strict=True):
            comp[mask] = val
        self._time_s[mask] = 0.0
        self._entry_velocity[mask] = v
        self._exit_altitude[mask] = hf
        self._max_abs_eta[mask] = 0.0
        self._steps[mask] = 0
        self._target[mask] = 70e3
        self._target_altitude(self._state[1], mask, 8)
        idx = np.flatnonzero(mask)
        fresh = event_values(
            tuple(x[idx] for x in self._state),
            self.config,
            self._exit_altitude[idx],
            self.truth_model.take(idx),
        )
        for arr, val in zip(self._events, fresh, strict=True):
            arr[idx] = val

    def _obs(self) -> np.ndarray:
        _, v, g, h = self._state
        return encode_observation(h, v, g, self._target, self._time_s)

    def _step_info(self, eta: np.ndarray) -> dict[str, Any]:
        rng, v, g, h = self._state
        info = {
            "altitude_m": h.copy(),
            "velocity_mps": v.copy(),
            "fpa_rad": g.copy(),
            "range_m": rng.copy(),
            "time_s": self._time_s.copy(),
            "eta": eta.copy(),
        }
        ones = np.ones(self.num_envs, dtype=bool)
        info.update({f"_{k}": ones for k in list(info)})
        return info

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        self._reset_envs(np.ones(self.num_envs, dtype=bool), options)
        self._autoreset[:] = False
        info = self._step_info(np.zeros(self.num_envs))
        return self._obs(), info

    def step(self, actions: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict]:
        n = self.num_envs
        a = _check_actions(actions, n)
        cfg, model = self.config, self.truth_model
        eta = a * model.vehicle.eta_max
        resetting = self._autoreset.copy()
        eta = np.where(resetting, 0.0, eta)
        v_before = self._state[1].copy()
        running = ~resetting
        reason = np.zeros(n, dtype=int)
        state = self._state
        ev_prev = self._events
        if self._handoff:
            # Entered (reset) inside the hand-off set: nothing to guide, hand off at once.
            reason[running & (ev_prev[0] >= 0.0)] = REASON_CODE["cruise"]
        for _ in range(cfg.rk4_substeps):
            active = running & (reason == 0)
            if not active.any():
                break
            with np.errstate(all="ignore"):  # a lane that breaks down ends below, quietly
                new = rk4_step(state, eta, self._dt, model, np)
                v1, h1 = new[1], new[3]
                finite = (v1 > 0.0) & (v1 <= self._v_max) & (h1 >= self._h_lo)
                finite &= (h1 <= self._h_hi) & np.isfinite(new[0] + new[2])
            if not finite.all():
                # Integration broke down (e.g. V -> 0; a non-finite state; or one no flight
                # reaches, _flyable_box): "crash".  Those lanes keep their last state (events
                # and the observation stay finite).
                reason[active & ~finite] = REASON_CODE["crash"]
                new = tuple(np.where(finite, x, s) for x, s in zip(new, state, strict=True))
            ev_new = event_values(new, cfg, self._exit_altitude, model)
            fired_any = np.zeros(n, dtype=bool)
            for i in range(len(self._reason_codes)):
                fired_any |= (ev_prev[i] < 0.0) & (ev_new[i] >= 0.0)
            graze = None  # per lane: a time in the step on the hand-off set (NaN: none)
            if self._handoff:
                near = active & finite & (ev_prev[0] < 0.0) & (ev_new[0] < 0.0)
                near &= np.maximum(ev_prev[0], ev_new[0]) > -1.0
                lanes = np.flatnonzero(near)
                if lanes.size:
                    tau_g = handoff_graze(
                        tuple(x[lanes] for x in state),
                        tuple(x[lanes] for x in new),
                        eta[lanes],
                        self._dt,
                        cfg,
                        model.take(lanes),
                    )
                    if np.isfinite(tau_g).any():
                        graze = np.full(n, np.nan)
                        graze[lanes] = tau_g
                        fired_any |= np.isfinite(graze)
            if active.all() and finite.all() and not fired_any.any():  # the common case
                self._time_s += self._dt
                state, ev_prev = new, ev_new
                continue
            best_tau = np.full(n, np.inf)
            best_state = tuple(x.copy() for x in new)
            for i, code in enumerate(self._reason_codes):
                fired = active & finite & (ev_prev[i] < 0.0) & (ev_new[i] >= 0.0)
                dt_lane = np.full(n, self._dt)
                if i == 0 and graze is not None:
                    grazed = np.isfinite(graze)
                    fired |= grazed
                    dt_lane[grazed] = graze[grazed]
                if not fired.any():
                    continue
                idx = np.flatnonzero(fired)

                sub_model = model.take(idx)

                def event(s: tuple, i: int = i, idx: np.ndarray = idx, m=sub_model) -> np.ndarray:
                    return event_values(s, cfg, self._exit_altitude[idx], m)[i]

                sub = tuple(x[idx] for x in state)
                tau, located = locate_crossing(sub, eta[idx], dt_lane[idx], event, sub_model)
                better = (tau < best_tau[idx]) & event_accepted(i, located, cfg, sub_model)
                sel = idx[better]
                best_tau[sel] = tau[better]
                reason[sel] = code
                for comp, loc in zip(best_state, located, strict=True):
                    comp[sel] = loc[better]
            stepped = active & finite
            ended = np.isfinite(best_tau)
            self._time_s += np.where(stepped, np.where(ended, best_tau, self._dt), 0.0)
            state = tuple(np.where(stepped, b, s) for b, s in zip(best_state, state, strict=True))
            ev_prev = tuple(np.where(stepped, e, p) for e, p in zip(ev_new, ev_prev, strict=True))
        self._state = state
        self._events = tuple(np.array(e, dtype=float) for e in ev_prev)  # writable copies
        terminated = reason != 0
        self._steps += running
        out_of_time = self._time_s >= cfg.max_time_s - 1e-9
        if self.max_episode_steps is not None:
            out_of_time |= self._steps >= self.max_episode_steps
        truncated = running & ~terminated & out_of_time
        reason[truncated] = REASON_CODE["timeout"]
        self._max_abs_eta = np.where(running, np.maximum(self._max_abs_eta, np.abs(eta)), 0.0)
        self._target_altitude(state[1], running, _TARGET_ITERATIONS)
        reward = np.where(running, -(v_before - state[1]) / cfg.reward_scale_mps, 0.0)
        info = self._step_info(eta)
        done = terminated | truncated
        if done.any():
            reward -= self._add_final_info(info, done, eta, reason) / cfg.reward_scale_mps
        if resetting.any():
            self._reset_envs(resetting, None)
        self._autoreset = done
        return self._obs(), reward, terminated, truncated, info

    def _add_final_info(
        self, info: dict[str, Any], done: np.ndarray, eta: np.ndarray, reason: np.ndarray
    ) -> np.ndarray:
        """Put the end-of-episode keys (masked by ``done``) into ``info``; return penalties."""
        idx = np.flatnonzero(done)
        scored = score_terminal(
            tuple(x[idx] for x in self._state),
            eta[idx],
            reason[idx],
            self.config,
            self._entry_velocity[idx],
            self._exit_altitude[idx],
            self.truth_model.take(idx),
        )
        n = self.num_envs

        def full(values: np.ndarray, fill: Any, dtype: Any) -> np.ndarray:
            out = np.full(n, fill, dtype=dtype)
            out[idx] = values
            return out

        info["velocity_loss_mps"] = full(scored.pop("velocity_loss_mps"), np.nan, float)
        info["maneuver_time_s"] = full(self._time_s[idx], np.nan, float)
        info["success"] = full(scored.pop("success"), False, bool)
        info["reason"] = full(
            np.array([REASONS[c] for c in reason[idx]], dtype=object), None, object
        )
        penalty = full(scored.pop("penalty_mps"), 0.0, float)
        info["penalty_mps"] = penalty
        info["max_abs_eta"] = full(self._max_abs_eta[idx], np.nan, float)
        residuals = {
            k: full(v, None, object) if v.dtype == object else full(v, np.nan, float)
            for k, v in scored.items()
        }
        residuals.update({f"_{k}": done.copy() for k in scored})
        info["residuals"] = residuals
        for key in ("velocity_loss_mps", "maneuver_time_s", "success", "reason", "penalty_mps"):
            info[f"_{key}"] = done.copy()
        info["_max_abs_eta"] = done.copy()
        info["_residuals"] = done.copy()
        return penalty


class AeroassistPullUpVectorEnv(AeroassistVectorEnv):
    """Vector twin of :class:`AeroassistPullUpEnv` (``gym.make_vec(..., "vector_entry_point")``)."""

    def __init__(self, num_envs: int = 1, render_mode: str | None = None, **kwargs: Any) -> None:
        super().__init__(num_envs, "pullup", render_mode=render_mode, **kwargs)


class AeroassistCruiseVectorEnv(AeroassistVectorEnv):
    """Vector twin of :class:`AeroassistCruiseEnv` (``gym.make_vec(..., "vector_entry_point")``)."""

    def __init__(self, num_envs: int = 1, render_mode: str | None = None, **kwargs: Any) -> None:
        super().__init__(num_envs, "cruise", render_mode=render_mode, **kwargs)

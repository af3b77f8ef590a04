"""The scalar Gymnasium env: :class:`AeroassistEnv`, the planar equations of motion (1)
integrated by RK4 with events located inside the step, and its task subclasses
:class:`AeroassistPullUpEnv` (terminal condition 7a) and :class:`AeroassistCruiseEnv` (22a-b),
whose docstrings are the envs' documentation (with the Version History).  Rendering is in
:mod:`aeroassist_env.render`.  Glue only: the physics is in :mod:`aeroassist_env.dynamics`, the
task logic in :mod:`aeroassist_env.tasks`, input checking in :mod:`aeroassist_env.inputs`; the
native vector twin is :mod:`aeroassist_env.vector_env`.
"""

from __future__ import annotations

import math
from typing import Any

import gymnasium as gym
import numpy as np

from aeroassist_env.config import EnvConfig
from aeroassist_env.cruise_altitude import float_solver
from aeroassist_env.dynamics import locate_crossing, rk4_step
from aeroassist_env.inputs import (
    _TARGET_ITERATIONS,
    _action_space,
    _entry_from_options,
    _flyable_box,
    _observation_space,
    _scalar_action,
    make_config,
)
from aeroassist_env.observation import _encode_floats
from aeroassist_env.render import TrajectoryRenderer
from aeroassist_env.tasks import (
    REASON_CODE,
    event_accepted,
    event_reasons,
    event_values,
    float_event_values,
    handoff_graze,
    handoff_graze_float,
    score_terminal,
)

__all__ = ["AeroassistEnv", "AeroassistPullUpEnv", "AeroassistCruiseEnv"]

_BROKEN = (math.nan,) * 4  # the scalar env's stand-in for a state math could not compute


def _locate_crossing_float(
    state0: tuple,
    eta: float,
    dt: float,
    event: Any,
    model: Any,
    time_tol_s: float = 1e-7,
    max_iter: int = 60,
) -> tuple[float, tuple]:
    """:func:`aeroassist_env.dynamics.locate_crossing` for one vehicle on floats: the same
    Illinois iteration, step for step, on RK4 steps of :func:`rk4_step` with ``math``.
    Returns (tau, state at tau)."""
    a, b = 0.0, dt
    fa = event(state0)
    fb = event(rk4_step(state0, eta, b, model, math))
    c, side = b, 0
    for _ in range(max_iter):
        denom = fb - fa
        c_new = b - fb * (b - a) / denom if denom != 0.0 else 0.5 * (a + b)
        c_new = min(max(c_new, a), b)  # np.clip (NaN stays NaN)
        converged = abs(c_new - c) <= time_tol_s
        c = c_new
        if converged:
            break
        fc = event(rk4_step(state0, eta, c, model, math))
        if fc >= 0.0:  # the crossing lies in [a, c]
            if side == 1:  # Illinois: halve the value kept at the stale end
                fa = 0.5 * fa
            fb, b, side = fc, c, 1
        else:
            if side == -1:
                fb = 0.5 * fb
            fa, a, side = fc, c, -1
    return c, rk4_step(state0, eta, c, model, math)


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
        # Constants of the step's hot path, read once (floats, bound functions).
        cfg = self.config
        self._eta_max = self.truth_model.vehicle.eta_max
        self._fpa_tol = cfg.cruise_fpa_tol_rad
        self._t_end = cfg.max_time_s - 1e-9
        self._event_ids = tuple(range(self._n_events))
        self._substeps = cfg.rk4_substeps
        self._reward_scale = cfg.reward_scale_mps
        self._floor = cfg.floor_altitude_m
        self._bind_solvers()
        self._state = (0.0, 0.0, 0.0, 0.0)
        self._events: tuple = ()
        self._time_s = 0.0
        self._entry_velocity = 0.0
        self._exit_altitude = math.nan
        self._target = 0.0
        self._done = True
        self._max_abs_eta = 0.0
        self._history: list[tuple[float, float, float]] = []
        self._renderer: TrajectoryRenderer | None = None

    # -- helpers -----------------------------------------------------------------------------
    _SOLVERS = ("_event_fn", "_truth_solve", "_target_solve")  # closures: rebuilt, not pickled

    def _bind_solvers(self) -> None:
        """The float closures of the hot path, constants bound: tasks.event_values and
        cruise_altitude.cruise_altitude_m (truth model; nominal for the cruise target)."""
        self._event_fn = float_event_values(self.config, self.truth_model)
        self._truth_solve = float_solver(self.truth_model)
        self._target_solve = None if self.task == "pullup" else float_solver(self.nominal_model)

    def __getstate__(self) -> dict[str, Any]:
        state = self.__dict__.copy()
        for name in self._SOLVERS:
            state.pop(name, None)
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)
        self._bind_solvers()

    def _target_altitude(self, v: float, iterations: int) -> float:
        if self.task == "pullup":
            return self._exit_altitude
        try:  # cruise_altitude.cruise_altitude_m(v, nominal, math, self._target, iterations)
            h = self._target_solve(v, self._target, iterations)  # type: ignore[misc]
        except (ArithmeticError, ValueError):  # an extreme speed: numpy would give NaN
            h = math.nan
        return h if math.isfinite(h) else self.config.floor_altitude_m

    def _obs(self) -> np.ndarray:
        _, v, g, h = self._state
        return _encode_floats(h, v, g, self._target, self._time_s)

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
        self._events = self._event_fn(self._state, hf)  # tasks.event_values
        self._done = False
        self._max_abs_eta = 0.0
        self._history = [(0.0, h, math.nan)]
        info = self._step_info(0.0)
        info["exit_altitude_m"] = hf
        return self._obs(), info

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        if self._done:
            raise RuntimeError("step() called on a finished episode: call reset() first")
        # The hot path: constants read once (__init__), floats throughout, the physics in
        # dynamics.rk4_step, the events in tasks.float_event_values.
        if type(action) is np.ndarray and action.shape == (1,) and action.dtype.kind == "f":
            a = action.item()  # inputs._scalar_action's fast path, inlined
            if type(a) is not float:  # longdouble
                a = float(a)
            if not -1.0 <= a <= 1.0:
                if not math.isfinite(a):
                    raise ValueError(f"action must be finite, got {action!r}")
                a = -1.0 if a < -1.0 else 1.0
        else:
            a = _scalar_action(action)
        eta = a * self._eta_max
        if abs(eta) > self._max_abs_eta:
            self._max_abs_eta = abs(eta)
        state = self._state
        v_before = state[1]
        ev_prev = self._events  # the event values of the current state, kept from last step
        model, dt, hf, time_s = self.truth_model, self._dt, self._exit_altitude, self._time_s
        v_max, h_lo, h_hi, event_fn = self._v_max, self._h_lo, self._h_hi, self._event_fn
        isfinite = math.isfinite
        reason = ""
        if self._handoff and ev_prev[0] >= 0.0:
            # Entered (reset) inside the hand-off set: nothing to guide, hand off at once.
            reason = "cruise"
        for _ in range(0 if reason else self._substeps):
            try:
                new = rk4_step(state, eta, dt, model, math)
            except (ArithmeticError, ValueError):  # math's overflow / domain / zero division
                new = _BROKEN
            if not (
                0.0 < new[1] <= v_max
                and h_lo <= new[3] <= h_hi
                and isfinite(new[2])
                and isfinite(new[0])
            ):
                # Integration broke down (e.g. V -> 0; a non-finite state, where math raises
                # and numpy gives inf/NaN; or one no flight reaches, _flyable_box): "crash".
                reason = "crash"
                break
            try:
                ev_new = event_fn(new, hf)  # tasks.event_values on floats
            except (ArithmeticError, ValueError):
                ev_new = self._event_values_numpy(new)
            fired = None
            for i in self._event_ids:
                if ev_prev[i] < 0.0 <= ev_new[i]:
                    if fired is None:
                        fired = [i]
                    else:
                        fired.append(i)
            graze = math.nan
            if self._handoff and (fired is None or fired[0] != 0):
                g0, g1, tol = state[2], new[2], self._fpa_tol
                if (g0 if g0 < g1 else g1) <= tol and (g1 if g0 < g1 else g0) >= -tol:
                    # The band is visited (tasks.handoff_band_visited): through the set with
                    # both ends outside it (tasks.handoff_graze)?
                    graze = self._graze(state, new, eta)
                    if isfinite(graze):
                        fired = [0] if fired is None else fired + [0]
            if fired is not None:
                reason, tau, located = self._locate(state, eta, fired, graze)
                if reason:
                    time_s += tau
                    state = located
                    break
            state, ev_prev = new, ev_new
            time_s += dt
        self._state = state
        self._events = ev_prev
        self._time_s = time_s
        terminated = reason != ""
        truncated = not terminated and time_s >= self._t_end
        if truncated:
            reason = "timeout"
        rng, v, g, h = state
        target = self._target
        if self._target_solve is not None:  # the cruise target (the pull-up's is fixed)
            try:  # self._target_altitude(v, _TARGET_ITERATIONS)
                target = self._target_solve(v, target, _TARGET_ITERATIONS)
            except (ArithmeticError, ValueError):  # an extreme speed: numpy would give NaN
                target = math.nan
            if not isfinite(target):
                target = self._floor
            self._target = target
        reward = -(v_before - v) / self._reward_scale
        info = {
            "altitude_m": h,
            "velocity_mps": v,
            "fpa_rad": g,
            "range_m": rng,
            "time_s": time_s,
            "eta": eta,
        }
        self._history.append((time_s, h, eta))
        if reason:
            self._done = True
            final = self._final_info(eta, reason)
            reward -= final["penalty_mps"] / self._reward_scale
            info.update(final)
        return _encode_floats(h, v, g, target, time_s), reward, terminated, truncated, info

    def _graze(self, state: tuple, new: tuple, eta: float) -> float:
        """tasks.handoff_graze of one step on floats (numpy where math raised)."""
        try:
            return handoff_graze_float(
                state, new, eta, self._dt, self.config, self.truth_model, self._truth_solve
            )
        except (ArithmeticError, ValueError):
            with np.errstate(all="ignore"):
                return float(
                    handoff_graze(
                        tuple(np.array([x]) for x in state),
                        tuple(np.array([x]) for x in new),
                        np.array([eta]),
                        self._dt,
                        self.config,
                        self.truth_model,
                    )[0]
                )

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
        is then sought in [0, graze_s]).  On floats (:func:`_locate_crossing_float`); on numpy
        arrays (:func:`aeroassist_env.dynamics.locate_crossing`) where math raised."""
        try:
            return self._locate_with(state, eta, fired, graze_s, True)
        except (ArithmeticError, ValueError):
            with np.errstate(all="ignore"):
                return self._locate_with(state, eta, fired, graze_s, False)

    def _locate_with(
        self, state: tuple, eta: float, fired: list[int], graze_s: float, floats: bool
    ) -> tuple[str, float, tuple]:
        cfg, truth, hf = self.config, self.truth_model, self._exit_altitude
        arrays = None if floats else tuple(np.array([x]) for x in state)
        best = (math.inf, "", state)
        for i in fired:
            dt = graze_s if (i == 0 and math.isfinite(graze_s)) else self._dt
            if floats:

                def event_f(s: tuple, i: int = i) -> float:
                    return self._event_fn(s, hf)[i]

                tau, located = _locate_crossing_float(state, eta, dt, event_f, truth)
                if tau < best[0] and event_accepted(i, located, cfg, truth):
                    best = (tau, self._reasons[i], located)
                continue

            def event(s: tuple, i: int = i) -> np.ndarray:
                return event_values(s, cfg, hf, truth)[i]

            tau_a, loc = locate_crossing(arrays, np.array([eta]), dt, event, truth)
            if tau_a[0] < best[0] and event_accepted(i, loc, cfg, truth)[0]:
                best = (float(tau_a[0]), self._reasons[i], tuple(float(x[0]) for x in loc))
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
        if self._renderer is None:  # built on first use: the figure is reused for every frame
            self._renderer = TrajectoryRenderer(self.task, self.truth_model.vehicle.eta_max)
        return self._renderer.frame(self._history)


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
    Per step as the pull-up.  A success carries no penalty, so its return is minus the
    velocity loss, the exact solver's objective.  v1 (``"handoff"``): every miss is penalized by
    ``cruise_miss_penalty_mps`` (100 m/s) per unit of distance from the hand-off set in the
    normalized coordinates (|err| / tol_h, |gamma| / tol_g), capped at 20 units
    (:func:`aeroassist_env.tasks.handoff_distance`), plus ``failure_penalty_mps`` (2000 m/s)
    for crash, skip-out and timeout; all divided by ``reward_scale_mps``.  v0 (``"apex"``): a
    cruise end that misses the condition costs ``cruise_penalty_mps_per_km`` (200 m/s) per km
    of altitude error; crash, skip-out and timeout ``failure_penalty_mps``.

    ## Starting State
    Without options: h_i ~ U(70, 100) km, V_i ~ U(8800, 9200) m/s, gamma_i within +-0.005 rad
    of the line from -0.035 rad at 70 km to -0.065 rad at 100 km (the paper's Table 2 pairs).
    Options as the pull-up, without ``exit_altitude_m``.  An entry already inside the
    hand-off set ends at the first step (success, zero loss).

    ## Episode End
    ``cruise_stop="handoff"`` (v1, the default): guidance until the state can be handed off to
    an altitude-hold / max-L/D cruise controller.  Success (reason ``"cruise"``) at the first
    instant |h - h_cr(V)| <= ``cruise_altitude_tol_m`` (500 m) and |gamma| <=
    ``cruise_fpa_tol_rad`` (2e-3 rad), h_cr(V) the cruise altitude of the current speed by the
    exact (22b) on the truth model; the entry is located inside the control step, also when the
    state passes through a corner of the set within one step.  Why these defaults: 2e-3 rad is
    about 1.5x the order-epsilon terminal angle 4 A1 eps / A2 = 1.3e-3 rad of the paper's laws,
    and 500 m covers the 0.2-0.4 km offset between their approximate cruise condition (23) and
    the exact (22b).  Misses: ``"apex"`` (the top of a climb outside the set) and
    ``"overshoot"`` (climbing, or starting to climb, more than ``cruise_overshoot_m`` = 1 km
    above h_cr).  ``cruise_stop="apex"`` (v0): reason ``"cruise"`` at the first gamma = 0
    crossing within ``cruise_altitude_tol_m`` (250 m in v0) of h_cr (success), or at the top of
    a climb / 1 km above h_cr (misses).  ``cruise_stop="first-upward"``: at the first upward
    gamma = 0 crossing.  Also terminated on crash or skip-out; truncated at ``max_time_s``.
    The final ``residuals`` hold ``cruise_condition_residual`` ((V/r - g/V) / ((1/2) rho V S
    C_L*/m) - 1), ``cruise_altitude_error_m``, ``cruise_altitude_m`` (truth model),
    ``fpa_rad``, ``final_eta`` and, v1, ``handoff_distance`` (0 on a success) and
    ``handoff_boundary`` (``"altitude"`` or ``"fpa"``: the boundary crossed on entering the
    set; ``"none"`` for a miss).

    ## Arguments
    As :class:`AeroassistPullUpEnv` (``exit_altitude_m`` is ignored), plus
    ``cruise_altitude_tol_m``, ``cruise_fpa_tol_rad``, ``cruise_overshoot_m``,
    ``cruise_miss_penalty_mps``, ``cruise_stop`` (:class:`aeroassist_env.config.EnvConfig`).

    ## Version History
    * v1: the cruise as a hand-off task (``cruise_stop="handoff"``, 500 m / 2e-3 rad, misses
      scored by their distance from the set).  Under v0 the paper's laws, which settle on the
      max-L/D glide at gamma ~ +1.3e-3 rad and never null gamma, missed every Table 2 case and
      ~98 % of random entries, scored where that glide crossed the +1 km overshoot surface.
      Numerical fix within v1 (and v0), same rules: the observation's cruise altitude (22b) is
      now solved to convergence (analytic slope, warm-started); the earlier one-step
      finite-difference value was off by up to one float32 step in normal flight and by
      0.25-1 m in dives near circular speed, where it could also fall back to the floor.
      Episode ends and reasons were unchanged on 14 configurations x random and feedback
      actions (~128k steps); feedback policies' trajectories moved by ~1e-9 relative.
    * v0: initial release (stopping rule "apex", tolerance 250 m); still registered
      (``gym.make("aeroassist_env:AeroassistCruise-v0")``) with those settings.
    """

    def __init__(self, render_mode: str | None = None, **kwargs: Any) -> None:
        super().__init__("cruise", render_mode=render_mode, **kwargs)

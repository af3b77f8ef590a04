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
from aeroassist_env.observation import encode_observation
from aeroassist_env.render import TrajectoryRenderer
from aeroassist_env.tasks import (
    REASON_CODE,
    cruise_altitude_m,
    event_accepted,
    event_reasons,
    event_values,
    handoff_band_visited,
    handoff_graze,
    score_terminal,
)

__all__ = ["AeroassistEnv", "AeroassistPullUpEnv", "AeroassistCruiseEnv"]

_BROKEN = (math.nan,) * 4  # the scalar env's stand-in for a state math could not compute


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
        self._renderer: TrajectoryRenderer | None = None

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
            if self._handoff and 0 not in fired and handoff_band_visited(state[2], new[2], cfg):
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
    * v0: initial release (stopping rule "apex", tolerance 250 m); still registered
      (``gym.make("aeroassist_env:AeroassistCruise-v0")``) with those settings.
    """

    def __init__(self, render_mode: str | None = None, **kwargs: Any) -> None:
        super().__init__("cruise", render_mode=render_mode, **kwargs)

"""Task logic: terminal events, residuals, rewards (pure functions); the configuration they
read (:class:`EnvConfig`) is in :mod:`aeroassist_env.config`.

Two maneuvers from the paper:

* ``"pullup"``: exit at a specified altitude h_f (terminal condition 7a); the episode ends
  when the vehicle climbs back up through h_f.
* ``"cruise"``: guidance to an optimal cruise altitude (22a-b).  The paper never says when its
  cruise simulations stopped (``NOTES.md`` item 7).  The cruise condition is the max-L/D
  condition (22b) in its exact dimensional form: at gamma = 0 with eta = -1, dgamma/dt = 0, i.e.

      (1/2) rho(h) V S C_L* / m = V / r - g / V.

  The residual reported is ``(V/r - g/V) / ((1/2) rho V S C_L*/m) - 1`` (0 on the cruise
  condition; > 0 means the vehicle is too high, the lift at eta = -1 too weak), and the
  altitude error is h minus the cruise altitude implied by the current speed
  (:func:`cruise_altitude_m`, truth model).  Stopping rule (``EnvConfig.cruise_stop``):

  - ``"handoff"`` (default, ``AeroassistCruise-v1``): guidance until the state can be handed
    off to an altitude-hold / max-L/D cruise controller.  The hand-off set is
    ``|h - h_cr(V)| <= cruise_altitude_tol_m`` (500 m) and ``|gamma| <= cruise_fpa_tol_rad``
    (2e-3 rad).  The episode ends, successfully, at the first instant the state enters it (the
    entry is located inside the control step; ``handoff_boundary`` tells which boundary was
    crossed last: ``"altitude"`` or ``"fpa"``).  Why these tolerances: 2e-3 rad is about 1.5x
    the order-epsilon flight-path angle 4 A1 eps / A2 = 1.3e-3 rad on which the paper's laws
    settle (they approach gamma = 0 only to that order), and 500 m covers the offset between
    the laws' approximate cruise condition (23) and the exact (22b), 0.2-0.4 km on the paper's
    cases.  Misses, scored by the distance from the set in the two normalized coordinates
    (:func:`handoff_distance`): ``"apex"``, the top of a climb (gamma = 0 crossed downward)
    outside the set, the vehicle turned back down without reaching it; ``"overshoot"``,
    climbing through ``cruise_overshoot_m`` above the cruise altitude; plus crash, skip-out
    and timeout.  The bottom of a dive (gamma = 0 crossed upward, 1.3-4.1 km below the
    cruise altitude on the paper's entries) ends nothing.
  - ``"apex"`` (``AeroassistCruise-v0``): the episode ends at the first crossing of gamma = 0
    (22a), in either direction, where ``|altitude error| <= cruise_altitude_tol_m`` (250 m in
    v0; success); otherwise at the first *downward* crossing, the top of a climb (failure,
    scored), or when the vehicle climbs ``cruise_overshoot_m`` (1 km) above the cruise
    altitude (failure, scored).  Every end is reported as reason ``"cruise"``.  (Why v1
    replaced it: the env's Version History.)
  - ``"first-upward"``: the episode ends at the first upward crossing of gamma = 0 and is
    scored there (success if within tolerance).  From the paper's Table 2 entries the bottom
    of the dive lies 1.3-4.1 km below the cruise altitude *even with eta = eta_max held from
    entry*, so no policy, the optimum included, can succeed (``tests/test_env.py``).

Failures common to both: crash (the altitude floor), skip-out (leaving the sensible atmosphere
at the skip-out altitude without meeting the task), timeout (a truncation, not a termination).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

# Configuration names, re-exported: controllers, training, eval and tests import them from here
# (``from aeroassist_env.tasks import EnvConfig, ...``).
from aeroassist_env.config import (
    CRUISE_ENVELOPE,
    CRUISE_STOPS,
    CRUISE_V0_KWARGS,
    MAX_ALTITUDE_M,
    MAX_ENTRY_VELOCITY_MPS,
    MAX_RK4_STEP_S,
    PULLUP_ENVELOPE,
    TASKS,
    EntryEnvelope,
    EnvConfig,
    validate_entry,
)
from aeroassist_env.cruise_altitude import cruise_altitude_m, float_solver
from aeroassist_env.dynamics import State
from aeroassist_env.params import Model
from aeroassist_env.types import FloatOrArray

__all__ = [
    "REASONS",
    "REASON_CODE",
    "TASK_END_REASONS",
    "HANDOFF_BOUNDARIES",
    "HANDOFF_DISTANCE_CAP",
    "event_values",
    "float_event_values",
    "event_reasons",
    "event_accepted",
    "handoff_distance",
    "handoff_band_visited",
    "handoff_graze",
    "handoff_graze_float",
    "handoff_margin",
    "score_terminal",
    # re-exported from aeroassist_env.config
    "TASKS",
    "CRUISE_STOPS",
    "CRUISE_V0_KWARGS",
    "MAX_ENTRY_VELOCITY_MPS",
    "MAX_ALTITUDE_M",
    "MAX_RK4_STEP_S",
    "EntryEnvelope",
    "EnvConfig",
    "PULLUP_ENVELOPE",
    "CRUISE_ENVELOPE",
    "validate_entry",
]

# Termination reasons; index 0 means "still flying".  "apex" and "overshoot" are the v1
# ("handoff") cruise misses; v0 ("apex", "first-upward") ends every cruise episode as "cruise".
REASONS = ("", "exit", "cruise", "crash", "skip-out", "timeout", "apex", "overshoot")
REASON_CODE = {name: i for i, name in enumerate(REASONS)}
# Reasons that end an episode by the task's own rule (success or a scored miss), not a failure.
TASK_END_REASONS = ("exit", "cruise", "apex", "overshoot")
# Which boundary of the hand-off set the state crossed on entering it (``handoff_boundary``).
HANDOFF_BOUNDARIES = ("altitude", "fpa", "none")
HANDOFF_DISTANCE_CAP = 20.0  # normalized units (10 km of altitude at the default 500 m)


def event_reasons(cfg: EnvConfig) -> tuple[str, ...]:
    """Termination reason of each entry of :func:`event_values`."""
    if cfg.task == "pullup":
        return ("exit", "crash", "skip-out")
    if cfg.cruise_stop == "handoff":
        return ("cruise", "apex", "overshoot", "crash", "skip-out")
    if cfg.cruise_stop == "apex":
        return ("cruise", "cruise", "cruise", "crash", "skip-out")
    return ("cruise", "crash", "skip-out")


def event_values(
    state: State, cfg: EnvConfig, exit_altitude_m: Any, truth: Model | None = None
) -> tuple[Any, ...]:
    """Event functions: an event occurs when one crosses 0 upward (see :func:`event_reasons`).

    Pull-up: ``h - h_f`` (climbing through the exit altitude).  Cruise, ``"handoff"``: the
    hand-off margin (:func:`handoff_margin`, >= 0 inside the set), ``-gamma`` (the top of a
    climb) and the overshoot value below.  Cruise, ``"first-upward"``: ``gamma`` (upward
    crossing of gamma = 0, constraint 22a).  Cruise, ``"apex"``: ``gamma`` (kept only within
    the tolerance, :func:`event_accepted`), ``-gamma`` (the top of a climb) and
    ``err - overshoot`` with ``err = h - h_cruise(V)`` (climbing through
    ``cruise_overshoot_m`` above the cruise altitude: it overshot without levelling off).  Then
    crash ``floor - h`` and skip-out ``h - h_skip``.  Floats or numpy arrays.
    """
    _, v, gamma, h = state
    crash, skip = cfg.floor_altitude_m - h, h - cfg.skip_altitude_m
    if cfg.task == "pullup":
        return h - exit_altitude_m, crash, skip
    if cfg.cruise_stop == "first-upward":
        return gamma, crash, skip
    truth = cfg.truth_model if truth is None else truth
    over = _overshoot_value(v, gamma, h, cfg, truth)
    if cfg.cruise_stop == "handoff":
        return handoff_margin(v, gamma, h, cfg, truth), -gamma, over, crash, skip
    return gamma, -gamma, over, crash, skip


def float_event_values(cfg: EnvConfig, truth: Model | None = None) -> Any:
    """``events(state, exit_altitude_m)``: :func:`event_values` on floats for one configuration
    and truth model, with their constants and the cruise-altitude solver bound once, and the
    cruise altitude solved once per state (the scalar env's per-step events; same values)."""
    truth = cfg.truth_model if truth is None else truth
    floor, top = cfg.floor_altitude_m, cfg.skip_altitude_m
    if cfg.task == "pullup":

        def pullup(state: State, exit_altitude_m: float) -> tuple[float, ...]:
            h = state[3]
            return h - exit_altitude_m, floor - h, h - top

        return pullup
    if cfg.cruise_stop == "first-upward":

        def first_upward(state: State, exit_altitude_m: float) -> tuple[float, ...]:
            h = state[3]
            return state[2], floor - h, h - top

        return first_upward
    solve = float_solver(truth)
    tol_h, tol_g, overshoot = (
        cfg.cruise_altitude_tol_m,
        cfg.cruise_fpa_tol_rad,
        cfg.cruise_overshoot_m,
    )
    weight, isfinite = _OVERSHOOT_FPA_WEIGHT_M, math.isfinite
    handoff = cfg.cruise_stop == "handoff"

    def cruise(state: State, exit_altitude_m: float) -> tuple[float, ...]:
        _, v, gamma, h = state
        err = math.nan
        if gamma <= 0.0:  # _overshoot_value
            over = weight * gamma
        else:
            err = h - solve(v, h, 3)
            over = min(err - overshoot, weight * gamma) if isfinite(err) else -1.0
        if not handoff:
            return gamma, -gamma, over, floor - h, h - top
        margin = 1.0 - abs(gamma) / tol_g  # handoff_margin
        if not margin < 0.0:  # (NaN included, as handoff_margin)
            if gamma <= 0.0:
                err = h - solve(v, h, 3)
            margin = min(1.0 - abs(err) / tol_h, margin) if isfinite(err) else -1.0
        return margin, -gamma, over, floor - h, h - top

    return cruise


def handoff_margin(
    v: FloatOrArray, gamma: FloatOrArray, h: FloatOrArray, cfg: EnvConfig, truth: Model
) -> FloatOrArray:
    """min(1 - |err| / tol_h, 1 - |gamma| / tol_g): >= 0 exactly on the hand-off set.

    ``err = h - h_cr(V)`` (truth model).  The cruise altitude, a Newton solve, is computed only
    where |gamma| <= tol_g; elsewhere the value is ``1 - |gamma| / tol_g`` (< 0), which has the
    same sign as the full margin, so the first entry into the set (a sign change) is located
    at the same instant.  Floats or numpy arrays.
    """
    tol_h, tol_g = cfg.cruise_altitude_tol_m, cfg.cruise_fpa_tol_rad
    if isinstance(v, float):
        m_g = 1.0 - abs(gamma) / tol_g
        if m_g < 0.0:
            return m_g
        err = h - cruise_altitude_m(v, truth, math, guess_m=h, iterations=3)
        if not math.isfinite(err):
            return -1.0
        return min(1.0 - abs(err) / tol_h, m_g)
    val = 1.0 - np.abs(np.asarray(gamma, dtype=float)) / tol_g
    near = np.flatnonzero(val >= 0.0)
    if near.size:
        sub = truth.take(near) if truth.batch_size is not None else truth
        err = h[near] - cruise_altitude_m(v[near], sub, np, guess_m=h[near], iterations=3)
        val[near] = np.where(
            np.isfinite(err), np.minimum(1.0 - np.abs(err) / tol_h, val[near]), -1.0
        )
    return val


def handoff_band_visited(g0: FloatOrArray, g1: FloatOrArray, cfg: EnvConfig) -> FloatOrArray:
    """Whether a step from flight-path angle ``g0`` to ``g1`` can touch the band
    |gamma| <= tol_g (gamma is monotone over a step): the cheap first test of
    :func:`handoff_graze`.  Floats or numpy arrays."""
    tol_g = cfg.cruise_fpa_tol_rad
    if isinstance(g0, float):
        return min(g0, g1) <= tol_g and max(g0, g1) >= -tol_g
    return (np.minimum(g0, g1) <= tol_g) & (np.maximum(g0, g1) >= -tol_g)


def handoff_graze(
    state0: State, state1: State, eta: np.ndarray, dt: float, cfg: EnvConfig, truth: Model
) -> np.ndarray:
    """Where a control step may pass *through* the hand-off set with both ends outside it.

    The set is an intersection of two bands, so the state can enter it and leave it within one
    step (the altitude band left as the flight-path-angle band is entered; the optimum meets
    the set at such a grazing corner): a sign check of the margin at the step's ends misses
    that.  Each of the four half-plane constraints (gamma <= tol_g, gamma >= -tol_g,
    err <= tol_h, err >= -tol_h) is nearly linear over a step (the fastest motion, the
    altitude/flight-path oscillation, has a period of ~300 s), so the time where all four hold
    is predicted from their end values, and the margin is evaluated there on the RK4 solution.

    Parameters: the step's start and end states (numpy arrays of the lanes to check), the held
    eta, the step length.  Returns per lane a time ``tau`` in (0, dt] at which the state is on
    the set (margin >= 0), or NaN where the step does not touch it; the first entry then lies
    in [0, tau] (:func:`aeroassist_env.dynamics.locate_crossing`).
    """
    from aeroassist_env.dynamics import rk4_step

    tol_h, tol_g = cfg.cruise_altitude_tol_m, cfg.cruise_fpa_tol_rad
    g0, g1 = np.asarray(state0[2], dtype=float), np.asarray(state1[2], dtype=float)
    n = g0.shape[0]
    out = np.full(n, np.nan)
    # Cheap prefilter: the flight-path-angle band is visited during the step.
    visits = handoff_band_visited(g0, g1, cfg)
    idx = np.flatnonzero(visits)
    if idx.size == 0:
        return out
    sub = truth.take(idx) if truth.batch_size is not None else truth
    s0 = tuple(np.asarray(x, dtype=float)[idx] for x in state0)
    s1 = tuple(np.asarray(x, dtype=float)[idx] for x in state1)
    e0 = s0[3] - cruise_altitude_m(s0[1], sub, np, guess_m=s0[3], iterations=3)
    e1 = s1[3] - cruise_altitude_m(s1[1], sub, np, guess_m=s1[3], iterations=3)
    lo, hi = np.zeros(idx.size), np.ones(idx.size)
    for f0, f1 in (
        (tol_g - g0[idx], tol_g - g1[idx]),
        (g0[idx] + tol_g, g1[idx] + tol_g),
        (tol_h - e0, tol_h - e1),
        (e0 + tol_h, e1 + tol_h),
    ):
        # f(s) = f0 + s (f1 - f0) >= 0 on [0, 1]: an interval [lo, hi] (empty if lo > hi).
        slope = f1 - f0
        with np.errstate(divide="ignore", invalid="ignore"):
            root = np.where(slope != 0.0, -f0 / slope, np.nan)
        lo = np.where((f0 < 0.0) & (slope > 0.0), np.maximum(lo, root), lo)
        hi = np.where((f0 >= 0.0) & (slope < 0.0), np.minimum(hi, root), hi)
        never = (f0 < 0.0) & (f1 < 0.0) | ~np.isfinite(f0 + f1)
        lo = np.where(never, np.inf, lo)
    cand = np.flatnonzero(lo <= hi)
    if cand.size == 0:
        return out
    tau = 0.5 * (lo[cand] + hi[cand]) * dt
    tau = np.clip(tau, 1e-9, dt)
    sub_c = sub.take(cand) if sub.batch_size is not None else sub
    mid = rk4_step(tuple(x[cand] for x in s0), np.asarray(eta)[idx[cand]], tau, sub_c, np)
    inside = handoff_margin(mid[1], mid[2], mid[3], cfg, sub_c) >= 0.0
    out[idx[cand[inside]]] = tau[inside]
    return out


def handoff_graze_float(
    state0: State,
    state1: State,
    eta: float,
    dt: float,
    cfg: EnvConfig,
    truth: Model,
    solve: Any = None,
) -> float:
    """:func:`handoff_graze` for one lane on floats (the scalar env): the same tests in the same
    order, the RK4 state at ``tau`` and the cruise altitudes on ``math`` (``solve``: the truth
    model's float solver, :func:`float_solver`, if already built).  Returns ``tau`` or NaN."""
    from aeroassist_env.dynamics import rk4_step

    tol_h, tol_g = cfg.cruise_altitude_tol_m, cfg.cruise_fpa_tol_rad
    g0, g1 = state0[2], state1[2]
    if not handoff_band_visited(g0, g1, cfg):
        return math.nan
    solve = float_solver(truth) if solve is None else solve
    e0 = state0[3] - solve(state0[1], state0[3], 3)
    e1 = state1[3] - solve(state1[1], state1[3], 3)
    lo, hi = 0.0, 1.0
    for f0, f1 in (
        (tol_g - g0, tol_g - g1),
        (g0 + tol_g, g1 + tol_g),
        (tol_h - e0, tol_h - e1),
        (e0 + tol_h, e1 + tol_h),
    ):
        slope = f1 - f0
        if f0 < 0.0 and slope > 0.0:
            lo = max(lo, -f0 / slope)
        if f0 >= 0.0 and slope < 0.0:
            hi = min(hi, -f0 / slope)
        if (f0 < 0.0 and f1 < 0.0) or not math.isfinite(f0 + f1):
            lo = math.inf
    if not lo <= hi:
        return math.nan
    tau = min(max(0.5 * (lo + hi) * dt, 1e-9), dt)
    _, v, gamma, h = rk4_step(state0, eta, tau, truth, math)
    margin = 1.0 - abs(gamma) / tol_g  # handoff_margin >= 0
    if not margin >= 0.0:
        return math.nan
    err = h - solve(v, h, 3)
    inside = math.isfinite(err) and min(1.0 - abs(err) / tol_h, margin) >= 0.0
    return tau if inside else math.nan


def handoff_distance(err_m: FloatOrArray, gamma_rad: FloatOrArray, cfg: EnvConfig) -> np.ndarray:
    """Distance from the hand-off set in the normalized coordinates (|err|/tol_h, |gamma|/tol_g):
    ``hypot(max(0, |err|/tol_h - 1), max(0, |gamma|/tol_g - 1))``; 0 on the set (numpy).

    Capped at :data:`HANDOFF_DISTANCE_CAP` units (a non-finite altitude error, a speed below
    circular with no cruise altitude, counts as the cap), so that a skip-out 60 km above the
    set is not scored as 120 units.
    """
    e = np.abs(np.asarray(err_m, dtype=float)) / cfg.cruise_altitude_tol_m - 1.0
    g = np.abs(np.asarray(gamma_rad, dtype=float)) / cfg.cruise_fpa_tol_rad - 1.0
    d = np.hypot(np.maximum(e, 0.0), np.maximum(g, 0.0))
    return np.where(np.isfinite(d), np.minimum(d, HANDOFF_DISTANCE_CAP), HANDOFF_DISTANCE_CAP)


_OVERSHOOT_FPA_WEIGHT_M = 1e5  # m per rad: makes gamma commensurate with an altitude error


def _overshoot_value(v: Any, gamma: Any, h: Any, cfg: EnvConfig, truth: Model) -> Any:
    """min(err - overshoot, K gamma): >= 0 only when climbing AND past the overshoot altitude.

    Continuous (so the crossing can be located) and cheap: the cruise altitude, a Newton
    solve, is only computed where gamma > 0.
    """
    if isinstance(v, float):
        if gamma <= 0.0:
            return _OVERSHOOT_FPA_WEIGHT_M * gamma
        err = h - cruise_altitude_m(v, truth, math, guess_m=h, iterations=3)
        if not math.isfinite(err):
            return _OVERSHOOT_FPA_WEIGHT_M * gamma if gamma <= 0.0 else -1.0
        return min(err - cfg.cruise_overshoot_m, _OVERSHOOT_FPA_WEIGHT_M * gamma)
    val = _OVERSHOOT_FPA_WEIGHT_M * np.asarray(gamma, dtype=float)
    pos = np.flatnonzero(val > 0.0)
    if pos.size:
        sub = truth.take(pos) if truth.batch_size is not None else truth
        err = h[pos] - cruise_altitude_m(v[pos], sub, np, guess_m=h[pos], iterations=3)
        val[pos] = np.where(
            np.isfinite(err), np.minimum(err - cfg.cruise_overshoot_m, val[pos]), -1.0
        )
    return val


def event_accepted(index: int, state: State, cfg: EnvConfig, truth: Model) -> Any:
    """Whether located event ``index`` ends the episode (numpy arrays of located states, or
    floats: a bool).

    ``"apex"`` rule: an upward gamma = 0 crossing (the bottom of a dive) ends the episode only
    within ``cruise_altitude_tol_m`` of the cruise altitude, and passing ``cruise_overshoot_m``
    above it ends it only while climbing (gamma > 0).  ``"handoff"``: the overshoot event also
    fires at the bottom of a dive that lies above the overshoot altitude (gamma = 0 crossed
    upward there: the vehicle starts to climb already too high), so its located gamma ~ 0 is
    accepted.
    """
    _, v, gamma, h = state
    scalar = isinstance(h, float)  # the scalar env: a bool
    if cfg.task == "cruise" and cfg.cruise_stop == "apex":
        if index == 0:
            if scalar:
                err = h - cruise_altitude_m(v, truth, math, guess_m=h)
                return math.isfinite(err) and abs(err) <= cfg.cruise_altitude_tol_m
            err = h - cruise_altitude_m(v, truth, np, guess_m=h)
            return np.isfinite(err) & (np.abs(err) <= cfg.cruise_altitude_tol_m)
        if index == 2:
            return gamma > 0.0 if scalar else np.asarray(gamma) > 0.0
    return True if scalar else np.ones(np.shape(h), dtype=bool)


def score_terminal(
    state: State,
    eta: np.ndarray,
    reason: np.ndarray,
    cfg: EnvConfig,
    entry_velocity_mps: np.ndarray,
    exit_altitude_m: np.ndarray,
    truth: Model | None = None,
) -> dict[str, np.ndarray]:
    """Terminal residuals, success and penalty (in m/s) for a batch of finished episodes.

    Parameters
    ----------
    state : tuple of arrays (n,)
        Final (located) state.
    eta : array (n,)
        Normalized lift coefficient applied at the end.
    reason : array of int (n,)
        Codes into :data:`REASONS`.
    truth : Model, optional
        The simulated model for these episodes (default ``cfg.truth_model``; pass the
        sub-env subset of a dispersed truth).

    Returns
    -------
    dict of arrays
        ``velocity_loss_mps``, ``success``, ``penalty_mps`` and the task's residuals:
        pull-up ``exit_altitude_error_m``, ``final_fpa_rad``; cruise
        ``cruise_condition_residual``, ``cruise_altitude_error_m``, ``cruise_altitude_m``,
        ``fpa_rad``, ``final_eta``, and for ``"handoff"`` also ``handoff_distance`` (0 on a
        success) and ``handoff_boundary`` (object array of :data:`HANDOFF_BOUNDARIES`: the
        boundary crossed on entering the set, ``"none"`` for a miss).
    """
    _, v, gamma, h = (np.asarray(x, dtype=float) for x in state)
    failed = (reason == REASON_CODE["crash"]) | (reason == REASON_CODE["skip-out"])
    failed |= reason == REASON_CODE["timeout"]
    out: dict[str, np.ndarray] = {"velocity_loss_mps": entry_velocity_mps - v}
    penalty = np.where(failed, cfg.failure_penalty_mps, 0.0)
    if cfg.task == "pullup":
        out["exit_altitude_error_m"] = h - exit_altitude_m
        out["final_fpa_rad"] = gamma
        success = reason == REASON_CODE["exit"]
    else:
        truth = cfg.truth_model if truth is None else truth
        veh, pl = truth.vehicle, truth.planet
        r = pl.radius_m + h
        lift_max = 0.5 * truth.atmosphere.density(h, np) * v * veh.cl_star / veh.mass_per_area_kgpm2
        out["cruise_condition_residual"] = (v / r - pl.mu_m3ps2 / (r * r * v)) / lift_max - 1.0
        h_cruise = cruise_altitude_m(v, truth, np, guess_m=h)
        err = h - h_cruise
        out["cruise_altitude_m"] = h_cruise
        out["cruise_altitude_error_m"] = err
        out["fpa_rad"] = gamma
        out["final_eta"] = np.asarray(eta, dtype=float)
        if cfg.cruise_stop == "handoff":
            success = reason == REASON_CODE["cruise"]
            dist = np.where(success, 0.0, handoff_distance(err, gamma, cfg))
            out["handoff_distance"] = dist
            # The boundary crossed last is the one whose margin is the smaller at entry.
            alt_margin = 1.0 - np.abs(err) / cfg.cruise_altitude_tol_m
            fpa_margin = 1.0 - np.abs(gamma) / cfg.cruise_fpa_tol_rad
            boundary = np.where(alt_margin <= fpa_margin, "altitude", "fpa").astype(object)
            boundary[~success] = "none"
            out["handoff_boundary"] = boundary
            # Every miss is scored by its distance from the set, so misses that end in
            # different places score differently (and the penalty shapes learning).
            penalty = penalty + cfg.cruise_miss_penalty_mps * dist
        else:
            reached = reason == REASON_CODE["cruise"]
            # Both cruise conditions: gamma = 0 (22a; the located crossing) and (22b) within
            # the tolerance.  Climbing out of the band (gamma > 0) is a miss even at |err| = tol.
            level = np.abs(gamma) <= 1e-6
            success = reached & level & (np.abs(err) <= cfg.cruise_altitude_tol_m)
            err_km = np.where(np.isfinite(err), np.abs(err) / 1000.0, 10.0)
            # Penalize misses only: inside the tolerance the objective is the velocity loss
            # alone, the same problem the exact solver solves (controllers.exact).
            miss = reached & ~success
            penalty = penalty + np.where(miss, cfg.cruise_penalty_mps_per_km * err_km, 0.0)
    out["success"] = success
    out["penalty_mps"] = penalty
    return out

"""The numpy reference step of :class:`~aeroassist_env.vector_env.AeroassistVectorEnv`
(``backend="numpy"``): numpy over the project's one physics function
(:func:`aeroassist_env.dynamics.rk4_step` of :func:`~aeroassist_env.dynamics.eom`), events
located inside the step (:func:`~aeroassist_env.dynamics.locate_crossing`), Gymnasium 1.x
next-step autoreset.  The reference the compiled step (:mod:`aeroassist_env.kernel`) is held
to, and the fallback where that does not apply.  Functions of the env (they read and write its
state arrays).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from aeroassist_env.dynamics import locate_crossing, rk4_step
from aeroassist_env.inputs import _TARGET_ITERATIONS
from aeroassist_env.tasks import (
    REASON_CODE,
    REASONS,
    event_accepted,
    event_values,
    handoff_band_visited,
    handoff_graze,
    score_terminal,
)

if TYPE_CHECKING:
    from aeroassist_env.vector_env import AeroassistVectorEnv

__all__ = ["step_numpy", "add_final_info"]


def step_numpy(
    self: AeroassistVectorEnv, a: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict]:
    """The numpy reference step of ``self`` (``backend="numpy"``), actions checked and clipped."""
    n = self.num_envs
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
            near &= handoff_band_visited(state[2], new[2], cfg)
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
            grazed = np.isfinite(graze) if (i == 0 and graze is not None) else None
            if grazed is not None:
                fired |= grazed
            if not fired.any():
                continue
            idx = np.flatnonzero(fired)
            # Step length searched per lane: the whole step, or up to the graze time.
            dt_lane = self._dt if grazed is None else np.where(grazed, graze, self._dt)

            sub_model = model.take(idx)

            def event(s: tuple, i: int = i, idx: np.ndarray = idx, m=sub_model) -> np.ndarray:
                return event_values(s, cfg, self._exit_altitude[idx], m)[i]

            sub = tuple(x[idx] for x in state)
            dt_sub = dt_lane if grazed is None else dt_lane[idx]
            tau, located = locate_crossing(sub, eta[idx], dt_sub, event, sub_model)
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
        reward -= add_final_info(self, info, done, eta, reason) / cfg.reward_scale_mps
    if resetting.any():
        self._reset_envs(resetting, None)
    self._autoreset = done
    return self._obs(), reward, terminated, truncated, info


def add_final_info(
    self: AeroassistVectorEnv,
    info: dict[str, Any],
    done: np.ndarray,
    eta: np.ndarray,
    reason: np.ndarray,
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
    info["reason"] = full(np.array([REASONS[c] for c in reason[idx]], dtype=object), None, object)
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

"""The native Gymnasium vector env: :class:`AeroassistVectorEnv`, numpy over the same physics
function as the scalar env (the equations of motion (1), RK4, events located inside the step),
with Gymnasium 1.x next-step autoreset, and its task subclasses (what
``gym.make_vec(..., vectorization_mode="vector_entry_point")`` builds).  The envs'
documentation is on the scalar classes in :mod:`aeroassist_env.env`.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from aeroassist_env.config import EnvConfig
from aeroassist_env.dynamics import locate_crossing, rk4_step
from aeroassist_env.inputs import (
    _TARGET_ITERATIONS,
    _action_space,
    _check_actions,
    _entry_from_options,
    _flyable_box,
    _observation_space,
    make_config,
)
from aeroassist_env.observation import encode_observation
from aeroassist_env.tasks import (
    REASON_CODE,
    REASONS,
    cruise_altitude_m,
    event_accepted,
    event_reasons,
    event_values,
    handoff_band_visited,
    handoff_graze,
    score_terminal,
)

__all__ = ["AeroassistVectorEnv", "AeroassistPullUpVectorEnv", "AeroassistCruiseVectorEnv"]


class AeroassistVectorEnv(VectorEnv):
    """Native batched twin of :class:`~aeroassist_env.env.AeroassistEnv`: numpy over the same
    physics function.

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
    """Vector twin of :class:`~aeroassist_env.env.AeroassistPullUpEnv`
    (``gym.make_vec(..., "vector_entry_point")``)."""

    def __init__(self, num_envs: int = 1, render_mode: str | None = None, **kwargs: Any) -> None:
        super().__init__(num_envs, "pullup", render_mode=render_mode, **kwargs)


class AeroassistCruiseVectorEnv(AeroassistVectorEnv):
    """Vector twin of :class:`~aeroassist_env.env.AeroassistCruiseEnv`
    (``gym.make_vec(..., "vector_entry_point")``)."""

    def __init__(self, num_envs: int = 1, render_mode: str | None = None, **kwargs: Any) -> None:
        super().__init__(num_envs, "cruise", render_mode=render_mode, **kwargs)

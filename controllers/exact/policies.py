"""Policies that fly the exact optimum through the common ``predict`` interface.

* :class:`ExactPolicy`: solves :func:`controllers.exact.solve_exact` (the eqs. 4-7 problem:
  pull-up (7a) to the observation's target altitude, cruise (7b-c)/(22a-b) under the env's
  tolerances) once per entry state with the *nominal* model, and replays it open loop;
* :class:`RecedingHorizonExactPolicy`: the same, re-solved from the observed state every
  ``resolve_every_s`` seconds (closed loop);
* :func:`make_policy`: the factory :mod:`controllers.registry` calls.

Replay.  The env holds eta constant over each control interval [k dt, (k+1) dt].  The policy
therefore commands the *mean* of the optimal eta(t) over the coming interval
(:meth:`ExactSolution.mean_eta`, Gauss-Legendre integral of the piecewise-quadratic control):
second order in dt, which reproduces the optimizer's loss in the env to <= 2e-3 m/s on the
paper pull-ups and to <= 0.015 m/s on the cruise cases; holding the sampled eta(t_k) instead
would be first-order in dt.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import replace
from typing import Any

import numpy as np

from aeroassist_env.observation import ObservedState
from aeroassist_env.params import Model
from aeroassist_env.tasks import EnvConfig
from controllers.base import GuidancePolicy, env_nominal
from controllers.exact.guesses import Guess
from controllers.exact.problem import DEFAULT_INTERVALS, SolverOptions
from controllers.exact.result import ExactSolution
from controllers.exact.solve import solve_exact


class ExactPolicy(GuidancePolicy):
    """Open-loop replay of the exact optimum through the common ``predict`` interface.

    On the first call of an episode (per batch slot) it solves :func:`solve_exact` for the
    observed entry state with the *nominal* model (exit altitude from the observation's target
    for the pull-up) and then commands, at observed elapsed time t, the mean of eta(t) over
    [t, t + control_dt] (see the module docstring).  Solutions are cached per entry state.
    A failed solve (infeasible entry, IPOPT failure) is recorded in ``self.failures`` and
    warned about; the policy then replays IPOPT's last iterate (eta = 0 if there is none).

    Parameters
    ----------
    task, nominal : as :class:`controllers.base.GuidancePolicy`
    config : EnvConfig or None
        The env configuration (floor, skip-out, control interval).
    n_intervals : int
    warm_start : str
        ``"auto"`` or ``"simple"``, as :func:`solve_exact`.
    """

    name = "exact"

    def __init__(
        self,
        task: str,
        nominal: Model,
        config: EnvConfig | None = None,
        n_intervals: int = DEFAULT_INTERVALS,
        warm_start: str = "auto",
        options: SolverOptions | None = None,
    ) -> None:
        super().__init__(task, nominal)
        self.config = replace(
            config if config is not None else EnvConfig(task=task), task=task, nominal=nominal
        )
        self.control_dt_s = self.config.control_dt_s
        self.n_intervals = n_intervals
        self.warm_start = warm_start
        self.options = options
        self._cache: dict[tuple, ExactSolution] = {}
        self._slots: dict[int, tuple[ExactSolution, float]] = {}  # slot -> (solution, t0)
        self.failures: list[ExactSolution] = []
        self.solve_times_s: list[float] = []

    @classmethod
    def from_env(cls, env: Any, **kwargs: Any) -> ExactPolicy:
        task, nominal = env_nominal(env)
        base = getattr(env, "unwrapped", env)
        return cls(task, nominal, config=getattr(base, "config", None), **kwargs)

    def reset(self) -> None:
        self._slots.clear()

    def diagnostics(self) -> dict[str, Any]:
        """What the optimizer planned for batch slot 0 (reported by the eval suite)."""
        if 0 not in self._slots:
            return {}
        sol = self._slots[0][0]
        return {
            "status": sol.status,
            "success": bool(sol.success),
            "message": sol.message,
            "planned_velocity_loss_mps": float(sol.velocity_loss_mps),
            "planned_t_f_s": float(sol.t_f_s),
            "planned_cruise_altitude_error_m": float(sol.cruise_altitude_error_m),
            "planned_final_fpa_rad": float(sol.states[-1, 1]) if sol.states.size else None,
            "solve_time_s": float(sol.solve_time_s),
            "iterations": int(sol.iterations),
            # Which initial guess won (a multi-start: every start's outcome).
            "start": sol.guess_source,
            "starts": [
                {"source": src, "success": ok, "velocity_loss_mps": loss}
                for src, ok, loss in sol.starts
            ],
        }

    def _solve(self, h: float, v: float, g: float, hf: float, warm: Any = None) -> ExactSolution:
        key = (
            self.task,
            round(h, 1),
            round(v, 3),
            round(g, 7),
            round(hf, 1) if self.task == "pullup" else 0.0,
        )
        if warm is None and key in self._cache:
            return self._cache[key]
        sol = solve_exact(
            self.task,
            h,
            v,
            g,
            hf if self.task == "pullup" else None,
            model=self.nominal,
            config=self.config,
            warm_start=warm if warm is not None else self.warm_start,
            n_intervals=self.n_intervals,
            options=self.options,
        )
        self.solve_times_s.append(sol.solve_time_s)
        if not sol.success:
            self.failures.append(sol)
            warnings.warn(
                f"exact solve failed for entry {sol.entry}: {sol.message}",
                RuntimeWarning,
                stacklevel=3,
            )
        if warm is None:
            self._cache[key] = sol
        return sol

    def _eta_from(self, sol: ExactSolution, t_local: float) -> float:
        if sol.t_s.size == 0:
            return 0.0
        return float(sol.mean_eta(np.array(t_local), np.array(t_local + self.control_dt_s)))

    def command(self, obs: ObservedState, new_episode: np.ndarray) -> np.ndarray:
        n = len(new_episode)
        out = np.zeros(n)
        for k in range(n):
            t = float(obs.time_s[k])
            if new_episode[k] or k not in self._slots:
                sol = self._solve(
                    float(obs.altitude_m[k]),
                    float(obs.velocity_mps[k]),
                    float(obs.fpa_rad[k]),
                    float(obs.target_altitude_m[k]),
                )
                self._slots[k] = (sol, t)
            sol, t0 = self._slots[k]
            out[k] = self._eta_from(sol, t - t0)
        return out


class RecedingHorizonExactPolicy(ExactPolicy):
    """Closed-loop variant: re-solves from the observed state every ``resolve_every_s`` seconds,
    warm-started from the remaining part of the previous solution, until less than
    ``min_horizon_s`` of the maneuver remains (then it replays the last solution).

    ``self.solve_times_s`` records every solve, for the cost report.
    """

    name = "exact_rh"

    def __init__(
        self, *args: Any, resolve_every_s: float = 20.0, min_horizon_s: float = 30.0, **kwargs: Any
    ):
        super().__init__(*args, **kwargs)
        if not (math.isfinite(resolve_every_s) and resolve_every_s > 0):
            raise ValueError(f"resolve_every_s must be > 0, got {resolve_every_s!r}")
        self.resolve_every_s = resolve_every_s
        self.min_horizon_s = min_horizon_s
        self._last: dict[int, float] = {}

    def reset(self) -> None:
        super().reset()
        self._last.clear()

    def command(self, obs: ObservedState, new_episode: np.ndarray) -> np.ndarray:
        n = len(new_episode)
        out = np.zeros(n)
        for k in range(n):
            t = float(obs.time_s[k])
            h, v, g = float(obs.altitude_m[k]), float(obs.velocity_mps[k]), float(obs.fpa_rad[k])
            hf = float(obs.target_altitude_m[k])
            if new_episode[k] or k not in self._slots:
                self._slots[k] = (self._solve(h, v, g, hf), t)
                self._last[k] = t
            sol, t0 = self._slots[k]
            remaining = sol.t_f_s - (t - t0) if sol.t_s.size else 0.0
            if (
                sol.success
                and t - self._last[k] >= self.resolve_every_s - 1e-9
                and remaining > self.min_horizon_s
            ):
                warm = Guess.from_solution(sol, t - t0)
                try:
                    new = self._solve(h, v, g, hf, warm=warm)
                except ValueError:  # e.g. the state left the valid entry range
                    new = sol
                if new.success:
                    self._slots[k] = (new, t)
                self._last[k] = t
            sol, t0 = self._slots[k]
            out[k] = self._eta_from(sol, t - t0)
        return out


def make_policy(task: str, env: Any, receding_horizon: bool = False, **kwargs: Any) -> ExactPolicy:
    """Registry factory: :class:`ExactPolicy` (or :class:`RecedingHorizonExactPolicy` when
    ``receding_horizon=True``) built on ``env``'s nominal model and configuration."""
    env_task, _ = env_nominal(env)
    if env_task != task:
        raise ValueError(f"task {task!r} does not match the env's task {env_task!r}")
    cls = RecedingHorizonExactPolicy if receding_horizon else ExactPolicy
    return cls.from_env(env, **kwargs)

"""Result of the exact solve: :class:`ExactSolution` and the failure constructors.

An :class:`ExactSolution` is the optimum of the eqs. 4-7 problem on the Hermite-Simpson mesh
of :mod:`controllers.exact.problem`: states and eta at the nodes and interval midpoints, the
control in between as the quadratic through (node, midpoint, node) of each interval
(:meth:`ExactSolution.eta_at`, :meth:`ExactSolution.mean_eta`), costate estimates of the scaled
problem (eq. 4), the multipliers of the terminal constraints (pull-up (7a), cruise (7b-c) /
(22a-b)), and the solver's status, loss, t_f, guess source and multi-start record.

The solve never raises for an infeasible problem: an IPOPT failure carries its last iterate
with ``success=False``, and :func:`_failure` / :func:`_no_guess` build the empty result when
there is nothing to solve from (no flyable initial guess).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np


@dataclass(frozen=True)
class ExactSolution:
    """Result of :func:`solve_exact` (or of :func:`controllers.indirect.solve_indirect`).

    Attributes
    ----------
    task : str
    status : str
        IPOPT return status (e.g. ``"Solve_Succeeded"``, ``"Infeasible_Problem_Detected"``,
        ``"Maximum_Iterations_Exceeded"``), or ``"invalid_guess"``.
    success : bool
        True only when IPOPT converged *and* the terminal and path constraints hold.
    message : str
        Human-readable explanation (what failed, constraint violation).
    t_s : array (N+1,)
        Mesh nodes [s].
    states : array (N+1, 3)
        (V [m/s], gamma [rad], h [m]) at the nodes.
    eta : array (N+1,)
        Optimal normalized lift coefficient at the nodes.
    t_mid_s, states_mid, eta_mid : arrays (N,), (N, 3), (N,)
        The same at the interval midpoints (Hermite-Simpson collocation points).
    costates : array (N, 3)
        Costate estimates (lambda_v, lambda_g, lambda_h) of the *scaled* problem at the
        interval midpoints (minus the dual variables of the Simpson defects).
    velocity_loss_mps : float
        V_i - V(t_f).
    t_f_s : float
        Final time [s].
    solve_time_s : float
        Wall time of the NLP solve (excluding the warm-start simulation).
    iterations : int
    entry : tuple
        (h_i, V_i, gamma_i) of the problem solved.
    exit_altitude_m : float
        Pull-up h_f (NaN for cruise).
    terminal_multipliers : array
        Multipliers of the terminal constraints (scaled problem).
    guess_source : str
        Which initial guess the NLP started from ("zero-order", "constant eta=...",
        "altitude-hold", "previous", ...); after a multi-start, the start that won.
    starts : tuple of (source, success, velocity_loss_mps)
        Every start of a multi-start solve (empty for a single start).
    """

    task: str
    status: str
    success: bool
    message: str
    t_s: np.ndarray
    states: np.ndarray
    eta: np.ndarray
    t_mid_s: np.ndarray
    states_mid: np.ndarray
    eta_mid: np.ndarray
    costates: np.ndarray
    velocity_loss_mps: float
    t_f_s: float
    solve_time_s: float
    iterations: int
    entry: tuple[float, float, float]
    exit_altitude_m: float
    terminal_multipliers: np.ndarray = field(default_factory=lambda: np.zeros(0))
    guess_source: str = ""
    cruise_altitude_error_m: float = math.nan
    starts: tuple[tuple[str, bool, float], ...] = ()

    @property
    def max_abs_eta(self) -> float:
        if self.eta.size == 0:
            return math.nan
        return float(max(np.max(np.abs(self.eta)), np.max(np.abs(self.eta_mid))))

    @property
    def min_altitude_m(self) -> float:
        if self.eta.size == 0:
            return math.nan
        return float(min(self.states[:, 2].min(), self.states_mid[:, 2].min()))

    def eta_at(self, t_s: Any) -> np.ndarray:
        """Optimal eta(t): the quadratic through (node, midpoint, node) of each interval; held at
        the end values outside [0, t_f]."""
        t = np.clip(np.asarray(t_s, dtype=float), 0.0, self.t_f_s)
        n = len(self.t_mid_s)
        h = self.t_f_s / n
        k = np.clip(np.floor(t / h).astype(int), 0, n - 1)
        s = (t - self.t_s[k]) / h  # in [0, 1]
        e0, em, e1 = self.eta[k], self.eta_mid[k], self.eta[k + 1]
        # Lagrange basis on s = 0, 1/2, 1.
        return e0 * (2 * s - 1) * (s - 1) + em * 4 * s * (1 - s) + e1 * s * (2 * s - 1)

    def mean_eta(self, t0_s: Any, t1_s: Any, samples: int = 16) -> np.ndarray:
        """Mean of eta(t) over [t0, t1] (Gauss-Legendre on each piece; exact for the quadratic
        pieces when [t0, t1] holds a few intervals).  This is what a zero-order hold of length
        t1 - t0 must apply to reproduce the optimal trajectory to second order."""
        t0 = np.asarray(t0_s, dtype=float)
        t1 = np.asarray(t1_s, dtype=float)
        x, w = np.polynomial.legendre.leggauss(samples)
        mid, half = 0.5 * (t0 + t1), 0.5 * (t1 - t0)
        tt = mid[..., None] + half[..., None] * x
        return 0.5 * np.sum(w * self.eta_at(tt), axis=-1)


def _failure(
    task: str, status: str, message: str, entry: tuple, hf: float, elapsed: float
) -> ExactSolution:
    empty = np.zeros(0)
    return ExactSolution(
        task=task,
        status=status,
        success=False,
        message=message,
        t_s=empty,
        states=np.zeros((0, 3)),
        eta=empty,
        t_mid_s=empty,
        states_mid=np.zeros((0, 3)),
        eta_mid=empty,
        costates=np.zeros((0, 3)),
        velocity_loss_mps=math.nan,
        t_f_s=math.nan,
        solve_time_s=elapsed,
        iterations=0,
        entry=entry,
        exit_altitude_m=hf,
    )


def _no_guess(task: str, entry: tuple, hf: float, elapsed: float) -> ExactSolution:
    return _failure(
        task,
        "invalid_guess",
        "no flyable initial guess (every trial trajectory crashed, skipped out or timed out): "
        "the maneuver is probably infeasible from this entry state",
        entry,
        hf,
        elapsed,
    )

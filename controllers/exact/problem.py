"""The optimal-control problem (paper: "Optimization Problem", eqs. 4-7) and its transcription.

Problem.  Maximize the final speed V(t_f) (the paper's J = -u_f with u = ln(V/sqrt(mu/R_e)) is
a monotone transform of the same objective) over eta(t), free final time t_f, subject to the
full equations of motion (1) as implemented by :func:`aeroassist_env.dynamics.eom` (transcribed
to CasADi symbols by calling it with ``xp=casadi``: no second copy of the dynamics), with

* pull-up (7a): h(t_f) = h_f.  With free t_f this is met trivially at t_f = 0 when h_f = h_i
  (NOTES.md item 8); we exclude that by requiring gamma(t_f) >= 0 (the vehicle climbs through
  h_f, which is exactly the env's exit event) and t_f >= ``min_duration_s``;
* cruise (7b-c), i.e. (22a-b): gamma(t_f) = 0 and the exact dimensional cruise condition (22b)
  (1/2) rho V S C_L*/m = V/r - g/V, written as ln[(1/2) rho V S C_L*/m] - ln[V/r - g/V] = 0
  (well scaled: one unit per scale height, :func:`terminal_functions`), the same residual as
  :func:`aeroassist_env.tasks.score_terminal` (``cruise_condition_residual``).  By default the
  final state may lie in the env's success set: the altitude within its tolerance of the
  cruise altitude (an offset s with |s| <= tol - ``CRUISE_TOL_MARGIN_M`` and psi(V, h - s) = 0)
  and, for the ``"handoff"`` stopping rule, |gamma(t_f)| within its flight-path-angle
  tolerance (less ``CRUISE_FPA_MARGIN``), so that the solution is the optimum of the env's
  task and no policy that meets the cruise condition can lose less.
  ``SolverOptions(cruise_altitude_tol_m=0.0, cruise_fpa_tol_rad=0.0)`` solves the paper's
  (7b-c) exactly;
* path bounds: |eta| <= eta_max, floor <= h <= skip-out altitude (the env's failure events).

The optimum of (7b-c) dives below the cruise altitude, crosses gamma = 0 upward at the bottom
of the dive, climbs and reaches gamma = 0 again (from above) at the cruise altitude.  The env's
``"handoff"`` (default) and ``"apex"`` stopping rules let the bottom of a dive pass, so the
env's episode ends at that cruise point; ``SolverOptions.cruise_first_crossing`` (the env's
``cruise_stop="first-upward"``) requires the *first* upward crossing to be the cruise point.

Transcription.  Hermite-Simpson direct collocation (separated form) on a uniform mesh in the
normalized time tau = t/t_f, states scaled to O(1) (:class:`Scaling`): v = (V - V_i)/100 m/s,
g = gamma/0.05 rad, x_h = (h - h_i)/10 km, t_f in units of 100 s; the objective is -v(t_f).
The control is collocated at the nodes and the interval midpoints and interpolated
quadratically inside each interval.  Solved by IPOPT with bounded ``max_iter`` and
``max_cpu_time`` so that infeasible cases return a failure status in bounded time.  Minus the
dual variables of the Simpson defect constraints estimate the costates lambda(tau) of the
scaled problem (eq. 4) at the interval midpoints (each defect is already integrated over its
interval: no division by the interval length); used by :mod:`controllers.indirect` and the
necessary-condition checks.  The NLP is built once per (task, model, mesh, bounds, options)
and re-solved with the entry state and h_f as parameters (:func:`_transcription`).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from functools import lru_cache
from typing import TYPE_CHECKING, Any

import casadi
import numpy as np

from aeroassist_env.dynamics import eom
from aeroassist_env.params import Model
from controllers.exact.result import ExactSolution

if TYPE_CHECKING:
    from controllers.exact.guesses import Guess

# Mesh size: on the eight paper cases the loss at N = 60 differs from N = 240 by <= 2e-5 m/s
# (mesh study in benchmarks/exact.py), and N = 60 keeps 1-6 s intervals so that the
# interpolated control is accurate on the env's 1 s control grid.
DEFAULT_INTERVALS = 60

# Scales of the O(1) variables (see module docstring).
V_SCALE_MPS = 100.0
FPA_SCALE_RAD = 0.05
H_SCALE_M = 1.0e4
T_SCALE_S = 100.0


@dataclass(frozen=True)
class SolverOptions:
    """IPOPT and transcription settings of :func:`solve_exact`.

    Attributes
    ----------
    max_iter : int
        IPOPT iteration limit (bounds the time spent on an infeasible case).
    max_cpu_time_s : float
        IPOPT CPU-time limit [s].
    tol : float
        IPOPT convergence tolerance (on the O(1) scaled problem).
    min_duration_s : float
        Lower bound on t_f [s]: excludes the trivial t_f = 0 pull-up (NOTES.md item 8).
    max_duration_s : float
        Upper bound on t_f [s].
    cruise_first_crossing : bool
        Cruise only: add the path constraint gamma <= 0 before t_f, so that t_f is the *first*
        upward gamma = 0 crossing, the env's ``cruise_stop="first-upward"`` termination event
        (NOTES.md item 7).  The paper's problem (7b-c) has no such constraint: its optimum
        dives below the cruise altitude and climbs back, reaching gamma = 0 from above at the
        cruise altitude.
        Default False: with the constraint the four paper cruise cases are infeasible, even
        with eta = eta_max.
    cruise_altitude_tol_m : float or None
        Cruise only: the final altitude may lie within this distance of the cruise altitude
        implied by the final speed (the env's success tolerance).  ``None`` (default): the
        config's ``cruise_altitude_tol_m`` less a 5 m margin, i.e. the optimum of the env's
        task, which an open-loop replay (within ~1 m of the NLP) still meets; the slack is
        worth ~30 m/s per km on the paper cases (the optimum sits at the low edge).  ``0.0``:
        the paper's problem (7c), the exact cruise condition.
    cruise_fpa_tol_rad : float or None
        Cruise only: the final flight-path angle may lie within +-this value (the hand-off
        set's width).  ``None`` (default): the config's ``cruise_fpa_tol_rad`` less a 1 %
        margin when its ``cruise_stop`` is ``"handoff"``, else 0 (gamma_f = 0, 22a).
    """

    max_iter: int = 300
    max_cpu_time_s: float = 20.0
    tol: float = 1e-8
    min_duration_s: float = 5.0
    max_duration_s: float = 1500.0
    cruise_first_crossing: bool = False
    cruise_altitude_tol_m: float | None = None
    cruise_fpa_tol_rad: float | None = None

    def __post_init__(self) -> None:
        if not (isinstance(self.max_iter, int) and 1 <= self.max_iter <= 100000):
            raise ValueError(
                f"SolverOptions.max_iter must be an integer in [1, 100000], got {self.max_iter!r}"
            )
        for name, lo, hi in (
            ("max_cpu_time_s", 0.01, 3600.0),
            ("tol", 1e-14, 1e-2),
            ("min_duration_s", 0.0, 1000.0),
            ("max_duration_s", 1.0, 10000.0),
        ):
            value = getattr(self, name)
            if not (isinstance(value, int | float) and math.isfinite(value) and lo <= value <= hi):
                raise ValueError(
                    f"SolverOptions.{name} must be a number in [{lo:g}, {hi:g}], got {value!r}"
                )
        if self.min_duration_s >= self.max_duration_s:
            raise ValueError("SolverOptions.min_duration_s must be < max_duration_s")


@dataclass(frozen=True)
class Scaling:
    """Affine map between physical (V, gamma, h) and the O(1) optimization variables."""

    entry_velocity_mps: float
    entry_altitude_m: float

    @property
    def offset(self) -> np.ndarray:
        return np.array([self.entry_velocity_mps, 0.0, self.entry_altitude_m])

    @property
    def scale(self) -> np.ndarray:
        return np.array([V_SCALE_MPS, FPA_SCALE_RAD, H_SCALE_M])

    def to_scaled(self, velocity_mps: Any, fpa_rad: Any, altitude_m: Any) -> np.ndarray:
        """Array (..., 3) of scaled (v, g, x_h)."""
        phys = np.stack(np.broadcast_arrays(velocity_mps, fpa_rad, altitude_m), -1)
        return (phys - self.offset) / self.scale

    def to_physical(self, xs: np.ndarray) -> np.ndarray:
        """Array (..., 3) of physical (V, gamma, h)."""
        return np.asarray(xs) * self.scale + self.offset


@lru_cache(maxsize=16)
def scaled_rhs_function(model: Model) -> casadi.Function:
    """CasADi Function ``rhs(xs[3], eta, T, offset[3]) -> d xs / d tau`` (scaled eqs. 1).

    ``xs`` = (v, g, x_h) scaled as in :class:`Scaling` with physical offset ``offset`` =
    (V_i, 0, h_i); ``T`` = t_f / 100 s; tau = t / t_f.  The physics is
    :func:`aeroassist_env.dynamics.eom` evaluated on CasADi symbols (range is not a state: no
    term of eqs. 1 depends on it).
    """
    xs = casadi.SX.sym("xs", 3)
    eta = casadi.SX.sym("eta")
    big_t = casadi.SX.sym("T")
    off = casadi.SX.sym("off", 3)
    scale = np.array([V_SCALE_MPS, FPA_SCALE_RAD, H_SCALE_M])
    phys = [xs[i] * scale[i] + off[i] for i in range(3)]
    d = eom((0.0, phys[0], phys[1], phys[2]), eta, model, casadi)
    out = casadi.vertcat(*[T_SCALE_S * big_t * d[i + 1] / scale[i] for i in range(3)])
    return casadi.Function("rhs", [xs, eta, big_t, off], [out], ["xs", "eta", "T", "off"], ["dxs"])


CRUISE_TOL_MARGIN_M = 5.0  # the NLP stays this far inside the env's cruise altitude tolerance
CRUISE_FPA_MARGIN = 0.01  # ... and this fraction inside its flight-path-angle tolerance


@lru_cache(maxsize=16)
def terminal_functions(model: Model) -> casadi.Function:
    """CasADi Function ``psi(xs[3], off[3]) -> [cruise condition (22b), log form]``.

    ln[(1/2) rho V S C_L* / m] - ln[V/r - g/V]; zero on the max-L/D cruise condition.  Uses the
    same quantities as eqs. (1): the eta = -1 lift term and the inertial/gravity term of
    d gamma/dt at gamma = 0, both taken from :func:`eom`.
    """
    xs = casadi.SX.sym("xs", 3)
    off = casadi.SX.sym("off", 3)
    v = xs[0] * V_SCALE_MPS + off[0]
    h = xs[2] * H_SCALE_M + off[2]
    # d gamma/dt at gamma = 0 is lift(eta) + (V/r - g/V): read both terms off eom.
    gdot_free = eom((0.0, v, 0.0, h), 0.0, model, casadi)[2]  # V/r - g/V
    gdot_up = eom((0.0, v, 0.0, h), 1.0, model, casadi)[2]  # lift at eta = 1 + (V/r - g/V)
    lift_star = gdot_up - gdot_free  # (1/2) rho V S C_L* / m
    psi = casadi.log(lift_star) - casadi.log(gdot_free)
    return casadi.Function("psi", [xs, off], [psi], ["xs", "off"], ["psi"])


class _Transcription:
    """Hermite-Simpson NLP for one (task, model, N, floor, skip, options), parameterized by the
    entry state and h_f so that it is built once and re-solved (warm) many times."""

    def __init__(
        self, task: str, model: Model, n: int, floor_m: float, skip_m: float, opts: SolverOptions
    ):
        self.task, self.model, self.n, self.opts = task, model, n, opts
        rhs = scaled_rhs_function(model)
        psi = terminal_functions(model)
        eta_max = model.vehicle.eta_max
        op = casadi.Opti()
        x = op.variable(3, n + 1)
        xm = op.variable(3, n)
        u = op.variable(1, n + 1)
        um = op.variable(1, n)
        big_t = op.variable()
        off = op.parameter(3)  # (V_i, 0, h_i)
        x0 = op.parameter(3)  # scaled entry state
        p_hf = op.parameter()  # scaled exit altitude (pull-up)
        floor_s = op.parameter()
        skip_s = op.parameter()
        p_tol = op.parameter()  # scaled cruise altitude tolerance
        p_gtol = op.parameter()  # scaled cruise flight-path-angle tolerance (0: gamma_f = 0)
        s_shift = None
        hstep = 1.0 / n
        f_nodes = rhs.map(n + 1)(x, u, casadi.repmat(big_t, 1, n + 1), casadi.repmat(off, 1, n + 1))
        f_mid = rhs.map(n)(xm, um, casadi.repmat(big_t, 1, n), casadi.repmat(off, 1, n))
        fk, fk1 = f_nodes[:, :-1], f_nodes[:, 1:]
        xk, xk1 = x[:, :-1], x[:, 1:]
        mid_defect = xm - (0.5 * (xk + xk1) + hstep / 8.0 * (fk - fk1))
        simpson_defect = xk1 - xk - hstep / 6.0 * (fk + 4.0 * f_mid + fk1)
        self.c_simpson = simpson_defect == 0
        op.subject_to(self.c_simpson)
        op.subject_to(mid_defect == 0)
        op.subject_to(x[:, 0] == x0)
        op.subject_to(op.bounded(-eta_max, u, eta_max))
        op.subject_to(op.bounded(-eta_max, um, eta_max))
        op.subject_to(op.bounded(floor_s, x[2, :], skip_s))
        op.subject_to(op.bounded(floor_s, xm[2, :], skip_s))
        op.subject_to(
            op.bounded(opts.min_duration_s / T_SCALE_S, big_t, opts.max_duration_s / T_SCALE_S)
        )
        xf = x[:, -1]
        if task == "pullup":
            self.c_terminal = [xf[2] == p_hf]
            op.subject_to(self.c_terminal[0])
            op.subject_to(xf[1] >= 0.0)  # climbing through h_f: excludes t_f = 0 (NOTES item 8)
        else:
            # Cruise condition (22b) at an altitude shifted by s, |s| <= tol: h_f - h_c(V_f) = s
            # (psi(V, h - s) = 0 <=> h - s is the cruise altitude of V).  tol = 0 is (7c).
            s_shift = op.variable()
            op.subject_to(op.bounded(-p_tol, s_shift, p_tol))
            xf_shifted = casadi.vertcat(xf[0], xf[1], xf[2] - s_shift)
            # |gamma_f| <= tol_g (the hand-off set); tol_g = 0 is (22a), gamma_f = 0.
            self.c_terminal = [
                op.bounded(-p_gtol, xf[1], p_gtol),
                psi(xf_shifted, off) == 0.0,
            ]
            for c in self.c_terminal:
                op.subject_to(c)
            if opts.cruise_first_crossing:
                op.subject_to(x[1, :] <= 0.0)
                op.subject_to(xm[1, :] <= 0.0)
        op.minimize(-xf[0])
        op.solver(
            "ipopt",
            {"print_time": False, "error_on_fail": False},
            {
                "print_level": 0,
                "sb": "yes",
                "max_iter": opts.max_iter,
                "max_cpu_time": opts.max_cpu_time_s,
                "tol": opts.tol,
                "acceptable_tol": 1e-6,
                "mu_strategy": "adaptive",
                "warm_start_init_point": "no",
            },
        )
        self.op, self.x, self.xm, self.u, self.um, self.big_t = op, x, xm, u, um, big_t
        self.off, self.x0, self.p_hf, self.floor_s, self.skip_s = off, x0, p_hf, floor_s, skip_s
        self.floor_m, self.skip_m = floor_m, skip_m
        self.p_tol, self.s_shift, self.p_gtol = p_tol, s_shift, p_gtol

    def solve(
        self,
        entry: tuple[float, float, float],
        hf: float,
        guess: Guess,
        tol_m: float = 0.0,
        tol_fpa_rad: float = 0.0,
    ) -> ExactSolution:
        op, n = self.op, self.n
        op.set_value(self.p_tol, tol_m / H_SCALE_M)
        op.set_value(self.p_gtol, tol_fpa_rad / FPA_SCALE_RAD)
        h_i, v_i, g_i = entry
        sc = Scaling(v_i, h_i)
        op.set_value(self.off, sc.offset)
        op.set_value(self.x0, sc.to_scaled(v_i, g_i, h_i))
        op.set_value(self.p_hf, (hf - h_i) / H_SCALE_M if self.task == "pullup" else 0.0)
        op.set_value(self.floor_s, (self.floor_m - h_i) / H_SCALE_M)
        op.set_value(self.skip_s, (self.skip_m - h_i) / H_SCALE_M)
        t_f = float(np.clip(guess.t_s[-1], self.opts.min_duration_s, self.opts.max_duration_s))
        tau = np.linspace(0.0, 1.0, n + 1)
        tau_m = 0.5 * (tau[:-1] + tau[1:])
        gt = guess.t_s / guess.t_s[-1]

        def interp(tt: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
            xs = sc.to_scaled(
                np.interp(tt, gt, guess.velocity_mps),
                np.interp(tt, gt, guess.fpa_rad),
                np.interp(tt, gt, guess.altitude_m),
            )
            return xs.T, np.interp(tt, gt, guess.eta)

        xg, ug = interp(tau)
        xmg, umg = interp(tau_m)
        eta_max = self.model.vehicle.eta_max
        op.set_initial(self.x, xg)
        op.set_initial(self.xm, xmg)
        op.set_initial(self.u, np.clip(ug, -eta_max, eta_max)[None, :])
        op.set_initial(self.um, np.clip(umg, -eta_max, eta_max)[None, :])
        op.set_initial(self.big_t, t_f / T_SCALE_S)
        if self.s_shift is not None:
            op.set_initial(self.s_shift, 0.0)
        op.set_initial(op.lam_g, 0.0)
        c0 = time.perf_counter()
        try:
            value = op.solve().value
        except RuntimeError:  # IPOPT did not converge: read the last iterate, report failure
            value = op.debug.value
        elapsed = time.perf_counter() - c0
        stats = op.stats()
        status = str(stats.get("return_status", "unknown"))
        converged = bool(stats.get("success", False))
        x = value(self.x).reshape(3, n + 1)
        xm = value(self.xm).reshape(3, n)
        u = np.atleast_1d(value(self.u)).reshape(n + 1)
        um = np.atleast_1d(value(self.um)).reshape(n)
        big_t = float(value(self.big_t))
        lam = np.asarray(value(op.dual(self.c_simpson))).reshape(3, n)
        # Lagrangian J + mu^T (x_{k+1} - x_k - ...): mu_k = -lambda(tau_{k+1/2}) (per unit tau
        # the defect is already integrated over the interval, so no division is needed).
        costates = -lam.T
        term = np.array([float(np.sum(value(op.dual(c)))) for c in self.c_terminal])
        shift_m = float(value(self.s_shift)) * H_SCALE_M if self.s_shift is not None else 0.0
        states = sc.to_physical(x.T)
        states_mid = sc.to_physical(xm.T)
        t_f = big_t * T_SCALE_S
        t_nodes = tau * t_f
        # Feasibility check independent of IPOPT's own verdict.
        problems = []
        if self.task == "pullup":
            if abs(states[-1, 2] - hf) > 1.0:
                problems.append(f"exit altitude error {states[-1, 2] - hf:.3g} m")
            if states[-1, 1] < -1e-6:
                problems.append("final flight-path angle negative")
        else:
            if abs(states[-1, 1]) > tol_fpa_rad + 1e-5:
                problems.append(f"final flight-path angle {states[-1, 1]:.3g} rad")
            shifted = x[:, -1] - np.array([0.0, 0.0, shift_m / H_SCALE_M])
            resid = float(terminal_functions(self.model)(shifted, sc.offset))
            if abs(resid) > 1e-4:
                problems.append(f"cruise condition residual {resid:.3g}")
            if abs(shift_m) > tol_m + 1e-3:
                problems.append(f"cruise altitude error {shift_m:.3g} m beyond {tol_m:g} m")
        if min(states[:, 2].min(), states_mid[:, 2].min()) < self.floor_m - 1.0:
            problems.append("altitude floor violated")
        success = converged and not problems
        if success:
            message = f"optimal ({status}, {stats.get('iter_count', -1)} iterations)"
        elif not converged:
            message = f"IPOPT failed: {status}" + (f"; {', '.join(problems)}" if problems else "")
        else:
            message = f"IPOPT reported {status} but constraints violated: {', '.join(problems)}"
        return ExactSolution(
            task=self.task,
            status=status,
            success=success,
            message=message,
            t_s=t_nodes,
            states=states,
            eta=u,
            t_mid_s=0.5 * (t_nodes[:-1] + t_nodes[1:]),
            states_mid=states_mid,
            eta_mid=um,
            costates=costates,
            velocity_loss_mps=float(v_i - states[-1, 0]),
            t_f_s=t_f,
            solve_time_s=elapsed,
            iterations=int(stats.get("iter_count", -1)),
            entry=(h_i, v_i, g_i),
            exit_altitude_m=hf if self.task == "pullup" else math.nan,
            terminal_multipliers=term,
            guess_source=guess.source,
            cruise_altitude_error_m=shift_m if self.task == "cruise" else math.nan,
        )


@lru_cache(maxsize=32)
def _transcription(
    task: str, model: Model, n: int, floor_m: float, skip_m: float, opts: SolverOptions
) -> _Transcription:
    return _Transcription(task, model, n, floor_m, skip_m, opts)

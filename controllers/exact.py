"""Exact optimal solution of the aeroassisted maneuvers (paper: "Optimization Problem", eqs. 4-7,
and "Exact Solution"), by a direct method, plus the :class:`ExactPolicy` that replays it.

Problem.  Maximize the final speed V(t_f) (the paper's J = -u_f with u = ln(V/sqrt(mu/R_e)) is
a monotone transform of the same objective) over eta(t), free final time t_f, subject to the
full equations of motion (1) as implemented by :func:`aeroassist_env.dynamics.eom` (transcribed
to CasADi symbols by calling it with ``xp=casadi``: no second copy of the dynamics), with

* pull-up (7a): h(t_f) = h_f.  With free t_f this is met trivially at t_f = 0 when h_f = h_i
  (NOTES.md item 8); we exclude that by requiring gamma(t_f) >= 0 (the vehicle climbs through
  h_f, which is exactly the env's exit event) and t_f >= ``min_duration_s``;
* cruise (7b-c): gamma(t_f) = 0 and the exact dimensional cruise condition (22b)
  (1/2) rho V S C_L*/m = V/r - g/V, written as ln[(1/2) rho V S C_L*/m] - ln[V/r - g/V] = 0
  (well scaled: one unit per scale height), the same residual as
  :func:`aeroassist_env.tasks.score_terminal` (``cruise_condition_residual``).  By default the
  final altitude may lie within the env's success tolerance of the cruise altitude (an offset
  s with |s| <= tol - 5 m and psi(V, h - s) = 0), so that the solution is the optimum of the
  env's task and no policy that meets the cruise condition can lose less; the slack is worth
  ~30 m/s per km on the paper cases (the optimum sits at the low edge).
  ``SolverOptions(cruise_altitude_tol_m=0.0)`` solves the paper's (7c) exactly;
* path bounds: |eta| <= eta_max, floor <= h <= skip-out altitude (the env's failure events).

Transcription.  Hermite-Simpson direct collocation (separated form) on a uniform mesh in the
normalized time tau = t/t_f, states scaled to O(1): v = (V - V_i)/100 m/s, g = gamma/0.05 rad,
x_h = (h - h_i)/10 km, t_f in units of 100 s; the objective is -v(t_f).  The control is
collocated at the nodes and the interval midpoints and interpolated quadratically inside each
interval.  Solved by IPOPT with bounded ``max_iter`` and ``max_cpu_time`` so that infeasible
cases return a failure status in bounded time.  Dual variables of the Simpson defect
constraints, divided by the interval length, estimate the costates lambda(t) of the scaled
problem (used by :mod:`controllers.indirect` and the necessary-condition checks).

Mesh.  ``DEFAULT_INTERVALS`` = 60 comes from the convergence study in ``benchmarks/exact.py``:
on the eight paper cases the loss at N = 60 differs from N = 240 by <= 2e-5 m/s (N = 10: <= 0.02
m/s; N = 20: <= 1.2e-3 m/s), and N = 60 keeps 1-6 s intervals so that the interpolated control
is accurate on the env's 1 s grid.

Replay.  The env holds eta constant over each control interval [k dt, (k+1) dt].  The policy
therefore commands the *mean* of the optimal eta(t) over the coming interval (Gauss-Legendre
integral of the piecewise-quadratic control), which reproduces the optimizer's loss in the env
to <= 2e-3 m/s on the paper pull-ups and to <= 0.015 m/s on the cruise cases; holding the
sampled eta(t_k) instead would be first-order in dt.

Cruise and the env.  The optimum of (7b-c) dives below the cruise altitude, crosses gamma = 0
upward at the bottom of the dive, climbs and reaches gamma = 0 again (from above, eta_f ~ -2.41)
at the cruise altitude.  The env's default cruise stopping rule ("apex") therefore lets the
bottom of a dive pass and ends at the cruise point.  Requiring the *first* upward crossing to be
the cruise point (``SolverOptions.cruise_first_crossing``, the env's ``cruise_stop=
"first-upward"``) makes the four paper cruise cases infeasible even with eta = eta_max.
"""

from __future__ import annotations

import math
import time
import warnings
from dataclasses import dataclass, field, replace
from functools import lru_cache
from typing import Any

import casadi
import numpy as np

from aeroassist_env.dynamics import eom, rk4_step
from aeroassist_env.observation import ObservedState
from aeroassist_env.params import Model
from aeroassist_env.tasks import TASKS, EnvConfig, cruise_altitude_m, validate_entry
from controllers.base import GuidancePolicy, env_nominal

__all__ = [
    "DEFAULT_INTERVALS",
    "SolverOptions",
    "ExactSolution",
    "Scaling",
    "solve_exact",
    "simple_guess",
    "zero_order_guess",
    "law_guess",
    "constant_eta_cruise_guess",
    "cruise_starts",
    "ExactPolicy",
    "RecedingHorizonExactPolicy",
    "make_policy",
    "Guess",
    "scaled_rhs_function",
    "terminal_functions",
]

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
        upward gamma = 0 crossing, the env's cruise termination event (NOTES.md item 7).  The
        paper's problem (7b-c) has no such constraint: its optimum dives below the cruise
        altitude and climbs back, reaching gamma = 0 from above at the cruise altitude.
    cruise_altitude_tol_m : float or None
        Cruise only: the final altitude may lie within this distance of the cruise altitude
        implied by the final speed (the env's success tolerance).  ``None`` (default): the
        config's ``cruise_altitude_tol_m`` less a 5 m margin, i.e. the optimum of the env's
        task, which an open-loop replay (within ~1 m of the NLP) still meets.  ``0.0``: the
        paper's problem (7c), the exact cruise condition.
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
        interval midpoints (dual variables of the Simpson defects / interval length).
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


# --------------------------------------------------------------------------------------------
# Symbolic pieces built from the one dynamics function
# --------------------------------------------------------------------------------------------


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


# --------------------------------------------------------------------------------------------
# Initial guesses
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Guess:
    """A trajectory to start the NLP from: samples t [s], V, gamma, h, eta."""

    t_s: np.ndarray
    velocity_mps: np.ndarray
    fpa_rad: np.ndarray
    altitude_m: np.ndarray
    eta: np.ndarray
    source: str = "guess"

    @classmethod
    def from_solution(cls, sol: ExactSolution, t0_s: float = 0.0) -> Guess:
        """The part of ``sol`` after ``t0_s``, time re-based to 0 (receding-horizon warm start)."""
        t = np.concatenate([sol.t_s, sol.t_mid_s])
        order = np.argsort(t)
        t = t[order]
        st = np.concatenate([sol.states, sol.states_mid])[order]
        eta = np.concatenate([sol.eta, sol.eta_mid])[order]
        keep = t >= t0_s
        if keep.sum() < 3:
            keep[-3:] = True
        return cls(
            t[keep] - t[keep][0], st[keep, 0], st[keep, 1], st[keep, 2], eta[keep], "previous"
        )


def _simulate_constant(
    task: str, state: tuple, eta: float, model: Model, cfg: EnvConfig, hf: float, dt: float = 1.0
) -> tuple[str, list]:
    """Fly constant eta until the task event, a failure, or the time limit (RK4, math floats)."""
    rows = [(0.0, state[1], state[2], state[3], eta)]
    t = 0.0
    while t < cfg.max_time_s:
        new = rk4_step(state, eta, dt, model, math)
        t += dt
        rows.append((t, new[1], new[2], new[3], eta))
        if new[3] < cfg.floor_altitude_m:
            return "crash", rows
        if new[3] > cfg.skip_altitude_m:
            return "skip-out", rows
        if task == "pullup" and state[3] < hf <= new[3]:
            return "exit", rows
        if task == "cruise" and state[2] < 0.0 <= new[2]:
            return "cruise", rows
        state = new
    return "timeout", rows


def simple_guess(
    task: str,
    entry: tuple[float, float, float],
    exit_altitude_m: float,
    model: Model,
    cfg: EnvConfig,
) -> Guess | None:
    """Constant-eta trajectory used when no zero-order law is available.

    Pull-up: the first eta of a short list that exits through h_f.  Cruise: eta found by
    bisection so that the first upward gamma = 0 crossing (the bottom of the dive) lies at the
    cruise altitude implied by the speed there (the cruise NLP needs a guess that already
    reaches the cruise altitude).  Returns None when nothing flyable is found.
    """
    h, v, g = entry
    state = (0.0, v, g, h)

    def pack(rows: list, source: str) -> Guess:
        a = np.array(rows)
        return Guess(a[:, 0], a[:, 1], a[:, 2], a[:, 3], a[:, 4], source)

    if task == "pullup":
        for eta in (1.0, 1.5, 0.7, 2.0, 3.0, 0.4):
            reason, rows = _simulate_constant(task, state, eta, model, cfg, exit_altitude_m)
            if reason == "exit" and len(rows) >= 3:
                return pack(rows, f"constant eta={eta:g}")
        return None

    return _cruise_pd_guess(state, model, cfg)


def _fallback_guesses(
    task: str, entry: tuple, hf: float, model: Model, cfg: EnvConfig
) -> list[Guess]:
    """Further guesses tried when the first one does not converge (cruise: other PD periods)."""
    if task != "cruise":
        return []
    state = (0.0, entry[1], entry[2], entry[0])
    out = [_cruise_pd_guess(state, model, cfg, period) for period in (100.0, 60.0)]
    return [g for g in out if g is not None]


def _cruise_pd_guess(
    state: tuple, model: Model, cfg: EnvConfig, period_s: float = 150.0
) -> Guess | None:
    """Cruise guess that reaches the cruise altitude: a critically damped altitude-hold law
    d gamma/dt = -(w^2 (h - h_c(V)) + 2 w V gamma) / V, inverted for eta through :func:`eom`
    (lift per unit eta = gdot(eta=1) - gdot(eta=0)), flown until the state is closest to
    (h_c(V), gamma = 0) after the bottom of the dive."""
    w = 2.0 * math.pi / period_s
    eta_max = model.vehicle.eta_max
    rows = []
    t, dt, hc = 0.0, 1.0, 70e3
    while t <= min(cfg.max_time_s, 600.0):
        _, v, g, h = state
        hc = cruise_altitude_m(v, model, math, guess_m=hc)
        if not math.isfinite(hc):
            return None
        g0 = eom(state, 0.0, model, math)[2]
        lift = eom(state, 1.0, model, math)[2] - g0
        gdot_cmd = -(w * w * (h - hc) + 2.0 * w * v * math.sin(g)) / v
        eta = max(-eta_max, min(eta_max, (gdot_cmd - g0) / lift))
        rows.append((t, v, g, h, eta, hc))
        state = rk4_step(state, eta, dt, model, math)
        t += dt
        if state[3] < cfg.floor_altitude_m or state[3] > cfg.skip_altitude_m:
            return None
    a = np.array(rows)
    bottom = int(np.argmin(a[:, 3]))
    merit = ((a[:, 3] - a[:, 5]) / 300.0) ** 2 + (a[:, 2] / 0.002) ** 2
    merit[: bottom + 1] = np.inf
    end = int(np.argmin(merit))
    if end < 3:
        return None
    a = a[: end + 1]
    return Guess(a[:, 0], a[:, 1], a[:, 2], a[:, 3], a[:, 4], "altitude-hold")


def law_guess(
    law: str,
    task: str,
    entry: tuple[float, float, float],
    exit_altitude_m: float,
    model: Model,
    cfg: EnvConfig,
) -> Guess | None:
    """Closed-loop trajectory of the paper's ``law`` (``"zero"`` or ``"first"``) in the env on
    ``model``, or None when its episode does not meet the task (a cruise miss, a crash).

    Exceptions from the law propagate: a broken law must fail loudly, not silently change the
    optimizer's starting point.
    """
    import gymnasium as gym

    from aeroassist_env.registration import ENV_ID
    from aeroassist_env.rollout import run_episode
    from controllers import first_order, zero_order

    module = {"zero": zero_order, "first": first_order}[law]
    env_cfg = replace(
        cfg,
        task=task,
        truth=None,
        nominal=model,
        exit_altitude_m=exit_altitude_m if task == "pullup" else None,
    )
    env = gym.make(ENV_ID[task], config=env_cfg)
    try:
        policy = module.make_policy(task, env)
        options = {
            "entry_altitude_m": entry[0],
            "entry_velocity_mps": entry[1],
            "entry_fpa_rad": entry[2],
        }
        ep = run_episode(policy, task, options, env=env)
    finally:
        env.close()
    if ep.final.get("reason") not in ("exit", "cruise") or len(ep.time_s) < 3:
        return None
    if task == "cruise" and not ep.final.get("success", False):
        return None  # ended away from the cruise altitude: the NLP needs a guess that reaches it
    source = {"zero": "zero-order", "first": "first-order"}[law]
    return Guess(ep.time_s, ep.velocity_mps, ep.fpa_rad, ep.altitude_m, ep.eta, source)


def zero_order_guess(
    task: str,
    entry: tuple[float, float, float],
    exit_altitude_m: float,
    model: Model,
    cfg: EnvConfig,
) -> Guess | None:
    """:func:`law_guess` of the zero-order law (the default warm start)."""
    return law_guess("zero", task, entry, exit_altitude_m, model, cfg)


CRUISE_CONSTANT_ETAS = (0.5, 1.0, 2.0)


def constant_eta_cruise_guess(
    entry: tuple[float, float, float], eta: float, model: Model, cfg: EnvConfig
) -> Guess | None:
    """Constant-eta cruise start: fly eta from the entry (until the top of the climb after the
    dive, a crash or a skip-out) and keep the trajectory up to the point nearest the hand-off
    set (in |err|/300 m, |gamma|/2e-3 rad) after the bottom of the dive; None if it never
    climbs back."""
    h, v, g = entry
    state = (0.0, v, g, h)
    rows = []
    hc = 70e3
    for k in range(int(min(cfg.max_time_s, 600.0)) + 1):
        _, vk, gk, hk = state
        hc = cruise_altitude_m(vk, model, math, guess_m=hc)
        if not math.isfinite(hc):
            return None
        rows.append((float(k), vk, gk, hk, eta, hc))
        new = rk4_step(state, eta, 1.0, model, math)
        if not cfg.floor_altitude_m < new[3] < cfg.skip_altitude_m or (gk > 0.0 >= new[2]):
            break
        state = new
    a = np.array(rows)
    bottom = int(np.argmin(a[:, 3]))
    merit = ((a[:, 3] - a[:, 5]) / 300.0) ** 2 + (a[:, 2] / 0.002) ** 2
    merit[: bottom + 1] = np.inf
    end = int(np.argmin(merit))
    if end < 3 or not np.isfinite(merit[end]):
        return None
    a = a[: end + 1]
    return Guess(a[:, 0], a[:, 1], a[:, 2], a[:, 3], a[:, 4], f"constant eta={eta:g}")


def cruise_starts(entry: tuple[float, float, float], model: Model, cfg: EnvConfig) -> list[Guess]:
    """The multi-start set of the cruise NLP: the zero- and first-order laws (when they meet
    the task from this entry), constant-eta flights and the altitude-hold guess."""
    starts = [law_guess(law, "cruise", entry, math.nan, model, cfg) for law in ("zero", "first")]
    starts += [constant_eta_cruise_guess(entry, eta, model, cfg) for eta in CRUISE_CONSTANT_ETAS]
    starts.append(_cruise_pd_guess((0.0, entry[1], entry[2], entry[0]), model, cfg))
    return [g for g in starts if g is not None]


# --------------------------------------------------------------------------------------------
# The NLP
# --------------------------------------------------------------------------------------------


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


def solve_exact(
    task: str,
    entry_altitude_m: float,
    entry_velocity_mps: float,
    entry_fpa_rad: float,
    exit_altitude_m: float | None = None,
    model: Model | None = None,
    config: EnvConfig | None = None,
    warm_start: Guess | ExactSolution | str | None = "auto",
    n_intervals: int = DEFAULT_INTERVALS,
    options: SolverOptions | None = None,
) -> ExactSolution:
    """Minimum-velocity-loss trajectory (eqs. 4-7 problem) by Hermite-Simpson collocation + IPOPT.

    Parameters
    ----------
    task : {"pullup", "cruise"}
    entry_altitude_m, entry_velocity_mps, entry_fpa_rad : float
        Entry state (h_i, V_i, gamma_i).
    exit_altitude_m : float or None
        Pull-up exit altitude h_f (None: the config's, else h_i, the paper's choice).  Ignored
        for cruise.
    model : Model or None
        The model optimized (None: ``config.nominal``, else the default Model()).
    config : EnvConfig or None
        Supplies the altitude floor and skip-out bounds (None: defaults).
    warm_start : Guess, ExactSolution, "auto", "zero-order", "simple" or None
        Initial guess: a trajectory, a previous solution, ``"auto"`` (pull-up: the zero-order
        closed loop, else :func:`simple_guess`; cruise: the best of every start of
        :func:`cruise_starts`, the band makes it multi-modal), ``"zero-order"`` (one start
        from the zero-order law, else :func:`simple_guess`: the cheap single-start solve),
        ``"simple"`` or None (same as "simple").
    n_intervals : int
        Number of collocation intervals (default from the mesh study).
    options : SolverOptions or None

    Returns
    -------
    ExactSolution
        Always returns (never raises for an infeasible problem): check ``success``/``message``.

    Raises
    ------
    ValueError
        Invalid task, entry state, exit altitude or n_intervals.
    """
    if task not in TASKS:
        raise ValueError(f"task must be one of {TASKS}, got {task!r}")
    if not (isinstance(n_intervals, int) and 4 <= n_intervals <= 2000):
        raise ValueError(f"n_intervals must be an integer in [4, 2000], got {n_intervals!r}")
    cfg = config if config is not None else EnvConfig(task=task, nominal=model or Model())
    if cfg.task != task:
        cfg = replace(cfg, task=task)
    model = model if model is not None else cfg.nominal
    opts = options if options is not None else SolverOptions()
    if exit_altitude_m is None:
        exit_altitude_m = (
            cfg.exit_altitude_m if cfg.exit_altitude_m is not None else entry_altitude_m
        )
    hf = float(exit_altitude_m) if task == "pullup" else math.nan
    validate_entry(cfg, entry_altitude_m, entry_velocity_mps, entry_fpa_rad, hf)
    entry = (float(entry_altitude_m), float(entry_velocity_mps), float(entry_fpa_rad))
    c0 = time.perf_counter()
    tol_m = opts.cruise_altitude_tol_m
    if tol_m is None:  # the env task's tolerance, 5 m inside it (see SolverOptions)
        tol_m = max(cfg.cruise_altitude_tol_m - CRUISE_TOL_MARGIN_M, 0.0)
    tol_g = opts.cruise_fpa_tol_rad
    if tol_g is None:
        handoff = cfg.cruise_stop == "handoff"
        tol_g = cfg.cruise_fpa_tol_rad * (1.0 - CRUISE_FPA_MARGIN) if handoff else 0.0
    tr = _transcription(
        task, model, n_intervals, float(cfg.floor_altitude_m), float(cfg.skip_altitude_m), opts
    )
    if task == "cruise" and warm_start == "auto":
        return _solve_multistart(tr, entry, hf, cruise_starts(entry, model, cfg), tol_m, tol_g, c0)
    if isinstance(warm_start, ExactSolution):
        guess = Guess.from_solution(warm_start) if warm_start.t_s.size else None
    elif isinstance(warm_start, Guess):
        guess = warm_start
    elif warm_start in ("auto", "zero-order"):
        guess = zero_order_guess(task, entry, hf, model, cfg) or simple_guess(
            task, entry, hf, model, cfg
        )
    elif warm_start in ("simple", None):
        guess = simple_guess(task, entry, hf, model, cfg)
    else:
        allowed = "a Guess, an ExactSolution, 'auto', 'zero-order', 'simple' or None"
        raise ValueError(f"warm_start must be {allowed}, got {warm_start!r}")
    if guess is None:
        return _no_guess(task, entry, hf, time.perf_counter() - c0)
    sol = tr.solve(entry, hf, guess, tol_m, tol_g)
    if not sol.success and (warm_start in ("auto", "zero-order", "simple", None)):
        spent = sol.solve_time_s
        for extra in _fallback_guesses(task, entry, hf, model, cfg):
            retry = tr.solve(entry, hf, extra, tol_m, tol_g)
            spent += retry.solve_time_s
            if retry.success:
                return replace(
                    retry, solve_time_s=spent, message=retry.message + " (fallback guess)"
                )
    return sol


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


def _solve_multistart(
    tr: _Transcription,
    entry: tuple,
    hf: float,
    guesses: list[Guess],
    tol_m: float,
    tol_g: float,
    c0: float,
) -> ExactSolution:
    """Solve from every start and keep the best converged one (the cruise band makes the
    problem multi-modal: the set is met after the climb-back on some entries, on the way up
    from the bottom of the dive on others).  ``starts`` records every start's outcome."""
    if not guesses:
        return _no_guess(tr.task, entry, hf, time.perf_counter() - c0)
    sols = [tr.solve(entry, hf, g, tol_m, tol_g) for g in guesses]
    spent = sum(s.solve_time_s for s in sols)
    starts = tuple((s.guess_source, bool(s.success), float(s.velocity_loss_mps)) for s in sols)
    ok = [s for s in sols if s.success]
    best = min(ok, key=lambda s: s.velocity_loss_mps) if ok else sols[0]
    note = f" (best of {len(sols)} starts: {best.guess_source}; {len(ok)} converged)"
    return replace(best, solve_time_s=spent, message=best.message + note, starts=starts)


# --------------------------------------------------------------------------------------------
# Policies
# --------------------------------------------------------------------------------------------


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
            "solve_time_s": float(sol.solve_time_s),
            "iterations": int(sol.iterations),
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

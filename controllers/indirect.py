"""Indirect cross-check of the exact optimum: the Pontryagin boundary-value problem.

The paper (eqs. 4-7) states the Euler-Lagrange equations for its non-dimensional model (2).
The env and the direct method use the full dimensional equations (1), so the BVP here is the
same construction for eqs. (1), in the scaled variables of :mod:`controllers.exact`
(tau = t/t_f, xs = (v, g, x_h), T = t_f/100 s, cost J = -v(t_f)):

* Hamiltonian H = lambda . f(xs, eta, T), with f the scaled :func:`aeroassist_env.dynamics.eom`
  (CasADi symbols: the costate equations are obtained by symbolic differentiation of the one
  dynamics function, never by a hand copy);
* costates d lambda/d tau = -dH/dxs (eq. 4);
* optimal control: H is exactly quadratic in eta (C_D = C_D0 + K C_L^2) and convex when
  lambda_v < 0, so H_eta = 0 (eq. 6) gives eta* = -H_eta(0)/H_etaeta(0), clipped to
  |eta| <= eta_max (Pontryagin's minimum principle for the bounded control);
* H = 0 at t_f (free final time; eq. 5; H is constant because nothing depends on t);
* transversality (7a) pull-up: h(t_f) = h_f, lambda_v(t_f) = -1, lambda_g(t_f) = 0;
  cruise: gamma(t_f) = 0, psi(x_f) = 0 (the cruise condition of :func:`terminal_functions`),
  lambda_v(t_f) = -1 + nu dpsi/dv, lambda_h(t_f) = nu dpsi/dx_h (lambda_g(t_f) is free with
  the gamma(t_f) = 0 multiplier).

The altitude floor is not modelled as a state constraint here: on the paper cases it is not
active (the check reports it when it is).  Solved by :func:`scipy.integrate.solve_bvp`, started
from the direct solution's trajectory and costate estimates.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from functools import lru_cache

import casadi
import numpy as np
from scipy.integrate import solve_bvp

from aeroassist_env.params import Model
from controllers.exact import (
    FPA_SCALE_RAD,
    H_SCALE_M,
    T_SCALE_S,
    ExactSolution,
    Scaling,
    scaled_rhs_function,
    terminal_functions,
)

__all__ = ["IndirectSolution", "solve_indirect", "hamiltonian_functions"]


@dataclass(frozen=True)
class IndirectSolution:
    """Result of :func:`solve_indirect`.

    Attributes
    ----------
    status : int
        ``scipy.integrate.solve_bvp`` status (0 = converged).
    success : bool
    message : str
    t_s : array (m,)
    states : array (m, 3)
        (V, gamma, h).
    costates : array (m, 3)
        Scaled-problem costates (lambda_v, lambda_g, lambda_h).
    eta : array (m,)
        eta* from the minimum principle.
    velocity_loss_mps, t_f_s : float
    hamiltonian_max_abs : float
        max |H| along the solution (should be ~0, eq. 5).
    nu : float
        Cruise-condition multiplier (NaN for the pull-up).
    solve_time_s : float
    """

    status: int
    success: bool
    message: str
    t_s: np.ndarray
    states: np.ndarray
    costates: np.ndarray
    eta: np.ndarray
    velocity_loss_mps: float
    t_f_s: float
    hamiltonian_max_abs: float
    nu: float
    solve_time_s: float


@lru_cache(maxsize=8)
def hamiltonian_functions(model: Model) -> dict[str, casadi.Function]:
    """CasADi Functions of the scaled problem, all derived from :func:`aeroassist_env.dynamics.eom`.

    ``H(xs, lam, eta, T, off)``, ``H_eta``, ``eta_star(xs, lam, T, off)`` (eq. 6 with bounds),
    ``F(y, T, off) -> dy/dtau`` with y = [xs; lam] (eqs. 1 and 4), its Jacobians ``F_y``,
    ``F_T``, and ``psi_grad(xs, off)`` (gradient of the cruise condition).
    """
    rhs = scaled_rhs_function(model)
    xs = casadi.SX.sym("xs", 3)
    lam = casadi.SX.sym("lam", 3)
    eta = casadi.SX.sym("eta")
    big_t = casadi.SX.sym("T")
    off = casadi.SX.sym("off", 3)
    f = rhs(xs, eta, big_t, off)
    ham = casadi.dot(lam, f)
    h_eta = casadi.jacobian(ham, eta)
    h_etaeta = casadi.jacobian(h_eta, eta)
    # H is exactly quadratic in eta: one Newton step from 0 is its stationary point.
    eta_free = -casadi.substitute(h_eta, eta, 0.0) / casadi.substitute(h_etaeta, eta, 0.0)
    eta_max = model.vehicle.eta_max
    eta_star = casadi.fmin(casadi.fmax(eta_free, -eta_max), eta_max)
    h_x = casadi.gradient(ham, xs)
    y = casadi.vertcat(xs, lam)
    dy = casadi.substitute(casadi.vertcat(f, -h_x), eta, eta_star)
    ham_star = casadi.substitute(ham, eta, eta_star)
    psi = terminal_functions(model)(xs, off)
    return {
        "H": casadi.Function("H", [xs, lam, eta, big_t, off], [ham]),
        "H_eta": casadi.Function("H_eta", [xs, lam, eta, big_t, off], [h_eta]),
        "H_star": casadi.Function("H_star", [y, big_t, off], [ham_star]),
        "eta_star": casadi.Function("eta_star", [y, big_t, off], [eta_star]),
        "F": casadi.Function("F", [y, big_t, off], [dy]),
        "F_y": casadi.Function("F_y", [y, big_t, off], [casadi.jacobian(dy, y)]),
        "F_T": casadi.Function("F_T", [y, big_t, off], [casadi.jacobian(dy, big_t)]),
        "psi_grad": casadi.Function("psi_grad", [xs, off], [casadi.gradient(psi, xs)]),
    }


def solve_indirect(
    direct: ExactSolution, model: Model | None = None, tol: float = 1e-6, max_nodes: int = 20000
) -> IndirectSolution:
    """Solve the Pontryagin BVP started from a direct solution (trajectory, costates, t_f).

    Parameters
    ----------
    direct : ExactSolution
        A successful :func:`controllers.exact.solve_exact` result (its entry, exit altitude,
        trajectory and costate estimates seed the BVP).
    model : Model or None
        The model (must be the one the direct problem used; default Model()).
    tol : float
        ``solve_bvp`` residual tolerance.

    Raises
    ------
    ValueError
        If ``direct`` holds no trajectory.
    """
    if direct.t_s.size == 0:
        raise ValueError(
            "direct solution holds no trajectory (failed solve): nothing to start from"
        )
    model = model if model is not None else Model()
    fns = hamiltonian_functions(model)
    h_i, v_i, g_i = direct.entry
    sc = Scaling(v_i, h_i)
    off = sc.offset
    x0 = sc.to_scaled(v_i, g_i, h_i)
    cruise = direct.task == "cruise"
    hf_s = (direct.exit_altitude_m - h_i) / H_SCALE_M if not cruise else 0.0
    psi_fn = terminal_functions(model)
    # The direct optimum may end off the exact cruise altitude, within the tolerance: the BVP
    # keeps that altitude offset s fixed, psi(V, h - s) = 0 (the same terminal manifold).
    shift_m = (
        direct.cruise_altitude_error_m
        if cruise and math.isfinite(direct.cruise_altitude_error_m)
        else 0.0
    )
    shift = np.array([0.0, 0.0, shift_m / H_SCALE_M])
    # Likewise the final flight-path angle: 0 under (22a), or on the hand-off set's edge
    # |gamma_f| = tol_g where that bound is active; the BVP keeps the direct value.
    gamma_f_s = float(direct.states[-1, 1]) / FPA_SCALE_RAD if cruise else 0.0
    n = len(direct.t_mid_s)

    # Initial mesh: nodes and midpoints; costates (known at midpoints) interpolated to nodes.
    tau_nodes = np.linspace(0.0, 1.0, n + 1)
    tau_mid = 0.5 * (tau_nodes[:-1] + tau_nodes[1:])
    tau = np.sort(np.concatenate([tau_nodes, tau_mid]))
    states = np.concatenate([direct.states, direct.states_mid])[
        np.argsort(np.concatenate([tau_nodes, tau_mid]))
    ]
    xs = sc.to_scaled(states[:, 0], states[:, 1], states[:, 2])
    lam = np.stack([np.interp(tau, tau_mid, direct.costates[:, i]) for i in range(3)], -1)
    # Linear extrapolation to the end nodes (np.interp holds the end values).
    for end, (a, b) in ((0, (0, 1)), (-1, (-1, -2))):
        slope = (direct.costates[a] - direct.costates[b]) / (tau_mid[a] - tau_mid[b])
        lam[end] = direct.costates[a] + slope * (tau[end] - tau_mid[a])
    y0 = np.concatenate([xs, lam], axis=1).T
    big_t0 = direct.t_f_s / T_SCALE_S
    if cruise:
        nu0 = float(direct.terminal_multipliers[1]) if direct.terminal_multipliers.size > 1 else 0.0
        grad = np.asarray(fns["psi_grad"](xs[-1] - shift, off)).ravel()
        if abs(grad[2]) > 1e-12:
            nu0 = lam[-1, 2] / grad[2]
        p0 = np.array([big_t0, nu0])
    else:
        p0 = np.array([big_t0])

    def fun(t: np.ndarray, y: np.ndarray, p: np.ndarray) -> np.ndarray:
        return np.asarray(fns["F"](y, p[0], off))

    def fun_jac(t: np.ndarray, y: np.ndarray, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        m = y.shape[1]
        jy = np.asarray(fns["F_y"](y, p[0], off)).reshape(6, m, 6).transpose(0, 2, 1)
        jt = np.asarray(fns["F_T"](y, p[0], off)).reshape(6, 1, m)
        jp = jt if not cruise else np.concatenate([jt, np.zeros((6, 1, m))], axis=1)
        return jy, jp

    def bc(ya: np.ndarray, yb: np.ndarray, p: np.ndarray) -> np.ndarray:
        ham_f = float(fns["H_star"](yb, p[0], off))
        res = [ya[0] - x0[0], ya[1] - x0[1], ya[2] - x0[2]]
        if cruise:
            grad = np.asarray(fns["psi_grad"](yb[:3] - shift, off)).ravel()
            nu = p[1]
            res += [
                yb[1] - gamma_f_s,
                float(psi_fn(yb[:3] - shift, off)),
                yb[3] - (-1.0 + nu * grad[0]),
                yb[5] - nu * grad[2],
                ham_f,
            ]
        else:
            res += [yb[2] - hf_s, yb[3] + 1.0, yb[4], ham_f]
        return np.array(res)

    c0 = time.perf_counter()
    with np.errstate(all="ignore"):
        res = solve_bvp(fun, bc, tau, y0, p=p0, fun_jac=fun_jac, tol=tol, max_nodes=max_nodes)
    elapsed = time.perf_counter() - c0
    big_t = float(res.p[0])
    tt = np.linspace(0.0, 1.0, 2001)
    y = res.sol(tt)
    ham = np.asarray(fns["H_star"](y, big_t, off)).ravel()
    eta = np.asarray(fns["eta_star"](y, big_t, off)).ravel()
    phys = sc.to_physical(y[:3].T)
    problems = []
    if res.status != 0:
        problems.append(res.message)
    if not np.all(np.isfinite(y)):
        problems.append("non-finite solution")
    floor_hit = direct.min_altitude_m
    message = "converged" if not problems else "; ".join(problems)
    if math.isfinite(floor_hit) and np.min(phys[:, 2]) < floor_hit - 100.0:
        message += " (dips below the direct solution's minimum altitude)"
    return IndirectSolution(
        status=int(res.status),
        success=not problems,
        message=message,
        t_s=tt * big_t * T_SCALE_S,
        states=phys,
        costates=y[3:].T,
        eta=eta,
        velocity_loss_mps=float(v_i - phys[-1, 0]),
        t_f_s=big_t * T_SCALE_S,
        hamiltonian_max_abs=float(np.max(np.abs(ham))),
        nu=float(res.p[1]) if cruise else math.nan,
        solve_time_s=elapsed,
    )

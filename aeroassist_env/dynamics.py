"""The equations of motion (1), their RK4 integration and terminal-event location.

:func:`eom` is the project's only copy of the dynamics.  It is written on an array namespace
``xp`` so that the same function evaluates

* Python floats with ``xp=math`` (the scalar env: fastest for one vehicle),
* numpy arrays with ``xp=numpy`` (the vector env, batched predictions),
* CasADi symbols with ``xp=casadi`` (the exact optimal-control transcription).

A state is the tuple ``(range_m, velocity_mps, fpa_rad, altitude_m)``: a tuple rather than an
array so that each component can be a float, an array of any shape or a CasADi expression.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from types import ModuleType
from typing import Any

import numpy as np

from aeroassist_env.params import Model

__all__ = ["State", "eom", "rk4_step", "locate_crossing"]

State = tuple[Any, Any, Any, Any]


def eom(state: State, eta: Any, model: Model, xp: ModuleType = math) -> State:
    """Right-hand side of the planar equations of motion (1) about a non-rotating sphere.

    dl/dt = V cos(gamma)
    dV/dt = -(1/2) rho V^2 S C_D / m - g sin(gamma)
    dgamma/dt = (1/2) rho V S C_L / m + (V/r - g/V) cos(gamma)
    dh/dt = V sin(gamma)

    with r = R_e + h, g = mu / r^2, C_L = eta C_L*, C_D = C_D0 + K C_L^2 and exact sin/cos
    (the paper's small-angle assumption is used only in its guidance derivation, never here).

    Parameters
    ----------
    state : tuple
        ``(range_m, velocity_mps, fpa_rad, altitude_m)``; floats, arrays or CasADi symbols.
    eta : float, array or symbol
        Normalized lift coefficient C_L / C_L* (not clipped here).
    model : Model
        Planet, atmosphere and vehicle.
    xp : module
        ``math``, ``numpy`` or ``casadi``, matching the type of ``state``.

    Returns
    -------
    tuple
        Time derivatives of the four state components.
    """
    _, v, gamma, h = state
    veh = model.vehicle
    r = model.planet.radius_m + h
    g = model.planet.mu_m3ps2 / (r * r)
    rho = model.atmosphere.density(h, xp)
    cl = eta * veh.cl_star
    cd = veh.cd0 + veh.k_induced * cl * cl
    half_rho_v_over_ms = 0.5 * rho * v / veh.mass_per_area_kgpm2  # (1/2) rho V S / m
    sg = xp.sin(gamma)
    cg = xp.cos(gamma)
    return (
        v * cg,
        -half_rho_v_over_ms * v * cd - g * sg,
        half_rho_v_over_ms * cl + (v / r - g / v) * cg,
        v * sg,
    )


def rk4_step(state: State, eta: Any, dt: Any, model: Model, xp: ModuleType = math) -> State:
    """One classical Runge-Kutta step of :func:`eom` with ``eta`` held constant over ``dt``."""
    # Unrolled over the four components: the scalar env's hot path (no zip/tuple machinery).
    x0, x1, x2, x3 = state
    half = 0.5 * dt
    a0, a1, a2, a3 = eom(state, eta, model, xp)
    b0, b1, b2, b3 = eom(
        (x0 + half * a0, x1 + half * a1, x2 + half * a2, x3 + half * a3), eta, model, xp
    )
    c0, c1, c2, c3 = eom(
        (x0 + half * b0, x1 + half * b1, x2 + half * b2, x3 + half * b3), eta, model, xp
    )
    d0, d1, d2, d3 = eom((x0 + dt * c0, x1 + dt * c1, x2 + dt * c2, x3 + dt * c3), eta, model, xp)
    sixth = dt / 6.0
    return (
        x0 + sixth * (a0 + 2.0 * b0 + 2.0 * c0 + d0),
        x1 + sixth * (a1 + 2.0 * b1 + 2.0 * c1 + d1),
        x2 + sixth * (a2 + 2.0 * b2 + 2.0 * c2 + d2),
        x3 + sixth * (a3 + 2.0 * b3 + 2.0 * c3 + d3),
    )


def locate_crossing(
    state0: State,
    eta: np.ndarray,
    dt: float,
    event: Callable[[State], np.ndarray],
    model: Model,
    time_tol_s: float = 1e-7,
    max_iter: int = 60,
) -> tuple[np.ndarray, State]:
    """Locate, inside one RK4 step, where ``event(state)`` crosses zero upward.

    ``event(state0) < 0 <= event(rk4_step(state0, eta, dt))`` must hold for every element.
    The state at an intermediate time tau is the RK4 step of size tau from ``state0`` with the
    same held control (as accurate as the step itself), and tau is found by the Illinois
    variant of regula falsi, vectorized over the batch.  This makes the reported terminal state
    independent of the control interval, up to the integration error.

    Parameters
    ----------
    state0 : tuple of numpy arrays, shape (n,)
        State at the start of the step.
    eta : numpy array, shape (n,)
        Control held over the step.
    dt : float or numpy array, shape (n,)
        Step length [s] (per element when an array: the crossing is sought in [0, dt]).
    event : callable
        Event function of a state tuple (numpy, elementwise).

    Returns
    -------
    tau : numpy array, shape (n,)
        Time of the crossing after the start of the step [s], in (0, dt].
    state : tuple of numpy arrays
        The state at ``tau``.
    """
    n = np.shape(eta)[0]
    a = np.zeros(n)
    b = np.broadcast_to(np.asarray(dt, dtype=float), (n,)).copy()
    fa = np.asarray(event(state0), dtype=float) * np.ones(n)
    fb = np.asarray(event(rk4_step(state0, eta, b, model, np)), dtype=float) * np.ones(n)
    c = b.copy()
    side = np.zeros(n, dtype=int)
    for _ in range(max_iter):
        denom = fb - fa
        safe = np.where(denom != 0.0, denom, 1.0)
        c_new = np.where(denom != 0.0, b - fb * (b - a) / safe, 0.5 * (a + b))
        c_new = np.clip(c_new, a, b)
        converged = np.abs(c_new - c) <= time_tol_s
        c = c_new
        if np.all(converged):
            break
        fc = np.asarray(event(rk4_step(state0, eta, c, model, np)), dtype=float)
        right = fc >= 0.0  # the crossing lies in [a, c]
        # Illinois: halve the value kept at the stale end when the same end moves twice.
        fa = np.where(right, np.where(side == 1, 0.5 * fa, fa), fc)
        fb = np.where(right, fc, np.where(side == -1, 0.5 * fb, fb))
        a = np.where(right, a, c)
        b = np.where(right, c, b)
        side = np.where(right, 1, -1)
    return c, rk4_step(state0, eta, c, model, np)

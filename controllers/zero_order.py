"""Zero-order feedback guidance laws of the paper: pull-up (17b)/(18)/(21), cruise (28)/(29).

Notation (eq. 2): u = ln(V / sqrt(mu/R_e)), delta = exp(-beta h), z the non-dimensional
independent variable (dz = -d delta / gamma), A1, A2, epsilon from the *nominal* exponential
model (:func:`aeroassist_env.params.nondimensional`).  eta is the normalized lift coefficient
C_L / C_L*; :class:`controllers.base.GuidancePolicy` clips it to the vehicle's eta_max.

Each law is written once, as pure functions generic over ``xp`` (as
:func:`aeroassist_env.dynamics.eom`): ``xp=numpy`` for a batch from the vector env,
``xp=controllers.base.floats`` (math plus ``where``, ``sign``, ...) for one observation, the
single-``predict`` path (target 10 us: met by the float evaluation of the same functions, so
no separate scalar copy is kept).  The law with its fallbacks is :func:`pullup_eta` /
:func:`cruise_eta`; the glue is :class:`~controllers.roots.RootTracker` (the Appendix's z_f
tracking per batch slot: its Newton update is generic, the full re-solve is numpy) and the two
policy classes.

Deviations from the printed equations (each covered by ``tests/test_zero_order.py``):

* Cubic (29), coefficient C1: the print has ``-6 delta / A1``; re-deriving the cubic from (23),
  (26a), (26c), (27) gives ``-6 delta / A2`` (``NOTES.md`` item 2).  We use the derived form;
  the test re-derives both polynomials with sympy.
* Pull-up, the switch from (17b) to (21): the paper gives no threshold, and (21),
  eta = A2 z_f / (2 gamma), is singular at gamma = 0.  We use (21) only where
  ``gamma > 0`` and ``k = A2 z_f / gamma < SWITCH_K`` (= 0.25).  On the root of (18) the exact
  law is eta = (sqrt(1 + k^2) - 1) / k = k/2 - k^3/8 + ..., so the jump at the switch is
  relative ~ k^2/4 = 1.6 % of an eta of ~0.12 (measured on the 90 km pull-up: 0.1238 -> 0.1217
  at t = 200 s, 69 s before the exit; ``eval/reproduce.py``); below the threshold (17b)'s
  numerator is a cancellation of order k^2/6 < 1 %, which amplifies the Newton-tracking error of
  z_f by > 100.  (21) is never evaluated near its own singularity: gamma > A2 z_f / 0.25 > 0.
* Pull-up root admissibility: (18) factors as phi(z) psi(z) with
  phi = 3 Dd + 2 gamma z + z sqrt(gamma^2 + A2^2 z^2) (Dd = delta_f - delta) and psi the same
  with the sign of the square root flipped.  Roots of phi give eta > 0 and a zero-order arrival
  at delta_f *climbing* (gamma_f = (gamma + sqrt(...)) / 2 >= 0, eq. 19); roots of psi arrive
  descending (gamma_f <= 0), which is not an exit.  We admit only phi-roots ("exit-climbing",
  test ``3 Dd + 2 gamma z_f <= 0``), then apply the Appendix's least-cost rule among them.  At
  the paper's entry points there is a single positive root and the rule changes nothing.
* Root monitoring: the Appendix tracks the root by one Newton step per call and re-solves when
  the signs of F' or F'' differ from their initial values.  For the pull-up the F'' test raises
  false alarms (F'' > 0 at entry, < 0 near the exit on the same, correct root: ``NOTES.md``
  item 5), so we monitor F' and the exit-climbing branch instead.  The cruise keeps F' and F''.
  On a failed check (or a non-positive / non-finite Newton iterate) the polynomial is re-solved
  and the admissible root *nearest the previous z_f* is taken (continuity with the past).
* Fallbacks (never NaN, never an exception in flight): pull-up at or above the exit altitude
  and not descending -> eta = 0 (maneuver complete; also the limit of (21)); no admissible root
  -> eta = 1 below the exit altitude (max-L/D pull-up) or 0 above it.  Cruise without a positive
  root of (29) -> eta = -1 (the cruise command, eta_f = -1 of section "Guidance to an optimal
  cruise altitude").
* The cruise cubic uses the approximate terminal constraint (23) as the paper does; the env
  scores the exact (22b).  Under this law the vehicle crosses gamma = 0 upward 2.6-4.9 km below
  the cruise altitude with eta ~ +1, then gamma settles near the asymptote 4 A1 eps / A2 > 0 with
  eta -> -1 (``NOTES.md`` item 7): gamma never returns to 0, so the env's ``cruise_stop="apex"``
  rule times out; ``"first-upward"`` ends at the crossing.
"""

from __future__ import annotations

import math
from types import ModuleType
from typing import Any

import numpy as np

from aeroassist_env.observation import ObservedState
from aeroassist_env.params import Model, NonDimensional
from controllers.base import (
    FloatPathPolicy,
    GuidancePolicy,
    build_task_policy,
    fast_decode,
    floats,
)
from controllers.roots import (
    RootTracker,
    same_sign,
)

__all__ = [
    "floats",
    "SWITCH_K",
    "quartic_coefficients",
    "cubic_coefficients",
    "pullup_exit_climbing",
    "pullup_cost",
    "cruise_cost",
    "pullup_eta_17b",
    "pullup_eta_21",
    "pullup_eta_on_root",
    "pullup_command",
    "pullup_done",
    "pullup_eta",
    "cruise_eta",
    "cruise_eta_28",
    "pullup_open_loop",
    "cruise_open_loop",
    "cruise_multipliers",
    "ZeroOrderPullUp",
    "ZeroOrderCruise",
    "make_policy",
    "fast_decode",
]

SWITCH_K = 0.25
"""Switch from (17b) to (21) when gamma > 0 and A2 z_f / gamma < SWITCH_K (see module doc)."""

FALLBACK_PULLUP_BELOW = 1.0
FALLBACK_PULLUP_ABOVE = 0.0
FALLBACK_CRUISE = -1.0


# --------------------------------------------------------------------------------------------
# Polynomials (18) and (29)
# --------------------------------------------------------------------------------------------
def quartic_coefficients(gamma: Any, ddelta: Any, A2: float) -> tuple[Any, ...]:
    """Coefficients (leading first) of the pull-up quartic (18) in z_f.

    z_f^4 - (3/A2^2) [ (gamma z_f)^2 + 4 (delta_f - delta) gamma z_f + 3 (delta_f - delta)^2 ] = 0

    Parameters
    ----------
    gamma : float or array
        Current flight-path angle [rad].
    ddelta : float or array
        delta_f - delta (target minus current non-dimensional density).
    A2 : float
        Lift constant of eq. (2).
    """
    k = 3.0 / (A2 * A2)
    return (
        1.0,
        0.0 * gamma,
        -k * gamma * gamma,
        -4.0 * k * ddelta * gamma,
        -3.0 * k * ddelta * ddelta,
    )


def cubic_coefficients(u: Any, gamma: Any, delta: Any, nd: NonDimensional) -> tuple[Any, ...]:
    """Coefficients (1, C2, C1, C0) of the cruise cubic (29), with C1 as re-derived.

    C2 = 2 gamma / A2 - 16 A1 eps / A2^2
    C1 = -6 delta / A2 + 12 eps [u + 2 A1 gamma / (3 A2)] / A2^2   (print: -6 delta / A1)
    C0 = -16 A1 eps gamma^2 / A2^4
    """
    A1, A2, eps = nd.A1, nd.A2, nd.epsilon
    c2 = 2.0 * gamma / A2 - 16.0 * A1 * eps / (A2 * A2)
    c1 = -6.0 * delta / A2 + 12.0 * eps * (u + 2.0 * A1 * gamma / (3.0 * A2)) / (A2 * A2)
    c0 = -16.0 * A1 * eps * gamma * gamma / A2**4
    return (1.0, c2, c1, c0)


# --------------------------------------------------------------------------------------------
# Pull-up: commands (17b), (21), predicted cost, open-loop solution (14)
# --------------------------------------------------------------------------------------------
def pullup_exit_climbing(gamma: Any, ddelta: Any, zf: Any) -> Any:
    """True where z_f is a root of the exit-climbing factor phi of (18): 3 Dd + 2 gamma z_f <= 0.

    On phi's roots 3 Dd + 2 gamma z_f = -z_f sqrt(gamma^2 + A2^2 z_f^2) < 0 and the zero-order
    final flight-path angle (19) is >= 0; on psi's roots the expression is > 0.
    """
    return 3.0 * ddelta + 2.0 * gamma * zf <= 0.0


def pullup_eta_17b(gamma: Any, ddelta: Any, zf: Any, A2: float) -> Any:
    """Eq. (17b): eta0 = -3 (delta_f - delta + gamma z_f) / (A2 z_f^2)."""
    return -3.0 * (ddelta + gamma * zf) / (A2 * zf * zf)


def pullup_eta_21(gamma: Any, zf: Any, A2: float) -> Any:
    """Eq. (21), the z_f -> 0 limit of (17b): eta0 = A2 z_f / (2 gamma) (singular at gamma = 0)."""
    return A2 * zf / (2.0 * gamma)


def pullup_eta_on_root(gamma: Any, zf: Any, A2: float, xp: ModuleType = math) -> Any:
    """(17b) evaluated on an exit-climbing root of (18), in a form free of cancellation.

    On phi(z_f) = 0, delta_f - delta + gamma z_f = (z_f/3)(gamma - s), s = sqrt(gamma^2 +
    A2^2 z_f^2), so (17b) = (s - gamma)/(A2 z_f) = A2 z_f / (gamma + s): finite at gamma = 0
    (= 1) and -> (21) as A2 z_f / gamma -> 0 for gamma > 0.  Used for the open-loop solution
    and the first-order law, whose partials need eta0 on the root manifold.
    """
    s = xp.sqrt(gamma * gamma + A2 * A2 * zf * zf)
    return A2 * zf / (gamma + s)


def pullup_command(
    gamma: Any, ddelta: Any, zf: Any, A2: float, switch_k: float = SWITCH_K, xp: Any = np
) -> Any:
    """Zero-order pull-up command: (17b), or (21) near the exit (gamma > 0, A2 z_f < k gamma)."""
    near = (gamma > 0.0) & (A2 * zf < switch_k * gamma)
    eta_21 = pullup_eta_21(xp.where(near, gamma, 1.0), zf, A2)
    return xp.where(near, eta_21, pullup_eta_17b(gamma, ddelta, zf, A2))


def pullup_done(gamma: Any, ddelta: Any) -> Any:
    """True at or above the exit altitude and not descending: the maneuver is complete."""
    return (ddelta >= 0.0) & (gamma >= 0.0)


def pullup_eta(
    gamma: Any, ddelta: Any, zf: Any, A2: float, switch_k: float = SWITCH_K, xp: Any = np
) -> Any:
    """The zero-order pull-up law with its fallbacks (module doc); ``zf`` NaN: no admissible root.

    Done (:func:`pullup_done`) -> 0; no root -> 1 below the exit altitude, 0 above; else
    :func:`pullup_command`.
    """
    ok = xp.isfinite(zf)
    eta = pullup_command(gamma, ddelta, xp.where(ok, zf, 1.0), A2, switch_k, xp)
    fallback = xp.where(ddelta < 0.0, FALLBACK_PULLUP_BELOW, FALLBACK_PULLUP_ABOVE)
    eta = xp.where(ok, eta, fallback)
    return xp.where(pullup_done(gamma, ddelta), FALLBACK_PULLUP_ABOVE, eta)


def pullup_cost(gamma: Any, ddelta: Any, zf: Any, nd: NonDimensional) -> Any:
    """Predicted cost -u_f + u of the zero-order pull-up to root z_f: A1 z_f (1 + eta0^2 / 3).

    From (14a) with (16a): u_f = u - A1 z_f - (A2^2 / 12 A1)(lambda_delta/lambda_u)^2 z_f^3,
    and eta(z) = eta0 (1 - z/z_f).
    """
    eta0 = pullup_eta_17b(gamma, ddelta, zf, nd.A2)
    return nd.A1 * zf * (1.0 + eta0 * eta0 / 3.0)


def pullup_open_loop(
    z: Any, u: Any, gamma: Any, delta: Any, delta_f: Any, zf: Any, nd: NonDimensional
) -> dict[str, Any]:
    """Open-loop zero-order pull-up solution (14), (16), (17a) from the state (u, gamma, delta).

    Returns u, gamma, delta, eta, lambda_u, lambda_gamma, lambda_delta at z (lambda_u = -1,
    eq. 7a).  ``z`` broadcasts against the state.
    """
    A1, A2 = nd.A1, nd.A2
    ld = 6.0 * A1 / A2**2 * (delta_f - delta + gamma * zf) / zf**3  # (16b) lambda_d / lambda_u
    c = -ld * zf  # (16a) C / lambda_u
    q = A2**2 / (4.0 * A1**2)
    u0 = -A1 * (z + q * (ld**2 * z**3 / 3.0 + ld * c * z**2 + c**2 * z)) + u  # (14a)
    g0 = A2**2 / (2.0 * A1) * (ld * z**2 / 2.0 + c * z) + gamma  # (14b)
    d0 = -(A2**2) / (2.0 * A1) * (ld * z**3 / 6.0 + c * z**2 / 2.0) - gamma * z + delta  # (14c)
    lam_u = -1.0
    lam_g = lam_u * (ld * z + c)  # (14d)
    eta = A2 / (2.0 * A1) * (ld * z + c)  # (15)
    return {
        "u": u0,
        "gamma": g0,
        "delta": d0,
        "eta": eta,
        "lambda_u": lam_u + 0.0 * z,
        "lambda_gamma": lam_g,
        "lambda_delta": lam_u * ld + 0.0 * z,
    }


# --------------------------------------------------------------------------------------------
# Cruise: command (28), multipliers (25)/(27), open-loop solution (26)
# --------------------------------------------------------------------------------------------
def cruise_eta_28(gamma: Any, zf: Any, A2: float) -> Any:
    """Eq. (28): eta0 = 1 - 2 gamma / (A2 z_f)."""
    return 1.0 - 2.0 * gamma / (A2 * zf)


def cruise_eta(gamma: Any, zf: Any, A2: float, xp: Any = np) -> Any:
    """The zero-order cruise law: (28), or eta = -1 without a positive root (``zf`` NaN)."""
    ok = xp.isfinite(zf)
    return xp.where(ok, cruise_eta_28(gamma, xp.where(ok, zf, 1.0), A2), FALLBACK_CRUISE)


def cruise_multipliers(gamma: Any, zf: Any, nd: NonDimensional) -> tuple[Any, Any, Any]:
    """(nu1, nu2, lambda_u) of eqs. (27) and (25): lambda_u = -1 - 2 eps nu1."""
    A1, A2, eps = nd.A1, nd.A2, nd.epsilon
    w = zf - gamma / A2
    den = A2 * A2 * zf * zf - 8.0 * A1 * eps * w
    nu1 = 4.0 * A1 * w / den
    nu2 = 2.0 * A1 * A2 * zf * zf / den
    return nu1, nu2, -1.0 - 2.0 * eps * nu1


def cruise_cost(u: Any, gamma: Any, zf: Any, nd: NonDimensional) -> Any:
    """Predicted cost -u_f + u of the zero-order cruise to root z_f (from 26a with 27, 28).

    With g = gamma/A2: u_f = u - (A1/3)(4 z_f - 2 g + 4 g^2 / z_f).
    """
    g = gamma / nd.A2
    return nd.A1 / 3.0 * (4.0 * zf - 2.0 * g + 4.0 * g * g / zf) + 0.0 * u


def cruise_open_loop(
    z: Any, u: Any, gamma: Any, delta: Any, zf: Any, nd: NonDimensional
) -> dict[str, Any]:
    """Open-loop zero-order cruise solution (26a-d) with (25), (27) from (u, gamma, delta)."""
    A1, A2 = nd.A1, nd.A2
    nu1, nu2, lam_u = cruise_multipliers(gamma, zf, nd)
    k = A2**2 / (2.0 * A1 * lam_u)
    u0 = (
        -A1 * z
        - A2**2
        / (4.0 * A1 * lam_u**2)
        * (
            ((z - zf) ** 3 + zf**3) * nu1**2 * A2**2 / 3.0
            + ((z - zf) ** 2 - zf**2) * nu1 * nu2 * A2
            + nu2**2 * z
        )
        + u
    )  # (26a)
    g0 = k * (nu1 * A2 / 2.0 * z**2 + (nu2 - nu1 * A2 * zf) * z) + gamma  # (26b)
    d0 = (
        -k * (nu1 * A2 / 6.0 * z**3 + (nu2 - nu1 * A2 * zf) * z**2 / 2.0) - gamma * z + delta
    )  # (26c)
    lam_g = nu1 * A2 * (z - zf) + nu2  # (26d)
    eta = A2 / (2.0 * A1) * lam_g / lam_u  # (11)
    return {
        "u": u0,
        "gamma": g0,
        "delta": d0,
        "eta": eta,
        "lambda_u": lam_u + 0.0 * z,
        "lambda_gamma": lam_g,
        "lambda_delta": nu1 * A2 + 0.0 * z,
    }


# --------------------------------------------------------------------------------------------
# Policies
# --------------------------------------------------------------------------------------------
class ZeroOrderPullUp(FloatPathPolicy):
    """Zero-order pull-up law: (17b)/(21) with z_f from the quartic (18) tracked per slot.

    Parameters
    ----------
    task : str
        Must be ``"pullup"``.
    nominal : Model
        Nominal model (exponential atmosphere): A1, A2, beta from :func:`nondimensional`.
    switch_k : float
        Threshold k of the (17b) -> (21) switch, A2 z_f / gamma < k with gamma > 0.
    """

    name = "zero"

    def __init__(self, task: str, nominal: Model, switch_k: float = SWITCH_K) -> None:
        if task != "pullup":
            raise ValueError(f"task must be 'pullup' for {type(self).__name__}, got {task!r}")
        if not (isinstance(switch_k, int | float) and 0.0 <= switch_k <= 2.0):
            raise ValueError(f"switch_k must be a number in [0, 2], got {switch_k!r}")
        super().__init__(task, nominal)
        self.switch_k = float(switch_k)
        A2 = self.nd.A2
        self.tracker = RootTracker(
            coeffs=lambda c: quartic_coefficients(c["gamma"], c["ddelta"], A2),
            admissible=lambda z, c: pullup_exit_climbing(c["gamma"], c["ddelta"], z),
            cost=lambda z, c: pullup_cost(c["gamma"], c["ddelta"], z, self.nd),
            monitor=lambda z, d1, d2, c, s1, s2, xp: same_sign(d1, s1, xp),
            monitor_uses_d2=False,
        )
        self._target_exp: tuple[np.ndarray, np.ndarray] | None = None

    observed_fields = ("altitude_m", "fpa_rad", "target_altitude_m")

    def reset(self) -> None:
        self.tracker.reset()
        self._target_exp = None

    def state_context(self, h: Any, gamma: Any, h_t: Any, xp: ModuleType) -> dict:
        beta = self.nd.beta_per_m
        delta = xp.exp(-beta * h)
        return {"gamma": gamma, "delta": delta, "ddelta": xp.exp(-beta * h_t) - delta}

    def command_scalar(self, h: float, v: float, gamma: float, h_t: float, new: bool) -> float:
        if new:
            self.tracker.forget()
        ctx = self.state_context(h, gamma, h_t, floats)
        if pullup_done(gamma, ctx["ddelta"]):  # no root to track; the law gives 0
            self.tracker.forget()
            zf = math.nan
        else:
            zf = self.tracker.step_scalar(ctx)
        return pullup_eta(gamma, ctx["ddelta"], zf, self.nd.A2, self.switch_k, floats)

    def command(self, obs: ObservedState, new_episode: np.ndarray) -> np.ndarray:
        gamma = np.asarray(obs.fpa_rad, dtype=float)
        h = np.asarray(obs.altitude_m, dtype=float)
        h_t = np.asarray(obs.target_altitude_m, dtype=float)
        # state_context(h, gamma, h_t, np), with exp(-beta h_t) kept while the targets repeat
        beta = self.nd.beta_per_m
        delta = np.exp(-beta * h)
        cached = self._target_exp
        if cached is not None and cached[0].shape == h_t.shape and np.array_equal(cached[0], h_t):
            delta_t = cached[1]
        else:
            delta_t = np.exp(-beta * h_t)
            self._target_exp = (h_t.copy(), delta_t)
        ddelta = delta_t - delta
        ctx = {"gamma": gamma, "delta": delta, "ddelta": ddelta}
        zf = self.tracker.step(ctx, np.asarray(new_episode, dtype=bool))
        np.copyto(zf, np.nan, where=pullup_done(gamma, ddelta))  # finished: no root (tracker.zf)
        return pullup_eta(gamma, ddelta, zf, self.nd.A2, self.switch_k, np)


class ZeroOrderCruise(FloatPathPolicy):
    """Zero-order law for guidance to the optimal cruise altitude: (28), z_f from the cubic (29)."""

    name = "zero"

    def __init__(self, task: str, nominal: Model) -> None:
        if task != "cruise":
            raise ValueError(f"task must be 'cruise' for {type(self).__name__}, got {task!r}")
        super().__init__(task, nominal)
        nd = self.nd
        self.tracker = RootTracker(
            coeffs=lambda c: cubic_coefficients(c["u"], c["gamma"], c["delta"], nd),
            admissible=lambda z, c: z > 0.0,
            cost=lambda z, c: cruise_cost(c["u"], c["gamma"], z, nd),
            monitor=lambda z, d1, d2, c, s1, s2, xp: same_sign(d1, s1, xp) & same_sign(d2, s2, xp),
        )

    observed_fields = ("altitude_m", "velocity_mps", "fpa_rad")

    def reset(self) -> None:
        self.tracker.reset()

    def state_context(self, h: Any, v: Any, gamma: Any, xp: ModuleType) -> dict:
        nd = self.nd
        return {
            "u": xp.log(v / nd.circular_velocity_mps),
            "gamma": gamma,
            "delta": xp.exp(-nd.beta_per_m * h),
        }

    def command_scalar(self, h: float, v: float, gamma: float, h_t: float, new: bool) -> float:
        if new:
            self.tracker.forget()
        if v <= 0.0:  # ln(v) undefined: the fallback (the batch path below clamps v to 1e-3)
            return FALLBACK_CRUISE
        zf = self.tracker.step_scalar(self.state_context(h, v, gamma, floats))
        return cruise_eta(gamma, zf, self.nd.A2, floats)

    def command(self, obs: ObservedState, new_episode: np.ndarray) -> np.ndarray:
        v = np.maximum(np.asarray(obs.velocity_mps, dtype=float), 1e-3)
        gamma = np.asarray(obs.fpa_rad, dtype=float)
        ctx = self.state_context(np.asarray(obs.altitude_m, dtype=float), v, gamma, np)
        zf = self.tracker.step(ctx, np.asarray(new_episode, dtype=bool))
        return cruise_eta(gamma, zf, self.nd.A2, np)


def make_policy(
    task: str, env: Any = None, nominal: Model | None = None, **kwargs: Any
) -> GuidancePolicy:
    """The zero-order law for ``task`` ("pullup" | "cruise") built on ``env``'s nominal model."""
    return build_task_policy(
        {"pullup": ZeroOrderPullUp, "cruise": ZeroOrderCruise}, task, env, nominal, **kwargs
    )

"""The cruise altitude h_cr(V) of eq. (22b): where eta = -1 holds the vehicle at gamma = 0.

``(1/2) rho(h) V S C_L* / m = V / r - g / V`` with r = R_e + h, g = mu / r^2, solved for h by
Newton's method with analytic slopes on ``ln rho(h)`` (exponential atmosphere: ``ln rho_s -
h / H``; US76: piecewise linear in h), warm-started from the previous value.  The tasks' events
(:mod:`aeroassist_env.tasks`), both envs' observation target and the exact solver's guesses use
it; the compiled vector step (:mod:`aeroassist_env.kernel`) restates it and a test holds the two
equal.
"""

from __future__ import annotations

import bisect
import math
from types import ModuleType
from typing import Any

import numpy as np

from aeroassist_env.params import (
    _US76_ALT_M,
    _US76_LOG_RHO,
    ExponentialAtmosphere,
    Model,
    US76Atmosphere,
)
from aeroassist_env.types import FloatOrArray

__all__ = ["cruise_altitude_m", "float_solver"]

# d ln rho / dh of each segment of the US76 table (ln rho is piecewise linear in h).
_US76_SLOPE = tuple(
    (_US76_LOG_RHO[i + 1] - _US76_LOG_RHO[i]) / (_US76_ALT_M[i + 1] - _US76_ALT_M[i])
    for i in range(len(_US76_ALT_M) - 1)
)
_US76_ARRAYS = tuple(np.array(t) for t in (_US76_ALT_M, _US76_LOG_RHO, _US76_SLOPE))


def cruise_altitude_m(
    velocity_mps: FloatOrArray,
    model: Model,
    xp: ModuleType = np,
    guess_m: FloatOrArray = 70e3,
    iterations: int = 8,
) -> FloatOrArray:
    """Altitude at which eta = -1 holds the vehicle at gamma = 0 with speed V (eq. 22b, exact).

    Solves ``f(h) = ln rho(h) - ln need(h) = 0``, ``need = 2 (m/S) (V/r - mu/(r^2 V)) /
    (V C_L*)``, r = R_e + h, by Newton's method on h with analytic derivatives: with
    ``q = V^2 r - mu``, ``ln need = ln(2 (m/S) / (V^2 C_L*)) + ln q - 2 ln r``, so
    ``f' = d ln rho/dh + 2/r - V^2/q`` and ``f'' = V^4/q^2 - 2/r^2`` (+ d2 ln rho/dh2 = 0).
    Each step is Halley's (Newton's with the second-order term; plain Newton where that
    term is large, far from the root): no evaluation beyond the one log of ``need``.  ln rho
    is evaluated as such, ``ln rho_s - h/H`` for the exponential atmosphere and the table's
    piecewise-linear ln rho (slope of the segment) for US76; any other atmosphere falls back to
    a finite-difference slope of ``ln density``.  The map contracts by about H/R_e ~ 1e-3, so
    warm-started from the previous control step's value (``guess_m``) one step is converged
    (< 1e-6 m, ``tests/test_cruise_altitude.py``); ``iterations`` bounds the count, and floats
    stop once a step is below 1e-6 m (arrays once every lane's is).

    Returns NaN (numpy) or ``nan`` (float) where V is below circular speed at an iterate
    (need <= 0: no such altitude) and in a vacuum.  Floats with ``xp=math``, else numpy
    arrays (model parameters may be per-lane arrays).
    """
    if xp is math:
        return float_solver(model)(velocity_mps, guess_m, iterations)
    atm = model.atmosphere
    kind = type(atm)
    v = velocity_mps
    h = np.asarray(guess_m + 0.0 * v, dtype=float)
    if kind is not ExponentialAtmosphere and kind is not US76Atmosphere:
        return _cruise_altitude_fd(v, model, np, h, iterations)
    veh, pl = model.vehicle, model.planet
    mu, re = pl.mu_m3ps2, pl.radius_m
    with np.errstate(divide="ignore", invalid="ignore"):
        v2 = v * v
        c = 2.0 * veh.mass_per_area_kgpm2 / (v2 * veh.cl_star)  # need = c q / r^2
        if kind is ExponentialAtmosphere:
            ln_rho0 = np.log(atm.surface_density_kgpm3 * atm.density_scale)
            inv_h = 1.0 / atm.scale_height_m
        else:
            ln_scale = np.log(atm.density_scale)
            alt, lr, sl = _US76_ARRAYS
        for _ in range(iterations):
            r = re + h
            q = v2 * r - mu
            q = np.where(q > 0.0, q, np.nan)  # below circular speed: NaN
            if kind is ExponentialAtmosphere:
                ln_rho, slope = ln_rho0 - h * inv_h, -inv_h
            else:
                i = np.clip(np.searchsorted(alt, h, side="right") - 1, 0, len(alt) - 2)
                slope = sl[i]
                ln_rho = ln_scale + lr[i] + slope * (h - alt[i])
            f = ln_rho - np.log(c * q / (r * r))
            b = v2 / q
            d1 = 2.0 / r - b + slope
            den = d1 - 0.5 * f * (b * b - 2.0 / (r * r)) / d1
            step = np.where(den <= 0.5 * d1, f / den, f / d1)
            h = h - step
            if not np.any(np.abs(step) >= 1e-6):  # converged (NaN lanes stay NaN)
                break
    return np.where(np.isfinite(h), h, np.nan)[()]


def float_solver(model: Model) -> Any:
    """``solve(v, guess_m, iterations)``: :func:`cruise_altitude_m` on floats for ``model``, its
    constants bound once (the scalar env builds one per model at construction)."""
    veh, pl, atm = model.vehicle, model.planet, model.atmosphere
    mu, re = float(pl.mu_m3ps2), float(pl.radius_m)
    ms2, cls = 2.0 * veh.mass_per_area_kgpm2, veh.cl_star
    kind = type(atm)
    log, isfinite, nan = math.log, math.isfinite, math.nan
    if kind is ExponentialAtmosphere:
        rho0 = atm.surface_density_kgpm3 * atm.density_scale
        ln_rho0 = log(rho0) if rho0 > 0.0 else -math.inf  # a vacuum: NaN, as numpy
        inv_h = 1.0 / atm.scale_height_m

        def solve(v: float, h: float, iterations: int) -> float:
            v2 = v * v
            c = ms2 / (v2 * cls)  # need = c q / r^2
            h = h + 0.0 * v
            for _ in range(iterations):
                r = re + h
                q = v2 * r - mu
                if not q > 0.0:  # below circular speed
                    return nan
                f = ln_rho0 - h * inv_h - log(c * q / (r * r))
                b = v2 / q
                d1 = 2.0 / r - b - inv_h  # f'(h) < 0
                den = d1 - 0.5 * f * (b * b - 2.0 / (r * r)) / d1  # Halley
                step = f / den if den <= 0.5 * d1 else f / d1
                h -= step
                if abs(step) < 1e-6:
                    break
                if not isfinite(h):
                    return nan
            return h

        return solve
    if kind is US76Atmosphere:
        scale = atm.density_scale
        ln_scale = log(scale) if scale > 0.0 else -math.inf
        alts, log_rho, slopes = _US76_ALT_M, _US76_LOG_RHO, _US76_SLOPE
        top = len(alts) - 2
        bisect_right = bisect.bisect_right

        def solve(v: float, h: float, iterations: int) -> float:
            v2 = v * v
            c = ms2 / (v2 * cls)  # need = c q / r^2
            h = h + 0.0 * v
            for _ in range(iterations):
                r = re + h
                q = v2 * r - mu
                if not q > 0.0:
                    return nan
                i = bisect_right(alts, h) - 1
                i = 0 if i < 0 else (top if i > top else i)
                slope = slopes[i]
                f = ln_scale + log_rho[i] + slope * (h - alts[i]) - log(c * q / (r * r))
                b = v2 / q
                d1 = 2.0 / r - b + slope
                den = d1 - 0.5 * f * (b * b - 2.0 / (r * r)) / d1
                step = f / den if den <= 0.5 * d1 else f / d1
                h -= step
                if abs(step) < 1e-6:
                    break
                if not isfinite(h):
                    return nan
            return h

        return solve

    def solve_fd(v: float, h: float, iterations: int) -> float:
        return _cruise_altitude_fd(v, model, math, h + 0.0 * v, iterations)

    return solve_fd


def _cruise_altitude_fd(v: Any, model: Model, xp: ModuleType, h: Any, iterations: int) -> Any:
    """:func:`cruise_altitude_m` for an atmosphere known only by its ``density`` method: Newton
    with a finite-difference slope of ``ln density`` (10 m)."""
    veh, pl = model.vehicle, model.planet
    dh = 10.0

    def f(alt: Any) -> Any:
        r = pl.radius_m + alt
        need = (
            (v / r - pl.mu_m3ps2 / (r * r * v)) * 2.0 * veh.mass_per_area_kgpm2 / (v * veh.cl_star)
        )
        if xp is math:
            if need <= 0:
                return math.nan
        else:
            need = np.where(need > 0, need, np.nan)
        return xp.log(model.atmosphere.density(alt, xp)) - xp.log(need)

    for _ in range(iterations):
        f0 = f(h)
        step = f0 / ((f(h + dh) - f0) / dh)
        h = h - step
        if xp is math:  # floats: stop when converged (arrays take the fixed count)
            if not math.isfinite(h):
                return math.nan
            if abs(step) < 1e-6:
                break
    return h

"""The vector env's fused compiled step (numba): RK4, event location, reward, observation,
the autoreset bookkeeping and the terminal scoring of
:class:`~aeroassist_env.vector_env.AeroassistVectorEnv`, in one loop over the sub-envs (lanes).

The numpy step in :mod:`aeroassist_env.vector_env` is the reference implementation and the
fallback where this kernel does not apply (``backend="auto"`` picks it then; see
``vector_env._kernel_unsupported``: an atmosphere other than the exponential one, a subclassed
parameter dataclass).  ``tests/test_compiled_step.py`` holds the two equal (1e-9 relative,
identical flags and reasons) over episodes with many autoresets.

This module *restates* the physics as scalar numba code: numba cannot compile the project's one
definition, :func:`aeroassist_env.dynamics.eom`, which is generic over an array namespace
``xp`` (a module is not a numba type).  What is restated, and what holds it to its definition
(all in ``tests/test_compiled_step.py``):

* :func:`eom`, the equations of motion (1) (exponential atmosphere), and :func:`rk4`: equal to
  :func:`aeroassist_env.dynamics.eom` / :func:`~aeroassist_env.dynamics.rk4_step` (``xp=math``)
  at random states and controls to 1e-12 relative
  (``test_kernel_eom_and_rk4_equal_dynamics``);
* :func:`cruise_altitude`, eq. (22b): the iteration of
  :func:`aeroassist_env.cruise_altitude.cruise_altitude_m` on
  ``f(h) = ln rho(h) - ln(2 (m/S) (V/r - mu/(r^2 V)) / (V C_L*))`` (analytic slope, warm
  start, NaN where the need is <= 0), equal to it at random speeds and guesses
  (``test_kernel_cruise_altitude_equals_tasks``);
* the event functions (``tasks.event_values``), the hand-off graze test
  (``tasks.handoff_graze``), :func:`locate` (the Illinois regula falsi of
  :func:`~aeroassist_env.dynamics.locate_crossing`, run per lane, only where an event fired),
  the acceptance rules (``tasks.event_accepted``), the observation
  (``observation.encode_observation``) and :func:`final_info` (``tasks.score_terminal``):
  through the whole-step equality with the numpy env
  (``test_compiled_step_equals_numpy_reference``, ``..._through_a_graze``).

Everything compiled lives in this one file on purpose: numba's cache is invalidated by a change
of the *file* a function is defined in, not of the files of the functions it calls, so a split
would let a stale cached step survive an edit of its callees.  For the same reason the
constants of other modules (observation normalization, overshoot weight, distance cap, target
iterations) come in as arguments, not as globals frozen at compile time.

Compilation: lazily, at the first step of the first numba-backed env (this module, and numba,
are imported only when such an env is built, never by ``import aeroassist_env``), with
``cache=True``: numba keeps the machine code in ``aeroassist_env/__pycache__`` (files
``kernel.*.nbi`` / ``.nbc``) when that directory is writable, else in its user-wide cache
(``$XDG_CACHE_HOME/numba`` or ``~/.cache/numba``); ``NUMBA_CACHE_DIR`` overrides both.
:func:`step_parallel` (the same step, lanes spread over numba threads: ``num_threads > 1``)
is compiled only by an env that asks for threads.

Performance notes (measured): the per-lane code passes parameters and constants as tuples of
floats, never as arrays or array views (each array argument of a call or row view costs an
atomic reference-count increment and decrement per lane: ~16 % of the pull-up step before,
and contended between threads); what remains is the RK4 itself (12 libm exp/sincos calls per
RK4 step, no SVML), the cruise-altitude solves (a libm log per iteration) and the stores.
"""

from __future__ import annotations

import math

import numba
import numpy as np

__all__ = [
    "MODE_PULLUP",
    "MODE_HANDOFF",
    "MODE_APEX",
    "MODE_FIRST_UPWARD",
    "PARAMS",
    "CF",
    "OBS_CONSTANTS",
    "FINAL_ROWS",
    "RESIDUALS",
    "eom",
    "rk4",
    "rk4_params",
    "cruise_altitude",
    "event_value",
    "locate",
    "step",
    "step_parallel",
    "reset_lane",
    "final_info",
    "bare_rk4",
]

_JIT = {"cache": True, "error_model": "numpy", "nogil": True}
njit = numba.njit(**_JIT)
# Inlined at numba-IR level where LLVM would leave a call in the per-lane loop (the event
# values: as calls, one per event, they were ~1/3 of the pull-up step).
njit_inline = numba.njit(inline="always", **_JIT)

MODE_PULLUP, MODE_HANDOFF, MODE_APEX, MODE_FIRST_UPWARD = 0, 1, 2, 3
# Columns of a parameter row (truth: one row, or one per lane; nominal: one row).
PARAMS = (
    "mu",
    "radius",
    "rho0",
    "scale_height",
    "mass_per_area",
    "cd0",
    "k",
    "cl_star",
    "eta_max",
    "ln_rho0",  # ln(rho0), -inf in a vacuum
    "inv_scale_height",
)
# Entries of the float configuration vector ``cf``.
CF = (
    "dt",
    "v_max",
    "h_lo",
    "h_hi",
    "floor",
    "skip",
    "tol_h",
    "tol_g",
    "overshoot",
    "time_limit",
    "reward_scale",
    "failure_penalty",
    "miss_penalty",
    "penalty_per_km",
    "overshoot_fpa_weight",
    "distance_cap",
)
# The observation's normalization (aeroassist_env.observation), passed as ``oc``.
OBS_CONSTANTS = ("alt_ref", "alt_scale", "v_ref", "v_scale", "fpa_scale", "time_scale")
_EXIT, _CRUISE, _CRASH, _SKIP, _TIMEOUT = 1, 2, 3, 4, 5  # tasks.REASON_CODE (fixed)


@njit
def eom(v, g, h, eta, mu, re, rho0, sh, ms, cd0, k, cls):
    """Eqs. (1): (dl/dt, dV/dt, dgamma/dt, dh/dt), as :func:`aeroassist_env.dynamics.eom`."""
    r = re + h
    gr = mu / (r * r)
    rho = rho0 * math.exp(-h / sh)
    cl = eta * cls
    cd = cd0 + k * cl * cl
    q = 0.5 * rho * v / ms
    sg = math.sin(g)
    cg = math.cos(g)
    return v * cg, -q * v * cd - gr * sg, q * cl + (v / r - gr / v) * cg, v * sg


@njit
def rk4_params(x0, x1, x2, x3, eta, dt, mu, re, rho0, sh, ms, cd0, k, cls):
    """One RK4 step of :func:`eom`, as ``dynamics.rk4_step``."""
    half = 0.5 * dt
    a0, a1, a2, a3 = eom(x1, x2, x3, eta, mu, re, rho0, sh, ms, cd0, k, cls)
    b0, b1, b2, b3 = eom(
        x1 + half * a1, x2 + half * a2, x3 + half * a3, eta, mu, re, rho0, sh, ms, cd0, k, cls
    )
    c0, c1, c2, c3 = eom(
        x1 + half * b1, x2 + half * b2, x3 + half * b3, eta, mu, re, rho0, sh, ms, cd0, k, cls
    )
    d0, d1, d2, d3 = eom(
        x1 + dt * c1, x2 + dt * c2, x3 + dt * c3, eta, mu, re, rho0, sh, ms, cd0, k, cls
    )
    sixth = dt / 6.0
    return (
        x0 + sixth * (a0 + 2.0 * b0 + 2.0 * c0 + d0),
        x1 + sixth * (a1 + 2.0 * b1 + 2.0 * c1 + d1),
        x2 + sixth * (a2 + 2.0 * b2 + 2.0 * c2 + d2),
        x3 + sixth * (a3 + 2.0 * b3 + 2.0 * c3 + d3),
    )


@njit
def rk4(x0, x1, x2, x3, eta, dt, p):
    """:func:`rk4_params` with the parameters of row ``p`` (columns :data:`PARAMS`)."""
    return rk4_params(x0, x1, x2, x3, eta, dt, p[0], p[1], p[2], p[3], p[4], p[5], p[6], p[7])


@njit
def cruise_altitude(v, guess, iterations, p):
    """Cruise altitude (22b) at speed ``v``: at most ``iterations`` steps from ``guess`` of
    :func:`~aeroassist_env.cruise_altitude.cruise_altitude_m` (analytic slope, Halley's step,
    Newton's where Halley's correction is large; stop once a step is below 1e-6 m); NaN where
    the need is <= 0 (V below circular speed)."""
    mu, re, ms, cls, ln_rho0, inv_h = p[0], p[1], p[4], p[7], p[9], p[10]
    v2 = v * v
    c = 2.0 * ms / (v2 * cls)  # need = c (V^2 r - mu) / r^2
    h = guess + 0.0 * v
    for _ in range(iterations):
        r = re + h
        q = v2 * r - mu
        if not q > 0.0:  # below circular speed
            return math.nan
        f = ln_rho0 - h * inv_h - math.log(c * q / (r * r))
        b = v2 / q
        d1 = 2.0 / r - b - inv_h  # f'(h) < 0
        den = d1 - 0.5 * f * (b * b - 2.0 / (r * r)) / d1  # Halley
        step = f / den if den <= 0.5 * d1 else f / d1  # Newton far from the root
        h -= step
        if abs(step) < 1e-6:
            break
    return h if math.isfinite(h) else math.nan


@njit
def _margin(v, g, h, p, cf):
    """tasks.handoff_margin."""
    val = 1.0 - abs(g) / cf[7]
    if val >= 0.0:
        err = h - cruise_altitude(v, h, 3, p)
        if math.isfinite(err):
            val = min(1.0 - abs(err) / cf[6], val)
        else:
            val = -1.0
    return val


@njit
def _overshoot(v, g, h, p, cf):
    """tasks._overshoot_value."""
    val = cf[14] * g  # tasks._OVERSHOOT_FPA_WEIGHT_M
    if val > 0.0:
        err = h - cruise_altitude(v, h, 3, p)
        if math.isfinite(err):
            val = min(err - cf[8], val)
        else:
            val = -1.0
    return val


@njit_inline
def event_value(k, mode, v, g, h, hf, p, cf):
    """Entry ``k`` of :func:`aeroassist_env.tasks.event_values`."""
    if mode == MODE_PULLUP or mode == MODE_FIRST_UPWARD:
        if k == 0:
            return h - hf if mode == MODE_PULLUP else g
        if k == 1:
            return cf[4] - h
        return h - cf[5]
    if k == 0:
        return _margin(v, g, h, p, cf) if mode == MODE_HANDOFF else g
    if k == 1:
        return -g
    if k == 2:
        return _overshoot(v, g, h, p, cf)
    if k == 3:
        return cf[4] - h
    return h - cf[5]


@njit_inline
def events_all(mode, v, g, h, hf, p, cf):
    """All of :func:`aeroassist_env.tasks.event_values` at once (5 values; modes with 3
    events pad with 0): the per-step path (one evaluation instead of one call per event)."""
    crash = cf[4] - h
    skip = h - cf[5]
    if mode == MODE_PULLUP:
        return h - hf, crash, skip, 0.0, 0.0
    if mode == MODE_FIRST_UPWARD:
        return g, crash, skip, 0.0, 0.0
    over = _overshoot(v, g, h, p, cf)
    if mode == MODE_HANDOFF:
        return _margin(v, g, h, p, cf), -g, over, crash, skip
    return g, -g, over, crash, skip


@njit
def _accepted(k, mode, v, g, h, p, cf):
    """tasks.event_accepted."""
    if mode == MODE_APEX:
        if k == 0:
            err = h - cruise_altitude(v, h, 8, p)
            return math.isfinite(err) and abs(err) <= cf[6]
        if k == 2:
            return g > 0.0
    return True


@njit
def _graze(x0, x1, x2, x3, y1, y2, y3, eta, p, cf):
    """tasks.handoff_graze for one lane (band visit already checked): tau or NaN."""
    tol_h, tol_g, dt = cf[6], cf[7], cf[0]
    e0 = x3 - cruise_altitude(x1, x3, 3, p)
    e1 = y3 - cruise_altitude(y1, y3, 3, p)
    lo, hi = 0.0, 1.0
    for j in range(4):
        if j == 0:
            f0, f1 = tol_g - x2, tol_g - y2
        elif j == 1:
            f0, f1 = x2 + tol_g, y2 + tol_g
        elif j == 2:
            f0, f1 = tol_h - e0, tol_h - e1
        else:
            f0, f1 = e0 + tol_h, e1 + tol_h
        slope = f1 - f0
        root = -f0 / slope if slope != 0.0 else math.nan
        if f0 < 0.0 and slope > 0.0:
            lo = max(lo, root)
        if f0 >= 0.0 and slope < 0.0:
            hi = min(hi, root)
        if (f0 < 0.0 and f1 < 0.0) or not math.isfinite(f0 + f1):
            lo = math.inf
    if not lo <= hi:
        return math.nan
    tau = 0.5 * (lo + hi) * dt
    tau = min(max(tau, 1e-9), dt)
    _, m1, m2, m3 = rk4(x0, x1, x2, x3, eta, tau, p)
    if _margin(m1, m2, m3, p, cf) >= 0.0:
        return tau
    return math.nan


@njit
def locate(k, mode, x0, x1, x2, x3, eta, dt, hf, p, cf):
    """Where event ``k`` crosses zero upward inside the step: ``dynamics.locate_crossing``
    (Illinois regula falsi, tolerance 1e-7 s, at most 60 iterations) for one lane."""
    a = 0.0
    b = dt
    fa = event_value(k, mode, x1, x2, x3, hf, p, cf)
    _, y1, y2, y3 = rk4(x0, x1, x2, x3, eta, b, p)
    fb = event_value(k, mode, y1, y2, y3, hf, p, cf)
    c = b
    side = 0
    for _ in range(60):
        denom = fb - fa
        c_new = b - fb * (b - a) / denom if denom != 0.0 else 0.5 * (a + b)
        if c_new < a:
            c_new = a
        elif c_new > b:
            c_new = b
        converged = abs(c_new - c) <= 1e-7
        c = c_new
        if converged:
            break
        _, y1, y2, y3 = rk4(x0, x1, x2, x3, eta, c, p)
        fc = event_value(k, mode, y1, y2, y3, hf, p, cf)
        if fc >= 0.0:  # the crossing lies in [a, c]
            if side == 1:
                fa = 0.5 * fa
            fb = fc
            b = c
            side = 1
        else:
            if side == -1:
                fb = 0.5 * fb
            fa = fc
            a = c
            side = -1
    y0, y1, y2, y3 = rk4(x0, x1, x2, x3, eta, c, p)
    return c, y0, y1, y2, y3


@njit
def _clip32(x, lo, hi):
    y = np.float32(x)
    if y < lo:
        return lo
    if y > hi:
        return hi
    return y


@njit
def _obs_values(h, v, g, target, t, oc, lo, hi):
    """observation.encode_observation for one lane (``oc``: :data:`OBS_CONSTANTS`)."""
    return (
        _clip32((h - oc[0]) / oc[1], lo[0], hi[0]),
        _clip32((v - oc[2]) / oc[3], lo[1], hi[1]),
        _clip32(g / oc[4], lo[2], hi[2]),
        _clip32((target - oc[0]) / oc[1], lo[3], hi[3]),
        _clip32(t / oc[5], lo[4], hi[4]),
    )


# Parameter rows, the float configuration and the observation constants travel through the
# per-lane code as tuples (passed by value), not as arrays: an array argument of a call, or a
# row view ``truth[i]``, costs an atomic reference-count increment and decrement per lane and
# call (measured: ~16 % of the pull-up step, and contended across threads).
@njit
def _row(a, j):
    """Row ``j`` of a parameter array (columns :data:`PARAMS`) as a tuple."""
    return (
        a[j, 0],
        a[j, 1],
        a[j, 2],
        a[j, 3],
        a[j, 4],
        a[j, 5],
        a[j, 6],
        a[j, 7],
        a[j, 8],
        a[j, 9],
        a[j, 10],
    )


@njit_inline
def _cf_tuple(cf):
    return (
        cf[0],
        cf[1],
        cf[2],
        cf[3],
        cf[4],
        cf[5],
        cf[6],
        cf[7],
        cf[8],
        cf[9],
        cf[10],
        cf[11],
        cf[12],
        cf[13],
        cf[14],
        cf[15],
    )


@njit_inline
def _pick(k, e0, e1, e2, e3, e4):
    if k == 0:
        return e0
    if k == 1:
        return e1
    if k == 2:
        return e2
    if k == 3:
        return e3
    return e4


def step(
    actions,
    reset_idx,
    reset_h,
    reset_v,
    reset_g,
    reset_hf,
    s_range,
    s_v,
    s_g,
    s_h,
    s_time,
    entry_v,
    exit_h,
    target,
    max_eta,
    steps,
    autoreset,
    events,
    truth,
    per_lane,
    nominal,
    cf,
    mode,
    substeps,
    target_iterations,
    max_steps,
    codes,
    oc,
    obs_lo,
    obs_hi,
    obs,
    reward,
    terminated,
    truncated,
    reason,
    info,
    done_idx,
):
    """One vector-env step in place; returns the number of lanes that ended (``done_idx``).

    ``actions``: clipped, shape (N,).  ``reset_*``: the lanes resetting this step (they ended
    last step) and their entry draws.  State arrays (N,) and ``events`` (n_events, N) are
    updated in place; ``obs`` (N, 5) float32, ``reward``, ``terminated``, ``truncated``,
    ``reason`` and ``info`` (6, N: altitude, speed, angle, range, time, eta before the reset)
    are written.  ``truth``: parameter rows (one, or one per lane when ``per_lane``).
    """
    n = s_v.shape[0]
    cft = _cf_tuple(cf)
    p_shared = _row(truth, 0)
    nom = (
        nominal[0],
        nominal[1],
        nominal[2],
        nominal[3],
        nominal[4],
        nominal[5],
        nominal[6],
        nominal[7],
        nominal[8],
        nominal[9],
        nominal[10],
    )
    oct_ = (oc[0], oc[1], oc[2], oc[3], oc[4], oc[5])
    lo = (obs_lo[0], obs_lo[1], obs_lo[2], obs_lo[3], obs_lo[4])
    hi = (obs_hi[0], obs_hi[1], obs_hi[2], obs_hi[3], obs_hi[4])
    n_ev = events.shape[0]
    dt, v_max, h_lo, h_hi = cft[0], cft[1], cft[2], cft[3]
    for i in numba.prange(n):  # a plain range unless compiled with parallel=True
        if autoreset[i]:  # reset after the loop; this step reports the old (terminal) state
            info[0, i] = s_h[i]
            info[1, i] = s_v[i]
            info[2, i] = s_g[i]
            info[3, i] = s_range[i]
            info[4, i] = s_time[i]
            info[5, i] = 0.0
            reward[i] = 0.0
            terminated[i] = False
            truncated[i] = False
            reason[i] = 0
            max_eta[i] = 0.0
            autoreset[i] = False
            continue
        p = _row(truth, i) if per_lane else p_shared
        eta = actions[i] * p[8]
        x0, x1, x2, x3 = s_range[i], s_v[i], s_g[i], s_h[i]
        v_before = x1
        t = s_time[i]
        hf = exit_h[i]
        code = 0
        if mode == MODE_HANDOFF and events[0, i] >= 0.0:
            code = _CRUISE  # entered inside the hand-off set
        for _ in range(substeps):
            if code != 0:
                break
            y0, y1, y2, y3 = rk4(x0, x1, x2, x3, eta, dt, p)
            finite = y1 > 0.0 and y1 <= v_max and y3 >= h_lo and y3 <= h_hi
            if not (finite and math.isfinite(y0 + y2)):
                code = _CRASH  # the lane keeps its last state
                break
            e0, e1, e2, e3, e4 = events_all(mode, y1, y2, y3, hf, p, cft)
            fired = (
                (events[0, i] < 0.0 and e0 >= 0.0)
                or (events[1, i] < 0.0 and e1 >= 0.0)
                or (events[2, i] < 0.0 and e2 >= 0.0)
            )
            if n_ev == 5:
                fired = fired or (events[3, i] < 0.0 and e3 >= 0.0)
                fired = fired or (events[4, i] < 0.0 and e4 >= 0.0)
            graze = math.nan
            if (
                mode == MODE_HANDOFF
                and events[0, i] < 0.0
                and e0 < 0.0
                and min(x2, y2) <= cft[7]
                and max(x2, y2) >= -cft[7]
            ):
                graze = _graze(x0, x1, x2, x3, y1, y2, y3, eta, p, cft)
                if math.isfinite(graze):
                    fired = True
            if fired:
                best_tau = math.inf
                for k in range(n_ev):
                    grazed = k == 0 and math.isfinite(graze)
                    if not (grazed or (events[k, i] < 0.0 and _pick(k, e0, e1, e2, e3, e4) >= 0.0)):
                        continue
                    tau, l0, l1, l2, l3 = locate(
                        k, mode, x0, x1, x2, x3, eta, graze if grazed else dt, hf, p, cft
                    )
                    if tau < best_tau and _accepted(k, mode, l1, l2, l3, p, cft):
                        best_tau = tau
                        code = codes[k]
                        y0, y1, y2, y3 = l0, l1, l2, l3
                t += best_tau if math.isfinite(best_tau) else dt
            else:
                t += dt
            x0, x1, x2, x3 = y0, y1, y2, y3
            events[0, i], events[1, i], events[2, i] = e0, e1, e2
            if n_ev == 5:
                events[3, i], events[4, i] = e3, e4
        s_range[i], s_v[i], s_g[i], s_h[i] = x0, x1, x2, x3
        s_time[i] = t
        steps[i] += 1
        term = code != 0
        out_of_time = t >= cft[9] or (max_steps >= 0 and steps[i] >= max_steps)
        trunc = (not term) and out_of_time
        if trunc:
            code = _TIMEOUT
        terminated[i] = term
        truncated[i] = trunc
        reason[i] = code
        max_eta[i] = max(max_eta[i], abs(eta))
        if mode == MODE_PULLUP:
            tgt = hf
        else:
            tgt = cruise_altitude(x1, target[i], target_iterations, nom)
            tgt = tgt if math.isfinite(tgt) else cft[4]
        target[i] = tgt
        reward[i] = -(v_before - x1) / cft[10]
        info[0, i] = x3
        info[1, i] = x1
        info[2, i] = x2
        info[3, i] = x0
        info[4, i] = t
        info[5, i] = eta
        if term or trunc:
            autoreset[i] = True
        obs[i, 0], obs[i, 1], obs[i, 2], obs[i, 3], obs[i, 4] = _obs_values(
            x3, x1, x2, tgt, t, oct_, lo, hi
        )
    ndone = 0
    for i in range(n):  # the lanes that ended this step (flagged for autoreset), in order
        if autoreset[i]:
            done_idx[ndone] = i
            ndone += 1
    for j in range(reset_idx.shape[0]):
        i = reset_idx[j]
        reset_lane(
            i,
            reset_h[j],
            reset_v[j],
            reset_g[j],
            reset_hf[j],
            s_range,
            s_v,
            s_g,
            s_h,
            s_time,
            entry_v,
            exit_h,
            target,
            max_eta,
            steps,
            events,
            _row(truth, i) if per_lane else p_shared,
            nom,
            cft,
            mode,
        )
        obs[i, 0], obs[i, 1], obs[i, 2], obs[i, 3], obs[i, 4] = _obs_values(
            s_h[i], s_v[i], s_g[i], target[i], 0.0, oct_, lo, hi
        )
    return ndone


# Two compilations of the same code: ``step`` (serial) and ``step_parallel`` (the lanes in
# numba threads, ``parallel=True``; compiled only when an env asks for threads, at its first
# step).  ``step_parallel`` is a copy of the function under another name: numba's cache keys
# a function by name, source line and bytecode, not by its compile options, so one function
# compiled both ways would share one cache entry.
step_parallel = numba.njit(parallel=True, **_JIT)(
    type(step)(
        step.__code__.replace(co_name="step_parallel", co_qualname="step_parallel"),
        step.__globals__,
        "step_parallel",
    )
)
step_parallel.__doc__ = step.__doc__
step = njit(step)


@njit
def reset_lane(
    i,
    h,
    v,
    g,
    hf,
    s_range,
    s_v,
    s_g,
    s_h,
    s_time,
    entry_v,
    exit_h,
    target,
    max_eta,
    steps,
    events,
    p,
    nominal,
    cf,
    mode,
):
    """Reset lane ``i`` to entry (h, V, gamma, h_f): the env's ``_reset_envs`` for one lane."""
    s_range[i] = 0.0
    s_v[i] = v
    s_g[i] = g
    s_h[i] = h
    s_time[i] = 0.0
    entry_v[i] = v
    exit_h[i] = hf
    max_eta[i] = 0.0
    steps[i] = 0
    if mode == MODE_PULLUP:
        target[i] = hf
    else:
        tgt = cruise_altitude(v, 70e3, 8, nominal)
        target[i] = tgt if math.isfinite(tgt) else cf[4]
    for k in range(events.shape[0]):
        events[k, i] = event_value(k, mode, v, g, h, hf, p, cf)


# Rows of final_info's float output: then the task's float residuals (tasks.score_terminal).
FINAL_ROWS = ("velocity_loss_mps", "maneuver_time_s", "penalty_mps", "max_abs_eta")
RESIDUALS = {
    MODE_PULLUP: ("exit_altitude_error_m", "final_fpa_rad"),
    MODE_HANDOFF: (
        "cruise_condition_residual",
        "cruise_altitude_m",
        "cruise_altitude_error_m",
        "fpa_rad",
        "final_eta",
        "handoff_distance",
    ),
    MODE_APEX: (
        "cruise_condition_residual",
        "cruise_altitude_m",
        "cruise_altitude_error_m",
        "fpa_rad",
        "final_eta",
    ),
}
RESIDUALS[MODE_FIRST_UPWARD] = RESIDUALS[MODE_APEX]


@njit
def final_info(
    done_idx,
    ndone,
    s_v,
    s_g,
    s_h,
    s_time,
    entry_v,
    exit_h,
    max_eta,
    eta,
    reason,
    truth,
    per_lane,
    cf,
    mode,
    out,
    success,
    boundary,
    reward,
):
    """End-of-episode values of the lanes ``done_idx[:ndone]`` (``tasks.score_terminal``),
    scattered into full-size outputs: ``out`` (rows :data:`FINAL_ROWS` then the residuals;
    NaN elsewhere, penalty 0), ``success``, ``boundary`` (hand-off boundary: 0 altitude, 1 fpa,
    2 none; -1 elsewhere); ``reward`` loses the penalty / reward scale."""
    n = s_v.shape[0]
    for r in range(out.shape[0]):
        fill = 0.0 if r == 2 else math.nan
        for i in range(n):
            out[r, i] = fill
    for i in range(n):
        success[i] = False
        boundary[i] = -1
    tol_h, tol_g = cf[6], cf[7]
    for j in range(ndone):
        i = done_idx[j]
        p = _row(truth, i if per_lane else 0)
        v, g, h = s_v[i], s_g[i], s_h[i]
        code = reason[i]
        failed = code == _CRASH or code == _SKIP or code == _TIMEOUT
        penalty = cf[11] if failed else 0.0
        out[0, i] = entry_v[i] - v
        out[1, i] = s_time[i]
        out[3, i] = max_eta[i]
        if mode == MODE_PULLUP:
            out[4, i] = h - exit_h[i]
            out[5, i] = g
            ok = code == _EXIT
        else:
            mu, re, ms, cls = p[0], p[1], p[4], p[7]
            r = re + h
            lift_max = 0.5 * (p[2] * math.exp(-h / p[3])) * v * cls / ms
            out[4, i] = (v / r - mu / (r * r * v)) / lift_max - 1.0
            h_cruise = cruise_altitude(v, h, 8, p)
            err = h - h_cruise
            out[5, i] = h_cruise
            out[6, i] = err
            out[7, i] = g
            out[8, i] = eta[i]
            ok = code == _CRUISE
            if mode == MODE_HANDOFF:
                if ok:
                    dist = 0.0
                else:
                    e = abs(err) / tol_h - 1.0
                    f = abs(g) / tol_g - 1.0
                    dist = cf[15]  # tasks.HANDOFF_DISTANCE_CAP
                    if math.isfinite(e) and math.isfinite(f):
                        dist = min(math.hypot(max(e, 0.0), max(f, 0.0)), cf[15])
                out[9, i] = dist
                if ok:
                    alt_margin = 1.0 - abs(err) / tol_h
                    fpa_margin = 1.0 - abs(g) / tol_g
                    boundary[i] = 0 if alt_margin <= fpa_margin else 1
                else:
                    boundary[i] = 2
                penalty = penalty + cf[12] * dist
            else:
                ok = ok and abs(g) <= 1e-6 and abs(err) <= tol_h
                if code == _CRUISE and not ok:
                    err_km = abs(err) / 1000.0 if math.isfinite(err) else 10.0
                    penalty = penalty + cf[13] * err_km
                else:
                    penalty = penalty + 0.0
        success[i] = ok
        out[2, i] = penalty
        reward[i] -= penalty / cf[10]


@njit
def bare_rk4(s_range, s_v, s_g, s_h, actions, dt, p):
    """The benchmark's floor: one RK4 step of the same equations per lane, nothing else."""
    pt = (p[0], p[1], p[2], p[3], p[4], p[5], p[6], p[7], p[8], p[9], p[10])
    for i in range(s_v.shape[0]):
        y0, y1, y2, y3 = rk4(s_range[i], s_v[i], s_g[i], s_h[i], actions[i] * pt[8], dt, pt)
        s_range[i], s_v[i], s_g[i], s_h[i] = y0, y1, y2, y3

"""First-order feedback guidance laws: eta = eta0 + eps eta1, eqs. (30)-(36).

At each call the zero-order law (:mod:`controllers.zero_order`) gives eta0 and the tracked z_f.
The first-order return function (35),

    P1(x) = int_0^{z_f} [ -lambda_0u gamma0 e^{-2 u0} + lambda_0gamma (1 - e^{-2 u0}) ] / delta0 dz,

is integrated along the zero-order open-loop trajectory (14) / (26) started at the current
state, and lambda_1 = dP1/dx (36) is obtained by forward-mode differentiation of the same
quadrature (derivatives propagated analytically through every step, including z_f(x) by the
implicit-function theorem on (18) / (29) and the dependence of eta0 and lambda_0u on z_f):
this is (36) (the boundary term r1(z_f) dz_f/dx is the derivative of the upper limit).
``tests/test_first_order.py`` checks lambda_1 against finite differences of P1.

Implementation notes and deviations (each tested):

* Quadrature: Gauss-Legendre with :data:`N_NODES` = 16 nodes in a variable graded into the end
  layers of 1/delta0 (:func:`_mapped_nodes`).  Convergence study (``eval/reproduce.py``,
  worst relative error of lambda_1 vs 96 nodes over the states of the paper trajectories):
  pull-up 6.0e-4 / 2.4e-5 / 8.9e-7 / 5.4e-9 and cruise 3.8e-2 / 1.2e-2 / 1.0e-3 / 2.5e-5 at
  6 / 8 / 12 / 16 nodes.  (A plain rule in s needed ~24 nodes for 1e-3 on the pull-up and
  more than 64 on the cruise entries.)
* The open-loop trajectory is written with eta linear in z, eta(s) = eta0 + (eta_f - eta0) s,
  eta_f = 0 (pull-up, lambda_gamma(z_f) = 0) or -1 (cruise).  This is algebraically (14) with
  (16)/(17a) and (26) with (27)/(28); the tests compare it with the printed forms.  For the
  pull-up, eta0 of the trajectory is (17b) on the root of (18) in its cancellation-free form
  :func:`controllers.zero_order.pullup_eta_on_root`.
* Eq. (30), eta1 = eta0 (lambda_1gamma / lambda_0gamma - lambda_1u / lambda_0u), divides by
  lambda_0gamma, which -> 0 at the end of the pull-up.  With lambda_0gamma = (2 A1/A2) lambda_0u
  eta0 (eq. 11) it is identically eta1 = A2 lambda_1gamma / (2 A1 lambda_0u) - eta0 lambda_1u /
  lambda_0u, which we use (``NOTES.md`` item 6).
* Fallback: where the zero-order law is on its fallback (no z_f), the open-loop density
  delta0(z) is not positive at every node (outside the laws' domain) or the correction is not
  finite (the batch path's inf/NaN, the single-observation path's overflow or division by
  zero, e.g. on an observation that does not continue the tracked episode) eta1 = 0, i.e. the
  zero-order command.  No limiter is applied to eps eta1 (the paper has none); the
  GuidancePolicy clips eta to eta_max.  At 100 km eps is not small (the eps-term of (2c) is
  ~26x the lift term A2 eta at eta = 1, vs 0.36x at 70 km): the correction is far too large
  there (Table 1, 100 km: 73 m/s vs the paper's 19; ``NOTES.md`` item 6).  We report it, we do
  not tune it.
"""

from __future__ import annotations

import math
from types import ModuleType
from typing import Any

import numpy as np

from aeroassist_env.observation import ObservedState
from aeroassist_env.params import Model, NonDimensional
from controllers.base import GuidancePolicy, build_task_policy
from controllers.zero_order import (
    SWITCH_K,
    ZeroOrderCruise,
    ZeroOrderPullUp,
    cruise_eta_28,
    cubic_coefficients,
    polyval3,
    pullup_eta_on_root,
    quartic_coefficients,
)

__all__ = [
    "N_NODES",
    "gauss_legendre_unit",
    "first_order_quadrature",
    "pullup_first_order",
    "cruise_first_order",
    "eta1_nonsingular",
    "FirstOrderPullUp",
    "FirstOrderCruise",
    "make_policy",
]

N_NODES = 16
"""Gauss-Legendre nodes on [0, z_f] (convergence study: see module doc and the tests)."""


def gauss_legendre_unit(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Gauss-Legendre nodes and weights on [0, 1]."""
    if not (isinstance(n, int) and 1 <= n <= 200):
        raise ValueError(f"n_nodes must be an integer in [1, 200], got {n!r}")
    x, w = np.polynomial.legendre.leggauss(n)
    return 0.5 * (x + 1.0), 0.5 * w


def _mapped_nodes(
    g: np.ndarray,
    d: np.ndarray,
    z: np.ndarray,
    e0: np.ndarray,
    eta_f: float,
    A2: float,
    nodes: tuple,
) -> tuple[np.ndarray, np.ndarray]:
    """Quadrature nodes/weights in s = z/z_f on [0, 1], graded into the end layers of 1/delta0.

    The integrand of (35) carries 1/delta0(z), and delta0 grows by up to 400x from the ends of
    the arc to its lowest point: near an end 1/delta0 ~ 1/(l + |s - s_end|), with a layer
    width l = delta0 / |d delta0/ds| as small as 1e-4 (or sqrt(2 delta0 / delta0'') where the
    slope vanishes, the cruise's gamma_f = 0).  The substitution
    t = ln((l0 + s) / (l1 + 1 - s)) makes (l0 + s)^-1 (l1 + 1 - s)^-1 constant, so
    Gauss-Legendre in t converges fast; for wide layers (l >> 1) it tends to the plain rule.
    The layer widths are treated as constants (the rule is exact in the limit, so lambda_1 is
    the quadrature of the derivative, not the derivative of the rule).
    """
    t_hat, w_hat = nodes
    b = eta_f - e0
    g1 = g + A2 * z * (e0 + 0.5 * b)  # gamma0 and delta0 at s = 1
    d1 = d - g * z - A2 * z * z * (0.5 * e0 + b / 6.0)
    # delta0' = -gamma0 z_f, delta0'' = -A2 eta z_f^2 (per unit s): l = delta0 / (|delta0'|
    # + sqrt(delta0 |delta0''| / 2)) covers a linear end (l = delta/|delta'|) and a quadratic
    # one (the cruise ends at the bottom of delta0 with gamma_f = 0: l = sqrt(2 delta/delta'')).
    l0 = np.abs(d) / (np.abs(g) * z + np.sqrt(0.5 * np.abs(d * A2 * e0) * z * z) + 1e-300)
    l1 = np.abs(d1) / (np.abs(g1) * z + np.sqrt(0.5 * np.abs(d1 * A2 * eta_f) * z * z) + 1e-300)
    l0 = np.clip(l0, 1e-9, 1e3)
    l1 = np.clip(l1, 1e-9, 1e3)
    p0 = np.log(l0 / (l1 + 1.0))
    p1 = np.log((l0 + 1.0) / l1)
    e = np.exp(p0 + (p1 - p0) * t_hat[:, None])
    s = ((l1 + 1.0) * e - l0) / (1.0 + e)
    w = w_hat[:, None] * ((p1 - p0) / (1.0 + l0 + l1)) * (l0 + s) * (l1 + 1.0 - s)
    return s, w


CHUNK_ROWS = 256
"""Batch rows per pass of the quadrature kernel: (256, 16) float64 temporaries stay in cache."""


def first_order_quadrature(
    u: Any,
    gamma: Any,
    delta: Any,
    zf: Any,
    eta0: Any,
    eta_f: float,
    lam_u: Any,
    tangents: dict[str, Any],
    nd: NonDimensional,
    nodes: tuple[np.ndarray, np.ndarray],
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """P1 of eq. (35) and its derivatives along given tangent directions.

    Parameters
    ----------
    u, gamma, delta, zf, eta0, lam_u : arrays (n,)
        Current state, tracked z_f, zero-order eta0 (on the root) and lambda_0u.
    eta_f : float
        Zero-order terminal control: 0 (pull-up) or -1 (cruise).
    tangents : dict
        Arrays (k, n): derivatives of ``u, gamma, delta, zf, eta0, lam_u`` along k directions
        in state space (keys ``"u", "gamma", "delta", "zf", "eta0", "lam_u"``).
    nodes : (s, w)
        Quadrature nodes and weights on [0, 1].

    Returns
    -------
    P1 : array (n,)
    dP1 : array (k, n)
        Directional derivatives of P1.
    min_delta0 : array (n,)
        Smallest open-loop density over the nodes (domain check: must be > 0).
    """
    n = np.shape(u)[0] if np.ndim(u) else 1
    if n > CHUNK_ROWS:
        outs = []
        for i in range(0, n, CHUNK_ROWS):
            sl = slice(i, i + CHUNK_ROWS)
            sub = [np.asarray(x)[sl] for x in (u, gamma, delta, zf, eta0, lam_u)]
            tsub = {k: np.asarray(v)[:, sl] for k, v in tangents.items()}
            outs.append(first_order_quadrature(*sub[:5], eta_f, sub[5], tsub, nd, nodes))
        return tuple(np.concatenate([o[j] for o in outs], axis=-1) for j in range(3))
    A1, A2 = nd.A1, nd.A2
    c = 2.0 * A1 / A2
    # Layout (node, state): per-state scalars broadcast along the contiguous last axis.
    u, g, d, z, e0, L = (np.asarray(x, dtype=float) for x in (u, gamma, delta, zf, eta0, lam_u))
    b = eta_f - e0
    s, w = _mapped_nodes(g, d, z, e0, eta_f, A2, nodes)
    # Horner forms in s (per-state coefficients): fewest array operations.
    w1 = s * (e0 + (0.5 * b) * s)  # int_0^s eta ds'
    w2 = (s * s) * (0.5 * e0 + (b / 6.0) * s)  # int_0^s w1 ds'
    sw3 = s * ((1.0 + e0 * e0) + s * (e0 * b + (b * b / 3.0) * s))  # int_0^s (1 + eta^2) ds'
    g0 = g + (A2 * z) * w1
    d0 = d - (g * z) * s - (A2 * z * z) * w2
    E = np.exp((2.0 * A1 * z) * sw3 - 2.0 * u)  # e^{-2 u0}
    ceta = c * e0 + (c * b) * s  # c eta
    G = g0 + ceta
    num = ceta - E * G  # c eta (1 - E) - g0 E
    min_d0 = d0.min(axis=0)
    inv = 1.0 / (d0 if np.all(min_d0 > 0.0) else np.where(d0 > 0.0, d0, 1.0))
    W = w * inv
    LW = L * W
    R = num * LW  # r w
    I = R.sum(axis=0)  # noqa: E741
    # Forward mode, reorganized: d r = sum_j t_j B_j with t_j the tangents of the per-state
    # parameters (u, gamma, delta, z_f, eta0, lambda_0u) and B_j per-node partials, so each
    # direction costs one weighted sum of each B_j.  With G = g0 + c eta:
    #   d u0 = t_u - A1 (t_z sw3 + z_f t_e q3),  q3 = d sw3/d eta0
    #   d g0 = t_g + A2 (t_z w1 + z_f t_e q1),   d d0 = t_d - s (t_g z_f + g t_z) - A2 (...)
    #   d num = -E d g0 + 2 E G d u0 + c (1 - E)(1 - s) t_e ;  d r = (d num L + num d L - r d d0)/d0
    ELW = E * LW
    GE2 = 2.0 * G * ELW
    Ri = R * inv

    def part(key: str) -> np.ndarray:  # B_key * w
        if key == "u":
            return GE2
        if key == "gamma":
            return z * (Ri * s) - ELW
        if key == "delta":
            return -Ri
        if key == "zf":
            return Ri * (g * s + (2.0 * A2 * z) * w2) - A2 * (ELW * w1) - A1 * (GE2 * sw3)
        if key == "eta0":
            q1 = s * (1.0 - 0.5 * s)
            q2 = (s * s) * (0.5 - s / 6.0)
            q3 = s * (2.0 * e0 + s * ((b - e0) - (2.0 / 3.0) * b * s))
            return (
                Ri * ((A2 * z * z) * q2)
                - (A2 * z) * (ELW * q1)
                - (A1 * z) * (GE2 * q3)
                + (c * LW) * ((1.0 - E) * (1.0 - s))
            )
        return num * W  # lam_u

    dP1 = np.asarray(tangents["zf"], dtype=float) * I
    for key in ("u", "gamma", "delta", "zf", "eta0", "lam_u"):
        t = np.asarray(tangents[key], dtype=float)
        if np.any(t):
            dP1 = dP1 + z * t * part(key).sum(axis=0)
    return z * I, dP1, min_d0


def eta1_nonsingular(eta0: Any, lam1_u: Any, lam1_g: Any, lam0_u: Any, nd: NonDimensional) -> Any:
    """Eq. (30) without dividing by lambda_0gamma = (2A1/A2) lambda_0u eta0 (eq. 11)."""
    return nd.A2 * lam1_g / (2.0 * nd.A1 * lam0_u) - eta0 * lam1_u / lam0_u


def _nonzero(x: Any) -> Any:
    if isinstance(x, float):
        return x if x != 0.0 else 1.0
    return np.where(x != 0.0, x, 1.0)


def pullup_setup(
    gamma: Any, ddelta: Any, zf: Any, nd: NonDimensional, xp: ModuleType = np
) -> tuple[Any, Any, dict[str, tuple[Any, Any]], Any]:
    """eta0, lambda_0u and the tangents (d/du, d/dgamma) of (u, gamma, delta, zf, eta0, lam_u).

    z_f(x) enters through (18): dz_f/dgamma = -F_gamma / F_z, dz_f/du = 0 (18 has no u);
    eta0 = A2 z_f / (gamma + s) on the root (s = sqrt(gamma^2 + A2^2 z_f^2)) has
    d eta0/d gamma = -eta0 / s and d eta0/d z_f = eta0 gamma / (s z_f).  Floats or arrays.
    Returns also F_z (zero means the root is degenerate).
    """
    A2 = nd.A2
    k = 3.0 / (A2 * A2)
    _, fz, _ = polyval3(quartic_coefficients(gamma, ddelta, A2), zf)
    f_g = -k * (2.0 * gamma * zf * zf + 4.0 * ddelta * zf)
    dz_g = -f_g / _nonzero(fz)
    s = xp.sqrt(gamma * gamma + A2 * A2 * zf * zf)
    eta0 = pullup_eta_on_root(gamma, zf, A2, xp)
    de_g = -eta0 / s + eta0 * gamma / (s * zf) * dz_g
    zero = 0.0 * gamma
    one = zero + 1.0
    tang = {
        "u": (one, zero),
        "gamma": (zero, one),
        "delta": (zero, zero),
        "zf": (zero, dz_g),
        "eta0": (zero, de_g),
        "lam_u": (zero, zero),
    }
    return eta0, -one, tang, fz


def cruise_setup(
    u: Any, gamma: Any, delta: Any, zf: Any, nd: NonDimensional
) -> tuple[Any, Any, dict[str, tuple[Any, Any]], Any]:
    """eta0 (28), lambda_0u = -1 - 2 eps nu1 (25, 27) and tangents (d/du, d/dgamma).

    z_f(x) through (29) by the implicit-function theorem; nu1(z_f, gamma) from (27).
    Returns also G_z of the cubic.
    """
    A1, A2, eps = nd.A1, nd.A2, nd.epsilon
    _, gz, _ = polyval3(cubic_coefficients(u, gamma, delta, nd), zf)
    g_u = 12.0 * eps * zf / (A2 * A2)
    g_g = 2.0 / A2 * zf * zf + 8.0 * eps * A1 / A2**3 * zf - 32.0 * A1 * eps * gamma / A2**4
    gzs = _nonzero(gz)
    eta0 = cruise_eta_28(gamma, zf, A2)
    wv = zf - gamma / A2
    den = A2 * A2 * zf * zf - 8.0 * A1 * eps * wv
    nu1 = 4.0 * A1 * wv / den
    lam_u = -1.0 - 2.0 * eps * nu1
    zero = 0.0 * gamma
    one = zero + 1.0
    dz, de, dl = [], [], []
    for dgk, dzk in ((zero, -g_u / gzs), (one, -g_g / gzs)):
        dz.append(dzk)
        de.append(-2.0 / (A2 * zf) * dgk + 2.0 * gamma / (A2 * zf * zf) * dzk)
        dw = dzk - dgk / A2
        dden = 2.0 * A2 * A2 * zf * dzk - 8.0 * A1 * eps * dw
        dl.append(-2.0 * eps * 4.0 * A1 * (dw * den - wv * dden) / (den * den))
    tang = {
        "u": (one, zero),
        "gamma": (zero, one),
        "delta": (zero, zero),
        "zf": tuple(dz),
        "eta0": tuple(de),
        "lam_u": tuple(dl),
    }
    return eta0, lam_u, tang, gz


def _finish(P1: Any, dP1: Any, lam_u: Any, eta0: Any, ok: Any) -> dict[str, Any]:
    return {
        "P1": P1,
        "lambda1_u": dP1[0],
        "lambda1_gamma": dP1[1],
        "lambda0_u": lam_u,
        "eta0": eta0,
        "ok": ok,
    }


def pullup_first_order(
    u: Any, gamma: Any, ddelta: Any, delta: Any, zf: Any, nd: NonDimensional, nodes: tuple
) -> dict[str, np.ndarray]:
    """P1, lambda_1u, lambda_1gamma (35)-(36) of the pull-up (batch) at a root z_f of (18)."""
    u, gamma, ddelta, delta, zf = (
        np.asarray(x, dtype=float) for x in (u, gamma, ddelta, delta, zf)
    )
    eta0, lam_u, tang, fz = pullup_setup(gamma, ddelta, zf, nd, np)
    tang = {k: np.stack(v) for k, v in tang.items()}
    P1, dP1, min_d0 = first_order_quadrature(u, gamma, delta, zf, eta0, 0.0, lam_u, tang, nd, nodes)
    ok = (min_d0 > 0.0) & np.isfinite(dP1).all(axis=0) & (fz != 0.0)
    return _finish(P1, dP1, lam_u, eta0, ok)


def cruise_first_order(
    u: Any, gamma: Any, delta: Any, zf: Any, nd: NonDimensional, nodes: tuple
) -> dict[str, np.ndarray]:
    """P1, lambda_1u, lambda_1gamma (35)-(36) of the cruise (batch) at a root z_f of (29)."""
    u, gamma, delta, zf = (np.asarray(x, dtype=float) for x in (u, gamma, delta, zf))
    eta0, lam_u, tang, gz = cruise_setup(u, gamma, delta, zf, nd)
    tang = {k: np.stack(v) for k, v in tang.items()}
    P1, dP1, min_d0 = first_order_quadrature(
        u, gamma, delta, zf, eta0, -1.0, lam_u, tang, nd, nodes
    )
    ok = (min_d0 > 0.0) & np.isfinite(dP1).all(axis=0) & np.isfinite(lam_u) & (gz != 0.0)
    return _finish(P1, dP1, lam_u, eta0, ok)


def first_order_quadrature_scalar(
    u: float,
    g: float,
    d: float,
    z: float,
    e0: float,
    eta_f: float,
    L: float,
    tang: dict[str, tuple[float, float]],
    nd: NonDimensional,
    nodes_list: tuple[tuple[float, ...], tuple[float, ...]],
) -> tuple[float, tuple[float, float], float]:
    """Python-float twin of :func:`first_order_quadrature` for one state (the fast path).

    Same mapped Gauss-Legendre rule and the same forward-mode recurrences, unrolled per node
    without numpy overhead; ``tests/test_first_order.py`` checks that the two agree.
    """
    A1, A2 = nd.A1, nd.A2
    c = 2.0 * A1 / A2
    exp = math.exp
    b = eta_f - e0
    g1 = g + A2 * z * (e0 + 0.5 * b)
    d1 = d - g * z - A2 * z * z * (0.5 * e0 + b / 6.0)
    l0 = abs(d) / (abs(g) * z + math.sqrt(0.5 * abs(d * A2 * e0)) * z + 1e-300)
    l1 = abs(d1) / (abs(g1) * z + math.sqrt(0.5 * abs(d1 * A2 * eta_f)) * z + 1e-300)
    l0 = min(max(l0, 1e-9), 1e3)
    l1 = min(max(l1, 1e-9), 1e3)
    p0 = math.log(l0 / (l1 + 1.0))
    dp = math.log((l0 + 1.0) / l1) - p0
    jac = dp / (1.0 + l0 + l1)
    la = l1 + 1.0
    (tu_a, tu_b), (tg_a, tg_b), (td_a, td_b) = tang["u"], tang["gamma"], tang["delta"]
    (tz_a, tz_b), (te_a, te_b), (tl_a, tl_b) = tang["zf"], tang["eta0"], tang["lam_u"]
    A2z = A2 * z
    A2zz = A2z * z
    A1z = A1 * z
    gz = g * z
    e0b = e0 * b
    e0e0 = e0 * e0
    bb3 = b * b / 3.0
    sum_r = 0.0
    sum_a = 0.0
    sum_b = 0.0
    min_d0 = math.inf
    for th, wh in zip(nodes_list[0], nodes_list[1], strict=True):
        e = exp(p0 + dp * th)
        s = (la * e - l0) / (1.0 + e)
        w = wh * jac * (l0 + s) * (la - s)
        s2 = s * s
        s3 = s2 * s
        q1 = s - 0.5 * s2
        q2 = 0.5 * s2 - s3 / 6.0
        w1 = e0 * s + b * 0.5 * s2
        w2 = e0 * 0.5 * s2 + b * s3 / 6.0
        w3 = e0e0 * s + e0b * s2 + bb3 * s3
        g0 = g + A2z * w1
        d0 = d - gz * s - A2zz * w2
        if d0 < min_d0:
            min_d0 = d0
        u0 = u - A1z * (s + w3)
        eta = e0 + b * s
        E = exp(-2.0 * u0)
        omE = 1.0 - E
        num = -g0 * E + c * eta * omE
        if d0 <= 0.0:
            d0 = 1.0
        inv = 1.0 / d0
        r = L * num * inv
        sum_r += w * r
        # tangent a, then b (identical recurrences)
        tw3 = 2.0 * e0 * s + (b - e0) * s2 - (2.0 / 3.0) * b * s3
        tg0 = tg_a + A2 * (tz_a * w1 + z * te_a * q1)
        td0 = td_a - s * (tg_a * z + g * tz_a) - A2 * (2.0 * z * tz_a * w2 + z * z * te_a * q2)
        tu0 = tu_a - A1 * (tz_a * (s + w3) + z * te_a * tw3)
        tE = -2.0 * E * tu0
        tnum = -tg0 * E - g0 * tE + c * (te_a * (1.0 - s) * omE - eta * tE)
        sum_a += w * (tl_a * num + L * tnum - r * td0) * inv
        tg0 = tg_b + A2 * (tz_b * w1 + z * te_b * q1)
        td0 = td_b - s * (tg_b * z + g * tz_b) - A2 * (2.0 * z * tz_b * w2 + z * z * te_b * q2)
        tu0 = tu_b - A1 * (tz_b * (s + w3) + z * te_b * tw3)
        tE = -2.0 * E * tu0
        tnum = -tg0 * E - g0 * tE + c * (te_b * (1.0 - s) * omE - eta * tE)
        sum_b += w * (tl_b * num + L * tnum - r * td0) * inv
    return z * sum_r, (tz_a * sum_r + z * sum_a, tz_b * sum_r + z * sum_b), min_d0


# What Python-float arithmetic raises where numpy returns inf/NaN (overflow, division by zero,
# math domain): the single-observation path then falls back as the batch path does.
_MATH_ERRORS = (ArithmeticError, ValueError)


def _corrected_scalar(
    eta0: float, quad_args: tuple, root_slope: float, nd: Any, nodes: tuple
) -> float:
    """eta0 + eps eta1 for one state (both maneuvers): the quadrature (35)-(36), eq. (30) in
    its non-singular form, and the zero-order command where the correction is undefined
    (the open-loop arc leaves delta > 0, the root is degenerate, or eta1 is not finite)."""
    _, (l1u, l1g), min_d0 = first_order_quadrature_scalar(*quad_args, nd, nodes)
    eta1 = eta1_nonsingular(eta0, l1u, l1g, quad_args[6], nd)
    if min_d0 <= 0.0 or root_slope == 0.0 or not math.isfinite(eta1):
        return eta0
    return eta0 + nd.epsilon * eta1


class FirstOrderPullUp(ZeroOrderPullUp):
    """First-order pull-up law eta0 + eps eta1 (30)-(36) on top of the zero-order law (17b)/(21).

    Parameters
    ----------
    task, nominal, switch_k
        As :class:`controllers.zero_order.ZeroOrderPullUp`.
    n_nodes : int
        Gauss-Legendre nodes of the quadrature (35)-(36).
    """

    name = "first"

    def __init__(
        self, task: str, nominal: Model, switch_k: float = SWITCH_K, n_nodes: int = N_NODES
    ) -> None:
        super().__init__(task, nominal, switch_k)
        self.nodes = gauss_legendre_unit(n_nodes)
        self.nodes_list = (tuple(self.nodes[0].tolist()), tuple(self.nodes[1].tolist()))

    def _correction(
        self, u: Any, gamma: Any, ddelta: Any, delta: Any, zf: Any, eta0: Any
    ) -> np.ndarray:
        fo = pullup_first_order(u, gamma, ddelta, delta, zf, self.nd, self.nodes)
        eta1 = eta1_nonsingular(
            eta0, fo["lambda1_u"], fo["lambda1_gamma"], fo["lambda0_u"], self.nd
        )
        return np.where(fo["ok"] & np.isfinite(eta1), self.nd.epsilon * eta1, 0.0)

    def command_scalar(self, h: float, v: float, gamma: float, h_t: float, new: bool) -> float:
        eta0 = super().command_scalar(h, v, gamma, h_t, new)
        zf = float(self.tracker.zf[0])
        if not (zf == zf) or v <= 0.0:
            return eta0
        beta = self.nd.beta_per_m
        delta = math.exp(-beta * h)
        dd = math.exp(-beta * h_t) - delta
        u = math.log(v / self.nd.circular_velocity_mps)
        try:
            e0, lam_u, tang, fz = pullup_setup(gamma, dd, zf, self.nd, math)
            return _corrected_scalar(
                eta0, (u, gamma, delta, zf, e0, 0.0, lam_u, tang), fz, self.nd, self.nodes_list
            )
        except _MATH_ERRORS:  # where numpy gives inf/NaN: the batch path's fallback, eta0
            return eta0

    def command(self, obs: ObservedState, new_episode: np.ndarray) -> np.ndarray:
        eta0 = super().command(obs, new_episode)
        zf = self.tracker.zf
        ok = np.isfinite(zf)
        if not ok.any():
            return eta0
        beta = self.nd.beta_per_m
        h = np.asarray(obs.altitude_m, dtype=float)
        delta = np.exp(-beta * h)
        dd = np.exp(-beta * np.asarray(obs.target_altitude_m, dtype=float)) - delta
        u = np.log(
            np.maximum(np.asarray(obs.velocity_mps, dtype=float), 1e-3)
            / self.nd.circular_velocity_mps
        )
        gamma = np.asarray(obs.fpa_rad, dtype=float)
        corr = self._correction(u, gamma, dd, delta, np.where(ok, zf, 1.0), eta0)
        return np.where(ok, eta0 + corr, eta0)


class FirstOrderCruise(ZeroOrderCruise):
    """First-order cruise law eta0 + eps eta1 (30)-(36) on top of the zero-order law (28)/(29)."""

    name = "first"

    def __init__(self, task: str, nominal: Model, n_nodes: int = N_NODES) -> None:
        super().__init__(task, nominal)
        self.nodes = gauss_legendre_unit(n_nodes)
        self.nodes_list = (tuple(self.nodes[0].tolist()), tuple(self.nodes[1].tolist()))

    def _correction(self, u: Any, gamma: Any, delta: Any, zf: Any, eta0: Any) -> np.ndarray:
        fo = cruise_first_order(u, gamma, delta, zf, self.nd, self.nodes)
        eta1 = eta1_nonsingular(
            eta0, fo["lambda1_u"], fo["lambda1_gamma"], fo["lambda0_u"], self.nd
        )
        return np.where(fo["ok"] & np.isfinite(eta1), self.nd.epsilon * eta1, 0.0)

    def command_scalar(self, h: float, v: float, gamma: float, h_t: float, new: bool) -> float:
        eta0 = super().command_scalar(h, v, gamma, h_t, new)
        zf = float(self.tracker.zf[0]) if self.tracker.zf.shape[0] == 1 else math.nan
        if not (zf == zf) or v <= 0.0:
            return eta0
        delta = math.exp(-self.nd.beta_per_m * h)
        u = math.log(v / self.nd.circular_velocity_mps)
        try:
            e0, lam_u, tang, gz = cruise_setup(u, gamma, delta, zf, self.nd)
            return _corrected_scalar(
                eta0, (u, gamma, delta, zf, e0, -1.0, lam_u, tang), gz, self.nd, self.nodes_list
            )
        except _MATH_ERRORS:  # where numpy gives inf/NaN: the batch path's fallback, eta0
            return eta0

    def command(self, obs: ObservedState, new_episode: np.ndarray) -> np.ndarray:
        eta0 = super().command(obs, new_episode)
        zf = self.tracker.zf
        ok = np.isfinite(zf)
        if not ok.any():
            return eta0
        h = np.asarray(obs.altitude_m, dtype=float)
        delta = np.exp(-self.nd.beta_per_m * h)
        u = np.log(
            np.maximum(np.asarray(obs.velocity_mps, dtype=float), 1e-3)
            / self.nd.circular_velocity_mps
        )
        gamma = np.asarray(obs.fpa_rad, dtype=float)
        corr = self._correction(u, gamma, delta, np.where(ok, zf, 1.0), eta0)
        return np.where(ok, eta0 + corr, eta0)


def make_policy(
    task: str, env: Any = None, nominal: Model | None = None, **kwargs: Any
) -> GuidancePolicy:
    """The first-order law for ``task`` ("pullup" | "cruise") built on ``env``'s nominal model."""
    return build_task_policy(
        {"pullup": FirstOrderPullUp, "cruise": FirstOrderCruise}, task, env, nominal, **kwargs
    )

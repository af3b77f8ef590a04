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

Each function is generic over ``xp`` (``numpy``: a batch, all nodes at once;
:data:`controllers.base.floats`: one observation, a loop over the nodes of the same integrand
:func:`_integrand`), so both ``predict`` paths run one copy of the maths; no separate scalar
kernel is kept (measured: the float evaluation is within the 100 us single-call target, see
:class:`_FirstOrder`).  Implementation notes and deviations (each tested):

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
from typing import Any

import numpy as np

from aeroassist_env.observation import ObservedState
from aeroassist_env.params import Model, NonDimensional
from controllers.base import GuidancePolicy, build_task_policy, floats
from controllers.roots import polyval3
from controllers.zero_order import (
    SWITCH_K,
    ZeroOrderCruise,
    ZeroOrderPullUp,
    cruise_eta_28,
    cubic_coefficients,
    pullup_eta_on_root,
    quartic_coefficients,
)

__all__ = [
    "N_NODES",
    "gauss_legendre_unit",
    "first_order_quadrature",
    "pullup_first_order",
    "cruise_first_order",
    "pullup_setup",
    "cruise_setup",
    "eta1_nonsingular",
    "first_order_eta",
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


def _node_map(
    g: Any, d: Any, z: Any, e0: Any, eta_f: float, A2: float, xp: Any
) -> tuple[Any, Any, Any, Any, Any]:
    """Per state, the map of the rule's nodes into s = z/z_f on [0, 1], graded into the end
    layers of 1/delta0: (l0, l1 + 1, p0, p1 - p0, (p1 - p0) / (1 + l0 + l1)).

    The integrand of (35) carries 1/delta0(z), and delta0 grows by up to 400x from the ends of
    the arc to its lowest point: near an end 1/delta0 ~ 1/(l + |s - s_end|), with a layer
    width l = delta0 / |d delta0/ds| as small as 1e-4 (or sqrt(2 delta0 / delta0'') where the
    slope vanishes, the cruise's gamma_f = 0).  The substitution
    t = ln((l0 + s) / (l1 + 1 - s)) makes (l0 + s)^-1 (l1 + 1 - s)^-1 constant, so
    Gauss-Legendre in t converges fast; for wide layers (l >> 1) it tends to the plain rule.
    The layer widths are treated as constants (the rule is exact in the limit, so lambda_1 is
    the quadrature of the derivative, not the derivative of the rule).
    """
    b = eta_f - e0
    g1 = g + A2 * z * (e0 + 0.5 * b)  # gamma0 and delta0 at s = 1
    d1 = d - g * z - A2 * z * z * (0.5 * e0 + b / 6.0)
    # delta0' = -gamma0 z_f, delta0'' = -A2 eta z_f^2 (per unit s): l = delta0 / (|delta0'|
    # + sqrt(delta0 |delta0''| / 2)) covers a linear end (l = delta/|delta'|) and a quadratic
    # one (the cruise ends at the bottom of delta0 with gamma_f = 0: l = sqrt(2 delta/delta'')).
    abs_, sqrt = xp.abs, xp.sqrt
    l0 = abs_(d) / (abs_(g) * z + sqrt(0.5 * abs_(d * A2 * e0) * z * z) + 1e-300)
    l1 = abs_(d1) / (abs_(g1) * z + sqrt(0.5 * abs_(d1 * A2 * eta_f) * z * z) + 1e-300)
    l0 = xp.minimum(xp.maximum(l0, 1e-9), 1e3)
    l1 = xp.minimum(xp.maximum(l1, 1e-9), 1e3)
    p0 = xp.log(l0 / (l1 + 1.0))
    dp = xp.log((l0 + 1.0) / l1) - p0
    return l0, l1 + 1.0, p0, dp, dp / (1.0 + l0 + l1)


def _integrand(t: Any, wt: Any, st: tuple, xp: Any) -> tuple[Any, ...]:
    """At the rule's node t (weight wt): r w of (35), delta0, and w B_k for the per-state
    parameters k = u, gamma, delta, z_f, eta0, lambda_0u (forward mode, reorganized).

    ``st`` = (u, gamma, delta, z_f, eta0, lambda_0u, eta_f - eta0, *node map, A1, A2, 2A1/A2).
    Floats (one node) or arrays (nodes x states).  Derivative of r along direction j:
    sum_k t_jk B_k, with, for G = g0 + c eta (c = 2 A1/A2):
      d u0 = t_u - A1 (t_z sw3 + z_f t_e q3),  q3 = d sw3/d eta0
      d g0 = t_g + A2 (t_z w1 + z_f t_e q1),   d d0 = t_d - s (t_g z_f + g t_z) - A2 (...)
      d num = -E d g0 + 2 E G d u0 + c (1 - E)(1 - s) t_e ;  d r = (d num L + num d L - r d d0)/d0
    """
    u, g, d, z, e0, L, b, l0, la, p0, dp, jac, A1, A2, c = st
    e = xp.exp(p0 + dp * t)
    s = (la * e - l0) / (1.0 + e)
    w = wt * jac * (l0 + s) * (la - s)
    # Horner forms in s (per-state coefficients): fewest array operations.
    w1 = s * (e0 + (0.5 * b) * s)  # int_0^s eta ds'
    w2 = (s * s) * (0.5 * e0 + (b / 6.0) * s)  # int_0^s w1 ds'
    sw3 = s * ((1.0 + e0 * e0) + s * (e0 * b + (b * b / 3.0) * s))  # int_0^s (1 + eta^2) ds'
    g0 = g + (A2 * z) * w1
    d0 = d - (g * z) * s - (A2 * z * z) * w2
    E = xp.exp((2.0 * A1 * z) * sw3 - 2.0 * u)  # e^{-2 u0}
    ceta = c * e0 + (c * b) * s  # c eta
    G = g0 + ceta
    num = ceta - E * G  # c eta (1 - E) - g0 E
    inv = 1.0 / xp.where(d0 > 0.0, d0, 1.0)
    W = w * inv
    LW = L * W
    R = num * LW  # r w
    ELW = E * LW
    GE2 = 2.0 * G * ELW
    Ri = R * inv
    q1 = s * (1.0 - 0.5 * s)
    q2 = (s * s) * (0.5 - s / 6.0)
    q3 = s * (2.0 * e0 + s * ((b - e0) - (2.0 / 3.0) * b * s))
    return (
        R,
        d0,
        GE2,  # u
        z * (Ri * s) - ELW,  # gamma
        -Ri,  # delta
        Ri * (g * s + (2.0 * A2 * z) * w2) - A2 * (ELW * w1) - A1 * (GE2 * sw3),  # z_f
        Ri * ((A2 * z * z) * q2)
        - (A2 * z) * (ELW * q1)
        - (A1 * z) * (GE2 * q3)
        + (c * LW) * ((1.0 - E) * (1.0 - s)),  # eta0
        num * W,  # lambda_0u
    )


CHUNK_ROWS = 256
"""Batch rows per pass of the quadrature kernel: (256, 16) float64 temporaries stay in cache."""

_KEYS = ("u", "gamma", "delta", "zf", "eta0", "lam_u")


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
    nodes: tuple[Any, Any],
    xp: Any = np,
) -> tuple[Any, list[Any], Any]:
    """P1 of eq. (35) and its derivatives along given tangent directions.

    Parameters
    ----------
    u, gamma, delta, zf, eta0, lam_u : floats or arrays (n,)
        Current state, tracked z_f, zero-order eta0 (on the root) and lambda_0u.
    eta_f : float
        Zero-order terminal control: 0 (pull-up) or -1 (cruise).
    tangents : dict
        Per key ``"u", "gamma", "delta", "zf", "eta0", "lam_u"``, a sequence over k
        directions of the derivatives of that parameter (floats or arrays (n,)).
    nodes : (t, w)
        Gauss-Legendre nodes and weights on [0, 1].
    xp : module
        ``numpy`` (arrays: all nodes at once, in chunks of :data:`CHUNK_ROWS` states) or
        :data:`controllers.base.floats` (one state: a loop over the nodes).

    Returns
    -------
    P1 : float or array (n,)
    dP1 : list of k floats or arrays (n,)
        Directional derivatives of P1.
    min_delta0 : float or array (n,)
        Smallest open-loop density over the nodes (domain check: must be > 0).
    """
    if xp is np:
        n = np.shape(u)[0] if np.ndim(u) else 1
        if n > CHUNK_ROWS:
            outs = []
            for i in range(0, n, CHUNK_ROWS):
                sl = slice(i, i + CHUNK_ROWS)
                sub = [np.asarray(x)[sl] for x in (u, gamma, delta, zf, eta0, lam_u)]
                tsub = {k: [np.asarray(x)[sl] for x in v] for k, v in tangents.items()}
                outs.append(first_order_quadrature(*sub[:5], eta_f, sub[5], tsub, nd, nodes))
            return (
                np.concatenate([o[0] for o in outs]),
                [np.concatenate([o[1][j] for o in outs]) for j in range(len(outs[0][1]))],
                np.concatenate([o[2] for o in outs]),
            )
        # Layout (node, state): per-state values broadcast along the contiguous last axis.
        u, gamma, delta, zf, eta0, lam_u = (
            np.asarray(x, dtype=float) for x in (u, gamma, delta, zf, eta0, lam_u)
        )
    A1, A2 = nd.A1, nd.A2
    nmap = _node_map(gamma, delta, zf, eta0, eta_f, A2, xp)
    st = (u, gamma, delta, zf, eta0, lam_u, eta_f - eta0, *nmap, A1, A2, 2.0 * A1 / A2)
    if xp is np:
        terms = _integrand(nodes[0][:, None], nodes[1][:, None], st, np)
        I, min_d0 = terms[0].sum(axis=0), terms[1].min(axis=0)  # noqa: E741
        sums = [x.sum(axis=0) for x in terms[2:]]
    else:
        I = su = sg = sd = sz = se = sl = 0.0  # noqa: E741
        min_d0 = math.inf
        for t, wt in zip(*nodes, strict=True):
            r, d0, bu, bg, bd, bz, be, bl = _integrand(t, wt, st, xp)
            I += r  # noqa: E741
            su += bu
            sg += bg
            sd += bd
            sz += bz
            se += be
            sl += bl
            if d0 < min_d0 or d0 != d0:  # NaN propagates, as numpy's min
                min_d0 = d0
        sums = [su, sg, sd, sz, se, sl]
    used = [(tangents[k], sk) for k, sk in zip(_KEYS, sums, strict=True) if xp.any(tangents[k])]
    dP1 = []
    for j, tz in enumerate(tangents["zf"]):
        acc = tz * I
        for t, sk in used:
            acc = acc + zf * t[j] * sk
        dP1.append(acc)
    return zf * I, dP1, min_d0


def eta1_nonsingular(eta0: Any, lam1_u: Any, lam1_g: Any, lam0_u: Any, nd: NonDimensional) -> Any:
    """Eq. (30) without dividing by lambda_0gamma = (2A1/A2) lambda_0u eta0 (eq. 11)."""
    return nd.A2 * lam1_g / (2.0 * nd.A1 * lam0_u) - eta0 * lam1_u / lam0_u


def pullup_setup(
    gamma: Any, ddelta: Any, zf: Any, nd: NonDimensional, xp: Any = np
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
    dz_g = -f_g / xp.where(fz != 0.0, fz, 1.0)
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
    u: Any, gamma: Any, delta: Any, zf: Any, nd: NonDimensional, xp: Any = np
) -> tuple[Any, Any, dict[str, tuple[Any, Any]], Any]:
    """eta0 (28), lambda_0u = -1 - 2 eps nu1 (25, 27) and tangents (d/du, d/dgamma).

    z_f(x) through (29) by the implicit-function theorem; nu1(z_f, gamma) from (27).
    Returns also G_z of the cubic.  Floats or arrays.
    """
    A1, A2, eps = nd.A1, nd.A2, nd.epsilon
    _, gz, _ = polyval3(cubic_coefficients(u, gamma, delta, nd), zf)
    g_u = 12.0 * eps * zf / (A2 * A2)
    g_g = 2.0 / A2 * zf * zf + 8.0 * eps * A1 / A2**3 * zf - 32.0 * A1 * eps * gamma / A2**4
    gzs = xp.where(gz != 0.0, gz, 1.0)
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


def _finish(P1: Any, dP1: list, lam_u: Any, eta0: Any, ok: Any) -> dict[str, Any]:
    return {
        "P1": P1,
        "lambda1_u": dP1[0],
        "lambda1_gamma": dP1[1],
        "lambda0_u": lam_u,
        "eta0": eta0,
        "ok": ok,
    }


def _floats_or_arrays(xp: Any, *xs: Any) -> tuple[Any, ...]:
    return tuple(np.asarray(x, dtype=float) for x in xs) if xp is np else xs


def pullup_first_order(
    u: Any,
    gamma: Any,
    ddelta: Any,
    delta: Any,
    zf: Any,
    nd: NonDimensional,
    nodes: tuple,
    xp: Any = np,
) -> dict[str, Any]:
    """P1, lambda_1u, lambda_1gamma (35)-(36) of the pull-up at a root z_f of (18).

    ``ok`` is False where the correction is undefined: the open-loop arc leaves delta > 0, the
    derivatives are not finite or the root is degenerate (F_z = 0).
    """
    u, gamma, ddelta, delta, zf = _floats_or_arrays(xp, u, gamma, ddelta, delta, zf)
    eta0, lam_u, tang, fz = pullup_setup(gamma, ddelta, zf, nd, xp)
    P1, dP1, min_d0 = first_order_quadrature(
        u, gamma, delta, zf, eta0, 0.0, lam_u, tang, nd, nodes, xp
    )
    ok = (min_d0 > 0.0) & xp.isfinite(dP1[0]) & xp.isfinite(dP1[1]) & (fz != 0.0)
    return _finish(P1, dP1, lam_u, eta0, ok)


def cruise_first_order(
    u: Any, gamma: Any, delta: Any, zf: Any, nd: NonDimensional, nodes: tuple, xp: Any = np
) -> dict[str, Any]:
    """P1, lambda_1u, lambda_1gamma (35)-(36) of the cruise at a root z_f of (29) (``ok`` as
    :func:`pullup_first_order`, and lambda_0u finite)."""
    u, gamma, delta, zf = _floats_or_arrays(xp, u, gamma, delta, zf)
    eta0, lam_u, tang, gz = cruise_setup(u, gamma, delta, zf, nd, xp)
    P1, dP1, min_d0 = first_order_quadrature(
        u, gamma, delta, zf, eta0, -1.0, lam_u, tang, nd, nodes, xp
    )
    ok = (min_d0 > 0.0) & xp.isfinite(dP1[0]) & xp.isfinite(dP1[1])
    ok = ok & xp.isfinite(lam_u) & (gz != 0.0)
    return _finish(P1, dP1, lam_u, eta0, ok)


def first_order_eta(eta0: Any, fo: dict[str, Any], nd: NonDimensional, xp: Any = np) -> Any:
    """eta0 + eps eta1, eq. (30) in its non-singular form, or eta0 where ``fo`` is not ok or
    eta1 is not finite.  ``eta0`` is the zero-order command, ``fo`` from
    :func:`pullup_first_order` / :func:`cruise_first_order`."""
    eta1 = eta1_nonsingular(eta0, fo["lambda1_u"], fo["lambda1_gamma"], fo["lambda0_u"], nd)
    ok = fo["ok"] & xp.isfinite(eta1)
    return xp.where(ok, eta0 + nd.epsilon * xp.where(ok, eta1, 0.0), eta0)


# What Python-float arithmetic raises where numpy returns inf/NaN (overflow, division by zero,
# math domain): the single-observation path then falls back to eta0 as the batch path does.
_MATH_ERRORS = (ArithmeticError, ValueError)


class _FirstOrder:
    """Glue of the first-order laws: the zero-order command eta0 and tracked z_f (the parent
    class), then :meth:`corrected` on floats (one observation) or arrays (a batch)."""

    nd: NonDimensional
    tracker: Any

    def _nodes(self, n_nodes: int) -> None:
        self.nodes = gauss_legendre_unit(n_nodes)
        self.nodes_list = (tuple(self.nodes[0].tolist()), tuple(self.nodes[1].tolist()))

    def corrected(self, h: Any, v: Any, gamma: Any, h_t: Any, zf: Any, eta0: Any, xp: Any) -> Any:
        """eta0 + eps eta1 at the state, z_f a root (finite) of the law's polynomial."""
        raise NotImplementedError

    def command_scalar(self, h: float, v: float, gamma: float, h_t: float, new: bool) -> float:
        eta0 = super().command_scalar(h, v, gamma, h_t, new)  # type: ignore[misc]
        zf = float(self.tracker.zf[0]) if self.tracker.zf.shape[0] == 1 else math.nan
        if not (zf == zf) or v <= 0.0:
            return eta0
        try:
            return self.corrected(h, v, gamma, h_t, zf, eta0, floats)
        except _MATH_ERRORS:  # where numpy gives inf/NaN: the batch path's fallback, eta0
            return eta0

    def command(self, obs: ObservedState, new_episode: np.ndarray) -> np.ndarray:
        eta0 = super().command(obs, new_episode)  # type: ignore[misc]
        zf = self.tracker.zf
        ok = np.isfinite(zf)
        if not ok.any():
            return eta0
        h, v, gamma, h_t = (
            np.asarray(x, dtype=float)
            for x in (obs.altitude_m, obs.velocity_mps, obs.fpa_rad, obs.target_altitude_m)
        )
        eta = self.corrected(h, np.maximum(v, 1e-3), gamma, h_t, np.where(ok, zf, 1.0), eta0, np)
        return np.where(ok, eta, eta0)


class FirstOrderPullUp(_FirstOrder, ZeroOrderPullUp):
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
        self._nodes(n_nodes)

    def corrected(self, h: Any, v: Any, gamma: Any, h_t: Any, zf: Any, eta0: Any, xp: Any) -> Any:
        nd = self.nd
        delta = xp.exp(-nd.beta_per_m * h)
        dd = xp.exp(-nd.beta_per_m * h_t) - delta
        u = xp.log(v / nd.circular_velocity_mps)
        nodes = self.nodes if xp is np else self.nodes_list
        return first_order_eta(
            eta0, pullup_first_order(u, gamma, dd, delta, zf, nd, nodes, xp), nd, xp
        )


class FirstOrderCruise(_FirstOrder, ZeroOrderCruise):
    """First-order cruise law eta0 + eps eta1 (30)-(36) on top of the zero-order law (28)/(29)."""

    name = "first"

    def __init__(self, task: str, nominal: Model, n_nodes: int = N_NODES) -> None:
        super().__init__(task, nominal)
        self._nodes(n_nodes)

    def corrected(self, h: Any, v: Any, gamma: Any, h_t: Any, zf: Any, eta0: Any, xp: Any) -> Any:
        nd = self.nd
        delta = xp.exp(-nd.beta_per_m * h)
        u = xp.log(v / nd.circular_velocity_mps)
        nodes = self.nodes if xp is np else self.nodes_list
        return first_order_eta(eta0, cruise_first_order(u, gamma, delta, zf, nd, nodes, xp), nd, xp)


def make_policy(
    task: str, env: Any = None, nominal: Model | None = None, **kwargs: Any
) -> GuidancePolicy:
    """The first-order law for ``task`` ("pullup" | "cruise") built on ``env``'s nominal model."""
    return build_task_policy(
        {"pullup": FirstOrderPullUp, "cruise": FirstOrderCruise}, task, env, nominal, **kwargs
    )

"""Polynomial roots and the Appendix's per-slot root tracking, for the zero- and first-order
laws (:mod:`controllers.zero_order`, :mod:`controllers.first_order`).

* :func:`polyval3` / :func:`polyval3_monic`: F, F', F'' by Horner's scheme (generic over
  ``xp``); :func:`same_sign`: the Appendix's monitor of the signs of F', F''.
* :func:`positive_real_roots`: every positive real root of a batch of polynomials (eigenvalues
  of the companion matrices), NaN-padded.
* :class:`RootTracker`: z_f per batch slot, a full solve at the start of an episode (least
  predicted cost) or when the monitor fails (continuity), else one Newton step per call.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from controllers.base import floats

__all__ = ["polyval3", "polyval3_monic", "same_sign", "positive_real_roots", "RootTracker"]


def polyval3(coeffs: tuple[Any, ...], z: Any) -> tuple[Any, Any, Any]:
    """(F, F', F'') of a polynomial (leading coefficient first) at z, by Horner's scheme."""
    f = coeffs[0] + 0.0 * z
    d1 = 0.0 * z
    d2 = 0.0 * z
    for c in coeffs[1:]:
        d2 = d2 * z + 2.0 * d1
        d1 = d1 * z + f
        f = f * z + c
    return f, d1, d2


def polyval3_monic(
    coeffs: tuple[Any, ...], z: np.ndarray, second: bool = True
) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """:func:`polyval3` of a monic polynomial (``coeffs[0] == 1.0``, degree >= 2) on an array z,
    with fewer array operations; bit-identical to :func:`polyval3` wherever z is finite (the
    first two Horner steps of ``1 + 0 z`` are exact: F = z + c1, F' = 1, F'' = +0, then
    F' = z + F, F'' = 2).  ``second=False`` skips F'' (returned as None).
    """
    if len(coeffs) < 3 or coeffs[0] != 1.0:
        raise ValueError("polyval3_monic needs a monic polynomial of degree >= 2")
    f = z + coeffs[1]
    d1 = z + f
    f *= z
    f += coeffs[2]
    d2 = None
    for i, c in enumerate(coeffs[3:]):
        if second:
            if i == 0:
                d2 = 2.0 * z
            else:
                d2 *= z
            d2 += 2.0 * d1
        d1 *= z
        d1 += f
        f *= z
        f += c
    if second and d2 is None:
        d2 = np.full(np.shape(f), 2.0)
    return f, d1, d2


def same_sign(d: Any, s: Any, xp: Any = np) -> Any:
    """``xp.sign(d) == s`` for s in {-1, 0, 1} (recorded signs), without ``np.sign`` on arrays."""
    if xp is not np:
        return xp.sign(d) == s
    with np.errstate(invalid="ignore"):  # inf * 0: NaN, not > 0 (sign(inf) = 1 != 0)
        out = d * s > 0.0
    zero = s == 0.0
    if zero.any():
        out |= zero & (d == 0.0)
    return out


def positive_real_roots(coeffs: tuple[Any, ...]) -> np.ndarray:
    """All positive real roots of a batch of monic polynomials, shape (n, degree), NaN-padded.

    Eigenvalues of the companion matrix of the polynomial rescaled by the Fujiwara bound
    sigma = max_k |c_k|^(1/k) (so all scaled coefficients are <= 1), then two Newton polishing
    steps.  Numerically-zero roots (< 1e-9 sigma, e.g. the double root at 0 of (18) at
    delta = delta_f) are not positive.
    """
    c = [np.asarray(ci, dtype=float).reshape(-1) for ci in coeffs[1:]]
    if len({ci.shape for ci in c}) > 1:
        c = np.broadcast_arrays(*c)
    deg = len(c)
    n = c[0].shape[0]
    # sigma = max(0, max_k |c_k|^(1/k)); the 0 is redundant (|.|^p >= 0 or NaN, as max(0, NaN))
    sigma = np.abs(c[0]) ** 1.0
    for k, ck in enumerate(c[1:], start=2):
        sigma = np.maximum(sigma, np.abs(ck) ** (1.0 / k))
    sigma = np.where(sigma > 0, sigma, 1.0)
    a = np.empty((n, deg))
    for k, ck in enumerate(c, start=1):
        np.divide(ck, sigma**k, out=a[:, k - 1])
    comp = np.zeros((n, deg, deg))
    np.negative(a, out=comp[:, 0, :])
    comp.reshape(n, deg * deg)[:, deg :: deg + 1] = 1.0  # the subdiagonal
    ev = np.linalg.eigvals(comp)
    if np.iscomplexobj(ev):
        y = ev.real.copy()
        real = np.abs(ev.imag) <= 1e-6 * np.maximum(1.0, np.abs(ev))
    else:  # all eigenvalues real (numpy returns a real array): |imag| = 0 passes the test
        y = ev.copy()
        real = np.ones(y.shape, dtype=bool)
    scaled = (1.0,) + tuple(a[:, k, None] for k in range(deg))
    with np.errstate(all="ignore"):
        for _ in range(2):
            if deg >= 2:  # y is finite (eigenvalues of a finite matrix, steps < |y| / 10)
                f, d1, _ = polyval3_monic(scaled, y, second=False)
            else:
                f, d1, _ = polyval3(scaled, y)
            step = np.zeros(y.shape)
            np.divide(f, d1, out=step, where=np.abs(d1) > 1e-300)
            move = np.abs(step) < 0.1 * np.maximum(np.abs(y), 1e-12)
            move &= real
            np.subtract(y, step, out=y, where=move)
    ok = real & (y > 1e-9) & np.isfinite(y)
    z = np.where(ok, y * sigma[:, None], np.nan)
    return np.sort(z, axis=1)  # NaNs last


class RootTracker:
    """Per-slot z_f tracking of the Appendix: full solve, then one Newton step per call.

    Parameters
    ----------
    coeffs : callable
        ``coeffs(ctx) -> tuple`` of polynomial coefficients (floats or arrays (n,)).
    admissible : callable
        ``admissible(z, ctx) -> bool array``: roots the law may use.
    cost : callable
        ``cost(z, ctx) -> array``: predicted cost -u_f (up to a constant) of root z.
    monitor : callable
        ``monitor(z, d1, d2, ctx, sign1, sign2, xp) -> bool``: True while the tracked root is
        safe.  ``sign1``, ``sign2`` are the signs of F', F'' recorded when the root was chosen.

    monitor_uses_d2 : bool
        False: the batch path passes ``d2=None`` to ``monitor`` (F'' is not computed).

    ``ctx`` is a dict of state arrays (or floats) built by the law.  State per slot: ``zf``
    (NaN = none), ``sign1``, ``sign2``.  Counters ``n_solves``, ``n_resolves`` for diagnostics.
    """

    def __init__(
        self,
        coeffs: Callable[[dict], tuple],
        admissible: Callable[[Any, dict], Any],
        cost: Callable[[Any, dict], Any],
        monitor: Callable[..., Any],
        monitor_uses_d2: bool = True,
    ) -> None:
        self.coeffs, self.admissible, self.cost, self.monitor = coeffs, admissible, cost, monitor
        self.monitor_uses_d2 = monitor_uses_d2
        self.zf = np.full(0, np.nan)
        self.sign1 = np.zeros(0)
        self.sign2 = np.zeros(0)
        self.n_solves = 0
        self.n_resolves = 0

    def reset(self) -> None:
        self.zf = np.full(0, np.nan)
        self.sign1 = np.zeros(0)
        self.sign2 = np.zeros(0)

    def forget(self) -> None:
        """Single-slot episode start: drop the tracked root."""
        self._resize(1)
        self.zf[0] = np.nan

    def _resize(self, n: int) -> None:
        if self.zf.shape[0] != n or self.sign1.shape[0] != n:
            self.zf = np.full(n, np.nan)
            self.sign1 = np.zeros(n)
            self.sign2 = np.zeros(n)

    def newton(
        self, c: tuple, ctx: dict, z: Any, sign1: Any, sign2: Any, xp: Any = np
    ) -> tuple[Any, Any]:
        """The Appendix's per-call update of a tracked root z of the polynomial ``c``: one
        Newton step and its checks, on floats (``xp=floats``) or arrays (``xp=numpy``).

        Returns (z1, good): good where F' != 0, the monitor passes and z1 is finite, positive
        and admissible.
        """
        f, d1, d2 = polyval3(c, z)
        nonzero = d1 != 0.0
        z1 = z - f / xp.where(nonzero, d1, 1.0)
        good = nonzero & self.monitor(z, d1, d2, ctx, sign1, sign2, xp)
        good = good & xp.isfinite(z1) & (z1 > 0.0)
        return z1, good & self.admissible(xp.where(good, z1, 1.0), ctx)

    def step_scalar(self, ctx: dict) -> float:
        """One-slot update, ``ctx`` of floats: :meth:`newton` on floats, else :meth:`step`."""
        if self.zf.shape[0] == 1 and self.zf[0] == self.zf[0]:  # tracked
            s1, s2 = float(self.sign1[0]), float(self.sign2[0])
            z1, good = self.newton(self.coeffs(ctx), ctx, float(self.zf[0]), s1, s2, floats)
            if good:
                self.zf[0] = z1
                return z1
        arr = {k: np.array([v], dtype=float) for k, v in ctx.items()}
        return float(self.step(arr, np.zeros(1, dtype=bool))[0])

    def newton_batch(self, c: tuple, ctx: dict, z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`newton` on the arrays of all slots, NaN z where untracked (never good there):
        the same values where z is finite, in fewer array operations (call it under
        ``np.errstate(all="ignore")``: untracked and failing slots may divide by 0)."""
        if len(c) >= 3 and isinstance(c[0], float) and c[0] == 1.0:
            f, d1, d2 = polyval3_monic(c, z, second=self.monitor_uses_d2)
        else:
            f, d1, d2 = polyval3(c, z)
        f /= d1
        z1 = z - f  # z - F / F' (where F' = 0 the slot is not good)
        good = d1 != 0.0
        good &= self.monitor(z, d1, d2, ctx, self.sign1, self.sign2, np)
        good &= z1 > 0.0
        good &= np.isfinite(z1)
        good &= self.admissible(z1, ctx)
        return z1, good

    def step(self, ctx: dict, new: np.ndarray) -> np.ndarray:
        """Vectorized update for all slots; ``new`` marks slots starting an episode."""
        n = new.shape[0]
        self._resize(n)
        zf = self.zf
        if new.any():
            zf[new] = np.nan
        c = self.coeffs(ctx)
        with np.errstate(all="ignore"):
            out, good = self.newton_batch(c, ctx, zf)
        solve = ~good  # untracked (fresh) slots and tracked ones whose check failed
        np.copyto(out, np.nan, where=solve)
        if solve.any():
            self.solve_slots(ctx, np.flatnonzero(solve), zf, out, c)
        self.zf = out
        return out

    def solve_slots(
        self, ctx: dict, idx: np.ndarray, zf: np.ndarray, out: np.ndarray, c: tuple | None = None
    ) -> None:
        """Full solve of slots ``idx`` (fresh where ``zf`` is NaN, else re-solves near ``zf``):
        writes the chosen roots into ``out[idx]`` and, for fresh slots, the signs of F', F''.
        ``c``: the coefficients of all slots (default: ``coeffs`` of the slots' ``ctx``)."""
        n = zf.shape[0]
        m = idx.size
        prev_z = zf[idx]
        first = ~np.isfinite(prev_z)
        n_fresh = int(np.count_nonzero(first))
        sub = {
            k: (v[idx] if isinstance(v, np.ndarray) and v.shape == (n,) else v)
            for k, v in ctx.items()
        }
        if c is None:
            csub = self.coeffs(sub)
        else:
            csub = tuple(
                ci[idx] if isinstance(ci, np.ndarray) and ci.shape == (n,) else ci for ci in c
            )
        roots = positive_real_roots(csub)  # (m, deg)
        subx = {k: (v[:, None] if isinstance(v, np.ndarray) else v) for k, v in sub.items()}
        found = np.isfinite(roots)
        rr = np.where(found, roots, 1.0)
        ok = found & np.asarray(self.admissible(rr, subx), dtype=bool)
        rows = np.arange(m)
        # First solve: least predicted cost (Appendix); re-solve: continuity with the past.
        if n_fresh == m:
            key = np.where(ok, self.cost(rr, subx), np.inf)
        elif n_fresh == 0:
            key = np.where(ok, np.abs(rr - prev_z[:, None]), np.inf)
        else:
            cost = np.where(ok, self.cost(rr, subx), np.inf)
            dist = np.where(ok, np.abs(rr - prev_z[:, None]), np.inf)
            key = np.where(first[:, None], cost, dist)
        best = np.argmin(key, axis=1)
        has = ok[rows, best]
        zsel = np.where(has, rr[rows, best], np.nan)
        out[idx] = zsel
        # Signs of F', F'' are recorded when a root is first chosen, kept through re-solves.
        if n_fresh:
            new_idx = idx[first] if n_fresh < m else idx
            cf = tuple(
                ci[first] if isinstance(ci, np.ndarray) and ci.shape == (m,) else ci for ci in csub
            )
            zsel_f = zsel[first] if n_fresh < m else zsel
            zs = np.where(np.isfinite(zsel_f), zsel_f, 1.0)
            if len(cf) >= 3 and isinstance(cf[0], float) and cf[0] == 1.0:
                _, s1, s2 = polyval3_monic(cf, zs)
            else:
                _, s1, s2 = polyval3(cf, zs)
            self.sign1[new_idx] = np.sign(s1)
            self.sign2[new_idx] = np.sign(s2)
        self.n_solves += n_fresh
        self.n_resolves += m - n_fresh

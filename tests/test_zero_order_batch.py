"""The zero-order laws' batch path (one numpy call for many slots) against independent code.

* The previous, straightforward numpy implementation of the batch path is kept below verbatim
  (``_ref_*``: root finding, tracking step, policy glue).  Replayed on the observations of a
  closed-loop batch flight (and on random polynomials), the optimized path must give
  *bit-identical* results: same actions, same tracked roots and signs, same counters.
* The single-observation float path (``xp=floats``, Newton tracking in Python floats) is
  independent code too: per slot, its eta agrees with the batch path's to 1e-12.
"""

from __future__ import annotations

import numpy as np
import pytest
from conftest import TABLE1_ENTRIES, TABLE2_ENTRIES

import aeroassist_env  # noqa: F401
from aeroassist_env.observation import decode_observation
from aeroassist_env.params import Model, nondimensional
from aeroassist_env.rollout import run_batch
from controllers import first_order as fo
from controllers import roots as rt
from controllers import zero_order as zo
from controllers.base import fast_decode

ND = nondimensional(Model())


# ------------------------------------------------- reference: the previous implementation
def _ref_polyval3(coeffs, z):
    f = coeffs[0] + 0.0 * z
    d1 = 0.0 * z
    d2 = 0.0 * z
    for c in coeffs[1:]:
        d2 = d2 * z + 2.0 * d1
        d1 = d1 * z + f
        f = f * z + c
    return f, d1, d2


def _ref_positive_real_roots(coeffs):
    c = np.broadcast_arrays(*(np.asarray(ci, dtype=float).reshape(-1) for ci in coeffs[1:]))
    deg = len(c)
    n = c[0].shape[0]
    sigma = np.zeros(n)
    for k, ck in enumerate(c, start=1):
        sigma = np.maximum(sigma, np.abs(ck) ** (1.0 / k))
    sigma = np.where(sigma > 0, sigma, 1.0)
    a = np.stack([ck / sigma**k for k, ck in enumerate(c, start=1)], axis=-1)
    comp = np.zeros((n, deg, deg))
    comp[:, 0, :] = -a
    comp[:, np.arange(1, deg), np.arange(0, deg - 1)] = 1.0
    ev = np.linalg.eigvals(comp)
    y = ev.real.copy()
    real = np.abs(ev.imag) <= 1e-6 * np.maximum(1.0, np.abs(ev))
    scaled = (1.0,) + tuple(a[:, k, None] for k in range(deg))
    for _ in range(2):
        f, d1, _ = _ref_polyval3(scaled, y)
        step = np.where(np.abs(d1) > 1e-300, f / np.where(d1 == 0, 1.0, d1), 0.0)
        y = np.where(real & (np.abs(step) < 0.1 * np.maximum(np.abs(y), 1e-12)), y - step, y)
    ok = real & (y > 1e-9) & np.isfinite(y)
    z = np.where(ok, y * sigma[:, None], np.nan)
    return np.sort(z, axis=1)


class _RefTracker:
    """RootTracker.step of the previous version (numpy only)."""

    def __init__(self, coeffs, admissible, cost, monitor):
        self.coeffs, self.admissible, self.cost, self.monitor = coeffs, admissible, cost, monitor
        self.zf = np.full(0, np.nan)
        self.sign1 = np.zeros(0)
        self.sign2 = np.zeros(0)
        self.n_solves = 0
        self.n_resolves = 0

    def newton(self, c, ctx, z, sign1, sign2):
        f, d1, d2 = _ref_polyval3(c, z)
        nonzero = d1 != 0.0
        z1 = z - f / np.where(nonzero, d1, 1.0)
        good = nonzero & self.monitor(z, d1, d2, ctx, sign1, sign2)
        good = good & np.isfinite(z1) & (z1 > 0.0)
        return z1, good & self.admissible(np.where(good, z1, 1.0), ctx)

    def step(self, ctx, new):
        n = new.shape[0]
        if self.zf.shape[0] != n:
            self.zf = np.full(n, np.nan)
            self.sign1 = np.zeros(n)
            self.sign2 = np.zeros(n)
        zf = self.zf
        zf[new] = np.nan
        c = self.coeffs(ctx)
        tracked = np.isfinite(zf)
        out = np.full(n, np.nan)
        resolve = np.zeros(n, dtype=bool)
        if tracked.any():
            z1, good = self.newton(c, ctx, np.where(tracked, zf, 1.0), self.sign1, self.sign2)
            good = tracked & good
            out = np.where(good, z1, out)
            resolve = tracked & ~good
        fresh = ~tracked
        solve = fresh | resolve
        if solve.any():
            idx = np.flatnonzero(solve)
            sub = {k: (v[idx] if np.shape(v) == (n,) else v) for k, v in ctx.items()}
            csub = tuple(ci[idx] if np.shape(ci) == (n,) else ci for ci in c)
            roots = _ref_positive_real_roots(csub)
            m = roots.shape[0]
            subx = {k: (v[:, None] if isinstance(v, np.ndarray) else v) for k, v in sub.items()}
            rr = np.where(np.isfinite(roots), roots, 1.0)
            ok = np.isfinite(roots) & np.asarray(self.admissible(rr, subx), dtype=bool)
            cost = np.where(ok, self.cost(rr, subx), np.inf)
            prev = zf[idx][:, None]
            dist = np.where(ok, np.abs(rr - prev), np.inf)
            key = np.where(np.isfinite(prev), dist, cost)
            best = np.argmin(key, axis=1)
            has = ok[np.arange(m), best]
            zsel = np.where(has, rr[np.arange(m), best], np.nan)
            out[idx] = zsel
            _, s1, s2 = _ref_polyval3(csub, np.where(has, zsel, 1.0))
            first = ~np.isfinite(zf[idx])
            self.sign1[idx] = np.where(first, np.sign(s1), self.sign1[idx])
            self.sign2[idx] = np.where(first, np.sign(s2), self.sign2[idx])
            self.n_solves += int(fresh.sum())
            self.n_resolves += int(resolve.sum())
        self.zf = out
        return out


class _RefPolicy:
    """The previous batch predict of ZeroOrderPullUp / ZeroOrderCruise."""

    def __init__(self, task):
        self.task = task
        self.eta_max = Model().vehicle.eta_max
        if task == "pullup":
            self.tracker = _RefTracker(
                lambda c: zo.quartic_coefficients(c["gamma"], c["ddelta"], ND.A2),
                lambda z, c: zo.pullup_exit_climbing(c["gamma"], c["ddelta"], z),
                lambda z, c: zo.pullup_cost(c["gamma"], c["ddelta"], z, ND),
                lambda z, d1, d2, c, s1, s2: np.sign(d1) == s1,
            )
        else:
            self.tracker = _RefTracker(
                lambda c: zo.cubic_coefficients(c["u"], c["gamma"], c["delta"], ND),
                lambda z, c: z > 0.0,
                lambda z, c: zo.cruise_cost(c["u"], c["gamma"], z, ND),
                lambda z, d1, d2, c, s1, s2: (np.sign(d1) == s1) & (np.sign(d2) == s2),
            )

    def command(self, obs, new):
        beta = ND.beta_per_m
        gamma = np.asarray(obs.fpa_rad, dtype=float)
        h = np.asarray(obs.altitude_m, dtype=float)
        if self.task == "pullup":
            delta = np.exp(-beta * h)
            ddelta = np.exp(-beta * np.asarray(obs.target_altitude_m)) - delta
            ctx = {"gamma": gamma, "delta": delta, "ddelta": ddelta}
            zf = self.tracker.step(ctx, new)
            done = zo.pullup_done(gamma, ddelta)
            zf = self.tracker.zf = np.where(done, np.nan, zf)
            return zo.pullup_eta(gamma, ddelta, zf, ND.A2, zo.SWITCH_K, np)
        v = np.maximum(np.asarray(obs.velocity_mps, dtype=float), 1e-3)
        ctx = {
            "u": np.log(v / ND.circular_velocity_mps),
            "gamma": gamma,
            "delta": np.exp(-beta * h),
        }
        zf = self.tracker.step(ctx, new)
        return zo.cruise_eta(gamma, zf, ND.A2, np)

    def predict(self, observation, episode_start):
        decoded = decode_observation(np.asarray(observation, dtype=float))
        new = (decoded.time_s <= 0.0) | np.asarray(episode_start, dtype=bool).reshape(-1)
        eta = np.asarray(self.command(decoded, new), dtype=float).reshape(-1)
        eta = np.where(np.isfinite(eta), eta, 0.0)
        return np.clip(eta / self.eta_max, -1.0, 1.0).astype(np.float32).reshape(-1, 1)


# ------------------------------------------------------------------ closed-loop recording
def _entries(task, n, seed):
    """``n`` entries around the paper's cases (speed and flight-path angle dispersed)."""
    cases = np.array(TABLE1_ENTRIES if task == "pullup" else TABLE2_ENTRIES)
    rng = np.random.default_rng(seed)
    pick = cases[rng.integers(0, len(cases), n)]
    return {
        "entry_altitude_m": pick[:, 0],
        "entry_velocity_mps": pick[:, 1] + rng.normal(0.0, 30.0, n),
        "entry_fpa_rad": pick[:, 2] + rng.normal(0.0, 0.004, n),
    }


@pytest.fixture(scope="module", params=["pullup", "cruise"])
def flight(request):
    """(task, per call: observation, episode_start, action, eta) of a 96-slot batch flight
    (with autoresets: the env keeps flying new episodes until every slot has ended one)."""
    task = request.param
    pol = zo.make_policy(task, None)
    calls = []
    command = pol.command

    def recording_command(obs, new):
        eta = command(obs, new)
        calls[-1].append(np.array(eta, dtype=float, copy=True))
        return eta

    predict = pol.predict

    def recording_predict(obs, state=None, episode_start=None, deterministic=True):
        calls.append([np.array(obs, copy=True), np.array(episode_start, copy=True)])
        action, state = predict(obs, state, episode_start, deterministic)
        calls[-1].insert(2, np.array(action, copy=True))
        return action, state

    pol.command = recording_command
    pol.predict = recording_predict
    kw = {"cruise_stop": "first-upward"} if task == "cruise" else {}
    run_batch(pol, task, 96, _entries(task, 96, seed=3), seed=0, **kw)
    return task, calls, pol


def test_batch_path_bit_identical_to_previous_implementation(flight):
    task, calls, pol = flight
    ref = _RefPolicy(task)
    new = zo.make_policy(task, None)
    for obs, start, action, _ in calls:
        a_ref = ref.predict(obs, start)
        a_new, _ = new.predict(obs, episode_start=start)
        assert np.array_equal(a_new, a_ref)
        assert np.array_equal(a_new, action)
        assert np.array_equal(new.tracker.zf, ref.tracker.zf, equal_nan=True)
    assert np.array_equal(new.tracker.sign1, ref.tracker.sign1)
    assert np.array_equal(new.tracker.sign2, ref.tracker.sign2)
    assert (new.tracker.n_solves, new.tracker.n_resolves) == (
        ref.tracker.n_solves,
        ref.tracker.n_resolves,
    )
    assert new.tracker.n_resolves > 0  # the re-solve path was exercised


def test_batch_path_matches_float_path_per_slot(flight):
    task, calls, _ = flight
    worst = 0.0
    for slot in range(0, 96, 12):
        single = zo.make_policy(task, None)
        for k, (obs, start, _, eta) in enumerate(calls):
            h, v, gamma, h_t, t = fast_decode(obs[slot])
            new = t <= 0.0 or (k == 0 and bool(start[slot]))
            e = single.command_scalar(h, v, gamma, h_t, new)
            worst = max(worst, abs(e - eta[slot]))
            assert e == pytest.approx(eta[slot], rel=0.0, abs=1e-12), (slot, k)
    assert worst < 1e-12


# ------------------------------------------------------------------ kernels, bit for bit
def _random_polynomials(rng, m):
    gamma = rng.normal(0.0, 0.05, m) * rng.choice([1.0, 1e-3, 0.0], m)
    delta = rng.uniform(0.0, 0.2, m)
    delta_f = rng.uniform(0.0, 0.2, m) * rng.choice([1.0, 0.0], m)
    u = rng.normal(0.0, 0.1, m)
    return (
        zo.quartic_coefficients(gamma, delta_f - delta, ND.A2),
        zo.cubic_coefficients(u, gamma, delta, ND),
        (1.0, rng.normal(size=m), rng.normal(size=m)),
        (1.0, rng.normal(size=m), 0.5, 1e-12 * rng.normal(size=m)),
    )


@pytest.mark.parametrize("m", [1, 7, 500])
def test_roots_and_monic_horner_bit_identical_to_reference(m):
    rng = np.random.default_rng(m)
    for _ in range(5):
        for c in _random_polynomials(rng, m):
            got = rt.positive_real_roots(c)
            assert np.array_equal(got, _ref_positive_real_roots(c), equal_nan=True)
            z = np.abs(rng.normal(size=m)) * rng.choice([1.0, 1e-6, 1e3], m)
            ref = _ref_polyval3(c, z)
            for a, b in zip(rt.polyval3_monic(c, z), ref, strict=True):
                assert np.array_equal(a, b)
            f, d1, d2 = rt.polyval3_monic(c, z, second=False)
            assert d2 is None and np.array_equal(f, ref[0]) and np.array_equal(d1, ref[1])


def test_same_sign_is_sign_comparison():
    d = np.array([-2.0, -0.0, 0.0, 3.0, np.nan, np.inf, -np.inf, 1e-300])
    for s in (-1.0, 0.0, 1.0):
        sv = np.full(d.shape, s)
        assert np.array_equal(rt.same_sign(d, sv), np.sign(d) == sv)


def test_decoded_fields_equal_public_decoder():
    rng = np.random.default_rng(0)
    obs32 = rng.uniform(-3.0, 3.0, (50, 5)).astype(np.float32)
    pol = zo.make_policy("pullup", None)
    for obs in (obs32, obs32.astype(np.float64)):
        got = pol.predict(obs)[0]
        ref = _RefPolicy("pullup").predict(obs, np.zeros(50, dtype=bool))
        assert np.array_equal(got, ref)
    bad = obs32.copy()
    bad[3, 1] = np.nan
    with pytest.raises(ValueError, match="non-finite"):
        pol.predict(bad)
    with pytest.raises(ValueError, match="shape"):
        pol.predict(np.zeros((4, 3), dtype=np.float32))


def test_observed_fields_are_declared_per_class():
    """The zero-order laws decode only what they read; subclasses (the first-order laws read
    speed and target too) get every field unless they declare their own."""
    assert zo.ZeroOrderPullUp.observed_fields is not None
    assert zo.ZeroOrderCruise.observed_fields is not None
    assert fo.FirstOrderPullUp.observed_fields is None
    assert fo.FirstOrderCruise.observed_fields is None

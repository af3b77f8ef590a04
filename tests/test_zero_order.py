"""Zero-order laws: polynomials (18)/(29) re-derived with sympy, open-loop solution (14)/(26),
root selection and tracking (Appendix), the (17b) -> (21) switch, fallbacks, batch/single."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest
import sympy as sp
from conftest import TABLE1_ENTRIES, TABLE2_ENTRIES, entry_options
from scipy.integrate import solve_ivp

import aeroassist_env  # noqa: F401
from aeroassist_env.observation import decode_observation, encode_observation
from aeroassist_env.params import Model, nondimensional
from aeroassist_env.registration import ENV_ID
from aeroassist_env.rollout import run_batch, run_episode
from controllers import roots as rt
from controllers import zero_order as zo

ND = nondimensional(Model())
PULLUP_90 = entry_options(TABLE1_ENTRIES[1])
CRUISE_70 = entry_options(TABLE2_ENTRIES[3])


def _monic(coeffs) -> np.ndarray:
    c = np.array([float(x) for x in coeffs])
    return c / c[0]


# ---------------------------------------------------------------- symbolic re-derivations
def _sym_pullup_quartic():
    """(18) from first principles: (9), (11), (12) with lambda_gamma(z_f) = 0, delta(z_f) =
    delta_f and H(0) = 0 (eq. 5, 10); multipliers as ratios to lambda_u."""
    A1, A2, z = sp.symbols("A1 A2 z", positive=True)
    g, dd, p, c, s, t = sp.symbols("gamma Dd p c s t", real=True)
    eta = A2 / (2 * A1) * (p * s + c)  # (11) with lambda_gamma = lambda_delta s + C (12b)
    gam = g + sp.integrate(A2 * eta, (s, 0, t))
    ddelta_z = -sp.integrate(gam, (t, 0, z))
    sol = sp.solve([p * z + c, ddelta_z - dd], [p, c], dict=True)[0]
    eta0 = A2 / (2 * A1) * c
    ham = -A1 * (1 + eta0**2) + c * A2 * eta0 - p * g  # H / lambda_u at z = 0
    num = sp.numer(sp.together(sp.expand(ham.subs(sol))))
    return sp.Poly(sp.expand(num), z), (A1, A2, g, dd)


def _sym_cruise_cubic():
    """(29) from (9), (11), (12), (25) (lambda_u = -1 - 2 eps nu1, lambda_delta = nu1 A2,
    lambda_gamma(z_f) = nu2), gamma(z_f) = 0, H(z_f) = 0 on the eta_f = -1 branch, and (23)."""
    A1, A2, eps, z = sp.symbols("A1 A2 epsilon z", positive=True)
    g, dlt, u, n1, n2, s, t = sp.symbols("gamma delta u nu1 nu2 s t", real=True)
    lam_u = -1 - 2 * eps * n1
    lam_g = n1 * A2 * (s - z) + n2  # (12b) integrated with lambda_gamma(z_f) = nu2
    eta = A2 / (2 * A1) * lam_g / lam_u
    eta_f = eta.subs(s, z)
    gam = g + sp.integrate(A2 * eta, (s, 0, t))
    sol = sp.solve([sp.numer(sp.together(eta_f + 1)), sp.numer(sp.together(gam.subs(t, z)))],
                   [n1, n2], dict=True)[0]  # fmt: skip
    delta_f = dlt - sp.integrate(gam, (t, 0, z))
    u_f = u - A1 * sp.integrate(1 + eta**2, (s, 0, z))
    constraint = (A2 * delta_f - 2 * eps * u_f).subs(sol)  # (23)
    num = sp.numer(sp.together(sp.simplify(constraint)))
    return sp.Poly(sp.expand(num), z), sol, (A1, A2, eps, g, dlt, u, n1, n2, z)


def test_quartic_18_rederived_matches_code():
    poly, (A1, A2, g, dd) = _sym_pullup_quartic()
    assert poly.degree() == 4
    rng = np.random.default_rng(1)
    for _ in range(5):
        gv, ddv = rng.uniform(-0.05, 0.05), rng.uniform(-2e-4, 2e-4)
        subs = {A1: ND.A1, A2: ND.A2, g: gv, dd: ddv}
        derived = _monic([cf.subs(subs) for cf in poly.all_coeffs()])
        code = _monic(zo.quartic_coefficients(gv, ddv, ND.A2))
        scale = np.abs(code).max()
        np.testing.assert_allclose(derived, code, rtol=1e-10, atol=1e-12 * scale)


@pytest.mark.slow
def test_cubic_29_rederived_matches_code_and_print_c1_is_a_misprint():
    poly, sol, (A1, A2, eps, g, dlt, u, n1, n2, z) = _sym_cruise_cubic()
    assert poly.degree() == 3
    rng = np.random.default_rng(2)
    for _ in range(4):
        gv, dv, uv, zv = (
            rng.uniform(-0.06, 0.06),
            rng.uniform(1e-6, 1e-4),
            rng.uniform(0.0, 0.2),
            0.01,
        )
        subs = {A1: ND.A1, A2: ND.A2, eps: ND.epsilon, g: gv, dlt: dv, u: uv}
        derived = _monic([cf.subs(subs) for cf in poly.all_coeffs()])
        code = _monic(zo.cubic_coefficients(uv, gv, dv, ND))
        np.testing.assert_allclose(derived, code, rtol=1e-9, atol=1e-14)
        # The printed C1 (-6 delta / A1) differs from the derivation.
        printed_c1 = (
            -6 * dv / ND.A1 + 12 * ND.epsilon * (uv + 2 * ND.A1 * gv / (3 * ND.A2)) / ND.A2**2
        )
        assert abs(printed_c1 - derived[2]) > 1e-3 * abs(derived[2])
        # nu1, nu2 of the derivation are the printed (27).
        nu1, nu2, _ = zo.cruise_multipliers(gv, zv, ND)
        s2 = {**subs, z: zv}
        assert float(sol[n1].subs(s2)) == pytest.approx(nu1, rel=1e-10)
        assert float(sol[n2].subs(s2)) == pytest.approx(nu2, rel=1e-10)


# ---------------------------------------------------------------- open-loop solution (14), (26)
def _pullup_root(gamma: float, ddelta: float) -> float:
    r = rt.positive_real_roots(
        zo.quartic_coefficients(np.array([gamma]), np.array([ddelta]), ND.A2)
    )[0]
    r = r[np.isfinite(r)]
    return float(r[zo.pullup_exit_climbing(gamma, ddelta, r)].min())


def _cruise_root(u: float, gamma: float, delta: float) -> float:
    c = zo.cubic_coefficients(np.array([u]), np.array([gamma]), np.array([delta]), ND)
    r = rt.positive_real_roots(c)[0]
    r = r[np.isfinite(r)]
    return float(r[np.argmin(zo.cruise_cost(u, gamma, r, ND))])


def _hamiltonian(sol: dict) -> np.ndarray:
    """Zero-order Hamiltonian (10)."""
    eta = sol["eta"]
    return (
        -sol["lambda_u"] * ND.A1 * (1 + eta**2)
        + sol["lambda_gamma"] * ND.A2 * eta
        - sol["lambda_delta"] * sol["gamma"]
    )


@pytest.mark.parametrize("task", ["pullup", "cruise"])
def test_open_loop_solves_zero_order_equations_with_h_zero(task):
    u, gamma, delta = ND.u(8600.0), -0.03, ND.delta(82e3)
    if task == "pullup":
        delta_f = ND.delta(90e3)
        zf = _pullup_root(gamma, delta_f - delta)
        sol_fn = lambda z: zo.pullup_open_loop(z, u, gamma, delta, delta_f, zf, ND)  # noqa: E731
    else:
        zf = _cruise_root(u, gamma, delta)
        sol_fn = lambda z: zo.cruise_open_loop(z, u, gamma, delta, zf, ND)  # noqa: E731

    def rhs(z, x):
        eta = sol_fn(z)["eta"]
        return [-ND.A1 * (1 + eta**2), ND.A2 * eta, -x[1]]  # (9)

    zs = np.linspace(0.0, zf, 9)
    num = solve_ivp(rhs, (0.0, zf), [u, gamma, delta], t_eval=zs, rtol=1e-12, atol=1e-15)
    ana = sol_fn(zs)
    np.testing.assert_allclose(num.y[0], ana["u"], rtol=0, atol=1e-11)
    np.testing.assert_allclose(num.y[1], ana["gamma"], rtol=0, atol=1e-11)
    np.testing.assert_allclose(num.y[2], ana["delta"], rtol=0, atol=1e-13)
    # H = 0 (eq. 5) along the solution, relative to its terms' size A1 |lambda_u|.
    assert np.abs(_hamiltonian(ana)).max() < 1e-9 * ND.A1
    # Costate equation (12b): d lambda_gamma / dz = lambda_delta.
    dz = 1e-3 * zf
    dlam = (sol_fn(zs[1:-1] + dz)["lambda_gamma"] - sol_fn(zs[1:-1] - dz)["lambda_gamma"]) / (
        2 * dz
    )
    np.testing.assert_allclose(dlam, ana["lambda_delta"][1:-1], rtol=1e-7)
    end = sol_fn(zf)
    if task == "pullup":  # (7a)
        assert end["delta"] == pytest.approx(delta_f, rel=1e-9)
        assert abs(end["lambda_gamma"]) < 1e-12
        assert ana["eta"][0] == pytest.approx(zo.pullup_eta_17b(gamma, delta_f - delta, zf, ND.A2))
    else:  # (22a), (23), eta_f = -1
        assert abs(end["gamma"]) < 1e-12
        assert abs(ND.A2 * end["delta"] - 2 * ND.epsilon * end["u"]) < 1e-12
        assert end["eta"] == pytest.approx(-1.0, abs=1e-9)
        assert ana["eta"][0] == pytest.approx(zo.cruise_eta_28(gamma, zf, ND.A2))
        # Predicted cost: u - u_f.
        assert u - end["u"] == pytest.approx(zo.cruise_cost(u, gamma, zf, ND), rel=1e-10)


def test_pullup_cost_matches_open_loop():
    u, gamma, delta, delta_f = 0.05, 0.01, ND.delta(75e3), ND.delta(90e3)
    zf = _pullup_root(gamma, delta_f - delta)
    end = zo.pullup_open_loop(zf, u, gamma, delta, delta_f, zf, ND)
    assert u - end["u"] == pytest.approx(zo.pullup_cost(gamma, delta_f - delta, zf, ND), rel=1e-10)


# ---------------------------------------------------------------- roots (Appendix)
def _random_states(n: int, seed: int):
    rng = np.random.default_rng(seed)
    gamma = rng.uniform(-0.08, 0.08, n)
    delta = ND.delta(rng.uniform(60e3, 110e3, n))
    delta_f = ND.delta(rng.uniform(60e3, 110e3, n))
    u = ND.u(rng.uniform(7000.0, 10000.0, n))
    return u, gamma, delta, delta_f


def _sign_changes(coeffs) -> int:
    signs = [np.sign(c) for c in coeffs if c != 0]
    return sum(1 for a, b in zip(signs, signs[1:], strict=False) if a != b)


@pytest.mark.parametrize("task", ["pullup", "cruise"])
def test_descartes_bound_and_roots_solve_polynomial(task):
    u, gamma, delta, delta_f = _random_states(400, 3)
    if task == "pullup":
        coeffs = zo.quartic_coefficients(gamma, delta_f - delta, ND.A2)
    else:
        coeffs = zo.cubic_coefficients(u, gamma, delta, ND)
    coeffs = [np.broadcast_to(np.asarray(c, dtype=float), gamma.shape) for c in coeffs]
    roots = rt.positive_real_roots(coeffs)
    for k in range(gamma.size):
        ck = [c[k] for c in coeffs]
        rk = roots[k][np.isfinite(roots[k])]
        changes = _sign_changes(ck)
        assert len(rk) <= changes
        assert (changes - len(rk)) % 2 == 0  # Descartes: differs by an even number
        if task == "cruise":
            assert len(rk) >= 1  # C0 < 0 (Appendix)
        for z in rk:
            f, _, _ = rt.polyval3(tuple(ck), z)
            size = sum(abs(c) * z ** (len(ck) - 1 - i) for i, c in enumerate(ck))
            assert abs(f) <= 1e-9 * size
    if task == "pullup":  # (delta_f - delta) gamma > 0 -> exactly one positive root
        one = (delta_f - delta) * gamma > 0
        assert np.all(np.isfinite(roots[one]).sum(axis=1) == 1)


@pytest.mark.parametrize("task", ["pullup", "cruise"])
def test_first_solve_picks_least_cost_admissible_root(task):
    u, gamma, delta, delta_f = _random_states(300, 4)
    if task == "pullup":
        pol = zo.ZeroOrderPullUp("pullup", Model())
        ctx = {"gamma": gamma, "delta": delta, "ddelta": delta_f - delta}
    else:
        pol = zo.ZeroOrderCruise("cruise", Model())
        ctx = {"u": u, "gamma": gamma, "delta": delta}
    zf = pol.tracker.step(ctx, np.ones(gamma.size, dtype=bool))
    roots = rt.positive_real_roots(pol.tracker.coeffs(ctx))
    for k in range(gamma.size):
        ck = {key: v[k] for key, v in ctx.items()}
        rk = roots[k][np.isfinite(roots[k])]
        rk = rk[[bool(pol.tracker.admissible(r, ck)) for r in rk]]
        if rk.size == 0:
            assert np.isnan(zf[k])
            continue
        best = rk[np.argmin([pol.tracker.cost(r, ck) for r in rk])]
        assert zf[k] == pytest.approx(best, rel=1e-12)
    if task == "pullup":  # below the target an exit-climbing root always exists (phi convex)
        assert np.all(np.isfinite(zf[delta_f < delta]))


def test_pullup_entry_double_root_and_sqrt3_command():
    """At delta = delta_f (18) has a double root at 0 and one positive root sqrt(3)|gamma|/A2,
    where (17b) asks for eta = sqrt(3) (NOTES.md item 9), not clipped by eta_max = 3."""
    gamma = -0.02
    roots = rt.positive_real_roots(
        zo.quartic_coefficients(np.array([gamma]), np.array([0.0]), ND.A2)
    )
    rk = roots[0][np.isfinite(roots[0])]
    assert rk.size == 1 and rk[0] == pytest.approx(math.sqrt(3) * abs(gamma) / ND.A2, rel=1e-10)
    env = gym.make("aeroassist_env:AeroassistPullUp-v0")
    obs, _ = env.reset(options=PULLUP_90)
    pol = zo.ZeroOrderPullUp.from_env(env)
    action, _ = pol.predict(obs, episode_start=np.array([True]))
    assert float(action[0]) * pol.eta_max == pytest.approx(math.sqrt(3), rel=1e-5)
    assert pol.eta_max > math.sqrt(3)


# ---------------------------------------------------------------- tracking along a trajectory
class _Recorder:
    def __init__(self, pol):
        self.pol, self.rows = pol, []

    def reset(self):
        self.pol.reset()

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        out = self.pol.predict(obs, state, episode_start, deterministic)
        self.rows.append(
            (np.array(obs, dtype=float), float(self.pol.tracker.zf[0]), float(out[0][0]))
        )
        return out


@pytest.fixture(scope="module")
def pullup_record():
    rec = _Recorder(zo.ZeroOrderPullUp("pullup", Model()))
    ep = run_episode(rec, "pullup", PULLUP_90)
    return rec, ep


def _ctx_pullup(obs):
    d = decode_observation(obs)
    delta = ND.delta(d.altitude_m)
    return float(d.fpa_rad), float(ND.delta(d.target_altitude_m) - delta)


def test_newton_tracking_agrees_with_full_resolve(pullup_record):
    rec, ep = pullup_record
    assert ep.final["reason"] == "exit"
    worst_rel, worst_eta, worst_root_form = 0.0, 0.0, 0.0
    for obs, zf, _ in rec.rows[1:]:
        gamma, dd = _ctx_pullup(obs)
        full = _pullup_root(gamma, dd)
        eta_full = zo.pullup_command(gamma, dd, full, ND.A2)
        worst_eta = max(worst_eta, abs(zo.pullup_command(gamma, dd, zf, ND.A2) - eta_full))
        worst_root_form = max(
            worst_root_form,
            abs(
                zo.pullup_eta_on_root(gamma, zf, ND.A2) - zo.pullup_eta_on_root(gamma, full, ND.A2)
            ),
        )
        if ND.A2 * zf > zo.SWITCH_K * gamma:  # where (17b) is used
            worst_rel = max(worst_rel, abs(zf - full) / full)
    # One Newton step per 1 s call: the error is the square of the per-step drift of z_f
    # (~1 %), so 1e-4 relative mid-flight.  In the last seconds the drift is comparable to z_f
    # itself and the relative error grows (to ~50 % one step before the exit, where the
    # command is 3e-4): it is the absolute command error that matters there.
    # Just above the switch (k = A2 z_f / gamma ~ 0.25-0.5) (17b)'s numerator is a
    # cancellation that amplifies that 1e-4 by ~6/k^2: the command error peaks at ~3.5e-3 there
    # (why the switch to (21) is needed), while the cancellation-free form stays within 3e-4.
    assert worst_rel < 1e-3
    assert worst_eta < 5e-3
    assert worst_root_form < 5e-4
    assert rec.pol.tracker.n_resolves <= 2


def test_paper_f2_monitor_would_false_alarm_on_the_right_root(pullup_record):
    """NOTES.md item 5: F'' changes sign on the tracked (correct) root along the pull-up."""
    rec, _ = pullup_record
    signs = set()
    for obs, zf, _ in rec.rows:
        gamma, dd = _ctx_pullup(obs)
        _, _, d2 = rt.polyval3(zo.quartic_coefficients(gamma, dd, ND.A2), zf)
        signs.add(np.sign(d2))
    assert signs == {-1.0, 1.0}


def test_cruise_tracking_agrees_with_resolve():
    rec = _Recorder(zo.ZeroOrderCruise("cruise", Model()))
    ep = run_episode(rec, "cruise", CRUISE_70, cruise_stop="first-upward")
    assert ep.final["reason"] == "cruise"
    for obs, zf, _ in rec.rows[1:]:
        d = decode_observation(obs)
        u, g, dl = ND.u(d.velocity_mps), float(d.fpa_rad), ND.delta(d.altitude_m)
        roots = rt.positive_real_roots(
            zo.cubic_coefficients(np.array([u]), np.array([g]), np.array([dl]), ND)
        )[0]
        roots = roots[np.isfinite(roots)]
        assert np.min(np.abs(roots - zf)) / zf < 2e-3


# ---------------------------------------------------------------- (17b) -> (21)
def _branch_ddelta(gamma, z):
    """delta_f - delta that makes z an exit-climbing root of (18) (phi(z) = 0)."""
    return -(2 * gamma * z + z * np.sqrt(gamma**2 + ND.A2**2 * z**2)) / 3.0


def test_limit_21_agrees_with_17b_as_zf_to_0():
    gamma = 0.012
    prev = np.inf
    for z in (1e-3, 1e-4, 1e-5, 1e-6):
        dd = _branch_ddelta(gamma, z)
        f, _, _ = rt.polyval3(zo.quartic_coefficients(gamma, dd, ND.A2), z)
        assert abs(f) < 1e-12 * z**4 + 1e-30  # z is a root of (18)
        e17 = zo.pullup_eta_17b(gamma, dd, z, ND.A2)
        e21 = zo.pullup_eta_21(gamma, z, ND.A2)
        rel = abs(e17 - e21) / e17
        k = ND.A2 * z / gamma
        assert rel == pytest.approx(k * k / 4, rel=0.05, abs=1e-7)  # (sqrt(1+k^2)-1)/k vs k/2
        assert rel < prev
        prev = rel
        assert zo.pullup_eta_on_root(gamma, z, ND.A2) == pytest.approx(e17, rel=1e-6)


def test_switch_discontinuity_small_in_closed_loop(pullup_record):
    rec, ep = pullup_record
    switched = []
    for obs, zf, _ in rec.rows:
        gamma, dd = _ctx_pullup(obs)
        near = gamma > 0 and ND.A2 * zf < zo.SWITCH_K * gamma
        switched.append((near, gamma, dd, zf))
    k = next(i for i, row in enumerate(switched) if row[0])
    _, gamma, dd, zf = switched[k]
    jump = abs(zo.pullup_eta_17b(gamma, dd, zf, ND.A2) - zo.pullup_eta_21(gamma, zf, ND.A2))
    eta = zo.pullup_eta_17b(gamma, dd, zf, ND.A2)
    assert jump < 0.005 and jump / eta < 0.03
    assert all(row[0] for row in switched[k:])  # switches once, never back
    assert np.all(np.isfinite(ep.eta))


def test_21_singularity_at_gamma_zero_avoided():
    pol = zo.ZeroOrderPullUp("pullup", Model())
    # gamma = 0 exactly, below the target, tiny z_f: (21) would divide by 0.
    for h in (89.999e3, 89.9e3, 85e3):
        obs = encode_observation(h, 8000.0, 0.0, 90e3, 10.0)
        eta = float(pol.predict(obs, episode_start=np.array([True]))[0][0]) * pol.eta_max
        assert np.isfinite(eta) and 0 < eta <= pol.eta_max
    assert zo.pullup_command(0.0, -1e-9, 1e-6, ND.A2) == pytest.approx(
        zo.pullup_eta_17b(0.0, -1e-9, 1e-6, ND.A2)
    )


# ---------------------------------------------------------------- fallbacks, bad input
def test_bad_states_give_defined_commands():
    pol = zo.ZeroOrderPullUp("pullup", Model())
    cases = [
        (95e3, 8000.0, 0.02, 90e3, 1.0, 0.0),  # above the exit altitude and climbing: done
        (90e3, 8000.0, 0.0, 90e3, 1.0, 0.0),  # at the exit altitude, gamma = 0: done
        (90e3, 8000.0, -0.0, 90e3, 1.0, 0.0),
        (95e3, 8000.0, -0.001, 90e3, 1.0, None),  # above and descending slowly
        (60e3, 8000.0, -0.3, 90e3, 1.0, None),  # steep dive far below
    ]
    for h, v, g, ht, t, expect in cases:
        obs = encode_observation(h, v, g, ht, t)
        eta = float(pol.predict(obs, episode_start=np.array([True]))[0][0]) * pol.eta_max
        assert np.isfinite(eta)
        if expect is not None:
            assert eta == expect
    batch = np.stack([encode_observation(*c[:5]) for c in cases])
    act, _ = pol.predict(batch, episode_start=np.ones(len(cases), dtype=bool))
    assert act.shape == (len(cases), 1) and np.all(np.isfinite(act))
    cru = zo.ZeroOrderCruise("cruise", Model())
    for h, v, g in (
        (70e3, 9000.0, 0.0),
        (120e3, 9000.0, 0.0),
        (60e3, 7000.0, 0.05),
        (80e3, 0.0, -0.02),
    ):
        obs = encode_observation(h, v, g, 70e3, 1.0)
        a, _ = cru.predict(obs, episode_start=np.array([True]))
        assert np.isfinite(a).all()
    with pytest.raises(ValueError, match="task"):
        zo.ZeroOrderPullUp("cruise", Model())
    with pytest.raises(ValueError, match="switch_k"):
        zo.ZeroOrderPullUp("pullup", Model(), switch_k=-1.0)
    with pytest.raises(ValueError, match="observation"):
        pol.predict(np.full(5, np.nan, dtype=np.float32))


def test_fast_decode_matches_public_decoder():
    obs = encode_observation(87654.3, 8123.4, -0.0321, 90e3, 12.0)
    d = decode_observation(obs)
    fast = zo.fast_decode(obs)
    for a, b in zip(fast, d, strict=True):
        assert a == pytest.approx(float(b), rel=1e-12, abs=1e-9)


@pytest.mark.parametrize("task", ["pullup", "cruise"])
def test_batch_equals_single_and_slots_reset_independently(task):
    cases = {
        "pullup": TABLE1_ENTRIES,
        "cruise": TABLE2_ENTRIES,
    }[task]
    opts = {
        k: np.array([c[i] for c in cases])
        for i, k in enumerate(("entry_altitude_m", "entry_velocity_mps", "entry_fpa_rad"))
    }
    pol = zo.make_policy(task, None)
    kw = {"cruise_stop": "first-upward"} if task == "cruise" else {}
    batch = run_batch(pol, task, len(cases), opts, seed=0, **kw)
    for k, (h, v, g) in enumerate(cases):
        opt = {"entry_altitude_m": h, "entry_velocity_mps": v, "entry_fpa_rad": g}
        single = run_episode(zo.make_policy(task, None), task, opt, **kw)
        assert batch["velocity_loss_mps"][k] == pytest.approx(
            single.final["velocity_loss_mps"], abs=1e-3
        )
    # Slot reset: re-starting slot 1 only re-solves slot 1.
    env = gym.make_vec(ENV_ID[task], num_envs=2, vectorization_mode="vector_entry_point")
    obs, _ = env.reset(seed=0, options={k: v[:2] for k, v in opts.items()})
    pol = zo.make_policy(task, None)
    pol.predict(obs, episode_start=np.array([True, True]))
    n0 = pol.tracker.n_solves
    obs2 = obs.copy()
    obs2[:, 4] = 0.01
    pol.predict(obs2, episode_start=np.array([False, True]))
    assert pol.tracker.n_solves == n0 + 1


def test_three_positive_roots_picks_smallest_exit_climbing_root():
    """NOTES.md item 5: climbing below the target, (18) can have three positive roots; the one
    continuous with the past (and the only exit-climbing one) is the smallest."""
    gamma, z_true = 0.01, 2e-4
    dd = float(_branch_ddelta(gamma, z_true))
    roots = rt.positive_real_roots(
        zo.quartic_coefficients(np.array([gamma]), np.array([dd]), ND.A2)
    )[0]
    roots = roots[np.isfinite(roots)]
    assert roots.size == 3
    ok = zo.pullup_exit_climbing(gamma, dd, roots)
    assert ok.tolist() == [True, False, False]
    assert roots[0] == pytest.approx(z_true, rel=1e-9)
    pol = zo.ZeroOrderPullUp("pullup", Model())
    zf = pol.tracker.step(
        {"gamma": np.array([gamma]), "delta": np.array([1e-5]), "ddelta": np.array([dd])},
        np.array([True]),
    )
    assert zf[0] == pytest.approx(z_true, rel=1e-9)

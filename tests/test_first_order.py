"""First-order laws: lambda_1 = dP1/dx by finite differences, P1 (35) against an independent
adaptive quadrature along the printed open-loop solution, quadrature convergence, the
non-singular form of (30), the one kernel on floats and on arrays, the perturbation term g(x)
of (2), single vs batch path on trajectory and random observations."""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import TABLE1_ENTRIES, TABLE2_ENTRIES
from scipy.integrate import quad

from aeroassist_env.dynamics import eom
from aeroassist_env.observation import decode_observation, encode_observation
from aeroassist_env.params import Model, nondimensional
from aeroassist_env.rollout import run_batch, run_episode
from controllers import first_order as fo
from controllers import roots as rt
from controllers import zero_order as zo

ND = nondimensional(Model())
NODES_REF = fo.gauss_legendre_unit(64)

# (u, gamma, delta, delta_f) pull-up states: entry, descending, bottom, climbing, near exit.
PULLUP_STATES = [
    (ND.u(8200.0), -0.02, ND.delta(90e3), ND.delta(90e3)),
    (ND.u(8150.0), -0.01, ND.delta(85e3), ND.delta(90e3)),
    (ND.u(8150.0), -0.02, ND.delta(95e3), ND.delta(100e3)),
    (ND.u(8100.0), 0.01, ND.delta(80e3), ND.delta(90e3)),
    (ND.u(8100.0), 0.015, ND.delta(88e3), ND.delta(90e3)),
    (ND.u(8100.0), 0.0, ND.delta(75e3), ND.delta(70e3 + 10e3)),
]
# (u, gamma, delta) cruise states.
CRUISE_STATES = [
    (ND.u(9000.0), -0.054, ND.delta(90e3)),
    (ND.u(9000.0), -0.035, ND.delta(70e3)),
    (ND.u(8900.0), -0.02, ND.delta(75e3)),
    (ND.u(8850.0), -0.005, ND.delta(72e3)),
]


def _arr(x):
    return np.array([x], dtype=float)


def _pullup_zf(gamma, ddelta):
    r = rt.positive_real_roots(zo.quartic_coefficients(_arr(gamma), _arr(ddelta), ND.A2))[0]
    r = r[np.isfinite(r)]
    return float(r[zo.pullup_exit_climbing(gamma, ddelta, r)].min())


def _cruise_zf(u, gamma, delta):
    r = rt.positive_real_roots(zo.cubic_coefficients(_arr(u), _arr(gamma), _arr(delta), ND))[0]
    r = r[np.isfinite(r)]
    return float(r[np.argmin(zo.cruise_cost(u, gamma, r, ND))])


def _pullup(u, gamma, delta, delta_f, nodes=NODES_REF):
    """P1 and lambda_1 with z_f re-solved from (18) at this state (so P1 is a state function)."""
    zf = _pullup_zf(gamma, delta_f - delta)
    return fo.pullup_first_order(
        _arr(u), _arr(gamma), _arr(delta_f - delta), _arr(delta), _arr(zf), ND, nodes
    )


def _cruise(u, gamma, delta, nodes=NODES_REF):
    zf = _cruise_zf(u, gamma, delta)
    return fo.cruise_first_order(_arr(u), _arr(gamma), _arr(delta), _arr(zf), ND, nodes)


# ---------------------------------------------------------------- lambda_1 = dP1/dx (36)
@pytest.mark.parametrize("state", PULLUP_STATES)
def test_pullup_lambda1_matches_finite_differences(state):
    u, g, d, df = state
    res = _pullup(u, g, d, df)
    assert res["ok"][0]
    for key, idx, step in (("lambda1_u", 0, 1e-6), ("lambda1_gamma", 1, 1e-7)):
        xp, xm = [u, g], [u, g]
        xp[idx] += step
        xm[idx] -= step
        fd = (_pullup(*xp, d, df)["P1"][0] - _pullup(*xm, d, df)["P1"][0]) / (2 * step)
        assert res[key][0] == pytest.approx(fd, rel=2e-6, abs=1e-6 * abs(res["P1"][0]) + 1e-9)


@pytest.mark.parametrize("state", CRUISE_STATES)
def test_cruise_lambda1_matches_finite_differences(state):
    u, g, d = state
    res = _cruise(u, g, d)
    assert res["ok"][0]
    for key, idx, step in (("lambda1_u", 0, 1e-6), ("lambda1_gamma", 1, 1e-7)):
        xp, xm = [u, g], [u, g]
        xp[idx] += step
        xm[idx] -= step
        fd = (_cruise(*xp, d)["P1"][0] - _cruise(*xm, d)["P1"][0]) / (2 * step)
        assert res[key][0] == pytest.approx(fd, rel=2e-6, abs=1e-9)


# ---------------------------------------------------------------- P1 (35) independently
def _r1(sol):
    """Integrand of (35) from an open-loop solution dict (e^{-2u}, NOTES.md item 1)."""
    e = np.exp(-2 * sol["u"])
    return (-sol["lambda_u"] * sol["gamma"] * e + sol["lambda_gamma"] * (1 - e)) / sol["delta"]


@pytest.mark.parametrize("k", range(4))
def test_p1_against_adaptive_quadrature_of_printed_open_loop(k):
    u, g, d, df = PULLUP_STATES[k]
    zf = _pullup_zf(g, df - d)
    ref, _ = quad(lambda z: _r1(zo.pullup_open_loop(z, u, g, d, df, zf, ND)), 0, zf,
                  epsabs=0, epsrel=1e-12, limit=200)  # fmt: skip
    assert _pullup(u, g, d, df)["P1"][0] == pytest.approx(ref, rel=1e-9)
    u, g, d = CRUISE_STATES[k]
    zf = _cruise_zf(u, g, d)
    ref, _ = quad(lambda z: _r1(zo.cruise_open_loop(z, u, g, d, zf, ND)), 0, zf,
                  epsabs=0, epsrel=1e-12, limit=200)  # fmt: skip
    assert _cruise(u, g, d)["P1"][0] == pytest.approx(ref, rel=1e-9)


def _trajectory_states(task):
    """States met in closed loop on the paper cases (every 10th step)."""
    opts = {
        "pullup": TABLE1_ENTRIES,
        "cruise": [TABLE2_ENTRIES[i] for i in (0, 1, 3)],  # 100, 90, 70 km
    }[task]
    out = []
    for h, v, g in opts:
        kw = {"cruise_stop": "first-upward"} if task == "cruise" else {}
        opt = {"entry_altitude_m": h, "entry_velocity_mps": v, "entry_fpa_rad": g}
        ep = run_episode(zo.make_policy(task, None), task, opt, **kw)
        for j in range(0, len(ep.time_s) - 2, 10):
            out.append(
                (ND.u(ep.velocity_mps[j]), ep.fpa_rad[j], ND.delta(ep.altitude_m[j]), ND.delta(h))
            )
    return out


@pytest.mark.parametrize("task", ["pullup", "cruise"])
def test_quadrature_converged_at_default_node_count(task):
    """The convergence study behind N_NODES (``python -m eval.reproduce`` prints it): on
    states of the paper trajectories lambda_1 with N_NODES = 16 is within 1e-4 of the 64-node
    value (measured 2.5e-5 cruise, 5e-9 pull-up; 12 nodes give 1e-3 and 9e-7)."""
    nodes = fo.gauss_legendre_unit(fo.N_NODES)
    worst = 0.0
    for u, g, d, df in _trajectory_states(task):
        if task == "pullup":
            if df <= d and g >= 0:
                continue
            a, b = _pullup(u, g, d, df, nodes), _pullup(u, g, d, df)
        else:
            a, b = _cruise(u, g, d, nodes), _cruise(u, g, d)
        for key in ("lambda1_u", "lambda1_gamma"):
            scale = abs(b["lambda1_u"][0]) + abs(b["lambda1_gamma"][0])
            worst = max(worst, abs(a[key][0] - b[key][0]) / scale)
    assert worst < (1e-7 if task == "pullup" else 1e-4)


# ---------------------------------------------------------------- (30) and kernels
def test_eta1_nonsingular_equals_printed_30_and_is_finite_at_lambda0gamma_zero():
    rng = np.random.default_rng(5)
    lam0u = -1.0 - 0.1 * rng.random(20)
    eta0 = rng.uniform(-2, 2, 20)
    l1u, l1g = rng.normal(size=20), rng.normal(size=20)
    lam0g = 2 * ND.A1 / ND.A2 * lam0u * eta0  # (11)
    printed = eta0 * (l1g / lam0g - l1u / lam0u)  # (30)
    np.testing.assert_allclose(fo.eta1_nonsingular(eta0, l1u, l1g, lam0u, ND), printed, rtol=1e-10)
    at_end = fo.eta1_nonsingular(0.0, 1.0, 2.0, -1.0, ND)  # eta0 = lambda_0gamma = 0 at the exit
    assert at_end == pytest.approx(-ND.A2 * 2.0 / (2 * ND.A1))


def test_float_and_array_evaluations_of_the_one_kernel_agree():
    """pullup_/cruise_first_order with xp=floats (the single-observation path: a loop over the
    nodes) and xp=numpy (the batch path: all nodes at once) are one function: equal to rounding."""
    nodes = fo.gauss_legendre_unit(fo.N_NODES)
    nl = (tuple(nodes[0].tolist()), tuple(nodes[1].tolist()))
    for u, g, d, df in PULLUP_STATES:
        zf = _pullup_zf(g, df - d)
        batch = fo.pullup_first_order(_arr(u), _arr(g), _arr(df - d), _arr(d), _arr(zf), ND, nodes)
        one = fo.pullup_first_order(u, g, df - d, d, zf, ND, nl, zo.floats)
        assert bool(one["ok"]) and bool(batch["ok"][0])
        for k in ("P1", "lambda1_u", "lambda1_gamma", "lambda0_u", "eta0"):
            assert isinstance(one[k], float)
            assert one[k] == pytest.approx(batch[k][0], rel=1e-13, abs=1e-15)
    for u, g, d in CRUISE_STATES:
        zf = _cruise_zf(u, g, d)
        batch = fo.cruise_first_order(_arr(u), _arr(g), _arr(d), _arr(zf), ND, nodes)
        one = fo.cruise_first_order(u, g, d, zf, ND, nl, zo.floats)
        assert bool(one["ok"]) and bool(batch["ok"][0])
        for k in ("P1", "lambda1_u", "lambda1_gamma", "lambda0_u", "eta0"):
            assert one[k] == pytest.approx(batch[k][0], rel=1e-13, abs=1e-15)


# ---------------------------------------------------------------- model assumptions
def test_perturbation_term_uses_exp_minus_2u_and_small_eps_is_not_small_high_up():
    """NOTES.md items 1 and 6.  From eom (1): (dgamma/dt)/(dz/dt) - A2 eta is the eps-term of
    (2c); it matches eps (1 - e^{-2u}) / delta to O(h/R_e), not the OCR's eps (1 - eps^{-2u})."""
    model = Model()
    for h in (70e3, 100e3):
        # r ~ R_e in (2c) makes an O(h/R_e) error, amplified by 1/(1 - e^{-2u}) (~4 % at 9 km/s)
        v, gamma = 9000.0, 1e-4
        d, u = ND.delta(h), ND.u(v)
        _, dv, dg, _ = eom((0.0, v, gamma, h), 0.0, model, math)
        dz_dt = ND.beta_per_m * d * v * math.sin(gamma) / gamma
        term = dg / dz_dt
        assert term == pytest.approx(ND.epsilon * (1 - math.exp(-2 * u)) / d, rel=0.06)
        ocr = ND.epsilon * (1 - ND.epsilon ** (-2 * u)) / d
        assert abs(ocr - term) > abs(term)
        du_dz = (dv / v) / dz_dt + ND.A1  # minus the aerodynamic part of (2b) at eta = 0
        assert du_dz == pytest.approx(-ND.epsilon * gamma * math.exp(-2 * u) / d, rel=0.05)
    ratio = {
        h: ND.epsilon * (1 - math.exp(-2 * ND.u(8200.0))) / ND.delta(h) / ND.A2
        for h in (70e3, 90e3, 100e3)
    }
    assert ratio[100e3] > 10 and 3 < ratio[90e3] < 10 and ratio[70e3] < 0.5


# ---------------------------------------------------------------- policies
@pytest.mark.parametrize("task", ["pullup", "cruise"])
def test_first_order_batch_equals_single(task):
    cases = {
        "pullup": TABLE1_ENTRIES[1:3],  # 90, 80 km
        "cruise": [TABLE2_ENTRIES[i] for i in (1, 3)],  # 90, 70 km
    }[task]
    keys = ("entry_altitude_m", "entry_velocity_mps", "entry_fpa_rad")
    opts = {k: np.array([c[i] for c in cases]) for i, k in enumerate(keys)}
    kw = {"cruise_stop": "first-upward"} if task == "cruise" else {}
    batch = run_batch(fo.make_policy(task, None), task, len(cases), opts, seed=0, **kw)
    for k, c in enumerate(cases):
        single = run_episode(
            fo.make_policy(task, None), task, dict(zip(keys, c, strict=True)), **kw
        )
        assert batch["velocity_loss_mps"][k] == pytest.approx(
            single.final["velocity_loss_mps"], abs=1e-3
        )


def test_first_order_bad_states_defined():
    pu = fo.FirstOrderPullUp("pullup", Model())
    cr = fo.FirstOrderCruise("cruise", Model())
    states = [
        (95e3, 8000.0, 0.02, 90e3),
        (90e3, 8000.0, 0.0, 90e3),
        (60e3, 8000.0, -0.3, 90e3),
        (89.9e3, 8000.0, 0.0, 90e3),
        (120e3, 9000.0, 0.0, 70e3),
        (80e3, 0.0, -0.02, 70e3),
    ]
    obs = np.stack([encode_observation(h, v, g, ht, 1.0) for h, v, g, ht in states])
    for pol in (pu, cr):
        a, _ = pol.predict(obs, episode_start=np.ones(len(states), dtype=bool))
        assert np.all(np.isfinite(a))
        for o in obs:
            a1, _ = pol.predict(o, episode_start=np.array([True]))
            assert np.all(np.isfinite(a1))
    with pytest.raises(ValueError, match="n_nodes"):
        fo.FirstOrderPullUp("pullup", Model(), n_nodes=0)
    with pytest.raises(ValueError, match="task"):
        fo.make_policy("orbit", None)


def _single_and_batch_etas(pol_single, pol_batch, obs, new):
    """eta of the single-observation path (floats) and of the batch path (1-row batches)."""
    single, batch = [], []
    for o, s in zip(obs, new, strict=True):
        h, v, g, ht, t = zo.fast_decode(o)
        single.append(pol_single.command_scalar(h, v, g, ht, bool(s) or t <= 0.0))
        d = decode_observation(o[None].astype(float))
        batch.append(pol_batch.command(d, np.array([s]) | (d.time_s <= 0.0))[0])
    return np.array(single), np.array(batch)


def _law_observations(task, rng):
    """Closed-loop observations of the first-order law from the paper entries (each starting
    an episode), then random in-domain states, half of them starting an episode."""
    rows, new = [], []
    kw = {"cruise_stop": "first-upward"} if task == "cruise" else {}
    entries = TABLE1_ENTRIES if task == "pullup" else TABLE2_ENTRIES
    keys = ("entry_altitude_m", "entry_velocity_mps", "entry_fpa_rad")
    for e in entries:
        ep = run_episode(fo.make_policy(task, None), task, dict(zip(keys, e, strict=True)), **kw)
        ht = e[0] if task == "pullup" else 70e3
        for k, (t, h, v, g) in enumerate(
            zip(ep.time_s[:-1], ep.altitude_m, ep.velocity_mps, ep.fpa_rad, strict=False)
        ):
            rows.append(encode_observation(h, v, g, ht, t))
            new.append(k == 0)
    n = 300
    hs, vs = rng.uniform(55e3, 110e3, n), rng.uniform(6500.0, 9800.0, n)
    gs, ts = rng.uniform(-0.08, 0.08, n), rng.uniform(1.0, 400.0, n)
    hts = rng.uniform(70e3, 100e3, n) if task == "pullup" else np.full(n, 70e3)
    for h, v, g, ht, t in zip(hs, vs, gs, hts, ts, strict=True):
        rows.append(encode_observation(h, v, g, ht, t))
        new.append(rng.random() < 0.5)
    return np.stack(rows), np.array(new)


@pytest.mark.slow
@pytest.mark.parametrize("task", ["pullup", "cruise"])
@pytest.mark.parametrize("law", [zo, fo])
def test_single_path_equals_batch_path_on_trajectory_and_random_states(task, law):
    """Both paths evaluate the same xp-generic functions: equal to rounding (~1e-12) on the
    laws' own trajectories and on random in-domain states, tracked or starting an episode."""
    obs, new = _law_observations(task, np.random.default_rng(5))
    single, batch = _single_and_batch_etas(
        law.make_policy(task, None), law.make_policy(task, None), obs, new
    )
    assert np.all(np.isfinite(single))
    np.testing.assert_allclose(single, batch, rtol=1e-12, atol=1e-12)

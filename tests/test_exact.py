"""Exact optimum: direct (collocation) vs indirect (Pontryagin BVP), necessary conditions,
replay consistency in the env, failure reporting, and the policy interface."""

from __future__ import annotations

import math
import time

import gymnasium as gym
import numpy as np
import pytest
from conftest import TABLE1_ENTRIES, TABLE2_ENTRIES, entry_options

from aeroassist_env.dynamics import rk4_step
from aeroassist_env.params import Model, Vehicle
from aeroassist_env.registration import ENV_ID
from aeroassist_env.rollout import run_episode
from aeroassist_env.tasks import REASON_CODE, EnvConfig, score_terminal
from controllers import zero_order
from controllers.exact import (
    ExactPolicy,
    RecedingHorizonExactPolicy,
    Scaling,
    SolverOptions,
    make_policy,
    solve_exact,
)
from controllers.indirect import hamiltonian_functions, solve_indirect

PULLUP_90 = ("pullup", *TABLE1_ENTRIES[1])
PULLUP_70 = ("pullup", *TABLE1_ENTRIES[3])
CRUISE_70 = ("cruise", *TABLE2_ENTRIES[3])
CRUISE_100 = TABLE2_ENTRIES[0]


@pytest.fixture(scope="module")
def pullup_90():
    return solve_exact(*PULLUP_90)


@pytest.fixture(scope="module")
def cruise_70():
    return solve_exact(*CRUISE_70)


def _score_cruise_end(sol):
    """The env's terminal scoring (22b) of an NLP's final state (entry V = 9000 m/s)."""
    final = tuple(np.array([x]) for x in (0.0, *sol.states[-1]))
    return score_terminal(
        final,
        np.array([-1.0]),
        np.array([REASON_CODE["cruise"]]),
        EnvConfig(task="cruise"),
        np.array([9000.0]),
        np.array([np.nan]),
    )


def test_paper_90km_pullup_is_48(pullup_90):
    """Paper: the exact optimum of the 90 km pull-up loses 48 m/s (NOTES.md item 3)."""
    sol = pullup_90
    assert sol.success, sol.message
    assert abs(sol.velocity_loss_mps - 48.0) < 1.0
    # Not the trivial t_f = 0 solution (NOTES.md item 8): a real dip and climb back out.
    assert sol.t_f_s > 100.0
    assert sol.min_altitude_m < 85e3
    assert abs(sol.states[-1, 2] - 90e3) < 1e-3 and sol.states[-1, 1] > 0.0


@pytest.mark.parametrize("case", [PULLUP_90, CRUISE_70, PULLUP_70])
def test_direct_and_indirect_agree(case):
    """The BVP of the minimum principle, started from a deliberately coarse direct solution
    (N = 10, so the start is not already the answer), converges to the direct optimum on the
    fine mesh within 0.2 m/s (the issue's bound; in practice ~1e-4 m/s)."""
    fine = solve_exact(*case)
    coarse = solve_exact(*case, n_intervals=10)
    assert fine.success and coarse.success
    ind = solve_indirect(coarse)
    assert ind.success, ind.message
    assert abs(ind.velocity_loss_mps - fine.velocity_loss_mps) < 0.2
    assert abs(ind.t_f_s - fine.t_f_s) < 1.0
    assert ind.hamiltonian_max_abs < 1e-5  # H = 0 (eq. 5) along the BVP solution
    # The BVP's eta(t) (from H_eta = 0 alone) matches the NLP's control.
    eta_direct = fine.eta_at(ind.t_s * fine.t_f_s / ind.t_f_s)
    assert np.max(np.abs(ind.eta - eta_direct)) < 0.02


def test_indirect_with_active_control_bound():
    """With eta_max = 2 the cruise optimum rides the bound; direct and indirect still agree."""
    model = Model(vehicle=Vehicle(eta_max=2.0))
    sol = solve_exact("cruise", *CRUISE_100, model=model)
    assert sol.success, sol.message
    on_bound = np.abs(sol.eta) > 2.0 - 1e-6
    assert on_bound.sum() >= 3
    ind = solve_indirect(sol, model=model)
    assert ind.success, ind.message
    assert abs(ind.velocity_loss_mps - sol.velocity_loss_mps) < 0.2


def _conditions(sol, model):
    fns = hamiltonian_functions(model)
    h, v, _ = sol.entry
    sc = Scaling(v, h)
    xs = sc.to_scaled(*sol.states_mid.T).T
    big_t = sol.t_f_s / 100.0
    args = (xs, sol.costates.T, sol.eta_mid[None, :], big_t, sc.offset)
    ham = np.asarray(fns["H"](*args)).ravel()
    h_eta = np.asarray(fns["H_eta"](*args)).ravel()
    # Scale of H: the size of its individual terms |lambda_i f_i|.
    rhs = np.asarray(fns["F"](np.vstack([xs, sol.costates.T]), big_t, sc.offset))[:3]
    scale = np.max(np.abs(sol.costates.T * rhs))
    return ham, h_eta, scale


@pytest.mark.parametrize("which", ["pullup_90", "cruise_70"])
def test_necessary_conditions_on_direct_solution(which, request):
    """First-order conditions from the NLP's own multipliers: H ~ 0 along the trajectory (free
    final time, eq. 5) and H_eta = 0 where eta is off its bounds (eq. 6); the pull-up
    transversality lambda_v(t_f) = -1, lambda_g(t_f) = 0 (eq. 7a)."""
    sol = request.getfixturevalue(which)
    ham, h_eta, scale = _conditions(sol, Model())
    assert np.max(np.abs(ham)) < 1e-3 * scale
    free = np.abs(sol.eta_mid) < Model().vehicle.eta_max - 1e-6
    assert free.all()
    assert np.max(np.abs(h_eta[free])) < 1e-6 * scale
    if sol.task == "pullup":
        assert abs(sol.costates[-1, 0] + 1.0) < 0.01
        assert abs(sol.costates[-1, 1]) < 0.01


def test_bound_side_of_minimum_principle():
    """Where eta sits on +eta_max (-eta_max), H must decrease (increase) towards the bound."""
    model = Model(vehicle=Vehicle(eta_max=2.0))
    sol = solve_exact("cruise", *CRUISE_100, model=model)
    _, h_eta, scale = _conditions(sol, model)
    upper = sol.eta_mid > 2.0 - 1e-6
    lower = sol.eta_mid < -2.0 + 1e-6
    assert upper.any() or lower.any()
    assert np.all(h_eta[upper] <= 1e-6 * scale)
    assert np.all(h_eta[lower] >= -1e-6 * scale)


def test_mesh_convergence():
    """Hermite-Simpson converges fast: N = 20 and N = 120 agree to 0.01 m/s."""
    a = solve_exact(*PULLUP_90, n_intervals=20)
    b = solve_exact(*PULLUP_90, n_intervals=120)
    assert abs(a.velocity_loss_mps - b.velocity_loss_mps) < 0.01


def test_replay_in_env_reproduces_optimum(pullup_90):
    """ExactPolicy in the env (RK4, 1 s hold, event location) reproduces the optimizer's loss."""
    env = gym.make(ENV_ID["pullup"])
    policy = make_policy("pullup", env)
    ep = run_episode(
        policy,
        "pullup",
        entry_options(TABLE1_ENTRIES[1]),
        env=env,
    )
    assert ep.final["reason"] == "exit"
    assert abs(ep.final["velocity_loss_mps"] - pullup_90.velocity_loss_mps) < 0.5
    diag = policy.diagnostics()
    assert diag["success"] and diag["planned_velocity_loss_mps"] == pytest.approx(
        pullup_90.velocity_loss_mps, abs=1e-3
    )
    assert abs(ep.final["maneuver_time_s"] - pullup_90.t_f_s) < 1.0


def test_replay_cruise_in_env_reaches_cruise_point(cruise_70):
    """The cruise optimum flown in the env (RK4, 1 s hold, event location) dives, climbs back and
    ends at the cruise point (the 'apex' stopping rule) with the optimizer's loss."""
    env = gym.make(ENV_ID["cruise"])
    options = entry_options(TABLE2_ENTRIES[3])
    ep = run_episode(make_policy("cruise", env), "cruise", options, env=env)
    assert ep.final["reason"] == "cruise" and ep.final["success"]
    assert abs(ep.final["velocity_loss_mps"] - cruise_70.velocity_loss_mps) < 0.5
    assert abs(ep.final["maneuver_time_s"] - cruise_70.t_f_s) < 1.0
    # The optimum of the env's task uses the altitude tolerance (5 m inside it).
    err = ep.final["residuals"]["cruise_altitude_error_m"]
    assert abs(err) <= EnvConfig().cruise_altitude_tol_m
    assert abs(err - cruise_70.cruise_altitude_error_m) < 5.0
    assert ep.fpa_rad.min() < -0.01  # it did dive below before reaching the cruise point
    # The NLP's terminal state, scored by the env's own definitions (22b): the altitude error
    # the NLP reports, inside the tolerance, and success.
    scored = _score_cruise_end(cruise_70)
    assert scored["cruise_altitude_error_m"][0] == pytest.approx(
        cruise_70.cruise_altitude_error_m, abs=0.1
    )
    assert scored["success"][0]


def test_strict_cruise_condition_option_is_the_papers_problem(cruise_70):
    """cruise_altitude_tol_m = 0 solves (7c) exactly; the env task's tolerance can only help."""
    strict = solve_exact(*CRUISE_70, options=SolverOptions(cruise_altitude_tol_m=0.0))
    assert strict.success, strict.message
    assert abs(strict.cruise_altitude_error_m) < 1e-3
    scored = _score_cruise_end(strict)
    assert abs(scored["cruise_condition_residual"][0]) < 1e-6
    assert cruise_70.velocity_loss_mps < strict.velocity_loss_mps
    assert abs(solve_indirect(strict, Model()).velocity_loss_mps - strict.velocity_loss_mps) < 0.2


def test_any_feasible_control_loses_more(pullup_90):
    """Optimality against independent competitors: constant-eta pull-ups that exit lose more."""
    model, h, v, g = Model(), 90e3, 8200.0, -0.02
    for eta in (0.6, 0.8, 1.0, 1.5):
        state, t = (0.0, v, g, h), 0.0
        while t < 1000.0:
            new = rk4_step(state, eta, 0.5, model, math)
            if state[3] < h <= new[3]:
                break
            state, t = new, t + 0.5
        else:
            continue
        assert v - new[1] > pullup_90.velocity_loss_mps


def test_infeasible_entry_fails_in_bounded_time():
    """Too steep to pull up above the 40 km floor: clear failure, no hang, no fake optimum."""
    start = solve_exact("pullup", 70e3, 8200.0, -0.2)  # feasible: a flyable warm start
    assert start.success
    t0 = time.perf_counter()
    sol = solve_exact(
        "pullup", 70e3, 8200.0, -0.5, warm_start=start, options=SolverOptions(max_cpu_time_s=10.0)
    )
    assert time.perf_counter() - t0 < 30.0
    assert not sol.success
    assert sol.status != "Solve_Succeeded"
    assert "IPOPT" in sol.message
    # Without a warm start no flyable guess exists at all: reported, not raised.
    sol2 = solve_exact("pullup", 70e3, 8200.0, -0.5)
    assert not sol2.success and sol2.status in ("invalid_guess", "Infeasible_Problem_Detected")


@pytest.mark.slow
def test_cruise_first_crossing_infeasible_on_paper_case():
    """Under the env's cruise event (first upward gamma = 0 crossing) the 70 km paper case
    cannot reach the cruise altitude even at eta_max: the NLP says so instead of faking it."""
    sol = solve_exact(
        *CRUISE_70, options=SolverOptions(cruise_first_crossing=True, max_cpu_time_s=10.0)
    )
    assert not sol.success


def test_bad_input_raises():
    with pytest.raises(ValueError, match="task"):
        solve_exact("orbit", 90e3, 8200.0, -0.02)
    with pytest.raises(ValueError, match="n_intervals"):
        solve_exact("pullup", 90e3, 8200.0, -0.02, n_intervals=2)
    with pytest.raises(ValueError, match="entry_altitude_m"):
        solve_exact("pullup", 20e3, 8200.0, -0.02)
    with pytest.raises(ValueError, match="max_iter"):
        SolverOptions(max_iter=0)


def test_policy_batch_cache_and_receding_horizon(pullup_90):
    """Batched predict, per-entry cache, and the receding-horizon variant in the env."""
    env = gym.make(ENV_ID["pullup"])
    policy = ExactPolicy.from_env(env)
    obs, _ = env.reset(options=entry_options(TABLE1_ENTRIES[1]))
    single, _ = policy.predict(obs)
    batch, _ = policy.predict(np.stack([obs, obs]), episode_start=np.array([True, True]))
    assert single.shape == (1,) and batch.shape == (2, 1)
    assert np.allclose(batch[:, 0], single[0])
    assert len(policy.solve_times_s) == 1  # the second and third solves came from the cache
    expected = pullup_90.mean_eta(np.array(0.0), np.array(1.0)) / 3.0
    assert abs(single[0] - expected) < 1e-4
    rh = make_policy("pullup", env, receding_horizon=True, resolve_every_s=50.0)
    assert isinstance(rh, RecedingHorizonExactPolicy)
    ep = run_episode(
        rh,
        "pullup",
        entry_options(TABLE1_ENTRIES[1]),
        env=env,
    )
    assert ep.final["reason"] == "exit"
    assert len(rh.solve_times_s) >= 4
    assert abs(ep.final["velocity_loss_mps"] - pullup_90.velocity_loss_mps) < 0.5


def test_warm_start_is_not_needed_and_a_broken_law_fails_loudly(pullup_90, monkeypatch):
    """'simple' and 'auto' agree; a law that raises makes the solve raise (issue 10: a broken
    law must fail a test, not silently change the optimizer's starting point)."""
    simple = solve_exact(*PULLUP_90, warm_start="simple")
    assert simple.guess_source.startswith("constant eta")
    assert abs(simple.velocity_loss_mps - pullup_90.velocity_loss_mps) < 1e-3
    assert pullup_90.guess_source == "zero-order"

    def broken(*args, **kwargs):
        raise RuntimeError("broken law")

    monkeypatch.setattr(zero_order, "make_policy", broken)
    with pytest.raises(RuntimeError, match="broken law"):
        solve_exact(*PULLUP_90, warm_start="auto")
    cfg = EnvConfig(task="cruise")
    sol = solve_exact(*CRUISE_70, config=cfg, warm_start="simple")
    assert sol.success

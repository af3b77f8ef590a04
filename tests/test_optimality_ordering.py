"""Optimality ordering on the paper's cases, all policies flown in the same env.

The exact optimum cannot be beaten by a feedback law on the same model (issue 4): exact <=
first-order and zero-order on every Table 1 pull-up; the paper reports first <= zero at 70, 80
and 90 km.  Cruise (the hand-off task): exact <= any policy that reaches the hand-off set, on
the evaluation grid and 200 random envelope entries.
"""

from __future__ import annotations

import multiprocessing
from concurrent.futures import ProcessPoolExecutor

import gymnasium as gym
import numpy as np
import pytest
from conftest import TABLE1_ENTRIES

from aeroassist_env.registration import ENV_ID
from aeroassist_env.rollout import run_batch, run_episode
from aeroassist_env.tasks import EnvConfig
from controllers.registry import PolicyUnavailable, make_policy

TABLE1 = TABLE1_ENTRIES


def _fly(name: str, task: str, entry: tuple[float, float, float]) -> dict:
    env = gym.make(ENV_ID[task])
    options = dict(
        zip(("entry_altitude_m", "entry_velocity_mps", "entry_fpa_rad"), entry, strict=True)
    )
    return run_episode(make_policy(name, task, env), task, options, env=env).final


@pytest.mark.parametrize("entry", TABLE1, ids=lambda e: f"{e[0] / 1e3:.0f}km")
def test_table1_exact_le_first_and_zero(entry) -> None:
    loss = {}
    for name in ("exact", "first", "zero"):
        final = _fly(name, "pullup", entry)
        assert final["reason"] == "exit" and final["success"], (name, final["reason"])
        loss[name] = final["velocity_loss_mps"]
    # 0.05 m/s: the optimizer's mesh and the env's 1 s hold; far below any law's gap.
    assert loss["exact"] <= loss["first"] + 0.05
    assert loss["exact"] <= loss["zero"] + 0.05
    if entry[0] <= 90e3:
        assert loss["first"] <= loss["zero"]


GRID_CORNERS = {
    "pullup": [(h, v, g) for h in (70e3, 100e3) for v in (8000.0, 8400.0) for g in (-0.03, -0.01)],
}


@pytest.mark.slow
@pytest.mark.parametrize("task", ["pullup"])
def test_no_policy_beats_exact_at_the_envelope_corners(task) -> None:
    """Off the paper cases too (where a local optimum would show): every successful policy
    loses at least the exact optimum."""
    compared = 0
    for entry in GRID_CORNERS[task]:
        exact = _fly("exact", task, entry)
        assert exact["success"], (entry, exact["reason"])
        for name in ("zero", "first", "ppo", "residual_ppo"):
            try:
                final = _fly(name, task, entry)
            except PolicyUnavailable:
                continue
            if final["success"]:
                compared += 1
                assert exact["velocity_loss_mps"] <= final["velocity_loss_mps"] + 0.05, (
                    entry,
                    name,
                )
    assert compared >= len(GRID_CORNERS[task])  # the check compared something


def _exact_bound(entry: tuple[float, float, float]) -> tuple[bool, float, str]:
    """The exact optimum of the hand-off task itself (no margin inside the set): a lower bound
    on the loss of any trajectory that reaches the set (multi-start collocation)."""
    from controllers.exact import SolverOptions, solve_exact

    cfg = EnvConfig(task="cruise")
    opts = SolverOptions(
        cruise_altitude_tol_m=cfg.cruise_altitude_tol_m, cruise_fpa_tol_rad=cfg.cruise_fpa_tol_rad
    )
    sol = solve_exact("cruise", *entry, config=cfg, options=opts)
    return bool(sol.success), float(sol.velocity_loss_mps), sol.guess_source


@pytest.mark.slow
def test_cruise_exact_le_every_successful_policy(cruise_grid, cruise_random_200) -> None:
    """Issue 9: on the 63-entry grid plus 200 random envelope entries, no policy that hands off
    (zero, first, PPO, residual PPO) loses less than the exact optimum - 0.1 m/s, and the
    exact solver converges everywhere.  The bounds are solved in 2 processes."""
    entries = list(cruise_grid) + list(cruise_random_200)
    ctx = multiprocessing.get_context("spawn")  # no fork after torch/CasADi threads start
    with ProcessPoolExecutor(max_workers=2, mp_context=ctx) as pool:
        bounds = list(pool.map(_exact_bound, entries, chunksize=8))
    failed = [e for e, b in zip(entries, bounds, strict=True) if not b[0]]
    assert not failed, f"exact solve failed on {len(failed)} entries, e.g. {failed[:3]}"
    exact = np.array([b[1] for b in bounds])
    e = np.array(entries)
    options = {"entry_altitude_m": e[:, 0], "entry_velocity_mps": e[:, 1], "entry_fpa_rad": e[:, 2]}
    env = gym.make(ENV_ID["cruise"])
    compared = 0
    for name in ("zero", "first", "ppo", "residual_ppo"):
        try:
            policy = make_policy(name, "cruise", env)
        except PolicyUnavailable:
            continue
        out = run_batch(policy, "cruise", len(entries), options=options)
        ok = out["success"]
        below = ok & (out["velocity_loss_mps"] < exact - 0.1)
        assert not below.any(), (
            name,
            e[below][:3].tolist(),
            out["velocity_loss_mps"][below][:3],
            exact[below][:3],
        )
        compared += int(ok.sum())
    assert compared >= len(entries)  # the laws alone hand off on most entries

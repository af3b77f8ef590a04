"""Optimality ordering on the paper's cases, all policies flown in the same env.

The exact optimum cannot be beaten by a feedback law on the same model (issue 4): exact <=
first-order and zero-order on every Table 1 pull-up; the paper reports first <= zero at 70, 80
and 90 km.  On the cruise cases, exact <= any policy that meets the cruise condition.
"""

from __future__ import annotations

import gymnasium as gym
import pytest

from aeroassist_env.registration import ENV_ID
from aeroassist_env.rollout import run_episode
from controllers.registry import PolicyUnavailable, make_policy

TABLE1 = [(h, 8200.0, -0.02) for h in (100e3, 90e3, 80e3, 70e3)]
TABLE2 = [
    (100e3, 9000.0, -0.065),
    (90e3, 9000.0, -0.054),
    (80e3, 9000.0, -0.045),
    (70e3, 9000.0, -0.035),
]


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


@pytest.mark.parametrize("entry", TABLE2, ids=lambda e: f"{e[0] / 1e3:.0f}km")
def test_table2_exact_le_every_policy_meeting_the_cruise_condition(entry) -> None:
    exact = _fly("exact", "cruise", entry)
    assert exact["success"], exact
    for name in ("first", "zero", "ppo", "residual_ppo"):
        try:
            final = _fly(name, "cruise", entry)
        except PolicyUnavailable:
            continue
        # A policy that misses the cruise condition may well lose less: only successes count.
        if final["success"]:
            assert exact["velocity_loss_mps"] <= final["velocity_loss_mps"] + 0.05, name


GRID_CORNERS = {
    "pullup": [(h, v, g) for h in (70e3, 100e3) for v in (8000.0, 8400.0) for g in (-0.03, -0.01)],
    "cruise": [
        (h, v, -0.035 - 1e-6 * (h - 70e3) + dg)
        for h in (70e3, 100e3)
        for v in (8800.0, 9200.0)
        for dg in (-0.005, 0.005)
    ],
}


@pytest.mark.parametrize("task", ["pullup", "cruise"])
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

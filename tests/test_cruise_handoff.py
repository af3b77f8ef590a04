"""The cruise as a hand-off task (``AeroassistCruise-v1``, ``cruise_stop="handoff"``): the set,
its first entry located inside the step, the misses and their penalty, the version ids, and the
paper's laws flying it.  Independent truths: the set is re-checked from the recorded states with
:func:`cruise_altitude_m`, the distance is re-derived, control-step independence is measured by
replaying one schedule at two steps."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest
from conftest import TABLE2_ENTRIES, entry_id, entry_options

from aeroassist_env import cruise_altitude_m
from aeroassist_env.params import Model
from aeroassist_env.registration import ENV_ID
from aeroassist_env.rollout import OpenLoopPolicy, run_batch, run_episode
from aeroassist_env.tasks import (
    CRUISE_V0_KWARGS,
    HANDOFF_DISTANCE_CAP,
    REASON_CODE,
    EnvConfig,
    handoff_distance,
    score_terminal,
)
from controllers.registry import make_policy

CFG = EnvConfig(task="cruise")
TOL_H, TOL_G = CFG.cruise_altitude_tol_m, CFG.cruise_fpa_tol_rad


def _in_set(h, v, g, slack_m=0.0, slack_rad=0.0) -> np.ndarray:
    err = np.asarray(h) - cruise_altitude_m(np.asarray(v), Model(), np, guess_m=np.asarray(h))
    return (np.abs(err) <= TOL_H + slack_m) & (np.abs(np.asarray(g)) <= TOL_G + slack_rad)


def test_v1_is_the_default_and_v0_stays_registered():
    assert ENV_ID["cruise"] == "aeroassist_env:AeroassistCruise-v1"
    v1 = gym.make(ENV_ID["cruise"]).unwrapped.config
    assert (v1.cruise_stop, v1.cruise_altitude_tol_m, v1.cruise_fpa_tol_rad) == (
        "handoff",
        500.0,
        2.0e-3,
    )
    assert v1 == CFG  # v1 is EnvConfig's defaults
    v0 = gym.make("aeroassist_env:AeroassistCruise-v0").unwrapped.config
    for key, value in CRUISE_V0_KWARGS.items():
        assert getattr(v0, key) == value
    venv = gym.make_vec(
        "aeroassist_env:AeroassistCruise-v0", num_envs=2, vectorization_mode="vector_entry_point"
    )
    assert venv.unwrapped.config.cruise_stop == "apex"  # the vector entry point gets them too


@pytest.mark.parametrize("law", ["zero", "first"])
@pytest.mark.parametrize("entry", TABLE2_ENTRIES, ids=entry_id)
def test_paper_laws_hand_off_on_table2(law, entry):
    """Both laws, unchanged, reach the hand-off set from every Table 2 entry; the end state is on
    the set's boundary and no earlier step boundary was inside it (first entry)."""
    env = gym.make(ENV_ID["cruise"])
    ep = run_episode(make_policy(law, "cruise", env), "cruise", entry_options(entry), env=env)
    f = ep.final
    assert f["success"] and f["reason"] == "cruise", f
    res = f["residuals"]
    assert res["handoff_boundary"] in ("altitude", "fpa")
    assert res["handoff_distance"] == 0.0 and f["penalty_mps"] == 0.0
    assert abs(res["cruise_altitude_error_m"]) <= TOL_H + 1e-3
    assert abs(res["fpa_rad"]) <= TOL_G + 1e-9
    # On the boundary the info names (the entry is located, not the next step's end).
    if res["handoff_boundary"] == "fpa":
        assert abs(abs(res["fpa_rad"]) - TOL_G) < 1e-7
    else:
        assert abs(abs(res["cruise_altitude_error_m"]) - TOL_H) < 0.05
    assert _in_set(ep.altitude_m[-1], ep.velocity_mps[-1], ep.fpa_rad[-1], 1e-3, 1e-9)
    assert not _in_set(ep.altitude_m[:-1], ep.velocity_mps[:-1], ep.fpa_rad[:-1]).any()
    # The episode's return is minus the velocity loss alone.
    assert ep.total_reward == pytest.approx(-f["velocity_loss_mps"] / CFG.reward_scale_mps)


def test_final_state_does_not_depend_on_the_control_step():
    """One eta(t) schedule (the zero-order law's, held over 1 s) replayed with a 1 s and a 0.5 s
    control step: the located hand-off state agrees to < 0.1 m/s (the issue's bound)."""
    entry = entry_options(TABLE2_ENTRIES[3])
    env = gym.make(ENV_ID["cruise"])
    law = run_episode(make_policy("zero", "cruise", env), "cruise", entry, env=env)
    eta_max = env.unwrapped.truth_model.vehicle.eta_max
    finals = []
    for dt in (1.0, 0.5):
        replay = OpenLoopPolicy(law.time_s, law.eta, eta_max)
        ep = run_episode(replay, "cruise", entry, control_dt_s=dt)
        assert ep.final["success"], (dt, ep.final)
        finals.append(ep.final)
    assert abs(finals[0]["velocity_loss_mps"] - finals[1]["velocity_loss_mps"]) < 0.1
    assert abs(finals[0]["maneuver_time_s"] - finals[1]["maneuver_time_s"]) < 0.05
    assert finals[0]["residuals"]["handoff_boundary"] == finals[1]["residuals"]["handoff_boundary"]


def test_entry_through_the_corner_within_one_step_is_found():
    """The exact optimum meets the set at a grazing corner (the altitude band is left as the
    flight-path-angle band is entered): its replay passes through the set inside one control
    step, with both step ends outside.  That entry must still end the episode, on the set."""
    entry = entry_options(TABLE2_ENTRIES[0])  # 100 km: the corner falls inside a step
    env = gym.make(ENV_ID["cruise"])
    policy = make_policy("exact", "cruise", env, warm_start="zero-order")
    ep = run_episode(policy, "cruise", entry, env=env)
    assert ep.final["success"], ep.final
    res = ep.final["residuals"]
    assert abs(res["cruise_altitude_error_m"]) <= TOL_H + 1e-3 and abs(res["fpa_rad"]) <= TOL_G
    # No step boundary was inside the set: the entry was found inside a step.
    assert not _in_set(ep.altitude_m[:-1], ep.velocity_mps[:-1], ep.fpa_rad[:-1]).any()
    assert not _in_set(*(np.array([x]) for x in policy_next_state(ep, env))).any()
    # The vector env finds it too, at the same state.
    replay = OpenLoopPolicy(ep.time_s, ep.eta, env.unwrapped.truth_model.vehicle.eta_max)
    out = run_batch(replay, "cruise", 2, options={k: np.full(2, v) for k, v in entry.items()})
    assert out["success"].all()
    np.testing.assert_allclose(out["velocity_loss_mps"], ep.final["velocity_loss_mps"], atol=1e-6)


def policy_next_state(ep, env) -> tuple[float, float, float]:
    """(h, V, gamma) at the end of the step in which the episode ended (the step not taken)."""
    from aeroassist_env.dynamics import rk4_step

    k = len(ep.time_s) - 2  # the last step started at time_s[k]
    state = (0.0, ep.velocity_mps[k], ep.fpa_rad[k], ep.altitude_m[k])
    _, v, g, h = rk4_step(state, ep.eta[k], 1.0, env.unwrapped.truth_model, math)
    return h, v, g


def test_misses_are_scored_by_their_distance_from_the_set():
    """Penalty = cruise_miss_penalty_mps x the normalized distance (re-derived here), zero on a
    success, growing with the distance, capped."""
    v = np.full(6, 8700.0)
    hc = cruise_altitude_m(v, Model(), np)
    err = np.array([0.0, 600.0, -900.0, 1500.0, 600.0, 60e3])
    gamma = np.array([0.0, 0.0, 0.0, 0.0, 0.006, 0.0])
    reason = np.array(
        [REASON_CODE[r] for r in ("cruise", "apex", "apex", "overshoot", "apex")]
        + [REASON_CODE["skip-out"]]
    )
    out = score_terminal(
        (np.zeros(6), v, gamma, hc + err), np.zeros(6), reason, CFG, np.full(6, 9000.0), v * 0
    )
    expected = np.hypot(
        np.maximum(np.abs(err) / TOL_H - 1, 0), np.maximum(np.abs(gamma) / TOL_G - 1, 0)
    )
    expected = np.minimum(expected, HANDOFF_DISTANCE_CAP)
    expected[0] = 0.0
    np.testing.assert_allclose(out["handoff_distance"], expected, rtol=1e-6, atol=1e-6)
    penalty = out["penalty_mps"]
    assert penalty[0] == 0.0 and out["success"].tolist() == [True] + [False] * 5
    assert penalty[1] < penalty[2] < penalty[3] and penalty[1] < penalty[4]
    np.testing.assert_allclose(penalty[1:5], CFG.cruise_miss_penalty_mps * expected[1:5])
    assert penalty[5] == pytest.approx(
        CFG.failure_penalty_mps + CFG.cruise_miss_penalty_mps * HANDOFF_DISTANCE_CAP
    )
    assert list(out["handoff_boundary"]) == ["altitude"] + ["none"] * 5
    assert handoff_distance(np.nan, 0.0, CFG) == HANDOFF_DISTANCE_CAP


def test_a_hard_pull_up_overshoots_and_is_penalized():
    env = gym.make(ENV_ID["cruise"])
    env.reset(options=entry_options(TABLE2_ENTRIES[3]))
    total, info, done = 0.0, {}, False
    while not done:
        _, r, term, trunc, info = env.step(np.array([1.0], dtype=np.float32))
        total += r
        done = term or trunc
    assert info["reason"] == "overshoot" and not info["success"]
    assert info["residuals"]["cruise_altitude_error_m"] >= CFG.cruise_overshoot_m - 1e-3
    assert info["penalty_mps"] > 0.0
    assert total == pytest.approx(
        -(info["velocity_loss_mps"] + info["penalty_mps"]) / CFG.reward_scale_mps
    )


def test_an_entry_already_on_the_set_hands_off_at_once():
    v = 8700.0
    h = cruise_altitude_m(v, Model(), math)
    options = {"entry_altitude_m": h + 100.0, "entry_velocity_mps": v, "entry_fpa_rad": 1e-4}
    env = gym.make(ENV_ID["cruise"])
    env.reset(options=options)
    _, reward, term, _, info = env.step(np.array([0.3], dtype=np.float32))
    assert term and info["success"] and info["maneuver_time_s"] == 0.0 and reward == 0.0
    venv = gym.make_vec(ENV_ID["cruise"], num_envs=2, vectorization_mode="vector_entry_point")
    venv.reset(options=options)
    _, reward, term, _, info = venv.step(np.zeros((2, 1), dtype=np.float32))
    assert term.all() and info["success"].all() and (reward == 0.0).all()


@pytest.mark.slow
def test_the_laws_hand_off_from_95_percent_of_the_envelope():
    """Issue 9 target: the paper's laws, unchanged, succeed on >= 95 % of 1000 random cruise
    envelope entries; every miss is a scored task miss (apex / overshoot), never a failure,
    and is reported with its entry and end state."""
    from eval.envelope import run_envelope

    doc = run_envelope("cruise", 1000, seed=0, policies=("zero", "first"))
    for law, res in doc["policies"].items():
        assert res["success_rate"] >= 0.95, (law, res["success_rate"], res["reasons"])
        n_miss = round((1.0 - res["success_rate"]) * 1000)
        assert len(res["misses"]) == n_miss
        assert {m["reason"] for m in res["misses"]} <= {"apex", "overshoot"}, law

"""Behaviour of the environments: API conformance, determinism, physics truths, bad input."""

from __future__ import annotations

import math
import pickle
import warnings

import gymnasium as gym
import numpy as np
import pytest
from conftest import TABLE1_ENTRIES, TABLE2_ENTRIES, entry_id, entry_options
from gymnasium.utils.env_checker import check_env as gym_check_env

import aeroassist_env
from aeroassist_env import (
    EnvConfig,
    ExponentialAtmosphere,
    Model,
    US76Atmosphere,
    Vehicle,
    cruise_altitude_m,
    decode_observation,
    encode_observation,
    nondimensional,
)
from aeroassist_env.dynamics import eom, rk4_step
from aeroassist_env.registration import ENV_ID
from aeroassist_env.tasks import TASK_END_REASONS

# Pull-up, cruise v0 (the rule-specific tests below use IDS[1]) and cruise v1 (the default).
IDS = ["aeroassist_env:AeroassistPullUp-v0", "aeroassist_env:AeroassistCruise-v0", ENV_ID["cruise"]]
PAPER_PULLUP = entry_options(TABLE1_ENTRIES[1])  # 90 km
TOL = EnvConfig().cruise_altitude_tol_m
PAPER_CRUISE = entry_options(TABLE2_ENTRIES[3])  # 70 km


def gamma_law(obs: np.ndarray) -> np.ndarray:
    """A smooth feedback law (lift up while descending, easing off while climbing)."""
    s = decode_observation(obs)
    eta = 1.0 - 10.0 * s.fpa_rad
    return (
        np.clip(np.atleast_1d(eta / 3.0), -1, 1)
        .astype(np.float32)
        .reshape(np.shape(obs)[:-1] + (1,))
    )


def bang_law(obs: np.ndarray) -> np.ndarray:
    """Lift up while descending, full push down while climbing."""
    gamma = decode_observation(obs).fpa_rad
    return np.where(gamma < 0, 0.5, -1.0).astype(np.float32).reshape(np.shape(obs)[:-1] + (1,))


def fly(env: gym.Env, options: dict, law=gamma_law, seed: int | None = None):
    obs, info = env.reset(seed=seed, options=options)
    traj = [obs]
    while True:
        obs, reward, term, trunc, info = env.step(law(obs))
        traj.append(obs)
        if term or trunc:
            return np.array(traj), info, term, trunc


# --- API conformance ---------------------------------------------------------------------


@pytest.mark.parametrize("env_id", IDS)
def test_gymnasium_and_sb3_env_checkers(env_id: str) -> None:
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    env = gym.make(env_id)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        gym_check_env(env.unwrapped, skip_render_check=True)
        sb3_check_env(env.unwrapped, warn=True)


@pytest.mark.parametrize("env_id", IDS)
def test_check_env_with_every_option(env_id: str) -> None:
    env = gym.make(env_id).unwrapped
    for key, value in PAPER_PULLUP.items():
        obs, _ = env.reset(seed=1, options={key: value})
        assert env.observation_space.contains(obs)
    if "PullUp" in env_id:
        obs, info = env.reset(options={"exit_altitude_m": 95e3})
        assert info["exit_altitude_m"] == 95e3
        assert decode_observation(obs).target_altitude_m == pytest.approx(95e3, abs=0.01)


@pytest.mark.parametrize("env_id", IDS)
def test_same_seed_same_episode_and_pickles(env_id: str) -> None:
    rng = np.random.default_rng(0)
    actions = rng.uniform(-1, 1, size=(400, 1)).astype(np.float32)
    runs = []
    for _ in range(2):
        env = gym.make(env_id)
        obs, info = env.reset(seed=123)
        record = [(obs.tobytes(), sorted(info.items()))]
        for a in actions:
            obs, r, term, trunc, info = env.step(a)
            record.append((obs.tobytes(), r, term, trunc, repr(sorted(info.items()))))
            if term or trunc:
                break
        runs.append(record)
    assert runs[0] == runs[1]
    env = gym.make(env_id)
    env.reset(seed=5)
    env.step(actions[0])
    clone = pickle.loads(pickle.dumps(env))
    a = env.step(actions[1])
    b = clone.step(actions[1])
    assert a[0].tobytes() == b[0].tobytes() and a[1] == b[1]


def test_different_seeds_draw_different_entries() -> None:
    env = gym.make(IDS[0])
    o1, _ = env.reset(seed=1)
    o2, _ = env.reset(seed=2)
    assert not np.array_equal(o1, o2)


def test_default_envelopes_cover_paper_cases() -> None:
    rng = np.random.default_rng(0)
    for task, cases in (
        ("pullup", TABLE1_ENTRIES),
        ("cruise", TABLE2_ENTRIES),
    ):
        env_cfg = EnvConfig(task=task)
        h, v, g = env_cfg.entry_envelope.sample(rng, 20000)
        for hc, vc, gc in cases:
            near = (np.abs(h - hc) < 1e3) & (np.abs(v - vc) < 20) & (np.abs(g - gc) < 1e-3)
            assert near.any(), (task, hc, vc, gc)


def test_registered_with_vector_entry_point() -> None:
    for env_id in IDS:
        spec = gym.spec(env_id.split(":")[1])
        assert spec.max_episode_steps == aeroassist_env.MAX_EPISODE_STEPS
        assert spec.vector_entry_point is not None
        venv = gym.make_vec(env_id, num_envs=3, vectorization_mode="vector_entry_point")
        assert isinstance(venv.unwrapped, aeroassist_env.AeroassistVectorEnv)
        obs, _ = venv.reset(seed=0)
        assert obs.shape == (3, 5) and venv.observation_space.contains(obs)


def test_render_rgb_array() -> None:
    env = gym.make(IDS[0], render_mode="rgb_array")
    fly(env, PAPER_PULLUP)
    frame = env.render()
    assert frame.dtype == np.uint8 and frame.ndim == 3 and frame.shape[2] == 3
    assert frame.shape[0] > 100 and frame.shape[1] > 100
    assert frame.std() > 5  # something is drawn
    assert env.metadata["render_fps"] > 0


def test_render_frames_are_the_trajectory_so_far() -> None:
    """The reused figure (blitting) leaves nothing of earlier frames: each frame equals a fresh
    renderer's picture of the same history; both curves are drawn, in their panels."""
    from aeroassist_env.render import TrajectoryRenderer

    env = gym.make(IDS[0], render_mode="rgb_array")
    env.reset(options=PAPER_PULLUP)
    frames = []
    for _ in range(120):
        env.step(np.array([0.4], dtype=np.float32))
        frames.append(env.render())
    history = list(env.unwrapped._history)
    fresh = TrajectoryRenderer("pullup", env.unwrapped.truth_model.vehicle.eta_max)
    np.testing.assert_array_equal(frames[-1], fresh.frame(history))
    assert not np.array_equal(frames[10], frames[-1])  # the curves grow
    rows = frames[-1].shape[0]
    blue = (frames[-1][..., 2] > 150) & (frames[-1][..., 0] < 100)
    red = (frames[-1][..., 0] > 180) & (frames[-1][..., 1] < 100) & (frames[-1][..., 2] < 100)
    assert blue[: rows // 2].sum() > 50 and red[rows // 2 :].sum() > 50


# --- episode semantics ----------------------------------------------------------------------


def test_pullup_exit_located_and_info_contract() -> None:
    env = gym.make(IDS[0])
    obs, info = env.reset(options=PAPER_PULLUP)
    for key in ("altitude_m", "velocity_mps", "fpa_rad", "range_m", "time_s", "eta"):
        assert key in info
    traj, info, term, trunc = fly(env, PAPER_PULLUP)
    assert term and not trunc
    assert info["reason"] == "exit" and info["success"]
    assert info["altitude_m"] == pytest.approx(90e3, abs=1e-3)
    assert info["residuals"]["exit_altitude_error_m"] == pytest.approx(0.0, abs=1e-3)
    assert info["fpa_rad"] > 0
    assert info["velocity_loss_mps"] == pytest.approx(8200.0 - info["velocity_mps"])
    assert 0 < info["maneuver_time_s"] < 1000
    assert info["max_abs_eta"] <= 3.0


def test_return_is_minus_scaled_velocity_loss() -> None:
    env = gym.make(IDS[0])
    obs, _ = env.reset(options=PAPER_PULLUP)
    total = 0.0
    while True:
        obs, r, term, trunc, info = env.step(gamma_law(obs))
        total += r
        if term or trunc:
            break
    assert total == pytest.approx(-info["velocity_loss_mps"] / 100.0, rel=1e-12)


def _cruise_condition(info: dict) -> tuple[float, float]:
    """Independent recomputation of the exact dimensional cruise condition (22b)."""
    m = Model()
    h, v = info["altitude_m"], info["velocity_mps"]
    r = m.planet.radius_m + h
    lift = (
        0.5 * m.atmosphere.density(h, math) * v * m.vehicle.cl_star / m.vehicle.mass_per_area_kgpm2
    )
    residual = (v / r - m.planet.mu_m3ps2 / (r * r * v)) / lift - 1
    return residual, h - cruise_altitude_m(v, m, math)


def test_cruise_first_upward_rule_scores_the_dive_bottom() -> None:
    env = gym.make(IDS[1], cruise_stop="first-upward")
    traj, info, term, _ = fly(env, PAPER_CRUISE)
    assert term and info["reason"] == "cruise"
    assert info["fpa_rad"] == pytest.approx(0.0, abs=1e-9)
    assert decode_observation(traj[-2]).fpa_rad < 0  # it was descending: an upward crossing
    res = info["residuals"]
    residual, err = _cruise_condition(info)
    assert res["cruise_condition_residual"] == pytest.approx(residual)
    assert res["cruise_altitude_error_m"] == pytest.approx(err, abs=1e-3)
    assert info["success"] == (abs(err) <= TOL)
    assert "final_eta" in res


@pytest.mark.parametrize("entry", TABLE2_ENTRIES, ids=entry_id)
def test_first_upward_crossing_is_too_low_on_paper_cases_even_at_eta_max(entry) -> None:
    """Why "apex" is the default rule: holding eta = +eta_max from entry (the hardest pull
    there is) the dive bottoms out more than the 1 km tolerance below the cruise altitude."""
    env = gym.make(IDS[1], cruise_stop="first-upward")
    options = entry_options(entry)
    _, info, _, _ = fly(env, options, law=lambda obs: np.array([1.0], dtype=np.float32))
    assert info["reason"] == "cruise"
    assert info["residuals"]["cruise_altitude_error_m"] < -1000.0  # far beyond the tolerance


def test_cruise_apex_rule() -> None:
    # Lift up in the dive, full push down once climbing: the bottom of the dive (below the
    # cruise altitude) does not end the episode, the top of the short climb does, scored there.
    env = gym.make(IDS[1])
    traj, info, term, _ = fly(env, PAPER_CRUISE, bang_law)
    assert term and info["reason"] == "cruise"
    assert info["fpa_rad"] == pytest.approx(0.0, abs=1e-9)
    fpa = decode_observation(traj).fpa_rad
    assert fpa.min() < 0 and fpa[-2] > 0  # climbed after the dive, then gamma came down to 0
    residual, err = _cruise_condition(info)
    assert info["residuals"]["cruise_altitude_error_m"] == pytest.approx(err, abs=1e-3)
    assert err < -TOL and not info["success"]

    # A vehicle levelling off within tolerance ends at that crossing, whichever direction.
    m = Model()
    v = 8800.0
    h_c = cruise_altitude_m(v, m, math)
    env = gym.make(IDS[1]).unwrapped
    obs, _ = env.reset(
        options={"entry_altitude_m": h_c + 100.0, "entry_velocity_mps": v, "entry_fpa_rad": -0.001}
    )
    k = 0
    while True:
        obs, _, term, trunc, info = env.step(np.array([1.0 / 3.0], dtype=np.float32))
        k += 1
        if term or trunc:
            break
    assert info["reason"] == "cruise" and info["success"]
    assert abs(info["residuals"]["cruise_altitude_error_m"]) <= TOL
    assert info["fpa_rad"] == pytest.approx(0.0, abs=1e-9)

    # Creeping up through the band at a small positive gamma never levels off: the episode
    # ends, as a miss, where the vehicle passes cruise_overshoot_m above the cruise altitude.
    env = gym.make(IDS[1]).unwrapped
    env.reset(
        options={"entry_altitude_m": h_c - 100.0, "entry_velocity_mps": v, "entry_fpa_rad": 0.0015}
    )
    while True:
        _, _, term, trunc, info = env.step(np.array([-0.5 / 3.0], dtype=np.float32))
        if term or trunc:
            break
    assert info["reason"] == "cruise" and not info["success"]
    assert info["fpa_rad"] > 0
    overshoot = EnvConfig().cruise_overshoot_m
    assert info["residuals"]["cruise_altitude_error_m"] == pytest.approx(overshoot, abs=1e-3)


@pytest.mark.parametrize("atmosphere", ["exponential", "us76"])
def test_cruise_altitude_satisfies_exact_condition(atmosphere: str) -> None:
    m = Model().with_(
        atmosphere=US76Atmosphere() if atmosphere == "us76" else ExponentialAtmosphere()
    )
    for v in (8200.0, 8700.0, 9200.0):
        h = cruise_altitude_m(v, m, math)
        r = m.planet.radius_m + h
        lift = (
            0.5
            * m.atmosphere.density(h, math)
            * v
            * m.vehicle.cl_star
            / m.vehicle.mass_per_area_kgpm2
        )
        assert (v / r - m.planet.mu_m3ps2 / (r * r * v)) / lift == pytest.approx(1.0, abs=1e-9)
        assert np.allclose(cruise_altitude_m(np.array([v]), m, np), h)
    assert math.isnan(cruise_altitude_m(7000.0, m, math))  # below circular speed: no cruise


def test_crash_skip_out_timeout() -> None:
    env = gym.make(IDS[0])
    env.reset(options={"entry_altitude_m": 70e3, "entry_fpa_rad": -0.1})
    while True:
        _, r, term, trunc, info = env.step(np.array([-1.0], dtype=np.float32))
        if term or trunc:
            break
    assert term and info["reason"] == "crash" and not info["success"]
    assert info["altitude_m"] == pytest.approx(40e3, abs=1e-3)
    assert r < -20 + 1e-9 + 0.0  # failure penalty of 2000 m/s / 100

    env = gym.make(IDS[1])
    env.reset(options={"entry_altitude_m": 100e3, "entry_fpa_rad": 0.05})
    while True:
        _, r, term, trunc, info = env.step(np.array([1.0], dtype=np.float32))
        if term or trunc:
            break
    assert term and info["reason"] == "skip-out"
    assert info["altitude_m"] == pytest.approx(130e3, abs=1e-3)

    env = gym.make(IDS[0], max_time_s=20.0)
    env.reset(options=PAPER_PULLUP)
    for _ in range(20):
        _, r, term, trunc, info = env.step(np.array([0.3], dtype=np.float32))
    assert trunc and not term and info["reason"] == "timeout" and not info["success"]
    with pytest.raises(RuntimeError):
        env.unwrapped.step(np.array([0.0], dtype=np.float32))


def test_actions_are_clipped() -> None:
    env = gym.make(IDS[0]).unwrapped
    env.reset(options=PAPER_PULLUP)
    _, _, _, _, info = env.step(np.array([5.0], dtype=np.float32))
    assert info["eta"] == pytest.approx(3.0)
    _, _, _, _, info = env.step(np.array([-5.0], dtype=np.float32))
    assert info["eta"] == pytest.approx(-3.0)


# --- physics truths -----------------------------------------------------------------------


def test_keplerian_motion_in_vacuum_without_lift() -> None:
    model = Model().with_(atmosphere=ExponentialAtmosphere(density_scale=0.0))
    mu = model.planet.mu_m3ps2
    state = (0.0, 7600.0, 0.03, 200e3)

    def invariants(s):
        r = model.planet.radius_m + s[3]
        return 0.5 * s[1] ** 2 - mu / r, r * s[1] * math.cos(s[2])

    e0, h0 = invariants(state)
    for _ in range(1000):
        state = rk4_step(state, 0.0, 1.0, model, math)
    e1, h1 = invariants(state)
    assert abs(e1 - e0) / abs(e0) < 1e-9
    assert abs(h1 - h0) / abs(h0) < 1e-9
    assert state[0] > 7e6  # it moved ~7600 km downrange


def test_finite_differences_match_nondimensional_form_2() -> None:
    """At h = 0 (r = R_e, g = mu/R_e^2) and small gamma, eqs. (1) reduce to eqs. (2) in z."""
    model = Model()
    nd = nondimensional(model)
    gamma0 = 1e-4
    for eta in (0.0, 0.7, -1.3):
        state = (0.0, 8600.0, gamma0, 0.0)
        dt = 1e-6
        plus = rk4_step(state, eta, dt, model, math)
        minus = rk4_step(state, eta, -dt, model, math)
        u = lambda s: nd.u(s[1], math)  # noqa: E731
        d = lambda s: nd.delta(s[3], math)  # noqa: E731
        dz = -(d(plus) - d(minus)) / gamma0  # dz = -d delta / gamma (definition)
        du_dz = (u(plus) - u(minus)) / dz
        dg_dz = (plus[2] - minus[2]) / dz
        dd_dz = (d(plus) - d(minus)) / dz
        uu, dl = u(state), d(state)
        eps = nd.epsilon
        assert du_dz == pytest.approx(
            -nd.A1 * (1 + eta**2) - eps * gamma0 * math.exp(-2 * uu) / dl, rel=1e-6
        )
        assert dg_dz == pytest.approx(
            nd.A2 * eta + eps * (1 - math.exp(-2 * uu)) / dl, rel=1e-5, abs=1e-9
        )
        assert dd_dz == pytest.approx(-gamma0, rel=1e-9)
    # The gravity/centrifugal term alone (eta = 0) is resolved, not swamped by the lift term:
    assert abs(nd.epsilon * (1 - math.exp(-2 * nd.u(8600.0, math)))) > 1e-4


def test_eom_is_generic_over_math_numpy_casadi() -> None:
    import casadi

    model = Model()
    s = (0.0, 8200.0, -0.02, 90e3)
    ref = eom(s, 0.8, model, math)
    arr = eom(tuple(np.full(3, x) for x in s), np.full(3, 0.8), model, np)
    sym = casadi.SX.sym("x", 4)
    f = casadi.Function(
        "f", [sym], [casadi.vertcat(*eom(tuple(sym[i] for i in range(4)), 0.8, model, casadi))]
    )
    cas = np.array(f(np.array(s))).ravel()
    for i in range(4):
        assert np.allclose(arr[i], ref[i], rtol=1e-14)
        assert cas[i] == pytest.approx(ref[i], rel=1e-12)


def test_us76_matches_standard_table() -> None:
    atm = US76Atmosphere()
    # US76 tabulated densities (geometric altitude), independent of the layer computation.
    for z_km, rho in (
        (0, 1.2250),
        (11, 3.6480e-1),
        (30, 1.8410e-2),
        (50, 1.0269e-3),
        (70, 8.2829e-5),
        (80, 1.8458e-5),
    ):
        assert atm.density(z_km * 1e3, math) == pytest.approx(rho, rel=2e-3)
    assert atm.density(np.array([95e3]), np)[0] == pytest.approx(1.393e-6, rel=1e-9)
    hs = np.linspace(0, 150e3, 301)
    rho = atm.density(hs, np)
    assert np.all(np.diff(rho) < 0)
    assert np.allclose([atm.density(h, math) for h in hs], rho, rtol=1e-12)


def test_us76_truth_changes_the_flight_not_the_nominal() -> None:
    env = gym.make(IDS[0], atmosphere="us76").unwrapped
    assert isinstance(env.truth_model.atmosphere, US76Atmosphere)
    assert isinstance(env.nominal_model.atmosphere, ExponentialAtmosphere)
    _, info_us, _, _ = fly(env, PAPER_PULLUP)
    _, info_exp, _, _ = fly(gym.make(IDS[0]), PAPER_PULLUP)
    assert info_us["velocity_loss_mps"] != pytest.approx(info_exp["velocity_loss_mps"], abs=0.5)


@pytest.mark.parametrize(
    "env_id,options", [(IDS[0], PAPER_PULLUP), (IDS[1], PAPER_CRUISE), (IDS[2], PAPER_CRUISE)]
)
def test_halving_control_interval_changes_loss_by_less_than_0_1_mps(env_id, options) -> None:
    """Under feedback the remaining dt-dependence is the zero-order hold of the command: first
    order in dt (halving dt halves it), and < 0.1 m/s at 1 s for a moderate-gain law.  (A law
    with gain 30 on gamma shows 0.45 m/s on the steep 70 km cruise entry: the hold, not the
    event location, which the open-loop test below isolates.)"""

    def law(obs):
        return np.atleast_1d((1.0 - 5.0 * decode_observation(obs).fpa_rad) / 3.0).astype(np.float32)

    losses = []
    for dt in (1.0, 0.5, 0.25):
        _, info, term, _ = fly(
            gym.make(env_id, control_dt_s=dt, max_episode_steps=5000), options, law
        )
        assert term
        losses.append(info["velocity_loss_mps"])
    assert abs(losses[0] - losses[1]) < 0.1
    d1, d2 = losses[0] - losses[1], losses[1] - losses[2]
    assert abs(d2) < 0.75 * abs(d1) + 1e-4  # converging as dt -> 0


@pytest.mark.parametrize(
    "env_id,options", [(IDS[0], PAPER_PULLUP), (IDS[1], PAPER_CRUISE), (IDS[2], PAPER_CRUISE)]
)
def test_event_location_makes_open_loop_loss_step_independent(env_id, options) -> None:
    """With the control held constant the only dt-dependence left is RK4's (tiny) error."""
    const = lambda obs: np.array([0.4], dtype=np.float32)  # noqa: E731
    out = [
        fly(gym.make(env_id, control_dt_s=dt, max_episode_steps=5000), options, const)[1]
        for dt in (1.0, 0.5, 0.25)
    ]
    for info in out[1:]:
        assert info["velocity_loss_mps"] == pytest.approx(out[0]["velocity_loss_mps"], abs=1e-4)
        assert info["maneuver_time_s"] == pytest.approx(out[0]["maneuver_time_s"], abs=1e-4)


def test_rk4_substeps_converge() -> None:
    losses = [
        fly(gym.make(IDS[0], rk4_substeps=k), PAPER_PULLUP)[1]["velocity_loss_mps"] for k in (1, 4)
    ]
    assert abs(losses[0] - losses[1]) < 1e-4


def test_observation_roundtrip() -> None:
    obs = encode_observation(
        np.array([72e3, 99e3]),
        np.array([8100.0, 9300.0]),
        np.array([-0.03, 0.01]),
        90e3,
        np.array([0.0, 321.5]),
    )
    s = decode_observation(obs)
    assert np.allclose(s.altitude_m, [72e3, 99e3], atol=0.02)
    assert np.allclose(s.velocity_mps, [8100, 9300], atol=1e-3)
    assert np.allclose(s.fpa_rad, [-0.03, 0.01], atol=1e-8)
    assert np.allclose(s.target_altitude_m, 90e3, atol=0.02)
    assert np.allclose(s.time_s, [0, 321.5], atol=1e-4)
    single = encode_observation(72e3, 8100.0, -0.03, 90e3, 0.0)
    assert np.array_equal(single, obs[0])


# --- vector env ------------------------------------------------------------------------


@pytest.mark.parametrize(
    "env_id,options", [(IDS[0], PAPER_PULLUP), (IDS[1], PAPER_CRUISE), (IDS[2], PAPER_CRUISE)]
)
def test_vector_env_equals_scalar_env(env_id, options) -> None:
    rng = np.random.default_rng(3)
    n = 4
    entries = {
        "entry_altitude_m": rng.uniform(72e3, 98e3, n),
        "entry_velocity_mps": np.full(n, options["entry_velocity_mps"]),
        "entry_fpa_rad": np.full(n, options["entry_fpa_rad"]),
    }
    venv = gym.make_vec(env_id, num_envs=n, vectorization_mode="vector_entry_point")
    vobs, _ = venv.reset(seed=0, options=entries)
    scalars = [gym.make(env_id) for _ in range(n)]
    sobs = [
        e.reset(options={k: float(v[i]) for k, v in entries.items()})[0]
        for i, e in enumerate(scalars)
    ]
    assert np.allclose(vobs, np.array(sobs), rtol=0, atol=0)
    done = np.zeros(n, dtype=bool)
    finals = [None] * n
    steps = 0
    while not done.all():
        law = gamma_law if "PullUp" in env_id else bang_law  # cruise: dive, climb, apex
        actions = law(vobs) * (1 + 0.1 * np.sin(steps))
        vobs, vr, vterm, vtrunc, vinfo = venv.step(actions)
        for i, e in enumerate(scalars):
            if done[i]:
                continue
            o, r, term, trunc, info = e.step(actions[i])
            for key in ("altitude_m", "velocity_mps", "fpa_rad", "range_m", "time_s"):
                assert vinfo[key][i] == pytest.approx(info[key], rel=1e-9, abs=1e-9)
            assert vr[i] == pytest.approx(r, rel=1e-9, abs=1e-12)
            assert (vterm[i], vtrunc[i]) == (term, trunc)
            if term or trunc:
                done[i] = True
                finals[i] = info
                assert vinfo["_reason"][i] and vinfo["reason"][i] == info["reason"]
                assert vinfo["velocity_loss_mps"][i] == pytest.approx(
                    info["velocity_loss_mps"], rel=1e-9
                )
                for k, v in info["residuals"].items():
                    if isinstance(v, str):  # handoff_boundary
                        assert vinfo["residuals"][k][i] == v
                    else:
                        assert vinfo["residuals"][k][i] == pytest.approx(v, rel=1e-6, abs=1e-6)
            else:
                assert np.allclose(vobs[i], o, atol=1e-6)
        steps += 1
    reasons = [f["reason"] for f in finals]
    assert sum(r in TASK_END_REASONS for r in reasons) >= 3, reasons  # ended by the task's rule


def test_vector_env_next_step_autoreset() -> None:
    venv = gym.make_vec(IDS[0], num_envs=2, vectorization_mode="vector_entry_point")
    from gymnasium.vector import AutoresetMode

    assert venv.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP
    opts = {
        "entry_altitude_m": np.array([70e3, 100e3]),
        "entry_velocity_mps": 8200.0,
        "entry_fpa_rad": -0.02,
    }
    obs, _ = venv.reset(seed=0, options=opts)
    while True:
        obs, r, term, trunc, info = venv.step(gamma_law(obs))
        if term[0] or trunc[0]:
            break
    assert term[0] and not term[1]
    obs, r, term, trunc, info = venv.step(gamma_law(obs))
    # Env 0 was reset this step: reward 0, flags False, fresh entry from the envelope at t = 0.
    assert r[0] == 0.0 and not term[0] and not trunc[0]
    s = decode_observation(obs[0])
    assert s.time_s == 0.0 and 70e3 <= s.altitude_m <= 100e3
    assert decode_observation(obs[1]).time_s > 0


def test_vector_env_time_limit_from_make_vec() -> None:
    venv = gym.make_vec(
        IDS[0], num_envs=2, vectorization_mode="vector_entry_point", max_episode_steps=5
    )
    obs, _ = venv.reset(seed=0, options=PAPER_PULLUP)
    for _ in range(5):
        obs, r, term, trunc, info = venv.step(np.zeros((2, 1)))
    assert trunc.all() and not term.any() and list(info["reason"]) == ["timeout", "timeout"]


# --- bad input --------------------------------------------------------------------------


@pytest.mark.parametrize("env_id", IDS)
def test_non_finite_action_raises(env_id) -> None:
    env = gym.make(env_id).unwrapped
    env.reset(seed=0)
    with pytest.raises(ValueError, match="finite"):
        env.step(np.array([np.nan], dtype=np.float32))
    venv = gym.make_vec(env_id, num_envs=2, vectorization_mode="vector_entry_point")
    venv.reset(seed=0)
    with pytest.raises(ValueError, match="finite"):
        venv.step(np.array([[0.0], [np.inf]]))
    with pytest.raises(ValueError, match="shape"):
        venv.step(np.zeros((3, 1)))


@pytest.mark.parametrize(
    "options,field",
    [
        ({"entry_altitude_m": -5.0}, "entry_altitude_m"),
        ({"entry_altitude_m": float("nan")}, "entry_altitude_m"),
        ({"entry_velocity_mps": 0.0}, "entry_velocity_mps"),
        ({"entry_velocity_mps": -10.0}, "entry_velocity_mps"),
        ({"entry_fpa_rad": math.pi / 2}, "entry_fpa_rad"),
        ({"entry_fpa_rad": -2.0}, "entry_fpa_rad"),
        ({"entry_fpa_rad": "steep"}, "entry_fpa_rad"),
        ({"exit_altitude_m": 500e3}, "exit_altitude_m"),
        ({"entry_altitud_m": 90e3}, "entry_altitud_m"),
    ],
)
def test_bad_reset_options_raise_naming_the_field(options, field) -> None:
    env = gym.make(IDS[0]).unwrapped
    with pytest.raises(ValueError, match=field):
        env.reset(options=options)
    venv = aeroassist_env.AeroassistPullUpVectorEnv(num_envs=2)
    with pytest.raises(ValueError, match=field):
        venv.reset(options=options)


@pytest.mark.parametrize(
    "kwargs,field",
    [
        ({"control_dt_s": 0.0}, "control_dt_s"),
        ({"rk4_substeps": 0}, "rk4_substeps"),
        ({"floor_altitude_m": -1.0}, "floor_altitude_m"),
        ({"max_time_s": float("inf")}, "max_time_s"),
        ({"exit_altitude_m": 10e3}, "exit_altitude_m"),
        ({"atmosphere": "mars"}, "atmosphere"),
        ({"density_scale": -1.0}, "density_scale"),
        ({"bogus": 1}, "bogus"),
        ({"cruise_stop": "never"}, "cruise_stop"),
        ({"cruise_overshoot_m": 10.0}, "cruise_overshoot_m"),
    ],
)
def test_bad_config_raises_naming_the_field(kwargs, field) -> None:
    with pytest.raises(ValueError, match=field):
        gym.make(IDS[0], **kwargs)


def test_bad_parameter_dataclasses() -> None:
    with pytest.raises(ValueError, match="mass_per_area_kgpm2"):
        Vehicle(mass_per_area_kgpm2=0.0)
    with pytest.raises(ValueError, match="scale_height_m"):
        ExponentialAtmosphere(scale_height_m=float("nan"))
    with pytest.raises(ValueError, match="task"):
        EnvConfig(task="orbit")
    with pytest.raises(ValueError, match="exponential"):
        nondimensional(Model().with_(atmosphere=US76Atmosphere()))
    with pytest.raises(ValueError, match="shape"):
        decode_observation(np.zeros(4))


def test_paper_constants() -> None:
    m = Model()
    nd = nondimensional(m)
    assert m.vehicle.cl_star == pytest.approx(2 * 0.1 * 1.67)  # C_L* = 2 C_D0 (L/D)max
    cl = m.vehicle.cl_star
    assert cl / (m.vehicle.cd0 + m.vehicle.k_induced * cl**2) == pytest.approx(1.67)
    assert nd.epsilon == pytest.approx(7000.0 / 6.378137e6)
    assert nd.A2 / nd.A1 == pytest.approx(cl / 0.1)


def test_vector_env_dispersed_truth_matches_scalar_envs() -> None:
    """Per-sub-env truth parameters (a Monte Carlo in one vector env) equal separate scalar envs."""
    ld = np.array([1.5, 1.67, 1.8])
    rho = np.array([0.9, 1.0, 1.2])
    truth = Model(vehicle=Vehicle(ld_max=ld), atmosphere=ExponentialAtmosphere(density_scale=rho))
    cfg = EnvConfig(task="cruise", truth=truth)
    venv = aeroassist_env.AeroassistCruiseVectorEnv(num_envs=3, config=cfg)
    vobs, _ = venv.reset(options=PAPER_CRUISE)
    finals = {}
    while len(finals) < 3:
        vobs, _, term, trunc, info = venv.step(gamma_law(vobs))
        for i in np.flatnonzero(term | trunc):
            finals.setdefault(
                int(i),
                (info["velocity_loss_mps"][i], info["residuals"]["cruise_altitude_error_m"][i]),
            )
    for i in range(3):
        one = Model(
            vehicle=Vehicle(ld_max=float(ld[i])),
            atmosphere=ExponentialAtmosphere(density_scale=float(rho[i])),
        )
        _, info, _, _ = fly(
            gym.make(IDS[1], config=EnvConfig(task="cruise", truth=one)), PAPER_CRUISE
        )
        assert finals[i][0] == pytest.approx(info["velocity_loss_mps"], rel=1e-9)
        assert finals[i][1] == pytest.approx(
            info["residuals"]["cruise_altitude_error_m"], rel=1e-6, abs=1e-6
        )
    assert len({round(f[0], 3) for f in finals.values()}) == 3
    with pytest.raises(ValueError, match="num_envs"):
        aeroassist_env.AeroassistCruiseVectorEnv(num_envs=4, config=cfg)
    with pytest.raises(ValueError, match="scalar"):
        gym.make(IDS[1], config=cfg)

"""The cruise altitude (eq. 22b, :mod:`aeroassist_env.cruise_altitude`) against an
independent solution: the paper's condition written out here, (1/2) rho(h) V S C_L*/m = V/r - g/V
with r = R_e + h, g = mu/r^2, solved by bracketing (scipy's brentq) on its logarithm.  Cold
starts with the default iterations, warm starts with one iteration per control step (the envs'
observation target), floats and numpy arrays, per-lane parameters, the US76 atmosphere, the NaN
rule below circular speed, and the scalar env's float event values against the reference
:func:`aeroassist_env.tasks.event_values`."""

from __future__ import annotations

import math

import numpy as np
import pytest

from aeroassist_env.cruise_altitude import cruise_altitude_m
from aeroassist_env.dynamics import rk4_step
from aeroassist_env.inputs import _TARGET_ITERATIONS
from aeroassist_env.params import (
    ExponentialAtmosphere,
    Model,
    Planet,
    US76Atmosphere,
    Vehicle,
)
from aeroassist_env.tasks import (
    EnvConfig,
    event_values,
    float_event_values,
    handoff_graze,
    handoff_graze_float,
)

brentq = pytest.importorskip("scipy.optimize").brentq

SPEEDS = np.linspace(7900.0, 10000.0, 43)  # m/s
TOL_M = 1e-6
MODELS = {
    "exponential": Model(),
    "us76": Model(atmosphere=US76Atmosphere()),
    "other": Model(
        planet=Planet(mu_m3ps2=4.2828e13, radius_m=3.3895e6),
        atmosphere=ExponentialAtmosphere(
            surface_density_kgpm3=0.02, scale_height_m=11100.0, density_scale=1.7
        ),
        vehicle=Vehicle(mass_per_area_kgpm2=150.0, cd0=0.07, ld_max=2.1),
    ),
}


def reference_m(v: float, model: Model) -> float:
    """Eq. (22b) at gamma = 0, eta = -1, solved by bracketing: NaN below circular speed."""
    pl, veh = model.planet, model.vehicle

    def residual(h: float) -> float:  # ln(lift at C_L*) - ln(V/r - g/V)
        r = pl.radius_m + h
        lift = 0.5 * model.atmosphere.density(h, math) * v * veh.cl_star / veh.mass_per_area_kgpm2
        return math.log(lift) - math.log(v / r - pl.mu_m3ps2 / (r * r * v))

    lo, hi = 0.0, 200e3
    while not (v / (pl.radius_m + lo) - pl.mu_m3ps2 / ((pl.radius_m + lo) ** 2 * v)) > 0:
        lo += 1e3  # V below circular speed at lo: start the bracket higher
        if lo >= hi:
            return math.nan
    return brentq(residual, lo, hi, xtol=1e-9, rtol=4 * np.finfo(float).eps, maxiter=500)


def _speeds(model: Model) -> np.ndarray:
    circ = math.sqrt(model.planet.mu_m3ps2 / model.planet.radius_m)  # surface circular speed
    return SPEEDS * circ / 7905.4


@pytest.mark.parametrize("name", list(MODELS))
def test_cold_start_matches_an_independent_solution(name: str) -> None:
    model = MODELS[name]
    vs = _speeds(model)
    ref = np.array([reference_m(v, model) for v in vs])
    assert np.all(np.isfinite(ref)) and np.all((ref > 40e3) & (ref < 130e3))
    floats = np.array([cruise_altitude_m(float(v), model, math) for v in vs])
    arrays = cruise_altitude_m(vs, model, np)
    np.testing.assert_allclose(floats, ref, rtol=0, atol=TOL_M)
    np.testing.assert_allclose(arrays, ref, rtol=0, atol=TOL_M)


@pytest.mark.parametrize("name", ["exponential", "other"])
def test_warm_start_one_iteration_per_control_step(name: str) -> None:
    """The envs' observation target: one step per control step, warm-started from the last.

    The speed falls from 10 to 7.9 km/s at three times the deceleration of the max-L/D glide
    (drag = lift / (L/D)max, lift = V^2/r - g at the cruise altitude: 2-4 m/s per 1 s step at
    9-10 km/s, ~0.1 m/s near circular speed, where the altitude moves fastest with V), and by
    a 10 m/s step throughout the range of the cruise task (8.8-9.2 km/s entries)."""
    model = MODELS[name]
    assert _TARGET_ITERATIONS == 1
    pl, veh = model.planet, model.vehicle
    vs = _speeds(model)
    v, v_end = vs[-1], vs[0]
    h = cruise_altitude_m(v, model, math)  # the reset: a cold start, default iterations
    h_arr = np.array([h])
    worst, n = 0.0, 0
    while v > v_end:
        r = pl.radius_m + h
        decel = (v * v / r - pl.mu_m3ps2 / (r * r)) / veh.ld_max
        v -= 3.0 * decel * 1.0
        h = cruise_altitude_m(v, model, math, h, _TARGET_ITERATIONS)
        h_arr = cruise_altitude_m(np.array([v]), model, np, h_arr, _TARGET_ITERATIONS)
        if n % 25 == 0:
            ref = reference_m(v, model)
            worst = max(worst, abs(h - ref), abs(float(h_arr[0]) - ref))
        n += 1
    assert n > 500
    assert worst < TOL_M, worst
    circ = math.sqrt(pl.mu_m3ps2 / pl.radius_m)
    v = 9300.0 * circ / 7905.4
    h = cruise_altitude_m(v, model, math)
    for _ in range(100):  # 10 m/s steps (a hard pull), 9.3 -> 8.3 km/s (scaled)
        v -= 10.0 * circ / 7905.4
        h = cruise_altitude_m(v, model, math, h, _TARGET_ITERATIONS)
        assert abs(h - reference_m(v, model)) < TOL_M


def test_us76_warm_start_converges_within_a_few_iterations() -> None:
    """Piecewise-exponential US76: a warm start crossing a table node needs a second step; the
    events' three iterations from the current altitude converge."""
    model = MODELS["us76"]
    for v in _speeds(model)[::3]:
        ref = reference_m(v, model)
        for guess in (ref - 3000.0, ref - 400.0, ref + 700.0, ref + 4000.0):
            assert abs(cruise_altitude_m(v, model, math, guess, 3) - ref) < TOL_M


def test_per_lane_parameters() -> None:
    """Model parameters as per-lane arrays (a dispersed truth in the vector env)."""
    scales = np.array([0.5, 1.0, 2.0, 1.3])
    mass = np.array([300.0, 250.0, 350.0, 300.0])
    model = Model(
        atmosphere=ExponentialAtmosphere(density_scale=scales),
        vehicle=Vehicle(mass_per_area_kgpm2=mass),
    )
    vs = np.array([8200.0, 8700.0, 9200.0, 9900.0])
    got = cruise_altitude_m(vs, model, np)
    for i in range(4):
        lane = Model(
            atmosphere=ExponentialAtmosphere(density_scale=float(scales[i])),
            vehicle=Vehicle(mass_per_area_kgpm2=float(mass[i])),
        )
        assert abs(got[i] - reference_m(float(vs[i]), lane)) < TOL_M
        assert abs(cruise_altitude_m(float(vs[i]), lane, math) - got[i]) < 1e-8


@pytest.mark.parametrize("name", list(MODELS))
def test_nan_below_circular_speed(name: str) -> None:
    model = MODELS[name]
    pl = model.planet
    v_circ_surface = math.sqrt(pl.mu_m3ps2 / pl.radius_m)
    # Below circular speed at every altitude up to 200 km (0.984 of the surface's, on Earth).
    slow = [0.5 * v_circ_surface, 0.9 * v_circ_surface, 0.98 * v_circ_surface]
    for v in slow:
        assert math.isnan(cruise_altitude_m(v, model, math))
        for guess in (40e3, 70e3, 130e3):
            assert math.isnan(cruise_altitude_m(v, model, math, guess, 1))
    arr = cruise_altitude_m(np.array(slow + [8700.0]), model, np)
    assert np.isnan(arr[:3]).all() and np.isfinite(arr[3])
    # The need (V/r - g/V) <= 0 at the iterate: NaN there, also where a root exists higher up.
    v = math.sqrt(pl.mu_m3ps2 / (pl.radius_m + 70e3)) * 0.999
    assert math.isnan(cruise_altitude_m(v, model, math, 70e3, 8))
    assert math.isnan(cruise_altitude_m(np.array([v]), model, np, 70e3, 8)[0])


def test_vacuum_has_no_cruise_altitude() -> None:
    model = Model(atmosphere=ExponentialAtmosphere(density_scale=0.0))
    assert math.isnan(cruise_altitude_m(8700.0, model, math))
    with np.errstate(all="raise"):
        assert np.isnan(cruise_altitude_m(np.array([8700.0]), model, np)).all()


def test_other_atmospheres_fall_back_to_the_density_method() -> None:
    class Scaled(ExponentialAtmosphere):  # any atmosphere known only by density()
        def density(self, altitude_m, xp=np):
            return 1.1 * super().density(altitude_m, xp)

    model = Model(atmosphere=Scaled())
    ref_model = Model(atmosphere=ExponentialAtmosphere(density_scale=1.1))
    for v in (8200.0, 9100.0):
        assert cruise_altitude_m(v, model, math) == pytest.approx(
            reference_m(v, ref_model), abs=1e-5
        )
        assert cruise_altitude_m(np.array([v]), model, np)[0] == pytest.approx(
            reference_m(v, ref_model), abs=1e-5
        )


STOPS = ["handoff", "apex", "first-upward"]


@pytest.mark.parametrize("truth", ["exponential", "us76"])
@pytest.mark.parametrize("stop", STOPS)
def test_float_event_values_equal_event_values(stop: str, truth: str) -> None:
    """The scalar env's events (tasks.float_event_values) equal tasks.event_values exactly, on
    states around the hand-off set and far from it."""
    cfg = EnvConfig(task="cruise", cruise_stop=stop, truth=MODELS[truth])
    fn = float_event_values(cfg)
    rng = np.random.default_rng(1)
    for _ in range(400):
        v = float(rng.uniform(7800.0, 10500.0))
        hc = cruise_altitude_m(v, cfg.truth_model, math)
        h = float((hc if math.isfinite(hc) else 70e3) + rng.choice([1, 100, 1e4]) * rng.normal())
        g = float(rng.choice([1e-3, 1e-2]) * rng.normal())
        state = (1e5, v, g, h)
        assert fn(state, math.nan) == event_values(state, cfg, math.nan, cfg.truth_model)
    pull = EnvConfig(task="pullup")
    assert float_event_values(pull)((0.0, 8e3, 0.01, 7e4), 8e4) == event_values(
        (0.0, 8e3, 0.01, 7e4), pull, 8e4
    )


def test_float_graze_equals_numpy_graze() -> None:
    """tasks.handoff_graze_float (the scalar env) against tasks.handoff_graze (numpy)."""
    cfg = EnvConfig(task="cruise", cruise_fpa_tol_rad=2e-4)  # thin band: grazes are common
    truth = cfg.truth_model
    rng = np.random.default_rng(2)
    hits = 0
    for _ in range(300):
        v = float(rng.uniform(8300.0, 9300.0))
        hc = cruise_altitude_m(v, truth, math)
        s0 = (0.0, v, float(rng.normal(0.0, 5e-4)), hc + float(rng.normal(0.0, 600.0)))
        eta = float(rng.uniform(-3.0, 3.0))
        s1 = rk4_step(s0, eta, 1.0, truth, math)
        got = handoff_graze_float(s0, s1, eta, 1.0, cfg, truth)
        want = handoff_graze(
            tuple(np.array([x]) for x in s0),
            tuple(np.array([x]) for x in s1),
            np.array([eta]),
            1.0,
            cfg,
            truth,
        )[0]
        assert math.isnan(got) == math.isnan(want)
        if not math.isnan(got):
            hits += 1
            assert got == pytest.approx(want, rel=1e-12)
    assert hits >= 5


def test_float_crossing_location_equals_numpy() -> None:
    """The scalar env's float twin of dynamics.locate_crossing (the same Illinois iteration)."""
    from aeroassist_env.dynamics import locate_crossing
    from aeroassist_env.env import _locate_crossing_float

    cfg = EnvConfig(task="cruise")
    truth = cfg.truth_model
    fn = float_event_values(cfg)
    rng = np.random.default_rng(3)
    checked = 0
    for _ in range(600):  # near the hand-off set: the margin, top-of-climb, overshoot events
        v = float(rng.uniform(8300.0, 9300.0))
        h = cruise_altitude_m(v, truth, math) + float(rng.uniform(-1500.0, 1500.0))
        s0 = (0.0, v, float(rng.normal(0.0, 3e-3)), h)
        eta = float(rng.uniform(-3.0, 3.0))
        s1 = rk4_step(s0, eta, 1.0, truth, math)
        e0, e1 = fn(s0, math.nan), fn(s1, math.nan)
        for i in range(len(e0)):
            if not e0[i] < 0.0 <= e1[i]:
                continue
            tau, state = _locate_crossing_float(
                s0, eta, 1.0, lambda s, i=i: fn(s, math.nan)[i], truth
            )
            tau_a, state_a = locate_crossing(
                tuple(np.array([x]) for x in s0),
                np.array([eta]),
                1.0,
                lambda s, i=i: event_values(s, cfg, np.nan, truth)[i],
                truth,
            )
            assert tau == pytest.approx(tau_a[0], rel=1e-12, abs=1e-15)
            for x, y in zip(state, state_a, strict=True):
                assert x == pytest.approx(y[0], rel=1e-12, abs=1e-15)
            checked += 1
    assert checked >= 10

"""The vector env's compiled step (``backend="numba"``, :mod:`aeroassist_env.kernel`) against
its numpy reference (``backend="numpy"``): the same observations, rewards, flags, reasons and
``info`` over episodes with many autoresets, on every task and stopping rule, a dispersed truth
and several RK4 steps per control step; the kernel's restated physics against the project's
one definition (:func:`aeroassist_env.dynamics.eom`,
:func:`~aeroassist_env.cruise_altitude.cruise_altitude_m`); the backend choice and its errors;
no numba at ``import aeroassist_env``."""

from __future__ import annotations

import math
import os
import subprocess
import sys

import gymnasium as gym
import numpy as np
import pytest

from aeroassist_env.cruise_altitude import cruise_altitude_m
from aeroassist_env.dynamics import eom, rk4_step
from aeroassist_env.params import ExponentialAtmosphere, Model, Planet, Vehicle
from aeroassist_env.registration import ENV_ID
from aeroassist_env.tasks import CRUISE_V0_KWARGS, REASONS, EnvConfig
from aeroassist_env.vector_env import AeroassistVectorEnv, _param_rows

numba = pytest.importorskip("numba")
kernel = pytest.importorskip("aeroassist_env.kernel")

RTOL = 1e-9


def _row(model: Model) -> np.ndarray:
    return _param_rows(model, 1)[0]


MODELS = [
    Model(),
    Model(
        planet=Planet(mu_m3ps2=4.2828e13, radius_m=3.3895e6),
        atmosphere=ExponentialAtmosphere(
            surface_density_kgpm3=0.02, scale_height_m=11100.0, density_scale=1.7
        ),
        vehicle=Vehicle(mass_per_area_kgpm2=150.0, cd0=0.07, ld_max=2.1, eta_max=2.0),
    ),
]


@pytest.mark.parametrize("model", MODELS, ids=["earth", "other"])
def test_kernel_eom_and_rk4_equal_dynamics(model) -> None:
    """The kernel restates eqs. (1); it must equal dynamics.eom / rk4_step (xp=math)."""
    rng = np.random.default_rng(5)
    p = _row(model)
    worst = 0.0
    for _ in range(300):
        s = (
            float(rng.uniform(0, 3e6)),
            float(rng.uniform(500.0, 12e3)),
            float(rng.uniform(-1.5, 1.5)),
            float(rng.uniform(40e3, 200e3)),
        )
        eta = float(rng.uniform(-3, 3))
        dt = float(rng.uniform(0.01, 1.0))
        want = eom(s, eta, model, math)
        got = kernel.eom(s[1], s[2], s[3], eta, *p[:8])
        want4 = rk4_step(s, eta, dt, model, math)
        got4 = kernel.rk4(*s, eta, dt, p)
        for w, g in zip(want + want4, got + got4, strict=True):
            assert g == pytest.approx(w, rel=1e-12, abs=1e-300)
            worst = max(worst, abs(g - w) / max(abs(w), 1e-300))
    assert worst < 1e-12


def test_kernel_cruise_altitude_equals_tasks() -> None:
    """The kernel's cruise altitude (22b) equals cruise_altitude_m (numpy), NaN where
    there is none (below circular speed)."""
    rng = np.random.default_rng(6)
    for model in MODELS:
        p = _row(model)
        vc = model.planet.circular_velocity_mps
        for iterations in (1, 3, 8):
            for _ in range(200):
                v = float(rng.uniform(0.95 * vc, 1.5 * vc))
                guess = float(rng.uniform(20e3, 120e3))
                want = cruise_altitude_m(np.array([v]), model, np, np.array([guess]), iterations)
                got = kernel.cruise_altitude(v, guess, iterations, p)
                want = float(np.asarray(want).reshape(-1)[0])
                if math.isnan(want):
                    assert math.isnan(got), (v, guess, iterations)
                else:
                    assert got == pytest.approx(want, rel=RTOL, abs=1e-6), (v, guess, iterations)
    # Below circular speed: no cruise altitude.
    assert math.isnan(kernel.cruise_altitude(5000.0, 70e3, 8, _row(Model())))


def _policy(n: int, seed: int):
    """Smooth random actions, different per lane (varied ends: exits, crashes, skips, hand-offs,
    apexes, overshoots)."""
    rng = np.random.default_rng(seed)
    freq = rng.uniform(0.005, 0.08, n)
    phase = rng.uniform(0, 2 * np.pi, n)
    bias = rng.uniform(-0.6, 0.6, n)

    def act(k: int) -> np.ndarray:
        a = bias + 0.8 * np.sin(freq * k + phase) + 0.1 * rng.standard_normal(n)
        return a.reshape(n, 1).astype(np.float32)

    return act


def _assert_info_equal(a: dict, b: dict, where: str) -> None:
    assert list(a) == list(b), where
    for key in a:
        x, y = a[key], b[key]
        if isinstance(x, dict):
            _assert_info_equal(x, y, f"{where} residuals")
            continue
        assert x.dtype == y.dtype and x.shape == y.shape, (where, key)
        if x.dtype.kind == "f":
            np.testing.assert_allclose(x, y, rtol=RTOL, atol=1e-9, err_msg=f"{where} {key}")
        else:
            assert np.array_equal(x, y), (where, key, x, y)


CASES = {
    "pullup": ("pullup", {}),
    "cruise-v1": ("cruise", {}),
    "cruise-v0": ("cruise", dict(CRUISE_V0_KWARGS)),
    "cruise-first-upward": ("cruise", {"cruise_stop": "first-upward"}),
    "pullup-substeps-time-limit": (
        "pullup",
        {"control_dt_s": 2.0, "rk4_substeps": 3, "max_episode_steps": 150, "max_time_s": 250.0},
    ),
    "cruise-dispersed": (
        "cruise",
        {
            "config": EnvConfig(
                task="cruise",
                truth=Model(
                    vehicle=Vehicle(ld_max=np.linspace(1.4, 1.9, 12)),
                    atmosphere=ExponentialAtmosphere(density_scale=np.linspace(0.7, 1.4, 12)),
                ),
            )
        },
    ),
    "pullup-dispersed-density": ("pullup", {"density_scale": np.linspace(0.5, 2.0, 12)}),
    "pullup-fixed-exit": ("pullup", {"exit_altitude_m": 80e3, "max_time_s": 300.0}),
}


def _run_both(case: str, task: str, kwargs: dict, n: int = 12, steps: int = 450):
    """Step a numba and a numpy env side by side; assert equal; return (ends, reasons)."""
    envs = [AeroassistVectorEnv(n, task, backend=b, **kwargs) for b in ("numba", "numpy")]
    assert [e.backend for e in envs] == ["numba", "numpy"]
    outs = [e.reset(seed=11) for e in envs]
    np.testing.assert_array_equal(outs[0][0], outs[1][0])
    _assert_info_equal(outs[0][1], outs[1][1], "reset")
    act = _policy(n, 3)
    ends, reasons = 0, set()
    for k in range(steps):
        if k == 300:  # a user reset mid-run, with per-lane options, clears pending autoresets
            opts = {"entry_altitude_m": np.linspace(72e3, 98e3, n)}
            outs = [e.reset(seed=12, options=opts) for e in envs]
            np.testing.assert_array_equal(outs[0][0], outs[1][0])
        a = act(k)
        (o1, r1, te1, tr1, i1), (o2, r2, te2, tr2, i2) = (e.step(a) for e in envs)
        where = f"{case} step {k}"
        np.testing.assert_array_equal(te1, te2, err_msg=where)
        np.testing.assert_array_equal(tr1, tr2, err_msg=where)
        assert o1.dtype == o2.dtype == np.float32 and o1.shape == o2.shape == (n, 5)
        # float32 of values equal to 1e-9: at most one float32 rounding apart.
        np.testing.assert_allclose(o1, o2, rtol=2e-7, atol=1e-7, err_msg=where)
        np.testing.assert_allclose(r1, r2, rtol=RTOL, atol=1e-12, err_msg=where)
        _assert_info_equal(i1, i2, where)
        done = te1 | tr1
        ends += int(done.sum())
        if done.any():
            reasons |= set(i1["reason"][done])
    for name in ("_state", "_time_s", "_target", "_max_abs_eta", "_events"):
        for x, y in zip(
            np.atleast_2d(getattr(envs[0], name)),
            np.atleast_2d(getattr(envs[1], name)),
            strict=True,
        ):
            np.testing.assert_allclose(x, y, rtol=RTOL, atol=1e-9, err_msg=name)
    assert reasons <= set(REASONS[1:])
    return ends, reasons


@pytest.mark.parametrize("case", list(CASES))
def test_compiled_step_equals_numpy_reference(case) -> None:
    task, kwargs = CASES[case]
    n = 12
    ends, reasons = _run_both(case, task, kwargs, n)
    assert ends >= n, ends  # many autoresets
    assert len(reasons) >= 2, reasons


def test_compiled_step_equals_numpy_through_a_graze(monkeypatch) -> None:
    """A thin flight-path-angle band: the hand-off set is passed through inside a step (both
    ends outside it), found by the graze test, in both envs alike."""
    import aeroassist_env.vector_step_numpy as numpy_step

    found = []
    graze = numpy_step.handoff_graze

    def counting(*args, **kwargs):
        out = graze(*args, **kwargs)
        found.append(int(np.isfinite(out).sum()))
        return out

    monkeypatch.setattr(numpy_step, "handoff_graze", counting)
    ends, reasons = _run_both("graze", "cruise", {"cruise_fpa_tol_rad": 2e-5})
    assert sum(found) >= 1 and "cruise" in reasons, (found, reasons)


def _assert_identical(a, b, where: str) -> None:
    """Bit-identical (NaN where NaN), recursively through the info dicts."""
    if isinstance(a, dict):
        assert list(a) == list(b), where
        for key in a:
            _assert_identical(a[key], b[key], f"{where} {key}")
        return
    assert a.dtype == b.dtype and a.shape == b.shape, where
    assert np.array_equal(a, b, equal_nan=a.dtype.kind == "f"), where


@pytest.mark.parametrize("case", ["pullup", "cruise-v1", "cruise-dispersed"])
def test_threaded_step_is_identical_to_serial(case) -> None:
    """num_threads=2 (the parallel kernel) gives bit-identical results to the serial kernel,
    over episodes with autoresets, and leaves numba's thread count as it found it."""
    task, kwargs = CASES[case]
    n = 12
    envs = [AeroassistVectorEnv(n, task, backend="numba", num_threads=k, **kwargs) for k in (1, 2)]
    assert [e.num_threads for e in envs] == [1, 2]
    outs = [e.reset(seed=11) for e in envs]
    _assert_identical(outs[0][0], outs[1][0], "reset obs")
    act = _policy(n, 3)
    before = numba.get_num_threads()
    ends = 0
    for k in range(300):
        a = act(k)
        o1, o2 = (e.step(a) for e in envs)
        assert numba.get_num_threads() == before
        for j, (x, y) in enumerate(zip(o1, o2, strict=True)):
            _assert_identical(x, y, f"{case} step {k} item {j}")
        ends += int((o1[2] | o1[3]).sum())
    assert ends >= n, ends
    for name in ("_state", "_time_s", "_target", "_max_abs_eta", "_events"):
        for x, y in zip(
            np.atleast_2d(getattr(envs[0], name)),
            np.atleast_2d(getattr(envs[1], name)),
            strict=True,
        ):
            _assert_identical(x, y, name)


def test_output_buffers_held_are_never_overwritten() -> None:
    """The compiled step recycles output arrays only once nothing references them: arrays
    (and views of them) kept by the caller keep their values; dropped ones are reused."""
    n = 12
    venv = AeroassistVectorEnv(n, "cruise", backend="numba")
    venv.reset(seed=0)
    act = _policy(n, 3)
    kept = []
    for k in range(120):
        out = venv.step(act(k))
        if k % 7 == 0:  # keep the whole tuple, a view, or one array of the info dict
            held = [out, out[1][2:5], out[4]["altitude_m"]]
            if "reason" in out[4]:
                held.append(out[4]["residuals"]["cruise_altitude_m"])
            snap = [
                (o, np.copy(o))
                for o in (out[0], out[1], out[2], out[3], *held[1:], *out[4].values())
                if isinstance(o, np.ndarray)
            ]
            kept.append((held, snap))
        del out
    for _, snap in kept:
        for arr, copy in snap:
            assert np.array_equal(arr, copy, equal_nan=arr.dtype.kind == "f")
    # Dropped outputs are recycled: once nothing holds them, the same arrays come back.
    del kept, snap, held
    ids = []
    for k in range(4):
        out = venv.step(act(k))
        ids.append((id(out[0]), id(out[1])))
        del out
    assert ids[0] == ids[1] == ids[2] == ids[3]


def test_num_threads_choice_and_errors() -> None:
    top = numba.config.NUMBA_NUM_THREADS
    assert AeroassistVectorEnv(2, backend="numba").num_threads == 1
    assert AeroassistVectorEnv(2, backend="numba", num_threads=1).num_threads == 1
    assert AeroassistVectorEnv(2, backend="numba", num_threads=top).num_threads == top
    venv = gym.make_vec(
        ENV_ID["pullup"], num_envs=2, vectorization_mode="vector_entry_point", num_threads=top
    )
    assert venv.unwrapped.num_threads == top
    for bad in (0, -1, top + 1, 1.5, True, "2"):
        with pytest.raises(ValueError, match=rf"num_threads.*1\.\.{top}"):
            AeroassistVectorEnv(2, backend="numba", num_threads=bad)
    # The numpy backend has no threads: accepted (validated), no effect.
    assert AeroassistVectorEnv(2, backend="numpy", num_threads=2).num_threads == 1
    with pytest.raises(ValueError, match="num_threads"):
        AeroassistVectorEnv(2, backend="numpy", num_threads=0)


def test_backend_choice_and_errors(monkeypatch) -> None:
    assert AeroassistVectorEnv(2).backend == "numba"  # auto: numba importable, supported
    assert AeroassistVectorEnv(2, backend="numpy").backend == "numpy"
    venv = gym.make_vec(
        ENV_ID["cruise"], num_envs=2, vectorization_mode="vector_entry_point", backend="numpy"
    )
    assert venv.unwrapped.backend == "numpy"
    with pytest.raises(ValueError, match=r"backend.*'auto', 'numba', 'numpy'.*'cuda'"):
        AeroassistVectorEnv(2, backend="cuda")
    with pytest.raises(ValueError, match="backend"):
        AeroassistVectorEnv(2, backend=None)
    # US76 truth: not compiled; auto falls back, an explicit numba request says why.
    assert AeroassistVectorEnv(2, atmosphere="us76").backend == "numpy"
    with pytest.raises(ValueError, match=r"backend='numba'.*US76Atmosphere"):
        AeroassistVectorEnv(2, atmosphere="us76", backend="numba")
    monkeypatch.setenv("AEROASSIST_BACKEND", "numpy")
    assert AeroassistVectorEnv(2).backend == "numpy"
    assert AeroassistVectorEnv(2, backend="numba").backend == "numba"  # explicit wins
    monkeypatch.setenv("AEROASSIST_BACKEND", "gpu")
    with pytest.raises(ValueError, match="AEROASSIST_BACKEND"):
        AeroassistVectorEnv(2)


def test_us76_truth_falls_back_and_flies() -> None:
    venv = AeroassistVectorEnv(3, "cruise", atmosphere="us76")
    assert venv.backend == "numpy"
    venv.reset(seed=0)
    for _ in range(5):
        obs, *_ = venv.step(np.zeros((3, 1)))
    assert np.all(np.isfinite(obs))


def test_compiled_step_checks_actions() -> None:
    venv = AeroassistVectorEnv(2, backend="numba")
    venv.reset(seed=0)
    with pytest.raises(ValueError, match="finite"):
        venv.step(np.array([[0.0], [np.nan]]))
    with pytest.raises(ValueError, match="shape"):
        venv.step(np.zeros((3, 1)))
    with pytest.raises(ValueError, match="actions"):
        venv.step("up")


def test_no_numba_at_import() -> None:
    code = (
        "import sys, aeroassist_env, gymnasium as gym;"
        "assert 'numba' not in sys.modules and 'aeroassist_env.kernel' not in sys.modules;"
        "v = aeroassist_env.AeroassistVectorEnv(2, backend='numpy');"
        "assert 'numba' not in sys.modules, 'numpy backend imported numba'"
    )
    env = dict(os.environ)
    env.pop("AEROASSIST_BACKEND", None)
    subprocess.run([sys.executable, "-c", code], check=True, env=env)

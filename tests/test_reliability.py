"""Reliability (issue 11): bad input is a ValueError naming the field and its allowed range, a
physical state never raises from deep inside numpy/math, and no result is left half-written.

One section per item of the issue, then a bounded fuzz test of both envs (scalar and vector,
pull-up and cruise v1) with random, extreme and ill-typed actions, entries and constructor
arguments.
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

from aeroassist_env import EnvConfig, ExponentialAtmosphere, Model, Vehicle
from aeroassist_env.config import MAX_RK4_STEP_S, EntryEnvelope
from aeroassist_env.env import AeroassistCruiseEnv, AeroassistEnv, AeroassistPullUpEnv
from aeroassist_env.registration import ENV_ID
from aeroassist_env.tasks import REASONS
from aeroassist_env.vector_env import (
    AeroassistCruiseVectorEnv,
    AeroassistPullUpVectorEnv,
    AeroassistVectorEnv,
)

PULLUP, CRUISE = ENV_ID["pullup"], ENV_ID["cruise"]
PAPER_PULLUP = {"entry_altitude_m": 90e3, "entry_velocity_mps": 8200.0, "entry_fpa_rad": -0.02}
# The issue's case: a near-vertical entry at low speed, far off the paper's envelope.
STEEP = {"entry_altitude_m": 97189.59, "entry_velocity_mps": 4119.82, "entry_fpa_rad": -1.377}


def _vec(task: str, n: int, **kwargs) -> AeroassistVectorEnv:
    cls = AeroassistPullUpVectorEnv if task == "pullup" else AeroassistCruiseVectorEnv
    return cls(num_envs=n, **kwargs)


def _scalar(task: str, **kwargs) -> AeroassistEnv:
    cls = AeroassistPullUpEnv if task == "pullup" else AeroassistCruiseEnv
    return cls(**kwargs)


def _fly_constant(env, options, action: float, max_steps: int = 5000) -> dict:
    env.reset(options=options)
    for _ in range(max_steps):
        _, _, term, trunc, info = env.step(np.array([action], dtype=np.float32))
        if term or trunc:
            return info
    raise AssertionError("episode did not end")


# --- 1. large control steps: bounded, and a breakdown is the same "crash" in both envs -------


def test_rk4_step_is_bounded_with_the_reason():
    with pytest.raises(ValueError, match=r"RK4 step.*<= 1 s.*rk4_substeps to >= 60"):
        gym.make(PULLUP, control_dt_s=60.0)
    with pytest.raises(ValueError, match="rk4_substeps"):
        AeroassistPullUpVectorEnv(num_envs=2, control_dt_s=2.0)
    # Holding the action for 60 s stays possible, integrated in 1 s steps.
    env = gym.make(PULLUP, control_dt_s=60.0, rk4_substeps=60)
    assert env.unwrapped.config.control_dt_s / env.unwrapped.config.rk4_substeps == 1.0


def test_issue_case_ends_as_the_same_physical_crash_in_both_envs():
    """The issue's entry at a 60 s hold: the vehicle falls to the 40 km floor in 14 s (not a
    'crash' located at 97 km at t = 6e-11 s, nor an OverflowError)."""
    kwargs = {"control_dt_s": 60.0, "rk4_substeps": 60}
    info = _fly_constant(_scalar("pullup", **kwargs), STEEP, -1.0)
    venv = _vec("pullup", 1, **kwargs)
    venv.reset(options=STEEP)
    _, _, term, _, vinfo = venv.step(np.array([[-1.0]]))
    assert term[0] and info["reason"] == vinfo["reason"][0] == "crash"
    assert info["altitude_m"] == pytest.approx(40e3, abs=1e-3)
    assert 13.0 < info["time_s"] < 15.0
    for key in ("altitude_m", "velocity_mps", "fpa_rad", "time_s"):
        assert info[key] == pytest.approx(vinfo[key][0], rel=1e-12, abs=1e-9), key


@pytest.mark.parametrize("task", ["pullup", "cruise"])
def test_integration_breakdown_is_a_crash_in_both_envs_not_a_math_error(task):
    """A truth 1e8 times denser than nominal (reachable through EnvConfig.truth): the first
    RK4 step overflows.  The scalar env raised OverflowError (math) where the vector env
    (numpy inf) ended the episode as a crash; both now end it as a crash, at the same state."""
    truth = Model(atmosphere=ExponentialAtmosphere(density_scale=1e8))
    cfg = EnvConfig(task=task, truth=truth)
    options = {"entry_altitude_m": 90e3, "entry_velocity_mps": 8000.0, "entry_fpa_rad": -0.3}
    info = _fly_constant(_scalar(task, config=cfg), options, 1.0)
    venv = _vec(task, 2, config=cfg)
    obs, _ = venv.reset(options=options)
    obs, reward, term, _, vinfo = venv.step(np.ones((2, 1)))
    assert info["reason"] == "crash" and list(vinfo["reason"]) == ["crash", "crash"]
    assert np.all(np.isfinite(obs)) and np.all(np.isfinite(reward))
    assert info["altitude_m"] == vinfo["altitude_m"][0] == 90e3  # the last computable state


def test_rk4_error_at_the_bound_is_small_and_grows_beyond_it():
    """The measurement behind MAX_RK4_STEP_S, on two entries (constant eta = +-eta_max, against
    0.01 s steps): the paper's 90 km pull-up and a near-vertical 15 km/s plunge."""
    plunge = {"entry_altitude_m": 97e3, "entry_velocity_mps": 15000.0, "entry_fpa_rad": -1.377}

    def loss(options, action, step, substeps=1):
        env = _scalar("pullup", control_dt_s=step * substeps, rk4_substeps=substeps)
        return _fly_constant(env, options, action)["velocity_loss_mps"]

    assert MAX_RK4_STEP_S == 1.0
    for action in (1.0, -1.0):
        ref = loss(PAPER_PULLUP, action, 0.01, 100)
        assert abs(loss(PAPER_PULLUP, action, 1.0) - ref) < 0.05
    ref = loss(plunge, -1.0, 0.01, 100)
    assert abs(loss(plunge, -1.0, 1.0) - ref) < 3.0
    assert abs(loss(plunge, -1.0, 0.5, 2) - ref) < 0.5  # 0.5 s steps: error / 16
    # What the bound rules out (the env refuses such configs, so RK4 directly): the same
    # plunge over 4 s (97 -> 38 km), speed error vs 1 ms steps: 0.15 / 3.2 / 58 m/s at 0.5 /
    # 1 / 2 s steps (step^4).
    from aeroassist_env.dynamics import rk4_step

    def speed_after_4s(step):
        s = (0.0, 15000.0, -1.377, 97e3)
        for _ in range(round(4.0 / step)):
            s = rk4_step(s, -3.0, step, Model(), math)
        return s[1]

    ref = speed_after_4s(0.001)
    assert abs(speed_after_4s(1.0) - ref) < 5.0 < 30.0 < abs(speed_after_4s(2.0) - ref)


# --- 2. actions: only real numbers of the right size -------------------------------------------

BAD_ACTIONS = [
    "0.5",
    b"0.5",
    0.5 + 1j,
    np.array([0.5 + 1j]),
    {"eta": 0.5},
    None,
    True,
    np.array([True]),
    np.array(["0.5"]),
    np.array([0.5], dtype=object),
    [0.5, "x"],
    [[0.5], [0.5, 0.1]],  # ragged
    object(),
]


@pytest.mark.parametrize("action", BAD_ACTIONS, ids=lambda a: type(a).__name__ + repr(a)[:12])
@pytest.mark.parametrize("task", ["pullup", "cruise"])
def test_ill_typed_actions_raise_value_error(task, action):
    env = _scalar(task)
    obs0, _ = env.reset(seed=1)
    with pytest.raises(ValueError, match=r"action must be a real number .*shape \(1,\)"):
        env.step(action)
    # Nothing moved: a valid step still works from the reset state.
    assert env.unwrapped._time_s == 0.0
    env.step(np.array([0.1], dtype=np.float32))
    venv = _vec(task, 2)
    venv.reset(seed=1)
    with pytest.raises(ValueError, match=r"actions must be real numbers.*\(2, 1\)"):
        venv.step(_batch_of(action))


def _batch_of(action):
    """Two copies of an action as the vector env would get them (typed where numpy can)."""
    try:
        return np.array([action, action])
    except ValueError:  # ragged
        return [action, action]


@pytest.mark.parametrize(
    "action", [np.zeros(0), np.zeros(2), np.zeros((1, 2)), [0.1, 0.2]], ids=repr
)
def test_wrong_size_actions_raise_naming_the_shape(action):
    env = _scalar("pullup")
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"shape \(1,\)"):
        env.step(action)
    venv = _vec("pullup", 3)
    venv.reset(seed=0)
    with pytest.raises(ValueError, match=r"shape \(3, 1\)"):
        venv.step(np.zeros((2, 1)))


def test_real_actions_of_any_numeric_type_are_accepted():
    etas = []
    for action in (0.5, 1, np.float64(0.5), np.array([0.5]), [0.5], np.array([[0.5]]), 7):
        env = _scalar("pullup")
        env.reset(seed=0)
        etas.append(env.step(action)[4]["eta"])
    assert etas == [1.5, 3.0, 1.5, 1.5, 1.5, 1.5, 3.0]  # eta = clip(action) * eta_max
    venv = _vec("pullup", 2)
    venv.reset(seed=0)
    assert list(venv.step([0.5, -2])[4]["eta"]) == [1.5, -3.0]
    assert list(venv.step(np.array([[1], [0]], dtype=np.int64))[4]["eta"]) == [3.0, 0.0]


# --- 3. reset options: size-1 lists and arrays are scalars ---------------------------------------


@pytest.mark.parametrize(
    "value", [[90e3], np.array([90e3]), np.array(90e3), 90000, np.int64(90000)]
)
def test_size_one_options_are_accepted(value):
    env = _scalar("pullup")
    obs, info = env.reset(options={**PAPER_PULLUP, "entry_altitude_m": value})
    ref, _ = _scalar("pullup").reset(options=PAPER_PULLUP)
    assert info["altitude_m"] == 90e3 and isinstance(info["altitude_m"], float)
    np.testing.assert_array_equal(obs, ref)
    venv = _vec("pullup", 2)
    _, vinfo = venv.reset(options={**PAPER_PULLUP, "entry_altitude_m": value})
    assert list(vinfo["altitude_m"]) == [90e3, 90e3]


@pytest.mark.parametrize(
    "value,needle",
    [
        ([90e3, 91e3], "size-1"),
        (np.zeros((2, 2)), "size-1"),
        ([], "size-1"),
        ("90e3", "real number"),
        (True, "real number"),
        (90e3 + 0j, "real number"),
        ({"h": 90e3}, "real number"),
        (None, "real number"),
    ],
)
def test_ill_typed_options_raise_naming_the_field(value, needle):
    env = _scalar("pullup")
    with pytest.raises(ValueError, match=f"entry_altitude_m must be .*{needle}"):
        env.reset(options={"entry_altitude_m": value})
    venv = _vec("pullup", 3)
    with pytest.raises(ValueError, match="entry_altitude_m"):
        venv.reset(options={"entry_altitude_m": value if needle != "size-1" else np.zeros(2)})
    # A per-sub-env array of the right length is fine.
    _, info = venv.reset(options={"entry_altitude_m": [80e3, 85e3, 90e3]})
    assert list(info["altitude_m"]) == [80e3, 85e3, 90e3]
    with pytest.raises(ValueError, match="reset options must be a dict"):
        env.reset(options=[("entry_altitude_m", 90e3)])


# --- 4. constructor arguments: types and ranges at construction ----------------------------------


@pytest.mark.parametrize(
    "kwargs,field",
    [
        ({"envelope": "x"}, "envelope"),
        ({"config": 3}, "config"),
        ({"nominal": {}}, "nominal"),
        ({"truth": 3}, "truth"),
        ({"density_scale": 1e5}, r"density_scale must be a real number in \(0, 10\]"),
        ({"density_scale": 0.0}, "density_scale"),
        ({"density_scale": "1"}, "density_scale"),
        ({"density_scale": True}, "density_scale"),
        ({"density_scale": float("nan")}, "density_scale"),
        ({"control_dt_s": True}, "control_dt_s"),
        ({"control_dt_s": "1"}, "control_dt_s"),
        ({"rk4_substeps": True}, "rk4_substeps"),
        ({"rk4_substeps": 2.0}, "rk4_substeps"),
        ({"exit_altitude_m": True}, "exit_altitude_m"),
        ({"task": 3}, "task"),
        ({"cruise_stop": ["apex"]}, "cruise_stop"),
        ({"envelope": EntryEnvelope(altitude_m=(10e3, 20e3))}, "envelope.altitude_m"),
        ({"envelope": EntryEnvelope(velocity_mps=(1e3, 2e4))}, "envelope.velocity_mps"),
        ({"envelope": EntryEnvelope(fpa_at_low_rad=-1.5, fpa_halfwidth_rad=0.2)}, "envelope"),
    ],
)
@pytest.mark.parametrize("env_id", [PULLUP, CRUISE])
def test_bad_constructor_arguments_raise_naming_the_field(env_id, kwargs, field):
    if "task" in kwargs:  # the task is the env id's; check the config itself
        with pytest.raises(ValueError, match=field):
            EnvConfig(**kwargs)
        return
    with pytest.raises(ValueError, match=field):
        gym.make(env_id, **kwargs)
    with pytest.raises(ValueError, match=field):
        gym.make_vec(env_id, num_envs=2, vectorization_mode="vector_entry_point", **kwargs)


def test_bad_parameter_types_inside_models_and_envelopes():
    with pytest.raises(ValueError, match="Model.atmosphere"):
        Model(atmosphere="exponential")
    with pytest.raises(ValueError, match="Model.planet"):
        Model(planet=None)
    with pytest.raises(ValueError, match="eta_max"):
        Vehicle(eta_max=True)
    with pytest.raises(ValueError, match="EntryEnvelope.altitude_m"):
        EntryEnvelope(altitude_m="ab")
    with pytest.raises(ValueError, match="EntryEnvelope.fpa_at_low_rad"):
        EntryEnvelope(fpa_at_low_rad="steep")


def test_numpy_scalars_in_the_config_become_python_numbers():
    cfg = EnvConfig(control_dt_s=np.float32(0.5), rk4_substeps=np.int64(2))
    assert type(cfg.control_dt_s) is float and type(cfg.rk4_substeps) is int
    assert cfg.control_dt_s == 0.5 and cfg.rk4_substeps == 2
    env = gym.make(PULLUP, density_scale=np.float64(10.0))
    assert env.unwrapped.truth_model.atmosphere.density_scale == 10.0


# --- 5. the first-order law's single-observation path is as robust as its batch path ------------


@pytest.mark.slow
@pytest.mark.parametrize("task", ["pullup", "cruise"])
def test_first_order_single_path_matches_batch_path_on_random_observations(task):
    """1000 observations drawn from the observation space, fed in sequence to a single-path
    and a batch-path policy: each one mostly not continuing the tracked episode, the case
    where the single path overflowed (math) and the batch path fell back (numpy inf/NaN)."""
    from controllers.first_order import make_policy

    space = gym.make(ENV_ID[task]).observation_space
    space.seed(2)
    single, batch = make_policy(task), make_policy(task)
    for _ in range(1000):
        obs = space.sample()
        a, _ = single.predict(obs)
        with np.errstate(all="ignore"):
            b, _ = batch.predict(obs[None])
        assert a.shape == (1,) and np.all(np.isfinite(a))
        # Two codings of one quadrature: equal up to rounding (amplified near degenerate roots).
        np.testing.assert_allclose(a, b[0], atol=1e-4, err_msg=str(obs))


# --- 6. eval runs are written whole --------------------------------------------------------------


class _Const:
    def __init__(self, a: float) -> None:
        self.a = a

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        return np.full(np.shape(obs)[:-1] + (1,), self.a, dtype=np.float32), state


@pytest.fixture(scope="module")
def two_runs():
    from aeroassist_env.cases import Case
    from eval.suite import run_suite

    a = Case("pullup", 85e3, 8100.0, -0.025, 88e3)
    b = Case("pullup", 88e3, 8100.0, -0.025, 88e3)
    run_a = run_suite([a], {"c": lambda task, env: _Const(0.3)}, progress=False)
    run_b = run_suite([b], {"c": lambda task, env: _Const(0.2)}, progress=False)
    return run_a, run_b


def _snapshot(path: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(path.iterdir()) if p.is_file()}


def test_interrupted_run_leaves_the_previous_run_intact(tmp_path, two_runs, monkeypatch):
    import eval.figures as figures
    from eval.report import write_report

    out = tmp_path / "out"
    write_report(two_runs[0], out, all_figures=True)
    before = _snapshot(out)
    assert len([n for n in before if n.endswith(".png")]) == 3

    def interrupted(*args, **kwargs):  # after results.json and the tables, before the figures
        raise KeyboardInterrupt

    monkeypatch.setattr(figures, "atomic_savefig", interrupted)
    with pytest.raises(KeyboardInterrupt):
        write_report(two_runs[1], out, all_figures=True)
    assert _snapshot(out) == before  # no new table beside old figures
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]  # no temporary left


@pytest.mark.slow
def test_a_new_run_replaces_the_previous_one_and_keeps_other_runs(tmp_path, two_runs):
    from eval.atomic import RUN_MANIFEST
    from eval.report import write_report

    out = tmp_path / "res"
    write_report(two_runs[0], out, all_figures=True)
    write_report(two_runs[0], out / "case", all_figures=True)  # as `eval case` in results/case
    (out / "dispersion_pullup.json").write_text("{}")  # as an earlier `eval dispersion`
    paths = write_report(two_runs[1], out, all_figures=True)
    names = sorted(p.name for p in out.iterdir())
    slug_a, slug_b = two_runs[0][0].case.slug, two_runs[1][0].case.slug
    assert not [n for n in names if n.startswith(slug_a)]  # the old run's figures are gone
    assert len([n for n in names if n.startswith(slug_b)]) == 3
    assert "case" in names and "dispersion_pullup.json" in names  # other runs' files kept
    assert (out / "case" / "results.json").exists()
    doc = json.loads((out / "results.json").read_text())
    assert doc["cases"][0]["entry"]["altitude_m"] == 88e3
    assert all(p.exists() and p.parent == out for p in paths["figures"])
    manifest = json.loads((out / RUN_MANIFEST).read_text())
    assert sorted(manifest["runs"]["report"]) == sorted(
        n for n in names if n not in ("case", "dispersion_pullup.json", RUN_MANIFEST)
    )
    umask = os.umask(0)
    os.umask(umask)
    assert out.stat().st_mode & 0o777 == 0o777 & ~umask  # not mkdtemp's private 0700


def test_a_directory_with_the_users_files_is_refused(tmp_path, two_runs):
    from eval.atomic import OutDirError
    from eval.report import write_report

    (tmp_path / "notes.txt").write_text("mine")
    with pytest.raises(OutDirError, match="did not write"):
        write_report(two_runs[0], tmp_path)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["notes.txt"]


# --- 7. the CLI: Ctrl-C and --out "" -------------------------------------------------------------


def _cli(argv, capsys):
    from eval.__main__ import main

    try:
        rc = main(argv)
    except SystemExit as exc:
        rc = exc.code
    except KeyboardInterrupt:  # escaped main (would abort pytest): a failure, reported as such
        rc = "KeyboardInterrupt escaped main()"
    return rc, capsys.readouterr()


def test_ctrl_c_prints_one_line_and_exits_130(tmp_path, capsys, monkeypatch):
    import eval.suite

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(eval.suite, "run_suite", interrupted)
    rc, cap = _cli(["--out", str(tmp_path / "r"), "--cases", "pullup_90km", "--quiet"], capsys)
    assert rc == 130
    assert len(cap.err.strip().splitlines()) == 1 and "interrupted" in cap.err
    assert "Traceback" not in cap.err and not (tmp_path / "r").exists()


def test_the_cli_module_imports_only_the_standard_library():
    """So that a Ctrl-C during the (slow) numpy/gymnasium imports lands inside main()."""
    import subprocess
    import sys

    code = (
        "import sys, eval.__main__; sys.exit('numpy' in sys.modules or 'gymnasium' in sys.modules)"
    )
    assert subprocess.run([sys.executable, "-c", code], check=False).returncode == 0


@pytest.mark.parametrize("out", ["", "  ", ".", "NOTES"])
def test_out_that_is_not_a_run_directory_is_rejected(out, tmp_path, capsys, monkeypatch):
    import eval.suite

    def must_not_run(*args, **kwargs):
        raise AssertionError("the suite must not run")

    monkeypatch.setattr(eval.suite, "run_suite", must_not_run)
    monkeypatch.chdir(tmp_path)
    (tmp_path / "notes.txt").write_text("mine")  # the current directory is the user's
    if out == "NOTES":
        out = str(tmp_path)
    rc, cap = _cli(["--out", out, "--cases", "pullup_90km", "--quiet"], capsys)
    assert rc == 2
    lines = cap.err.strip().splitlines()
    assert len(lines) == 1 and "--out" in lines[0] and "Traceback" not in cap.err
    assert sorted(os.listdir(tmp_path)) == ["notes.txt"]


# --- fuzz ----------------------------------------------------------------------------------------

_ILL_ACTIONS = ["0.5", 1j, None, {"a": 1}, True, np.array(["1"]), np.array([1.0], dtype=object)]
# Invalid for every reset option (and, but for None, every constructor argument).
_ILL_VALUES = ["x", None, True, 1j, {"a": 1}, [-1e300, -2e300], float("nan"), -1e300, 1e300]


def _random_kwargs(rng: np.random.Generator) -> dict:
    """Constructor arguments: mostly valid (so that episodes get flown), some invalid."""
    kw: dict = {}
    if rng.random() < 0.5:
        kw["control_dt_s"] = float(rng.choice([0.5, 1.0]))
    if rng.random() < 0.2:
        kw["rk4_substeps"] = int(rng.choice([1, 2, 3]))
    if rng.random() < 0.3:
        kw["density_scale"] = float(rng.choice([0.3, 1.0, 3.0, 10.0]))
    if rng.random() < 0.2:
        kw["atmosphere"] = str(rng.choice(["exponential", "us76"]))
    if rng.random() < 0.3:
        kw["floor_altitude_m"] = float(rng.choice([0.0, 20e3, 40e3, 60e3]))
    kw["max_time_s"] = float(rng.choice([60.0, 150.0, 300.0]))
    if rng.random() < 0.25:  # one invalid argument
        key = str(
            rng.choice(
                [
                    "control_dt_s",
                    "rk4_substeps",
                    "density_scale",
                    "floor_altitude_m",
                    "atmosphere",
                    "envelope",
                    "config",
                    "nominal",
                    "truth",
                    "max_time_s",
                    "exit_altitude_m",
                ]
            )
        )
        extra = (
            [60.0, 2.0, 0.0, 1e5, 1e-9, [1.0, 2.0]]
            if key in ("control_dt_s", "density_scale")
            else []
        )
        kw[key] = ([*_ILL_VALUES, *extra])[rng.integers(len(_ILL_VALUES) + len(extra))]
    return kw


def _random_options(rng: np.random.Generator, cfg: EnvConfig, n: int | None):
    """Reset options: none (the envelope), random or extreme valid values, or an invalid one."""
    r = rng.random()
    if r < 0.3:
        return None, True
    lo, hi = cfg.floor_altitude_m, cfg.skip_altitude_m
    size = None if n is None else n
    h = rng.uniform(lo + 1.0, hi - 1.0, size)
    v = rng.choice([1.0, 100.0, 3000.0, 8000.0, 9000.0, 15000.0], size) * rng.uniform(0.99, 1, size)
    g = rng.uniform(-1.5707, 1.5707, size) * rng.choice([1.0, 0.05], size)
    opts = {"entry_altitude_m": h, "entry_velocity_mps": v, "entry_fpa_rad": g}
    if cfg.task == "pullup" and rng.random() < 0.5:
        opts["exit_altitude_m"] = rng.uniform(lo + 1.0, hi - 1.0, size)
    if n is None:
        opts = {k: float(x) for k, x in opts.items()}
    if r > 0.9:
        key = str(rng.choice(list(opts)))
        opts[key] = [v for v in _ILL_VALUES if v is not None][rng.integers(len(_ILL_VALUES) - 1)]
        return opts, False
    return opts, True


def _random_action(rng: np.random.Generator, n: int | None) -> tuple[object, bool]:
    r = rng.random()
    if r < 0.03:
        return _ILL_ACTIONS[rng.integers(len(_ILL_ACTIONS))], False
    shape = (1,) if n is None else (n, 1)
    if r < 0.1:
        return rng.choice([-1e30, -5.0, -1.0, 1.0, 5.0, 1e30], shape).astype(np.float32), True
    return rng.uniform(-1.0, 1.0, shape).astype(np.float32), True


def fuzz(seed: int = 11, constructors: int = 48) -> dict[str, int]:
    """Random constructor calls and episodes of both envs; returns the counts.  Every failure
    must be a ValueError for bad input; every observation finite and in the space, every
    reward finite, every episode ended within max_time_s / control_dt_s steps."""
    rng = np.random.default_rng(seed)
    counts = dict.fromkeys(("constructors", "episodes", "steps", "value_errors"), 0)
    for k in range(constructors):
        task = ("pullup", "cruise")[k % 2]
        vector = k % 4 >= 2
        n = int(rng.integers(1, 9)) if vector else None
        kw = _random_kwargs(rng)
        counts["constructors"] += 1
        try:
            env = _vec(task, n, **kw) if vector else _scalar(task, **kw)
        except ValueError:
            counts["value_errors"] += 1
            counts["bad_constructor"] = counts.get("bad_constructor", 0) + 1
            continue
        space = env.single_observation_space if vector else env.observation_space
        low, high = space.low, space.high
        cfg = env.config
        limit = math.ceil(cfg.max_time_s / cfg.control_dt_s) + 1
        for _ in range(2):
            options, valid = _random_options(rng, cfg, n)
            if not valid:
                with pytest.raises(ValueError):
                    env.reset(seed=int(rng.integers(1 << 30)), options=options)
                counts["value_errors"] += 1
                counts["bad_reset"] = counts.get("bad_reset", 0) + 1
                continue
            obs, _ = env.reset(seed=int(rng.integers(1 << 30)), options=options)
            counts["episodes"] += 1 if n is None else n
            finished = np.zeros(1 if n is None else n, dtype=bool)
            for _step in range(limit):
                assert obs.dtype == np.float32 and obs.shape == ((5,) if n is None else (n, 5))
                assert np.all(np.isfinite(obs) & (obs >= low) & (obs <= high)), obs
                action, ok = _random_action(rng, n)
                if not ok:
                    with pytest.raises(ValueError):
                        env.step(action)
                    counts["value_errors"] += 1
                    counts["bad_action"] = counts.get("bad_action", 0) + 1
                    action = np.zeros((1,) if n is None else (n, 1), dtype=np.float32)
                obs, reward, term, trunc, info = env.step(action)
                counts["steps"] += 1
                assert np.all(np.isfinite(reward)), (reward, info)
                done = np.atleast_1d(term | trunc)
                if done.any():
                    reasons = np.atleast_1d(info["reason"])[done]
                    assert all(r in REASONS[1:] for r in reasons), reasons
                    for r in reasons:
                        counts[f"end:{r}"] = counts.get(f"end:{r}", 0) + 1
                    assert np.all(np.isfinite(np.atleast_1d(info["velocity_loss_mps"])[done]))
                finished |= done
                if finished.all():
                    break
            assert finished.all(), "an episode did not end within max_time_s"
            if vector:  # the autoreset step (actions ignored) must be clean too
                obs, reward, *_ = env.step(np.zeros((n, 1), dtype=np.float32))
                assert np.all(np.isfinite(obs)) and np.all(np.isfinite(reward))
    return counts


@pytest.mark.slow
def test_fuzz_both_envs_bounded():
    counts = fuzz()
    print("fuzz counts:", counts)
    assert counts["episodes"] >= 100 and counts["steps"] >= 2000
    assert counts["constructors"] >= 40 and counts["value_errors"] >= 10


def test_envelope_from_plain_yaml_values():
    """An env option that is a structured object (the entry envelope) is built from plain
    YAML/JSON values, as RL Zoo's env_kwargs give it; anything else is a ValueError."""
    import yaml

    from aeroassist_env.config import EntryEnvelope

    spec = yaml.safe_load(
        "{altitude_m: [75000.0, 85000.0], velocity_mps: [8100, 8300], fpa_halfwidth_rad: 0.005}"
    )
    env = gym.make("aeroassist_env:AeroassistPullUp-v0", envelope=spec)
    got = env.unwrapped.config.envelope
    assert got == EntryEnvelope(
        altitude_m=(75e3, 85e3), velocity_mps=(8100.0, 8300.0), fpa_halfwidth_rad=0.005
    )
    for _ in range(20):
        _, info = env.reset()
        assert 75e3 <= info["altitude_m"] <= 85e3
    seq = gym.make("aeroassist_env:AeroassistPullUp-v0", envelope=[[75e3, 85e3], [8100, 8300]])
    assert seq.unwrapped.config.envelope.altitude_m == (75e3, 85e3)
    for bad, match in (
        ("x", "envelope must be"),
        ({"altitude": [1, 2]}, "unknown field"),
        ({"altitude_m": 80e3}, "altitude_m must be a"),
        ({"altitude_m": ["a", "b"]}, "numbers"),
    ):
        with pytest.raises(ValueError, match=match):
            gym.make("aeroassist_env:AeroassistPullUp-v0", envelope=bad)

"""Training pipeline: tiny-budget runs that checkpoint, resume (also after a kill), save, load and
predict; reproducibility; clear errors on bad input before any training starts."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

from controllers.ppo import PPOPolicy, make_policy
from training.config import TASK_ENV_ID, load_hyperparams
from training.train import latest_checkpoint, main, parse_args, train, validate_args

REPO = Path(__file__).resolve().parent.parent
TINY = {
    "n_envs": 4,
    "n_timesteps": 1024,
    "policy": "MlpPolicy",
    "n_steps": 64,
    "batch_size": 128,
    "n_epochs": 2,
    "gamma": 0.999,
    "learning_rate": "lin_3e-4",
    "normalize": "dict(norm_obs=True, norm_reward=True, gamma=0.999)",
    "policy_kwargs": "dict(log_std_init=-1.0, net_arch=[16, 16])",
    "vec_env": "native",
    "checkpoint_freq": 256,
}


def _config(tmp_path: Path, **overrides: object) -> Path:
    section = {**TINY, **overrides}
    path = tmp_path / "tiny.yml"
    path.write_text(yaml.safe_dump({env_id: section for env_id in TASK_ENV_ID.values()}))
    return path


def _args(cfg: Path, out: Path, task: str = "pullup", steps: int = 1024, *extra: str) -> list[str]:
    return [
        "--task", task, "--config", str(cfg), "--seed", "3", "--total-timesteps", str(steps),
        "--out", str(out), "--no-progress-bar", *extra,
    ]  # fmt: skip


def _decoded_eval(policy: PPOPolicy, task: str) -> None:
    import gymnasium as gym

    env = gym.make(TASK_ENV_ID[task])
    obs, _ = env.reset(seed=1)
    action, state = policy.predict(obs)
    assert action.shape == (1,) and action.dtype == np.float32
    assert np.all(np.abs(action) <= 1.0) and state is None
    batch = np.stack([obs, env.observation_space.sample()])
    actions, _ = policy.predict(batch, episode_start=np.array([True, True]))
    assert (
        actions.shape == (2, 1) and np.all(np.isfinite(actions)) and np.all(np.abs(actions) <= 1.0)
    )
    env.close()


@pytest.mark.slow
@pytest.mark.parametrize("task", ["pullup", "cruise"])
def test_tiny_training_checkpoints_resumes_saves_and_loads(tmp_path: Path, task: str) -> None:
    cfg = _config(tmp_path)
    out = tmp_path / "run"
    meta = train(parse_args(_args(cfg, out, task, 1024)))
    assert meta["total_timesteps"] == 1024
    ckpt = latest_checkpoint(out)
    assert ckpt is not None and ckpt[2] == 1024 and ckpt[1] is not None  # model + VecNormalize
    assert (out / "model.zip").is_file() and (out / "vecnormalize.pkl").is_file()
    assert (out / "normalization.npz").is_file()  # what policies load: data, no pickle
    recorded = yaml.safe_load((out / "metadata.yml").read_text())
    for key in (
        "config",
        "seed",
        "command",
        "versions",
        "training_wall_time_s",
        "steps_per_second",
    ):
        assert key in recorded
    assert recorded["versions"]["stable_baselines3"] and recorded["versions"]["torch"]
    # Resume to a larger budget continues from the checkpoint's step count.
    meta2 = train(parse_args(_args(cfg, out, task, 2048, "--resume")))
    assert meta2["resumed_from_step"] == 1024 and meta2["total_timesteps"] == 2048
    policy = make_policy(task, None, path=out)
    assert policy.normalization is not None  # the saved statistics, applied without updates
    _decoded_eval(policy, task)


@pytest.mark.slow
def test_same_seed_same_result(tmp_path: Path) -> None:

    cfg = _config(tmp_path, n_timesteps=512)
    params = []
    for name in ("a", "b", "c"):
        seed = "4" if name == "c" else "3"
        args = _args(cfg, tmp_path / name, "pullup", 512)
        args[args.index("--seed") + 1] = seed
        train(parse_args(args))
        params.append([w for layer in PPOPolicy(tmp_path / name).layers for w in layer])
    assert all(np.array_equal(a, b) for a, b in zip(params[0], params[1], strict=True))
    assert not all(np.array_equal(a, b) for a, b in zip(params[0], params[2], strict=True))


@pytest.mark.slow
def test_kill_mid_run_then_resume(tmp_path: Path) -> None:
    cfg = _config(tmp_path, checkpoint_freq=512)
    out = tmp_path / "killed"
    cmd = [sys.executable, "-m", "training.train", *_args(cfg, out, "pullup", 10_000_000)]
    proc = subprocess.Popen(cmd, cwd=REPO, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    try:
        deadline = time.monotonic() + 60
        while latest_checkpoint(out) is None or latest_checkpoint(out)[2] < 1024:
            assert proc.poll() is None, proc.stderr.read().decode()
            assert time.monotonic() < deadline, "no checkpoint within 60 s"
            time.sleep(0.2)
    finally:
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait()
    assert not (out / "model.zip").exists()  # it really died mid-run
    step = latest_checkpoint(out)[2]
    meta = train(parse_args(_args(cfg, out, "pullup", step + 512, "--resume")))
    assert meta["resumed_from_step"] == step
    assert meta["total_timesteps"] == step + 512
    assert (out / "model.zip").is_file()


def test_unknown_task_is_a_clear_error(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "never"
    assert main(_args(_config(tmp_path), out, "orbit")) == 2
    err = capsys.readouterr().err
    assert "--task" in err and "pullup" in err and "cruise" in err
    assert not out.exists()


def test_missing_config_is_a_clear_error(tmp_path: Path) -> None:
    with pytest.raises(FileNotFoundError, match="config file not found"):
        validate_args(parse_args(_args(tmp_path / "nope.yml", tmp_path / "o")))


def test_bad_yaml_key_is_a_clear_error(tmp_path: Path) -> None:
    cfg = _config(tmp_path, learning_rte=3e-4)
    with pytest.raises(ValueError, match="learning_rte"):
        validate_args(parse_args(_args(cfg, tmp_path / "o")))
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize(
    ("override", "match"),
    [
        ({"n_envs": 0}, "n_envs"),
        ({"learning_rate": "fast"}, "learning_rate"),
        ({"vec_env": "threads"}, "vec_env"),
        ({"normalize": "dict(norm_obs=True, norm_rewards=True)"}, "norm_rewards"),
        ({"env_kwargs": {"control_dt": 2.0}}, "control_dt"),
        ({"env_kwargs": {"control_dt_s": -1.0}}, "control_dt_s"),
        ({"bc_warm_start": "best"}, "bc_warm_start"),
    ],
)
def test_bad_values_are_clear_errors(tmp_path: Path, override: dict, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        validate_args(parse_args(_args(_config(tmp_path, **override), tmp_path / "o")))


def test_invalid_yaml_and_missing_section(tmp_path: Path) -> None:
    bad = tmp_path / "bad.yml"
    bad.write_text("a: [unclosed\n")
    with pytest.raises(ValueError, match="not valid YAML"):
        load_hyperparams(bad, TASK_ENV_ID["pullup"])
    other = tmp_path / "other.yml"
    other.write_text(yaml.safe_dump({"CartPole-v1": {"n_envs": 1}}))
    with pytest.raises(ValueError, match="no section"):
        load_hyperparams(other, TASK_ENV_ID["pullup"])


def test_resume_without_checkpoint_is_a_clear_error(tmp_path: Path) -> None:
    with pytest.raises(FileNotFoundError, match="no checkpoint"):
        train(parse_args(_args(_config(tmp_path), tmp_path / "empty", "pullup", 512, "--resume")))


SHIPPED_CONFIGS = ("ppo_bc.yml", "residual_bc.yml")  # the shipped policies' configs


def test_shipped_configs_parse() -> None:
    """The shipped configs have a section for every task's current env id and no stale one;
    every experiment config parses for each env id it has a section for."""
    from aeroassist_env.registration import ENV_IDS

    folder = REPO / "training" / "configs"
    for name in SHIPPED_CONFIGS:
        doc = yaml.safe_load((folder / name).read_text())
        assert set(doc) == set(TASK_ENV_ID.values()), name
        for task, env_id in TASK_ENV_ID.items():
            cfg = load_hyperparams(folder / name, env_id)
            assert cfg.n_envs >= 1 and cfg.env_id == env_id, (name, task)
    experiments = sorted((folder / "experiments").glob("*.yml"))
    assert experiments
    for path in experiments:
        doc = yaml.safe_load(path.read_text())
        for env_id in doc:
            full = env_id if ":" in env_id else f"aeroassist_env:{env_id}"
            assert full.split(":", 1)[1] in ENV_IDS, (path.name, env_id)
            assert load_hyperparams(path, full).env_id == full


def test_exact_reference_is_keyed_by_the_task_rules(tmp_path: Path, monkeypatch) -> None:
    """The cached exact loss of an entry solved under one cruise rule (v0) is never served for
    another (v1), and the key follows the env's configuration."""
    import json

    import training.evaluate as ev
    from aeroassist_env.registration import ENV_ID

    v0, v1 = "aeroassist_env:AeroassistCruise-v0", ENV_ID["cruise"]
    assert ev.reference_tag(v0) != ev.reference_tag(v1)
    assert "handoff" in ev.reference_tag(v1) and "apex" in ev.reference_tag(v0)
    case = {"entry_altitude_m": 80e3, "entry_velocity_mps": 9000.0, "entry_fpa_rad": -0.045}
    suffix = ":80000.0:9000.00:-0.045000"
    cache = tmp_path / "ref.json"
    cache.write_text(
        json.dumps({ev.reference_tag(v0) + suffix: 1.0, ev.reference_tag(v1) + suffix: 2.0})
    )
    monkeypatch.setattr(ev, "CACHE_FILE", cache)
    assert ev.exact_losses("cruise", [case], v0)["velocity_loss_mps"][0] == 1.0
    assert ev.exact_losses("cruise", [case])["velocity_loss_mps"][0] == 2.0  # default: v1
    with pytest.raises(ValueError, match="cruise"):
        ev.exact_losses("pullup", [case], v1)


def test_native_adapter_autoresets_in_the_same_step() -> None:
    """SB3 convention: a finished sub-env's returned obs is already the next episode's first obs
    (elapsed time 0), and its terminal observation is in the info."""
    from training.vec import NativeVecEnv

    venv = NativeVecEnv(TASK_ENV_ID["pullup"], 3)
    venv.seed(0)
    venv.reset()
    done_seen = False
    for _ in range(600):
        obs, _, done, infos = venv.step(np.full((3, 1), 0.8, dtype=np.float32))
        for i in np.flatnonzero(done):
            done_seen = True
            assert obs[i, 4] == 0.0  # t / 500 s of a fresh episode
            assert infos[i]["terminal_observation"][4] > 0.0
            assert "velocity_loss_mps" in infos[i]
        if done_seen:
            break
    assert done_seen


def test_loss_table_interpolates_the_exact_optimum() -> None:
    """Off the grid nodes, the tabulated optimum matches a fresh exact solve (paper 90 km case)."""
    from controllers.exact import solve_exact
    from training.reference import LossTable, default_table_path

    table = LossTable.load(default_table_path("pullup"))
    assert np.all(np.isfinite(table.loss_mps))
    sol = solve_exact("pullup", 91e3, 8230.0, -0.021)  # between nodes on all three axes
    assert sol.success
    assert abs(float(table(91e3, 8230.0, -0.021)) / sol.velocity_loss_mps - 1) < 0.03
    node = float(table(table.altitude_m[3], table.velocity_mps[1], table.fpa_rad[2]))
    assert node == pytest.approx(table.loss_mps[3, 1, 2])


def test_relative_reward_rescales_each_episode_by_its_entry() -> None:
    """Weighted rewards = raw rewards x 100 / max(L*(entry), floor), constant over an episode."""
    from training.reference import LossTable, default_table_path
    from training.vec import NativeVecEnv, RelativeLossVecEnv

    table = LossTable.load(default_table_path("pullup"))
    raw = NativeVecEnv(TASK_ENV_ID["pullup"], 2)
    raw.seed(7)
    obs0 = raw.reset()
    wrapped_base = NativeVecEnv(TASK_ENV_ID["pullup"], 2)
    wrapped = RelativeLossVecEnv(wrapped_base, table, 100.0, 3.0)
    wrapped.seed(7)
    obs1 = wrapped.reset()
    np.testing.assert_array_equal(obs0, obs1)
    from aeroassist_env import decode_observation

    d = decode_observation(obs0.astype(float))
    weight = 100.0 / np.maximum(table(d.altitude_m, d.velocity_mps, d.fpa_rad), 3.0)
    action = np.full((2, 1), 0.3, dtype=np.float32)
    for _ in range(20):
        _, r0, done0, _ = raw.step(action)
        _, r1, _, _ = wrapped.step(action)
        if done0.any():
            break
        np.testing.assert_allclose(r1, r0 * weight, rtol=1e-5)


@pytest.mark.slow
def test_behaviour_cloning_fits_the_exact_demonstrations(tmp_path: Path) -> None:
    """After the warm start, the deterministic policy reproduces the exact optimum's actions on
    the demonstration states (it did not before), and the log std is the configured one."""
    import gymnasium as gym
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecNormalize

    from training.bc import collect_demonstrations, pretrain
    from training.vec import NativeVecEnv

    env_id = TASK_ENV_ID["pullup"]
    demos = collect_demonstrations(env_id, {}, 4, seed=0, batch=4)
    assert demos["episodes"] >= 3 and len(demos["obs"]) == len(demos["action"])
    # Return to go at each episode's first step = -(loss)/100 (no penalty on success).
    first = demos["obs"][:, 4] == 0.0
    assert np.all(demos["return_to_go"][first] < 0)
    venv = VecNormalize(NativeVecEnv(env_id, 2), norm_reward=False)
    model = PPO("MlpPolicy", venv, seed=0, device="cpu", policy_kwargs={"net_arch": [32, 32]})

    def mse() -> float:
        act, _ = model.predict(venv.normalize_obs(demos["obs"]), deterministic=True)
        return float(np.mean((np.clip(act, -1, 1) - demos["action"]) ** 2))

    venv.obs_rms.update(demos["obs"].astype(np.float64))
    before = mse()
    pretrain(model, venv, demos, steps=400, log_std=-2.0, seed=0)
    after = mse()
    assert after < 0.01 and after < before / 3
    assert float(model.policy.log_std.detach()[0]) == pytest.approx(-2.0)
    gym.make(env_id).close()


def test_residual_demonstrations_hold_the_base_action() -> None:
    """Residual targets: base + bound * target reproduces the exact action where in bound."""
    from controllers.zero_order import make_policy as make_zero
    from training.bc import collect_demonstrations, residual_targets

    env_id = TASK_ENV_ID["pullup"]
    demos = collect_demonstrations(env_id, {}, 2, seed=1, batch=2, base_policy=make_zero("pullup"))
    res = residual_targets(demos, 0.5)
    assert res["obs"].shape == (len(demos["obs"]), 6)
    np.testing.assert_array_equal(res["obs"][:, 5:], demos["base_action"])
    inside = np.abs(res["action"]) < 1.0
    rebuilt = demos["base_action"] + 0.5 * res["action"]
    np.testing.assert_allclose(rebuilt[inside], demos["action"][inside], atol=1e-6)


def test_cruise_shaping_penalizes_the_final_altitude_error_only() -> None:
    """Shaping subtracts coef * |altitude error| at a cruise end (success or not), nothing else."""
    from gymnasium import spaces
    from stable_baselines3.common.vec_env import VecEnv

    from training.vec import CruiseShapingVecEnv

    class Stub(VecEnv):
        def __init__(self) -> None:
            box = spaces.Box(-1, 1, (5,), np.float32)
            super().__init__(3, box, spaces.Box(-1, 1, (1,), np.float32))

        def reset(self):  # type: ignore[override]
            return np.zeros((3, 5), np.float32)

        def step_async(self, actions):  # type: ignore[override]
            pass

        def step_wait(self):  # type: ignore[override]
            infos = [
                {"reason": "cruise", "residuals": {"cruise_altitude_error_m": -500.0}},
                {"reason": "crash", "residuals": {"cruise_altitude_error_m": float("nan")}},
                {},
            ]
            return self.reset(), np.full(3, -0.1, np.float32), np.array([True, True, False]), infos

        def close(self): ...
        def get_attr(self, *a, **k):  # type: ignore[override]
            return [None] * 3

        def set_attr(self, *a, **k): ...
        def env_method(self, *a, **k): ...
        def env_is_wrapped(self, *a, **k): ...

    venv = CruiseShapingVecEnv(Stub(), penalty_mps_per_km=400.0, reward_scale_mps=100.0)
    venv.reset()
    _, reward, _, _ = venv.step(np.zeros((3, 1), np.float32))
    np.testing.assert_allclose(reward, [-0.1 - 400 * 0.5 / 100, -0.1, -0.1], rtol=1e-6)


def test_validation_entries_are_inside_the_envelope_and_not_the_paper_cases() -> None:
    from aeroassist_env import EnvConfig
    from training.evaluate import grid_cases, paper_cases
    from training.select import validation_cases

    for task in ("pullup", "cruise"):
        cases = validation_cases(task, 48, 2024)
        assert cases == validation_cases(task, 48, 2024)  # seeded
        env = EnvConfig(task=task).entry_envelope
        h = np.array([c["entry_altitude_m"] for c in cases])
        assert np.all((h >= env.altitude_m[0]) & (h <= env.altitude_m[1]))
        test = {
            tuple(round(x, 6) for x in c.values()) for c in paper_cases(task) + grid_cases(task)
        }
        assert not test & {tuple(round(x, 6) for x in c.values()) for c in cases}

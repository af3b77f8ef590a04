"""RL Baselines3 Zoo: the shipped Zoo file (training/zoo/ppo.yml) loads in the Zoo as it is, the
ids resolve in both forms users type (bare with ``--gym-packages aeroassist_env``, and
``aeroassist_env:...``), and the Zoo's train and enjoy entry points run end to end (the README's
commands, with a tiny budget; nothing is downloaded: HF_HUB_OFFLINE=1)."""

from __future__ import annotations

import inspect
import os
import re
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import pytest
import yaml

from aeroassist_env.registration import ENV_ID, bare_id, prefixed_id

pytest.importorskip("rl_zoo3")

REPO = Path(__file__).resolve().parent.parent
ZOO_FILE = REPO / "training" / "zoo" / "ppo.yml"
# Section keys the Zoo's ExperimentManager consumes itself; every other key goes to PPO(...).
ZOO_SPECIAL_KEYS = {
    "n_envs",
    "n_timesteps",
    "policy",
    "normalize",
    "policy_kwargs",
    "env_kwargs",
    "env_wrapper",
    "vec_env_wrapper",
    "callback",
    "frame_stack",
    "monitor_kwargs",
}


def _zoo_env() -> dict[str, str]:
    env = dict(os.environ, HF_HUB_OFFLINE="1", MPLBACKEND="Agg", PYTHONHASHSEED="0")
    env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(REPO), env.get("PYTHONPATH")]))
    return env


def _run(*args: str, timeout: float = 300) -> str:
    cmd = [sys.executable, "-m", *args]
    proc = subprocess.run(
        cmd, cwd=REPO, env=_zoo_env(), capture_output=True, text=True, timeout=timeout
    )
    out = proc.stdout + proc.stderr
    assert proc.returncode == 0, f"{' '.join(cmd)} failed:\n{out[-4000:]}"
    return out


def test_ids_resolve_in_both_forms() -> None:
    """What the Zoo's train checks (``env_id in gym.registry``, ``gym.spec``) and what
    ``gym.make`` accepts, for the bare and the prefixed id of every task."""
    for env_id in ENV_ID.values():
        for form in (bare_id(env_id), prefixed_id(env_id)):
            assert form in gym.registry, form
            assert gym.spec(form).max_episode_steps is not None
            env = gym.make(form)
            assert env.spec is not None and env.spec.id == bare_id(env_id)
            env.close()


def test_zoo_file_has_only_zoo_keys() -> None:
    """One section per id form of each task's current id, only keys the Zoo understands (no
    project keys such as vec_env or bc_*), and the envelope is accepted through env_kwargs."""
    from stable_baselines3 import PPO

    doc = yaml.safe_load(ZOO_FILE.read_text())
    expected = {f(i) for i in ENV_ID.values() for f in (bare_id, prefixed_id)}
    assert set(doc) == expected
    ppo_args = set(inspect.signature(PPO.__init__).parameters) - {"self", "env"}
    for env_id, section in doc.items():
        unknown = set(section) - ZOO_SPECIAL_KEYS - ppo_args
        assert not unknown, (env_id, unknown)
        env = gym.make(env_id, **section["env_kwargs"])
        env.reset(seed=0)
        env.close()


def _train_and_enjoy(env_id: str, folder: Path) -> None:
    common = ["--algo", "ppo", "--env", env_id, "--gym-packages", "aeroassist_env"]
    out = _run(
        "rl_zoo3.train",
        *common,
        "-conf",
        str(ZOO_FILE),
        "-f",
        str(folder),
        "-n",
        "2000",  # one rollout of the file's n_envs * n_steps = 8192 steps
        "--eval-freq",
        "-1",
        "--seed",
        "0",
        "--num-threads",
        "1",
    )
    run_dir = folder / "ppo" / f"{bare_id(env_id)}_1"
    assert (run_dir / f"{bare_id(env_id)}.zip").is_file(), out[-2000:]
    assert (run_dir / bare_id(env_id) / "vecnormalize.pkl").is_file()
    out = _run(
        "rl_zoo3.enjoy",
        *common,
        "-f",
        str(folder),
        "--no-render",
        "--deterministic",
        "-n",
        "1300",  # longer than one episode (at most 1200 steps)
        "--seed",
        "0",
        "--num-threads",
        "1",
    )
    rewards = [float(x) for x in re.findall(r"Episode Reward: (-?[\d.]+)", out)]
    assert rewards and "Mean reward" in out, out[-2000:]
    assert all(r <= 0.0 for r in rewards)  # rewards are -velocity loss / 100 m/s

    # The Zoo's output is a plain SB3 model + VecNormalize: SB3's evaluate_policy runs on it.
    from stable_baselines3 import PPO
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.evaluation import evaluate_policy
    from stable_baselines3.common.vec_env import VecNormalize

    venv = VecNormalize.load(
        str(run_dir / bare_id(env_id) / "vecnormalize.pkl"), make_vec_env(env_id, n_envs=1)
    )
    venv.training = False
    model = PPO.load(run_dir / f"{bare_id(env_id)}.zip", device="cpu")
    mean, _ = evaluate_policy(model, venv, n_eval_episodes=1, deterministic=True)
    assert mean <= 0.0
    venv.close()


@pytest.mark.parametrize("name", ["zero", "ppo"])
def test_sb3_evaluate_policy_runs_project_policies(name: str) -> None:
    """The project's policies have SB3's predict interface: evaluate_policy runs them."""
    from stable_baselines3.common.evaluation import evaluate_policy
    from stable_baselines3.common.monitor import Monitor

    from controllers.registry import PolicyUnavailable, make_policy

    env = Monitor(gym.make(ENV_ID["pullup"]))
    try:
        policy = make_policy(name, "pullup", env)
    except PolicyUnavailable as exc:
        pytest.skip(str(exc))
    mean, std = evaluate_policy(policy, env, n_eval_episodes=2, deterministic=True)
    assert -100.0 < mean <= 0.0 and std >= 0.0
    env.close()


def test_zoo_train_then_enjoy_pullup(tmp_path: Path) -> None:
    """The README's commands on the pull-up (bare id, the form the Zoo's docs use)."""
    _train_and_enjoy(bare_id(ENV_ID["pullup"]), tmp_path)


@pytest.mark.slow
def test_zoo_train_then_enjoy_cruise_prefixed(tmp_path: Path) -> None:
    """The cruise through the prefixed id (the form that used to fail: "not found in gym
    registry"); ~40 s, slow-marked."""
    _train_and_enjoy(prefixed_id(ENV_ID["cruise"]), tmp_path)

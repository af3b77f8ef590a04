"""Ray RLlib (new API stack): PPO builds and runs an iteration on both tasks, through the plain
Gymnasium id and through a creator registered with ``ray.tune.register_env`` (the
``training.rllib_ppo`` example, minimal batch; one local Ray session for the module)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("ray.rllib")

from aeroassist_env.registration import ENV_ID  # noqa: E402
from training.rllib_ppo import (  # noqa: E402
    RLlibConfig,
    make_env,
    parse_args,
    ppo_hyperparams,
    train,
)

TINY = dict(
    iterations=1, num_envs_per_env_runner=4, train_batch_size=256, minibatch_size=128, num_epochs=1
)


@pytest.fixture(scope="module")
def ray_session():
    import ray

    from training.rllib_ppo import init_ray

    init_ray(num_cpus=2)
    yield
    ray.shutdown()


def test_creator_builds_scalar_and_native_vector_envs() -> None:
    import gymnasium as gym

    from aeroassist_env.vector_env import AeroassistVectorEnv

    env = make_env("cruise", {})
    assert isinstance(env, gym.Env) and env.spec.id == ENV_ID["cruise"].split(":")[1]
    venv = make_env("pullup", {"num_envs": 3})
    assert isinstance(venv.unwrapped, AeroassistVectorEnv) and venv.num_envs == 3
    obs, _ = venv.reset(seed=0)
    assert obs.shape == (3, *env.observation_space.shape)
    env.close()
    venv.close()


def test_hyperparams_come_from_the_zoo_file() -> None:
    hp = ppo_hyperparams("pullup")
    assert hp["training"]["gamma"] == 1.0 and hp["training"]["lr"] == pytest.approx(1e-4)
    assert hp["model"] == {"fcnet_hiddens": [128, 128], "fcnet_activation": "tanh"}
    assert ppo_hyperparams("cruise")["training"]["lr"] == pytest.approx(3e-5)


def test_cli_rejects_bad_input() -> None:
    with pytest.raises(SystemExit):
        parse_args(["--task", "orbit"])
    with pytest.raises(ValueError, match="minibatch_size"):
        RLlibConfig(train_batch_size=64, minibatch_size=128)


@pytest.mark.parametrize(
    ("task", "env_source", "vectorize"),
    [
        ("pullup", "id", "vector_entry_point"),
        ("cruise", "creator", "vector_entry_point"),
        ("pullup", "creator", "sync"),
        ("cruise", "id", "sync"),
    ],
)
def test_one_iteration(
    ray_session, task: str, env_source: str, vectorize: str, tmp_path: Path, capsys
) -> None:
    cfg = RLlibConfig(
        task=task, env_source=env_source, vectorize=vectorize, out=tmp_path / "ckpt", **TINY
    )
    returns, checkpoint = train(cfg)
    assert len(returns) == 1
    assert math.isnan(returns[0]) or (np.isfinite(returns[0]) and returns[0] <= 0.0)
    assert Path(checkpoint).is_dir() and any(Path(checkpoint).iterdir())
    assert "iteration 1/1" in capsys.readouterr().out

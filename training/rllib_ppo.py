"""Ray RLlib example: PPO (new API stack) on an aeroassist task for a few iterations.

Example::

    python -m training.rllib_ppo --task pullup --iterations 3 [--env-source id|creator] \\
        [--num-env-runners 0] [--num-envs-per-env-runner 8] [--train-batch-size 4096] \\
        [--out runs/rllib/pullup]

The env reaches RLlib in one of two ways (``--env-source``), both kept working:

``id`` (default)
    The Gymnasium id itself (``aeroassist_env:AeroassistPullUp-v0``): RLlib calls
    ``gymnasium.make_vec(id, ...)``, which imports ``aeroassist_env`` (also inside remote env
    runners).  With ``--vectorize vector_entry_point`` (default) that is the project's native
    numpy vector env, with ``sync`` a SyncVectorEnv of scalar envs.
``creator``
    A creator registered with ``ray.tune.register_env`` under ``aeroassist-<task>``
    (:func:`register_creators`), the form RLlib's own examples use for custom envs.

The PPO hyperparameters (gamma, GAE lambda, clip range, learning rate, loss coefficients,
gradient clip, network) are read from the task's section of the RL Zoo file
``training/zoo/ppo.yml`` (the plain-PPO part of ``training/configs/ppo_bc.yml``); the batch
sizes are small by default (an example, not a reproduction: no behaviour-cloning warm start, no
observation normalization, constant learning rate, RLlib's default state-dependent std).  Each
iteration prints the mean episode return (reward = -velocity loss / 100 m/s; ``nan`` until an
episode has finished) and the final checkpoint path (``Algorithm.save_to_path``; restore with
``ray.rllib.algorithms.algorithm.Algorithm.from_checkpoint``).  Ray runs locally
(``num_cpus=2``, no dashboard, usage stats off).
"""

from __future__ import annotations

import argparse
import math
import os
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from aeroassist_env.registration import ENV_ID, bare_id

__all__ = [
    "RLlibConfig",
    "build_algo",
    "creator_name",
    "main",
    "make_env",
    "parse_args",
    "ppo_hyperparams",
    "register_creators",
    "train",
]

ZOO_FILE = Path(__file__).resolve().parent / "zoo" / "ppo.yml"
ENV_SOURCES = ("id", "creator")
VECTORIZE_MODES = ("vector_entry_point", "sync")
_ACTIVATIONS = {"Tanh": "tanh", "ReLU": "relu"}


@dataclass(frozen=True)
class RLlibConfig:
    """Everything one run needs (the CLI's arguments, checked)."""

    task: str = "pullup"
    iterations: int = 3
    env_source: str = "id"
    vectorize: str = "vector_entry_point"
    num_env_runners: int = 0
    num_envs_per_env_runner: int = 8
    train_batch_size: int = 4096
    minibatch_size: int = 512
    num_epochs: int = 5
    seed: int = 0
    out: Path | None = None  # default runs/rllib/<task>
    num_cpus: int = 2

    def __post_init__(self) -> None:
        if self.task not in ENV_ID:
            raise ValueError(f"task must be one of {sorted(ENV_ID)}, got {self.task!r}")
        if self.env_source not in ENV_SOURCES:
            raise ValueError(f"env_source must be one of {ENV_SOURCES}, got {self.env_source!r}")
        if self.vectorize not in VECTORIZE_MODES:
            raise ValueError(f"vectorize must be one of {VECTORIZE_MODES}, got {self.vectorize!r}")
        for name in ("iterations", "num_envs_per_env_runner", "train_batch_size"):
            if getattr(self, name) < 1:
                raise ValueError(f"{name} must be >= 1, got {getattr(self, name)}")
        if not (1 <= self.minibatch_size <= self.train_batch_size):
            raise ValueError("minibatch_size must be in [1, train_batch_size]")
        if self.num_env_runners < 0 or self.num_epochs < 1 or self.num_cpus < 1:
            raise ValueError("num_env_runners must be >= 0, num_epochs and num_cpus >= 1")

    @property
    def out_dir(self) -> Path:
        return Path(self.out) if self.out is not None else Path("runs") / "rllib" / self.task


def creator_name(task: str) -> str:
    """The name :func:`register_creators` registers the task's creator under."""
    return f"aeroassist-{task}"


def make_env(task: str, env_config: dict[str, Any] | None = None) -> Any:
    """The task's env from an RLlib ``env_config`` (EnvConfig overrides such as ``envelope``).

    RLlib's env runners call a registered creator with ``num_envs`` added when they build a
    vector env (``gym_env_vectorize_mode="vector_entry_point"``): then the native vector env."""
    import gymnasium as gym

    kwargs = dict(env_config or {})
    num_envs = kwargs.pop("num_envs", None)
    if num_envs is None:
        return gym.make(ENV_ID[task], **kwargs)
    return gym.make_vec(
        ENV_ID[task], num_envs=num_envs, vectorization_mode="vector_entry_point", **kwargs
    )


def register_creators() -> None:
    """``ray.tune.register_env`` a creator for every task (``aeroassist-pullup``, ...)."""
    from functools import partial

    from ray.tune.registry import register_env

    for task in ENV_ID:
        register_env(creator_name(task), partial(make_env, task))


def ppo_hyperparams(task: str, zoo_file: Path = ZOO_FILE) -> dict[str, Any]:
    """RLlib PPO ``training``/``rl_module`` settings from the task's RL Zoo section."""
    import torch

    section = yaml.safe_load(Path(zoo_file).read_text())[bare_id(ENV_ID[task])]
    lr = section["learning_rate"]
    lr = float(lr[4:]) if isinstance(lr, str) and lr.startswith("lin_") else float(lr)
    namespace = {"__builtins__": {}, "dict": dict, "nn": torch.nn}
    policy_kwargs = eval(section["policy_kwargs"], namespace)  # noqa: S307 (shipped file)
    net = policy_kwargs["net_arch"]
    hidden = list(net["pi"] if isinstance(net, dict) else net)
    activation = _ACTIVATIONS[policy_kwargs.get("activation_fn", torch.nn.Tanh).__name__]
    return {
        "training": dict(
            gamma=float(section["gamma"]),
            lambda_=float(section["gae_lambda"]),
            clip_param=float(section["clip_range"]),
            lr=lr,
            vf_loss_coeff=float(section["vf_coef"]),
            entropy_coeff=float(section["ent_coef"]),
            grad_clip=float(section["max_grad_norm"]),
        ),
        "model": dict(fcnet_hiddens=hidden, fcnet_activation=activation),
    }


def build_algo(cfg: RLlibConfig) -> Any:
    """The RLlib PPO algorithm of ``cfg`` (Ray must be initialised; see :func:`init_ray`)."""
    from ray.rllib.algorithms.ppo import PPOConfig
    from ray.rllib.core.rl_module.default_model_config import DefaultModelConfig

    if cfg.env_source == "creator":
        register_creators()
        env = creator_name(cfg.task)
    else:
        env = ENV_ID[cfg.task]
    hp = ppo_hyperparams(cfg.task)
    config = (
        PPOConfig()
        .environment(env=env)
        .framework("torch")
        .env_runners(
            num_env_runners=cfg.num_env_runners,
            num_envs_per_env_runner=cfg.num_envs_per_env_runner,
            gym_env_vectorize_mode=cfg.vectorize,
            num_cpus_per_env_runner=1,
        )
        .learners(num_learners=0)
        .training(
            train_batch_size_per_learner=cfg.train_batch_size,
            minibatch_size=cfg.minibatch_size,
            num_epochs=cfg.num_epochs,
            **hp["training"],
        )
        .rl_module(model_config=DefaultModelConfig(vf_share_layers=False, **hp["model"]))
        .debugging(seed=cfg.seed, log_level="ERROR")
    )
    return config.build_algo()


def init_ray(num_cpus: int = 2) -> None:
    """A local Ray instance: ``num_cpus`` CPUs, no dashboard, no usage stats."""
    os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")
    import ray

    if not ray.is_initialized():
        ray.init(num_cpus=num_cpus, include_dashboard=False, log_to_driver=False)


def episode_return_mean(result: dict[str, Any]) -> float:
    """The mean return of the episodes an iteration's result reports (``nan`` if none)."""
    from ray.rllib.utils.metrics import ENV_RUNNER_RESULTS, EPISODE_RETURN_MEAN

    value = result.get(ENV_RUNNER_RESULTS, {}).get(EPISODE_RETURN_MEAN)
    return math.nan if value is None else float(value)


def train(cfg: RLlibConfig) -> tuple[list[float], str]:
    """Train ``cfg.iterations`` iterations; returns the per-iteration mean returns and the
    checkpoint path.  Initialises Ray if needed (and leaves it running: the caller's choice)."""
    from ray.rllib.utils.metrics import ENV_RUNNER_RESULTS, NUM_ENV_STEPS_SAMPLED_LIFETIME

    init_ray(cfg.num_cpus)
    algo = build_algo(cfg)
    returns = []
    try:
        for i in range(cfg.iterations):
            t0 = time.perf_counter()
            result = algo.train()
            returns.append(episode_return_mean(result))
            steps = result.get(ENV_RUNNER_RESULTS, {}).get(NUM_ENV_STEPS_SAMPLED_LIFETIME, 0)
            print(
                f"iteration {i + 1}/{cfg.iterations}: episode_return_mean {returns[-1]:.3f}, "
                f"env steps {int(steps)}, {time.perf_counter() - t0:.1f} s",
                flush=True,
            )
        cfg.out_dir.mkdir(parents=True, exist_ok=True)
        checkpoint = str(algo.save_to_path(str(cfg.out_dir.resolve())))
    finally:
        algo.stop()
    print(f"checkpoint: {checkpoint}")
    return returns, checkpoint


def parse_args(argv: list[str] | None = None) -> RLlibConfig:
    d = RLlibConfig()
    p = argparse.ArgumentParser(
        prog="python -m training.rllib_ppo",
        description="Train RLlib PPO (new API stack) on an aeroassist task for a few iterations.",
    )
    p.add_argument("--task", default=d.task, help="pullup or cruise")
    p.add_argument("--iterations", type=int, default=d.iterations)
    p.add_argument("--env-source", default=d.env_source, choices=ENV_SOURCES)
    p.add_argument("--vectorize", default=d.vectorize, choices=VECTORIZE_MODES)
    p.add_argument("--num-env-runners", type=int, default=d.num_env_runners)
    p.add_argument("--num-envs-per-env-runner", type=int, default=d.num_envs_per_env_runner)
    p.add_argument("--train-batch-size", type=int, default=d.train_batch_size)
    p.add_argument("--minibatch-size", type=int, default=d.minibatch_size)
    p.add_argument("--num-epochs", type=int, default=d.num_epochs)
    p.add_argument("--seed", type=int, default=d.seed)
    p.add_argument("--num-cpus", type=int, default=d.num_cpus, help="CPUs of the local Ray")
    p.add_argument("--out", type=Path, default=None, help="default runs/rllib/<task>")
    a = p.parse_args(argv)
    try:
        return RLlibConfig(**{k: v for k, v in vars(a).items()})
    except ValueError as exc:
        p.error(str(exc))
        raise  # unreachable (p.error exits)


def main(argv: list[str] | None = None) -> None:
    cfg = parse_args(argv)
    try:
        train(cfg)
    finally:
        import ray

        ray.shutdown()


if __name__ == "__main__":
    main()

"""Which vec env trains fastest?  PPO steps/s with the native vector env vs SB3's DummyVecEnv and
SubprocVecEnv over the scalar env (same config otherwise), plus raw env stepping.

    python -m training.benchmark_vec [--task pullup] [--steps 65536] [--n-envs 32]

Prints one line per back end.  Numbers depend on the machine load; run them back to back.
"""

from __future__ import annotations

import argparse
import sys
import time
from dataclasses import replace

import numpy as np


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m training.benchmark_vec")
    p.add_argument("--task", default="pullup", choices=("pullup", "cruise"))
    p.add_argument("--config", default="training/configs/experiments/ppo.yml")
    p.add_argument("--steps", type=int, default=65536)
    p.add_argument("--n-envs", type=int, default=32)
    p.add_argument("--kinds", default="native,dummy,subproc")
    args = p.parse_args(argv)

    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecNormalize

    from training.config import TASK_ENV_ID, load_hyperparams
    from training.train import build_vec_env

    torch.set_num_threads(1)
    base = load_hyperparams(args.config, TASK_ENV_ID[args.task])
    for kind in args.kinds.split(","):
        cfg = replace(base, vec_env=kind, n_envs=args.n_envs)
        venv = build_vec_env(args.task, cfg, "ppo")
        # Raw stepping (random actions), then PPO training.
        venv.seed(0)
        venv.reset()
        n_raw = 200
        t0 = time.perf_counter()
        rng = np.random.default_rng(0)
        for _ in range(n_raw):
            venv.step(rng.uniform(-1, 1, (args.n_envs, 1)).astype(np.float32))
        raw_sps = n_raw * args.n_envs / (time.perf_counter() - t0)
        if cfg.normalize is not None:
            venv = VecNormalize(venv, **cfg.normalize)
        model = PPO(cfg.policy, venv, seed=0, device="cpu", **cfg.ppo_kwargs)
        t0 = time.perf_counter()
        model.learn(total_timesteps=args.steps)
        sps = model.num_timesteps / (time.perf_counter() - t0)
        venv.close()
        print(
            f"{args.task} {kind:8s} n_envs={args.n_envs}: env-only {raw_sps:9.0f} steps/s, "
            f"PPO {sps:7.0f} steps/s"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())

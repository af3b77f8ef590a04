"""Env throughput beside Gymnasium peers, measured in the same run.

Single env: steps/s of both aeroassist envs and of ``Pendulum-v1``, all through ``gym.make``
(same wrappers) and the same uniform random actions.  Vector env: env-steps/s of the native
aeroassist vector env and of Gymnasium's CartPole vector env at N = 4096.

Usage: ``python benchmarks/env_throughput.py [--steps 20000] [--num-envs 4096]``
"""

from __future__ import annotations

import argparse
import time

import gymnasium as gym

from aeroassist_env.registration import ENV_ID

PEERS_SINGLE = ["Pendulum-v1", ENV_ID["pullup"], ENV_ID["cruise"]]
PEERS_VECTOR = ["CartPole-v1", ENV_ID["pullup"], ENV_ID["cruise"]]


def single_steps_per_s(env_id: str, steps: int, seed: int = 0) -> float:
    env = gym.make(env_id)
    env.action_space.seed(seed)
    actions = [env.action_space.sample() for _ in range(steps)]
    env.reset(seed=seed)
    t0 = time.perf_counter()
    for a in actions:
        _, _, term, trunc, _ = env.step(a)
        if term or trunc:
            env.reset()
    return steps / (time.perf_counter() - t0)


def vector_steps_per_s(env_id: str, num_envs: int, steps: int, seed: int = 0) -> float:
    venv = gym.make_vec(env_id, num_envs=num_envs, vectorization_mode="vector_entry_point")
    venv.action_space.seed(seed)
    actions = [venv.action_space.sample() for _ in range(steps)]
    venv.reset(seed=seed)
    t0 = time.perf_counter()
    for a in actions:
        venv.step(a)
    return steps * num_envs / (time.perf_counter() - t0)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=20000, help="single-env steps per env")
    parser.add_argument("--vector-steps", type=int, default=200, help="vector steps per env")
    parser.add_argument("--num-envs", type=int, default=4096)
    parser.add_argument("--repeats", type=int, default=3, help="best of this many runs")
    args = parser.parse_args()
    print(
        f"single env, gym.make, uniform random actions, {args.steps} steps, best of {args.repeats}"
    )
    single = {}
    for env_id in PEERS_SINGLE:
        single[env_id] = max(single_steps_per_s(env_id, args.steps) for _ in range(args.repeats))
        print(f"  {env_id:40s} {single[env_id]:12,.0f} steps/s")
    print(f"vector env, N = {args.num_envs}, {args.vector_steps} steps, best of {args.repeats}")
    vector = {}
    for env_id in PEERS_VECTOR:
        vector[env_id] = max(
            vector_steps_per_s(env_id, args.num_envs, args.vector_steps)
            for _ in range(args.repeats)
        )
        print(f"  {env_id:40s} {vector[env_id]:12,.0f} env-steps/s")
    print("ratios (aeroassist / peer):")
    for env_id in PEERS_SINGLE[1:]:
        print(f"  single {env_id:33s} {single[env_id] / single['Pendulum-v1']:.2f} x Pendulum-v1")
    for env_id in PEERS_VECTOR[1:]:
        print(f"  vector {env_id:33s} {vector[env_id] / vector['CartPole-v1']:.2f} x CartPole-v1")


if __name__ == "__main__":
    main()

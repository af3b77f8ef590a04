"""Microseconds per ``predict`` call of the zero- and first-order laws (``python -m
benchmarks.controllers``), single observation and a batch of 4096, on the states of a paper
closed-loop trajectory fed in order (so z_f tracking does its one Newton step per call, as in
flight).  Targets (issue 3): zero-order <= 10 us single, first-order <= 100 us single, batched
cost per state >= 20x lower than single.  The scalar env's ``step`` is timed in the same run as
a peer (the machine's speed today).
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

# Run as a script (python benchmarks/controllers.py) this file's folder comes first on sys.path
# and its name would shadow the ``controllers`` package.
_HERE = Path(__file__).resolve().parent
sys.path[:] = [p for p in sys.path if Path(p or ".").resolve() != _HERE]

import gymnasium as gym  # noqa: E402
import numpy as np  # noqa: E402

import aeroassist_env  # noqa: E402, F401
from aeroassist_env.cases import paper_entries  # noqa: E402
from aeroassist_env.cruise_altitude import cruise_altitude_m  # noqa: E402
from aeroassist_env.observation import encode_observation  # noqa: E402
from aeroassist_env.params import Model  # noqa: E402
from aeroassist_env.registration import ENV_ID  # noqa: E402
from aeroassist_env.rollout import run_episode  # noqa: E402
from controllers import first_order, zero_order  # noqa: E402

_KEYS = ("entry_altitude_m", "entry_velocity_mps", "entry_fpa_rad")
# The benchmark cases: the paper's 90 km pull-up and 70 km cruise entry (aeroassist_env.cases).
CASES = {
    "pullup": dict(zip(_KEYS, paper_entries("pullup")[1], strict=True)),
    "cruise": dict(zip(_KEYS, paper_entries("cruise")[3], strict=True)),
}


def trajectory_observations(task: str) -> np.ndarray:
    """Observations along the zero-order closed loop of the benchmark case, shape (K, 5)."""
    kw = {"cruise_stop": "first-upward"} if task == "cruise" else {}
    ep = run_episode(zero_order.make_policy(task, None), task, CASES[task], **kw)
    model = Model()
    rows = []
    for t, h, v, g in zip(ep.time_s[:-1], ep.altitude_m, ep.velocity_mps, ep.fpa_rad, strict=False):
        target = (
            CASES[task]["entry_altitude_m"]
            if task == "pullup"
            else cruise_altitude_m(float(v), model, math, 70e3, 8)
        )
        rows.append(encode_observation(float(h), float(v), float(g), float(target), float(t)))
    return np.stack(rows)


def time_single(policy, obs: np.ndarray, repeats: int) -> tuple[float, float]:
    """(us per call over the episode, us of the first call incl. the full root solve).

    Best of ``repeats`` flights (the usual timeit practice: the minimum is the least disturbed
    by other load on a shared machine).
    """
    best, first = math.inf, math.inf
    for _ in range(repeats):
        policy.reset()
        t0 = time.perf_counter()
        policy.predict(obs[0], episode_start=np.array([True]))
        t1 = time.perf_counter()
        for o in obs[1:]:
            policy.predict(o)
        best = min(best, (time.perf_counter() - t1) / (len(obs) - 1))
        first = min(first, t1 - t0)
    return 1e6 * best, 1e6 * first


def time_batch(policy, obs: np.ndarray, n: int, steps: int, repeats: int, seed: int = 0) -> float:
    """us per state per call for a batch of n slots (perturbed copies of the trajectory),
    best of ``repeats``."""
    rng = np.random.default_rng(seed)
    jitter = rng.normal(0.0, 1e-4, (n, 5)).astype(np.float32)
    jitter[:, 3:] = 0.0
    k = min(steps, len(obs) - 1)
    best = math.inf
    for _ in range(repeats):
        policy.reset()
        policy.predict(obs[0] + jitter, episode_start=np.ones(n, dtype=bool))
        t0 = time.perf_counter()
        for j in range(1, k + 1):
            policy.predict(obs[j] + jitter, episode_start=np.zeros(n, dtype=bool))
        best = min(best, (time.perf_counter() - t0) / (k * n))
    return 1e6 * best


def env_step_us(task: str, steps: int = 2000) -> float:
    env = gym.make(ENV_ID[task], max_time_s=5000.0)
    env.reset(options=CASES[task])
    a = np.zeros(1, dtype=np.float32)
    t0 = time.perf_counter()
    for _ in range(steps):
        _, _, term, trunc, _ = env.step(a)
        if term or trunc:
            env.reset(options=CASES[task])
    return 1e6 * (time.perf_counter() - t0) / steps


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--batch", type=int, default=4096)
    parser.add_argument("--batch-steps", type=int, default=20)
    args = parser.parse_args(argv)
    print(f"{'law':14s} {'task':7s} {'single us':>10s} {'first call us':>14s} "
          f"{'batch us/state':>15s} {'ratio':>6s} {'target':>7s}")  # fmt: skip
    for task in ("pullup", "cruise"):
        obs = trajectory_observations(task)
        for name, mod, target in (
            ("zero_order", zero_order, 10.0),
            ("first_order", first_order, 100.0),
        ):
            pol = mod.make_policy(task, None)
            single, first = time_single(pol, obs, args.repeats)
            batch = time_batch(
                mod.make_policy(task, None), obs, args.batch, args.batch_steps, args.repeats
            )
            ok = "ok" if single <= target and single / batch >= 20 else "MISS"
            print(f"{name:14s} {task:7s} {single:10.1f} {first:14.1f} {batch:15.3f} "
                  f"{single / batch:6.0f} {ok:>7s}")  # fmt: skip
        print(f"{'(peer) env.step':14s} {task:7s} {env_step_us(task):10.1f}")


if __name__ == "__main__":
    main()

"""Rendering benchmark: ms per ``rgb_array`` frame, the env's reused figure (blitting, see
:mod:`aeroassist_env.render`) against a full matplotlib redraw of the same picture (the peer,
``render_trajectory``), measured in the same run over one pull-up episode (steady state: the
first frame, which builds the figure, is reported apart; median of 3 repeats).

Usage: ``.venv/bin/python benchmarks/render.py``.
"""

from __future__ import annotations

import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import gymnasium as gym  # noqa: E402
import numpy as np  # noqa: E402

from aeroassist_env.registration import ENV_ID  # noqa: E402
from aeroassist_env.render import render_trajectory  # noqa: E402


def episode_frames() -> tuple[float, float, float]:
    env = gym.make(ENV_ID["pullup"], render_mode="rgb_array")
    env.reset(seed=0)
    times, full = [], []
    done, k = False, 0
    while not done:
        _, _, term, trunc, _ = env.step(np.array([0.3], dtype=np.float32))
        done = term or trunc
        c0 = time.perf_counter()
        env.render()
        times.append(time.perf_counter() - c0)
        if k % 25 == 0:  # the peer is slow: sample it
            c0 = time.perf_counter()
            render_trajectory(env.unwrapped._history, "pullup", 3.0)
            full.append(time.perf_counter() - c0)
        k += 1
    return times[0], statistics.median(times[1:]), statistics.median(full)


def main() -> None:
    runs = [episode_frames() for _ in range(3)]
    first = statistics.median(r[0] for r in runs) * 1e3
    fast = statistics.median(r[1] for r in runs) * 1e3
    full = statistics.median(r[2] for r in runs) * 1e3
    print("rgb_array frame, pull-up episode (median of 3 repeats)")
    print(f"  env.render (reused figure)   {fast:8.2f} ms/frame  (first frame {first:.0f} ms)")
    print(f"  full redraw (peer)           {full:8.2f} ms/frame  ({full / fast:.0f}x slower)")


if __name__ == "__main__":
    main()

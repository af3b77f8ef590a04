"""Policies over random entries of a task's default envelope (nominal truth, no dispersion).

    python -m eval.envelope --task cruise --n 1000 --seed 0 [--policies zero first] [--out DIR]

Draws ``n`` entries from the env's own reset distribution (:func:`aeroassist_env.cases.
random_entries`), flies each policy once per entry in the native vector env and reports the
success rate, the losses, the end reasons and, for every miss, the entry and the state at the
end (altitude error, flight-path angle, reason): the numbers behind "the laws hand off from
>= 95 % of the envelope" (issue 9).  Writes ``envelope_<task>.json`` (with the env settings
used) to ``--out`` and prints a summary.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from aeroassist_env.cases import random_entries
from aeroassist_env.registration import ENV_ID
from aeroassist_env.rollout import run_batch
from aeroassist_env.tasks import TASKS
from eval.atomic import atomic_write_text, json_dumps
from eval.dispersion import policy_summary
from eval.suite import env_settings, package_version, registry_factories

__all__ = ["run_envelope", "main"]

_END_KEYS = ("cruise_altitude_error_m", "fpa_rad", "exit_altitude_error_m", "final_fpa_rad")


def run_envelope(
    task: str, n: int, seed: int, policies: tuple[str, ...] = ("zero", "first")
) -> dict[str, Any]:
    """Fly ``policies`` on ``n`` random envelope entries; the JSON-ready summary."""
    if task not in TASKS:
        raise ValueError(f"task must be one of {TASKS}, got {task!r}")
    entries = np.array(random_entries(task, n, seed))
    options = {
        "entry_altitude_m": entries[:, 0],
        "entry_velocity_mps": entries[:, 1],
        "entry_fpa_rad": entries[:, 2],
    }
    env = gym.make(ENV_ID[task])
    doc: dict[str, Any] = {
        "kind": "envelope",
        "package_version": package_version(),
        "task": task,
        "env_id": ENV_ID[task],
        "env_config": env_settings(env.unwrapped.config),
        "n": int(n),
        "seed": int(seed),
        "policies": {},
    }
    for name, factory in registry_factories(policies).items():
        t0 = time.perf_counter()
        out = run_batch(factory(task, env), task, n, options=options)
        res = policy_summary(out)
        misses = np.flatnonzero(~out["success"])
        res["misses"] = [
            {
                "entry": {"altitude_m": e[0], "velocity_mps": e[1], "fpa_rad": e[2]},
                "reason": str(out["reason"][i]),
                "velocity_loss_mps": float(out["velocity_loss_mps"][i]),
                **{k: float(out[k][i]) for k in _END_KEYS if k in out},
            }
            for i, e in zip(misses, entries[misses].tolist(), strict=True)
        ]
        res["wall_s"] = time.perf_counter() - t0
        doc["policies"][name] = res
    env.close()
    return doc


def summary_text(doc: dict[str, Any]) -> str:
    lines = [
        f"{doc['task']} envelope, {doc['n']} random entries (seed {doc['seed']}), {doc['env_id']}"
    ]
    for name, res in doc["policies"].items():
        loss = res["velocity_loss_successful_mps"]
        mean = "n/a" if loss["mean"] is None else f"{loss['mean']:.1f}"
        lines.append(
            f"  {name:12s} success {res['success_rate'] * 100:5.1f} %  "
            f"loss (successes) mean {mean} m/s  reasons {res['reasons']}"
        )
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m eval.envelope", description=__doc__.split("\n")[0])
    p.add_argument("--task", choices=TASKS, required=True)
    p.add_argument("--n", type=int, required=True, help="number of entries (1..100000)")
    p.add_argument("--seed", type=int, default=0, help="entry draw seed (>= 0)")
    p.add_argument("--policies", nargs="+", default=["zero", "first"])
    p.add_argument("--out", default="results", help="output directory (default: results)")
    args = p.parse_args(argv)
    if not 1 <= args.n <= 100000:
        p.error(f"--n must be in [1, 100000], got {args.n}")
    if args.seed < 0:
        p.error(f"--seed must be >= 0, got {args.seed}")
    if not args.out:
        p.error("--out must be a directory path, got ''")
    try:
        doc = run_envelope(args.task, args.n, args.seed, tuple(args.policies))
    except ValueError as exc:
        p.error(str(exc))
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    path = atomic_write_text(out / f"envelope_{args.task}.json", json_dumps(doc))
    sys.stdout.write(summary_text(doc) + f"wrote {path}\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())

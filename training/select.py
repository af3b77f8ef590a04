"""Checkpoint selection on a held-out validation set (not the paper cases or the test grid).

    python -m training.select --task cruise [--variant ppo] runs/NAME [--n 48] [--seed 2024]

Draws ``n`` entries from the task's default envelope with ``seed`` (disjoint in practice from
the paper cases and the evaluation grid), flies every checkpoint of the run (and its final
model) deterministically, and scores ``1000 * failures + mean gap to the exact optimum [%]``
(plus, for the v0 cruise band only, ``mean |altitude error| / 100 m``, which broke ties
towards meeting the cruise condition squarely; not on the v1 hand-off set, see :func:`score`).
The best one is copied to ``runs/NAME/best/`` with its score and step added to the metadata.
Fine-tuning after the behaviour-cloning warm start drifts (PPO's noise once the policy is near
the optimum), so the budget's last iterate is not always best.
"""

from __future__ import annotations

import argparse
import shutil
import sys
from pathlib import Path
from typing import Any

import numpy as np
import yaml


def validation_cases(task: str, n: int, seed: int) -> list[dict[str, float]]:
    """``n`` entries drawn from the task's default envelope (exit altitude = entry altitude)."""
    from aeroassist_env import EnvConfig

    rng = np.random.default_rng(seed)
    h, v, g = EnvConfig(task=task).entry_envelope.sample(rng, n)
    return [
        {"entry_altitude_m": float(a), "entry_velocity_mps": float(b), "entry_fpa_rad": float(c)}
        for a, b, c in zip(h, v, g, strict=True)
    ]


def score(task: str, res: dict[str, np.ndarray], ref: np.ndarray, band_tiebreak: bool) -> float:
    """``1000 * failures + mean gap [%]``; with ``band_tiebreak`` (the v0 cruise band) plus
    ``mean |altitude error| / 100 m``.  The v1 hand-off set needs no tie-break: a success is
    inside the set, and its optimum lies on the set's edge (|error| ~ 495 m), which the
    altitude term would charge as ~5 % of gap."""
    fails = int((~res["success"]).sum())
    gap = 100 * (res["velocity_loss_mps"] / ref - 1)
    s = 1000.0 * fails + float(np.nanmean(gap))
    if task == "cruise" and band_tiebreak:
        err = np.abs(res["cruise_altitude_error_m"])
        s += float(np.nanmean(np.where(np.isfinite(err), err, 1e4))) / 100.0
    return s


def band_tiebreak(task: str) -> bool:
    """Whether the task's current env is a cruise band (v0 rules), not the hand-off set."""
    if task != "cruise":
        return False
    from aeroassist_env.registration import ENV_ID
    from training.evaluate import _env_config

    return _env_config(ENV_ID[task]).cruise_stop != "handoff"


def stage_normalization(pkl: Path, folder: Path) -> Path:
    """Put the data-only ``normalization.npz`` of a training pickle into ``folder``: the file
    training wrote beside it, or, for runs from before it did, exported from the pickle (this
    run's own output, so unpickling it is trusted here; policies never unpickle)."""
    from controllers.ppo import NORMALIZATION_FILE, export_normalization

    if pkl.name == "vecnormalize.pkl":
        npz = pkl.with_name(NORMALIZATION_FILE)
    else:
        npz = pkl.with_name(pkl.name.replace("_vecnormalize_", "_normalization_")).with_suffix(
            ".npz"
        )
    target = folder / NORMALIZATION_FILE
    if npz.is_file():
        shutil.copy(npz, target)
        return target
    import pickle

    with pkl.open("rb") as fh:
        return export_normalization(pickle.load(fh), target)


def candidates(run: Path) -> list[tuple[int, Path, Path | None]]:
    out = []
    for z in (run / "checkpoints").glob("ppo_*_steps.zip"):
        step = int(z.stem.split("_")[1])
        pkl = z.with_name(f"ppo_vecnormalize_{step}_steps.pkl")
        out.append((step, z, pkl if pkl.exists() else None))
    if (run / "model.zip").exists():
        meta = yaml.safe_load((run / "metadata.yml").read_text())
        norm = run / "vecnormalize.pkl"
        out.append(
            (int(meta["total_timesteps"]), run / "model.zip", norm if norm.exists() else None)
        )
    return sorted(out)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m training.select")
    p.add_argument("--task", required=True, choices=("pullup", "cruise"))
    p.add_argument("--variant", default="ppo", choices=("ppo", "residual"))
    p.add_argument("--n", type=int, default=48)
    p.add_argument("--seed", type=int, default=2024)
    p.add_argument("--min-step", type=int, default=0)
    p.add_argument("run")
    args = p.parse_args(argv)

    import tempfile

    from controllers.ppo import make_policy
    from training.evaluate import evaluate_policy_on, exact_losses

    run = Path(args.run)
    meta = yaml.safe_load((run / "metadata.yml").read_text())
    cases = validation_cases(args.task, args.n, args.seed)
    ref = exact_losses(args.task, cases)["velocity_loss_mps"]
    tiebreak = band_tiebreak(args.task)
    best: tuple[float, int, Path, Path | None] | None = None
    for step, zip_path, pkl in candidates(run):
        if step < args.min_step:
            continue
        tmp = Path(tempfile.mkdtemp(prefix="sel_"))
        shutil.copy(zip_path, tmp / "model.zip")
        if pkl is not None:
            stage_normalization(pkl, tmp)
        (tmp / "metadata.yml").write_text(yaml.safe_dump(meta))
        pol: Any = make_policy(args.task, None, variant=args.variant, path=tmp)
        s = score(args.task, evaluate_policy_on(pol, args.task, cases), ref, tiebreak)
        print(f"step {step:>9d}: score {s:9.3f}", flush=True)
        if best is None or s < best[0]:
            best = (s, step, zip_path, pkl)
    assert best is not None, f"no checkpoint in {run}"
    out = run / "best"
    out.mkdir(exist_ok=True)
    shutil.copy(best[2], out / "model.zip")
    if best[3] is not None:
        shutil.copy(best[3], out / "vecnormalize.pkl")
        stage_normalization(best[3], out)
    wall = meta["training_wall_time_s"]
    import json

    at = json.loads((run / "run.json").read_text()).get("wall_time_s_at_checkpoints", {})
    meta.update(
        selected_step=best[1],
        selection={
            "n_validation": args.n,
            "validation_seed": args.seed,
            "score": round(best[0], 3),
        },
        training_wall_time_s_to_selected_step=at.get(str(best[1]), wall),
    )
    (out / "metadata.yml").write_text(yaml.safe_dump(meta, sort_keys=False))
    print(f"best: step {best[1]} score {best[0]:.3f} -> {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""One entry point to train PPO (plain or residual) on an aeroassist task.

Example::

    python -m training.train --task pullup --config training/configs/ppo_bc.yml --seed 0 \\
        --total-timesteps 2000000 --out runs/pullup_s0 [--resume] [--tensorboard runs/tb] \\
        [--variant ppo|residual]

Writes to ``--out``: ``model.zip``, ``vecnormalize.pkl`` (when the config normalizes),
``metadata.yml`` (the YAML section, seed, command, library versions, wall time, SPS) and
``checkpoints/`` (model + VecNormalize every ``checkpoint_freq`` steps).  ``--resume`` continues
from the newest checkpoint in ``--out/checkpoints`` (same config and seed required), so a killed
run loses at most one checkpoint interval.  Same seed + config -> same result on one machine
(torch with one thread, seeded env draws); a resumed run continues the schedules exactly but
its env draws after the resume point differ from an uninterrupted run's.
"""

from __future__ import annotations

import argparse
import json
import platform
import re
import shlex
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from controllers.ppo import NORMALIZATION_FILE, export_normalization
from training.config import TASK_ENV_ID, TrainConfig, load_hyperparams

__all__ = ["main", "train", "build_vec_env", "parse_args", "latest_checkpoint", "VARIANTS"]

VARIANTS = ("ppo", "residual")
CHECKPOINT_PREFIX = "ppo"


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    p = argparse.ArgumentParser(
        prog="aeroassist-train", description="Train a PPO guidance policy on an aeroassist task."
    )
    p.add_argument("--task", required=True, help="pullup or cruise")
    p.add_argument("--config", default="training/configs/ppo_bc.yml", help="RL-Zoo style YAML file")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument(
        "--total-timesteps", type=int, default=None, help="default: n_timesteps of the config"
    )
    p.add_argument("--out", required=True, help="output directory")
    p.add_argument(
        "--resume", action="store_true", help="continue from the newest checkpoint in --out"
    )
    p.add_argument("--tensorboard", default=None, help="TensorBoard log directory")
    p.add_argument(
        "--variant",
        default="ppo",
        help="ppo or residual (bounded correction to the zero-order law)",
    )
    p.add_argument("--no-progress-bar", action="store_true")
    p.add_argument(
        "--checkpoint-freq", type=int, default=None, help="override checkpoint_freq (env steps)"
    )
    return p.parse_args(argv)


def validate_args(args: argparse.Namespace) -> TrainConfig:
    """Check every input and load the config section; raises ValueError/FileNotFoundError early."""
    if args.task not in TASK_ENV_ID:
        raise ValueError(f"--task must be one of {sorted(TASK_ENV_ID)}, got {args.task!r}")
    if args.variant not in VARIANTS:
        raise ValueError(f"--variant must be one of {VARIANTS}, got {args.variant!r}")
    if args.total_timesteps is not None and args.total_timesteps < 1:
        raise ValueError(f"--total-timesteps must be >= 1, got {args.total_timesteps}")
    if args.checkpoint_freq is not None and args.checkpoint_freq < 1:
        raise ValueError(f"--checkpoint-freq must be >= 1, got {args.checkpoint_freq}")
    if not (0 <= args.seed < 2**32):
        raise ValueError(f"--seed must be in [0, 2**32), got {args.seed}")
    cfg = load_hyperparams(args.config, TASK_ENV_ID[args.task])
    # The env kwargs are checked by building one env (cheap) before any training starts.
    import gymnasium as gym

    gym.make(cfg.env_id, **cfg.env_kwargs).close()
    if args.variant == "residual":
        _base_policy(args.task, cfg)
    if cfg.relative_reward_floor_mps is not None:
        from training.reference import default_table_path

        if not default_table_path(args.task).is_file():
            raise FileNotFoundError(
                f"relative_reward_floor_mps needs {default_table_path(args.task)} "
                f"(python -m training.reference --task {args.task})"
            )
    if cfg.cruise_shaping_mps_per_km > 0 and args.task != "cruise":
        raise ValueError("cruise_shaping_mps_per_km applies to the cruise task only")
    return cfg


def _base_policy(task: str, cfg: TrainConfig) -> Any:
    """The zero-order law for the residual variant (built on the env's nominal model)."""
    import gymnasium as gym

    from controllers.zero_order import make_policy

    env = gym.make(cfg.env_id, **cfg.env_kwargs)
    try:
        return make_policy(task, env)
    finally:
        env.close()


def build_vec_env(task: str, cfg: TrainConfig, variant: str, n_envs: int | None = None) -> Any:
    """The (unnormalized) SB3 vec env of the task and variant, with episode statistics."""
    from stable_baselines3.common.vec_env import VecMonitor

    from training.reference import LossTable, default_table_path
    from training.vec import (
        CruiseShapingVecEnv,
        RelativeLossVecEnv,
        ResidualVecEnv,
        make_sb3_vec_env,
    )

    venv = make_sb3_vec_env(cfg.vec_env, cfg.env_id, n_envs or cfg.n_envs, cfg.env_kwargs)
    venv = VecMonitor(venv, info_keywords=("velocity_loss_mps", "success"))
    if cfg.cruise_shaping_mps_per_km > 0:
        if task != "cruise":
            raise ValueError("cruise_shaping_mps_per_km applies to the cruise task only")
        scale = venv.get_attr("config")[0].reward_scale_mps
        venv = CruiseShapingVecEnv(venv, cfg.cruise_shaping_mps_per_km, scale)
    if cfg.relative_reward_floor_mps is not None:
        table = LossTable.load(default_table_path(task))
        scale = venv.get_attr("config")[0].reward_scale_mps
        venv = RelativeLossVecEnv(venv, table, scale, cfg.relative_reward_floor_mps)
    if variant == "residual":
        venv = ResidualVecEnv(venv, _base_policy(task, cfg), cfg.residual_bound)
    return venv


def write_run_file(path: Path, state: dict[str, Any]) -> None:
    """Write ``run.json`` atomically (a temporary file beside it, then a rename)."""
    tmp = path.with_name(f".{path.name}.tmp")
    tmp.write_text(json.dumps(state, indent=1))
    tmp.replace(path)


def read_run_file(path: Path) -> dict[str, Any]:
    """``run.json`` of a run directory, or a ValueError naming it when it is corrupt."""
    try:
        state = json.loads(path.read_text())
    except (OSError, ValueError, UnicodeDecodeError) as exc:
        raise ValueError(f"corrupt run file {path} ({exc}); delete it to start over") from exc
    if not isinstance(state, dict):
        raise ValueError(f"corrupt run file {path} (not a JSON object); delete it to start over")
    return state


def checkpoint_normalization(folder: Path, step: int) -> Path:
    """The data-only normalization file of the checkpoint at ``step`` (beside its pickle)."""
    return folder / f"{CHECKPOINT_PREFIX}_normalization_{step}_steps.npz"


def latest_checkpoint(out: Path) -> tuple[Path, Path | None, int] | None:
    """(model zip, VecNormalize pkl or None, step) of the newest checkpoint under ``out``."""
    folder = out / "checkpoints"
    best: tuple[Path, Path | None, int] | None = None
    for zip_path in folder.glob(f"{CHECKPOINT_PREFIX}_*_steps.zip"):
        m = re.fullmatch(rf"{CHECKPOINT_PREFIX}_(\d+)_steps\.zip", zip_path.name)
        if not m:
            continue
        step = int(m.group(1))
        pkl = folder / f"{CHECKPOINT_PREFIX}_vecnormalize_{step}_steps.pkl"
        if best is None or step > best[2]:
            best = (zip_path, pkl if pkl.exists() else None, step)
    return best


def _cached_demonstrations(
    cache_dir: Path, cfg: TrainConfig, args: argparse.Namespace, base: Any
) -> dict:
    """Demonstrations are deterministic in (env id, env kwargs, count, seed, variant, exact
    warm start): reuse them across runs (they cost one exact solve per entry)."""
    import hashlib
    import pickle

    from training.bc import collect_demonstrations

    key = repr(
        (
            cfg.env_id,
            sorted(cfg.raw.get("env_kwargs", {}).items()),
            cfg.bc_episodes,
            args.seed,
            args.variant,
        )
        + (() if cfg.bc_warm_start == "auto" else (cfg.bc_warm_start,))
    )
    path = cache_dir / (hashlib.sha256(key.encode()).hexdigest()[:16] + ".pkl")
    if path.is_file():
        with path.open("rb") as fh:
            return {**pickle.load(fh), "from_cache": True}
    demos = collect_demonstrations(
        cfg.env_id,
        cfg.env_kwargs,
        cfg.bc_episodes,
        args.seed,
        base_policy=base,
        warm_start=cfg.bc_warm_start,
    )
    cache_dir.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".tmp")
    with tmp.open("wb") as fh:
        pickle.dump(demos, fh)
    tmp.replace(path)
    return demos


def _versions() -> dict[str, str]:
    import gymnasium
    import stable_baselines3
    import torch

    return {
        "python": platform.python_version(),
        "stable_baselines3": stable_baselines3.__version__,
        "torch": str(torch.__version__),
        "gymnasium": gymnasium.__version__,
        "numpy": np.__version__,
    }


def _run_key(args: argparse.Namespace, cfg: TrainConfig) -> dict[str, Any]:
    return {"task": args.task, "variant": args.variant, "seed": args.seed, "config": cfg.raw}


def train(args: argparse.Namespace) -> dict[str, Any]:
    """Train according to parsed ``args``; returns the metadata written beside the model."""
    cfg = validate_args(args)
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.callbacks import CallbackList
    from stable_baselines3.common.utils import set_random_seed
    from stable_baselines3.common.vec_env import VecNormalize

    torch.set_num_threads(1)  # shared 2-core machine; also makes runs reproducible
    out = Path(args.out)
    total = args.total_timesteps if args.total_timesteps is not None else cfg.n_timesteps
    ckpt_freq = args.checkpoint_freq if args.checkpoint_freq is not None else cfg.checkpoint_freq
    run_file = out / "run.json"
    resume_from = latest_checkpoint(out) if args.resume else None
    if args.resume:
        if resume_from is None:
            raise FileNotFoundError(f"--resume: no checkpoint in {out / 'checkpoints'}")
        if run_file.exists():
            previous = read_run_file(run_file)
            if previous.get("key") != json.loads(json.dumps(_run_key(args, cfg))):
                raise ValueError(
                    f"--resume: {out} was trained with another task/variant/seed/config"
                )
    out.mkdir(parents=True, exist_ok=True)
    set_random_seed(args.seed)
    venv = build_vec_env(args.task, cfg, args.variant)
    prior_wall = 0.0
    bc_info: dict[str, Any] = {}
    t_start = time.perf_counter()
    if resume_from is not None:
        zip_path, pkl_path, step = resume_from
        if cfg.normalize is not None:
            if pkl_path is None:
                raise FileNotFoundError(
                    f"--resume: checkpoint {zip_path.name} has no VecNormalize file"
                )
            try:  # this run's own checkpoint (trusted): SB3's pickle-based formats
                venv = VecNormalize.load(str(pkl_path), venv)
            except Exception as exc:  # noqa: BLE001 (corrupt file: one clear error)
                raise ValueError(f"--resume: corrupt checkpoint file {pkl_path} ({exc})") from exc
            venv.training = True
        try:
            model = PPO.load(
                str(zip_path), env=venv, device="cpu", tensorboard_log=args.tensorboard
            )
        except Exception as exc:  # noqa: BLE001 (corrupt file: one clear error)
            raise ValueError(f"--resume: corrupt checkpoint file {zip_path} ({exc})") from exc
        model.set_random_seed(args.seed + step)  # new env draws after the resume point
        if run_file.exists():
            prior_wall = float(
                read_run_file(run_file).get("wall_time_s_at_checkpoints", {}).get(str(step), 0.0)
            )
        print(f"resuming from {zip_path} at step {model.num_timesteps}", flush=True)
    else:
        if cfg.normalize is not None:
            venv = VecNormalize(venv, **cfg.normalize)
        model = PPO(
            cfg.policy,
            venv,
            seed=args.seed,
            device="cpu",
            verbose=0,
            tensorboard_log=args.tensorboard,
            **cfg.ppo_kwargs,
        )
        if cfg.bc_episodes > 0:
            from training.bc import pretrain, residual_targets

            t_bc = time.perf_counter()
            base = _base_policy(args.task, cfg) if args.variant == "residual" else None
            demos = _cached_demonstrations(out.parent / ".bc_cache", cfg, args, base)
            if base is not None:
                demos = residual_targets(demos, cfg.residual_bound)
            norm_env = venv if isinstance(venv, VecNormalize) else None
            bc_info = pretrain(model, norm_env, demos, cfg.bc_steps, cfg.bc_log_std, args.seed)
            bc_info.update(
                bc_episodes_kept=int(demos["episodes"]),
                bc_demo_seconds=round(demos["seconds"], 1),
                bc_demos_from_cache=bool(demos.get("from_cache", False)),
                bc_total_seconds=round(time.perf_counter() - t_bc, 1),
            )
            print(f"behaviour cloning: {bc_info}", flush=True)
    run_state = {"key": _run_key(args, cfg), "wall_time_s_at_checkpoints": {}}
    if resume_from is not None and run_file.exists():
        run_state["wall_time_s_at_checkpoints"] = read_run_file(run_file).get(
            "wall_time_s_at_checkpoints", {}
        )
    write_run_file(run_file, run_state)
    t0 = time.perf_counter()
    prior_wall += t0 - t_start  # warm start (demonstrations + cloning) counts as training time
    start_steps = model.num_timesteps
    checkpoint = _TimedCheckpoint(
        max(ckpt_freq // venv.num_envs, 1),
        out,
        run_file,
        run_state,
        t0,
        prior_wall,
        cfg.normalize is not None,
    )
    callbacks = CallbackList([checkpoint, _EpisodeStats()])
    remaining = max(total - model.num_timesteps, 0)
    if remaining > 0:
        model.learn(
            total_timesteps=remaining,
            callback=callbacks,
            progress_bar=not args.no_progress_bar,
            reset_num_timesteps=resume_from is None,
            tb_log_name=f"{args.task}_{args.variant}_s{args.seed}",
        )
    wall = time.perf_counter() - t0
    model.save(out / "model.zip")
    if isinstance(venv, VecNormalize):
        venv.save(str(out / "vecnormalize.pkl"))  # SB3's format, to resume training
        export_normalization(venv, out / NORMALIZATION_FILE)  # what policies load (data only)
    steps_done = model.num_timesteps - start_steps
    meta = {
        "task": args.task,
        "variant": args.variant,
        "env_id": cfg.env_id,
        "seed": args.seed,
        "command": shlex.join(["python", "-m", "training.train", *sys.argv[1:]])
        if sys.argv and sys.argv[0].endswith(("train.py", "__main__.py", "aeroassist-train"))
        else "train(" + json.dumps(vars(args)) + ")",
        "config_file": str(args.config),
        "config": cfg.raw,
        "total_timesteps": int(model.num_timesteps),
        "resumed_from_step": None if resume_from is None else resume_from[2],
        "training_wall_time_s": round(prior_wall + wall, 2),
        "this_session_wall_time_s": round(wall, 2),
        "steps_per_second": round(steps_done / wall, 1) if wall > 0 else None,
        "vec_env": cfg.vec_env,
        "n_envs": cfg.n_envs,
        "residual_bound": cfg.residual_bound if args.variant == "residual" else None,
        "normalize": cfg.normalize is not None,
        "behaviour_cloning": bc_info or None,
        "versions": _versions(),
        "torch_threads": 1,
        "machine": platform.machine(),
        "date_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
    }
    (out / "metadata.yml").write_text(yaml.safe_dump(meta, sort_keys=False))
    venv.close()
    return meta


def _callback_base() -> type:
    from stable_baselines3.common.callbacks import BaseCallback

    return BaseCallback


class _TimedCheckpoint(_callback_base()):  # type: ignore[misc]
    """Model (+ VecNormalize) every ``save_freq`` calls, with the cumulative wall time recorded."""

    def __init__(
        self,
        save_freq: int,
        out: Path,
        run_file: Path,
        run_state: dict,
        t0: float,
        prior_wall: float,
        norm: bool,
    ) -> None:
        super().__init__()
        self.save_freq, self.out, self.run_file, self.run_state = (
            save_freq,
            out,
            run_file,
            run_state,
        )
        self.t0, self.prior_wall, self.norm = t0, prior_wall, norm

    def _on_step(self) -> bool:
        if self.n_calls % self.save_freq == 0:
            folder = self.out / "checkpoints"
            folder.mkdir(parents=True, exist_ok=True)
            step = self.num_timesteps
            if self.norm:  # VecNormalize first: a checkpoint counts only once its zip exists
                vn = self.model.get_vec_normalize_env()
                vn.save(str(folder / f"{CHECKPOINT_PREFIX}_vecnormalize_{step}_steps.pkl"))
                export_normalization(vn, checkpoint_normalization(folder, step))
            tmp = folder / f"tmp_{step}.zip"
            self.model.save(tmp)
            tmp.replace(folder / f"{CHECKPOINT_PREFIX}_{step}_steps.zip")
            wall = self.prior_wall + time.perf_counter() - self.t0
            self.run_state["wall_time_s_at_checkpoints"][str(step)] = round(wall, 2)
            write_run_file(self.run_file, self.run_state)
        return True


class _EpisodeStats(_callback_base()):  # type: ignore[misc]
    """Log the success rate and velocity loss of finished training episodes."""

    def _on_step(self) -> bool:
        for info in self.locals.get("infos", ()):
            if "success" in info:
                self.logger.record_mean("aeroassist/success", float(info["success"]))
                self.logger.record_mean(
                    "aeroassist/velocity_loss_mps", float(info["velocity_loss_mps"])
                )
        return True


def main(argv: list[str] | None = None) -> int:
    """Console entry point (``aeroassist-train``)."""
    args = parse_args(argv)
    try:
        meta = train(args)
    except (ValueError, FileNotFoundError) as exc:
        print(f"aeroassist-train: error: {exc}", file=sys.stderr)
        return 2
    print(
        f"trained {meta['task']}/{meta['variant']} seed {meta['seed']}: "
        f"{meta['total_timesteps']} steps, "
        f"{meta['training_wall_time_s']:.1f} s, {meta['steps_per_second']} steps/s -> {args.out}",
        flush=True,
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())

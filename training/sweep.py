"""PPO sweeps: seeds x configs x tasks, each trial the ordinary training run, one table.

::

    python -m training.sweep --task pullup[,cruise] --config training/configs/ppo_bc.yml
        [--config other.yml ...] --seeds 0-9 [--variant ppo|residual] [--out runs/sweep]
        [--backend local|ray] [--address ADDR] [--cpus-per-trial 1]
        [--total-timesteps N] [--checkpoint-freq N] [--no-select]

Each trial is ``(task, config, variant, seed)`` and runs what one would run by hand:
:func:`training.train.train` into its own run directory ``<out>/<task>-<variant>-<config
stem>/seed<k>/`` (model, checkpoints, metadata, ``run.json``), then the validation selection
of :mod:`training.select` (``best/``; skipped with ``--no-select``), then the evaluation on the
paper cases and the 63-entry grid against the exact optimum (:mod:`training.evaluate`, the
cached references).  The trial's result is written atomically to ``trial.json`` in its run
directory.

Backends: ``local`` runs the trials one after the other in this process; ``ray`` lets Ray Tune
schedule them (one function trainable per trial, ``--cpus-per-trial`` CPUs each: as many at
once as the CPUs allow), on this machine or on the cluster at ``--address`` (then ``--out``
must be on a file system every node sees).  A trial that raises is recorded (``status:
error`` and the error text in its ``trial.json`` and in the table) and does not stop the
others.  Re-running the same sweep skips every trial whose ``trial.json`` says ``ok`` for the
same key (task, variant, seed, config section, budget) and continues an unfinished training
from its newest checkpoint (``--resume`` of training.train).

The aggregate is written atomically to ``<out>/RESULTS.md`` (the format of
``training/pretrained/RESULTS.md``, :mod:`training.make_results`: one row per seed and the
mean +- sd over the seeds of the paper-case losses and gaps; and a summary table with the
grid success) and ``<out>/sweep.json``.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import sys
import tempfile
import time
import traceback
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

__all__ = ["SweepConfig", "TrialSpec", "parse_seeds", "trials", "run_trial", "run_sweep", "main"]

from training.sweep_report import aggregate, results_markdown

PROG = "aeroassist-sweep"
TRIAL_FILE = "trial.json"
VARIANTS = ("ppo", "residual")


def parse_seeds(text: str) -> list[int]:
    """``"0-9"``, ``"0,3,5"`` or a mix (``"0-2,7"``): the seeds, in order, without repeats."""
    seeds: list[int] = []
    for part in (p.strip() for p in str(text).split(",")):
        try:
            if "-" in part[1:]:
                lo, hi = (int(x) for x in part.split("-", 1))
                if hi < lo:
                    raise ValueError
                seeds += range(lo, hi + 1)
            else:
                seeds.append(int(part))
        except ValueError:
            raise ValueError(
                f"--seeds: {part!r} is not a seed or a range lo-hi (e.g. 0-9 or 0,3,5)"
            ) from None
    if any(not 0 <= s < 2**32 for s in seeds):
        raise ValueError("--seeds: seeds must be in [0, 2**32)")
    return list(dict.fromkeys(seeds))


@dataclasses.dataclass(frozen=True)
class TrialSpec:
    """One trial: what ``python -m training.train`` gets, plus the sweep's steps after it."""

    task: str
    config: str  # absolute path of the hyperparameter file
    variant: str
    seed: int
    out: str  # absolute path of the run directory
    total_timesteps: int | None = None
    checkpoint_freq: int | None = None
    select: bool = True

    @property
    def name(self) -> str:
        return f"{self.task}-{self.variant}-{Path(self.config).stem}-s{self.seed}"

    @property
    def group(self) -> tuple[str, str, str]:
        return (self.task, self.variant, Path(self.config).stem)

    def train_argv(self, resume: bool) -> list[str]:
        argv = ["--task", self.task, "--config", self.config, "--seed", str(self.seed),
                "--variant", self.variant, "--out", self.out, "--no-progress-bar"]  # fmt: skip
        if self.total_timesteps is not None:
            argv += ["--total-timesteps", str(self.total_timesteps)]
        if self.checkpoint_freq is not None:
            argv += ["--checkpoint-freq", str(self.checkpoint_freq)]
        return argv + (["--resume"] if resume else [])


@dataclasses.dataclass(frozen=True)
class SweepConfig:
    """The sweep's command line, typed (:func:`parse_args`)."""

    tasks: tuple[str, ...]
    configs: tuple[str, ...]
    seeds: tuple[int, ...]
    variant: str = "ppo"
    out: str = "runs/sweep"
    backend: str = "local"
    address: str | None = None
    cpus_per_trial: float = 1.0
    total_timesteps: int | None = None
    checkpoint_freq: int | None = None
    select: bool = True
    progress: bool = True

    def __post_init__(self) -> None:
        from training.config import TASK_ENV_ID

        for task in self.tasks:
            if task not in TASK_ENV_ID:
                raise ValueError(f"--task must be of {sorted(TASK_ENV_ID)}, got {task!r}")
        if self.variant not in VARIANTS:
            raise ValueError(f"--variant must be one of {VARIANTS}, got {self.variant!r}")
        if self.backend not in ("local", "ray"):
            raise ValueError(f"--backend must be local or ray, got {self.backend!r}")
        if self.address is not None and self.backend != "ray":
            raise ValueError("--address: only valid with --backend ray")
        if not self.cpus_per_trial > 0:
            raise ValueError(f"--cpus-per-trial must be > 0, got {self.cpus_per_trial}")
        for flag, v in (("total-timesteps", self.total_timesteps), ("checkpoint-freq",
                        self.checkpoint_freq)):  # fmt: skip
            if v is not None and v < 1:
                raise ValueError(f"--{flag} must be >= 1, got {v}")
        if not self.seeds:
            raise ValueError("--seeds: no seed given")
        stems = [Path(c).stem for c in self.configs]
        if len(set(stems)) != len(stems):
            raise ValueError(f"--config: two files with one name {stems} (run dirs by name)")
        for path in self.configs:
            if not Path(path).is_file():
                raise FileNotFoundError(f"--config: file not found: {path}")


def parse_args(argv: Sequence[str] | None = None) -> SweepConfig:
    p = argparse.ArgumentParser(prog=PROG, description=__doc__.split("\n\n")[0])
    p.add_argument("--task", required=True, help="pullup, cruise or both (comma-separated)")
    p.add_argument(
        "--config", action="append", required=True, help="hyperparameter file (repeatable)"
    )
    p.add_argument("--seeds", required=True, help="e.g. 0-9 or 0,3,5")
    p.add_argument("--variant", default="ppo", choices=VARIANTS)
    p.add_argument("--out", default="runs/sweep", help="sweep directory (default %(default)s)")
    p.add_argument("--backend", default="local", choices=("local", "ray"))
    p.add_argument("--address", default=None, help="Ray cluster to attach to (--backend ray)")
    p.add_argument("--cpus-per-trial", type=float, default=1.0)
    p.add_argument("--total-timesteps", type=int, default=None, help="override n_timesteps")
    p.add_argument("--checkpoint-freq", type=int, default=None, help="override checkpoint_freq")
    p.add_argument("--no-select", action="store_true", help="evaluate the final model")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    a = p.parse_args(argv)
    tasks = tuple(dict.fromkeys(t.strip() for t in a.task.split(",") if t.strip()))
    return SweepConfig(
        tasks=tasks,
        configs=tuple(a.config),
        seeds=tuple(parse_seeds(a.seeds)),
        variant=a.variant,
        out=a.out,
        backend=a.backend,
        address=a.address,
        cpus_per_trial=a.cpus_per_trial,
        total_timesteps=a.total_timesteps,
        checkpoint_freq=a.checkpoint_freq,
        select=not a.no_select,
        progress=not a.quiet,
    )


def trials(cfg: SweepConfig) -> list[TrialSpec]:
    """Every (task, config, seed) of the sweep, with its run directory under ``cfg.out``."""
    out = Path(cfg.out).resolve()  # absolute: a Tune trial runs in its own working directory
    return [
        TrialSpec(
            task=task,
            config=str(Path(config).resolve()),
            variant=cfg.variant,
            seed=seed,
            out=str(out / f"{task}-{cfg.variant}-{Path(config).stem}" / f"seed{seed}"),
            total_timesteps=cfg.total_timesteps,
            checkpoint_freq=cfg.checkpoint_freq,
            select=cfg.select,
        )
        for task in cfg.tasks
        for config in cfg.configs
        for seed in cfg.seeds
    ]


# -- one trial ---------------------------------------------------------------------------------
def _atomic_write_text(path: Path, text: str) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w") as fh:
            fh.write(text)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def trial_key(spec: TrialSpec) -> dict[str, Any]:
    """What a finished trial must match to be reused: the training key and the sweep's steps."""
    from training.config import TASK_ENV_ID, load_hyperparams

    raw = load_hyperparams(spec.config, TASK_ENV_ID[spec.task]).raw
    return json.loads(
        json.dumps(
            {
                "task": spec.task,
                "variant": spec.variant,
                "seed": spec.seed,
                "config": raw,
                "total_timesteps": spec.total_timesteps,
                "checkpoint_freq": spec.checkpoint_freq,
                "select": spec.select,
            }
        )
    )


def finished(spec: TrialSpec) -> dict[str, Any] | None:
    """The recorded result of a trial that finished with the same key, else None."""
    path = Path(spec.out) / TRIAL_FILE
    try:
        doc = json.loads(path.read_text())
        if doc.get("status") == "ok" and doc.get("key") == trial_key(spec):
            return doc
    except (OSError, ValueError, TypeError):
        pass
    return None


def run_trial(spec: TrialSpec) -> dict[str, Any]:
    """Train, select and evaluate one trial; returns (and writes) its ``trial.json``.

    On an error the file records ``status: error`` and the traceback, and the error is raised
    again (the scheduler reports the trial as failed)."""
    done = finished(spec)
    if done is not None:
        return {**done, "reused": True}
    out = Path(spec.out)
    t0 = time.perf_counter()
    key = None
    try:
        key = trial_key(spec)
        result = _train_select_evaluate(spec)
    except BaseException as exc:
        doc = {
            "key": key,
            "name": spec.name,
            "spec": dataclasses.asdict(spec),
            "status": "error",
            "error": f"{type(exc).__name__}: {exc}",
            "traceback": traceback.format_exc(),
            "wall_s": round(time.perf_counter() - t0, 2),
        }
        _atomic_write_text(out / TRIAL_FILE, json.dumps(doc, indent=1))
        raise
    doc = {
        "key": key,
        "name": spec.name,
        "spec": dataclasses.asdict(spec),
        "status": "ok",
        "error": None,
        "wall_s": round(time.perf_counter() - t0, 2),
        "pid": os.getpid(),
        **result,
    }
    _atomic_write_text(out / TRIAL_FILE, json.dumps(doc, indent=1))
    return doc


def _train_select_evaluate(spec: TrialSpec) -> dict[str, Any]:
    import yaml

    from training.train import latest_checkpoint, parse_args, train

    out = Path(spec.out)
    # An unfinished run continues from its newest checkpoint (training.train checks that the
    # run dir holds the same task, variant, seed and config section, else a clear error).
    resume = latest_checkpoint(out) is not None
    t0 = time.perf_counter()
    meta = train(parse_args(spec.train_argv(resume)))
    train_s = time.perf_counter() - t0
    model_dir = out
    if spec.select:
        from training.select import main as select_main

        if select_main(["--task", spec.task, "--variant", spec.variant, str(out)]) != 0:
            raise RuntimeError(f"selection failed for {out}")
        model_dir = out / "best"
    select_s = time.perf_counter() - t0 - train_s
    report = evaluate_run(spec.task, spec.variant, model_dir)
    chosen = yaml.safe_load((model_dir / "metadata.yml").read_text())
    return {
        "run": str(out),
        "model": str(model_dir),
        "paper": report["paper"],
        "grid": report["grid"],
        "total_timesteps": meta["total_timesteps"],
        "selected_step": chosen.get("selected_step"),
        "training_wall_time_s": meta["training_wall_time_s"],
        "steps_per_second": meta["steps_per_second"],
        "train_s": round(train_s, 2),
        "select_s": round(select_s, 2),
    }


def evaluate_run(task: str, variant: str, model_dir: Path) -> dict[str, Any]:
    """Paper cases and grid of a trained model vs the exact optimum: what ``python -m
    training.evaluate --reference exact --json`` writes for one run."""
    import gymnasium as gym

    from controllers.ppo import make_policy
    from training.config import TASK_ENV_ID
    from training.evaluate import (
        evaluate_policy_on,
        exact_losses,
        grid_cases,
        paper_cases,
        summarize_results,
    )

    env = gym.make(TASK_ENV_ID[task])
    try:
        pol = make_policy(task, env, variant=variant, path=model_dir)
        out = {}
        for part, cases in (("paper", paper_cases(task)), ("grid", grid_cases(task))):
            res = evaluate_policy_on(pol, task, cases)
            out[part] = summarize_results(res, exact_losses(task, cases))
        return out
    finally:
        env.close()


# -- scheduling --------------------------------------------------------------------------------
def _run_local(
    todo: list[TrialSpec], progress: bool, report: Callable[[TrialSpec, dict], None]
) -> None:
    from tqdm import tqdm

    for spec in tqdm(todo, disable=not progress, desc="trials (local)"):
        try:
            doc = run_trial(spec)
        except Exception as exc:  # noqa: BLE001 (one trial's failure must not lose the others)
            doc = _error_doc(spec, exc)
        report(spec, doc)


def _error_doc(spec: TrialSpec, exc: BaseException) -> dict[str, Any]:
    """The failed trial's own ``trial.json`` (written by :func:`run_trial`), else from ``exc``."""
    try:
        doc = json.loads((Path(spec.out) / TRIAL_FILE).read_text())
        if doc.get("status") == "error":
            return doc
    except (OSError, ValueError):
        pass
    return {"name": spec.name, "status": "error", "error": f"{type(exc).__name__}: {exc}"}


def _tune_trainable(config: dict[str, Any]) -> None:
    """The Ray Tune function trainable: one trial, its result reported once (as JSON text)."""
    from ray import tune

    doc = run_trial(TrialSpec(**config["trial"]))
    tune.report({"status": doc["status"], "trial_json": json.dumps(doc)})


def _run_ray(
    todo: list[TrialSpec],
    cfg: SweepConfig,
    report: Callable[[TrialSpec, dict], None],
) -> None:
    from aeroassist_env.distributed import import_tune, init_ray

    tune = import_tune()
    init_ray(cfg.address, what="--backend ray")
    from tqdm import tqdm

    bar = tqdm(total=len(todo), disable=not cfg.progress, desc="trials (ray)")

    class _Progress(tune.Callback):
        def on_trial_complete(self, iteration: int, trials: list, trial: Any, **info: Any) -> None:
            bar.update(1)

        def on_trial_error(self, iteration: int, trials: list, trial: Any, **info: Any) -> None:
            bar.update(1)

    storage = Path(cfg.out).resolve() / "ray_tune"
    storage.mkdir(parents=True, exist_ok=True)
    tuner = tune.Tuner(
        tune.with_resources(_tune_trainable, {"cpu": cfg.cpus_per_trial}),
        param_space={"trial": tune.grid_search([dataclasses.asdict(s) for s in todo])},
        tune_config=tune.TuneConfig(num_samples=1, reuse_actors=False),
        run_config=tune.RunConfig(
            name=time.strftime("sweep-%Y%m%d-%H%M%S"),
            storage_path=str(storage),
            failure_config=tune.FailureConfig(max_failures=0, fail_fast=False),
            verbose=0,
            callbacks=[_Progress()],
        ),
    )
    try:
        grid = tuner.fit()
    finally:
        bar.close()
    by_out = {s.out: s for s in todo}
    seen = set()
    for result in grid:
        spec = TrialSpec(**result.config["trial"])
        spec = by_out.get(spec.out, spec)
        seen.add(spec.out)
        if result.error is None and result.metrics and "trial_json" in result.metrics:
            report(spec, json.loads(result.metrics["trial_json"]))
        else:
            report(spec, _error_doc(spec, result.error or RuntimeError("no result reported")))
    for spec in todo:
        if spec.out not in seen:
            report(spec, _error_doc(spec, RuntimeError("trial did not run")))


def run_sweep(cfg: SweepConfig) -> dict[str, Any]:
    """Run (or resume) the sweep; returns the aggregate written to ``sweep.json``."""
    if cfg.backend == "ray":
        from aeroassist_env.distributed import import_tune

        import_tune()  # before any work: a missing Ray fails fast
    specs = trials(cfg)
    out = Path(cfg.out).resolve()
    out.mkdir(parents=True, exist_ok=True)
    _warm_references(cfg.tasks)
    docs: dict[str, dict[str, Any]] = {}
    todo = []
    for spec in specs:
        done = finished(spec)
        if done is not None:
            docs[spec.out] = {**done, "reused": True}
        else:
            todo.append(spec)
    if docs and cfg.progress:
        print(f"{len(docs)} of {len(specs)} trials already finished: reused", flush=True)

    def report(spec: TrialSpec, doc: dict[str, Any]) -> None:
        docs[spec.out] = doc
        if doc.get("status") != "ok":
            print(f"trial {spec.name} failed: {doc.get('error')}", file=sys.stderr, flush=True)

    t0 = time.perf_counter()
    if todo:
        if cfg.backend == "local":
            _run_local(todo, cfg.progress, report)
        else:
            _run_ray(todo, cfg, report)
    wall = time.perf_counter() - t0
    agg = aggregate(cfg, specs, docs, wall)
    _atomic_write_text(out / "sweep.json", json.dumps(agg, indent=1))
    _atomic_write_text(out / "RESULTS.md", results_markdown(agg))
    return agg


def _warm_references(tasks: Sequence[str]) -> None:
    """The exact references of the paper cases, the grid and the validation set, once, here:
    the trials then only read the cache (solves there would race on its file)."""
    from training.evaluate import exact_losses, grid_cases, paper_cases
    from training.select import validation_cases

    for task in tasks:
        for cases in (paper_cases(task), grid_cases(task), validation_cases(task, 48, 2024)):
            exact_losses(task, cases)


def main(argv: Sequence[str] | None = None) -> int:
    """Console entry point; 0 when every trial finished, 1 when some failed, 2 bad input."""
    from aeroassist_env.distributed import RayUnavailable

    try:
        cfg = parse_args(argv)
        agg = run_sweep(cfg)
    except (ValueError, FileNotFoundError, RayUnavailable, ConnectionError) as exc:
        print(f"{PROG}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"{PROG}: interrupted; finished trials are kept in their run dirs", file=sys.stderr)
        return 130
    out = Path(cfg.out)
    print(
        f"{agg['ok']}/{agg['trials']} trials ok ({agg['reused']} reused), "
        f"{len(agg['failed'])} failed, {agg['wall_s']:.1f} s -> {out / 'RESULTS.md'}",
        flush=True,
    )
    return 0 if not agg["failed"] else 1


if __name__ == "__main__":
    sys.exit(main())

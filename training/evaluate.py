"""Evaluate trained PPO runs on the paper cases and an envelope grid (deterministic policy).

    python -m training.evaluate --task pullup runs/pullup_s0 [runs/pullup_s1 ...] [--variant ppo]
        [--reference zero|exact] [--json out.json]

Prints, per run, the velocity loss and success on the eight paper cases (Table 1 for the
pull-up, Table 2 for the cruise) and summary statistics over a grid of other envelope entries;
with ``--reference`` also the gap to another registered policy (the zero-order law, or the
exact optimum).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

import numpy as np

from aeroassist_env.cases import grid_entries, paper_entries

__all__ = [
    "paper_cases",
    "grid_cases",
    "evaluate_policy_on",
    "exact_losses",
    "reference_tag",
    "summarize_results",
    "main",
]


_KEYS = ("entry_altitude_m", "entry_velocity_mps", "entry_fpa_rad")


def paper_cases(task: str) -> list[dict[str, float]]:
    """The paper's entry conditions as reset options (:mod:`aeroassist_env.cases`)."""
    return [dict(zip(_KEYS, e, strict=True)) for e in paper_entries(task)]


def grid_cases(task: str) -> list[dict[str, float]]:
    """The 63-entry evaluation grid as reset options (:mod:`aeroassist_env.cases`)."""
    return [dict(zip(_KEYS, e, strict=True)) for e in grid_entries(task)]


def evaluate_policy_on(
    policy: Any, task: str, cases: list[dict[str, float]]
) -> dict[str, np.ndarray]:
    """Final info arrays of ``policy`` flown once from each case (native vector env)."""
    from aeroassist_env.rollout import run_batch

    keys = cases[0].keys()
    options = {k: np.array([c[k] for c in cases]) for k in keys}
    return run_batch(policy, task, len(cases), options=options, seed=0)


CACHE_FILE = Path(__file__).resolve().parent / "pretrained" / "exact_reference.json"


def _env_config(env_id: str) -> Any:
    import gymnasium as gym

    env = gym.make(env_id)
    try:
        return env.unwrapped.config
    finally:
        env.close()


def reference_tag(env_id: str) -> str:
    """The part of an exact-reference cache key that names the task's rules: the env id and,
    for the cruise, the stopping rule and its tolerances, read from the env's configuration
    (``AeroassistCruise-v1[handoff,500m,0.002rad]``).  An entry solved under one rule can so
    never be served for another, even if an id's settings change."""
    cfg = _env_config(env_id)
    tag = env_id.split(":", 1)[-1]
    if cfg.task == "cruise":
        tol_g = cfg.cruise_fpa_tol_rad if cfg.cruise_stop == "handoff" else 0.0
        tag += f"[{cfg.cruise_stop},{cfg.cruise_altitude_tol_m:g}m,{tol_g:g}rad]"
    return tag


def exact_losses(
    task: str, cases: list[dict[str, float]], env_id: str | None = None
) -> dict[str, np.ndarray]:
    """Exact-optimum velocity loss per case (``controllers.exact.solve_exact`` under the
    configuration of ``env_id``, default the task's current id; NaN: failed).

    Cached in ``training/pretrained/exact_reference.json`` under
    ``<reference_tag(env_id)>:<h>:<V>:<gamma>`` (see :func:`reference_tag`).
    """
    from aeroassist_env.registration import ENV_ID
    from controllers.exact import solve_exact

    env_id = env_id or ENV_ID[task]
    cfg = _env_config(env_id)
    if cfg.task != task:
        raise ValueError(f"{env_id} is a {cfg.task!r} env, not {task!r}")
    tag = reference_tag(env_id)
    cache = json.loads(CACHE_FILE.read_text()) if CACHE_FILE.exists() else {}
    out, new = [], False
    for c in cases:
        h, v, g = c["entry_altitude_m"], c["entry_velocity_mps"], c["entry_fpa_rad"]
        key = f"{tag}:{h:.1f}:{v:.2f}:{g:.6f}"
        if key not in cache:
            sol = solve_exact(task, h, v, g, config=cfg)
            cache[key] = sol.velocity_loss_mps if sol.success else None
            new = True
        out.append(np.nan if cache[key] is None else cache[key])
    if new:
        CACHE_FILE.write_text(json.dumps(cache, indent=0, sort_keys=True))
    return {"velocity_loss_mps": np.array(out, dtype=float)}


def summarize_results(
    res: dict[str, np.ndarray], ref: dict[str, np.ndarray] | None
) -> dict[str, Any]:
    """Losses, success, reasons and (with ``ref``, the exact optimum's losses) gaps of one set
    of cases, as ``trial.json`` and ``--json`` report them."""
    loss = res["velocity_loss_mps"]
    out: dict[str, Any] = {
        "loss_mps": [round(float(x), 2) for x in loss],
        "success": [bool(x) for x in res["success"]],
        "reason": [str(x) for x in res["reason"]],
    }
    if "cruise_altitude_error_m" in res:
        out["cruise_altitude_error_m"] = [
            round(float(x), 1) for x in res["cruise_altitude_error_m"]
        ]
    if ref is not None:
        out["ref_loss_mps"] = [round(float(x), 2) for x in ref["velocity_loss_mps"]]
        out["gap_pct"] = [round(float(x), 2) for x in 100 * (loss / ref["velocity_loss_mps"] - 1)]
    return out


def _run_dir(run: str) -> str:
    """A run directory, or a checkpoint zip (``.../ppo_<step>_steps.zip``) staged as one."""
    import tempfile
    from pathlib import Path

    path = Path(run)
    if path.suffix != ".zip":
        return run
    tmp = Path(tempfile.mkdtemp(prefix="ckpt_"))
    (tmp / "model.zip").symlink_to(path.resolve())
    norm = path.with_name(path.name.replace("ppo_", "ppo_vecnormalize_").replace(".zip", ".pkl"))
    if norm.exists():
        from training.select import stage_normalization

        stage_normalization(norm, tmp)
    meta = path.parent.parent / "run.json"
    if meta.exists():
        import json as _json

        key = _json.loads(meta.read_text())["key"]
        bound = key["config"].get("residual_bound", 0.5)
        (tmp / "metadata.yml").write_text(f"variant: {key['variant']}\nresidual_bound: {bound}\n")
    return str(tmp)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m training.evaluate")
    p.add_argument("--task", required=True, choices=("pullup", "cruise"))
    p.add_argument("--variant", default="ppo", choices=("ppo", "residual"))
    p.add_argument(
        "--reference", default=None, help="registered policy name to compare with (zero, exact)"
    )
    p.add_argument("--json", default=None)
    p.add_argument("runs", nargs="+")
    args = p.parse_args(argv)

    import gymnasium as gym

    from controllers.ppo import make_policy
    from controllers.registry import make_policy as make_registered
    from training.config import TASK_ENV_ID

    env = gym.make(TASK_ENV_ID[args.task])
    paper, grid = paper_cases(args.task), grid_cases(args.task)
    refs = None
    if args.reference == "exact":
        refs = (exact_losses(args.task, paper), exact_losses(args.task, grid))
    elif args.reference:
        ref_policy = make_registered(args.reference, args.task, env)
        refs = (
            evaluate_policy_on(ref_policy, args.task, paper),
            evaluate_policy_on(ref_policy, args.task, grid),
        )
    report: dict[str, Any] = {}
    for run in args.runs:
        pol = make_policy(args.task, env, variant=args.variant, path=_run_dir(run))
        rp = evaluate_policy_on(pol, args.task, paper)
        rg = evaluate_policy_on(pol, args.task, grid)
        sp = summarize_results(rp, None if refs is None else refs[0])
        sg = summarize_results(rg, None if refs is None else refs[1])
        report[run] = {"paper": sp, "grid": sg}
        line = (
            f"{run}: paper loss {sp['loss_mps']} success {sum(sp['success'])}/{len(sp['success'])}"
        )
        if "cruise_altitude_error_m" in sp:
            line += f" alt_err {sp['cruise_altitude_error_m']}"
        if refs is not None:
            line += f" ref {sp['ref_loss_mps']} gap% {sp['gap_pct']}"
        print(line)
        gl = np.array(sg["loss_mps"])
        line = (
            f"   grid: success {sum(sg['success'])}/{len(sg['success'])} loss mean {gl.mean():.2f}"
        )
        if refs is not None:
            gap = np.array(sg["gap_pct"])
            line += f" gap% mean {np.nanmean(gap):.2f} max {np.nanmax(gap):.2f}"
            line += f" min {np.nanmin(gap):.2f}"
        if "cruise_altitude_error_m" in sg:
            line += f" |alt_err| max {np.abs(sg['cruise_altitude_error_m']).max():.0f} m"
        print(line, flush=True)
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(report, fh, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""Markdown results table from ``training.evaluate --json`` files.

    python -m training.make_results --out training/pretrained/RESULTS.md \\
        pullup:ppo:results_pullup_ppo.json cruise:ppo:results_cruise_ppo.json ...

Each argument is ``task:policy:file``.  Per run: seed, paper-case losses with the gap to the
reference, success count, grid summary, training steps and wall time (from the run's
``metadata.yml``); and, per task and policy with several seeds, the mean and spread.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from training.evaluate import paper_cases


def _meta(run: str) -> dict[str, Any]:
    path = Path(run) / "metadata.yml"
    return yaml.safe_load(path.read_text()) if path.is_file() else {}


def _fmt(loss: float, gap: float | None) -> str:
    return f"{loss:.2f}" if gap is None else f"{loss:.2f} ({gap:+.2f}%)"


def task_table_header(task: str) -> list[str]:
    """Heading and column header of one task's table (a row per run: :func:`result_rows`)."""
    heads = [f"{c['entry_altitude_m'] / 1e3:.0f} km" for c in paper_cases(task)]
    return [
        f"### {task}",
        "",
        f"| task | policy | seed | {' | '.join(heads)} | paper success | grid success | "
        "grid gap mean / max [%] | max abs alt err paper / grid [m] | steps (selected) | "
        "wall to it [s] | SPS |",
        "|" + "---|" * (len(heads) + 10),
    ]


def result_rows(task: str, policy: str, results: dict[str, Any]) -> list[str]:
    rows = []
    for run, res in results.items():
        meta = _meta(run)
        p, g = res["paper"], res["grid"]
        gaps = p.get("gap_pct", [None] * len(p["loss_mps"]))
        cells = [_fmt(x, y) for x, y in zip(p["loss_mps"], gaps, strict=True)]
        succ = f"{sum(p['success'])}/{len(p['success'])}"
        gsucc = f"{sum(g['success'])}/{len(g['success'])}"
        ggap = g.get("gap_pct")
        gsum = "n/a" if ggap is None else f"{np.nanmean(ggap):.2f} / {np.nanmax(ggap):.2f}"
        alt = ""
        if "cruise_altitude_error_m" in p:
            alt = f"{np.max(np.abs(p['cruise_altitude_error_m'])):.0f} / "
            alt += f"{np.max(np.abs(g['cruise_altitude_error_m'])):.0f}"
        steps = meta.get("selected_step", meta.get("total_timesteps", ""))
        wall = meta.get(
            "training_wall_time_s_to_selected_step", meta.get("training_wall_time_s", "")
        )
        bc = meta.get("behaviour_cloning") or {}
        if bc.get("bc_demos_from_cache"):
            wall = f"{wall} + {bc['bc_demo_seconds']} demos"
        sps = meta.get("steps_per_second", "")
        rows.append(
            f"| {task} | {policy} | {meta.get('seed', '')} | {' | '.join(cells)} | {succ} | "
            f"{gsucc} | {gsum} | {alt} | {steps} | {wall} | {sps} |"
        )
    return rows


def spread_row(task: str, policy: str, results: dict[str, Any]) -> str | None:
    if len(results) < 2:
        return None
    losses = np.array([r["paper"]["loss_mps"] for r in results.values()])
    cells = [
        f"{m:.2f} ± {s:.2f}" for m, s in zip(losses.mean(0), losses.std(0, ddof=1), strict=True)
    ]
    if all("gap_pct" in r["paper"] for r in results.values()):
        gaps = np.array([r["paper"]["gap_pct"] for r in results.values()])
        cells = [
            f"{c} ({g.mean():+.2f} ± {g.std(ddof=1):.2f}%)"
            for c, g in zip(cells, gaps.T, strict=True)
        ]
    grid_max = [np.nanmax(r["grid"]["gap_pct"]) for r in results.values() if "gap_pct" in r["grid"]]
    gm = (
        f"max {np.mean(grid_max):.2f} ± {np.std(grid_max, ddof=1):.2f}" if len(grid_max) > 1 else ""
    )
    head = f"| {task} | {policy} | mean ± sd ({len(results)} seeds) |"
    return f"{head} {' | '.join(cells)} | | | {gm} | | | | |"


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m training.make_results")
    p.add_argument("--out", required=True)
    p.add_argument("--preamble", default=None, help="markdown file put before the tables")
    p.add_argument("inputs", nargs="+", help="task:policy:json")
    args = p.parse_args(argv)
    lines = []
    if args.preamble:
        lines += [Path(args.preamble).read_text().rstrip(), ""]
    by_task: dict[str, list[tuple[str, dict]]] = {}
    for item in args.inputs:
        task, policy, path = item.split(":", 2)
        by_task.setdefault(task, []).append((policy, json.loads(Path(path).read_text())))
    for task, entries in by_task.items():
        lines += task_table_header(task)
        for policy, results in entries:
            lines += result_rows(task, policy, results)
            spread = spread_row(task, policy, results)
            if spread:
                lines.append(spread)
        lines.append("")
    Path(args.out).write_text("\n".join(lines) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""Tables of an evaluation run: table1.md / table2.md (Markdown), summary.csv and the
terminal summary.

Each is a pure function of the runs (:class:`eval.suite.CaseRun`) returning text; writing the
files is :func:`eval.report.write_report`'s.
"""

from __future__ import annotations

import csv
import io
from collections.abc import Sequence
from typing import Any

from aeroassist_env.registration import ENV_ID
from aeroassist_env.tasks import TASK_END_REASONS, EnvConfig
from eval.suite import CaseRun

__all__ = ["markdown_table", "summary_csv", "terminal_summary"]


# -- cells -----------------------------------------------------------------------------------
def _f(x: Any, fmt: str = ".1f") -> str:
    return "" if x is None else format(x, fmt)


def _signed(x: Any, fmt: str = "+.1f") -> str:
    return "" if x is None else format(x, fmt)


def _paper(run: CaseRun, name: str, key: str) -> Any:
    return ((run.case.paper or {}).get(name) or {}).get(key)


def _status_cell(res: dict[str, Any]) -> str | None:
    if res["status"] == "ok":
        return None
    return f"**{res['status']}**"


def _gap_cell(res: dict[str, Any]) -> str:
    gap = res.get("optimality_gap_mps")
    if gap is None:
        return "n/a"
    text = f"{gap:+.1f}"
    if res.get("gap_comparable") is False:
        text += " (!)"
    return text


def _md(header: Sequence[str], rows: Sequence[Sequence[str]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(lines)


def _notes(runs: Sequence[CaseRun]) -> list[str]:
    notes = []
    seen = set()
    for run in runs:
        for name, res in run.results.items():
            if res["status"] != "ok":
                key = (name, res["status"], res["error"])
                if key in seen:
                    continue
                seen.add(key)
                notes.append(f"- `{name}` {res['status']} ({run.case.slug}): {res['error']}")
    return notes


def _cruise_rule_text(runs: Sequence[CaseRun]) -> str:
    """The stopping rule and tolerances the cruise runs used, read off their configs."""
    texts = set()
    for run in runs:
        cfg = run.config or EnvConfig(task="cruise", cruise_stop=run.cruise_stop or "handoff")
        if cfg.cruise_stop == "handoff":
            texts.add(
                f"Episodes end by the env's cruise rule `cruise_stop=handoff` "
                f"(`{ENV_ID['cruise'].split(':')[-1]}`): success = the first instant the state "
                f"is in the hand-off set |h - h_cr(V)| <= {cfg.cruise_altitude_tol_m:g} m and "
                f"|gamma| <= {cfg.cruise_fpa_tol_rad:g} rad (h_cr from the exact (22b)); misses "
                f"(apex, overshoot > {cfg.cruise_overshoot_m:g} m) are scored by their distance "
                "from the set."
            )
        else:
            texts.add(
                f"Episodes end by the env's cruise stopping rule (`cruise_stop={cfg.cruise_stop}`"
                "); success = the vehicle levels off (gamma = 0) within "
                f"{cfg.cruise_altitude_tol_m:g} m of the cruise altitude implied by its speed."
            )
    return "  ".join(sorted(texts))


# -- Markdown --------------------------------------------------------------------------------
def markdown_table(runs: Sequence[CaseRun], task: str) -> str:
    """Table 1 (pull-up) or Table 2 (cruise) with our values, the paper's and the gaps."""
    runs = [r for r in runs if r.case.task == task]
    if task == "pullup":
        title = "## Table 1: pull-up maneuver (ours vs the paper)"
        header = [
            "h_i [km]",
            "h_f [km]",
            "policy",
            "loss [m/s]",
            "paper",
            "diff",
            "time [s]",
            "paper",
            "diff",
            "end",
            "success",
            "h_f error [m]",
            "gamma_f [rad]",
            "max abs eta",
            "gap to exact [m/s]",
            "compute [ms/step]",
        ]
    else:
        title = "## Table 2: guidance to an optimal cruise altitude (ours vs the paper)"
        header = [
            "h_i [km]",
            "gamma_i [rad]",
            "V_i [m/s]",
            "policy",
            "loss [m/s]",
            "paper",
            "diff",
            "time [s]",
            "end",
            "success",
            "cruise alt. error [km]",
            "cruise residual",
            "eta_f",
            "max abs eta",
            "gap to exact [m/s]",
            "compute [ms/step]",
        ]
    rows = []
    for run in runs:
        c = run.case
        for name, res in run.results.items():
            r = res.get("residuals") or {}
            status = _status_cell(res)
            ms = res.get("compute_s_per_step")
            ms = None if ms is None else 1e3 * ms
            ok_cells = [
                status or _f(res["velocity_loss_mps"]),
                _f(_paper(run, name, "velocity_loss_mps"), "g"),
                _signed((res.get("paper_diff") or {}).get("velocity_loss_mps")),
            ]
            if task == "pullup":
                row = [
                    f"{c.entry_altitude_m / 1e3:g}",
                    f"{c.exit_or_entry_altitude_m / 1e3:g}",
                    name,
                    *ok_cells,
                    _f(res["maneuver_time_s"]),
                    _f(_paper(run, name, "maneuver_time_s"), "g"),
                    _signed((res.get("paper_diff") or {}).get("maneuver_time_s")),
                    res["reason"] or "",
                    "" if res["success"] is None else ("yes" if res["success"] else "**no**"),
                    _f(r.get("exit_altitude_error_m"), ".2g"),
                    _f(r.get("final_fpa_rad"), ".4f"),
                    _f(res["max_abs_eta"], ".2f"),
                    _gap_cell(res),
                    _f(ms, ".3g"),
                ]
            else:
                err = r.get("cruise_altitude_error_m")
                row = [
                    f"{c.entry_altitude_m / 1e3:g}",
                    f"{c.entry_fpa_rad:g}",
                    f"{c.entry_velocity_mps:g}",
                    name,
                    *ok_cells,
                    _f(res["maneuver_time_s"]),
                    res["reason"] or "",
                    "" if res["success"] is None else ("yes" if res["success"] else "**no**"),
                    _f(None if err is None else err / 1e3, "+.2f"),
                    _f(r.get("cruise_condition_residual"), "+.3f"),
                    _f(r.get("final_eta"), "+.2f"),
                    _f(res["max_abs_eta"], ".2f"),
                    _gap_cell(res),
                    _f(ms, ".3g"),
                ]
            rows.append(row)
    parts = [title, ""]
    truths = sorted({r.truth_atmosphere for r in runs})
    if truths != ["exponential"] and runs:
        parts += [
            f"Truth atmosphere: {', '.join(truths)} (guidance on the nominal exponential model; "
            "the paper's numbers are for the exponential model, so the differences to the "
            "paper include the model change).",
            "",
        ]
    if not rows:
        parts.append("(no case of this task in this run)")
        return "\n".join(parts) + "\n"
    parts.append(_md(header, rows))
    parts.append("")
    parts.append(
        "loss = entry speed - final speed; diff = ours - paper; gap to exact = loss - loss of "
        "`exact` on the same case (n/a when exact is missing or raised an error); compute = mean "
        "wall time of `predict` per 1 s control step, including any solve on the first call "
        "(`compute_s_first_step` in results.json)."
    )
    if task == "pullup":
        parts.append(
            "The paper gives the exact optimum (48 m/s) for the 90 km case only, and no "
            "exact maneuver time. `(!)` marks a gap where the policy or exact did not exit "
            "through h_f (not a like-for-like comparison)."
        )
    else:
        parts.append(_cruise_rule_text(runs))
        parts.append(
            "`(!)` marks a gap where the policy (or exact) missed the cruise condition: a loss "
            "smaller than exact's is then *not* an improvement, it comes from not reaching "
            "the cruise condition (see the altitude error and residual columns).  The paper "
            "prints no maneuver times and no exact loss for Table 2, and no stopping rule."
        )
    notes = _notes(runs)
    if notes:
        parts += ["", "Policies not evaluated:", *notes]
    return "\n".join(parts) + "\n"


# -- CSV -------------------------------------------------------------------------------------
_CSV_BASE = [
    "task",
    "entry_altitude_m",
    "entry_velocity_mps",
    "entry_fpa_rad",
    "exit_altitude_m",
    "truth_atmosphere",
    "policy",
    "status",
    "velocity_loss_mps",
    "paper_velocity_loss_mps",
    "diff_velocity_loss_mps",
    "maneuver_time_s",
    "paper_maneuver_time_s",
    "diff_maneuver_time_s",
    "success",
    "reason",
    "max_abs_eta",
    "optimality_gap_mps",
    "gap_comparable",
    "compute_s_per_step",
]


def summary_csv(runs: Sequence[CaseRun]) -> str:
    """One row per (case, policy); residual columns are the union over tasks (blank if n/a)."""
    residual_keys: list[str] = []
    for run in runs:
        for res in run.results.values():
            for k in res.get("residuals") or {}:
                if k not in residual_keys:
                    residual_keys.append(k)
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(_CSV_BASE + [f"residual_{k}" for k in residual_keys] + ["error"])
    for run in runs:
        c = run.case
        for name, res in run.results.items():
            diff = res.get("paper_diff") or {}
            row = [
                c.task,
                c.entry_altitude_m,
                c.entry_velocity_mps,
                c.entry_fpa_rad,
                c.exit_or_entry_altitude_m if c.task == "pullup" else "",
                run.truth_atmosphere,
                name,
                res["status"],
                res["velocity_loss_mps"],
                _paper(run, name, "velocity_loss_mps"),
                diff.get("velocity_loss_mps"),
                res["maneuver_time_s"],
                _paper(run, name, "maneuver_time_s"),
                diff.get("maneuver_time_s"),
                res["success"],
                res["reason"],
                res["max_abs_eta"],
                res["optimality_gap_mps"],
                res.get("gap_comparable"),
                res["compute_s_per_step"],
            ]
            row += [(res.get("residuals") or {}).get(k) for k in residual_keys]
            row.append(res["error"] or "")
            writer.writerow(["" if v is None else v for v in row])
    return buf.getvalue()


# -- terminal --------------------------------------------------------------------------------
def terminal_summary(runs: Sequence[CaseRun]) -> str:
    """Compact plain-text table: per case, each policy's loss (paper's in brackets)."""
    names: list[str] = []
    for run in runs:
        for n in run.results:
            if n not in names:
                names.append(n)
    blocks = []
    for task, title in (
        ("pullup", "Pull-up (Table 1): velocity loss [m/s] ours (paper), time [s]"),
        (
            "cruise",
            "Cruise (Table 2): velocity loss [m/s] ours (paper), cruise altitude error [km]",
        ),
    ):
        sel = [r for r in runs if r.case.task == task]
        if not sel:
            continue
        rows = [["h_i km", *names]]
        for run in sel:
            cells = [f"{run.case.entry_altitude_m / 1e3:g}"]
            for name in names:
                res = run.results.get(name)
                if res is None:
                    cells.append("")
                    continue
                if res["status"] != "ok":
                    cells.append(res["status"])
                    continue
                text = _f(res["velocity_loss_mps"])
                paper = _paper(run, name, "velocity_loss_mps")
                if paper is not None:
                    text += f" ({paper:g})"
                if task == "pullup":
                    text += f" {_f(res['maneuver_time_s'], '.0f')}s"
                else:
                    err = (res.get("residuals") or {}).get("cruise_altitude_error_m")
                    text += f" {_f(None if err is None else err / 1e3, '+.1f')}km"
                if not res["success"]:
                    # Ended by the task event but outside tolerance: a miss, not a crash.
                    miss = res["reason"] in TASK_END_REASONS
                    text += " MISS" if miss else f" FAIL:{res['reason']}"
                cells.append(text)
            rows.append(cells)
        widths = [max(len(r[i]) for r in rows) for i in range(len(rows[0]))]
        lines = [title]
        for k, r in enumerate(rows):
            lines.append("  ".join(cell.ljust(w) for cell, w in zip(r, widths, strict=True)))
            if k == 0:
                lines.append("  ".join("-" * w for w in widths))
        blocks.append("\n".join(lines))
    truths = sorted({r.truth_atmosphere for r in runs})
    if truths and truths != ["exponential"]:
        blocks.append(f"Truth atmosphere: {', '.join(truths)} (paper numbers: exponential model)")
    missing = _notes(runs)
    if missing:
        blocks.append("Not evaluated:\n" + "\n".join(m[2:] for m in missing))
    return "\n\n".join(blocks) + "\n"

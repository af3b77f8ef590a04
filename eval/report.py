"""Reports of an evaluation run: results.json, table1.md, table2.md, summary.csv and figures.

Every file is written atomically (a temporary file in the same directory, then
:func:`os.replace`), so a reader never sees a half-written file and an interrupted run leaves
the previous results intact.

Figures are the analogues of the paper's Figs. 2-7: altitude, velocity and normalized lift
coefficient eta = C_L/C_L* vs time for the 90 km pull-up (Figs. 2-4) and the 70 km cruise case
(Figs. 5-7), every policy overlaid.
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
import tempfile
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from aeroassist_env.cases import FIGURE_CASES
from aeroassist_env.registration import ENV_ID
from aeroassist_env.tasks import TASK_END_REASONS, EnvConfig
from eval.schema import RESULTS_SCHEMA, validate
from eval.suite import CaseRun, constants, package_version

__all__ = [
    "atomic_write_text",
    "atomic_write_bytes",
    "atomic_savefig",
    "results_document",
    "markdown_table",
    "summary_csv",
    "terminal_summary",
    "write_figures",
    "write_report",
    "json_dumps",
    "to_jsonable",
]


# -- atomic writes ---------------------------------------------------------------------------
def atomic_write_bytes(path: str | os.PathLike, data: bytes) -> Path:
    """Write ``data`` to ``path`` via a temporary file in the same directory + os.replace."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    return path


def atomic_write_text(path: str | os.PathLike, text: str) -> Path:
    """UTF-8 text version of :func:`atomic_write_bytes`."""
    return atomic_write_bytes(path, text.encode("utf-8"))


def atomic_savefig(fig: Any, path: str | os.PathLike, dpi: int = 110) -> Path:
    """Render a matplotlib figure to PNG in memory, then write it atomically."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi)
    return atomic_write_bytes(path, buf.getvalue())


def to_jsonable(x: Any) -> Any:
    """numpy scalars/arrays -> Python; NaN/inf -> None (JSON has neither)."""
    if isinstance(x, dict):
        return {str(k): to_jsonable(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [to_jsonable(v) for v in x]
    if isinstance(x, np.ndarray):
        return [to_jsonable(v) for v in x.tolist()]
    if isinstance(x, bool | np.bool_):
        return bool(x)
    if isinstance(x, int | np.integer):
        return int(x)
    if isinstance(x, float | np.floating):
        return float(x) if math.isfinite(x) else None
    return x


def json_dumps(doc: Any) -> str:
    """Strict JSON (no NaN) with 2-space indentation."""
    return json.dumps(to_jsonable(doc), indent=2, allow_nan=False) + "\n"


# -- results.json ----------------------------------------------------------------------------
def _run_constants(runs: Sequence[CaseRun]) -> dict[str, Any]:
    """The constants block from the configurations the runs used (not the defaults)."""
    configs = [r.config for r in runs if r.config is not None]
    stops = sorted({str(r.cruise_stop) for r in runs if r.case.task == "cruise"})
    stop = None if not stops else (stops[0] if len(stops) == 1 else ", ".join(stops))
    return constants(configs[0] if configs else None, cruise_stop=stop)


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


def results_document(runs: Sequence[CaseRun], extra: dict[str, Any] | None = None) -> dict:
    """The results.json document (schema 1), validated before it is returned."""
    doc: dict[str, Any] = {
        "schema": 1,
        "package_version": package_version(),
        "constants": _run_constants(runs),
        "cases": [run.as_json() for run in runs],
    }
    if extra:
        doc.update(extra)
    doc = to_jsonable(doc)
    validate(doc, RESULTS_SCHEMA)
    return doc


# -- tables ----------------------------------------------------------------------------------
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


# -- figures ---------------------------------------------------------------------------------
_QUANTITIES = (
    ("altitude", "altitude [km]", lambda ep: ep.altitude_m / 1e3),
    ("velocity", "velocity [m/s]", lambda ep: ep.velocity_mps),
    ("eta", "normalized lift coefficient eta = C_L/C_L* [-]", lambda ep: ep.eta),
)
_STYLES = {
    "exact": {"color": "black", "linestyle": "-", "linewidth": 2.0},
    "zero": {"color": "tab:blue", "linestyle": "--"},
    "first": {"color": "tab:red", "linestyle": "-."},
    "ppo": {"color": "tab:green", "linestyle": ":"},
    "residual_ppo": {"color": "tab:purple", "linestyle": (0, (5, 2, 1, 2))},
}


def _figure_name(run: CaseRun, quantity_index: int, quantity: str) -> str:
    tag = run.case.figure
    if tag in FIGURE_CASES:
        return f"fig{FIGURE_CASES[tag][quantity_index]}_{run.case.slug}_{quantity}.png"
    return f"{run.case.slug}_{quantity}.png"


def write_figures(
    runs: Sequence[CaseRun], out_dir: str | os.PathLike, all_cases: bool = False
) -> list[Path]:
    """Altitude, velocity and eta vs time, every policy overlaid, for the figure cases.

    The figure cases are those tagged in :data:`aeroassist_env.cases.PAPER_CASES` (Figs. 2-7); with
    ``all_cases`` every case gets its three figures.
    """
    import matplotlib

    matplotlib.use("Agg", force=False)
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    paths = []
    for run in runs:
        if not (all_cases or run.case.figure in FIGURE_CASES):
            continue
        eta_max = (run.config or EnvConfig()).nominal.vehicle.eta_max
        for qi, (quantity, ylabel, getter) in enumerate(_QUANTITIES):
            fig = Figure(figsize=(7.0, 4.5))
            FigureCanvasAgg(fig)
            ax = fig.add_subplot(1, 1, 1)
            for name, ep in run.episodes.items():
                style = _STYLES.get(name, {})
                y = getter(ep)
                res = run.results[name]
                label = f"{name} (loss {_f(res['velocity_loss_mps'])} m/s"
                err = (res.get("residuals") or {}).get("cruise_altitude_error_m")
                if res["success"]:
                    label += ")"
                elif res["reason"] in TASK_END_REASONS and err is not None:
                    label += f", missed cruise altitude by {err / 1e3:+.1f} km)"
                else:
                    label += f", failed: {res['reason']})"
                if quantity == "eta":
                    ax.step(ep.time_s, y, where="post", label=label, **style)
                else:
                    ax.plot(ep.time_s, y, label=label, **style)
            if quantity == "eta":
                ax.axhline(eta_max, color="0.6", linewidth=0.8)
                ax.axhline(-eta_max, color="0.6", linewidth=0.8)
            if quantity == "altitude" and run.case.task == "pullup":
                ax.axhline(run.case.exit_or_entry_altitude_m / 1e3, color="0.6", linewidth=0.8)
            skipped = [n for n, r in run.results.items() if r["status"] != "ok"]
            if skipped:
                fig.text(0.01, 0.01, "not evaluated: " + ", ".join(skipped), fontsize=7)
            ax.set_xlabel("time [s]")
            ax.set_ylabel(ylabel)
            ax.set_title(run.case.label + f" (truth: {run.truth_atmosphere})", fontsize=9)
            ax.grid(True, alpha=0.3)
            if run.episodes:
                ax.legend(fontsize=8)
            else:
                ax.text(0.5, 0.5, "no policy evaluated", ha="center", transform=ax.transAxes)
            fig.tight_layout()
            paths.append(atomic_savefig(fig, Path(out_dir) / _figure_name(run, qi, quantity)))
    return paths


def write_trajectories(runs: Sequence[CaseRun], out_dir: str | os.PathLike) -> Path:
    """All time histories in one compressed npz (keys ``<case>/<policy>/<quantity>``)."""
    arrays = {}
    for run in runs:
        for name, ep in run.episodes.items():
            for q in ("time_s", "altitude_m", "velocity_mps", "fpa_rad", "eta"):
                arrays[f"{run.case.slug}/{name}/{q}"] = getattr(ep, q)
    buf = io.BytesIO()
    np.savez_compressed(buf, **arrays)
    return atomic_write_bytes(Path(out_dir) / "trajectories.npz", buf.getvalue())


def write_report(
    runs: Sequence[CaseRun],
    out_dir: str | os.PathLike,
    extra: dict[str, Any] | None = None,
    all_figures: bool = False,
) -> dict[str, Any]:
    """Write every output file; returns ``{"results": path, ..., "figures": [paths]}``."""
    out = Path(out_dir)
    doc = results_document(runs, extra)
    paths: dict[str, Any] = {
        "results": atomic_write_text(out / "results.json", json_dumps(doc)),
        "table1": atomic_write_text(out / "table1.md", markdown_table(runs, "pullup")),
        "table2": atomic_write_text(out / "table2.md", markdown_table(runs, "cruise")),
        "summary": atomic_write_text(out / "summary.csv", summary_csv(runs)),
        "trajectories": write_trajectories(runs, out),
    }
    paths["figures"] = write_figures(runs, out, all_cases=all_figures)
    return paths

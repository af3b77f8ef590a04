"""Reports of an evaluation run: results.json, table1.md, table2.md, summary.csv and figures.

Every file is written atomically (a temporary file in the same directory, then
:func:`os.replace`), and so is every run: :func:`run_directory` writes the run into a temporary
directory beside the output directory and swaps it in at the end, so a reader sees either the
previous run or the new one, never new tables beside old figures, and an interrupted run leaves
the previous results intact.

The output directory is eval's: a run replaces the files of the previous run of its kind (the
report of the suite or of ``case``; each task's dispersion files) and keeps the other entries
(e.g. ``results/case/`` and the dispersion files beside the suite's report in ``results/``),
which are listed in the directory's :data:`RUN_MANIFEST`.  A directory that is neither new,
empty nor eval's (no manifest, entries eval does not write) is refused: a run never takes
over a directory holding the user's own files.

Figures are the analogues of the paper's Figs. 2-7: altitude, velocity and normalized lift
coefficient eta = C_L/C_L* vs time for the 90 km pull-up (Figs. 2-4) and the 70 km cruise case
(Figs. 5-7), every policy overlaid.
"""

from __future__ import annotations

import contextlib
import csv
import ctypes
import fnmatch
import io
import json
import math
import os
import shutil
import signal
import sys
import tempfile
import threading
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from aeroassist_env.cases import FIGURE_CASES
from aeroassist_env.registration import ENV_ID
from aeroassist_env.tasks import TASK_END_REASONS, EnvConfig
from eval.schema import RESULTS_SCHEMA, validate
from eval.suite import CaseRun, constants, package_version

__all__ = [
    "RUN_MANIFEST",
    "OutDirError",
    "check_out_dir",
    "run_directory",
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


# -- atomic runs -----------------------------------------------------------------------------
RUN_MANIFEST = ".aeroassist-eval.json"
"""File in an output directory listing, per kind of run, the files of its last run."""

# What eval writes, by kind of run, for directories written before the manifest existed.
_LEGACY_FILES = {
    "report": (
        "results.json",
        "table1.md",
        "table2.md",
        "summary.csv",
        "trajectories.npz",
        "fig*_*.png",
        "*_altitude.png",
        "*_velocity.png",
        "*_eta.png",
    ),
    "dispersion": ("dispersion_*.json", "dispersion_*_hist.png", "dispersion_*_samples.npz"),
}
_TEMP_FILES = (".*.tmp", ".*.run-*", ".*.old-*")  # ours, left by a killed process


def _legacy_kind_files(kind: str) -> tuple[str, ...]:
    if kind == "report":
        return _LEGACY_FILES["report"]
    task = kind.removeprefix("dispersion_")
    return (
        f"dispersion_{task}.json",
        f"dispersion_{task}_hist.png",
        f"dispersion_{task}_samples.npz",
    )


def _read_manifest(out: Path) -> dict[str, list[str]] | None:
    try:
        doc = json.loads((out / RUN_MANIFEST).read_text())
        runs = doc["runs"]
        if isinstance(runs, dict) and all(isinstance(v, list) for v in runs.values()):
            return {str(k): [str(n) for n in v] for k, v in runs.items()}
    except (OSError, ValueError, KeyError, TypeError):
        pass
    return None


def _looks_like_eval_output(path: Path) -> bool:
    """Every entry is something eval writes (a directory written before the manifest)."""
    patterns = [p for group in _LEGACY_FILES.values() for p in group] + list(_TEMP_FILES)
    for entry in path.iterdir():
        if entry.is_dir() and not entry.is_symlink():
            if _read_manifest(entry) is None and not _looks_like_eval_output(entry):
                return False
        elif not any(fnmatch.fnmatchcase(entry.name, p) for p in patterns):
            return False
    return True


class OutDirError(ValueError):
    """The output directory cannot be replaced by a run (:func:`check_out_dir`)."""


def check_out_dir(out_dir: str | os.PathLike) -> Path:
    """Raise ValueError unless a run may replace ``out_dir``: a new or empty directory, or one
    eval wrote (its :data:`RUN_MANIFEST`, or only files eval writes).  Returns the real path."""
    if not str(out_dir).strip():
        raise OutDirError("the output directory must be a non-empty path")
    out = Path(os.path.realpath(out_dir))
    if out.exists() and not out.is_dir():
        raise OutDirError(f"output directory {str(out_dir)!r} is a file")
    if out.parent == out:
        raise OutDirError(f"output directory {str(out_dir)!r} is a file system root")
    if out.is_dir() and _read_manifest(out) is None and not _looks_like_eval_output(out):
        raise OutDirError(
            f"output directory {str(out_dir)!r} holds files eval did not write (no "
            f"{RUN_MANIFEST}): a run replaces its output directory, so give a new or empty "
            "directory, or one of eval's"
        )
    return out


def _link_or_copy(src: str, dst: str) -> None:
    try:
        os.link(src, dst, follow_symlinks=False)
    except OSError:
        shutil.copy2(src, dst, follow_symlinks=False)


def _carry(src: Path, dst: Path) -> None:
    """Put ``src`` (an entry of the old directory) into the new one, leaving the old intact:
    hard links where possible (no data copied), else copies."""
    if src.is_dir() and not src.is_symlink():
        shutil.copytree(src, dst, symlinks=True, copy_function=_link_or_copy)
    elif src.is_symlink():
        os.symlink(os.readlink(src), dst)
    else:
        _link_or_copy(str(src), str(dst))


def _exchange(a: Path, b: Path) -> bool:
    """Atomically exchange two paths (Linux renameat2 RENAME_EXCHANGE); False if unsupported."""
    if not sys.platform.startswith("linux"):
        return False
    try:
        fn = ctypes.CDLL(None, use_errno=True).renameat2
    except (OSError, AttributeError):
        return False
    fn.argtypes = [ctypes.c_int, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_uint]
    fn.restype = ctypes.c_int
    at_fdcwd, rename_exchange = -100, 2
    return fn(at_fdcwd, os.fsencode(a), at_fdcwd, os.fsencode(b), rename_exchange) == 0


@contextlib.contextmanager
def _sigint_deferred() -> Iterator[None]:
    """Hold Ctrl-C until the block is done (the swap must not stop half-way)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    caught: list[Any] = []
    previous = signal.signal(signal.SIGINT, lambda *a: caught.append(a))
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)
    if caught:
        raise KeyboardInterrupt


def _swap_in(stage: Path, out: Path) -> None:
    """Make ``stage`` the directory ``out`` (the old one, if any, is removed)."""
    with _sigint_deferred():
        if not os.path.lexists(out):
            os.rename(stage, out)
            return
        if _exchange(stage, out):  # one atomic step: no instant without ``out``
            shutil.rmtree(stage, ignore_errors=True)  # the old run, now under the stage name
            return
        backup = out.parent / f".{out.name}.old-{stage.name.rsplit('-', 1)[-1]}"
        os.rename(out, backup)
        try:
            os.rename(stage, out)
        except BaseException:
            os.rename(backup, out)
            raise
        shutil.rmtree(backup, ignore_errors=True)


def _dir_mode(out: Path) -> int:
    """The old directory's permissions, or a new directory's (0777 less the umask)."""
    try:
        return out.stat().st_mode & 0o7777
    except OSError:
        umask = os.umask(0)
        os.umask(umask)
        return 0o777 & ~umask


@contextlib.contextmanager
def run_directory(out_dir: str | os.PathLike, kind: str) -> Iterator[Path]:
    """Write one run atomically: yields a temporary directory beside ``out_dir`` to write the
    run's files into; on success it becomes ``out_dir`` (in one rename), on any error or
    interrupt it is deleted and ``out_dir`` is left as it was.

    ``kind`` names the run's files in :data:`RUN_MANIFEST`: the previous files of that kind
    are dropped, every other entry of the old directory is carried over (hard links).  Two
    runs must not write into one directory at the same time.
    """
    out = check_out_dir(out_dir)
    out.parent.mkdir(parents=True, exist_ok=True)
    stage = Path(tempfile.mkdtemp(prefix=f".{out.name}.run-", dir=out.parent))
    os.chmod(stage, _dir_mode(out))  # mkdtemp's 0700 would make the results private
    try:
        yield stage
        new_files = sorted(p.name for p in stage.iterdir())
        runs: dict[str, list[str]] = {}
        if out.is_dir():
            manifest = _read_manifest(out)
            if manifest is not None and kind in manifest:
                previous = set(manifest[kind])
            else:
                previous = {
                    p.name
                    for p in out.iterdir()
                    if any(fnmatch.fnmatchcase(p.name, g) for g in _legacy_kind_files(kind))
                }
            for entry in sorted(out.iterdir()):
                name = entry.name
                if name == RUN_MANIFEST or name in previous or name in new_files:
                    continue
                if any(fnmatch.fnmatchcase(name, g) for g in _TEMP_FILES):
                    continue
                _carry(entry, stage / name)
            kept = {p.name for p in stage.iterdir()}
            for other, names in (manifest or {}).items():
                if other != kind and [n for n in names if n in kept]:
                    runs[other] = [n for n in names if n in kept]
        runs[kind] = new_files
        atomic_write_text(stage / RUN_MANIFEST, json.dumps({"runs": runs}, indent=2) + "\n")
        _swap_in(stage, out)
    except BaseException:
        shutil.rmtree(stage, ignore_errors=True)
        raise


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
    extra_files: dict[str, bytes] | None = None,
) -> dict[str, Any]:
    """Write every output file into ``out_dir``, as one run (:func:`run_directory`: a reader
    never sees a mix of two runs); returns ``{"results": path, ..., "figures": [paths]}``.

    ``extra_files``: more files of the run, ``{name: bytes}`` (e.g. the ``--json`` copy when
    it lies in ``out_dir``).
    """
    out = Path(out_dir)
    doc = results_document(runs, extra)
    with run_directory(out, "report") as stage:
        staged: dict[str, Any] = {
            "results": atomic_write_text(stage / "results.json", json_dumps(doc)),
            "table1": atomic_write_text(stage / "table1.md", markdown_table(runs, "pullup")),
            "table2": atomic_write_text(stage / "table2.md", markdown_table(runs, "cruise")),
            "summary": atomic_write_text(stage / "summary.csv", summary_csv(runs)),
            "trajectories": write_trajectories(runs, stage),
        }
        staged["figures"] = write_figures(runs, stage, all_cases=all_figures)
        for name, data in (extra_files or {}).items():
            atomic_write_bytes(stage / name, data)
    paths: dict[str, Any] = {k: out / v.name for k, v in staged.items() if k != "figures"}
    paths["figures"] = [out / f.name for f in staged["figures"]]
    return paths

"""Figures and time histories of an evaluation run.

Figures are the analogues of the paper's Figs. 2-7: altitude, velocity and normalized lift
coefficient eta = C_L/C_L* vs time for the 90 km pull-up (Figs. 2-4) and the 70 km cruise case
(Figs. 5-7), every policy overlaid (:func:`write_figures`); :func:`write_trajectories` writes
the time histories behind them (trajectories.npz).  Both write atomically (:mod:`eval.atomic`).
"""

from __future__ import annotations

import io
import os
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from aeroassist_env.cases import FIGURE_CASES
from aeroassist_env.tasks import TASK_END_REASONS, EnvConfig
from eval.atomic import atomic_savefig, atomic_write_bytes
from eval.suite import CaseRun
from eval.tables import _f

__all__ = ["write_figures", "write_trajectories"]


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

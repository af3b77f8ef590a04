"""``rgb_array`` rendering of an episode: altitude and eta = C_L / C_L* against time (Agg).

:class:`TrajectoryRenderer` builds the figure once and, per frame, restores the cached static
background (axes, ticks, labels, grid) and draws only the two curves (matplotlib blitting), so
a frame costs a few milliseconds instead of a full figure redraw.  The axis limits grow in
steps when the trajectory leaves them (then the background is redrawn once).
:func:`render_trajectory` is the one-shot full redraw (the reference picture, and what
``benchmarks/render.py`` measures the renderer against).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

__all__ = ["TrajectoryRenderer", "render_trajectory"]

_SIZE_IN, _DPI = (6.4, 4.8), 80
_T_STEP_S = 100.0  # time axis grows in multiples of this
_H_STEP_KM = 5.0  # altitude axis grows in multiples of this


def _columns(history: Sequence[tuple[float, float, float]]) -> tuple[np.ndarray, ...]:
    a = np.asarray(history, dtype=float).reshape(-1, 3)
    return a[:, 0], a[:, 1] / 1000.0, a[:, 2]


def _style(ax1, ax2, task: str, eta_max: float) -> None:
    ax1.set_ylabel("altitude [km]")
    ax1.set_title(f"Aeroassist {task}")
    ax1.grid(True, alpha=0.3)
    ax2.set_ylim(-eta_max * 1.05, eta_max * 1.05)
    ax2.set_ylabel("eta = C_L / C_L*")
    ax2.set_xlabel("time [s]")
    ax2.grid(True, alpha=0.3)


class TrajectoryRenderer:
    """Reusable figure for the frames of one env (see the module docstring)."""

    def __init__(self, task: str, eta_max: float) -> None:
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure

        self.fig = Figure(figsize=_SIZE_IN, dpi=_DPI)
        self.canvas = FigureCanvasAgg(self.fig)
        self.ax1, self.ax2 = self.fig.subplots(2, 1, sharex=True)
        _style(self.ax1, self.ax2, task, eta_max)
        (self.h_line,) = self.ax1.plot([], [], color="tab:blue", animated=True)
        (self.eta_line,) = self.ax2.plot(
            [], [], color="tab:red", drawstyle="steps-post", animated=True
        )
        self.fig.tight_layout()
        self._limits: tuple[float, float, float] | None = None
        self._background = None

    def _needed_limits(self, t: np.ndarray, h: np.ndarray) -> tuple[float, float, float]:
        t_hi = _T_STEP_S * max(1, math.ceil(float(np.nanmax(t)) / _T_STEP_S + 1e-9))
        finite = h[np.isfinite(h)]
        lo, hi = (float(finite.min()), float(finite.max())) if finite.size else (0.0, 1.0)
        if self._limits is not None:
            _, old_lo, old_hi = self._limits
            if old_lo <= lo and hi <= old_hi and t_hi <= self._limits[0]:
                return self._limits
        h_lo = _H_STEP_KM * math.floor(lo / _H_STEP_KM - 0.5)
        h_hi = _H_STEP_KM * math.ceil(hi / _H_STEP_KM + 0.5)
        t_hi = max(t_hi, self._limits[0] if self._limits is not None else 0.0)
        return t_hi, h_lo, h_hi

    def frame(self, history: Sequence[tuple[float, float, float]]) -> np.ndarray:
        """HxWx3 uint8 picture of ``history`` = [(t [s], h [m], eta), ...]."""
        t, h, eta = _columns(history)
        limits = self._needed_limits(t, h)
        if limits != self._limits or self._background is None:
            self._limits = limits
            self.ax1.set_xlim(0.0, limits[0])
            self.ax1.set_ylim(limits[1], limits[2])
            self.canvas.draw()  # the static part, once per change of limits
            self._background = self.canvas.copy_from_bbox(self.fig.bbox)
        self.canvas.restore_region(self._background)
        self.h_line.set_data(t, h)
        self.eta_line.set_data(t, eta)
        self.ax1.draw_artist(self.h_line)
        self.ax2.draw_artist(self.eta_line)
        return np.asarray(self.canvas.buffer_rgba())[:, :, :3].copy()


def render_trajectory(
    history: Sequence[tuple[float, float, float]], task: str, eta_max: float
) -> np.ndarray:
    """One-shot full redraw of the same picture (autoscaled axes)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    t, h, eta = _columns(history)
    fig = Figure(figsize=_SIZE_IN, dpi=_DPI)
    canvas = FigureCanvasAgg(fig)
    ax1, ax2 = fig.subplots(2, 1, sharex=True)
    ax1.plot(t, h, color="tab:blue")
    ax2.step(t, eta, where="post", color="tab:red")
    _style(ax1, ax2, task, eta_max)
    fig.tight_layout()
    canvas.draw()
    return np.asarray(canvas.buffer_rgba())[:, :, :3].copy()

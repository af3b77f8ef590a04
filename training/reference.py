"""Exact-optimum velocity loss over the entry envelope, tabulated, for relative-loss rewards.

The per-step reward -dV/100 weighs every episode by its absolute loss: a 100 km pull-up
(optimum ~15 m/s) contributes ~10x less gradient signal than a 70 km one (~140 m/s), so PPO
fits the high entries least precisely, while the targets are *relative* (within x % of the
optimum on every case).  Multiplying an episode's rewards by a positive constant that depends
only on its entry state leaves the optimal policy from that entry unchanged, so training with
``reward * reference_scale / L*(entry)`` (L* = exact optimum, interpolated from this table)
optimizes every entry on the same relative footing.  Build the table with

    python -m training.reference --task pullup [--out training/tables/pullup_exact_loss.npz]

(about 500 collocation solves of :func:`controllers.exact.solve_exact`).
"""

from __future__ import annotations

import argparse
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from aeroassist_env.cases import cruise_line_fpa_rad

__all__ = ["LossTable", "build_table", "default_table_path", "GRIDS"]

TABLE_DIR = Path(__file__).resolve().parent / "tables"

# Grids cover the (slightly widened) training envelopes.  Cruise: fpa offset from the Table 2
# line (-0.035 rad at 70 km to -0.065 rad at 100 km, extrapolated).
GRIDS = {
    "pullup": {
        "altitude_m": np.arange(66e3, 104e3 + 1, 2e3),
        "velocity_mps": np.linspace(7900.0, 8500.0, 5),
        "fpa_rad": np.linspace(-0.034, -0.006, 5),
    },
    "cruise": {
        "altitude_m": np.arange(66e3, 104e3 + 1, 2e3),
        "velocity_mps": np.linspace(8700.0, 9300.0, 5),
        "fpa_rad": np.linspace(-0.007, 0.007, 5),  # offset from the Table 2 line
    },
}


def default_table_path(task: str) -> Path:
    return TABLE_DIR / f"{task}_exact_loss.npz"


@dataclass(frozen=True)
class LossTable:
    """Exact optimum loss L*(h, V, gamma) on a regular grid, log-linear interpolation, clamped to
    the grid (NaN cells, failed solves, are filled from the nearest finite neighbour)."""

    task: str
    altitude_m: np.ndarray
    velocity_mps: np.ndarray
    fpa_rad: np.ndarray
    loss_mps: np.ndarray  # (n_h, n_v, n_g)

    @classmethod
    def load(cls, path: str | Path) -> LossTable:
        path = Path(path)
        if not path.is_file():
            raise FileNotFoundError(
                f"loss table not found: {path} (build it with python -m training.reference)"
            )
        d = np.load(path)
        return cls(str(d["task"]), d["altitude_m"], d["velocity_mps"], d["fpa_rad"], d["loss_mps"])

    def save(self, path: str | Path) -> None:
        Path(path).parent.mkdir(parents=True, exist_ok=True)
        np.savez(
            path,
            task=self.task,
            altitude_m=self.altitude_m,
            velocity_mps=self.velocity_mps,
            fpa_rad=self.fpa_rad,
            loss_mps=self.loss_mps,
        )

    def __call__(
        self, altitude_m: np.ndarray, velocity_mps: np.ndarray, fpa_rad: np.ndarray
    ) -> np.ndarray:
        from scipy.interpolate import RegularGridInterpolator

        g = np.asarray(fpa_rad, dtype=float)
        if self.task == "cruise":
            g = g - cruise_line_fpa_rad(altitude_m)
        axes = (self.altitude_m, self.velocity_mps, self.fpa_rad)
        pts = [
            np.clip(np.asarray(x, dtype=float), ax[0], ax[-1])
            for x, ax in zip((altitude_m, velocity_mps, g), axes, strict=True)
        ]
        # log-linear: the loss varies by orders of magnitude (and convexly) over the envelope
        interp = RegularGridInterpolator(
            axes, np.log(np.maximum(_filled(self.loss_mps), 1e-3)), method="linear"
        )
        arrays = np.broadcast_arrays(*pts)
        return np.exp(
            interp(np.stack([a.reshape(-1) for a in arrays], axis=-1)).reshape(arrays[0].shape)
        )


def _filled(values: np.ndarray) -> np.ndarray:
    out = values.copy()
    bad = ~np.isfinite(out)
    if bad.any():
        good = np.argwhere(~bad)
        for idx in np.argwhere(bad):
            nearest = good[np.argmin(((good - idx) ** 2).sum(axis=1))]
            out[tuple(idx)] = values[tuple(nearest)]
    return out


def build_table(task: str) -> LossTable:
    """Solve the exact problem at every grid point (warm-started along the fpa axis)."""
    from controllers.exact import solve_exact

    grid = GRIDS[task]
    hs, vs, gs = grid["altitude_m"], grid["velocity_mps"], grid["fpa_rad"]
    loss = np.full((len(hs), len(vs), len(gs)), np.nan)
    for i, h in enumerate(hs):
        for j, v in enumerate(vs):
            for k, g in enumerate(gs):
                fpa = g + (cruise_line_fpa_rad(h) if task == "cruise" else 0.0)
                sol = solve_exact(task, float(h), float(v), float(fpa))
                if sol.success:
                    loss[i, j, k] = sol.velocity_loss_mps
    return LossTable(task, hs, vs, gs, loss)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m training.reference")
    p.add_argument("--task", required=True, choices=("pullup", "cruise"))
    p.add_argument("--out", default=None)
    args = p.parse_args(argv)
    t0 = time.perf_counter()
    table = build_table(args.task)
    out = Path(args.out) if args.out else default_table_path(args.task)
    table.save(out)
    n_bad = int((~np.isfinite(table.loss_mps)).sum())
    print(f"{out}: {table.loss_mps.size} points, {n_bad} failed, {time.perf_counter() - t0:.1f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())

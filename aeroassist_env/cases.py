"""The paper's evaluation cases and the numbers it prints for them (Tables 1 and 2), and the
envelope grids every layer evaluates on: the one definition of these facts (eval, training,
benchmarks and tests import them; tests through ``tests/conftest.py``).

Adding a case is one line in :data:`PAPER_CASES` (or build a :class:`Case` for any entry
condition; ``paper=None`` then).  Table 1 (pull-up): entry speed 8200 m/s, entry flight-path
angle -0.02 rad, exit altitude = entry altitude; the paper's exact optimum (48 m/s) is given
for the 90 km case only.  Table 2 (guidance to an optimal cruise altitude): entry speed
9000 m/s, the entry angle paired with the altitude; the paper prints losses only (no times,
and no exact value for any case).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from itertools import product
from typing import Any

import numpy as np

from aeroassist_env.config import (
    TABLE2_FPA_AT_70KM_RAD,
    TABLE2_FPA_AT_100KM_RAD,
    TASKS,
    EnvConfig,
)

__all__ = [
    "Case",
    "PAPER_CASES",
    "pullup_case",
    "cruise_case",
    "paper_numbers",
    "paper_cases",
    "paper_entries",
    "FIGURE_CASES",
    "TABLE2_FPA_AT_70KM_RAD",
    "TABLE2_FPA_AT_100KM_RAD",
    "cruise_line_fpa_rad",
    "grid_entries",
    "random_entries",
]


@dataclass(frozen=True)
class Case:
    """One entry condition of one task, with the paper's numbers when it is a paper case.

    Attributes
    ----------
    task : str
        ``"pullup"`` or ``"cruise"``.
    entry_altitude_m, entry_velocity_mps, entry_fpa_rad : float
        Entry state (h_i, V_i, gamma_i).
    exit_altitude_m : float or None
        Pull-up exit altitude h_f (``None`` for cruise).
    paper : dict or None
        ``{policy: {"velocity_loss_mps": x, "maneuver_time_s": y or None}}``.
    figure : str or None
        Tag of the paper figures this case reproduces (``"pullup"``: Figs. 2-4,
        ``"cruise"``: Figs. 5-7).
    """

    task: str
    entry_altitude_m: float
    entry_velocity_mps: float
    entry_fpa_rad: float
    exit_altitude_m: float | None = None
    paper: dict[str, dict[str, float | None]] | None = field(default=None, compare=False)
    figure: str | None = None

    def __post_init__(self) -> None:
        if self.task not in ("pullup", "cruise"):
            raise ValueError(f"Case.task must be 'pullup' or 'cruise', got {self.task!r}")
        if self.task == "cruise" and self.exit_altitude_m is not None:
            raise ValueError("Case.exit_altitude_m applies to the pull-up only (None for cruise)")
        for name in ("entry_altitude_m", "entry_velocity_mps", "entry_fpa_rad"):
            value = getattr(self, name)
            if not (isinstance(value, int | float) and math.isfinite(value)):
                raise ValueError(f"Case.{name} must be a finite number, got {value!r}")

    @property
    def exit_or_entry_altitude_m(self) -> float:
        """h_f, defaulting to h_i (the paper's choice) for the pull-up."""
        return self.entry_altitude_m if self.exit_altitude_m is None else self.exit_altitude_m

    def options(self) -> dict[str, float]:
        """Reset options of the env for this entry condition."""
        opts = {
            "entry_altitude_m": float(self.entry_altitude_m),
            "entry_velocity_mps": float(self.entry_velocity_mps),
            "entry_fpa_rad": float(self.entry_fpa_rad),
        }
        if self.task == "pullup":
            opts["exit_altitude_m"] = float(self.exit_or_entry_altitude_m)
        return opts

    @property
    def label(self) -> str:
        """Short human label, e.g. ``pullup h=90 km V=8200 m/s gamma=-0.020 rad``."""
        text = (
            f"{self.task} h={self.entry_altitude_m / 1e3:g} km V={self.entry_velocity_mps:g} m/s "
            f"gamma={self.entry_fpa_rad:g} rad"
        )
        if self.task == "pullup" and self.exit_altitude_m is not None:
            text += f" h_f={self.exit_altitude_m / 1e3:g} km"
        return text

    @property
    def slug(self) -> str:
        """File-name friendly id, e.g. ``pullup_90km``."""
        return f"{self.task}_{self.entry_altitude_m / 1e3:g}km"

    def as_json(self) -> dict[str, Any]:
        """The case part of a results.json entry (without ``results``)."""
        out: dict[str, Any] = {
            "task": self.task,
            "entry": {
                "altitude_m": float(self.entry_altitude_m),
                "velocity_mps": float(self.entry_velocity_mps),
                "fpa_rad": float(self.entry_fpa_rad),
            },
        }
        if self.task == "pullup":
            out["exit_altitude_m"] = float(self.exit_or_entry_altitude_m)
        out["paper"] = None if self.paper is None else {k: dict(v) for k, v in self.paper.items()}
        return out


def paper_numbers(**policies: tuple[float, float | None]) -> dict[str, dict[str, float | None]]:
    """``zero=(loss, time)`` -> ``{"zero": {"velocity_loss_mps": loss, "maneuver_time_s": time}}``.

    A time of ``None`` means the paper prints no time for that entry.
    """
    return {
        name: {"velocity_loss_mps": float(loss), "maneuver_time_s": None if t is None else float(t)}
        for name, (loss, t) in policies.items()
    }


def pullup_case(
    h_km: float, figure: str | None = None, **paper: tuple[float, float | None]
) -> Case:
    """Table 1 condition: V_i = 8200 m/s, gamma_i = -0.02 rad, h_f = h_i."""
    return Case(
        "pullup", h_km * 1e3, 8200.0, -0.02, h_km * 1e3, paper_numbers(**paper) or None, figure
    )


def cruise_case(
    h_km: float, fpa_rad: float, figure: str | None = None, **paper: tuple[float, float | None]
) -> Case:
    """Table 2 condition: V_i = 9000 m/s, the given entry angle."""
    return Case("cruise", h_km * 1e3, 9000.0, fpa_rad, None, paper_numbers(**paper) or None, figure)


# The paper's cases, one line each: (velocity loss [m/s], maneuver time [s] or None) per law.
PAPER_CASES: tuple[Case, ...] = (
    pullup_case(100, zero=(20, 323), first=(19, 337)),
    pullup_case(90, "pullup", zero=(51, 275), first=(49, 290), exact=(48, None)),
    pullup_case(80, zero=(100, 193), first=(91, 213)),
    pullup_case(70, zero=(146, 100), first=(135, 118)),
    cruise_case(100, -0.065, zero=(253, None), first=(244, None)),
    cruise_case(90, -0.054, zero=(260, None), first=(242, None)),
    cruise_case(80, -0.045, zero=(295, None), first=(292, None)),
    cruise_case(70, -0.035, "cruise", zero=(264, None), first=(261, None)),
)

# Figure tag -> paper figure numbers (altitude, velocity, normalized lift coefficient).
FIGURE_CASES = {"pullup": (2, 3, 4), "cruise": (5, 6, 7)}


def cruise_line_fpa_rad(altitude_m: Any) -> Any:
    """Entry angle on the Table 2 line at ``altitude_m`` (float or array)."""
    frac = (np.asarray(altitude_m, dtype=float) - 70e3) / 30e3
    out = TABLE2_FPA_AT_70KM_RAD + frac * (TABLE2_FPA_AT_100KM_RAD - TABLE2_FPA_AT_70KM_RAD)
    return float(out) if np.ndim(out) == 0 else out


def paper_cases(task: str) -> tuple[Case, ...]:
    """The paper's cases of ``task`` (Table 1 or Table 2), highest entry first."""
    _check_task(task)
    return tuple(c for c in PAPER_CASES if c.task == task)


def paper_entries(task: str) -> list[tuple[float, float, float]]:
    """``(h_i, V_i, gamma_i)`` of the paper's cases of ``task``."""
    return [(c.entry_altitude_m, c.entry_velocity_mps, c.entry_fpa_rad) for c in paper_cases(task)]


# The evaluation grid: 63 entries over each default envelope (h 70..100 km every 5 km x 3
# speeds x 3 angles; pull-up angles absolute, cruise angles offset from the Table 2 line).
GRID_ALTITUDES_M = tuple(float(h) for h in np.arange(70e3, 100e3 + 1, 5e3))
GRID_SPEEDS_MPS = {"pullup": (8000.0, 8200.0, 8400.0), "cruise": (8800.0, 9200.0, 9000.0)}
GRID_FPA_RAD = {"pullup": (-0.03, -0.02, -0.01), "cruise": (-0.005, 0.0, 0.005)}


def grid_entries(task: str) -> list[tuple[float, float, float]]:
    """The 63-entry evaluation grid of ``task`` as ``(h_i, V_i, gamma_i)``."""
    _check_task(task)
    out = []
    for h, v, g in product(GRID_ALTITUDES_M, GRID_SPEEDS_MPS[task], GRID_FPA_RAD[task]):
        fpa = g if task == "pullup" else cruise_line_fpa_rad(h) + g
        out.append((h, v, float(fpa)))
    return out


def random_entries(task: str, n: int, seed: int) -> list[tuple[float, float, float]]:
    """``n`` entries drawn from the task's default envelope (the env's reset distribution)."""
    _check_task(task)
    rng = np.random.default_rng(seed)
    h, v, g = EnvConfig(task=task).entry_envelope.sample(rng, n)
    return [(float(a), float(b), float(c)) for a, b, c in zip(h, v, g, strict=True)]


def _check_task(task: str) -> None:
    if task not in TASKS:
        raise ValueError(f"task must be one of {TASKS}, got {task!r}")

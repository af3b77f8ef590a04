"""Shared test fixtures: the paper's cases, the evaluation grids and envelope draws, all taken
from their one definition (:mod:`aeroassist_env.cases`), and the current env ids."""

from __future__ import annotations

import pytest

from aeroassist_env.cases import grid_entries, paper_cases, paper_entries, random_entries
from aeroassist_env.registration import ENV_ID

# Module-level constants for parametrize (fixtures cannot parametrize): same sources.
TABLE1_ENTRIES = paper_entries("pullup")  # (h_i, V_i, gamma_i), 100 -> 70 km
TABLE2_ENTRIES = paper_entries("cruise")


def entry_options(entry: tuple[float, float, float]) -> dict[str, float]:
    """Reset options of an ``(h_i, V_i, gamma_i)`` entry."""
    h, v, g = entry
    return {"entry_altitude_m": h, "entry_velocity_mps": v, "entry_fpa_rad": g}


def entry_id(entry: tuple[float, float, float]) -> str:
    return f"{entry[0] / 1e3:.0f}km"


@pytest.fixture(scope="session")
def env_id() -> dict[str, str]:
    """Task -> current env id."""
    return dict(ENV_ID)


@pytest.fixture(scope="session")
def table1_cases():
    return paper_cases("pullup")


@pytest.fixture(scope="session")
def table2_cases():
    return paper_cases("cruise")


@pytest.fixture(scope="session")
def cruise_grid() -> list[tuple[float, float, float]]:
    """The 63-entry cruise evaluation grid."""
    return grid_entries("cruise")


@pytest.fixture(scope="session")
def cruise_random_200() -> list[tuple[float, float, float]]:
    """200 entries from the default cruise envelope (fixed seed, not the training seeds)."""
    return random_entries("cruise", 200, seed=909)

"""Configuration of the environments and the checks of its values.

:class:`EnvConfig` (one environment's settings, every field checked at construction),
:class:`EntryEnvelope` (the entry distribution drawn by ``reset()``) with the paper's two
envelopes (Table 2), the bounds an entry must respect (``MAX_ENTRY_VELOCITY_MPS``,
``MAX_ALTITUDE_M``, ``MAX_RK4_STEP_S``), :data:`CRUISE_V0_KWARGS` (the settings
``AeroassistCruise-v0`` is registered with) and :func:`validate_entry` (entry conditions).
The task logic that uses this configuration (events, residuals, rewards) is in
:mod:`aeroassist_env.tasks`.
"""

from __future__ import annotations

import math
import reprlib
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from aeroassist_env.params import Model

__all__ = [
    "TASKS",
    "CRUISE_STOPS",
    "CRUISE_V0_KWARGS",
    "MAX_ENTRY_VELOCITY_MPS",
    "MAX_ALTITUDE_M",
    "MAX_RK4_STEP_S",
    "EntryEnvelope",
    "EnvConfig",
    "PULLUP_ENVELOPE",
    "CRUISE_ENVELOPE",
    "validate_entry",
]

TASKS = ("pullup", "cruise")
CRUISE_STOPS = ("handoff", "apex", "first-upward")

# AeroassistCruise-v0's settings (the env id's registered kwargs; v1 uses EnvConfig's defaults).
CRUISE_V0_KWARGS = {"cruise_stop": "apex", "cruise_altitude_tol_m": 250.0}

MAX_ENTRY_VELOCITY_MPS = 15000.0
MAX_ALTITUDE_M = 200e3
# Longest RK4 step, control_dt_s / rk4_substeps [s] (measurement: EnvConfig's error message).
MAX_RK4_STEP_S = 1.0


def _is_real(value: Any) -> bool:
    """A real number: int or float (numpy's included), not bool."""
    if isinstance(value, bool | np.bool_):
        return False
    return isinstance(value, int | float | np.integer | np.floating)


def _kind(value: Any) -> str:
    return f"{type(value).__name__} {reprlib.repr(value)}"


def _check_range(name: str, value: Any, lo: float, hi: float, owner: str = "EnvConfig") -> None:
    ok = _is_real(value) and math.isfinite(value) and lo <= value <= hi
    if not ok:
        raise ValueError(
            f"{owner}.{name} must be a finite number in [{lo:g}, {hi:g}], got {value!r}"
        )


@dataclass(frozen=True)
class EntryEnvelope:
    """Distribution of entry conditions drawn by ``reset()`` without options.

    Altitude is uniform on ``altitude_m``; speed uniform on ``velocity_mps``; the flight-path
    angle is uniform within ``+-fpa_halfwidth_rad`` of a line from ``fpa_at_low_rad`` (at the
    lowest entry altitude) to ``fpa_at_high_rad`` (at the highest), so that the cruise
    envelope follows the paper's Table 2 pairing of altitude and angle.
    """

    altitude_m: tuple[float, float] = (70e3, 100e3)
    velocity_mps: tuple[float, float] = (8000.0, 8400.0)
    fpa_at_low_rad: float = -0.02
    fpa_at_high_rad: float = -0.02
    fpa_halfwidth_rad: float = 0.01

    def __post_init__(self) -> None:
        for name in ("altitude_m", "velocity_mps"):
            value = getattr(self, name)
            pair = tuple(value) if isinstance(value, tuple | list) else None
            ok = pair is not None and len(pair) == 2 and all(_is_real(x) for x in pair)
            ok = ok and math.isfinite(pair[0]) and math.isfinite(pair[1])
            if not (ok and 0 < pair[0] <= pair[1]):
                raise ValueError(
                    f"EntryEnvelope.{name} must be (low, high), finite numbers with "
                    f"0 < low <= high, got {value!r}"
                )
            object.__setattr__(self, name, (float(pair[0]), float(pair[1])))
        for name in ("fpa_at_low_rad", "fpa_at_high_rad"):
            _check_range(name, getattr(self, name), -math.pi / 2, math.pi / 2, "EntryEnvelope")
        _check_range("fpa_halfwidth_rad", self.fpa_halfwidth_rad, 0.0, 0.5, "EntryEnvelope")
        if not self.fpa_halfwidth_rad < 0.5:
            raise ValueError("EntryEnvelope.fpa_halfwidth_rad must be in [0, 0.5)")

    @classmethod
    def from_plain(cls, value: Any) -> EntryEnvelope:
        """An envelope from plain YAML/JSON values: a mapping of its fields (pairs as lists),
        or a sequence in field order; an EntryEnvelope passes through.  ValueError otherwise
        (naming the allowed fields)."""
        fields = tuple(cls.__dataclass_fields__)
        if isinstance(value, cls):
            return value
        if isinstance(value, Mapping):
            spec = dict(value)
        elif isinstance(value, list | tuple) and 1 <= len(value) <= len(fields):
            spec = dict(zip(fields, value, strict=False))
        else:
            raise ValueError(
                f"envelope must be an EntryEnvelope, a mapping of {list(fields)} or a sequence "
                f"in that order, got {type(value).__name__}"
            )
        bad = sorted(set(map(str, spec)) - set(fields))
        if bad:
            raise ValueError(f"envelope: unknown field(s) {bad}; allowed: {list(fields)}")
        try:
            args = {
                k: tuple(float(x) for x in v) if isinstance(v, list | tuple) else float(v)
                for k, v in spec.items()
            }
        except (TypeError, ValueError) as exc:
            raise ValueError(
                f"envelope: fields must be numbers or pairs of numbers ({exc})"
            ) from exc
        for k in ("altitude_m", "velocity_mps"):
            if k in args and (not isinstance(args[k], tuple) or len(args[k]) != 2):
                raise ValueError(f"envelope.{k} must be a (low, high) pair, got {spec[k]!r}")
        return cls(**args)

    def sample(self, rng: np.random.Generator, n: int | None = None) -> tuple[Any, Any, Any]:
        """Draw (altitude_m, velocity_mps, fpa_rad); floats when ``n`` is None, else arrays."""
        size = 1 if n is None else n
        h = rng.uniform(*self.altitude_m, size=size)
        v = rng.uniform(*self.velocity_mps, size=size)
        lo, hi = self.altitude_m
        frac = (h - lo) / (hi - lo) if hi > lo else np.zeros(size)
        center = self.fpa_at_low_rad + frac * (self.fpa_at_high_rad - self.fpa_at_low_rad)
        g = center + rng.uniform(-self.fpa_halfwidth_rad, self.fpa_halfwidth_rad, size=size)
        if n is None:
            return float(h[0]), float(v[0]), float(g[0])
        return h, v, g


# The Table 2 pairing of entry altitude and angle: a straight line through its four entries
# (the 80 and 90 km entries lie on it to 1e-3 rad); aeroassist_env.cases builds on it.
TABLE2_FPA_AT_70KM_RAD = -0.035
TABLE2_FPA_AT_100KM_RAD = -0.065

# Paper envelopes: pull-up V = 8200 m/s, gamma = -0.02 rad; cruise V = 9000 m/s with gamma on
# the Table 2 line.  Both over 70-100 km.
PULLUP_ENVELOPE = EntryEnvelope()
CRUISE_ENVELOPE = EntryEnvelope(
    velocity_mps=(8800.0, 9200.0),
    fpa_at_low_rad=TABLE2_FPA_AT_70KM_RAD,
    fpa_at_high_rad=TABLE2_FPA_AT_100KM_RAD,
    fpa_halfwidth_rad=0.005,
)


@dataclass(frozen=True)
class EnvConfig:
    """Configuration of one environment (both the scalar and the vector env).

    Attributes
    ----------
    task : str
        ``"pullup"`` or ``"cruise"``.
    nominal : Model
        What guidance knows: the policies and the exact solver use this model.
    truth : Model or None
        What the env simulates; ``None`` means the nominal model (no mismatch).
    control_dt_s : float
        Control interval [s]: the action is held for this long (default 1 s, at most 60 s).
    rk4_substeps : int
        RK4 steps per control interval (default 1).  The RK4 step control_dt_s / rk4_substeps
        must be at most :data:`MAX_RK4_STEP_S` = 1 s.  On the paper's entries the fastest
        motion, the altitude/flight-path oscillation, has a ~300 s period, and RK4 at 1 s is
        within 0.02 m/s of 0.01 s steps even at constant eta = +-eta_max; but a near-vertical
        entry at 15 km/s crosses a density scale height every 0.5 s, and there the error is
        2.4 m/s at 1 s, 35 m/s at 2 s, and from 5 s on the episode ends differently (crash vs
        exit or skip-out) or the state overflows.  A step where the integration breaks down
        anyway (non-finite state, e.g. V -> 0) ends the episode as ``"crash"``.
    floor_altitude_m : float
        Crash floor (default 40 km).
    skip_altitude_m : float
        Skip-out altitude: above it the vehicle has left the sensible atmosphere (130 km).
    max_time_s : float
        Time limit [s] (default 1000 s); reaching it truncates the episode.
    reward_scale_mps : float
        Reward = -(velocity lost) / reward_scale_mps per step (default 100 m/s).
    failure_penalty_mps : float
        Penalty for crash, skip-out and timeout, in m/s of velocity (default 2000 m/s).
    cruise_altitude_tol_m : float
        Cruise success tolerance on the altitude error |h - h_cr(V)| (default 500 m, the
        ``"handoff"`` set's altitude half-width: it covers the 0.2-0.4 km offset between the
        laws' approximate cruise condition (23) and the exact (22b)).  v0 (``"apex"``) uses
        250 m: there the loss moves ~29 m/s per km of final altitude and the optimum rides the
        low edge of the band.
    cruise_fpa_tol_rad : float
        ``"handoff"`` only: the hand-off set's flight-path-angle half-width (default 2e-3 rad,
        about 1.5x the laws' order-epsilon terminal angle 4 A1 eps / A2 = 1.3e-3 rad).
    cruise_miss_penalty_mps : float
        ``"handoff"`` only: terminal penalty per unit of distance from the hand-off set in the
        normalized coordinates (|err| / tol_h, |gamma| / tol_g),
        :func:`~aeroassist_env.tasks.handoff_distance` (default 100 m/s, i.e. 200 m/s per km of
        altitude outside a 500 m band).  Applied to every miss (apex, overshoot, crash,
        skip-out, timeout); a success carries none.
    cruise_penalty_mps_per_km : float
        v0 rules only: penalty per km of |altitude error| when the cruise condition is missed
        (default 200 m/s per km; none within the tolerance).
    cruise_stop : str
        Cruise stopping rule: ``"handoff"`` (default, v1), ``"apex"`` (v0) or
        ``"first-upward"`` (:mod:`aeroassist_env.tasks`).
    cruise_overshoot_m : float
        ``"handoff"`` and ``"apex"``: climbing this far above the cruise altitude ends the
        episode as a miss (default 1 km: the vehicle flew through or past the cruise altitude
        without levelling off; it would otherwise fly on to the time limit).
    exit_altitude_m : float or None
        Pull-up exit altitude h_f; ``None`` means h_f = entry altitude (the paper's choice).
    envelope : EntryEnvelope or None
        Entry distribution; ``None`` selects the task's paper envelope.
    """

    task: str = "pullup"
    nominal: Model = field(default_factory=Model)
    truth: Model | None = None
    control_dt_s: float = 1.0
    rk4_substeps: int = 1
    floor_altitude_m: float = 40e3
    skip_altitude_m: float = 130e3
    max_time_s: float = 1000.0
    reward_scale_mps: float = 100.0
    failure_penalty_mps: float = 2000.0
    cruise_altitude_tol_m: float = 500.0
    cruise_fpa_tol_rad: float = 2.0e-3
    cruise_miss_penalty_mps: float = 100.0
    cruise_penalty_mps_per_km: float = 200.0
    cruise_stop: str = "handoff"
    cruise_overshoot_m: float = 1000.0
    exit_altitude_m: float | None = None
    envelope: EntryEnvelope | None = None

    def __post_init__(self) -> None:
        if not (isinstance(self.task, str) and self.task in TASKS):
            raise ValueError(f"EnvConfig.task must be one of {TASKS}, got {self.task!r}")
        if not isinstance(self.nominal, Model):
            raise ValueError(
                f"EnvConfig.nominal must be an aeroassist_env.Model, got {_kind(self.nominal)}"
            )
        if not (self.truth is None or isinstance(self.truth, Model)):
            raise ValueError(
                "EnvConfig.truth must be an aeroassist_env.Model or None (the nominal model), "
                f"got {_kind(self.truth)}"
            )
        if not (self.envelope is None or isinstance(self.envelope, EntryEnvelope)):
            raise ValueError(
                "EnvConfig.envelope must be an aeroassist_env.EntryEnvelope or None (the task's "
                f"paper envelope), got {_kind(self.envelope)}"
            )
        for name in _NUMBER_FIELDS:  # numpy scalars -> Python numbers (the hot paths use floats)
            value = getattr(self, name)
            if isinstance(value, np.integer | np.floating) and not isinstance(value, float):
                object.__setattr__(self, name, value.item())
        _check_range("control_dt_s", self.control_dt_s, 1e-3, 60.0)
        substeps = self.rk4_substeps
        if not (isinstance(substeps, int) and not isinstance(substeps, bool)):
            substeps = None
        if substeps is None or not 1 <= substeps <= 1000:
            raise ValueError(
                f"EnvConfig.rk4_substeps must be an integer in [1, 1000], got {self.rk4_substeps!r}"
            )
        step = self.control_dt_s / substeps
        if step > MAX_RK4_STEP_S * (1.0 + 1e-12):
            raise ValueError(
                f"EnvConfig.control_dt_s / rk4_substeps (the RK4 step) must be <= "
                f"{MAX_RK4_STEP_S:g} s, got {self.control_dt_s:g} / {substeps} = {step:g} s: "
                "RK4's error grows as step^4 (measured against 0.01 s steps: at 1 s <= 0.02 m/s "
                "on the paper's envelopes, up to 2.4 m/s on near-vertical 15 km/s plunges, where "
                "the density e-folds every 0.5 s; at 2 s 0.2 and 35 m/s; from 5 s on "
                "trajectories end differently and overflow).  To hold the action longer, raise "
                f"rk4_substeps to >= {math.ceil(self.control_dt_s / MAX_RK4_STEP_S - 1e-9)}"
            )
        _check_range("floor_altitude_m", self.floor_altitude_m, 0.0, 100e3)
        _check_range("skip_altitude_m", self.skip_altitude_m, self.floor_altitude_m, MAX_ALTITUDE_M)
        _check_range("max_time_s", self.max_time_s, self.control_dt_s, 5000.0)
        _check_range("reward_scale_mps", self.reward_scale_mps, 1e-6, 1e6)
        _check_range("failure_penalty_mps", self.failure_penalty_mps, 0.0, 1e6)
        _check_range("cruise_altitude_tol_m", self.cruise_altitude_tol_m, 0.0, 1e5)
        _check_range("cruise_fpa_tol_rad", self.cruise_fpa_tol_rad, 1e-6, 0.5)
        _check_range("cruise_miss_penalty_mps", self.cruise_miss_penalty_mps, 0.0, 1e6)
        _check_range("cruise_penalty_mps_per_km", self.cruise_penalty_mps_per_km, 0.0, 1e6)
        if self.cruise_stop not in CRUISE_STOPS:
            raise ValueError(
                f"EnvConfig.cruise_stop must be one of {CRUISE_STOPS}, got {self.cruise_stop!r}"
            )
        if self.cruise_stop == "handoff" and not self.cruise_altitude_tol_m > 0.0:
            raise ValueError(
                "EnvConfig.cruise_altitude_tol_m must be > 0 for cruise_stop='handoff'"
            )
        _check_range("cruise_overshoot_m", self.cruise_overshoot_m, self.cruise_altitude_tol_m, 1e5)
        if self.exit_altitude_m is not None:
            _check_exit_altitude(self.exit_altitude_m, self)
        _check_envelope(self)

    @property
    def truth_model(self) -> Model:
        """The model the env simulates."""
        return self.nominal if self.truth is None else self.truth

    @property
    def entry_envelope(self) -> EntryEnvelope:
        """The entry distribution in force."""
        if self.envelope is not None:
            return self.envelope
        return PULLUP_ENVELOPE if self.task == "pullup" else CRUISE_ENVELOPE


_NUMBER_FIELDS = (
    "control_dt_s",
    "rk4_substeps",
    "floor_altitude_m",
    "skip_altitude_m",
    "max_time_s",
    "reward_scale_mps",
    "failure_penalty_mps",
    "cruise_altitude_tol_m",
    "cruise_fpa_tol_rad",
    "cruise_miss_penalty_mps",
    "cruise_penalty_mps_per_km",
    "cruise_overshoot_m",
    "exit_altitude_m",
)


def _check_envelope(cfg: EnvConfig) -> None:
    """The entry envelope must lie inside what :func:`validate_entry` accepts."""
    env = cfg.envelope
    if env is None:
        return
    lo, hi = env.altitude_m
    if not (cfg.floor_altitude_m < lo and hi < cfg.skip_altitude_m):
        raise ValueError(
            f"EnvConfig.envelope.altitude_m must lie in ({cfg.floor_altitude_m:g}, "
            f"{cfg.skip_altitude_m:g}) m (between the floor and the skip-out altitude), "
            f"got {env.altitude_m}"
        )
    if not env.velocity_mps[1] <= MAX_ENTRY_VELOCITY_MPS:
        raise ValueError(
            f"EnvConfig.envelope.velocity_mps must lie in (0, {MAX_ENTRY_VELOCITY_MPS:g}] m/s, "
            f"got {env.velocity_mps}"
        )
    w = env.fpa_halfwidth_rad
    extremes = (env.fpa_at_low_rad - w, env.fpa_at_high_rad - w)
    extremes += (env.fpa_at_low_rad + w, env.fpa_at_high_rad + w)
    if not all(-math.pi / 2 < g < math.pi / 2 for g in extremes):
        raise ValueError(
            "EnvConfig.envelope: the flight-path angles (fpa_at_low/high_rad +- "
            "fpa_halfwidth_rad) must lie in (-pi/2, pi/2) rad"
        )


def _check_exit_altitude(value: Any, cfg: EnvConfig) -> None:
    lo, hi = cfg.floor_altitude_m, cfg.skip_altitude_m
    ok = _is_real(value) and math.isfinite(value) and lo < value < hi
    if not ok:
        raise ValueError(
            f"exit_altitude_m must be a finite number in ({lo:g}, {hi:g}) m "
            f"(between the floor and the skip-out altitude), got {value!r}"
        )


def validate_entry(
    cfg: EnvConfig, altitude_m: Any, velocity_mps: Any, fpa_rad: Any, exit_altitude_m: Any
) -> None:
    """Raise ValueError naming the field and its allowed range if an entry condition is invalid."""

    def check(name: str, value: Any, lo: float, hi: float, open_lo: bool, open_hi: bool) -> None:
        if isinstance(value, float) and math.isfinite(value):  # scalar env's fast path
            bad = (value <= lo if open_lo else value < lo) or (
                value >= hi if open_hi else value > hi
            )
        else:
            arr = np.asarray(value, dtype=float) if _is_number_like(value) else None
            if arr is None or not np.all(np.isfinite(arr)):
                raise ValueError(f"{name} must be a finite number, got {value!r}")
            bad = np.any(
                (arr <= lo if open_lo else arr < lo) | (arr >= hi if open_hi else arr > hi)
            )
        if bad:
            lb = "(" if open_lo else "["
            rb = ")" if open_hi else "]"
            raise ValueError(f"{name} must be in {lb}{lo:g}, {hi:g}{rb}, got {value!r}")

    check("entry_altitude_m", altitude_m, cfg.floor_altitude_m, cfg.skip_altitude_m, True, True)
    check("entry_velocity_mps", velocity_mps, 0.0, MAX_ENTRY_VELOCITY_MPS, True, False)
    check("entry_fpa_rad", fpa_rad, -math.pi / 2, math.pi / 2, True, True)
    if cfg.task == "pullup":
        check(
            "exit_altitude_m",
            exit_altitude_m,
            cfg.floor_altitude_m,
            cfg.skip_altitude_m,
            True,
            True,
        )


def _is_number_like(value: Any) -> bool:
    """Real numbers or arrays of them (not strings, booleans, complex numbers, objects)."""
    if value is None or isinstance(value, str | bytes | bool | np.bool_ | dict):
        return False
    try:
        kind = np.asarray(value).dtype.kind
    except Exception:  # ragged nesting, objects whose __array__ raises, ...
        return False
    return kind in ("f", "i", "u")

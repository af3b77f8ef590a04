"""Physical parameters: planet, atmosphere, vehicle, and the non-dimensional groups of eq. (2).

Everything is SI; units are in the field names (``_m``, ``_mps``, ``_kgpm3``...).

Atmosphere constants.  The paper never states the surface density ``rho_s`` nor the scale
height ``1/beta``.  We use ``rho_s = 1.225 kg/m^3`` (sea-level standard density) and
``1/beta = 7.0 km``: with those constants the exact optimum of the paper's 90 km pull-up comes
out at the paper's 48 m/s (``../shared/paper/NOTES.md`` item 3), and ``epsilon = 1/(beta R_e)``
is 1.1e-3, the paper's "about 0.001".  The US Standard Atmosphere 1976 density is offered as an
alternative *truth* model for model-mismatch studies (the guidance laws always use the nominal
exponential model).
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass, field, replace
from functools import cached_property
from types import ModuleType
from typing import Any

import numpy as np

__all__ = [
    "Planet",
    "ExponentialAtmosphere",
    "US76Atmosphere",
    "Vehicle",
    "Model",
    "NonDimensional",
    "nondimensional",
    "make_atmosphere",
]


def _check_positive(obj: object, *names: str, allow_zero: bool = False) -> None:
    """Each named field must be a finite number (or numpy array of them) > 0 (>= 0)."""
    for name in names:
        value = getattr(obj, name)
        if isinstance(value, np.ndarray):
            ok = value.ndim == 1 and value.dtype.kind == "f" and bool(np.all(np.isfinite(value)))
            ok = ok and bool(np.all(value >= 0 if allow_zero else value > 0))
        else:
            ok = isinstance(value, int | float) and not isinstance(value, bool)
            ok = ok and math.isfinite(value) and (value >= 0 if allow_zero else value > 0)
        if not ok:
            bound = ">= 0" if allow_zero else "> 0"
            raise ValueError(
                f"{type(obj).__name__}.{name} must be a finite number {bound} (or a 1-D float "
                f"array of them, one per vector sub-env), got {value!r}"
            )


def _take(obj: Any, idx: np.ndarray) -> Any:
    """``obj`` with every 1-D array field replaced by ``field[idx]`` (dataclasses, recursively)."""
    if isinstance(obj, np.ndarray):
        return obj[idx]
    if hasattr(obj, "__dataclass_fields__"):
        changes = {k: _take(getattr(obj, k), idx) for k in obj.__dataclass_fields__}
        changed = {k: v for k, v in changes.items() if v is not getattr(obj, k)}
        return replace(obj, **changed) if changed else obj
    return obj


def _array_lengths(obj: Any) -> set[int]:
    if isinstance(obj, np.ndarray):
        return {obj.shape[0]}
    if hasattr(obj, "__dataclass_fields__"):
        return set().union(*(_array_lengths(getattr(obj, k)) for k in obj.__dataclass_fields__))
    return set()


@dataclass(frozen=True)
class Planet:
    """Non-rotating spherical planet (default: Earth).

    Attributes
    ----------
    mu_m3ps2 : float
        Gravitational parameter mu [m^3/s^2].
    radius_m : float
        Radius R_e [m]; r = R_e + h and g = mu / r^2 in eq. (1).
    """

    mu_m3ps2: float = 3.986004418e14
    radius_m: float = 6.378137e6

    def __post_init__(self) -> None:
        _check_positive(self, "mu_m3ps2", "radius_m")

    @property
    def circular_velocity_mps(self) -> float:
        """sqrt(mu / R_e), the velocity scale of u = ln(V / sqrt(mu/R_e)) in eq. (2)."""
        return math.sqrt(self.mu_m3ps2 / self.radius_m)


@dataclass(frozen=True)
class ExponentialAtmosphere:
    """Exponential atmosphere d rho = -beta rho dh (the paper's model), rho = rho_s exp(-beta h).

    Attributes
    ----------
    surface_density_kgpm3 : float
        rho_s [kg/m^3]; not given by the paper (see module docstring).
    scale_height_m : float
        1/beta [m]; not given by the paper (see module docstring).
    density_scale : float
        Multiplicative density bias (1.0 = nominal; 0 = vacuum); for dispersed "truth" models.
    """

    surface_density_kgpm3: float = 1.225
    scale_height_m: float = 7000.0
    density_scale: float = 1.0

    name = "exponential"

    def __post_init__(self) -> None:
        _check_positive(self, "surface_density_kgpm3", "scale_height_m")
        _check_positive(self, "density_scale", allow_zero=True)

    @property
    def beta_per_m(self) -> float:
        """beta = 1 / scale height [1/m]."""
        return 1.0 / self.scale_height_m

    def density(self, altitude_m: Any, xp: ModuleType = np) -> Any:
        """Density [kg/m^3] at ``altitude_m``; ``xp`` is ``math``, ``numpy`` or ``casadi``."""
        rho0 = self.surface_density_kgpm3 * self.density_scale
        return rho0 * xp.exp(-altitude_m / self.scale_height_m)


# US Standard Atmosphere 1976.  Below 86 km (geometric) the standard defines the density
# exactly through its molecular-scale temperature profile: base geopotential altitude [m] and
# lapse rate [K/m] of each layer.  Above 86 km we use the standard's tabulated densities.
_US76_G0 = 9.80665
_US76_R_STAR = 8.31432
_US76_M0 = 28.9644e-3
_US76_R0_M = 6356766.0
_US76_LAYERS = (
    (0.0, -6.5e-3),
    (11000.0, 0.0),
    (20000.0, 1.0e-3),
    (32000.0, 2.8e-3),
    (47000.0, 0.0),
    (51000.0, -2.8e-3),
    (71000.0, -2.0e-3),
    (84852.0, 0.0),
)
# Geometric altitude [km] -> density [kg/m^3], US76 tables, 86-200 km.
_US76_UPPER = (
    (86.0, 6.958e-6),
    (90.0, 3.416e-6),
    (95.0, 1.393e-6),
    (100.0, 5.604e-7),
    (105.0, 2.289e-7),
    (110.0, 9.708e-8),
    (115.0, 4.289e-8),
    (120.0, 2.222e-8),
    (130.0, 8.152e-9),
    (140.0, 3.831e-9),
    (150.0, 2.076e-9),
    (160.0, 1.233e-9),
    (180.0, 5.194e-10),
    (200.0, 2.541e-10),
)


def _us76_lower_density(z_m: float) -> float:
    """US76 density below 86 km from the hydrostatic layer model (exact by the standard)."""
    hgeo = _US76_R0_M * z_m / (_US76_R0_M + z_m)
    temp, pres = 288.15, 101325.0
    gmr = _US76_G0 * _US76_M0 / _US76_R_STAR
    for i, (hb, lapse) in enumerate(_US76_LAYERS):
        htop = _US76_LAYERS[i + 1][0] if i + 1 < len(_US76_LAYERS) else math.inf
        dh = min(hgeo, htop) - hb
        if lapse == 0.0:
            pres_new = pres * math.exp(-gmr * dh / temp)
            temp_new = temp
        else:
            temp_new = temp + lapse * dh
            pres_new = pres * (temp / temp_new) ** (gmr / lapse)
        if hgeo <= htop:
            temp, pres = temp_new, pres_new
            break
        temp, pres = temp_new, pres_new
    return pres * _US76_M0 / (_US76_R_STAR * temp)


def _us76_table() -> tuple[tuple[float, ...], tuple[float, ...]]:
    alts = [1000.0 * k for k in range(0, 86)]
    log_rho = [math.log(_us76_lower_density(z)) for z in alts]
    for z_km, rho in _US76_UPPER:
        alts.append(1000.0 * z_km)
        log_rho.append(math.log(rho))
    return tuple(alts), tuple(log_rho)


_US76_ALT_M, _US76_LOG_RHO = _us76_table()


@dataclass(frozen=True)
class US76Atmosphere:
    """US Standard Atmosphere 1976 density, piecewise exponential between table nodes, 0-200 km.

    Nodes every 1 km below 86 km come from the standard's layer model; 86-200 km nodes are the
    standard's tabulated densities.  Outside 0-200 km the end segments are extrapolated
    exponentially.  Evaluates ``math`` floats and ``numpy`` arrays (not CasADi symbols: the
    optimizer always works on the nominal exponential model).

    Attributes
    ----------
    density_scale : float
        Multiplicative density bias (1.0 = the standard; 0 = vacuum).
    """

    density_scale: float = 1.0

    name = "us76"

    def __post_init__(self) -> None:
        _check_positive(self, "density_scale", allow_zero=True)

    def density(self, altitude_m: Any, xp: ModuleType = np) -> Any:
        """Density [kg/m^3] at ``altitude_m`` (float or numpy array)."""
        if xp is math:
            i = min(max(bisect.bisect_right(_US76_ALT_M, altitude_m) - 1, 0), len(_US76_ALT_M) - 2)
            z0, z1 = _US76_ALT_M[i], _US76_ALT_M[i + 1]
            l0, l1 = _US76_LOG_RHO[i], _US76_LOG_RHO[i + 1]
            return self.density_scale * math.exp(l0 + (l1 - l0) * (altitude_m - z0) / (z1 - z0))
        if xp is not np:
            raise TypeError("US76Atmosphere supports math floats and numpy arrays only")
        alt = np.asarray(altitude_m, dtype=float)
        z = np.asarray(_US76_ALT_M)
        lr = np.asarray(_US76_LOG_RHO)
        i = np.clip(np.searchsorted(z, alt, side="right") - 1, 0, len(z) - 2)
        frac = (alt - z[i]) / (z[i + 1] - z[i])
        return self.density_scale * np.exp(lr[i] + (lr[i + 1] - lr[i]) * frac)


Atmosphere = ExponentialAtmosphere | US76Atmosphere


def make_atmosphere(name: str, density_scale: float = 1.0) -> Atmosphere:
    """Atmosphere by name: ``"exponential"`` (nominal, the paper's) or ``"us76"``."""
    if name == "exponential":
        return ExponentialAtmosphere(density_scale=density_scale)
    if name == "us76":
        return US76Atmosphere(density_scale=density_scale)
    raise ValueError(f"atmosphere must be one of 'exponential', 'us76', got {name!r}")


@dataclass(frozen=True)
class Vehicle:
    """Vehicle of the paper's "Numerical Simulation Results": parabolic drag polar.

    Attributes
    ----------
    mass_per_area_kgpm2 : float
        m/S [kg/m^2] (paper: 300).
    cd0 : float
        Zero-lift drag coefficient C_D0 (paper: 0.1).
    ld_max : float
        Maximum lift-to-drag ratio (C_L/C_D)max (paper: 1.67).
    eta_max : float
        Bound on the normalized lift coefficient |eta| = |C_L / C_L*| <= eta_max.  The paper
        gives no C_L,max.  The zero-order pull-up law asks for sqrt(3) at entry and the
        first-order law and the exact cruise solution up to 2-3 (NOTES.md item 9), so the
        default is 3.0: C_L,max = 3 C_L* = 1.00, where C_D = 1.0 and L/D = 1.0 (a high but
        physical angle of attack for a lifting entry body).
    """

    mass_per_area_kgpm2: float = 300.0
    cd0: float = 0.1
    ld_max: float = 1.67
    eta_max: float = 3.0

    def __post_init__(self) -> None:
        _check_positive(self, "mass_per_area_kgpm2", "cd0", "ld_max", "eta_max")

    @cached_property  # cached: the equations of motion read it at every evaluation
    def k_induced(self) -> Any:
        """K of C_D = C_D0 + K C_L^2, from (L/D)max = 1 / (2 sqrt(K C_D0))."""
        return 1.0 / (4.0 * self.cd0 * self.ld_max**2)

    @cached_property
    def cl_star(self) -> Any:
        """C_L* = sqrt(C_D0 / K) = 2 C_D0 (L/D)max, the lift coefficient of maximum L/D."""
        return 2.0 * self.cd0 * self.ld_max


@dataclass(frozen=True)
class Model:
    """Everything the equations of motion (1) need: planet, atmosphere and vehicle."""

    planet: Planet = field(default_factory=Planet)
    atmosphere: Atmosphere = field(default_factory=ExponentialAtmosphere)
    vehicle: Vehicle = field(default_factory=Vehicle)

    def __post_init__(self) -> None:
        for name, cls in (("planet", Planet), ("vehicle", Vehicle)):
            if not isinstance(getattr(self, name), cls):
                raise ValueError(
                    f"Model.{name} must be an aeroassist_env.{cls.__name__}, "
                    f"got {type(getattr(self, name)).__name__} {getattr(self, name)!r:.80}"
                )
        if not callable(getattr(self.atmosphere, "density", None)):
            raise ValueError(
                "Model.atmosphere must be an atmosphere (ExponentialAtmosphere, US76Atmosphere "
                "or anything with a density(altitude_m, xp) method), "
                f"got {type(self.atmosphere).__name__} {self.atmosphere!r:.80}"
            )

    def with_(self, **changes: Any) -> Model:
        """A copy with some fields replaced (frozen dataclass convenience)."""
        return replace(self, **changes)

    @cached_property  # read in the vector env's hot path
    def batch_size(self) -> int | None:
        """Length of the per-sub-env parameter arrays (a dispersed truth), None if all scalar.

        Any float field may be a 1-D array with one value per vector sub-env: :func:`eom`
        broadcasts it, which is how a Monte Carlo flies N different truths in one vector env.
        """
        lengths = _array_lengths(self)
        if len(lengths) > 1:
            raise ValueError(f"Model parameter arrays must share one length, got {sorted(lengths)}")
        return lengths.pop() if lengths else None

    def take(self, idx: np.ndarray) -> Model:
        """The model restricted to sub-envs ``idx`` (identity for scalar parameters)."""
        return _take(self, idx)


@dataclass(frozen=True)
class NonDimensional:
    """Constants of the non-dimensional equations (2) for a nominal exponential model.

    Attributes
    ----------
    A1, A2 : float
        A1 = rho_s C_D0 S / (2 m beta), A2 = rho_s C_L* S / (2 m beta).
    epsilon : float
        1 / (beta R_e), the small parameter.
    beta_per_m : float
        Inverse scale height [1/m].
    surface_density_kgpm3 : float
        rho_s [kg/m^3] (including any density bias of the model).
    circular_velocity_mps : float
        sqrt(mu / R_e) [m/s].
    """

    A1: float
    A2: float
    epsilon: float
    beta_per_m: float
    surface_density_kgpm3: float
    circular_velocity_mps: float

    def u(self, velocity_mps: Any, xp: ModuleType = np) -> Any:
        """u = ln(V / sqrt(mu/R_e)) (eq. 2)."""
        return xp.log(velocity_mps / self.circular_velocity_mps)

    def delta(self, altitude_m: Any, xp: ModuleType = np) -> Any:
        """delta = rho / rho_s = exp(-beta h) (eq. 2)."""
        return xp.exp(-self.beta_per_m * altitude_m)

    def velocity_mps(self, u: Any, xp: ModuleType = np) -> Any:
        """Inverse of :meth:`u`."""
        return self.circular_velocity_mps * xp.exp(u)

    def altitude_m(self, delta: Any, xp: ModuleType = np) -> Any:
        """Inverse of :meth:`delta`."""
        return -xp.log(delta) / self.beta_per_m


def nondimensional(model: Model) -> NonDimensional:
    """A1, A2, epsilon (eq. 2) from a model with an exponential atmosphere.

    Raises
    ------
    ValueError
        If the model's atmosphere is not exponential (the paper's laws assume one).
    """
    atm = model.atmosphere
    if not isinstance(atm, ExponentialAtmosphere):
        raise ValueError(
            "nondimensional(model) needs an exponential atmosphere (the paper's model), "
            f"got {type(atm).__name__}"
        )
    rho_s = atm.surface_density_kgpm3 * atm.density_scale
    if rho_s <= 0:
        raise ValueError(
            "nondimensional(model) needs a density_scale > 0 (A1, A2 vanish in vacuum)"
        )
    veh = model.vehicle
    beta = atm.beta_per_m
    return NonDimensional(
        A1=rho_s * veh.cd0 / (2.0 * veh.mass_per_area_kgpm2 * beta),
        A2=rho_s * veh.cl_star / (2.0 * veh.mass_per_area_kgpm2 * beta),
        epsilon=1.0 / (beta * model.planet.radius_m),
        beta_per_m=beta,
        surface_density_kgpm3=rho_s,
        circular_velocity_mps=model.planet.circular_velocity_mps,
    )

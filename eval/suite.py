"""Evaluate policies on cases: one closed-loop episode per (case, policy) in the scalar env.

Policies come from :func:`controllers.registry.make_policy` by name, or from any factory
``factory(task, env) -> Policy`` (tests use simple ones).  A policy that is unavailable
(:class:`~controllers.registry.PolicyUnavailable`) is recorded as ``"missing"``; one that raises
while being built or flown is recorded as ``"error"`` with the exception text.  Neither stops
the other policies.
"""

from __future__ import annotations

import math
import time
import traceback
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from functools import partial
from typing import Any

import gymnasium as gym
import numpy as np

from aeroassist_env.cases import Case
from aeroassist_env.registration import ENV_ID
from aeroassist_env.rollout import Episode, run_episode
from aeroassist_env.tasks import EnvConfig
from controllers.registry import POLICY_SPECS, PolicyUnavailable, make_policy

__all__ = [
    "PolicyFactory",
    "CaseRun",
    "registry_factories",
    "evaluate_case",
    "run_suite",
    "constants",
    "package_version",
    "DEFAULT_POLICIES",
]

PolicyFactory = Callable[[str, Any], Any]
DEFAULT_POLICIES: tuple[str, ...] = tuple(POLICY_SPECS)


def registry_factories(names: Iterable[str] | None = None) -> dict[str, PolicyFactory]:
    """``{name: factory}`` for registry policies (all registered names by default)."""
    names = DEFAULT_POLICIES if names is None else tuple(names)
    for name in names:
        if name not in POLICY_SPECS:
            raise ValueError(f"unknown policy {name!r}; allowed: {', '.join(POLICY_SPECS)}")
    return {name: partial(make_policy, name) for name in names}


def package_version() -> str:
    """Installed ``aeroassist`` version (falls back to ``aeroassist_env.__version__``)."""
    try:
        from importlib.metadata import version

        return version("aeroassist")
    except Exception:  # noqa: BLE001  (not installed: source checkout)
        import aeroassist_env

        return str(aeroassist_env.__version__)


def env_settings(cfg: EnvConfig) -> dict[str, Any]:
    """The settings a run actually used (its env's configuration), for its results and tables:
    the stopping rule and tolerances (cruise), the control step, limits and the atmospheres."""
    truth = cfg.truth_model.atmosphere
    scale = getattr(truth, "density_scale", 1.0)
    out: dict[str, Any] = {
        "task": cfg.task,
        "control_dt_s": float(cfg.control_dt_s),
        "rk4_substeps": int(cfg.rk4_substeps),
        "floor_altitude_m": float(cfg.floor_altitude_m),
        "skip_altitude_m": float(cfg.skip_altitude_m),
        "max_time_s": float(cfg.max_time_s),
        "failure_penalty_mps": float(cfg.failure_penalty_mps),
        "nominal_atmosphere": cfg.nominal.atmosphere.name,
        "truth_atmosphere": truth.name,
        # A dispersion draws one truth per sample: then the scale is "per-sample".
        "truth_density_scale": float(scale) if np.ndim(scale) == 0 else "per-sample",
    }
    if cfg.task == "cruise":
        out.update(
            cruise_stop=cfg.cruise_stop,
            cruise_altitude_tol_m=float(cfg.cruise_altitude_tol_m),
            cruise_fpa_tol_rad=float(cfg.cruise_fpa_tol_rad),
            cruise_overshoot_m=float(cfg.cruise_overshoot_m),
            cruise_miss_penalty_mps=float(cfg.cruise_miss_penalty_mps),
        )
    return out


def constants(config: EnvConfig | None = None, cruise_stop: str | None = None) -> dict[str, Any]:
    """The nominal model's constants and the run's step settings (the ``constants`` block of
    results.json), from the configuration the run used (``cruise_stop``: its cruise runs')."""
    cfg = config if config is not None else EnvConfig()
    nom = cfg.nominal
    atm, veh, pl = nom.atmosphere, nom.vehicle, nom.planet
    out: dict[str, Any] = {
        "rho_s": float(getattr(atm, "surface_density_kgpm3", math.nan)),
        "scale_height_m": float(getattr(atm, "scale_height_m", math.nan)),
        "mu": float(pl.mu_m3ps2),
        "R_e": float(pl.radius_m),
        "m_over_S": float(veh.mass_per_area_kgpm2),
        "CD0": float(veh.cd0),
        "LD_max": float(veh.ld_max),
        "eta_max": float(veh.eta_max),
        "control_dt_s": float(cfg.control_dt_s),
        "CL_star": float(veh.cl_star),
        "K_induced": float(veh.k_induced),
        "rk4_substeps": int(cfg.rk4_substeps),
        "floor_altitude_m": float(cfg.floor_altitude_m),
        "skip_altitude_m": float(cfg.skip_altitude_m),
        "cruise_altitude_tol_m": float(cfg.cruise_altitude_tol_m),
        "nominal_atmosphere": atm.name,
        "cruise_stop": cruise_stop
        if cruise_stop is not None
        else (cfg.cruise_stop if cfg.task == "cruise" else None),
        "max_time_s": float(cfg.max_time_s),
    }
    return out


def _num(x: Any) -> float | None:
    """JSON-safe number: finite float or None."""
    try:
        f = float(x)
    except (TypeError, ValueError):
        return None
    return f if math.isfinite(f) else None


def _empty_result(status: str, error: str | None) -> dict[str, Any]:
    return {
        "status": status,
        "velocity_loss_mps": None,
        "maneuver_time_s": None,
        "success": None,
        "reason": None,
        "max_abs_eta": None,
        "residuals": {},
        "optimality_gap_mps": None,
        "compute_s_per_step": None,
        "error": error,
    }


def _episode_result(ep: Episode) -> dict[str, Any]:
    fin = ep.final
    res = _empty_result("ok", None)
    res.update(
        velocity_loss_mps=_num(fin.get("velocity_loss_mps")),
        maneuver_time_s=_num(fin.get("maneuver_time_s")),
        success=bool(fin.get("success", False)),
        reason=fin.get("reason"),
        max_abs_eta=_num(fin.get("max_abs_eta")),
        residuals={
            k: (v if isinstance(v, str) else _num(v))
            for k, v in (fin.get("residuals") or {}).items()
        },
        compute_s_per_step=_num(ep.compute_s_per_step),
        compute_s_total=_num(ep.compute_s_total),
        compute_s_first_step=_num(ep.compute_s_first_step),
        penalty_mps=_num(fin.get("penalty_mps")),
        steps=int(ep.time_s.size - 1),
    )
    return res


@dataclass
class CaseRun:
    """Results of all policies on one case: JSON-ready ``results`` and the episodes."""

    case: Case
    results: dict[str, dict[str, Any]]
    episodes: dict[str, Episode] = field(default_factory=dict)
    truth_atmosphere: str = "exponential"
    env_kwargs: dict[str, Any] = field(default_factory=dict)
    cruise_stop: str | None = None
    config: EnvConfig | None = None  # the env configuration the policies flew

    def as_json(self) -> dict[str, Any]:
        out = self.case.as_json()
        out["truth_atmosphere"] = self.truth_atmosphere
        out["env_kwargs"] = dict(self.env_kwargs)
        if self.config is not None:
            out["env_id"] = ENV_ID[self.case.task]
            out["env_config"] = env_settings(self.config)
        if self.case.task == "cruise":
            out["cruise_stop"] = self.cruise_stop
        out["results"] = self.results
        return out


def _fill_gaps_and_paper(case: Case, results: dict[str, dict[str, Any]]) -> None:
    """Optimality gap (loss - exact loss, same case) and the differences to the paper."""
    exact = results.get("exact")
    exact_loss = exact.get("velocity_loss_mps") if exact and exact["status"] == "ok" else None
    for name, res in results.items():
        loss = res.get("velocity_loss_mps")
        if exact_loss is not None and loss is not None:
            res["optimality_gap_mps"] = loss - exact_loss
            # A gap is a like-for-like comparison only when both met the terminal condition.
            res["gap_comparable"] = bool(res.get("success")) and bool(exact.get("success"))
        else:
            res["optimality_gap_mps"] = None
            res["gap_comparable"] = None
        paper = (case.paper or {}).get(name)
        if paper is None:
            res["paper_diff"] = None
            continue
        diff = {}
        for key in ("velocity_loss_mps", "maneuver_time_s"):
            ours, theirs = res.get(key), paper.get(key)
            diff[key] = None if ours is None or theirs is None else ours - theirs
        res["paper_diff"] = diff


def evaluate_case(
    case: Case,
    policies: Mapping[str, PolicyFactory],
    atmosphere: str | None = None,
    density_scale: float | None = None,
    on_policy_done: Callable[[str, dict[str, Any]], None] | None = None,
    on_policy_start: Callable[[str], None] | None = None,
    env_kwargs: Mapping[str, Any] | None = None,
) -> CaseRun:
    """Fly every policy once on ``case`` (truth atmosphere ``atmosphere``, nominal guidance).

    Each policy gets its own fresh env; its factory sees that env (task and *nominal* model).
    ``env_kwargs`` are further env arguments (EnvConfig fields, e.g. ``cruise_stop``).
    """
    results: dict[str, dict[str, Any]] = {}
    episodes: dict[str, Episode] = {}
    env_kwargs = dict(env_kwargs or {})
    probe = gym.make(  # fails early on a bad env argument; its config is reported
        ENV_ID[case.task], atmosphere=atmosphere, density_scale=density_scale, **env_kwargs
    )
    run_config = probe.unwrapped.config
    cruise_stop = run_config.cruise_stop if case.task == "cruise" else None
    probe.close()
    for name, factory in policies.items():
        if on_policy_start is not None:
            on_policy_start(name)
        env = gym.make(
            ENV_ID[case.task], atmosphere=atmosphere, density_scale=density_scale, **env_kwargs
        )
        t0 = time.perf_counter()
        try:
            try:
                policy = factory(case.task, env)
            except PolicyUnavailable as exc:
                results[name] = _empty_result("missing", str(exc) or type(exc).__name__)
                continue
            build_s = time.perf_counter() - t0
            ep = run_episode(policy, case.task, case.options(), env=env)
        except Exception as exc:  # noqa: BLE001  (one policy's failure must not lose the others)
            tb = traceback.extract_tb(exc.__traceback__)
            where = f" at {tb[-1].filename}:{tb[-1].lineno}" if tb else ""
            results[name] = _empty_result("error", f"{type(exc).__name__}: {exc}{where}")
            continue
        finally:
            env.close()
            if name in results and on_policy_done is not None:
                on_policy_done(name, results[name])
        res = _episode_result(ep)
        diag = getattr(policy, "diagnostics", None)
        if callable(diag):  # optional hook: any JSON-able facts a policy wants reported
            try:
                res["diagnostics"] = diag()
            except Exception as exc:  # noqa: BLE001
                res["diagnostics"] = {"error": f"{type(exc).__name__}: {exc}"}
        res["build_s"] = _num(build_s)
        res["wall_s"] = _num(time.perf_counter() - t0)
        results[name] = res
        episodes[name] = ep
        if on_policy_done is not None:
            on_policy_done(name, res)
    _fill_gaps_and_paper(case, results)
    truth = atmosphere or "exponential"
    if density_scale is not None and density_scale != 1.0:
        truth += f" x{density_scale:g}"
    return CaseRun(case, results, episodes, truth, env_kwargs, cruise_stop, run_config)


def run_suite(
    cases: Sequence[Case],
    policies: Mapping[str, PolicyFactory],
    atmosphere: str | None = None,
    progress: bool = True,
    env_kwargs: Mapping[str, Any] | None = None,
) -> list[CaseRun]:
    """Evaluate every case; a tqdm progress bar (stderr) counts (case, policy) pairs."""
    from tqdm import tqdm

    bar = tqdm(total=len(cases) * len(policies), disable=not progress, unit="run", leave=False)
    runs = []
    try:
        for case in cases:

            def start(name: str, case: Case = case) -> None:
                bar.set_description(f"{case.slug} {name}")

            def done(name: str, res: dict[str, Any]) -> None:
                bar.update(1)

            runs.append(evaluate_case(case, policies, atmosphere, None, done, start, env_kwargs))
    finally:
        bar.close()
    return runs

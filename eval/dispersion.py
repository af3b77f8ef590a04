"""Monte Carlo dispersions: the truth dispersed, the guidance on the nominal model.

What is dispersed (per sample, independent; documented default 1-sigma values in
:class:`Sigmas`):

* entry flight-path angle error, additive normal (0.001 rad = 0.057 deg);
* entry speed error, additive normal (5 m/s);
* atmospheric density bias, log-normal factor on the truth density (10 %);
* ballistic coefficient m/S, log-normal factor (3 %);
* maximum lift-to-drag ratio (C_L/C_D)max, log-normal factor (5 %), at the nominal C_D0: with
  the parabolic polar C_L* = 2 C_D0 (L/D)max, so a commanded eta gives the nominal drag and a
  lift scaled by the L/D factor;
* optionally the US76 atmosphere instead of the exponential one as the truth's base model.

The entry altitude and the pull-up exit altitude stay nominal (they define the maneuver).
Guidance always uses the nominal model; feedback policies see the true state through the
observation.  The exact solution enters as open-loop replay of the eta(t) of the nominal
optimum (:class:`aeroassist_env.rollout.OpenLoopPolicy`), held at its last value if the dispersed
vehicle has not finished when the schedule ends: what its lack of feedback costs.

Batching.  The samples fly in chunks of ``chunk`` consecutive indices (default
:data:`DEFAULT_CHUNK`), each in one native vector env whose truth model carries one parameter
value per sub-env (arrays in ``EnvConfig.truth``: density scale, m/S, (L/D)max), served by a
single batched ``predict`` call per control step (:func:`aeroassist_env.rollout.run_batch`).
Every sample flies exactly its drawn values.

Backends.  All ``n`` samples are drawn once, in the calling process, by index
(:func:`draw_samples`); the nominal episode of each policy (and the open-loop schedule) too.
Then every chunk is flown by :func:`fly_chunk`: one after the other in this process
(``backend="local"``) or as Ray tasks (``backend="ray"``, :mod:`aeroassist_env.distributed`:
the samples and the policies are put into Ray's object store once).  The chunks are the same
for both backends and the per-sample outputs are put back in index order, so for the same
seed and chunk size both give identical per-sample results.
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping
from dataclasses import asdict, dataclass, replace
from typing import Any

import gymnasium as gym
import numpy as np

from aeroassist_env.cases import PAPER_CASES, Case
from aeroassist_env.distributed import BACKENDS, MapStats, init_ray, parallel_map
from aeroassist_env.params import make_atmosphere
from aeroassist_env.registration import ENV_ID
from aeroassist_env.rollout import OpenLoopPolicy, run_batch, run_episode
from aeroassist_env.tasks import TASK_END_REASONS, EnvConfig
from controllers.registry import PolicyUnavailable
from eval.suite import PolicyFactory, constants, env_settings, package_version

__all__ = [
    "Sigmas",
    "DispersionSamples",
    "draw_samples",
    "dispersed_config",
    "run_dispersion",
    "fly_chunk",
    "ChunkJob",
    "chunk_bounds",
    "DEFAULT_CHUNK",
    "loss_stats",
    "default_case",
    "write_histogram",
]


@dataclass(frozen=True)
class Sigmas:
    """One-sigma dispersions of the truth (see the module docstring for the distributions).

    Attributes
    ----------
    fpa_rad : float
        Entry flight-path angle error [rad], additive.
    velocity_mps : float
        Entry speed error [m/s], additive.
    density : float
        Log-normal sigma of the density bias factor (0.10 ~ 10 %).
    ballistic : float
        Log-normal sigma of the m/S factor.
    ld : float
        Log-normal sigma of the (L/D)max factor.
    """

    fpa_rad: float = 0.001
    velocity_mps: float = 5.0
    density: float = 0.10
    ballistic: float = 0.03
    ld: float = 0.05

    def __post_init__(self) -> None:
        limits = {
            "fpa_rad": 0.05,
            "velocity_mps": 500.0,
            "density": 1.0,
            "ballistic": 0.5,
            "ld": 0.5,
        }
        for name, hi in limits.items():
            value = getattr(self, name)
            if not (isinstance(value, int | float) and math.isfinite(value) and 0 <= value <= hi):
                raise ValueError(f"Sigmas.{name} must be a number in [0, {hi:g}], got {value!r}")


@dataclass(frozen=True)
class DispersionSamples:
    """Per-sample truth values (arrays of shape (n,)); factors multiply the nominal value."""

    entry_fpa_rad: np.ndarray
    entry_velocity_mps: np.ndarray
    density_factor: np.ndarray
    ballistic_factor: np.ndarray
    ld_factor: np.ndarray

    def __len__(self) -> int:
        return int(np.shape(self.entry_fpa_rad)[0])

    def take(self, start: int, stop: int) -> DispersionSamples:
        """Samples ``start`` to ``stop - 1`` (by index)."""
        return DispersionSamples(**{k: np.asarray(v)[start:stop] for k, v in asdict(self).items()})


DEFAULT_CHUNK = 10_000
"""Samples per chunk (one vector env, one task of the Ray backend) when none is given."""


def chunk_bounds(n: int, chunk: int | None = None) -> list[tuple[int, int]]:
    """``[(start, stop), ...]``: ``n`` sample indices in chunks of ``chunk`` (the last one
    shorter); ``chunk`` None: :data:`DEFAULT_CHUNK`."""
    chunk = DEFAULT_CHUNK if chunk is None else chunk
    if not (isinstance(chunk, int | np.integer) and chunk >= 1):
        raise ValueError(f"chunk must be an integer >= 1, got {chunk!r}")
    return [(lo, min(lo + int(chunk), n)) for lo in range(0, n, int(chunk))]


@dataclass(frozen=True)
class ChunkJob:
    """What flying one policy on a chunk of samples needs besides the samples (picklable: a
    Ray task gets it from the object store).

    Attributes
    ----------
    task : str
        ``"pullup"`` or ``"cruise"``.
    policy : Policy
        The policy as flown (open-loop ones already turned into their replay).
    options : dict
        Reset options of the nominal case (the per-sample entry values replace its own).
    atmosphere : str
        Base model of the truth atmosphere.
    env_kwargs : dict
        Further EnvConfig fields.
    """

    task: str
    policy: Any
    options: dict[str, Any]
    atmosphere: str
    env_kwargs: dict[str, Any]


def fly_chunk(
    job: ChunkJob, samples: DispersionSamples, start: int, stop: int
) -> dict[str, np.ndarray]:
    """Fly ``job.policy`` on samples ``start`` to ``stop - 1``: one vector env whose truth has
    each sample's values; the per-sample final info (:func:`run_batch`).  What both backends
    run on each chunk."""
    sub = samples.take(start, stop)
    config = dispersed_config(job.task, sub, job.atmosphere, **job.env_kwargs)
    options = dict(job.options)
    options["entry_fpa_rad"] = sub.entry_fpa_rad
    options["entry_velocity_mps"] = sub.entry_velocity_mps
    return run_batch(job.policy, job.task, stop - start, options, config=config)


def _fly_chunk_of(
    jobs: tuple[ChunkJob, ...], samples: DispersionSamples, k: int, start: int, stop: int
) -> tuple[dict[str, np.ndarray], float]:
    """:func:`fly_chunk` of job ``k`` and its wall time (the task the backends map)."""
    t0 = time.perf_counter()
    out = fly_chunk(jobs[k], samples, start, stop)
    return out, time.perf_counter() - t0


def _concat(parts: list[dict[str, np.ndarray]], sizes: list[int]) -> dict[str, np.ndarray]:
    """Chunk outputs (in index order) joined into per-sample arrays."""
    keys = list(dict.fromkeys(k for p in parts for k in p if k != "compute_s_per_step"))
    out: dict[str, np.ndarray] = {}
    for key in keys:
        text = any(np.asarray(p[key]).dtype == object for p in parts if key in p)
        cols = []
        for part, m in zip(parts, sizes, strict=True):
            if key in part:
                cols.append(np.asarray(part[key]))
            else:  # a residual no sample of this chunk reported
                cols.append(np.full(m, None if text else np.nan, dtype=object if text else float))
        if any(c.dtype == object for c in cols):
            cols = [c.astype(object) for c in cols]
        out[key] = np.concatenate(cols)
    weights = np.asarray(sizes, dtype=float)
    per_step = np.array([float(p["compute_s_per_step"]) for p in parts])
    out["compute_s_per_step"] = np.asarray(float(np.sum(per_step * weights) / weights.sum()))
    return out


def default_case(task: str) -> Case:
    """The dispersion study's nominal case: the paper's figure case of the task."""
    return next(c for c in PAPER_CASES if c.task == task and c.figure == task)


def draw_samples(case: Case, n: int, seed: int, sigmas: Sigmas = Sigmas()) -> DispersionSamples:
    """Draw ``n`` dispersed truths around ``case`` (reproducible for a given ``seed``)."""
    if not (isinstance(n, int) and n >= 1):
        raise ValueError(f"n must be an integer >= 1, got {n!r}")
    rng = np.random.default_rng(seed)
    z = rng.standard_normal((5, n))
    return DispersionSamples(
        entry_fpa_rad=case.entry_fpa_rad + sigmas.fpa_rad * z[0],
        entry_velocity_mps=case.entry_velocity_mps + sigmas.velocity_mps * z[1],
        density_factor=np.exp(sigmas.density * z[2]),
        ballistic_factor=np.exp(sigmas.ballistic * z[3]),
        ld_factor=np.exp(sigmas.ld * z[4]),
    )


def dispersed_config(
    task: str, samples: DispersionSamples, atmosphere: str = "exponential", **overrides: Any
) -> EnvConfig:
    """Nominal guidance model, truth with one parameter value per sample (vector sub-env).

    ``overrides`` are further :class:`EnvConfig` fields (e.g. ``cruise_stop``).
    """
    nominal = EnvConfig(task=task).nominal
    veh = nominal.vehicle
    truth = nominal.with_(
        atmosphere=make_atmosphere(atmosphere, np.asarray(samples.density_factor, dtype=float)),
        vehicle=replace(
            veh,
            mass_per_area_kgpm2=veh.mass_per_area_kgpm2 * samples.ballistic_factor,
            ld_max=veh.ld_max * samples.ld_factor,
        ),
    )
    return EnvConfig(task=task, truth=truth, **overrides)


def loss_stats(x: np.ndarray) -> dict[str, float | None]:
    """mean, std, p5, p50, p95 and max of the finite values (None when there are none)."""
    x = np.asarray(x, dtype=float)
    x = x[np.isfinite(x)]
    if x.size == 0:
        return dict.fromkeys(("mean", "std", "p5", "p50", "p95", "max", "min"))
    return {
        "mean": float(x.mean()),
        "std": float(x.std()),
        "min": float(x.min()),
        "p5": float(np.percentile(x, 5)),
        "p50": float(np.percentile(x, 50)),
        "p95": float(np.percentile(x, 95)),
        "max": float(x.max()),
    }


_NON_RESIDUALS = ("velocity_loss_mps", "maneuver_time_s", "success", "reason", "max_abs_eta")


def policy_summary(out: dict[str, np.ndarray]) -> dict[str, Any]:
    success = np.asarray(out["success"], dtype=bool)
    reasons, counts = np.unique(np.asarray(out["reason"], dtype=str), return_counts=True)
    keys = [k for k in out if k not in _NON_RESIDUALS and k != "compute_s_per_step"]
    # Numeric residuals get statistics; categorical ones (handoff_boundary) get counts.
    residuals = {k: loss_stats(out[k]) for k in keys if out[k].dtype != object}
    counts_of = {}
    for k in (k for k in keys if out[k].dtype == object):
        values, n_of = np.unique(np.asarray(out[k], dtype=str), return_counts=True)
        counts_of[k] = {str(v): int(c) for v, c in zip(values, n_of, strict=True)}
    loss = np.asarray(out["velocity_loss_mps"], dtype=float)
    return {
        "velocity_loss_mps": loss_stats(loss),
        "velocity_loss_successful_mps": loss_stats(loss[success]),
        "maneuver_time_s": loss_stats(out["maneuver_time_s"]),
        "max_abs_eta": loss_stats(out["max_abs_eta"]),
        "success_rate": float(success.mean()),
        "reasons": {str(r): int(c) for r, c in zip(reasons, counts, strict=True)},
        "residuals": residuals,
        "residual_counts": counts_of,
        "compute_s_per_step": float(out["compute_s_per_step"]),
        "error": None,
    }


def run_dispersion(
    task: str,
    n: int,
    seed: int,
    policies: Mapping[str, PolicyFactory],
    case: Case | None = None,
    sigmas: Sigmas = Sigmas(),
    atmosphere: str = "exponential",
    open_loop: tuple[str, ...] = ("exact",),
    progress: bool = False,
    env_kwargs: Mapping[str, Any] | None = None,
    backend: str = "local",
    chunk: int | None = None,
    address: str | None = None,
    num_cpus: int | None = None,
) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
    """Fly every policy on the same ``n`` dispersed truths.

    Parameters
    ----------
    open_loop : tuple of str
        Policies replayed open loop: each is flown once on the nominal case (nominal truth)
        and its eta(t) replayed on every sample.
    backend : {"local", "ray"}
        Fly the chunks in this process or as Ray tasks (the same :func:`fly_chunk` on the same
        chunks: identical per-sample results).
    chunk : int, optional
        Samples per chunk (default :data:`DEFAULT_CHUNK`).
    address, num_cpus : optional
        Ray backend: the cluster to attach to (None: start Ray on this machine with
        ``num_cpus`` workers, default all cores); a running Ray session is reused.

    Returns
    -------
    summary : dict
        JSON-ready summary (per policy: loss statistics, success rate, residual statistics,
        failure reasons, wall time, or the error text; ``execution``: backend, chunks,
        workers, the summed chunk time and the overhead per chunk).
    arrays : dict of numpy arrays
        Per-sample inputs and, per policy, ``<policy>/velocity_loss_mps``, ``/success``, ...
    """
    if backend not in BACKENDS:
        raise ValueError(f"backend must be one of {BACKENDS}, got {backend!r}")
    case = default_case(task) if case is None else case
    if case.task != task:
        raise ValueError(f"case task {case.task!r} does not match task {task!r}")
    samples = draw_samples(case, n, seed, sigmas)  # once, by index: every backend flies these
    bounds = chunk_bounds(n, chunk)
    if backend == "ray":
        init_ray(address, num_cpus)  # before any work: a missing Ray fails fast
    env_kwargs = dict(env_kwargs or {})
    config = dispersed_config(task, samples, atmosphere, **env_kwargs)
    arrays: dict[str, np.ndarray] = {
        k: v for k, v in asdict(samples).items() if isinstance(v, np.ndarray)
    }
    summary: dict[str, Any] = {
        "schema": 1,
        "kind": "dispersion",
        "package_version": package_version(),
        "constants": constants(config),
        "env_config": env_settings(config),
        "task": task,
        "n": int(n),
        "seed": int(seed),
        "nominal_entry": case.as_json(),
        "truth_atmosphere": atmosphere,
        "env_kwargs": env_kwargs,
        "cruise_stop": getattr(config, "cruise_stop", None) if task == "cruise" else None,
        "sigmas": asdict(sigmas),
        "method": (
            "entry fpa/speed errors additive normal; density, m/S and (L/D)max log-normal "
            "factors (at the nominal C_D0); every sample flies its own truth (vector envs of "
            "consecutive samples, per-sub-env truth parameters); guidance on the nominal "
            "model; open-loop policies replay eta(t) of their nominal-case episode"
        ),
        "open_loop": [p for p in open_loop if p in policies],
        "policies": {},
    }
    # 1. Per policy, in this process: build it and fly the undispersed case, the reference for
    # the spread (and, for open-loop policies, the schedule they replay).
    jobs: list[ChunkJob] = []
    started: dict[str, dict[str, Any]] = {}
    for name, factory in policies.items():
        t0 = time.perf_counter()
        try:
            env = gym.make(ENV_ID[task], **env_kwargs)
            try:
                policy = factory(task, env)
                nominal_ep = run_episode(policy, task, case.options(), env=env)
                if name in open_loop:
                    policy = OpenLoopPolicy(
                        nominal_ep.time_s,
                        nominal_ep.eta,
                        env.unwrapped.nominal_model.vehicle.eta_max,
                    )
            finally:
                env.close()
        except PolicyUnavailable as exc:
            summary["policies"][name] = _failed("missing", str(exc))
            continue
        except Exception as exc:  # noqa: BLE001  (one policy's failure must not lose the others)
            summary["policies"][name] = _failed("error", f"{type(exc).__name__}: {exc}")
            continue
        started[name] = {
            "job": len(jobs),
            "nominal": nominal_ep,
            "setup_s": time.perf_counter() - t0,
            "parts": [None] * len(bounds),
            "chunk_s": 0.0,
            "error": None,
        }
        jobs.append(ChunkJob(task, policy, case.options(), atmosphere, env_kwargs))
    # 2. Every chunk of every policy: local, one after the other, or Ray tasks all at once.
    calls, owner = [], []
    for name, st in started.items():
        for c, (lo, hi) in enumerate(bounds):
            calls.append((st["job"], lo, hi))
            owner.append((name, c))
    stats = MapStats()
    results = parallel_map(
        backend,
        _fly_chunk_of,
        calls,
        shared=(tuple(jobs), samples),
        progress=progress,
        desc=f"chunks ({backend})",
        stats=stats,
    )
    for i, out, exc in results:
        name, c = owner[i]
        st = started[name]
        if exc is not None:
            if st["error"] is None:
                st["error"] = f"{type(exc).__name__}: {exc}"
            continue
        st["parts"][c], dt = out
        st["chunk_s"] += dt
    # 3. Per policy: the chunks joined in index order, then summarized.
    for name in policies:
        if name not in started:
            continue
        st = started[name]
        if st["error"] is not None:
            summary["policies"][name] = _failed("error", st["error"])
            continue
        out = _concat(st["parts"], [hi - lo for lo, hi in bounds])
        res = policy_summary(out)
        res["status"] = "ok"
        res["mode"] = "open-loop replay of the nominal optimum" if name in open_loop else "feedback"
        # Time of this policy's own work (its chunks summed over the workers that flew them).
        res["wall_s"] = st["setup_s"] + st["chunk_s"]
        res["batch_wall_s"] = st["chunk_s"]
        fin = st["nominal"].final
        res["nominal"] = {
            "velocity_loss_mps": fin.get("velocity_loss_mps"),
            "maneuver_time_s": fin.get("maneuver_time_s"),
            "success": bool(fin.get("success")),
            "reason": fin.get("reason"),
            "residuals": dict(fin.get("residuals") or {}),
        }
        summary["policies"][name] = res
        for key, val in out.items():
            if np.ndim(val) == 1:
                text = key == "reason" or np.asarray(val).dtype == object
                arrays[f"{name}/{key}"] = np.asarray(val, dtype=str if text else float)
    summary["policies"] = {k: summary["policies"][k] for k in policies}
    workers = stats.workers if backend == "ray" else 1
    chunks = len(calls)
    summary["execution"] = {
        "backend": backend,
        "address": address if backend == "ray" else None,
        "chunk": bounds[0][1] - bounds[0][0],
        "chunks": chunks,
        "workers": workers,
        "chunks_wall_s": stats.wall_s,
        "chunk_compute_s": stats.call_s,
        # Worker time not spent flying chunks (scheduling, transfer, idle at the tail), per
        # chunk: what the scaling to more workers pays on top of the flying itself.
        "overhead_s_per_chunk": (
            (workers * stats.wall_s - stats.call_s) / chunks if chunks else None
        ),
    }
    return summary, arrays


def _failed(status: str, error: str) -> dict[str, Any]:
    return {
        "status": status,
        "velocity_loss_mps": None,
        "success_rate": None,
        "residuals": {},
        "error": error,
    }


def summary_text(summary: dict[str, Any]) -> str:
    """Plain-text table of a dispersion summary."""
    head = (
        f"Dispersion {summary['task']}: n={summary['n']} seed={summary['seed']} "
        f"truth={summary['truth_atmosphere']} sigmas={summary['sigmas']}"
    )
    rows = [
        ["policy", "mode", "nominal", "mean", "p95", "max [m/s]", "success", "failures", "wall [s]"]
    ]
    for name, res in summary["policies"].items():
        if res["status"] != "ok":
            rows.append([name, res["status"], "", "", "", "", "", "", ""])
            continue
        s = res["velocity_loss_mps"]
        fails = {k: v for k, v in res["reasons"].items() if k not in TASK_END_REASONS}
        rows.append(
            [
                name,
                "open-loop" if res["mode"] != "feedback" else "feedback",
                f"{res['nominal']['velocity_loss_mps']:.1f}",
                f"{s['mean']:.1f}",
                f"{s['p95']:.1f}",
                f"{s['max']:.1f}",
                f"{100 * res['success_rate']:.1f}%",
                ",".join(f"{k}:{v}" for k, v in fails.items()) or "-",
                f"{res['wall_s']:.2f}",
            ]
        )
    widths = [max(len(r[i]) for r in rows) for i in range(len(rows[0]))]
    lines = [head]
    for k, r in enumerate(rows):
        lines.append("  ".join(c.ljust(w) for c, w in zip(r, widths, strict=True)))
        if k == 0:
            lines.append("  ".join("-" * w for w in widths))
    for name, res in summary["policies"].items():
        if res["status"] != "ok":
            lines.append(f"{name} {res['status']}: {res['error']}")
    ex = summary.get("execution")
    if ex and ex["chunks"]:
        lines.append(
            f"backend {ex['backend']}: {ex['chunks']} chunks of <= {ex['chunk']} samples on "
            f"{ex['workers']} worker(s) in {ex['chunks_wall_s']:.2f} s (flying "
            f"{ex['chunk_compute_s']:.2f} s; overhead {ex['overhead_s_per_chunk']:.3f} s "
            "per chunk)"
        )
    return "\n".join(lines) + "\n"


def write_histogram(summary: dict[str, Any], arrays: dict[str, np.ndarray], path: Any) -> Any:
    """Histogram of the velocity loss per policy (successful and failed samples stacked)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    from eval.atomic import atomic_savefig

    fig = Figure(figsize=(7.0, 4.5))
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(1, 1, 1)
    names = [n for n, r in summary["policies"].items() if r["status"] == "ok"]
    losses = [arrays[f"{n}/velocity_loss_mps"] for n in names]
    finite = np.concatenate([x[np.isfinite(x)] for x in losses]) if losses else np.array([])
    if finite.size:
        lo, hi = np.percentile(finite, [0, 99.5])
        bins = np.linspace(lo, max(hi, lo + 1.0), 50)
        for name, x in zip(names, losses, strict=True):
            res = summary["policies"][name]
            ax.hist(
                np.clip(x[np.isfinite(x)], bins[0], bins[-1]),
                bins=bins,
                histtype="step",
                linewidth=1.5,
                label=f"{name}: mean {res['velocity_loss_mps']['mean']:.1f}, "
                f"success {100 * res['success_rate']:.0f}%",
            )
        ax.legend(fontsize=8)
    else:
        ax.text(0.5, 0.5, "no policy evaluated", ha="center", transform=ax.transAxes)
    skipped = [n for n, r in summary["policies"].items() if r["status"] != "ok"]
    if skipped:
        fig.text(0.01, 0.01, "not evaluated: " + ", ".join(skipped), fontsize=7)
    ax.set_xlabel("velocity loss [m/s] (clipped at the 99.5th percentile)")
    ax.set_ylabel("samples [-]")
    ax.set_title(
        f"Monte Carlo {summary['task']}, n={summary['n']}, seed={summary['seed']}, "
        f"truth {summary['truth_atmosphere']}",
        fontsize=9,
    )
    ax.grid(True, alpha=0.3)
    fig.tight_layout()
    return atomic_savefig(fig, path)

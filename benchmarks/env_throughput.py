"""Steady-state env throughput beside Gymnasium peers and the bare RK4 floor, in one run.

Vector env (``gym.make_vec(..., vectorization_mode="vector_entry_point")``), both tasks, each
backend (``"numpy"``; ``"numba"`` when it constructs; ``"auto"`` is reported as what it
resolves to) and the numba backend on 2 threads (``num_threads=2``, label "numba x2
threads"), at each N (default 4096 and 65536), beside

* ``CartPole-v1``'s native vector env at the same N (the Gymnasium peer), and
* the bare RK4 kernel of the same technology: one RK4 step of eqs. (1) per lane, times the
  env's ``rk4_substeps``, fixed control, no events / observation / reward (the floor of the
  technology).  numpy: the project's own :func:`aeroassist_env.dynamics.rk4_step` on
  ``(N,)`` arrays; numba: a ``@njit`` loop over the lanes of the same RK4 on the same
  equations (checked against ``rk4_step`` at random states to 1e-12 at startup; the script
  aborts if it disagrees).

Single env (``gym.make``, both tasks) beside ``Pendulum-v1`` (same wrappers, same uniform
random actions, reset on episode end).

Steady state: every env is first stepped with random actions until as many episodes have
ended as there are lanes (autoresets under way; capped at ``--max-warmup`` steps, reported),
which also keeps numba compile time out of the timings (the first reset + step is timed on
its own as "first call (compile)").  Then ``--repeats`` blocks of ``--steps`` steps per row
(actions pre-sampled outside the timed region, uniform in the action space, seeded).  Round r
times block r of every row of one N, in 10 slices taken in turn (row 1 slice 1, row 2 slice
1, ..., row 1 slice 2, ...), so the rows of a round share the machine's load.  ns per
lane-step is the median over the rounds; each ratio is the median over the rounds of the
ratio within a round.  Everything is a ratio to a peer measured in the same run: absolute
timings on a shared machine are noisy.

Usage: ``python benchmarks/env_throughput.py [--num-envs 4096 65536] [--steps 100]
[--repeats 3] [--single-steps 20000] [--json PATH] [--quick]``
"""

from __future__ import annotations

import argparse
import datetime as dt
import json
import math
import os
import platform
import statistics
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import gymnasium as gym
import numba
import numpy as np

import aeroassist_env  # noqa: F401  (registers the env ids)
from aeroassist_env.dynamics import rk4_step
from aeroassist_env.params import ExponentialAtmosphere, Model
from aeroassist_env.registration import ENV_ID

TASKS = ("pullup", "cruise")
BACKENDS = ("numpy", "numba")
# Env rows per task: (row key suffix, backend, num_threads).  The targets judge the default
# (serial) rows; the threaded row is shown beside them, not judged.
VARIANTS = (("numpy", "numpy", None), ("numba", "numba", None), ("numba-x2", "numba", 2))
THREADS_LABEL = "numba x{} threads"
PEER_VECTOR = "CartPole-v1"
PEER_SINGLE = "Pendulum-v1"
# Targets (issue 12).  Vector: speed as a multiple of CartPole-vec at the same N (>= 0.5x at
# N < 65536, stretch 1.0x; >= 1.0x at N >= 65536), ns per lane-step within 2x of the bare
# kernel of the same technology.  Single: >= 1.0x Pendulum-v1.
TARGET_VS_CARTPOLE_SMALL_N = 0.5
STRETCH_VS_CARTPOLE_SMALL_N = 1.0
TARGET_VS_CARTPOLE_LARGE_N = 1.0
LARGE_N = 65536
TARGET_KERNEL_RATIO = 2.0
TARGET_VS_PENDULUM = 1.0
KERNEL_ETA = 1.0  # the kernels' fixed control (C_L = C_L*: a pull-up, no breakdown)
KERNEL_CHECK_RTOL = 1e-12
SLICES = 10  # slices per timed block, interleaved over the rows (see _timed_blocks)


# ------------------------------------------------------------------------------------------
# Bare RK4 kernels
# ------------------------------------------------------------------------------------------


def _kernel_constants(model: Model) -> tuple[float, ...]:
    """Scalar constants of eqs. (1) for the numba kernel (exponential atmosphere only)."""
    atm, veh, pl = model.atmosphere, model.vehicle, model.planet
    if not isinstance(atm, ExponentialAtmosphere) or model.batch_size is not None:
        raise SystemExit(
            "env_throughput: the numba floor kernel supports a scalar exponential-atmosphere "
            f"truth model only, got {type(atm).__name__} (batch size {model.batch_size})"
        )
    return (
        float(pl.radius_m),
        float(pl.mu_m3ps2),
        float(atm.surface_density_kgpm3 * atm.density_scale),
        float(atm.scale_height_m),
        float(veh.cl_star),
        float(veh.cd0),
        float(veh.k_induced),
        float(veh.mass_per_area_kgpm2),
    )


# The numba floor: same operation order as aeroassist_env.dynamics.eom / rk4_step, and the
# compile options of the env's numba backend (serial, error_model="numpy", no fastmath).
_NJIT = {"cache": True, "error_model": "numpy", "nogil": True}


@numba.njit(inline="always", **_NJIT)
def _eom(v, gamma, h, eta, p):
    radius, mu, rho0, scale_h, cl_star, cd0, k_ind, mps = p
    r = radius + h
    g = mu / (r * r)
    rho = rho0 * math.exp(-h / scale_h)
    cl = eta * cl_star
    cd = cd0 + k_ind * cl * cl
    q = 0.5 * rho * v / mps
    sg = math.sin(gamma)
    cg = math.cos(gamma)
    return v * cg, -q * v * cd - g * sg, q * cl + (v / r - g / v) * cg, v * sg


@numba.njit(**_NJIT)
def numba_rk4_kernel(x0, x1, x2, x3, eta, dt, substeps, p):
    """Advance every lane ``substeps`` RK4 steps of eqs. (1) in place (``p``: the constants
    of :func:`_kernel_constants`)."""
    half = 0.5 * dt
    sixth = dt / 6.0
    for i in range(x0.shape[0]):
        s0, s1, s2, s3 = x0[i], x1[i], x2[i], x3[i]
        e = eta[i]
        for _ in range(substeps):
            a0, a1, a2, a3 = _eom(s1, s2, s3, e, p)
            b0, b1, b2, b3 = _eom(s1 + half * a1, s2 + half * a2, s3 + half * a3, e, p)
            c0, c1, c2, c3 = _eom(s1 + half * b1, s2 + half * b2, s3 + half * b3, e, p)
            d0, d1, d2, d3 = _eom(s1 + dt * c1, s2 + dt * c2, s3 + dt * c3, e, p)
            s0 = s0 + sixth * (a0 + 2.0 * b0 + 2.0 * c0 + d0)
            s1 = s1 + sixth * (a1 + 2.0 * b1 + 2.0 * c1 + d1)
            s2 = s2 + sixth * (a2 + 2.0 * b2 + 2.0 * c2 + d2)
            s3 = s3 + sixth * (a3 + 2.0 * b3 + 2.0 * c3 + d3)
        x0[i], x1[i], x2[i], x3[i] = s0, s1, s2, s3


def check_numba_kernel(model: Model, n: int = 2000, seed: int = 12) -> float:
    """Largest relative difference of the numba kernel from ``rk4_step`` at random states
    (1 and 3 substeps, two step lengths); SystemExit if it exceeds 1e-12."""
    rng = np.random.default_rng(seed)
    consts = _kernel_constants(model)
    worst = 0.0
    for dt_s, substeps in ((1.0, 1), (0.25, 3)):
        state = (
            rng.uniform(0.0, 5e6, n),
            rng.uniform(1000.0, 12000.0, n),
            rng.uniform(-0.3, 0.3, n),
            rng.uniform(40e3, 130e3, n),
        )
        eta = rng.uniform(-3.0, 3.0, n)
        ref = state
        for _ in range(substeps):
            ref = rk4_step(ref, eta, dt_s, model, np)
        got = tuple(x.copy() for x in state)
        numba_rk4_kernel(*got, eta, dt_s, substeps, consts)
        for r, g in zip(ref, got, strict=True):
            scale = np.maximum(np.abs(r), 1.0)
            worst = max(worst, float(np.max(np.abs(g - r) / scale)))
    if not worst <= KERNEL_CHECK_RTOL:
        raise SystemExit(
            f"env_throughput: the numba RK4 kernel differs from dynamics.rk4_step by {worst:.3g} "
            f"(relative) > {KERNEL_CHECK_RTOL:g}; the floor would not be the same equations"
        )
    return worst


class KernelRow:
    """A bare RK4 kernel on N lanes, stepped like an env (``rk4_substeps`` RK4 steps per step).

    Every timed block starts from the same entry states (copied outside the timed region), so
    no block runs into a broken-down state however long it is."""

    def __init__(self, technology: str, n: int, model: Model, config: Any) -> None:
        self.technology = technology
        self.n = n
        self.model = model
        self.substeps = int(config.rk4_substeps)
        self.dt = config.control_dt_s / config.rk4_substeps
        rng = np.random.default_rng(7)
        h, v, g = config.entry_envelope.sample(rng, n)
        self.initial = (np.zeros(n), v, g, h)
        self.eta = np.full(n, KERNEL_ETA)
        self.consts = _kernel_constants(model) if technology == "numba" else None
        self.state = tuple(x.copy() for x in self.initial)
        self.finite = True

    def prepare(self, steps: int) -> None:
        self.state = tuple(x.copy() for x in self.initial)

    def run(self, lo: int, hi: int) -> float:
        """Seconds for steps ``lo..hi`` (env-equivalent) of the prepared block."""
        steps = hi - lo
        eta, dt_s, model = self.eta, self.dt, self.model
        if self.technology == "numpy":
            state = self.state
            t0 = time.perf_counter()
            for _ in range(steps):
                for _ in range(self.substeps):
                    state = rk4_step(state, eta, dt_s, model, np)
            elapsed = time.perf_counter() - t0
            self.state = state
        else:
            x0, x1, x2, x3 = self.state
            kernel, consts, sub = numba_rk4_kernel, self.consts, self.substeps
            t0 = time.perf_counter()
            for _ in range(steps):
                kernel(x0, x1, x2, x3, eta, dt_s, sub, consts)
            elapsed = time.perf_counter() - t0
        self.finite = self.finite and all(bool(np.isfinite(x).all()) for x in self.state)
        return elapsed


# ------------------------------------------------------------------------------------------
# Env rows
# ------------------------------------------------------------------------------------------


def _resolved_backend(env: Any) -> str | None:
    for obj in (getattr(env, "unwrapped", None), env):
        value = getattr(obj, "backend", None)
        if isinstance(value, str):
            return value
    return None


def make_aeroassist_vec(
    task: str, n: int, backend: str, num_threads: int | None = None
) -> tuple[Any, str, str | None]:
    """(env, label, note).  ``backend="numpy"`` falls back to the plain constructor (labelled
    "numpy") when the env has no ``backend`` option yet; other backends raise instead.
    ``num_threads`` (numba) is passed through ``gym.make_vec``'s kwargs when given."""
    env_id = ENV_ID[task]
    extra = {} if num_threads is None else {"num_threads": num_threads}
    try:
        env = gym.make_vec(
            env_id, num_envs=n, vectorization_mode="vector_entry_point", backend=backend, **extra
        )
    except (TypeError, ValueError) as exc:
        if backend != "numpy" or num_threads is not None:
            raise
        env = gym.make_vec(env_id, num_envs=n, vectorization_mode="vector_entry_point")
        return env, "numpy", f"no backend option ({type(exc).__name__}): default constructor"
    resolved = _resolved_backend(env)
    if resolved is not None and resolved != backend:
        raise ValueError(f"backend={backend!r} constructed an env with backend {resolved!r}")
    if num_threads is not None:
        got = getattr(env.unwrapped, "num_threads", None)
        if got != num_threads:
            raise ValueError(f"num_threads={num_threads} constructed an env with {got!r} threads")
        return env, THREADS_LABEL.format(num_threads), None
    return env, backend, None


def resolve_auto(task: str, n: int) -> str:
    try:
        env = gym.make_vec(
            ENV_ID[task], num_envs=n, vectorization_mode="vector_entry_point", backend="auto"
        )
    except (TypeError, ValueError) as exc:
        return f"n/a (no backend option: {type(exc).__name__})"
    try:
        return _resolved_backend(env) or "n/a (no backend attribute)"
    finally:
        env.close()


class VectorRow:
    """One vector env, warmed up to steady state, timed in blocks."""

    def __init__(self, name: str, env: Any, seed: int) -> None:
        self.name = name
        self.env = env
        self.n = env.num_envs
        self.space = env.action_space
        self.space.seed(seed)
        t0 = time.perf_counter()
        env.reset(seed=seed)
        env.step(self.space.sample())
        self.first_call_s = time.perf_counter() - t0
        self.warmup_steps = 1
        self.warmup_ended = 0
        self.timed_ended = 0
        self.actions: list[Any] = []

    def warm_up(self, max_steps: int) -> None:
        """Random steps until as many episodes have ended as there are lanes (or max_steps)."""
        env, space = self.env, self.space
        while self.warmup_ended < self.n and self.warmup_steps < max_steps:
            _, _, term, trunc, _ = env.step(space.sample())
            self.warmup_ended += int(np.count_nonzero(term | trunc))
            self.warmup_steps += 1

    @property
    def steady(self) -> bool:
        return self.warmup_ended >= self.n

    def prepare(self, steps: int) -> None:
        self.actions = [self.space.sample() for _ in range(steps)]

    def run(self, lo: int, hi: int) -> float:
        """Seconds for steps ``lo..hi`` of the prepared block."""
        env, actions = self.env, self.actions[lo:hi]
        flags = []
        t0 = time.perf_counter()
        for a in actions:
            _, _, term, trunc, _ = env.step(a)
            flags.append((term, trunc))
        elapsed = time.perf_counter() - t0
        self.timed_ended += sum(int(np.count_nonzero(t | u)) for t, u in flags)
        return elapsed


class SingleRow:
    """One ``gym.make`` env, warmed up, timed in blocks (reset on episode end)."""

    def __init__(self, env_id: str, seed: int) -> None:
        self.env_id = env_id
        self.env = gym.make(env_id)
        self.env.action_space.seed(seed)
        t0 = time.perf_counter()
        self.env.reset(seed=seed)
        self.env.step(self.env.action_space.sample())
        self.first_call_s = time.perf_counter() - t0
        self.episodes = 0
        self.warmup_steps = 1
        self.actions: list[Any] = []

    def warm_up(self, min_episodes: int, max_steps: int) -> None:
        env = self.env
        while self.episodes < min_episodes and self.warmup_steps < max_steps:
            _, _, term, trunc, _ = env.step(env.action_space.sample())
            self.warmup_steps += 1
            if term or trunc:
                self.episodes += 1
                env.reset()

    def prepare(self, steps: int) -> None:
        self.actions = [self.env.action_space.sample() for _ in range(steps)]

    def run(self, lo: int, hi: int) -> float:
        """Seconds for steps ``lo..hi`` of the prepared block."""
        env, actions = self.env, self.actions[lo:hi]
        t0 = time.perf_counter()
        for a in actions:
            _, _, term, trunc, _ = env.step(a)
            if term or trunc:
                env.reset()
        return time.perf_counter() - t0


def _timed_blocks(rows: dict[str, Any], steps: int, repeats: int) -> dict[str, list[float]]:
    """Seconds per block of ``steps`` steps, ``repeats`` blocks per row.  Round ``r`` times
    block ``r`` of every row, in ``SLICES`` slices taken in turn (row 1 slice 1, row 2 slice 1,
    ..., row 1 slice 2, ...), so that the rows of a round share the machine's load."""
    times: dict[str, list[float]] = {k: [] for k in rows}
    cuts = np.linspace(0, steps, min(SLICES, steps) + 1).round().astype(int).tolist()
    for _ in range(repeats):
        for row in rows.values():
            row.prepare(steps)
        elapsed = dict.fromkeys(rows, 0.0)
        for lo, hi in zip(cuts[:-1], cuts[1:], strict=True):
            for key, row in rows.items():
                elapsed[key] += row.run(lo, hi)
        for key in rows:
            times[key].append(elapsed[key])
    return times


# ------------------------------------------------------------------------------------------
# Measurement
# ------------------------------------------------------------------------------------------


def measure_vector(n: int, args: argparse.Namespace, log) -> dict[str, Any]:
    """All vector rows at one N: CartPole, the two kernels, each task x backend."""
    seed = args.seed
    rows: dict[str, Any] = {}
    meta: dict[str, dict[str, Any]] = {}
    failed: dict[str, str] = {}
    log(f"N = {n}: building and warming up")
    cart = VectorRow(
        PEER_VECTOR,
        gym.make_vec(PEER_VECTOR, num_envs=n, vectorization_mode="vector_entry_point"),
        seed,
    )
    cart.warm_up(args.max_warmup)
    rows["cartpole"] = cart
    model = config = None
    for task in TASKS:
        for suffix, backend, threads in VARIANTS:
            key = f"{task}/{suffix}"
            try:
                env, label, note = make_aeroassist_vec(task, n, backend, threads)
            except Exception as exc:  # noqa: BLE001 (a backend that does not construct: report)
                failed[key] = f"{type(exc).__name__}: {exc}"
                log(f"  {key}: not measured ({failed[key][:200]})")
                continue
            row = VectorRow(f"{ENV_ID[task]} [{label}]", env, seed)
            t0 = time.perf_counter()
            row.warm_up(args.max_warmup)
            log(
                f"  {key}: first call {row.first_call_s:.2f} s, warm-up {row.warmup_steps} "
                f"steps / {row.warmup_ended} episodes ended in {time.perf_counter() - t0:.1f} s"
            )
            rows[key] = row
            meta[key] = {
                "label": label,
                "note": note,
                "technology": backend,
                "num_threads": threads,
                "judged": threads is None,
            }
            if model is None:
                model, config = env.unwrapped.truth_model, env.unwrapped.config
    if model is None:  # no aeroassist env constructed: the kernels still need a model
        from aeroassist_env.config import EnvConfig

        config = EnvConfig()
        model = config.truth_model
    rows["kernel/numpy"] = KernelRow("numpy", n, model, config)
    rows["kernel/numba"] = KernelRow("numba", n, model, config)
    rows["kernel/numba"].run(0, 1)  # (compiled at the startup check already)
    times = _timed_blocks(rows, args.steps, args.repeats)
    out: dict[str, Any] = {"num_envs": n, "rows": {}, "not_measured": failed}
    for key, row in rows.items():
        ns = [t / (args.steps * n) * 1e9 for t in times[key]]
        entry = {"ns_per_lane_step": statistics.median(ns), "ns_per_lane_step_repeats": ns}
        if isinstance(row, VectorRow):
            entry.update(
                name=row.name,
                first_call_s=row.first_call_s,
                warmup_steps=row.warmup_steps,
                warmup_episodes_ended=row.warmup_ended,
                steady_state=row.steady,
                timed_episodes_ended=row.timed_ended,
            )
            entry.update(meta.get(key, {}))
        else:
            entry.update(name=f"bare RK4 kernel [{row.technology}]", finite=row.finite)
            entry["rk4_substeps"] = row.substeps
        out["rows"][key] = entry
        if isinstance(row, VectorRow):
            row.env.close()
    # Ratios: the median over the rounds of the ratio within a round (rows of one round ran
    # back to back, under the same machine load).
    cart = out["rows"]["cartpole"]["ns_per_lane_step_repeats"]
    for key, entry in out["rows"].items():
        mine = entry["ns_per_lane_step_repeats"]
        entry["x_cartpole"] = _median_ratio(cart, mine)
        if "/" in key and not key.startswith("kernel/"):
            # (the threaded row against the serial bare kernel of its technology)
            kern = out["rows"][f"kernel/{entry['technology']}"]["ns_per_lane_step_repeats"]
            entry["x_kernel"] = _median_ratio(mine, kern)
    return out


def _median_ratio(num: list[float], den: list[float]) -> float:
    return statistics.median(a / b for a, b in zip(num, den, strict=True))


def measure_single(args: argparse.Namespace, log) -> dict[str, Any]:
    ids = {"pendulum": PEER_SINGLE} | {task: ENV_ID[task] for task in TASKS}
    rows = {}
    for key, env_id in ids.items():
        row = SingleRow(env_id, args.seed)
        row.warm_up(args.single_warmup_episodes, args.single_max_warmup)
        rows[key] = row
    times = _timed_blocks(rows, args.single_steps, args.repeats)
    out = {}
    for key, row in rows.items():
        rates = [args.single_steps / t for t in times[key]]
        out[key] = {
            "name": row.env_id,
            "steps_per_s": statistics.median(rates),
            "steps_per_s_repeats": rates,
            "first_call_s": row.first_call_s,
            "warmup_steps": row.warmup_steps,
            "warmup_episodes_ended": row.episodes,
        }
        row.env.close()
    for entry in out.values():
        entry["x_pendulum"] = _median_ratio(
            entry["steps_per_s_repeats"], out["pendulum"]["steps_per_s_repeats"]
        )
    log("single env measured")
    return out


# ------------------------------------------------------------------------------------------
# Report
# ------------------------------------------------------------------------------------------


def targets(results: dict[str, Any]) -> list[dict[str, Any]]:
    """One line per target: what, value, target, higher (is better), met, judged.  The
    default (serial) rows are judged; the threaded rows are shown beside them (``judged``
    False: their figure depends on the cores free, not on the kernel)."""
    lines = []

    def add(what: str, value: float, target: float, higher: bool, judged: bool = True) -> None:
        met = value >= target if higher else value <= target
        lines.append(
            dict(what=what, value=value, target=target, higher=higher, met=bool(met), judged=judged)
        )

    for block in results["vector"]:
        n = block["num_envs"]
        large = n >= LARGE_N
        for key, e in block["rows"].items():
            if key == "cartpole" or key.startswith("kernel/"):
                continue
            judged = e.get("judged", True)
            what = f"vector {key.split('/')[0]} [{e['label']}] N={n}"
            cart = f"{what} speed vs CartPole-vec"
            if large:
                add(cart, e["x_cartpole"], TARGET_VS_CARTPOLE_LARGE_N, True, judged)
            else:
                add(cart, e["x_cartpole"], TARGET_VS_CARTPOLE_SMALL_N, True, judged)
                add(f"{cart} (stretch)", e["x_cartpole"], STRETCH_VS_CARTPOLE_SMALL_N, True, judged)
            kern = f"{what} time / bare {e.get('technology', e['label'])} kernel"
            add(kern, e["x_kernel"], TARGET_KERNEL_RATIO, False, judged)
    for task in TASKS:
        e = results["single"][task]
        add(f"single {task} speed vs Pendulum-v1", e["x_pendulum"], TARGET_VS_PENDULUM, True)
    return lines


def print_report(results: dict[str, Any]) -> None:
    cfg = results["config"]
    print(
        f"env throughput, steady state: {cfg['steps']} steps x median of {cfg['repeats']} "
        f"(vector), {cfg['single_steps']} steps x median of {cfg['repeats']} (single); "
        f"{cfg['cpu_count']} CPUs, load {cfg['load_average']}; numpy {cfg['numpy']}, "
        f"numba {cfg['numba']}, gymnasium {cfg['gymnasium']}"
    )
    print(f"backend 'auto' resolves to: {results['auto_backend']}")
    print(f"numba kernel vs dynamics.rk4_step: max relative difference {cfg['kernel_check']:.2g}")
    head = (
        f"  {'row':52s} {'ns/lane-step':>12s} {'x CartPole':>10s} {'x kernel':>9s} "
        f"{'first call (compile)':>21s}  warm-up"
    )
    for block in results["vector"]:
        print(f"\nvector env, N = {block['num_envs']}")
        print(head)
        for e in block["rows"].values():
            xk = f"{e['x_kernel']:9.2f}" if "x_kernel" in e else f"{'':9s}"
            if "first_call_s" in e:
                first = f"{e['first_call_s']:19.3f} s"
                warm = (
                    f"  {e['warmup_steps']} steps, {e['warmup_episodes_ended']} ended"
                    f"{'' if e['steady_state'] else ' (NOT steady: cap reached)'}; "
                    f"{e['timed_episodes_ended']} ended while timed"
                )
            else:
                first, warm = f"{'':21s}", "" if e["finite"] else "  (state broke down)"
            print(
                f"  {e['name']:52s} {e['ns_per_lane_step']:12.1f} {e['x_cartpole']:10.3f} "
                f"{xk} {first}{warm}"
            )
        for key, why in block["not_measured"].items():
            short = why if len(why) <= 90 else why[:87] + "..."
            print(f"  {key:52s} not measured: {short}")
    print("\nsingle env (gym.make)")
    print(f"  {'row':52s} {'steps/s':>12s} {'ns/step':>10s} {'x Pendulum':>10s}")
    for e in results["single"].values():
        print(
            f"  {e['name']:52s} {e['steps_per_s']:12,.0f} {1e9 / e['steps_per_s']:10.0f} "
            f"{e['x_pendulum']:10.3f}"
        )
    print("\ntargets")
    print(f"  {'target':72s} {'value':>7s} {'target':>8s}  result")
    for t in results["targets"]:
        op = ">=" if t["higher"] else "<="
        verdict = "met" if t["met"] else "MISSED"
        if not t.get("judged", True):
            verdict = f"(shown, not judged: would be {verdict.lower()})"
        print(f"  {t['what']:72s} {t['value']:6.2f}x {op}{t['target']:5.2f}x  {verdict}")


def write_json(path: Path, results: dict[str, Any]) -> None:
    """Write ``results`` atomically (temporary file beside ``path``, then os.replace)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "w") as f:
            json.dump(results, f, indent=2, default=str)
            f.write("\n")
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected an integer >= 1, got {value}")
    return value


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(prog="env_throughput", description=__doc__.splitlines()[0])
    parser.add_argument(
        "--num-envs",
        type=_positive_int,
        nargs="+",
        default=None,
        help="vector sizes N (default: 4096 65536)",
    )
    parser.add_argument(
        "--steps",
        type=_positive_int,
        default=None,
        help="timed vector steps per repeat, >= 100 (default 100)",
    )
    parser.add_argument("--repeats", type=_positive_int, default=3, help="median of (default 3)")
    parser.add_argument(
        "--single-steps",
        type=_positive_int,
        default=None,
        help="timed single-env steps per repeat (default 20000)",
    )
    parser.add_argument(
        "--max-warmup",
        type=_positive_int,
        default=None,
        help="cap on the vector warm-up steps (default 3000)",
    )
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--json", type=Path, default=None, metavar="PATH", help="write JSON here")
    parser.add_argument(
        "--quick",
        action="store_true",
        help="smoke test: N = 128, 10 steps, short warm-up (figures not meaningful)",
    )
    args = parser.parse_args(argv)
    if args.quick:
        defaults = dict(num_envs=[128], steps=10, single_steps=300, max_warmup=120)
        args.single_warmup_episodes, args.single_max_warmup = 1, 300
    else:
        defaults = dict(num_envs=[4096, LARGE_N], steps=100, single_steps=20000, max_warmup=3000)
        args.single_warmup_episodes, args.single_max_warmup = 5, 5000
        if args.steps is not None and args.steps < 100:
            parser.error(f"--steps must be >= 100 for a steady-state figure, got {args.steps}")
    for key, value in defaults.items():
        if getattr(args, key) is None:
            setattr(args, key, value)
    return args


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    os.environ.setdefault("MPLBACKEND", "Agg")

    def log(msg: str) -> None:
        print(f"[{time.strftime('%H:%M:%S')}] {msg}", file=sys.stderr, flush=True)

    check = gym.make_vec(ENV_ID["pullup"], num_envs=1, vectorization_mode="vector_entry_point")
    model = check.unwrapped.truth_model
    check.close()
    t0 = time.perf_counter()
    worst = check_numba_kernel(model)
    log(f"numba kernel compiled and checked in {time.perf_counter() - t0:.1f} s")
    config = {
        "num_envs": args.num_envs,
        "steps": args.steps,
        "repeats": args.repeats,
        "single_steps": args.single_steps,
        "max_warmup": args.max_warmup,
        "seed": args.seed,
        "quick": args.quick,
        "kernel_eta": KERNEL_ETA,
        "kernel_check": worst,
        "numpy": np.__version__,
        "numba": numba.__version__,
        "gymnasium": gym.__version__,
        "python": platform.python_version(),
        "cpu_count": os.cpu_count(),
        "load_average": [round(x, 2) for x in os.getloadavg()],
        "date": dt.datetime.now(dt.timezone.utc).isoformat(timespec="seconds"),
    }
    results: dict[str, Any] = {
        "config": config,
        "auto_backend": resolve_auto("pullup", args.num_envs[0]),
    }
    results["vector"] = [measure_vector(n, args, log) for n in args.num_envs]
    results["single"] = measure_single(args, log)
    results["targets"] = targets(results)
    config["load_average_end"] = [round(x, 2) for x in os.getloadavg()]
    print_report(results)
    if args.json is not None:
        write_json(args.json, results)
        print(f"\nwrote {args.json}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""The native Gymnasium vector env: :class:`AeroassistVectorEnv` and its task subclasses (what
``gym.make_vec(..., vectorization_mode="vector_entry_point")`` builds), with Gymnasium 1.x
next-step autoreset.  Two step implementations, chosen by the ``backend`` argument: the numpy
reference (:mod:`aeroassist_env.vector_step_numpy`, numpy over the scalar env's physics
function: the equations of motion (1), RK4, events located inside the step) and the fused
compiled step (:mod:`aeroassist_env.kernel`, numba).  This module holds the constructor,
reset, the backend choice and the compiled step's Python side (argument passing and the
``info`` dict).  The envs' documentation is on the scalar classes in :mod:`aeroassist_env.env`.
"""

from __future__ import annotations

import itertools
import os
import sys
from typing import Any

import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from aeroassist_env.config import EnvConfig, validate_entry
from aeroassist_env.cruise_altitude import cruise_altitude_m
from aeroassist_env.inputs import (
    _TARGET_ITERATIONS,
    _action_space,
    _check_actions,
    _entry_from_options,
    _flyable_box,
    _observation_space,
    make_config,
)
from aeroassist_env.observation import (
    ALTITUDE_REF_M,
    ALTITUDE_SCALE_M,
    FPA_SCALE_RAD,
    OBS_HIGH,
    OBS_LOW,
    TIME_SCALE_S,
    VELOCITY_REF_MPS,
    VELOCITY_SCALE_MPS,
    encode_observation,
)
from aeroassist_env.params import ExponentialAtmosphere, Model, Planet, Vehicle
from aeroassist_env.tasks import (
    _OVERSHOOT_FPA_WEIGHT_M,
    HANDOFF_BOUNDARIES,
    HANDOFF_DISTANCE_CAP,
    REASON_CODE,
    REASONS,
    event_reasons,
    event_values,
)
from aeroassist_env.vector_step_numpy import add_final_info, step_numpy

__all__ = [
    "BACKENDS",
    "AeroassistVectorEnv",
    "AeroassistPullUpVectorEnv",
    "AeroassistCruiseVectorEnv",
]

BACKENDS = ("auto", "numba", "numpy")
_MODES = {"handoff": 1, "apex": 2, "first-upward": 3}  # kernel.MODE_* (cruise); pull-up 0
_POOL_SIZE = 3  # output buffer sets kept per kind (see AeroassistVectorEnv._buffers)


def _free_refs(arrays: tuple[np.ndarray, ...]) -> list[int]:
    """Reference counts of ``arrays`` as :meth:`AeroassistVectorEnv._buffers` sees them."""
    return [sys.getrefcount(a) for a in arrays]


def _kernel_unsupported(cfg: EnvConfig) -> str | None:
    """Why the compiled step cannot run ``cfg`` (None if it can).  Pure Python: no numba."""
    for name, model in (("truth", cfg.truth_model), ("nominal", cfg.nominal)):
        if type(model) is not Model or type(model.planet) is not Planet:
            return f"the {name} model is not a plain Model with a Planet"
        if type(model.vehicle) is not Vehicle:
            return f"the {name} vehicle is not an aeroassist_env.Vehicle"
        if type(model.atmosphere) is not ExponentialAtmosphere:
            return (
                f"the compiled step supports the exponential atmosphere only, the {name} "
                f"model has {type(model.atmosphere).__name__}"
            )
    return None


def _param_rows(model: Model, length: int) -> np.ndarray:
    """The compiled step's parameter rows of ``model`` (columns ``kernel.PARAMS``), shape
    ``(length, 11)``; per-lane arrays of a dispersed truth become one row per lane."""
    veh, pl, atm = model.vehicle, model.planet, model.atmosphere
    rho0 = atm.surface_density_kgpm3 * atm.density_scale  # as density() forms it
    with np.errstate(divide="ignore"):
        ln_rho0 = np.log(rho0)  # as cruise_altitude_m forms it (-inf: a vacuum)
    cols = (
        pl.mu_m3ps2,
        pl.radius_m,
        rho0,
        atm.scale_height_m,
        veh.mass_per_area_kgpm2,
        veh.cd0,
        veh.k_induced,
        veh.cl_star,
        veh.eta_max,
        ln_rho0,
        1.0 / atm.scale_height_m,
    )
    return np.ascontiguousarray(
        np.stack([np.broadcast_to(np.asarray(c, dtype=float), (length,)) for c in cols], 1)
    )


def _check_num_threads(num_threads: Any, backend: str) -> int:
    """The kernel threads in force for ``num_threads`` (see :class:`AeroassistVectorEnv`);
    ValueError outside 1..numba.config.NUMBA_NUM_THREADS."""
    if num_threads is None:
        return 1
    if backend == "numba":
        import numba

        limit = int(numba.config.NUMBA_NUM_THREADS)
        allowed = f"an integer in 1..{limit} (numba.config.NUMBA_NUM_THREADS) or None"
    else:
        limit, allowed = None, "an integer >= 1 or None"
    if (
        isinstance(num_threads, bool)
        or not isinstance(num_threads, (int, np.integer))
        or num_threads < 1
        or (limit is not None and num_threads > limit)
    ):
        raise ValueError(f"num_threads must be {allowed}, got {num_threads!r}")
    return int(num_threads) if backend == "numba" else 1


def _resolve_backend(backend: Any, cfg: EnvConfig) -> str:
    """The backend in force: ``"numba"`` or ``"numpy"`` (see :class:`AeroassistVectorEnv`)."""
    if not (isinstance(backend, str) and backend in BACKENDS):
        raise ValueError(f"backend must be one of {BACKENDS}, got {backend!r}")
    if backend == "numpy":
        return "numpy"
    forced = os.environ.get("AEROASSIST_BACKEND", "")
    if forced not in ("", "auto", "numpy"):
        raise ValueError(
            f"environment variable AEROASSIST_BACKEND must be 'numpy' or 'auto' (or unset), "
            f"got {forced!r}"
        )
    if backend == "auto" and forced == "numpy":
        return "numpy"
    why = _kernel_unsupported(cfg)
    if why is None:
        try:
            import numba  # noqa: F401
        except ImportError as exc:
            why = f"numba is not importable ({exc})"
    if why is None:
        return "numba"
    if backend == "numba":
        raise ValueError(f"backend='numba' is unavailable for this env: {why}")
    return "numpy"


class AeroassistVectorEnv(VectorEnv):
    """Native batched twin of :class:`~aeroassist_env.env.AeroassistEnv`.

    Gymnasium 1.x next-step autoreset: the step after an episode ends resets that sub-env
    (its action is ignored, reward 0, flags False).  For the same entry conditions and actions
    it gives the scalar env's trajectories.  ``reset(options=...)`` takes the scalar env's keys
    with scalar or shape-``(num_envs,)`` values.  ``info`` holds arrays, with Gymnasium's
    ``_key`` masks for the end-of-episode keys (flat, and ``residuals`` nested).

    A dispersed truth: any float parameter of ``config.truth`` may be a 1-D array of length
    ``num_envs`` (e.g. ``Vehicle(ld_max=np.array([...]))``), one value per sub-env, kept by the
    sub-env across autoresets.  The nominal model stays scalar.

    ``backend``: how :meth:`step` runs.  ``"numba"``, the fused compiled step
    (:mod:`aeroassist_env.kernel`: integration, events, reward, observation and autoreset in
    one compiled loop; compiled at the first step, cached on disk); ``"numpy"``, the numpy
    reference implementation; ``"auto"`` (default), numba when it is importable and the
    kernel supports the configuration (exponential truth and nominal atmospheres, plain
    ``Planet``/``Vehicle``; a dispersed truth is supported), else numpy.  The environment
    variable ``AEROASSIST_BACKEND=numpy`` makes ``"auto"`` pick numpy.  The backend in force
    is ``env.backend``.  Both give the same results (``tests/test_compiled_step.py``: 1e-9
    relative, identical flags and reasons).  The first numba step of a process loads the
    compiled code from numba's cache (about a second) or, the first time after an install or
    an edit of ``kernel.py``, compiles it (10-40 s).

    ``num_threads``: threads of the compiled step (numba backend).  ``None`` or 1 (default):
    serial.  ``k > 1``: the lanes are split over ``k`` numba threads (``parallel=True``
    variant of the same kernel, compiled and cached the first time it is used; the step sets
    ``numba.set_num_threads(k)`` for its duration).  Results are identical to the serial
    step (the lanes are independent; the autoreset draws stay in Python, in lane order).
    Allowed: 1..``numba.config.NUMBA_NUM_THREADS`` (ValueError otherwise).  With the numpy
    backend it has no effect (``env.num_threads`` is then 1).  Threads help only with free
    cores: on a loaded machine numba's OpenMP workers spin-wait and the step slows down.

    The compiled step's output arrays (observations, rewards, flags, ``info`` arrays) are
    either fresh or recycled from an earlier step only once nothing references them any more
    (the caller dropped them and every view of them): arrays that are kept never change.
    """

    metadata = {"render_modes": [], "autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(
        self,
        num_envs: int = 1,
        task: str = "pullup",
        render_mode: str | None = None,
        config: EnvConfig | None = None,
        atmosphere: str | None = None,
        density_scale: float | None = None,
        max_episode_steps: int | None = None,
        backend: str = "auto",
        num_threads: int | None = None,
        **overrides: Any,
    ) -> None:
        if not (isinstance(num_envs, int) and num_envs >= 1):
            raise ValueError(f"num_envs must be an integer >= 1, got {num_envs!r}")
        if render_mode is not None:
            raise ValueError("the vector env does not render; use the scalar env")
        self.config = make_config(task, config, atmosphere, density_scale, **overrides)
        self.task = self.config.task
        self.nominal_model = self.config.nominal
        self.truth_model = self.config.truth_model
        if self.nominal_model.batch_size is not None:
            raise ValueError(
                "EnvConfig.nominal must have scalar parameters (it is what guidance knows)"
            )
        if self.truth_model.batch_size not in (None, num_envs):
            raise ValueError(
                f"EnvConfig.truth parameter arrays must have length num_envs={num_envs}, "
                f"got {self.truth_model.batch_size}"
            )
        self.num_envs = num_envs
        self.render_mode = None
        self.single_observation_space = _observation_space()
        self.single_action_space = _action_space()
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self.action_space = batch_space(self.single_action_space, num_envs)
        self._dt = self.config.control_dt_s / self.config.rk4_substeps
        self._v_max, self._h_lo, self._h_hi = _flyable_box(self.config, self._dt)
        self._reason_codes = [REASON_CODE[r] for r in event_reasons(self.config)]
        self._handoff = self.task == "cruise" and self.config.cruise_stop == "handoff"
        z = np.zeros(num_envs)
        self._state = (z.copy(), z.copy(), z.copy(), z.copy())
        self._time_s = z.copy()
        self._entry_velocity = z.copy()
        self._exit_altitude = np.full(num_envs, np.nan)
        self._target = np.full(num_envs, 70e3)
        self._max_abs_eta = z.copy()
        self._autoreset = np.zeros(num_envs, dtype=bool)
        # Step limit as gym.make's TimeLimit would apply it (make_vec passes the spec's value).
        self.max_episode_steps = max_episode_steps
        self._steps = np.zeros(num_envs, dtype=int)
        # Event values of the current states, carried from step to step (not recomputed).
        self._events = tuple(np.zeros(num_envs) for _ in self._reason_codes)
        self.backend = _resolve_backend(backend, self.config)
        self.num_threads = _check_num_threads(num_threads, self.backend)
        if self.backend == "numba":
            self._init_kernel()

    def _init_kernel(self) -> None:
        """Arrays the compiled step reads and writes in place (imports numba, compiles
        nothing: that happens at the first step)."""
        from aeroassist_env import kernel

        self._kernel = kernel
        self._kernel_step = kernel.step if self.num_threads == 1 else kernel.step_parallel
        n, cfg = self.num_envs, self.config
        self._ev2d = np.zeros((len(self._reason_codes), n))
        self._events = tuple(self._ev2d)  # row views: _reset_envs writes into them
        self._reason = np.zeros(n, dtype=np.int64)
        self._done_idx = np.zeros(n, dtype=np.int64)
        self._pending = np.zeros(0, dtype=np.int64)  # lanes to reset at the next step
        self._codes = np.array(self._reason_codes, dtype=np.int64)
        self._mode = 0 if self.task == "pullup" else _MODES[cfg.cruise_stop]

        self._per_lane = self.truth_model.batch_size is not None
        self._truth_rows = _param_rows(self.truth_model, n if self._per_lane else 1)
        self._nominal_row = _param_rows(self.nominal_model, 1)[0].copy()
        self._cf = np.array(
            [
                self._dt,
                self._v_max,
                self._h_lo,
                self._h_hi,
                cfg.floor_altitude_m,
                cfg.skip_altitude_m,
                cfg.cruise_altitude_tol_m,
                cfg.cruise_fpa_tol_rad,
                cfg.cruise_overshoot_m,
                cfg.max_time_s - 1e-9,
                cfg.reward_scale_mps,
                cfg.failure_penalty_mps,
                cfg.cruise_miss_penalty_mps,
                cfg.cruise_penalty_mps_per_km,
                _OVERSHOOT_FPA_WEIGHT_M,
                HANDOFF_DISTANCE_CAP,
            ]
        )
        self._obs_constants = np.array(
            [
                ALTITUDE_REF_M,
                ALTITUDE_SCALE_M,
                VELOCITY_REF_MPS,
                VELOCITY_SCALE_MPS,
                FPA_SCALE_RAD,
                TIME_SCALE_S,
            ],
            dtype=float,
        )
        self._obs_lo = OBS_LOW.astype(np.float32)
        self._obs_hi = OBS_HIGH.astype(np.float32)
        self._empty_f = np.zeros(0)
        # Output buffers (see _buffers).  _free_count: the reference count of a pooled array
        # that nothing outside the pool references, as _free_refs sees it (measured, not
        # assumed: it depends on the interpreter).
        self._pools: dict[str, list[tuple[np.ndarray, ...]]] = {"step": [], "final": []}
        self._reuse_buffers = True
        probe: list[tuple[np.ndarray, ...]] = [(np.empty(1),)]
        self._free_count = max(_free_refs(probe[0]))
        self._final_info_compiled = False
        self._residual_keys = kernel.RESIDUALS[self._mode]
        self._boundary_names = np.array((*HANDOFF_BOUNDARIES, None), dtype=object)
        self._reason_names = np.array(REASONS, dtype=object)
        # Autoreset draws skip validate_entry when the whole envelope passes it (each draw
        # lies in the envelope's box); otherwise they take the validating path.
        env = cfg.entry_envelope
        w = env.fpa_halfwidth_rad
        lo_g = min(env.fpa_at_low_rad, env.fpa_at_high_rad) - w
        hi_g = max(env.fpa_at_low_rad, env.fpa_at_high_rad) + w
        try:
            for h, v, g in itertools.product(env.altitude_m, env.velocity_mps, (lo_g, hi_g)):
                hf = h if cfg.exit_altitude_m is None else cfg.exit_altitude_m
                validate_entry(cfg, float(h), float(v), float(g), float(hf))
        except ValueError:
            self._draws_valid = False
        else:
            self._draws_valid = True

    def _buffers(self, kind: str, make: Any) -> tuple[np.ndarray, ...]:
        """Output arrays for this step: a pooled set none of whose arrays is referenced
        outside the pool any more (the caller dropped them and every view of them), else a
        fresh set from ``make()`` (kept in the pool while it has room).  So an array handed
        out is never written again while anything can still see it; only dropped arrays are
        recycled (this saves the page faults of fresh multi-MB arrays at large N)."""
        pool = self._pools[kind]
        if self._reuse_buffers:
            free = self._free_count
            for bufs in pool:
                if max(_free_refs(bufs)) <= free:
                    return bufs
        bufs = make()
        if self._reuse_buffers and len(pool) < _POOL_SIZE:
            pool.append(bufs)
        return bufs

    def _draw_entries(self, n: int) -> tuple[np.ndarray, ...]:
        """Entries (h, V, gamma, h_f) of ``n`` autoresets: ``_entry_from_options(cfg, None,
        ...)``'s draws, without re-validating draws from an envelope inside the valid box."""
        cfg = self.config
        if not self._draws_valid:
            return _entry_from_options(cfg, None, self.np_random, n)
        h, v, g = cfg.entry_envelope.sample(self.np_random, n)
        if cfg.task != "pullup":
            hf = np.full(n, np.nan)
        elif cfg.exit_altitude_m is None:
            hf = h
        else:
            hf = np.full(n, float(cfg.exit_altitude_m))
        return (np.asarray(h, dtype=float), np.asarray(v, dtype=float), g, hf)

    def _target_altitude(self, v: np.ndarray, mask: np.ndarray, iterations: int) -> None:
        if self.task == "pullup":
            self._target = self._exit_altitude.copy()
            return
        h = cruise_altitude_m(v[mask], self.nominal_model, np, self._target[mask], iterations)
        self._target[mask] = np.where(np.isfinite(h), h, self.config.floor_altitude_m)

    def _reset_envs(self, mask: np.ndarray, options: dict[str, Any] | None) -> None:
        n = int(mask.sum())
        h, v, g, hf = _entry_from_options(self.config, options, self.np_random, n)
        for comp, val in zip(self._state, (np.zeros(n), v, g, h), strict=True):
            comp[mask] = val
        self._time_s[mask] = 0.0
        self._entry_velocity[mask] = v
        self._exit_altitude[mask] = hf
        self._max_abs_eta[mask] = 0.0
        self._steps[mask] = 0
        self._target[mask] = 70e3
        self._target_altitude(self._state[1], mask, 8)
        idx = np.flatnonzero(mask)
        fresh = event_values(
            tuple(x[idx] for x in self._state),
            self.config,
            self._exit_altitude[idx],
            self.truth_model.take(idx),
        )
        for arr, val in zip(self._events, fresh, strict=True):
            arr[idx] = val

    def _obs(self) -> np.ndarray:
        _, v, g, h = self._state
        return encode_observation(h, v, g, self._target, self._time_s)

    def _step_info(self, eta: np.ndarray) -> dict[str, Any]:
        rng, v, g, h = self._state
        info = {
            "altitude_m": h.copy(),
            "velocity_mps": v.copy(),
            "fpa_rad": g.copy(),
            "range_m": rng.copy(),
            "time_s": self._time_s.copy(),
            "eta": eta.copy(),
        }
        ones = np.ones(self.num_envs, dtype=bool)
        info.update({f"_{k}": ones for k in list(info)})
        return info

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        self._reset_envs(np.ones(self.num_envs, dtype=bool), options)
        self._autoreset[:] = False
        if self.backend == "numba":
            self._pending = np.zeros(0, dtype=np.int64)
        info = self._step_info(np.zeros(self.num_envs))
        return self._obs(), info

    def step(self, actions: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict]:
        a = _check_actions(actions, self.num_envs)
        if self.backend == "numba":
            return self._step_numba(a)
        return step_numpy(self, a)

    def _step_numba(
        self, a: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict]:
        """The compiled step (:func:`aeroassist_env.kernel.step`); Python only draws the
        autoreset entries and builds ``info``."""
        n, cfg = self.num_envs, self.config
        pend = self._pending
        if pend.size:
            h, v, g, hf = self._draw_entries(pend.size)
        else:
            h = v = g = hf = self._empty_f
        obs, reward, terminated, truncated, per_step = self._buffers(
            "step",
            lambda: (
                np.empty((n, 5), dtype=np.float32),
                np.empty(n),
                np.empty(n, dtype=bool),
                np.empty(n, dtype=bool),
                np.empty((6, n)),
            ),
        )
        rng, vel, fpa, alt = self._state
        threads = self.num_threads
        if threads > 1:
            import numba

            before = numba.get_num_threads()
            numba.set_num_threads(threads)
        try:
            ndone = self._kernel_step(
                a,
                pend,
                h,
                v,
                g,
                hf,
                rng,
                vel,
                fpa,
                alt,
                self._time_s,
                self._entry_velocity,
                self._exit_altitude,
                self._target,
                self._max_abs_eta,
                self._steps,
                self._autoreset,
                self._ev2d,
                self._truth_rows,
                self._per_lane,
                self._nominal_row,
                self._cf,
                self._mode,
                cfg.rk4_substeps,
                _TARGET_ITERATIONS,
                -1 if self.max_episode_steps is None else int(self.max_episode_steps),
                self._codes,
                self._obs_constants,
                self._obs_lo,
                self._obs_hi,
                obs,
                reward,
                terminated,
                truncated,
                self._reason,
                per_step,
                self._done_idx,
            )
        finally:
            if threads > 1:
                numba.set_num_threads(before)
        ones = np.ones(n, dtype=bool)
        info = {
            "altitude_m": per_step[0],
            "velocity_mps": per_step[1],
            "fpa_rad": per_step[2],
            "range_m": per_step[3],
            "time_s": per_step[4],
            "eta": per_step[5],
            "_altitude_m": ones,
            "_velocity_mps": ones,
            "_fpa_rad": ones,
            "_range_m": ones,
            "_time_s": ones,
            "_eta": ones,
        }
        if ndone:
            self._pending = self._done_idx[:ndone].copy()
            self._final_info_numba(info, terminated | truncated, per_step[5], reward)
        else:
            self._pending = self._done_idx[:0].copy()
            if not self._final_info_compiled:  # compile it now, not at the first episode end
                self._final_info_numba({}, terminated, per_step[5], reward)
        self._final_info_compiled = True
        return obs, reward, terminated, truncated, info

    def _final_info_numba(
        self, info: dict[str, Any], done: np.ndarray, eta: np.ndarray, reward: np.ndarray
    ) -> None:
        """:meth:`_add_final_info` for the compiled step (:func:`kernel.final_info`: the
        terminal scoring of the ended lanes, compiled); subtracts the penalties from
        ``reward``."""
        n, idx = self.num_envs, self._pending
        keys = self._residual_keys
        out, success, boundary = self._buffers(
            "final",
            lambda: (
                np.empty((4 + len(keys), n)),
                np.empty(n, dtype=bool),
                np.empty(n, dtype=np.int8),
            ),
        )
        _, vel, fpa, alt = self._state
        self._kernel.final_info(
            idx,
            idx.size,
            vel,
            fpa,
            alt,
            self._time_s,
            self._entry_velocity,
            self._exit_altitude,
            self._max_abs_eta,
            eta,
            self._reason,
            self._truth_rows,
            self._per_lane,
            self._cf,
            self._mode,
            out,
            success,
            boundary,
            reward,
        )
        reason = np.empty(n, dtype=object)  # None-filled
        reason[idx] = self._reason_names[self._reason[idx]]
        info["velocity_loss_mps"] = out[0]
        info["maneuver_time_s"] = out[1]
        info["success"] = success
        info["reason"] = reason
        info["penalty_mps"] = out[2]
        info["max_abs_eta"] = out[3]
        residuals: dict[str, Any] = {k: out[4 + j] for j, k in enumerate(keys)}
        if self._handoff:
            names = np.empty(n, dtype=object)  # None-filled: the lanes that did not end
            names[idx] = self._boundary_names[boundary[idx]]
            residuals["handoff_boundary"] = names
        residuals.update({f"_{k}": done.copy() for k in residuals})
        info["residuals"] = residuals
        for key in ("velocity_loss_mps", "maneuver_time_s", "success", "reason", "penalty_mps"):
            info[f"_{key}"] = done.copy()
        info["_max_abs_eta"] = done.copy()
        info["_residuals"] = done.copy()

    def _add_final_info(
        self, info: dict[str, Any], done: np.ndarray, eta: np.ndarray, reason: np.ndarray
    ) -> np.ndarray:
        """The end-of-episode keys of the numpy step (:func:`vector_step_numpy.add_final_info`)."""
        return add_final_info(self, info, done, eta, reason)


class AeroassistPullUpVectorEnv(AeroassistVectorEnv):
    """Vector twin of :class:`~aeroassist_env.env.AeroassistPullUpEnv`
    (``gym.make_vec(..., "vector_entry_point")``)."""

    def __init__(self, num_envs: int = 1, render_mode: str | None = None, **kwargs: Any) -> None:
        super().__init__(num_envs, "pullup", render_mode=render_mode, **kwargs)


class AeroassistCruiseVectorEnv(AeroassistVectorEnv):
    """Vector twin of :class:`~aeroassist_env.env.AeroassistCruiseEnv`
    (``gym.make_vec(..., "vector_entry_point")``)."""

    def __init__(self, num_envs: int = 1, render_mode: str | None = None, **kwargs: Any) -> None:
        super().__init__(num_envs, "cruise", render_mode=render_mode, **kwargs)

"""The exact solve: :func:`solve_exact` (the eqs. 4-7 problem) and its multi-start.

:func:`solve_exact` validates the entry, resolves the cruise tolerances (by default the env
task's, ``CRUISE_TOL_MARGIN_M`` / ``CRUISE_FPA_MARGIN`` inside them), takes the cached NLP of
:mod:`controllers.exact.problem` and solves it from the initial guess(es) of
:mod:`controllers.exact.guesses`:

* single start (pull-up (7a); cruise with an explicit guess, ``"zero-order"`` or
  ``"simple"``): one solve; when a generated start fails, the fallback guesses in turn (cruise:
  the altitude-hold law at other periods);
* cruise (7b-c)/(22a-b) with ``warm_start="auto"``: every start of :func:`cruise_starts`,
  keeping the best converged one (:func:`_solve_multistart`); the tolerance band makes the
  cruise problem multi-modal.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import replace

from aeroassist_env.params import Model
from aeroassist_env.tasks import TASKS, EnvConfig, validate_entry
from controllers.exact.guesses import (
    Guess,
    _fallback_guesses,
    cruise_starts,
    simple_guess,
    zero_order_guess,
)
from controllers.exact.problem import (
    CRUISE_FPA_MARGIN,
    CRUISE_TOL_MARGIN_M,
    DEFAULT_INTERVALS,
    SolverOptions,
    _Transcription,
    _transcription,
)
from controllers.exact.result import ExactSolution, _no_guess


def solve_exact(
    task: str,
    entry_altitude_m: float,
    entry_velocity_mps: float,
    entry_fpa_rad: float,
    exit_altitude_m: float | None = None,
    model: Model | None = None,
    config: EnvConfig | None = None,
    warm_start: Guess | ExactSolution | str | None = "auto",
    n_intervals: int = DEFAULT_INTERVALS,
    options: SolverOptions | None = None,
) -> ExactSolution:
    """Minimum-velocity-loss trajectory (eqs. 4-7 problem) by Hermite-Simpson collocation + IPOPT.

    Parameters
    ----------
    task : {"pullup", "cruise"}
    entry_altitude_m, entry_velocity_mps, entry_fpa_rad : float
        Entry state (h_i, V_i, gamma_i).
    exit_altitude_m : float or None
        Pull-up exit altitude h_f (None: the config's, else h_i, the paper's choice).  Ignored
        for cruise.
    model : Model or None
        The model optimized (None: ``config.nominal``, else the default Model()).
    config : EnvConfig or None
        Supplies the altitude floor and skip-out bounds (None: defaults).
    warm_start : Guess, ExactSolution, "auto", "zero-order", "simple" or None
        Initial guess: a trajectory, a previous solution, ``"auto"`` (pull-up: the zero-order
        closed loop, else :func:`simple_guess`; cruise: the best of every start of
        :func:`cruise_starts`, the band makes it multi-modal), ``"zero-order"`` (one start
        from the zero-order law, else :func:`simple_guess`: the cheap single-start solve),
        ``"simple"`` or None (same as "simple").
    n_intervals : int
        Number of collocation intervals (default from the mesh study).
    options : SolverOptions or None

    Returns
    -------
    ExactSolution
        Always returns (never raises for an infeasible problem): check ``success``/``message``.

    Raises
    ------
    ValueError
        Invalid task, entry state, exit altitude or n_intervals.
    """
    if task not in TASKS:
        raise ValueError(f"task must be one of {TASKS}, got {task!r}")
    if not (isinstance(n_intervals, int) and 4 <= n_intervals <= 2000):
        raise ValueError(f"n_intervals must be an integer in [4, 2000], got {n_intervals!r}")
    cfg = config if config is not None else EnvConfig(task=task, nominal=model or Model())
    if cfg.task != task:
        cfg = replace(cfg, task=task)
    model = model if model is not None else cfg.nominal
    opts = options if options is not None else SolverOptions()
    if exit_altitude_m is None:
        exit_altitude_m = (
            cfg.exit_altitude_m if cfg.exit_altitude_m is not None else entry_altitude_m
        )
    hf = float(exit_altitude_m) if task == "pullup" else math.nan
    validate_entry(cfg, entry_altitude_m, entry_velocity_mps, entry_fpa_rad, hf)
    entry = (float(entry_altitude_m), float(entry_velocity_mps), float(entry_fpa_rad))
    c0 = time.perf_counter()
    tol_m = opts.cruise_altitude_tol_m
    if tol_m is None:  # the env task's tolerance, 5 m inside it (see SolverOptions)
        tol_m = max(cfg.cruise_altitude_tol_m - CRUISE_TOL_MARGIN_M, 0.0)
    tol_g = opts.cruise_fpa_tol_rad
    if tol_g is None:
        handoff = cfg.cruise_stop == "handoff"
        tol_g = cfg.cruise_fpa_tol_rad * (1.0 - CRUISE_FPA_MARGIN) if handoff else 0.0

    def nlp(o: SolverOptions) -> _Transcription:  # built on first use, then cached
        floor, skip = float(cfg.floor_altitude_m), float(cfg.skip_altitude_m)
        return _transcription(task, model, n_intervals, floor, skip, o)

    if task == "cruise" and warm_start == "auto":
        capped = nlp(replace(opts, max_iter=min(opts.max_iter, MULTISTART_MAX_ITER)))
        starts = cruise_starts(entry, model, cfg)
        return _solve_multistart(capped, lambda: nlp(opts), entry, hf, starts, tol_m, tol_g, c0)
    tr = nlp(opts)
    if isinstance(warm_start, ExactSolution):
        guess = Guess.from_solution(warm_start) if warm_start.t_s.size else None
    elif isinstance(warm_start, Guess):
        guess = warm_start
    elif warm_start in ("auto", "zero-order"):
        guess = zero_order_guess(task, entry, hf, model, cfg) or simple_guess(
            task, entry, hf, model, cfg
        )
    elif warm_start in ("simple", None):
        guess = simple_guess(task, entry, hf, model, cfg)
    else:
        allowed = "a Guess, an ExactSolution, 'auto', 'zero-order', 'simple' or None"
        raise ValueError(f"warm_start must be {allowed}, got {warm_start!r}")
    if guess is None:
        return _no_guess(task, entry, hf, time.perf_counter() - c0)
    sol = tr.solve(entry, hf, guess, tol_m, tol_g)
    if not sol.success and (warm_start in ("auto", "zero-order", "simple", None)):
        spent = sol.solve_time_s
        for extra in _fallback_guesses(task, entry, hf, model, cfg):
            retry = tr.solve(entry, hf, extra, tol_m, tol_g)
            spent += retry.solve_time_s
            if retry.success:
                return replace(
                    retry, solve_time_s=spent, message=retry.message + " (fallback guess)"
                )
    return sol


# Iteration cap of each multi-start solve.  Measured on 21 grid and random cruise entries:
# every winning start converged in <= 47 IPOPT iterations (most in 7-20), while the starts that
# fail take 50-300 iterations and ~80 % of the time.  Starts that hit the cap are re-run with
# the full ``max_iter`` only when no start converged.
MULTISTART_MAX_ITER = 100


def _solve_multistart(
    tr: _Transcription,
    full: Callable[[], _Transcription],
    entry: tuple,
    hf: float,
    guesses: list[Guess],
    tol_m: float,
    tol_g: float,
    c0: float,
) -> ExactSolution:
    """Solve from every start (``tr``: iteration-capped NLP; ``full``: builds the uncapped one)
    and keep the best converged one (the cruise band makes the problem multi-modal: the set is
    met after the climb-back on some entries, on the way up from the bottom of the dive on others).
    ``starts`` records every start's outcome."""
    if not guesses:
        return _no_guess(tr.task, entry, hf, time.perf_counter() - c0)
    sols = [tr.solve(entry, hf, g, tol_m, tol_g) for g in guesses]
    if not any(s.success for s in sols):  # no start converged under the cap: full effort
        uncapped = full()
        sols += [uncapped.solve(entry, hf, g, tol_m, tol_g) for g in guesses]
    spent = sum(s.solve_time_s for s in sols)
    starts = tuple((s.guess_source, bool(s.success), float(s.velocity_loss_mps)) for s in sols)
    ok = [s for s in sols if s.success]
    best = min(ok, key=lambda s: s.velocity_loss_mps) if ok else sols[0]
    note = f" (best of {len(sols)} starts: {best.guess_source}; {len(ok)} converged)"
    return replace(best, solve_time_s=spent, message=best.message + note, starts=starts)

"""Initial guesses of the exact NLP: flown trajectories that (nearly) meet the terminal set.

IPOPT on the eqs. 4-7 problem converges reliably from a trajectory that already reaches the
terminal conditions, so every guess is a flight of the dynamics
(:func:`aeroassist_env.dynamics.rk4_step`, or the env for the paper's laws), resampled onto the
mesh by :meth:`controllers.exact.problem._Transcription.solve`:

* pull-up (7a): the zero-order law's closed loop (:func:`zero_order_guess`, the default), else
  the first constant eta that climbs through h_f (:func:`simple_guess`);
* cruise (7b-c)/(22a-b): the guess must reach the cruise altitude h_c(V) of (22b) with
  gamma ~ 0 (22a) after the bottom of the dive.  Candidates: the zero- and first-order laws
  when their episode succeeds (:func:`law_guess`), constant-eta flights cut at the point
  nearest the hand-off set (:func:`constant_eta_cruise_guess`, ``CRUISE_CONSTANT_ETAS``), and
  a critically damped altitude-hold (PD) law on h - h_c(V) inverted for eta through
  :func:`~aeroassist_env.dynamics.eom` (:func:`_cruise_pd_guess`: period 150 s, then 100 s and
  60 s as :func:`_fallback_guesses`).  :func:`cruise_starts` is the multi-start set;
* receding horizon: the remainder of the previous solution (:meth:`Guess.from_solution`).

The laws (``controllers.zero_order``, ``controllers.first_order``), gymnasium and the rollout
are imported inside :func:`law_guess`, when it runs.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING

import numpy as np

from aeroassist_env.cruise_altitude import cruise_altitude_m
from aeroassist_env.dynamics import eom, rk4_step
from aeroassist_env.params import Model
from aeroassist_env.tasks import EnvConfig

if TYPE_CHECKING:
    from controllers.exact.result import ExactSolution


@dataclass(frozen=True)
class Guess:
    """A trajectory to start the NLP from: samples t [s], V, gamma, h, eta."""

    t_s: np.ndarray
    velocity_mps: np.ndarray
    fpa_rad: np.ndarray
    altitude_m: np.ndarray
    eta: np.ndarray
    source: str = "guess"

    @classmethod
    def from_solution(cls, sol: ExactSolution, t0_s: float = 0.0) -> Guess:
        """The part of ``sol`` after ``t0_s``, time re-based to 0 (receding-horizon warm start)."""
        t = np.concatenate([sol.t_s, sol.t_mid_s])
        order = np.argsort(t)
        t = t[order]
        st = np.concatenate([sol.states, sol.states_mid])[order]
        eta = np.concatenate([sol.eta, sol.eta_mid])[order]
        keep = t >= t0_s
        if keep.sum() < 3:
            keep[-3:] = True
        return cls(
            t[keep] - t[keep][0], st[keep, 0], st[keep, 1], st[keep, 2], eta[keep], "previous"
        )


def _simulate_constant(
    task: str, state: tuple, eta: float, model: Model, cfg: EnvConfig, hf: float, dt: float = 1.0
) -> tuple[str, list]:
    """Fly constant eta until the task event, a failure, or the time limit (RK4, math floats)."""
    rows = [(0.0, state[1], state[2], state[3], eta)]
    t = 0.0
    while t < cfg.max_time_s:
        new = rk4_step(state, eta, dt, model, math)
        t += dt
        rows.append((t, new[1], new[2], new[3], eta))
        if new[3] < cfg.floor_altitude_m:
            return "crash", rows
        if new[3] > cfg.skip_altitude_m:
            return "skip-out", rows
        if task == "pullup" and state[3] < hf <= new[3]:
            return "exit", rows
        if task == "cruise" and state[2] < 0.0 <= new[2]:
            return "cruise", rows
        state = new
    return "timeout", rows


def simple_guess(
    task: str,
    entry: tuple[float, float, float],
    exit_altitude_m: float,
    model: Model,
    cfg: EnvConfig,
) -> Guess | None:
    """Constant-eta trajectory used when no zero-order law is available.

    Pull-up: the first eta of a short list that exits through h_f.  Cruise: eta found by
    bisection so that the first upward gamma = 0 crossing (the bottom of the dive) lies at the
    cruise altitude implied by the speed there (the cruise NLP needs a guess that already
    reaches the cruise altitude).  Returns None when nothing flyable is found.
    """
    h, v, g = entry
    state = (0.0, v, g, h)

    def pack(rows: list, source: str) -> Guess:
        a = np.array(rows)
        return Guess(a[:, 0], a[:, 1], a[:, 2], a[:, 3], a[:, 4], source)

    if task == "pullup":
        for eta in (1.0, 1.5, 0.7, 2.0, 3.0, 0.4):
            reason, rows = _simulate_constant(task, state, eta, model, cfg, exit_altitude_m)
            if reason == "exit" and len(rows) >= 3:
                return pack(rows, f"constant eta={eta:g}")
        return None

    return _cruise_pd_guess(state, model, cfg)


def _fallback_guesses(
    task: str, entry: tuple, hf: float, model: Model, cfg: EnvConfig
) -> list[Guess]:
    """Further guesses tried when the first one does not converge (cruise: other PD periods)."""
    if task != "cruise":
        return []
    state = (0.0, entry[1], entry[2], entry[0])
    out = [_cruise_pd_guess(state, model, cfg, period) for period in (100.0, 60.0)]
    return [g for g in out if g is not None]


def _cruise_pd_guess(
    state: tuple, model: Model, cfg: EnvConfig, period_s: float = 150.0
) -> Guess | None:
    """Cruise guess that reaches the cruise altitude: a critically damped altitude-hold law
    d gamma/dt = -(w^2 (h - h_c(V)) + 2 w V gamma) / V, inverted for eta through :func:`eom`
    (lift per unit eta = gdot(eta=1) - gdot(eta=0)), flown until the state is closest to
    (h_c(V), gamma = 0) after the bottom of the dive."""
    w = 2.0 * math.pi / period_s
    eta_max = model.vehicle.eta_max
    rows = []
    t, dt, hc = 0.0, 1.0, 70e3
    while t <= min(cfg.max_time_s, 600.0):
        _, v, g, h = state
        hc = cruise_altitude_m(v, model, math, guess_m=hc)
        if not math.isfinite(hc):
            return None
        g0 = eom(state, 0.0, model, math)[2]
        lift = eom(state, 1.0, model, math)[2] - g0
        gdot_cmd = -(w * w * (h - hc) + 2.0 * w * v * math.sin(g)) / v
        eta = max(-eta_max, min(eta_max, (gdot_cmd - g0) / lift))
        rows.append((t, v, g, h, eta, hc))
        state = rk4_step(state, eta, dt, model, math)
        t += dt
        if state[3] < cfg.floor_altitude_m or state[3] > cfg.skip_altitude_m:
            return None
    a = np.array(rows)
    bottom = int(np.argmin(a[:, 3]))
    merit = ((a[:, 3] - a[:, 5]) / 300.0) ** 2 + (a[:, 2] / 0.002) ** 2
    merit[: bottom + 1] = np.inf
    end = int(np.argmin(merit))
    if end < 3:
        return None
    a = a[: end + 1]
    return Guess(a[:, 0], a[:, 1], a[:, 2], a[:, 3], a[:, 4], "altitude-hold")


def law_guess(
    law: str,
    task: str,
    entry: tuple[float, float, float],
    exit_altitude_m: float,
    model: Model,
    cfg: EnvConfig,
) -> Guess | None:
    """Closed-loop trajectory of the paper's ``law`` (``"zero"`` or ``"first"``) in the env on
    ``model``, or None when its episode does not meet the task (a cruise miss, a crash).

    Exceptions from the law propagate: a broken law must fail loudly, not silently change the
    optimizer's starting point.
    """
    import gymnasium as gym

    from aeroassist_env.registration import ENV_ID
    from aeroassist_env.rollout import run_episode
    from controllers import first_order, zero_order

    module = {"zero": zero_order, "first": first_order}[law]
    env_cfg = replace(
        cfg,
        task=task,
        truth=None,
        nominal=model,
        exit_altitude_m=exit_altitude_m if task == "pullup" else None,
    )
    env = gym.make(ENV_ID[task], config=env_cfg)
    try:
        policy = module.make_policy(task, env)
        options = {
            "entry_altitude_m": entry[0],
            "entry_velocity_mps": entry[1],
            "entry_fpa_rad": entry[2],
        }
        ep = run_episode(policy, task, options, env=env)
    finally:
        env.close()
    if ep.final.get("reason") not in ("exit", "cruise") or len(ep.time_s) < 3:
        return None
    if task == "cruise" and not ep.final.get("success", False):
        return None  # ended away from the cruise altitude: the NLP needs a guess that reaches it
    source = {"zero": "zero-order", "first": "first-order"}[law]
    return Guess(ep.time_s, ep.velocity_mps, ep.fpa_rad, ep.altitude_m, ep.eta, source)


def zero_order_guess(
    task: str,
    entry: tuple[float, float, float],
    exit_altitude_m: float,
    model: Model,
    cfg: EnvConfig,
) -> Guess | None:
    """:func:`law_guess` of the zero-order law (the default warm start)."""
    return law_guess("zero", task, entry, exit_altitude_m, model, cfg)


# eta = 2 was tried too: it failed to converge on 12 of 21 sample entries and never found a
# better optimum than the others.
CRUISE_CONSTANT_ETAS = (0.5, 1.0)


def constant_eta_cruise_guess(
    entry: tuple[float, float, float], eta: float, model: Model, cfg: EnvConfig
) -> Guess | None:
    """Constant-eta cruise start: fly eta from the entry (until the top of the climb after the
    dive, a crash or a skip-out) and keep the trajectory up to the point nearest the hand-off
    set (in |err|/300 m, |gamma|/2e-3 rad) after the bottom of the dive; None if it never
    climbs back."""
    h, v, g = entry
    state = (0.0, v, g, h)
    rows = []
    hc = 70e3
    for k in range(int(min(cfg.max_time_s, 600.0)) + 1):
        _, vk, gk, hk = state
        hc = cruise_altitude_m(vk, model, math, guess_m=hc)
        if not math.isfinite(hc):
            return None
        rows.append((float(k), vk, gk, hk, eta, hc))
        new = rk4_step(state, eta, 1.0, model, math)
        if not cfg.floor_altitude_m < new[3] < cfg.skip_altitude_m or (gk > 0.0 >= new[2]):
            break
        state = new
    a = np.array(rows)
    bottom = int(np.argmin(a[:, 3]))
    merit = ((a[:, 3] - a[:, 5]) / 300.0) ** 2 + (a[:, 2] / 0.002) ** 2
    merit[: bottom + 1] = np.inf
    end = int(np.argmin(merit))
    if end < 3 or not np.isfinite(merit[end]):
        return None
    a = a[: end + 1]
    return Guess(a[:, 0], a[:, 1], a[:, 2], a[:, 3], a[:, 4], f"constant eta={eta:g}")


def cruise_starts(entry: tuple[float, float, float], model: Model, cfg: EnvConfig) -> list[Guess]:
    """The multi-start set of the cruise NLP: the zero- and first-order laws (when they meet
    the task from this entry), constant-eta flights and the altitude-hold guess."""
    starts = [law_guess(law, "cruise", entry, math.nan, model, cfg) for law in ("zero", "first")]
    starts += [constant_eta_cruise_guess(entry, eta, model, cfg) for eta in CRUISE_CONSTANT_ETAS]
    starts.append(_cruise_pd_guess((0.0, entry[1], entry[2], entry[0]), model, cfg))
    return [g for g in starts if g is not None]

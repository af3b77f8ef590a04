"""Reproduce the paper's Tables 1 and 2 with the zero- and first-order laws (``python -m
eval.reproduce``), beside the paper's numbers, with the sensitivity to the unstated
atmosphere constants rho_s and 1/beta.

Closed-loop runs use the env (:func:`aeroassist_env.rollout.run_episode`): full equations (1),
RK4 with the control held over 1 s, terminal events located inside the step.  The nominal model
(what the laws believe) and the truth are the same exponential atmosphere here.

Table 2 ("guidance to an optimal cruise altitude"): the paper does not say when its cruise
runs stopped (``NOTES.md`` item 7).  :func:`run_table2` flies the env's cruise task under a
stopping rule: ``"handoff"`` (the default, ``AeroassistCruise-v1``: the first entry into the
hand-off set |h - h_cr(V)| <= 500 m, |gamma| <= 2e-3 rad), ``"first-upward"`` (the first
upward gamma = 0 crossing, scored there) or ``"apex"`` (v0).  :func:`cruise_stopping_rules`
flies on past the events (same RK4 step from :mod:`aeroassist_env.dynamics`, same observation
encoding) and reports the loss and the residuals at other plausible stopping rules.
"""

from __future__ import annotations

import argparse
import math
from typing import Any

import numpy as np

from aeroassist_env.cases import Case, paper_cases
from aeroassist_env.cruise_altitude import cruise_altitude_m
from aeroassist_env.dynamics import rk4_step
from aeroassist_env.observation import encode_observation
from aeroassist_env.params import ExponentialAtmosphere, Model
from aeroassist_env.rollout import run_episode
from aeroassist_env.tasks import CRUISE_V0_KWARGS
from controllers.zero_order import SWITCH_K

__all__ = [
    "PAPER_TABLE1",
    "PAPER_TABLE2",
    "TABLE1_CASES",
    "TABLE2_CASES",
    "make_law",
    "run_table1",
    "run_table2",
    "cruise_stopping_rules",
    "main",
]


def _km(case: Case) -> int:
    return round(case.entry_altitude_m / 1e3)


def _entry(case: Case) -> tuple[float, float, float]:
    return (case.entry_altitude_m, case.entry_velocity_mps, case.entry_fpa_rad)


# Views of aeroassist_env.cases (the one definition), keyed by entry altitude [km].
# Paper: {law: (velocity loss m/s, maneuver time s)} and {law: velocity loss m/s}.
PAPER_TABLE1 = {
    _km(c): {k: (v["velocity_loss_mps"], v["maneuver_time_s"]) for k, v in c.paper.items()}
    for c in paper_cases("pullup")
}
PAPER_TABLE2 = {
    _km(c): {k: v["velocity_loss_mps"] for k, v in c.paper.items()} for c in paper_cases("cruise")
}
TABLE1_CASES = {_km(c): _entry(c) for c in paper_cases("pullup")}
TABLE2_CASES = {_km(c): _entry(c) for c in paper_cases("cruise")}
LAWS = ("zero", "first")


def nominal_model(surface_density_kgpm3: float = 1.225, scale_height_m: float = 7000.0) -> Model:
    """The paper's vehicle and planet with an exponential atmosphere (rho_s, 1/beta)."""
    return Model(atmosphere=ExponentialAtmosphere(surface_density_kgpm3, scale_height_m))


def make_law(law: str, task: str, model: Model, **kwargs: Any) -> Any:
    """The zero- ("zero") or first-order ("first") law for ``task`` on the nominal ``model``."""
    if law == "zero":
        from controllers.zero_order import make_policy
    elif law == "first":
        from controllers.first_order import make_policy
    else:
        raise ValueError(f"law must be 'zero' or 'first', got {law!r}")
    return make_policy(task, None, nominal=model, **kwargs)


def _options(case: tuple[float, float, float]) -> dict[str, float]:
    h, v, g = case
    return {"entry_altitude_m": h, "entry_velocity_mps": v, "entry_fpa_rad": g}


def run_table1(model: Model | None = None, laws: tuple[str, ...] = LAWS) -> dict:
    """{h_km: {law: {"loss": m/s, "time": s, "reason": str, "max_eta": float}}} for Table 1."""
    model = nominal_model() if model is None else model
    out: dict = {}
    for h_km, case in TABLE1_CASES.items():
        row = out.setdefault(h_km, {})
        for law in laws:
            ep = run_episode(
                make_law(law, "pullup", model), "pullup", _options(case), nominal=model
            )
            f = ep.final
            row[law] = {
                "loss": float(f["velocity_loss_mps"]),
                "time": float(f["maneuver_time_s"]),
                "reason": f["reason"],
                "max_eta": float(f["max_abs_eta"]),
            }
    return out


def run_table2(
    model: Model | None = None, laws: tuple[str, ...] = LAWS, cruise_stop: str = "handoff"
) -> dict:
    """Table 2 at the env's terminal event under ``cruise_stop`` ("handoff", the v1 default,
    | "first-upward" | "apex"); the env's other settings are its defaults."""
    model = nominal_model() if model is None else model
    out: dict = {}
    for h_km, case in TABLE2_CASES.items():
        row = out.setdefault(h_km, {})
        for law in laws:
            ep = run_episode(
                make_law(law, "cruise", model),
                "cruise",
                _options(case),
                nominal=model,
                **(
                    dict(CRUISE_V0_KWARGS)
                    if cruise_stop == "apex"
                    else {"cruise_stop": cruise_stop}
                ),
            )
            f = ep.final
            res = f["residuals"]
            row[law] = {
                "loss": float(f["velocity_loss_mps"]),
                "time": float(f["maneuver_time_s"]),
                "reason": f["reason"],
                "success": bool(f["success"]),
                "fpa_rad": float(res["fpa_rad"]),
                "altitude_error_m": float(res["cruise_altitude_error_m"]),
                "condition_residual": float(res["cruise_condition_residual"]),
                "final_eta": float(res["final_eta"]),
            }
    return out


def cruise_stopping_rules(
    law: str,
    case: tuple[float, float, float],
    model: Model | None = None,
    max_time_s: float = 600.0,
) -> dict[str, dict[str, float]]:
    """Fly the cruise law past the env's terminal event and evaluate other stopping rules.

    Rules (each the first time it holds, located by linear interpolation between 1 s steps):

    * ``gamma0_up``: first upward gamma = 0 crossing (the env's event; constraint 22a).
    * ``eta_minus1``: first time the commanded eta reaches -1 (the paper's eta_f = -1).
    * ``h_cruise_1km``: first time h > h_c(V) - 1 km (the env's success tolerance).
    * ``h_cruise``: first upward crossing of the exact cruise altitude h = h_c(V) (22b).
    * ``gamma0_down``: the next downward gamma = 0 crossing (end of the overshoot).
    * ``t_end``: the state at ``max_time_s`` (the settled asymptote, if any).

    Each entry: loss [m/s], time [s], altitude error h - h_c(V) [m], gamma [rad], eta.
    """
    model = nominal_model() if model is None else model
    pol = make_law(law, "cruise", model)
    h0, v0, g0 = case
    state = (0.0, v0, g0, h0)
    t, dt = 0.0, 1.0
    target = cruise_altitude_m(v0, model, math, 70e3, 8)
    hist = []
    pol.reset()
    start = True
    while t <= max_time_s:
        obs = encode_observation(state[3], state[1], state[2], target, t)
        action, _ = pol.predict(obs, episode_start=np.array([start]))
        start = False
        eta = float(action[0]) * pol.eta_max
        hist.append((t, state[1], state[2], state[3], target, eta))
        if state[3] < 40e3 or state[3] > 130e3:
            break
        state = rk4_step(state, eta, dt, model)
        t += dt
        target = cruise_altitude_m(state[1], model, math, target, 3)
    arr = np.array(hist)
    tt, vv, gg, hh, hc, ee = arr.T
    err = hh - hc

    def at(k: int, frac: float) -> dict[str, float]:
        def lerp(x: np.ndarray) -> float:
            return float(x[k] + frac * (x[k + 1] - x[k])) if k + 1 < len(x) else float(x[k])

        return {
            "loss": v0 - lerp(vv),
            "time": lerp(tt),
            "altitude_error_m": lerp(err),
            "gamma": lerp(gg),
            "eta": float(ee[k]),
        }

    def first_up(x: np.ndarray, after: int = 0) -> tuple[int, float] | None:
        for k in range(after, len(x) - 1):
            if x[k] < 0.0 <= x[k + 1]:
                return k, float(-x[k] / (x[k + 1] - x[k]))
        return None

    out: dict[str, dict[str, float]] = {}
    up = first_up(gg)
    if up is not None:
        out["gamma0_up"] = at(*up)
        down = first_up(-gg, up[0] + 1)
        if down is not None:
            out["gamma0_down"] = at(*down)
    m1 = first_up(-(ee + 1.0 - 1e-9), 1)
    if m1 is not None:
        out["eta_minus1"] = at(m1[0] + 1, 0.0)
    tol = first_up(err + 1000.0)
    if tol is not None:
        out["h_cruise_1km"] = at(*tol)
    hcr = first_up(err)
    if hcr is not None:
        out["h_cruise"] = at(*hcr)
    out["t_end"] = at(len(tt) - 1, 0.0)
    return out


def _pct(ours: float, paper: float) -> str:
    return f"{100.0 * (ours - paper) / paper:+.0f}%"


def format_table1(res: dict) -> str:
    lines = [
        "Table 1, pull-up (V_i = 8200 m/s, gamma_i = -0.02 rad, h_f = h_i)",
        "h_i km | law   | loss ours (paper) diff | time ours (paper) diff | max|eta|",
    ]
    for h_km, row in res.items():
        for law, r in row.items():
            pl, pt = PAPER_TABLE1[h_km][law]
            lines.append(
                f"{h_km:6d} | {law:5s} | {r['loss']:6.1f} ({pl:5.0f}) {_pct(r['loss'], pl):>5s}"
                f" | {r['time']:6.1f} ({pt:4.0f}) {_pct(r['time'], pt):>5s} | {r['max_eta']:.2f}"
            )
    return "\n".join(lines)


def format_table2(res: dict, cruise_stop: str = "handoff") -> str:
    rule = {
        "handoff": "first entry into the hand-off set (AeroassistCruise-v1)",
        "first-upward": "first upward gamma = 0 crossing",
        "apex": "the v0 'apex' rule",
    }[cruise_stop]
    lines = [
        f"Table 2, cruise (V_i = 9000 m/s), env terminal event = {rule}",
        "h_i km | law   | loss ours (paper) diff | time s | h - h_c(V) km | (22b) resid | eta_f",
    ]
    for h_km, row in res.items():
        for law, r in row.items():
            pl = PAPER_TABLE2[h_km][law]
            lines.append(
                f"{h_km:6d} | {law:5s} | {r['loss']:6.1f} ({pl:5.0f}) {_pct(r['loss'], pl):>5s}"
                f" | {r['time']:6.1f} | {r['altitude_error_m'] / 1e3:+13.2f} |"
                f" {r['condition_residual']:+11.3f} | {r['final_eta']:+.2f}"
            )
    return "\n".join(lines)


def format_rules(laws: tuple[str, ...] = LAWS, model: Model | None = None) -> str:
    lines = [
        "Table 2 under other stopping rules: loss m/s (paper) / time s / h - h_c(V) km / eta",
    ]
    for h_km, case in TABLE2_CASES.items():
        for law in laws:
            rules = cruise_stopping_rules(law, case, model)
            pl = PAPER_TABLE2[h_km][law]
            cells = [
                f"{name}: {r['loss']:.0f} ({pl:.0f}) / {r['time']:.0f} / "
                f"{r['altitude_error_m'] / 1e3:+.1f} / {r['eta']:+.2f}"
                for name, r in rules.items()
            ]
            lines.append(f"{h_km:3d} km {law:5s} | " + " | ".join(cells))
    return "\n".join(lines)


def format_sensitivity(
    rho_values: tuple[float, ...] = (1.2, 1.225, 1.25),
    scale_heights_m: tuple[float, ...] = (6800.0, 7000.0, 7200.0),
) -> str:
    lines = ["Sensitivity of the losses [m/s] to rho_s [kg/m^3] and 1/beta [km] (env events)"]
    head = "rho_s  1/beta | " + " ".join(f"T1 {h}km z/f  " for h in TABLE1_CASES)
    head += " | " + " ".join(f"T2 {h}km z/f " for h in TABLE2_CASES)
    lines.append(head)
    for rho in rho_values:
        for hs in scale_heights_m:
            if rho != 1.225 and hs != 7000.0:
                continue  # one-at-a-time
            m = nominal_model(rho, hs)
            t1 = run_table1(m)
            t2 = run_table2(m)
            c1 = " ".join(f"{t1[h]['zero']['loss']:5.1f}/{t1[h]['first']['loss']:5.1f}" for h in t1)
            c2 = " ".join(f"{t2[h]['zero']['loss']:5.0f}/{t2[h]['first']['loss']:4.0f}" for h in t2)
            lines.append(f"{rho:5.3f} {hs / 1e3:5.1f}  | {c1} | {c2}")
    return "\n".join(lines)


def quadrature_convergence(
    node_counts: tuple[int, ...] = (6, 8, 10, 12, 16, 20, 24, 32), reference: int = 96
) -> dict[str, dict[int, float]]:
    """Worst relative error of lambda_1 (36) vs a ``reference``-node rule over states met in
    closed loop on the paper cases (every 5th step of the zero-order runs), per node count."""
    from controllers import first_order as fo
    from controllers import zero_order as zo

    model = nominal_model()
    nd = zo.nondimensional(model)
    ref = fo.gauss_legendre_unit(reference)
    out: dict[str, dict[int, float]] = {}
    for task, cases in (("pullup", TABLE1_CASES), ("cruise", TABLE2_CASES)):
        states = []
        for case in cases.values():
            pol = make_law("zero", task, model)
            kw = {"cruise_stop": "first-upward"} if task == "cruise" else {}
            ep = run_episode(pol, task, _options(case), nominal=model, **kw)
            for j in range(0, len(ep.time_s) - 2, 5):
                u, g = nd.u(ep.velocity_mps[j]), ep.fpa_rad[j]
                d, df = nd.delta(ep.altitude_m[j]), nd.delta(case[0])
                if task == "pullup":
                    roots = zo.positive_real_roots(
                        zo.quartic_coefficients(np.array([g]), np.array([df - d]), nd.A2)
                    )[0]
                    roots = roots[np.isfinite(roots) & zo.pullup_exit_climbing(g, df - d, roots)]
                else:
                    c = zo.cubic_coefficients(np.array([u]), np.array([g]), np.array([d]), nd)
                    roots = zo.positive_real_roots(c)[0]
                    roots = roots[np.isfinite(roots)]
                if roots.size:
                    states.append((u, g, d, df, float(roots.min())))
        arr = [np.array(x) for x in zip(*states, strict=True)]
        u, g, d, df, zf = arr

        def lam(nodes: tuple, u=u, g=g, d=d, df=df, zf=zf, task=task) -> np.ndarray:
            if task == "pullup":
                r = fo.pullup_first_order(u, g, df - d, d, zf, nd, nodes)
            else:
                r = fo.cruise_first_order(u, g, d, zf, nd, nodes)
            return np.stack([r["lambda1_u"], r["lambda1_gamma"]])

        exact = lam(ref)
        scale = np.abs(exact).sum(axis=0)
        out[task] = {
            n: float((np.abs(lam(fo.gauss_legendre_unit(n)) - exact).max(axis=0) / scale).max())
            for n in node_counts
        }
    return out


def switch_report(h_km: int = 90) -> dict[str, float]:
    """Where the pull-up law switches from (17b) to (21) and the size of the jump there."""
    from controllers import zero_order as zo

    model = nominal_model()
    nd = zo.nondimensional(model)
    pol = make_law("zero", "pullup", model)
    ep = run_episode(pol, "pullup", _options(TABLE1_CASES[h_km]), nominal=model)
    pol.reset()
    df = nd.delta(TABLE1_CASES[h_km][0])
    for k in range(len(ep.time_s) - 1):
        obs = encode_observation(
            ep.altitude_m[k], ep.velocity_mps[k], ep.fpa_rad[k], TABLE1_CASES[h_km][0], ep.time_s[k]
        )
        pol.predict(obs, episode_start=np.array([k == 0]))
        zf, g = float(pol.tracker.zf[0]), float(ep.fpa_rad[k])
        dd = df - nd.delta(ep.altitude_m[k])
        if g > 0 and nd.A2 * zf < zo.SWITCH_K * g:
            e17 = zo.pullup_eta_17b(g, dd, zf, nd.A2)
            e21 = zo.pullup_eta_21(g, zf, nd.A2)
            return {
                "time_s": float(ep.time_s[k]),
                "time_to_go_s": float(ep.time_s[-1] - ep.time_s[k]),
                "eta_17b": e17,
                "eta_21": e21,
                "jump": e21 - e17,
            }
    return {}


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument(
        "--no-sensitivity", action="store_true", help="skip the rho_s, 1/beta sweep"
    )
    args = parser.parse_args(argv)
    print(format_table1(run_table1()))
    print()
    print(format_table2(run_table2()))
    print()
    print(format_table2(run_table2(cruise_stop="first-upward"), "first-upward"))
    apex = run_table2(cruise_stop="apex")
    print("Under v0's cruise_stop='apex': " + ", ".join(
        f"{h} km {law}: {r['reason']} at {r['time']:.0f} s, loss {r['loss']:.0f} m/s"
        for h, row in apex.items() for law, r in row.items()))  # fmt: skip
    print()
    print(format_rules())
    print()
    sw = switch_report()
    print(f"(17b) -> (21) switch at A2 z_f / gamma < {SWITCH_K}"
          f" (90 km pull-up): t = {sw['time_s']:.0f} s ({sw['time_to_go_s']:.0f} s to go),"
          f" eta {sw['eta_17b']:.4f} -> {sw['eta_21']:.4f} (jump {sw['jump']:+.4f})")  # fmt: skip
    print()
    conv = quadrature_convergence()
    print(
        "Quadrature convergence: worst relative error of lambda_1 vs 96 nodes, paper trajectories"
    )
    for task, row in conv.items():
        print(f"  {task:6s} " + "  ".join(f"N={n}: {e:.1e}" for n, e in row.items()))
    if not args.no_sensitivity:
        print()
        print(format_sensitivity())


if __name__ == "__main__":
    main()

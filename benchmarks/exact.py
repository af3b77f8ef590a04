"""Exact-solution benchmark: per paper case, the optimum and its cost.

Prints, for the eight paper cases (Table 1 pull-ups, Table 2 cruise cases):

* optimal velocity loss, t_f, max |eta|, min altitude (direct method, default mesh);
* direct vs indirect (Pontryagin BVP) loss difference and the indirect check's time;
* solve times: NLP build (first call), cold (simple constant-eta / altitude-hold guess),
  warm from the zero-order closed loop ("auto", when ``controllers.zero_order`` imports), and
  re-solve from a neighbouring case's solution (entry +10 m/s, +1 mrad: the receding-horizon /
  dispersion use);
* replay discrepancy: ExactPolicy flown in the env (RK4, 1 s hold, event location) vs the
  optimizer's loss;
* the mesh convergence study (loss vs number of intervals);
* the receding-horizon variant's cost and result (nominal and US76 truth);
* the zero-/first-order laws' per-call cost (when importable) and the ratio.

Usage: ``.venv/bin/python benchmarks/exact.py [--quick] [--json out.json]``.
"""

from __future__ import annotations

import argparse
import importlib
import json
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import gymnasium as gym  # noqa: E402
import numpy as np  # noqa: E402

from aeroassist_env.cases import paper_entries  # noqa: E402
from aeroassist_env.params import Model  # noqa: E402
from aeroassist_env.registration import ENV_ID  # noqa: E402
from aeroassist_env.rollout import run_episode  # noqa: E402
from controllers.exact import make_policy, solve_exact  # noqa: E402
from controllers.indirect import solve_indirect  # noqa: E402

CASES = [(task, *entry) for task in ("pullup", "cruise") for entry in paper_entries(task)]
MESHES = (10, 20, 40, 60, 120, 240)


def timed(fn, repeats: int):
    times, out = [], None
    for _ in range(repeats):
        c0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - c0)
    return out, statistics.median(times)


def options(h: float, v: float, g: float) -> dict:
    return {"entry_altitude_m": h, "entry_velocity_mps": v, "entry_fpa_rad": g}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer repeats and meshes")
    ap.add_argument("--json", type=Path, default=None)
    args = ap.parse_args()
    repeats = 1 if args.quick else 3
    meshes = (10, 20, 60, 120) if args.quick else MESHES
    model = Model()
    rows, mesh_rows = [], []

    print("Exact optimum per paper case (direct Hermite-Simpson N=60 + IPOPT; indirect solve_bvp)")
    hdr = (
        f"{'case':<16}{'loss':>9}{'t_f':>7}{'|eta|max':>9}{'h_min km':>9}{'ind-dir':>9}{'ind s':>7}"
        f"{'build s':>8}{'cold s':>8}{'auto s':>8}{'resolve':>8}{'replay d':>9}"
    )
    print(hdr)
    for task, h, v, g in CASES:
        c0 = time.perf_counter()
        solve_exact(task, h, v, g, warm_start="simple")  # builds (and caches) the NLP
        build = time.perf_counter() - c0
        case = (task, h, v, g)
        cold, t_cold = timed(lambda c=case: solve_exact(*c, warm_start="simple"), repeats)
        auto, t_auto = timed(lambda c=case: solve_exact(*c, warm_start="auto"), repeats)
        near = solve_exact(task, h, v + 10.0, g + 1e-3, warm_start="simple")
        res, t_res = timed(lambda c=case, w=near: solve_exact(*c, warm_start=w), repeats)
        ind, t_ind = timed(lambda d=cold: solve_indirect(d, model), repeats)
        env = gym.make(ENV_ID[task])
        ep = run_episode(make_policy(task, env), task, options(h, v, g), env=env)
        replay_loss = ep.final["velocity_loss_mps"]
        env_note = "" if ep.final["success"] else f"env replay failed: {ep.final['reason']}"
        row = {
            "task": task,
            "entry_altitude_km": h / 1e3,
            "entry_velocity_mps": v,
            "entry_fpa_rad": g,
            "status": cold.status,
            "loss_mps": cold.velocity_loss_mps,
            "t_f_s": cold.t_f_s,
            "max_abs_eta": cold.max_abs_eta,
            "min_altitude_km": cold.min_altitude_m / 1e3,
            "indirect_loss_mps": ind.velocity_loss_mps,
            "indirect_minus_direct_mps": ind.velocity_loss_mps - cold.velocity_loss_mps,
            "indirect_status": ind.message,
            "indirect_s": t_ind,
            "build_s": build,
            "cold_s": t_cold,
            "auto_s": t_auto,
            "auto_loss_mps": auto.velocity_loss_mps,
            "resolve_s": t_res,
            "resolve_loss_mps": res.velocity_loss_mps,
            "replay_loss_mps": replay_loss,
            "replay_minus_opt_mps": replay_loss - cold.velocity_loss_mps,
            "env_note": env_note,
        }
        rows.append(row)
        name = f"{task} {h / 1e3:.0f}km"
        print(
            f"{name:<16}{row['loss_mps']:9.3f}{row['t_f_s']:7.1f}{row['max_abs_eta']:9.3f}"
            f"{row['min_altitude_km']:9.2f}{row['indirect_minus_direct_mps']:9.1e}{t_ind:7.3f}"
            f"{build:8.3f}{t_cold:8.3f}{t_auto:8.3f}{t_res:8.3f}{row['replay_minus_opt_mps']:9.1e}"
        )
        if env_note:
            print(f"{'':16}{env_note}")
    print(
        "(cold: simple guess; auto: zero-order closed-loop guess (pull-up), multi-start (cruise)"
        + "; resolve: warm from a neighbouring solution; all wall times incl. guess simulation)"
    )

    print("\nMesh convergence: loss [m/s] vs N intervals (direct), and |loss - loss(N max)|")
    print(f"{'case':<16}" + "".join(f"{n:>12}" for n in meshes))
    for task, h, v, g in CASES:
        losses = [
            solve_exact(task, h, v, g, n_intervals=n, warm_start="simple").velocity_loss_mps
            for n in meshes
        ]
        mesh_rows.append(
            {"task": task, "entry_altitude_km": h / 1e3, "meshes": list(meshes), "loss_mps": losses}
        )
        print(
            f"{task + ' ' + str(int(h / 1e3)) + 'km':<16}" + "".join(f"{x:12.4f}" for x in losses)
        )
        print(f"{'  error':<16}" + "".join(f"{abs(x - losses[-1]):12.1e}" for x in losses))

    print("\nReceding horizon (re-solve every 20 s from the observed state), pull-up 90 km")
    rh_rows = []
    for atm in (None, "us76"):
        kw = {} if atm is None else {"atmosphere": atm}
        for rh in (False, True):
            env = gym.make(ENV_ID["pullup"], **kw)
            pol = make_policy(
                "pullup", env, receding_horizon=rh, **({"resolve_every_s": 20.0} if rh else {})
            )
            c0 = time.perf_counter()
            ep = run_episode(pol, "pullup", options(90e3, 8200.0, -0.02), env=env)
            wall = time.perf_counter() - c0
            r = {
                "truth": atm or "nominal",
                "variant": "receding" if rh else "open-loop",
                "loss_mps": ep.final["velocity_loss_mps"],
                "solves": len(pol.solve_times_s),
                "solve_total_s": sum(pol.solve_times_s),
                "episode_wall_s": wall,
            }
            rh_rows.append(r)
            print(
                f"  truth {r['truth']:<8} {r['variant']:<10} loss {r['loss_mps']:8.3f} m/s"
                f"  solves {r['solves']:3d}  NLP time {r['solve_total_s']:.3f} s"
                f"  episode wall {wall:.3f} s"
            )

    print("\nPer-call cost of the approximate laws vs the exact solve (pull-up 90 km)")
    law_rows = []
    warm = statistics.median(r["resolve_s"] for r in rows)
    cold_med = statistics.median(r["cold_s"] for r in rows)
    for name in ("zero_order", "first_order"):
        mod = importlib.import_module(f"controllers.{name}")
        env = gym.make(ENV_ID["pullup"])
        pol = mod.make_policy("pullup", env)
        ep = run_episode(pol, "pullup", options(*paper_entries("pullup")[1]), env=env)
        per_call = ep.compute_s_per_step
        law_rows.append(
            {"law": name, "per_call_s": per_call, "loss_mps": ep.final["velocity_loss_mps"]}
        )
        print(
            f"  {name:<12} {per_call * 1e6:9.1f} us/call"
            f"  (loss {ep.final['velocity_loss_mps']:.2f} m/s);"
            f"  exact warm re-solve / call = {warm / per_call:,.0f}x,"
            f" exact cold solve / call = {cold_med / per_call:,.0f}x"
        )
    print(
        f"  exact: median warm re-solve {warm:.3f} s, median cold solve {cold_med:.3f} s"
        " (target warm <= 1 s)"
    )

    if args.json:
        args.json.write_text(
            json.dumps(
                {"cases": rows, "mesh": mesh_rows, "receding": rh_rows, "laws": law_rows},
                indent=2,
                default=float,
            )
        )


if __name__ == "__main__":
    np.seterr(all="ignore")
    main()

"""Evaluation suite: reports, schema, policy failure isolation, the CLI.

The machinery is tested with simple policies defined here (constant eta), so that the tests
do not depend on which registry policies exist; the registry policies that are available are
run as well, and a registry policy that *errors* (rather than being missing) fails the test.
"""

from __future__ import annotations

import csv
import json
import math
import os

import gymnasium as gym
import numpy as np
import pytest

from aeroassist_env.cases import PAPER_CASES, Case
from aeroassist_env.registration import ENV_ID
from aeroassist_env.rollout import run_episode
from controllers.registry import POLICY_SPECS, PolicyUnavailable
from eval.__main__ import main
from eval.atomic import atomic_write_text
from eval.report import write_report
from eval.schema import RESULTS_SCHEMA, SchemaError, validate
from eval.suite import registry_factories, run_suite


class ConstantEta:
    """eta = const (as a fraction of eta_max) for every observation."""

    def __init__(self, action: float) -> None:
        self.action = action

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        o = np.asarray(obs)
        return np.full(o.shape[:-1] + (1,), self.action, dtype=np.float32), state


class Exploding:
    """Raises after a few steps (a policy bug in mid-flight)."""

    def __init__(self) -> None:
        self.calls = 0

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        self.calls += 1
        if self.calls > 3:
            raise RuntimeError("boom")
        return np.zeros((1,), dtype=np.float32), state


def _const(a):
    return lambda task, env: ConstantEta(a)


def _unavailable(task, env):
    raise PolicyUnavailable("no artifact in this test")


def _nan_policy(task, env):
    class P:
        def predict(self, obs, state=None, episode_start=None, deterministic=True):
            return np.full((1,), np.nan, dtype=np.float32), state

    return P()


CASE_90 = next(c for c in PAPER_CASES if c.slug == "pullup_90km")
CASE_C70 = next(c for c in PAPER_CASES if c.slug == "cruise_70km")


@pytest.fixture(scope="module")
def suite_dir(tmp_path_factory):
    """A reduced default suite: the two figure cases, test policies under paper names."""
    out = tmp_path_factory.mktemp("suite")
    policies = {
        "zero": _const(0.1),  # under a paper name: exercises the paper-difference columns
        "exact": _const(0.2),  # stands in for the exact solution: exercises the gap
        "const3": _const(0.3),
        "missing": _unavailable,
        "exploding": lambda task, env: Exploding(),
        "nan": _nan_policy,
    }
    runs = run_suite([CASE_90, CASE_C70], policies, progress=False)
    paths = write_report(runs, out)
    return out, runs, paths


def test_results_json_valid_and_consistent(suite_dir):
    out, runs, _ = suite_dir
    doc = json.loads((out / "results.json").read_text())
    validate(doc, RESULTS_SCHEMA)
    assert doc["schema"] == 1
    assert doc["constants"]["m_over_S"] == 300.0 and doc["constants"]["LD_max"] == 1.67
    assert [c["task"] for c in doc["cases"]] == ["pullup", "cruise"]
    pull = doc["cases"][0]
    assert pull["exit_altitude_m"] == 90e3 and pull["entry"]["velocity_mps"] == 8200.0
    assert pull["paper"]["exact"]["velocity_loss_mps"] == 48.0
    res = pull["results"]
    # Independent truth: the same constant policy flown directly in the env.
    direct = run_episode(ConstantEta(0.3), "pullup", CASE_90.options())
    assert res["const3"]["velocity_loss_mps"] == pytest.approx(
        direct.velocity_mps[0] - direct.velocity_mps[-1], abs=1e-9
    )
    assert res["const3"]["maneuver_time_s"] == pytest.approx(direct.time_s[-1], abs=1e-9)
    assert res["const3"]["success"] is True and res["const3"]["reason"] == "exit"
    assert res["const3"]["max_abs_eta"] == pytest.approx(0.3 * 3.0, rel=1e-6)
    assert {"exit_altitude_error_m", "final_fpa_rad"} <= set(res["const3"]["residuals"])
    # Optimality gap = loss - loss of "exact" on the same case; exact's own gap is 0.
    gap = res["const3"]["velocity_loss_mps"] - res["exact"]["velocity_loss_mps"]
    assert res["const3"]["optimality_gap_mps"] == pytest.approx(gap, abs=1e-12)
    assert res["exact"]["optimality_gap_mps"] == 0.0
    # Differences to the paper's numbers (Table 1, 90 km: zero order 51 m/s, 275 s).
    assert res["zero"]["paper_diff"]["velocity_loss_mps"] == pytest.approx(
        res["zero"]["velocity_loss_mps"] - 51.0
    )
    assert res["zero"]["paper_diff"]["maneuver_time_s"] == pytest.approx(
        res["zero"]["maneuver_time_s"] - 275.0
    )
    # Failures are recorded, never faked, and do not lose the others.
    assert res["missing"]["status"] == "missing" and "no artifact" in res["missing"]["error"]
    assert res["exploding"]["status"] == "error" and "boom" in res["exploding"]["error"]
    assert res["nan"]["status"] == "error" and "finite" in res["nan"]["error"]
    for name in ("missing", "exploding", "nan"):
        assert res[name]["velocity_loss_mps"] is None and res[name]["optimality_gap_mps"] is None


def test_cruise_gap_flagged_when_cruise_condition_missed(suite_dir):
    out, runs, _ = suite_dir
    cruise = json.loads((out / "results.json").read_text())["cases"][1]["results"]
    table2 = (out / "table2.md").read_text()
    for name in ("zero", "exact", "const3"):
        r = cruise[name]
        err = r["residuals"]["cruise_altitude_error_m"]
        assert not r["success"] or abs(err) <= 1000.0  # success implies the tolerance
        assert r["gap_comparable"] == (r["success"] and cruise["exact"]["success"])
    # Every non-comparable gap carries the (!) flag in the table.
    rows = [line for line in table2.splitlines() if line.startswith("| 70 |")]
    flagged = [line for line in rows if "(!)" in line]
    n_bad = sum(cruise[n]["gap_comparable"] is False for n in ("zero", "exact", "const3"))
    assert len(flagged) == n_bad
    assert "not* an improvement" in table2


def test_markdown_and_csv(suite_dir):
    out, runs, _ = suite_dir
    t1 = (out / "table1.md").read_text()
    rows = [line for line in t1.splitlines() if line.startswith("| 90 |")]
    assert len(rows) == 6  # one per policy, including the failed ones
    assert any("**missing**" in r for r in rows) and any("**error**" in r for r in rows)
    header = t1.splitlines()[2]
    assert "loss [m/s]" in header and "gap to exact [m/s]" in header
    with open(out / "summary.csv", newline="") as fh:
        data = list(csv.DictReader(fh))
    assert len(data) == 12
    row = next(r for r in data if r["task"] == "pullup" and r["policy"] == "const3")
    assert float(row["velocity_loss_mps"]) == pytest.approx(
        runs[0].results["const3"]["velocity_loss_mps"]
    )
    assert row["residual_exit_altitude_error_m"] != ""
    cruise_only = set(runs[1].results["const3"]["residuals"]) - set(
        runs[0].results["const3"]["residuals"]
    )
    assert cruise_only and all(row[f"residual_{k}"] == "" for k in cruise_only)
    assert next(r for r in data if r["policy"] == "exploding")["error"].startswith("RuntimeError")


@pytest.mark.slow
def test_figures_decode_and_are_not_blank(suite_dir):
    import matplotlib.image as mpimg

    out, _, paths = suite_dir
    names = sorted(p.name for p in paths["figures"])
    expected = {f"fig{k}" for k in range(2, 8)}
    assert {n.split("_")[0] for n in names} == expected
    for path in paths["figures"]:
        img = mpimg.imread(path)
        assert img.ndim == 3 and img.shape[0] >= 300 and img.shape[1] >= 400
        rgb = img[..., :3]
        # Not blank: many distinct colours and a substantial fraction of non-white pixels.
        assert len(np.unique(rgb.reshape(-1, 3), axis=0)) > 20
        assert (rgb.min(axis=-1) < 0.9).mean() > 0.01


def test_validator_rejects_broken_documents(suite_dir):
    out, _, _ = suite_dir
    doc = json.loads((out / "results.json").read_text())
    del doc["cases"][0]["results"]["zero"]["optimality_gap_mps"]
    with pytest.raises(SchemaError, match="optimality_gap_mps"):
        validate(doc, RESULTS_SCHEMA)
    doc = json.loads((out / "results.json").read_text())
    doc["cases"][1]["task"] = "orbit"
    with pytest.raises(SchemaError, match="task"):
        validate(doc, RESULTS_SCHEMA)
    doc = json.loads((out / "results.json").read_text())
    doc["constants"].pop("rho_s")
    with pytest.raises(SchemaError, match="rho_s"):
        validate(doc, RESULTS_SCHEMA)


def test_atomic_write_keeps_old_file_on_failure(tmp_path, monkeypatch):
    target = tmp_path / "results.json"
    atomic_write_text(target, "old")

    def fail(src, dst):
        raise OSError("disk full")

    monkeypatch.setattr(os, "replace", fail)
    with pytest.raises(OSError):
        atomic_write_text(target, "new")
    assert target.read_text() == "old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["results.json"]  # no temp left


def _check_registry_results(results, task):
    for name in POLICY_SPECS:
        r = results[name]
        assert r["status"] in ("ok", "missing"), f"{name} failed: {r['error']}"
        if r["status"] == "ok":
            assert math.isfinite(r["velocity_loss_mps"]) and isinstance(r["success"], bool)
            assert r["reason"] in (
                ("exit", "crash", "skip-out", "timeout")
                if task == "pullup"
                else ("cruise", "crash", "skip-out", "timeout")
            )
        else:
            assert r["error"]


def test_cli_default_suite_reduced(tmp_path, capsys):
    rc = main(["--out", str(tmp_path), "--cases", "pullup_90km", "--quiet"])
    assert rc == 0
    text = capsys.readouterr().out
    assert "Pull-up (Table 1)" in text
    zero_row = next(line for line in text.splitlines() if line.startswith("90 "))
    assert "(51)" in zero_row or "missing" in zero_row
    doc = json.loads((tmp_path / "results.json").read_text())
    validate(doc, RESULTS_SCHEMA)
    assert list(doc["cases"][0]["results"]) == list(POLICY_SPECS)
    _check_registry_results(doc["cases"][0]["results"], "pullup")
    for name in ("table1.md", "table2.md", "summary.csv"):
        assert (tmp_path / name).stat().st_size > 0


@pytest.mark.slow
@pytest.mark.parametrize(
    ("task", "entry"),
    [
        ("pullup", ["85", "8100", "-0.025", "--exit-altitude-km", "88"]),
        ("cruise", ["75", "8900", "-0.04"]),
    ],
)
def test_cli_case_non_paper_entry(tmp_path, capsys, task, entry):
    out = tmp_path / "case.json"
    argv = ["case", "--task", task, "--entry-altitude-km", entry[0], "--entry-velocity-mps"]
    argv += [entry[1], "--entry-fpa-rad", entry[2], *entry[3:], "--json", str(out), "--quiet"]
    argv += ["--out", str(tmp_path / "out")]
    assert main(argv) == 0
    doc = json.loads(out.read_text())
    validate(doc, RESULTS_SCHEMA)
    (case,) = doc["cases"]
    assert case["paper"] is None and case["entry"]["altitude_m"] == float(entry[0]) * 1e3
    if task == "pullup":
        assert case["exit_altitude_m"] == 88e3
    _check_registry_results(case["results"], task)
    assert "policy" in capsys.readouterr().out
    assert json.loads((tmp_path / "out" / "results.json").read_text()) == doc  # same run
    assert len(list((tmp_path / "out").glob("*.png"))) == 3


def test_case_non_paper_entry_simple_policy_matches_env():
    case = Case("pullup", 85e3, 8100.0, -0.025, 88e3)
    (run,) = run_suite([case], {"c": _const(0.25)}, atmosphere="us76", progress=False)
    env = gym.make(ENV_ID["pullup"], atmosphere="us76")
    direct = run_episode(ConstantEta(0.25), "pullup", case.options(), env=env)
    assert run.results["c"]["velocity_loss_mps"] == pytest.approx(direct.final["velocity_loss_mps"])
    assert run.truth_atmosphere == "us76"
    # The US76 truth differs from the exponential one (the flag reaches the env).
    (run_exp,) = run_suite([case], {"c": _const(0.25)}, progress=False)
    assert run_exp.results["c"]["velocity_loss_mps"] != pytest.approx(
        direct.final["velocity_loss_mps"], abs=1e-3
    )


def test_registry_factories_rejects_unknown():
    with pytest.raises(ValueError, match="allowed"):
        registry_factories(["zero", "nope"])


CASE_ARGS = ["case", "--task", "pullup", "--entry-velocity-mps", "8200", "--entry-fpa-rad", "-0.02"]


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["case", "--task", "orbit"], "--task"),
        (
            [*CASE_ARGS, "--entry-altitude-km", "500"],
            "--entry-altitude-km: entry_altitude_m must be in (40000, 130000)",
        ),
        ([*CASE_ARGS, "--entry-altitude-km", "nan"], "--entry-altitude-km"),
        (
            [*CASE_ARGS, "--entry-altitude-km", "90", "--exit-altitude-km", "20"],
            "--exit-altitude-km: exit_altitude_m must be in (40000, 130000)",
        ),
        ([*CASE_ARGS, "--entry-altitude-km", "90", "--policies", "zero,nope"], "allowed: zero"),
        ([*CASE_ARGS, "--entry-altitude-km", "90", "--atmosphere", "mars"], "--atmosphere"),
        ([*CASE_ARGS, "--entry-altitude-km", "90", "--json", "/nonexistent-dir/x.json"], "--json"),
        (
            [
                "case",
                "--task",
                "cruise",
                "--entry-altitude-km",
                "80",
                "--entry-velocity-mps",
                "9000",
                "--entry-fpa-rad",
                "-0.04",
                "--exit-altitude-km",
                "80",
            ],
            "--exit-altitude-km: only valid with --task pullup",
        ),
        (
            [
                "case",
                "--task",
                "pullup",
                "--entry-altitude-km",
                "90",
                "--entry-velocity-mps",
                "-5",
                "--entry-fpa-rad",
                "0",
            ],
            "--entry-velocity-mps: entry_velocity_mps must be in (0, 15000]",
        ),
        (
            [
                "case",
                "--task",
                "pullup",
                "--entry-altitude-km",
                "90",
                "--entry-velocity-mps",
                "8000",
                "--entry-fpa-rad",
                "2",
            ],
            "--entry-fpa-rad: entry_fpa_rad must be in (-1.5708, 1.5708)",
        ),
        (
            ["dispersion", "--task", "pullup", "--n", "0", "--seed", "1"],
            "--n: must be an integer in [1,",
        ),
        (
            ["dispersion", "--task", "pullup", "--n", "5", "--seed", "x"],
            "--seed: must be an integer",
        ),
        (
            ["dispersion", "--task", "pullup", "--n", "5", "--seed", "1", "--sigma-density", "-1"],
            "--sigma-density: must be a number in [0, 1]",
        ),
        (
            [
                "dispersion",
                "--task",
                "cruise",
                "--n",
                "5",
                "--seed",
                "1",
                "--entry-altitude-km",
                "80",
            ],
            "give all three or none",
        ),
        (["--cases", "pullup_55km"], "--cases: unknown case"),
        (["--out", __file__], "--out: must be a directory"),
        (["--frobnicate"], "unrecognized arguments"),
        (["--cruise-stop", "never"], "--cruise-stop"),
        # Env-setting flags generated from EnvConfig: the range is EnvConfig's (its message).
        (
            [*CASE_ARGS, "--entry-altitude-km", "90", "--cruise-fpa-tol-rad", "0.9"],
            "--cruise-fpa-tol-rad: EnvConfig.cruise_fpa_tol_rad must be a finite number in",
        ),
        (["--rk4-substeps", "0"], "--rk4-substeps: EnvConfig.rk4_substeps must be an integer in"),
        (["--rk4-substeps", "1.5"], "--rk4-substeps: must be an integer, got '1.5'"),
        (["--max-time-s", "x"], "--max-time-s: must be a number, got 'x'"),
        (
            ["dispersion", "--task", "cruise", "--n", "5", "--seed", "1", "--max-time-s", "-1"],
            "--max-time-s: EnvConfig.max_time_s must be a finite number in",
        ),
        (["--control-dt-s", "2"], "--control-dt-s: EnvConfig.control_dt_s / rk4_substeps"),
        # The entry is checked by validate_entry under the settings given.
        (
            [*CASE_ARGS, "--entry-altitude-km", "90", "--floor-altitude-m", "95000"],
            "--entry-altitude-km: entry_altitude_m must be in (95000, 130000)",
        ),
        (["--floor-altitude-m", "75000"], "case pullup_70km: entry_altitude_m must be in (75000"),
    ],
)
def test_invalid_arguments_one_line_error(argv, needle, capsys, monkeypatch):
    import eval.dispersion
    import eval.suite

    def must_not_run(*args, **kwargs):
        raise AssertionError("invalid arguments must be refused before any work")

    monkeypatch.setattr(eval.suite, "run_suite", must_not_run)
    monkeypatch.setattr(eval.dispersion, "run_dispersion", must_not_run)
    try:
        rc = main(argv)
    except SystemExit as exc:
        rc = exc.code
    assert rc == 2
    cap = capsys.readouterr()
    lines = cap.err.strip().splitlines()
    assert len(lines) == 1, cap.err
    assert needle in lines[0]
    assert "Traceback" not in cap.err and cap.out == ""


def test_env_kwargs_reach_the_env_and_the_results(tmp_path):
    from aeroassist_env.tasks import CRUISE_STOPS

    runs = {
        stop: run_suite(
            [CASE_C70], {"c": _const(0.3)}, progress=False, env_kwargs={"cruise_stop": stop}
        )[0]
        for stop in CRUISE_STOPS
    }
    for stop, run in runs.items():
        env = gym.make(ENV_ID["cruise"], cruise_stop=stop)
        direct = run_episode(ConstantEta(0.3), "cruise", CASE_C70.options(), env=env)
        assert run.results["c"]["maneuver_time_s"] == pytest.approx(direct.final["maneuver_time_s"])
        assert run.as_json()["cruise_stop"] == stop
        write_report([run], tmp_path / stop)
        assert f"cruise_stop={stop}" in (tmp_path / stop / "table2.md").read_text()


def test_env_flags_are_generated_from_envconfig(capsys):
    import dataclasses

    from aeroassist_env.tasks import EnvConfig

    scalar = [
        f.name
        for f in dataclasses.fields(EnvConfig)
        if f.type in ("float", "int", "str") and f.name != "task"
    ]
    assert {"control_dt_s", "rk4_substeps", "cruise_stop", "cruise_overshoot_m"} <= set(scalar)
    for argv in (["--help"], ["case", "--help"], ["dispersion", "--help"]):
        with pytest.raises(SystemExit) as exc:
            main(argv)
        assert exc.value.code == 0
        text = capsys.readouterr().out
        for name in scalar:
            assert "--" + name.replace("_", "-") in text, (argv, name)
        assert "{handoff,apex,first-upward}" in text


def test_generated_env_flags_reach_the_results(tmp_path, capsys):
    out = tmp_path / "out"
    argv = ["case", "--task", "cruise", "--entry-altitude-km", "75", "--entry-velocity-mps"]
    argv += ["8900", "--entry-fpa-rad", "-0.04", "--policies", "zero", "--quiet"]
    argv += ["--cruise-fpa-tol-rad", "0.003", "--rk4-substeps", "2", "--out", str(out)]
    assert main(argv) == 0
    capsys.readouterr()
    doc = json.loads((out / "results.json").read_text())
    validate(doc, RESULTS_SCHEMA)
    (case,) = doc["cases"]
    assert case["env_kwargs"] == {"cruise_fpa_tol_rad": 0.003, "rk4_substeps": 2}
    assert case["env_config"]["cruise_fpa_tol_rad"] == 0.003
    assert case["env_config"]["rk4_substeps"] == 2
    assert case["env_config"]["cruise_altitude_tol_m"] == 500.0  # not given: the env's default
    assert "|gamma| <= 0.003 rad" in (out / "table2.md").read_text()

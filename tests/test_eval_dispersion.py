"""Monte Carlo dispersions: reproducibility, per-sample truth, grouped batches, open-loop replay."""

from __future__ import annotations

import json

import gymnasium as gym
import numpy as np
import pytest

from aeroassist_env.registration import ENV_ID
from aeroassist_env.rollout import OpenLoopPolicy, run_batch, run_episode
from aeroassist_env.tasks import EnvConfig
from eval.__main__ import main
from eval.dispersion import Sigmas, default_case, dispersed_config, draw_samples, run_dispersion
from eval.schema import DISPERSION_SCHEMA, validate


class Proportional:
    """A simple feedback law: eta proportional to the flight-path angle (batched)."""

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        o = np.asarray(obs, dtype=float)
        a = np.clip(0.15 - 2.0 * o[..., 2:3] * 0.1, -1, 1)  # obs[2] = gamma / 0.1 rad
        return a.astype(np.float32), state


def _prop(task, env):
    return Proportional()


def test_same_seed_same_results_other_seed_differs():
    pols = {"p": _prop}
    s1, a1 = run_dispersion("pullup", 12, 7, pols)
    s2, a2 = run_dispersion("pullup", 12, 7, pols)
    s3, a3 = run_dispersion("pullup", 12, 8, pols)
    assert set(a1) == set(a2)
    for key in a1:
        np.testing.assert_array_equal(a1[key], a2[key])
    assert s1["policies"]["p"]["velocity_loss_mps"] == s2["policies"]["p"]["velocity_loss_mps"]
    assert not np.array_equal(a1["entry_fpa_rad"], a3["entry_fpa_rad"])
    assert not np.array_equal(a1["p/velocity_loss_mps"], a3["p/velocity_loss_mps"])


def _scalar_truth(config, k):
    """Sample ``k`` of a per-sub-env truth, as a scalar EnvConfig (independent path)."""
    truth = config.truth.take(np.array([k]))
    atm = truth.atmosphere.__class__(density_scale=float(truth.atmosphere.density_scale[0]))
    veh = truth.vehicle
    veh = veh.__class__(
        mass_per_area_kgpm2=float(veh.mass_per_area_kgpm2[0]), ld_max=float(veh.ld_max[0])
    )
    return EnvConfig(task=config.task, truth=truth.with_(atmosphere=atm, vehicle=veh))


@pytest.mark.parametrize("atmosphere", ["exponential", "us76"])
def test_dispersed_batch_matches_scalar_env_per_sample(atmosphere):
    """Each sample of the one-env batch equals a scalar episode with its own truth."""
    case = default_case("pullup")
    samples = draw_samples(case, 10, seed=3, sigmas=Sigmas(density=0.2, ld=0.1, ballistic=0.1))
    config = dispersed_config("pullup", samples, atmosphere)
    options = {
        **case.options(),
        "entry_fpa_rad": samples.entry_fpa_rad,
        "entry_velocity_mps": samples.entry_velocity_mps,
    }
    out = run_batch(Proportional(), "pullup", 10, options, config=config)
    assert len(np.unique(np.round(out["velocity_loss_mps"], 6))) == 10  # all truths differ
    for k in (0, 4, 9):
        cfg = _scalar_truth(config, k)
        assert cfg.truth.atmosphere.name == atmosphere
        assert cfg.truth.vehicle.ld_max == pytest.approx(1.67 * samples.ld_factor[k])
        env = gym.make(ENV_ID["pullup"], config=cfg)
        opts = {
            **case.options(),
            "entry_fpa_rad": float(samples.entry_fpa_rad[k]),
            "entry_velocity_mps": float(samples.entry_velocity_mps[k]),
        }
        ep = run_episode(Proportional(), "pullup", opts, env=env)
        assert out["velocity_loss_mps"][k] == pytest.approx(ep.final["velocity_loss_mps"], abs=1e-6)
        assert out["maneuver_time_s"][k] == pytest.approx(ep.final["maneuver_time_s"], abs=1e-6)
        assert out["reason"][k] == ep.final["reason"]


def test_grouped_batch_keeps_sample_order():
    """run_batch with one config per group puts every result back at its sample index."""
    case = default_case("cruise")
    configs = [
        EnvConfig(
            task="cruise",
            truth=EnvConfig(task="cruise").nominal.with_(
                atmosphere=EnvConfig().nominal.atmosphere.__class__(density_scale=s)
            ),
        )
        for s in (0.7, 1.4)
    ]
    group = np.array([1, 0, 1, 1, 0])
    fpa = np.linspace(-0.04, -0.03, 5)
    out = run_batch(
        Proportional(),
        "cruise",
        5,
        {**case.options(), "entry_fpa_rad": fpa},
        configs=configs,
        group=group,
    )
    for k in range(5):
        env = gym.make(ENV_ID["cruise"], config=configs[group[k]])
        ep = run_episode(
            Proportional(), "cruise", {**case.options(), "entry_fpa_rad": fpa[k]}, env=env
        )
        assert out["velocity_loss_mps"][k] == pytest.approx(ep.final["velocity_loss_mps"], abs=1e-6)


def test_draws_follow_the_documented_sigmas():
    case = default_case("pullup")
    sig = Sigmas()
    s = draw_samples(case, 4000, seed=0, sigmas=sig)
    assert np.std(s.entry_fpa_rad - case.entry_fpa_rad) == pytest.approx(sig.fpa_rad, rel=0.05)
    assert np.std(s.entry_velocity_mps - case.entry_velocity_mps) == pytest.approx(5.0, rel=0.05)
    assert np.std(np.log(s.density_factor)) == pytest.approx(sig.density, rel=0.05)
    assert np.std(np.log(s.ballistic_factor)) == pytest.approx(sig.ballistic, rel=0.05)
    assert np.std(np.log(s.ld_factor)) == pytest.approx(sig.ld, rel=0.05)
    assert abs(np.mean(np.log(s.density_factor))) < 0.01
    with pytest.raises(ValueError, match="Sigmas.ld"):
        Sigmas(ld=-0.1)


def test_open_loop_replay_reproduces_nominal_episode():
    case = default_case("pullup")
    ep = run_episode(Proportional(), "pullup", case.options())
    replay = run_episode(OpenLoopPolicy(ep.time_s, ep.eta, 3.0), "pullup", case.options())
    assert replay.final["velocity_loss_mps"] == pytest.approx(
        ep.final["velocity_loss_mps"], abs=1e-6
    )
    np.testing.assert_allclose(replay.eta, ep.eta, atol=1e-6)


def test_open_loop_policy_in_dispersion_and_failures_isolated():
    def broken(task, env):
        raise RuntimeError("cannot build")

    pols = {"p": _prop, "exact": _prop, "broken": broken}
    summary, arrays = run_dispersion(
        "pullup",
        16,
        1,
        pols,
        sigmas=Sigmas(fpa_rad=0.0, velocity_mps=0.0, density=0.0, ballistic=0.0, ld=0.0),
    )
    # No dispersion at all: the feedback law and its own open-loop replay fly the same.
    assert summary["policies"]["exact"]["mode"].startswith("open-loop")
    np.testing.assert_allclose(
        arrays["exact/velocity_loss_mps"], arrays["p/velocity_loss_mps"], atol=1e-6
    )
    assert summary["policies"]["broken"]["status"] == "error"
    assert "cannot build" in summary["policies"]["broken"]["error"]
    assert summary["policies"]["p"]["success_rate"] == 1.0


@pytest.mark.slow
def test_cli_dispersion_writes_valid_json_and_histogram(tmp_path, capsys):
    import matplotlib.image as mpimg

    js = tmp_path / "d.json"
    argv = [
        "dispersion",
        "--task",
        "cruise",
        "--n",
        "6",
        "--seed",
        "5",
        "--json",
        str(js),
        "--out",
        str(tmp_path),
        "--policies",
        "zero,exact",
        "--quiet",
    ]
    assert main(argv) == 0
    doc = json.loads(js.read_text())
    validate(doc, DISPERSION_SCHEMA)
    assert doc["n"] == 6 and doc["seed"] == 5 and doc["task"] == "cruise"
    for name in ("zero", "exact"):
        assert doc["policies"][name]["status"] in ("ok", "missing"), doc["policies"][name]["error"]
    img = mpimg.imread(tmp_path / "dispersion_cruise_hist.png")
    assert img.shape[0] > 300 and len(np.unique(img[..., :3].reshape(-1, 3), axis=0)) > 10
    assert "Dispersion cruise" in capsys.readouterr().out

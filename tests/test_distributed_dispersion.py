"""Monte Carlo dispersions on Ray: the same samples, chunks and rollout code as the local
backend, so the same per-sample results; a clear error when Ray is missing."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest

from aeroassist_env.distributed import RayUnavailable, init_ray
from eval.__main__ import main
from eval.dispersion import chunk_bounds, run_dispersion
from eval.suite import registry_factories

TIMING = {"wall_s", "batch_wall_s", "compute_s_per_step"}


@pytest.fixture(scope="module")
def ray_session():
    ray = pytest.importorskip("ray")
    init_ray(num_cpus=2)
    yield ray
    ray.shutdown()


def _untimed(summary: dict) -> dict:
    policies = {
        name: {k: v for k, v in res.items() if k not in TIMING}
        for name, res in summary["policies"].items()
    }
    return {**summary, "policies": policies, "execution": None}


def test_chunk_bounds():
    assert chunk_bounds(5, 2) == [(0, 2), (2, 4), (4, 5)]
    assert chunk_bounds(3) == [(0, 3)]
    with pytest.raises(ValueError, match="chunk"):
        chunk_bounds(3, 0)


@pytest.mark.slow
def test_ray_and_local_backends_identical(ray_session):
    """Feedback (zero-order law) and open-loop replay (exact): chunk < n, last chunk shorter."""
    pols = registry_factories(["zero", "exact"])
    local, a_local = run_dispersion("pullup", 150, 11, pols, chunk=40)
    remote, a_ray = run_dispersion("pullup", 150, 11, pols, backend="ray", chunk=40)
    for summary in (local, remote):
        assert [r["error"] for r in summary["policies"].values()] == [None, None]
    assert set(a_local) == set(a_ray) and "exact/velocity_loss_mps" in a_ray
    for key in a_local:
        assert np.array_equal(a_local[key], a_ray[key]), key
        assert a_local[key].shape == (150,)
    assert _untimed(local) == _untimed(remote)
    ex = remote["execution"]
    assert ex["backend"] == "ray" and ex["chunks"] == 2 * 4 and ex["workers"] == 2
    assert local["execution"]["backend"] == "local"


@pytest.mark.slow
def test_cli_ray_backend_writes_the_same_files(ray_session, tmp_path: Path, capsys):
    # The pull-up: the zero-order cruise law is not bit-reproducible from one build to the next
    # even in one process (differences ~1e-8 m/s, local backend alike), so not comparable so.
    arrays = {}
    for backend in ("local", "ray"):
        out = tmp_path / backend
        argv = ["dispersion", "--task", "pullup", "--n", "90", "--seed", "2", "--policies",
                "zero", "--chunk", "40", "--backend", backend, "--out", str(out),
                "--quiet"]  # fmt: skip
        assert main(argv) == 0
        doc = json.loads((out / "dispersion_pullup.json").read_text())
        assert doc["execution"]["backend"] == backend and doc["execution"]["chunks"] == 3
        assert (out / "dispersion_pullup_hist.png").is_file()
        with np.load(out / "dispersion_pullup_samples.npz") as z:
            arrays[backend] = {k: z[k] for k in z.files}
    assert "backend ray: 3 chunks" in capsys.readouterr().out
    assert set(arrays["local"]) == set(arrays["ray"])
    for key, value in arrays["local"].items():
        assert np.array_equal(value, arrays["ray"][key]), key


def test_missing_ray_is_one_clear_error(monkeypatch, tmp_path: Path, capsys):
    monkeypatch.setitem(sys.modules, "ray", None)  # `import ray` raises ImportError
    argv = ["dispersion", "--task", "pullup", "--n", "4", "--seed", "0", "--policies", "zero",
            "--backend", "ray", "--out", str(tmp_path / "out"), "--quiet"]  # fmt: skip
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--backend" in err and "aeroassist[ray]" in err
    assert not (tmp_path / "out").exists()
    with pytest.raises(RayUnavailable, match=r"aeroassist\[ray\]"):
        run_dispersion("pullup", 4, 0, registry_factories(["zero"]), backend="ray")


def test_address_needs_the_ray_backend(tmp_path: Path, capsys):
    argv = ["dispersion", "--task", "pullup", "--n", "4", "--seed", "0", "--address", "auto",
            "--out", str(tmp_path / "out")]  # fmt: skip
    assert main(argv) == 2
    assert "--address: only valid with --backend ray" in capsys.readouterr().err


class _FailsOnShortBatches:
    """Feedback law that raises on a batch of fewer than 10 vehicles (the last chunk)."""

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        o = np.asarray(obs, dtype=float)
        if o.ndim == 2 and o.shape[0] < 10:
            raise RuntimeError("short batch")
        return np.full(o.shape[:-1] + (1,), 0.2, dtype=np.float32), state


def test_a_failing_chunk_fails_its_policy_only():
    pols = {"bad": lambda task, env: _FailsOnShortBatches(), **registry_factories(["zero"])}
    summary, arrays = run_dispersion("pullup", 25, 1, pols, chunk=10)
    assert summary["policies"]["bad"]["status"] == "error"
    assert "short batch" in summary["policies"]["bad"]["error"]
    assert summary["policies"]["zero"]["status"] == "ok"
    assert arrays["zero/velocity_loss_mps"].shape == (25,)
    assert not any(k.startswith("bad/") for k in arrays)

"""Policy files load safely (issue 11): no code runs from a file unless the caller opts in, the
network evaluated from the bare weights equals SB3's own model, and mismatched, missing or
corrupt files are one clear error naming the file."""

from __future__ import annotations

import base64
import json
import pickle
import shutil
import zipfile
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import yaml

from aeroassist_env.registration import ENV_ID
from controllers.ppo import (
    NORMALIZATION_FILE,
    ModelFileError,
    PPOPolicy,
    make_policy,
    pretrained_dir,
)
from controllers.zero_order import make_policy as make_zero_order


class _Marker:
    """Unpickling this writes a file: proof that a pickle was executed."""

    def __init__(self, path: str) -> None:
        self.path = path

    def __reduce__(self):
        return (Path.write_text, (Path(self.path), "executed"))


def _copy(tmp_path: Path, task: str = "pullup", variant: str = "ppo") -> Path:
    src = pretrained_dir(task, variant)
    if not (src / "model.zip").is_file():
        pytest.skip(f"no shipped {variant} policy for {task}")
    dst = tmp_path / f"{task}_{variant}"
    shutil.copytree(src, dst)
    return dst


def _base(task: str):
    return make_zero_order(task, gym.make(ENV_ID[task]))


@pytest.mark.parametrize("variant", ["ppo", "residual"])
def test_bare_weights_equal_sb3s_model(tmp_path, variant):
    """The numpy MLP on the stored statistics equals SB3's PPO.load + the same normalization."""
    from stable_baselines3 import PPO

    folder = _copy(tmp_path, "pullup", variant)
    base = _base("pullup") if variant == "residual" else None
    policy = PPOPolicy(folder, base_policy=base, task="pullup")
    n = np.load(folder / NORMALIZATION_FILE)
    model = PPO.load(str(folder / "model.zip"), device="cpu")
    rng = np.random.default_rng(0)
    obs = rng.uniform(-1, 1, size=(300, policy.layers[0][0].shape[1])).astype(np.float32)
    normed = np.clip(
        (obs - n["obs_mean"]) / np.sqrt(n["obs_var"] + n["epsilon"]), -n["clip_obs"], n["clip_obs"]
    ).astype(np.float32)
    expected, _ = model.predict(normed, deterministic=True)
    got = np.clip(policy._mean_action(obs), -1.0, 1.0)
    np.testing.assert_allclose(got, np.clip(expected, -1.0, 1.0), atol=1e-5)


def test_shipped_policies_hold_no_pickles():
    """The shipped normalization is data (npz); no vecnormalize.pkl is shipped."""
    for task in ("pullup", "cruise"):
        for variant in ("ppo", "residual"):
            folder = pretrained_dir(task, variant)
            if (folder / "model.zip").is_file():
                assert (folder / NORMALIZATION_FILE).is_file(), folder
                assert not (folder / "vecnormalize.pkl").exists(), folder


def test_a_crafted_normalization_pickle_is_not_executed(tmp_path):
    folder = _copy(tmp_path)
    (folder / NORMALIZATION_FILE).unlink()
    marker = tmp_path / "pwned"
    (folder / "vecnormalize.pkl").write_bytes(pickle.dumps(_Marker(str(marker))))
    with pytest.raises(ModelFileError, match="vecnormalize.pkl.*allow_pickle"):
        make_policy("pullup", None, path=folder)
    assert not marker.exists()
    # Only the explicit opt-in unpickles it, with a warning (and then it runs: that is the risk).
    with pytest.warns(UserWarning, match="executes any code"), pytest.raises(ModelFileError):
        make_policy("pullup", None, path=folder, allow_pickle=True)
    assert marker.exists()


def test_a_crafted_model_zip_pickle_is_not_executed(tmp_path):
    """SB3's model.zip holds cloudpickled entries in its JSON: the safe loader never unpickles
    them (it reads policy.pth with torch's weights-only loader)."""
    folder = _copy(tmp_path)
    marker = tmp_path / "pwned"
    zpath = folder / "model.zip"
    with zipfile.ZipFile(zpath) as z:
        members = {name: z.read(name) for name in z.namelist()}
    data = json.loads(members["data"])
    data["policy_class"][":serialized:"] = base64.b64encode(
        pickle.dumps(_Marker(str(marker)))
    ).decode()
    members["data"] = json.dumps(data).encode()
    with zipfile.ZipFile(zpath, "w") as z:
        for name, raw in members.items():
            z.writestr(name, raw)
    policy = make_policy("pullup", None, path=folder)
    action, _ = policy.predict(np.zeros(5, dtype=np.float32))
    assert np.isfinite(action).all() and not marker.exists()


def test_mismatched_files_are_refused_naming_the_file(tmp_path):
    cruise = _copy(tmp_path, "cruise", "ppo")
    with pytest.raises(ModelFileError, match="metadata.yml.*task 'cruise'"):
        make_policy("pullup", None, path=cruise)
    # Normalization of the residual variant (6 entries) beside a plain model (5 inputs).
    plain = _copy(tmp_path, "pullup", "ppo")
    residual = _copy(tmp_path, "pullup", "residual")
    shutil.copy(residual / NORMALIZATION_FILE, plain / NORMALIZATION_FILE)
    with pytest.raises(ModelFileError, match=f"{NORMALIZATION_FILE}.*6 observation entries"):
        make_policy("pullup", None, path=plain)
    # The metadata says normalized, the statistics are missing.
    (plain / NORMALIZATION_FILE).unlink()
    assert yaml.safe_load((plain / "metadata.yml").read_text())["normalize"]
    with pytest.raises(ModelFileError, match=f"normalized but {NORMALIZATION_FILE} is missing"):
        make_policy("pullup", None, path=plain)
    # A residual model flown as the plain variant.
    meta = yaml.safe_load((residual / "metadata.yml").read_text())
    meta["variant"] = "ppo"
    (residual / "metadata.yml").write_text(yaml.safe_dump(meta))
    with pytest.raises(ModelFileError, match="model.zip.*do not match variant 'ppo'"):
        make_policy("pullup", None, path=residual)


@pytest.mark.parametrize(
    "name,content",
    [
        ("model.zip", b"PK\x03\x04 truncated"),
        (NORMALIZATION_FILE, b"not an npz"),
        ("metadata.yml", b"task: [unclosed"),
    ],
)
def test_corrupt_files_are_one_clear_error(tmp_path, name, content):
    folder = _copy(tmp_path)
    (folder / name).write_bytes(content)
    with pytest.raises(ModelFileError, match=name.replace(".", r"\.")):
        make_policy("pullup", None, path=folder)


def test_training_run_files_are_atomic_and_corruption_is_named(tmp_path, capsys):
    """run.json is written atomically; a truncated one, or a corrupt checkpoint, is a one-line
    error naming the file (``aeroassist-train`` exits 2), not a raw traceback."""
    from test_training import _args, _config

    from training.train import main, read_run_file, write_run_file

    run = tmp_path / "run"
    run.mkdir()
    write_run_file(run / "run.json", {"key": {"a": 1}})
    assert read_run_file(run / "run.json") == {"key": {"a": 1}}
    assert sorted(p.name for p in run.iterdir()) == ["run.json"]  # no temporary left behind
    (run / "run.json").write_text('{"key": {"a"')  # truncated
    with pytest.raises(ValueError, match="corrupt run file .*run.json"):
        read_run_file(run / "run.json")
    cfg = _config(tmp_path)
    (run / "run.json").unlink()
    ckpt = run / "checkpoints"
    ckpt.mkdir()
    (ckpt / "ppo_512_steps.zip").write_bytes(b"PK\x03\x04 truncated")
    (ckpt / "ppo_vecnormalize_512_steps.pkl").write_bytes(b"\x80\x04 truncated")
    assert main(_args(cfg, run, "pullup", 1024, "--resume")) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "corrupt checkpoint file" in err[0] and "ppo_" in err[0]

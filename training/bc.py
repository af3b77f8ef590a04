"""Warm start for PPO from demonstrations of the exact optimum (behaviour cloning).

Why: the cruise task has a terminal constraint (gamma = 0 within 1 km of the cruise altitude,
reached after a dive and a climb) that a randomly initialized Gaussian policy essentially never
meets: from the paper's entries it needs eta ~ 2-2.7 at entry and eta ~ -2.4 at the end.  PPO
from scratch found the cheap local optima instead (skip out, or crash, whichever the failure
penalty made cheaper).  Cloning the exact optimum's closed-loop actions over the training
envelope puts PPO next to the optimum; PPO then only has to repair the clone's errors in
closed loop (its own distribution of states) and generalize between the demonstrations.

The demonstrations: ``bc_episodes`` entries drawn from the training env's envelope (seeded),
each flown by :class:`controllers.exact.ExactPolicy` (open-loop replay of the collocation
optimum, one solve per entry) in the native vector env; only successful episodes are kept.
The actor's mean is fitted to the actions (MSE) and the critic to the undiscounted return to
go, both on observations normalized by statistics of the demonstration states (which seed the
VecNormalize running statistics).
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

__all__ = ["collect_demonstrations", "pretrain", "residual_targets"]


def collect_demonstrations(
    env_id: str,
    env_kwargs: dict[str, Any],
    n_episodes: int,
    seed: int,
    batch: int = 64,
    base_policy: Any = None,
    warm_start: str = "auto",
) -> dict[str, np.ndarray]:
    """Fly the exact optimum from ``n_episodes`` envelope entries; arrays of the kept steps.

    Returns ``obs`` (n, 5), ``action`` (n, 1), ``return_to_go`` (n,) (sum of the env rewards
    from that step to the end), ``episodes`` (number kept) and ``seconds``; with
    ``base_policy`` (residual variant) also ``base_action`` (n, 1), the base law's action
    along the demonstrated trajectory (its tracking state follows the flown states).
    ``warm_start`` is the exact solver's (``"auto"``: multi-start for the cruise;
    ``"zero-order"``: the cheap single start).
    """
    import gymnasium as gym

    from controllers.exact import make_policy as make_exact

    t0 = time.perf_counter()
    obs_all, act_all, rtg_all, base_all = [], [], [], []
    kept = 0
    rng = np.random.default_rng(seed)
    done_episodes = 0
    while done_episodes < n_episodes:
        n = min(batch, n_episodes - done_episodes)
        venv = gym.make_vec(
            env_id, num_envs=n, vectorization_mode="vector_entry_point", **env_kwargs
        )
        scalar = gym.make(env_id, **env_kwargs)
        policy = make_exact(scalar.unwrapped.task, scalar, warm_start=warm_start)
        obs, _ = venv.reset(seed=int(rng.integers(2**31)))
        active = np.ones(n, dtype=bool)
        start = np.ones(n, dtype=bool)
        traj_obs, traj_act, traj_rew, traj_active, traj_base = [], [], [], [], []
        success = np.zeros(n, dtype=bool)
        while active.any():
            action, _ = policy.predict(obs, episode_start=start)
            if base_policy is not None:
                base, _ = base_policy.predict(obs, episode_start=start)
                traj_base.append(np.asarray(base, dtype=np.float32).reshape(n, 1))
            start[:] = False
            nxt, reward, term, trunc, info = venv.step(action)
            traj_obs.append(obs.copy())
            traj_act.append(np.asarray(action, dtype=np.float32).reshape(n, 1))
            traj_rew.append(np.asarray(reward, dtype=float))
            traj_active.append(active.copy())
            ended = (term | trunc) & active
            if ended.any():
                success[ended] = np.asarray(info["success"])[ended]
            active &= ~ended
            obs = nxt
        venv.close()
        scalar.close()
        o = np.stack(traj_obs, 1)  # (n, T, 5)
        a = np.stack(traj_act, 1)
        r = np.stack(traj_rew, 1) * np.stack(traj_active, 1)
        m = np.stack(traj_active, 1)
        rtg = np.flip(np.cumsum(np.flip(r, 1), 1), 1)
        b = np.stack(traj_base, 1) if traj_base else None
        for i in np.flatnonzero(success):
            if b is not None:
                base_all.append(b[i][m[i]])
            obs_all.append(o[i][m[i]])
            act_all.append(a[i][m[i]])
            rtg_all.append(rtg[i][m[i]])
            kept += 1
        done_episodes += n
    if kept == 0:
        raise RuntimeError(
            "behaviour cloning: the exact policy succeeded on no demonstration entry"
        )
    out = {
        "obs": np.concatenate(obs_all).astype(np.float32),
        "action": np.clip(np.concatenate(act_all), -1.0, 1.0).astype(np.float32),
        "return_to_go": np.concatenate(rtg_all).astype(np.float32),
        "episodes": kept,
        "seconds": time.perf_counter() - t0,
    }
    if base_all:
        out["base_action"] = np.concatenate(base_all).astype(np.float32)
    return out


def residual_targets(demos: dict[str, np.ndarray], bound: float) -> dict[str, np.ndarray]:
    """Demonstrations for the residual variant: observation with the base action appended
    (:func:`training.vec.augment_observation`) and target correction (a* - a_base) / bound,
    clipped to [-1, 1] (corrections beyond the bound cannot be represented)."""
    from training.vec import augment_observation

    base = demos["base_action"]
    target = np.clip((demos["action"] - base) / bound, -1.0, 1.0).astype(np.float32)
    return {**demos, "obs": augment_observation(demos["obs"], base), "action": target}


def pretrain(
    model: Any, venv: Any, demos: dict[str, np.ndarray], steps: int, log_std: float, seed: int
) -> dict[str, float]:
    """Fit ``model``'s actor mean to the demonstrated actions and its critic to the returns.

    ``venv`` is the VecNormalize wrapper (or None): its observation statistics are set from the
    demonstration states first, so the clone sees inputs as PPO will.  The actor's state-
    independent log std is then set to ``log_std``.
    """
    import torch
    from stable_baselines3.common.running_mean_std import RunningMeanStd
    from stable_baselines3.common.vec_env import VecNormalize

    obs = demos["obs"]
    if isinstance(venv, VecNormalize) and venv.norm_obs:
        rms = RunningMeanStd(shape=obs.shape[1:])
        rms.update(obs.astype(np.float64))
        venv.obs_rms = rms
        obs = venv.normalize_obs(obs)
    policy = model.policy
    device = policy.device
    x = torch.as_tensor(obs, dtype=torch.float32, device=device)
    y = torch.as_tensor(demos["action"], dtype=torch.float32, device=device)
    g = torch.as_tensor(demos["return_to_go"], dtype=torch.float32, device=device).reshape(-1, 1)
    opt = torch.optim.Adam(policy.parameters(), lr=1e-3)
    gen = torch.Generator().manual_seed(seed)
    n = len(x)
    batch = min(1024, n)
    actor_loss = critic_loss = float("nan")
    for step in range(steps):
        idx = torch.randint(0, n, (batch,), generator=gen)
        features = policy.extract_features(x[idx])
        if isinstance(features, tuple):
            pi_f, vf_f = features
        else:
            pi_f = vf_f = features
        latent_pi = policy.mlp_extractor.forward_actor(pi_f)
        latent_vf = policy.mlp_extractor.forward_critic(vf_f)
        mean = policy.action_net(latent_pi)
        value = policy.value_net(latent_vf)
        la = torch.mean((mean - y[idx]) ** 2)
        lc = torch.mean((value - g[idx]) ** 2)
        for group in opt.param_groups:  # cosine decay: a precise fit at the end
            group["lr"] = 1e-3 * 0.5 * (1 + np.cos(np.pi * step / steps))
        opt.zero_grad()
        (la + lc).backward()
        opt.step()
        actor_loss, critic_loss = float(la.detach()), float(lc.detach())
    with torch.no_grad():
        policy.log_std.fill_(log_std)
    return {"bc_actor_mse": actor_loss, "bc_critic_mse": critic_loss, "bc_samples": int(n)}

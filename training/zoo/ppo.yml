# RL Baselines3 Zoo hyperparameters for PPO on the aeroassist tasks: the Zoo loads this file as
# it is (only keys the Zoo understands; env settings through env_kwargs, observation
# normalization through normalize), e.g.
#
#   python -m rl_zoo3.train --algo ppo --env AeroassistPullUp-v0 --gym-packages aeroassist_env \
#       -conf training/zoo/ppo.yml -f logs/ --vec-env dummy
#   python -m rl_zoo3.enjoy --algo ppo --env AeroassistPullUp-v0 --gym-packages aeroassist_env \
#       -f logs/ --no-render -n 5000
#
# One section per id the Zoo resolves: the bare ids and the module-prefixed ids
# (aeroassist_env:AeroassistPullUp-v0, the same section through a YAML alias).
#
# Source: the plain-PPO hyperparameters of the shipped setting training/configs/ppo_bc.yml
# (gamma = 1: the objective is the total velocity loss; no reward normalization; small initial
# exploration noise, log std -2.5).  training/configs/residual_bc.yml uses the same PPO
# hyperparameters (cruise budget 4e5 instead of 5e5), so this file stands for both as far as
# the Zoo can go.  What the Zoo cannot express, and which therefore lives only in the project's
# trainer (python -m training.train --task pullup|cruise --config training/configs/ppo_bc.yml
# [--variant residual --config training/configs/residual_bc.yml]):
#   * the behaviour-cloning warm start from the exact optimum (bc_episodes, bc_steps,
#     bc_log_std, bc_warm_start; training/bc.py).  Without it PPO starts from a random policy
#     and needs far more steps; the shipped policies' scores are not reproducible from here;
#   * the residual policy (residual_bound: the agent corrects the zero-order law,
#     training.vec.ResidualVecEnv);
#   * the native numpy vector env (vec_env: native); the Zoo steps n_envs scalar envs in a
#     DummyVecEnv (--vec-env dummy; subproc spawns n_envs processes);
#   * checkpoint_freq: use the Zoo's --save-freq instead (counted in calls of env.step, i.e.
#     checkpoint_freq / n_envs).
AeroassistPullUp-v0: &pullup
  n_envs: 32
  n_timesteps: !!float 1e6
  policy: MlpPolicy
  n_steps: 256
  batch_size: 2048
  n_epochs: 10
  gamma: 1.0
  gae_lambda: 0.95
  learning_rate: lin_1e-4
  clip_range: 0.1
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
  normalize: "dict(norm_obs=True, norm_reward=False)"
  policy_kwargs: "dict(log_std_init=-2.5, net_arch=dict(pi=[128, 128], vf=[128, 128]), activation_fn=nn.Tanh)"
  env_kwargs:
    # training entry envelope (aeroassist_env.EntryEnvelope fields), a little wider than the
    # evaluation envelope
    envelope: {altitude_m: [68000.0, 102000.0], velocity_mps: [7950.0, 8450.0], fpa_at_low_rad: -0.02, fpa_at_high_rad: -0.02, fpa_halfwidth_rad: 0.0115}

aeroassist_env:AeroassistPullUp-v0: *pullup

AeroassistCruise-v1: &cruise
  n_envs: 32
  n_timesteps: !!float 5e5
  policy: MlpPolicy
  n_steps: 256
  batch_size: 2048
  n_epochs: 10
  gamma: 1.0
  gae_lambda: 0.95
  learning_rate: lin_3e-5
  clip_range: 0.1
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
  normalize: "dict(norm_obs=True, norm_reward=False)"
  policy_kwargs: "dict(log_std_init=-2.5, net_arch=dict(pi=[128, 128], vf=[128, 128]), activation_fn=nn.Tanh)"
  env_kwargs:
    envelope: {altitude_m: [68000.0, 102000.0], velocity_mps: [8750.0, 9250.0], fpa_at_low_rad: -0.033, fpa_at_high_rad: -0.067, fpa_halfwidth_rad: 0.006}

aeroassist_env:AeroassistCruise-v1: *cruise

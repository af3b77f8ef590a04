# PPO warm-started by behaviour cloning of the exact optimum (training/bc.py), then fine-tuned.
# Undiscounted (gamma = 1: the objective is the total velocity loss), no reward normalization
# (the critic is pre-trained on the raw returns), small initial exploration noise.
# Cruise (v1): exploration log std -3.5 after cloning (with -2.5 the noisy policy backs away from
# the hand-off set's edge, where the optimum lies: validation gap 3.8 % at 100k steps, 5-6 % at
# 300-600k, |altitude error| shrinking from 245 to ~110 m); checkpoints every 25k steps.
aeroassist_env:AeroassistCruise-v1:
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
  bc_episodes: 256
  bc_steps: 6000
  bc_log_std: -3.5
  bc_warm_start: zero-order
  vec_env: native
  checkpoint_freq: 25000

aeroassist_env:AeroassistPullUp-v0:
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
    envelope: {altitude_m: [68000.0, 102000.0], velocity_mps: [7950.0, 8450.0], fpa_at_low_rad: -0.02, fpa_at_high_rad: -0.02, fpa_halfwidth_rad: 0.0115}
  bc_episodes: 256
  bc_steps: 6000
  bc_log_std: -2.5
  vec_env: native
  checkpoint_freq: 200000

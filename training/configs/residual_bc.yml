# Residual PPO (correction to the zero-order law, bound in action units) warm-started by
# cloning the exact optimum as corrections (training/bc.py), then fine-tuned; gamma = 1,
# no reward normalization, small initial exploration noise.
# Pull-up bound 0.5 (eta 1.5) covers the zero-order law's worst excess (100 km: 1.73 vs 0.58);
# Cruise (v1, hand-off set) 1.0: the demonstrated corrections a* - a_zero reach 0.875 at most
# (median 0.16, 6 % of steps beyond 0.5; seed-0 demonstrations).  Under v0's 'apex' rule the
# zero-order law never levelled off and the bound had to be 2.0 (corrections up to 1.14).
# Cruise budget 400k steps: a 1M-step seed-0 run scored best on the validation set at 300k
# (mean gap 2.6 %) and drifted after (3.0 % at 400k, 3.3 % at 500k).
aeroassist_env:AeroassistCruise-v1:
  n_envs: 32
  n_timesteps: !!float 4e5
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
  residual_bound: 1.0
  bc_episodes: 256
  bc_steps: 6000
  bc_log_std: -2.5
  bc_warm_start: zero-order
  vec_env: native
  checkpoint_freq: 50000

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
  residual_bound: 0.5
  bc_episodes: 256
  bc_steps: 6000
  bc_log_std: -2.5
  vec_env: native
  checkpoint_freq: 200000

# Experiment: ppo_wide.yml + relative-loss reward weighting (training.reference).

aeroassist_env:AeroassistPullUp-v0:
  n_envs: 32
  n_timesteps: !!float 6e6
  policy: MlpPolicy
  n_steps: 256
  batch_size: 2048
  n_epochs: 10
  gamma: 0.999
  gae_lambda: 0.98
  learning_rate: lin_5e-4
  clip_range: 0.2
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
  normalize: "dict(norm_obs=True, norm_reward=True, gamma=0.999)"
  policy_kwargs: "dict(log_std_init=-1.0, net_arch=dict(pi=[64, 64], vf=[64, 64]), activation_fn=nn.Tanh)"
  env_kwargs:
    envelope: {altitude_m: [68000.0, 102000.0], velocity_mps: [7950.0, 8450.0], fpa_at_low_rad: -0.02, fpa_at_high_rad: -0.02, fpa_halfwidth_rad: 0.0115}
  relative_reward_floor_mps: 3.0
  vec_env: native
  checkpoint_freq: 200000

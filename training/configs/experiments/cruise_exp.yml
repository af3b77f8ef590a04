# Cruise section: written for (and only ever run on) the v0 'apex' rule (see RESULTS.md);
# keyed to the current id AeroassistCruise-v1 so that the file parses, untested on v1.
aeroassist_env:AeroassistCruise-v1:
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
    failure_penalty_mps: 20000.0
    envelope: {altitude_m: [68000.0, 102000.0], velocity_mps: [8750.0, 9250.0], fpa_at_low_rad: -0.033, fpa_at_high_rad: -0.067, fpa_halfwidth_rad: 0.006}
  cruise_shaping_mps_per_km: 100.0
  vec_env: native
  checkpoint_freq: 200000

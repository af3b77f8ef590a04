# PPO hyperparameters, RL Baselines3 Zoo format (one section per env id).
# Project keys: env_kwargs, vec_env (native|dummy|subproc), residual_bound, checkpoint_freq.
aeroassist_env:AeroassistPullUp-v0:
  n_envs: 32
  n_timesteps: !!float 3e6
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
  vec_env: native
  checkpoint_freq: 200000

# Cruise section: written for (and only ever run on) the v0 'apex' rule (see RESULTS.md);
# keyed to the current id AeroassistCruise-v1 so that the file parses, untested on v1.
aeroassist_env:AeroassistCruise-v1:
  n_envs: 32
  n_timesteps: !!float 3e6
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
  vec_env: native
  checkpoint_freq: 200000

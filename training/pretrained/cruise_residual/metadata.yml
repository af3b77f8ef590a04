task: cruise
variant: residual
env_id: aeroassist_env:AeroassistCruise-v1
seed: 2
command: python -m training.train --task cruise --variant residual --config training/configs/residual_bc.yml
  --seed 2 --out /work/runs/v1/cr_res_s2 --no-progress-bar
config_file: training/configs/residual_bc.yml
config:
  n_envs: 32
  n_timesteps: 400000.0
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
  normalize: dict(norm_obs=True, norm_reward=False)
  policy_kwargs: dict(log_std_init=-2.5, net_arch=dict(pi=[128, 128], vf=[128, 128]),
    activation_fn=nn.Tanh)
  env_kwargs:
    envelope:
      altitude_m:
      - 68000.0
      - 102000.0
      velocity_mps:
      - 8750.0
      - 9250.0
      fpa_at_low_rad: -0.033
      fpa_at_high_rad: -0.067
      fpa_halfwidth_rad: 0.006
  residual_bound: 1.0
  bc_episodes: 256
  bc_steps: 6000
  bc_log_std: -2.5
  bc_warm_start: zero-order
  vec_env: native
  checkpoint_freq: 50000
total_timesteps: 401408
resumed_from_step: null
training_wall_time_s: 564.84
this_session_wall_time_s: 245.36
steps_per_second: 1636.0
vec_env: native
n_envs: 32
residual_bound: 1.0
normalize: true
behaviour_cloning:
  bc_actor_mse: 0.0004855255829170346
  bc_critic_mse: 0.0023101763799786568
  bc_samples: 37135
  bc_episodes_kept: 256
  bc_demo_seconds: 232.7
  bc_demos_from_cache: false
  bc_total_seconds: 313.2
versions:
  python: 3.11.7
  stable_baselines3: 2.9.2
  torch: 2.13.0+cpu
  gymnasium: 1.4.0
  numpy: 2.4.6
torch_threads: 1
machine: x86_64
date_utc: '2026-12-16T16:58:16Z'
selected_step: 149952
selection:
  n_validation: 48
  validation_seed: 2024
  score: 2.3
training_wall_time_s_to_selected_step: 416.12

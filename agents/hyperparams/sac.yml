# SB3 SAC on EVSRM-v1, in rl-zoo3's format (python -m rl_zoo3.train --algo sac --env EVSRM-v1
# --gym-packages ev_srm_env --conf-file agents/hyperparams/sac.yml). ev-srm-train reads
# the same file.
EVSRM-v1:
  n_timesteps: !!float 3e5
  policy: 'MlpPolicy'
  normalize: "{'norm_obs': True, 'norm_reward': False}"
  learning_rate: !!float 3e-4
  buffer_size: 300000
  batch_size: 256
  learning_starts: 5000
  gamma: 0.98
  tau: 0.01
  train_freq: 4
  gradient_steps: 4
  policy_kwargs: "dict(net_arch=[128, 128])"

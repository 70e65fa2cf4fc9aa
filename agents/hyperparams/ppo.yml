# SB3 PPO on EVSRM-v1, in rl-zoo3's format; ev-srm-train reads the same file. The shipped
# agent's (agents/trained/EVSRM-v1/training.json): with rl-zoo3,
#   python -m rl_zoo3.train --algo ppo --env EVSRM-v1 --gym-packages ev_srm_env \
#       --conf-file agents/hyperparams/ppo.yml --env-kwargs obs_version:2 \
#       action_mode:"'torque'" braking:True torque_feedforward:True torque_kp:169.9 \
#       torque_ki:212.4 torque_correction:0.5 preview_s:"(0.01, 0.2, 0.3)" \
#       torque_shift_adaptive:True torque_ripple:True randomize:"()" random_drive:1.0 (and its
#       reward_weights: docs/training.md)
# (rl-zoo3 has neither the copper multiplier nor the validation split's model selection of
# ev-srm-train: use it for those).
EVSRM-v1:
  n_timesteps: !!float 6.5e6
  policy: 'MlpPolicy'
  n_envs: 8
  normalize: "{'norm_obs': True, 'norm_reward': True}"
  n_steps: 512
  batch_size: 256
  n_epochs: 10
  gamma: 0.98
  gae_lambda: 0.95
  learning_rate: lin_3e-4
  clip_range: 0.2
  ent_coef: 0.0
  policy_kwargs: "dict(net_arch=[128, 128], log_std_init=-3.5)"

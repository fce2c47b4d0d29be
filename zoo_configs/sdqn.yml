# SDQN: one shared, action-masked DQN for all UAVs (the paper's proposal).
# Hyperparameters: the paper's (MODEL.md §10). Every counter counts UAV turns (env steps).
# The other DQN-family files (dqn, mutual, sdqn2d, ...) name this file as their base and change
# only env_kwargs, so the paper's hyperparameters are written here alone.
UAVNoma-v0:
  n_timesteps: 162000  # 300 episodes × 180 s × 3 UAVs
  policy: MaskedDQNPolicy  # reads "obs" only; greedy and random actions restricted to the mask
  policy_kwargs: {net_arch: [70]}  # one hidden layer of 70 ReLU
  learning_rate: 1.0e-3  # Adam
  loss: mse
  buffer_size: 10000
  batch_size: 128
  learning_starts: 10000  # when the buffer is full
  train_freq: 1
  gradient_steps: 1
  target_update_interval: 2000
  exploration_initial_eps: 0.9
  exploration_final_eps: 0.0
  exploration_fraction: 0.8333333333333334  # ε reaches 0 after 250 of the 300 episodes
  gamma: 0.99
  env_kwargs: {}
  # Prints the episode throughput in `python -m sb3_sdqn.enjoy` (silent in training).
  env_wrapper:
    - sb3_sdqn.wrappers.EpisodeInfoReporter:
        sum_keys: [delivered_mb]
        rename: {delivered_mb: throughput_mb}
        animation_every: 3  # one frame per time step (U = 3 turns)
  # Per-episode TensorBoard metrics (tags metrics/<name>). Checkpoints: --save-freq (sb3_sdqn.zoo).
  callback:
    - sb3_sdqn.callbacks.InfoMetricsCallback:
        sum_keys: [delivered_mb]  # episode throughput, Mb
        step_keys: [sum_rate_kbps, min_rate_kbps, qos_penalty, altitude_m]  # means over turns
        count_keys: [invalid_action]  # invalid actions executed (only possible without masking)
        hist_keys: [cluster_sizes]  # cluster-size distribution
        rename:
          delivered_mb: throughput_mb
          sum_rate_kbps: mean_sum_rate_kbps
          min_rate_kbps: mean_min_rate_kbps
          qos_penalty: qos_penalty_rate
          altitude_m: mean_altitude_m
          invalid_action: invalid_actions

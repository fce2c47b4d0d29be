# MaskablePPO (sb3-contrib) on the same env, as a policy-gradient reference (MODEL.md §10).
# sb3_sdqn.ppo.MaskedObsPPO = MaskablePPO whose predict() also masks when rl-zoo3's EvalCallback
# and enjoy pass no action_masks. MaskablePPO defaults, except: rollouts of 4 whole episodes,
# the paper's network width for both heads, and the DQN family's budget and γ.
UAVNoma-v0:
  n_timesteps: 162000  # 300 episodes × 180 s × 3 UAVs
  policy: MultiInputPolicy
  # rl-zoo3 eval()s this string in rl_zoo3.exp_manager's namespace, where get_class_by_name and nn exist.
  policy_kwargs: "dict(net_arch=dict(pi=[70], vf=[70]), activation_fn=nn.ReLU,
    features_extractor_class=get_class_by_name('sb3_sdqn.policies.ObsKeysExtractor'))"
  n_steps: 2160  # 4 episodes of 540 turns
  batch_size: 216  # 10 minibatches per epoch
  n_epochs: 10
  learning_rate: 3.0e-4
  gamma: 0.99
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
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

# SDQN+ v1: the first configuration of MaskedSharedDQN that learned (MODEL.md §14; beyond the paper),
# kept as the base of the first ablation table and the ladder (docs/RESULTS.md "What makes SDQN learn":
# F7/sdqn_plus_v1 and the rows "SDQN+ v1 with/without ..."). zoo_configs/sdqn_plus.yml supersedes it.
# Every ingredient is an option that is off in sdqn.yml. Every counter counts UAV turns.
UAVNoma-v0:
  n_timesteps: 162000  # 300 episodes × 180 s × 3 UAVs, the paper's budget
  policy: MaskedDQNPolicy
  policy_kwargs:
    net_arch: [128, 128]
    # moves × power gears per cluster-size block (n = 0..4: 1, 3, 9, 9, 9 gears), MODEL.md §6
    action_blocks: [[7, 1], [7, 3], [7, 9], [7, 9], [7, 9]]
    branching: true  # one move head shared by all blocks + a gear head per block, added
    dueling: true  # a value per block + centred advantages
  bootstrap: own_turn  # each UAV's target is its own next turn (γ^U), not the next UAV's view
  double_q: true
  loss: huber
  learning_rate: 5.0e-4
  buffer_size: 50000
  batch_size: 128
  learning_starts: 10000
  train_freq: 1
  gradient_steps: 1
  target_update_interval: 2000
  exploration_initial_eps: 0.9
  exploration_final_eps: 0.0
  exploration_fraction: 0.8333333333333334
  gamma: 0.98  # per turn (one own turn of U = 3 turns: 0.94)
  env_kwargs:
    observe_agent_index: true  # tells the buffer whose turn it is; the network reads "obs" only
    observe_user_offsets: true
    user_offset_scale_m: 50.0  # one unit per 50 m
    observe_cluster_size: true
    observe_time_to_go: true
    reward_shaping: action_mean  # r + γΦ(s') − Φ(s), Φ = mean reward over the UAV's valid actions
    shaping_gamma: 0.98  # = gamma: the optimal policies are kept exactly
  env_wrapper:
    - sb3_sdqn.wrappers.EpisodeInfoReporter:
        sum_keys: [delivered_mb]
        rename: {delivered_mb: throughput_mb}
        animation_every: 3
  callback:
    - sb3_sdqn.callbacks.InfoMetricsCallback:
        sum_keys: [delivered_mb]
        step_keys: [sum_rate_kbps, min_rate_kbps, qos_penalty, altitude_m]
        count_keys: [invalid_action]
        hist_keys: [cluster_sizes]
        rename:
          delivered_mb: throughput_mb
          sum_rate_kbps: mean_sum_rate_kbps
          min_rate_kbps: mean_min_rate_kbps
          qos_penalty: qos_penalty_rate
          altitude_m: mean_altitude_m
          invalid_action: invalid_actions

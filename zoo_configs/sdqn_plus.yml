# SDQN+: MaskedSharedDQN with the ingredients that make it learn (MODEL.md §14; beyond the paper).
# SDQN+ v1 (sdqn_plus_v1.yml: own-turn bootstrapping, a branching dueling head, users' offsets, cluster
# size and time-to-go in the state, Double DQN, Huber) with the candidates that won on validation
# episodes and then in the campaign (docs/RESULTS.md "What makes SDQN learn"): a set encoder of the
# acting UAV's users, a per-agent potential on its own turns instead of the action-mean shaping, a
# local reward (each UAV's own-turn sum collects its own users' part of every turn's reward) and
# advantage learning (the gaps between actions' values widened), and ε reaching 0 at half the budget.
# Every ingredient is an option that is off in sdqn.yml. Every counter counts UAV turns.
UAVNoma-v0:
  base: sdqn_plus_v1.yml
  policy_kwargs:
    net_arch: [128, 128]
    # moves × power gears per cluster-size block (n = 0..4: 1, 3, 9, 9, 9 gears), MODEL.md §6
    action_blocks: [[7, 1], [7, 3], [7, 9], [7, 9], [7, 9]]
    branching: true  # one move head shared by all blocks + a gear head per block, added
    dueling: true  # a value per block + centred advantages
    set_key: users  # a Deep Sets encoder of obs["users"], beside the flat "obs" (MODEL.md §7.3)
  exploration_fraction: 0.5  # ε 0.9 → 0 over the first 150 of the 300 episodes (v1: 250)
  action_gap: 0.9  # advantage learning (Bellemare et al. 2016): the target loses 0.9·(max Q − Q(a_taken))
  replay_buffer_kwargs:
    potential_key: agent_potential  # γ^m·Φ_u(s') − Φ_u(s) on each own-turn transition (MODEL.md §8)
    reward_key: agent_rewards  # UAV u's own-turn sum collects r_u, its own users' part (MODEL.md §14)
  env_kwargs:
    reward_shaping: none  # the per-agent potential replaces v1's action-mean shaping
    agent_potential: own_mean_rate  # Φ_u = 50 × the mean-channel reward of u's own users
    shaping_scale: 50.0  # = 1/(1 − γ) per turn
    observe_user_set: true  # obs["users"]: (dx, dy, dz)/50 m, CSI, valid per own user
    agent_rewards: true  # info["agent_rewards"]: the turn's reward split by serving UAV (Σ_u r_u = r)

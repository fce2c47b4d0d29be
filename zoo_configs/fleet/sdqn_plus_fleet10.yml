# SDQN+ on the 10-UAV fleet (preset fleet_10_50: U = 10, K = 50, υ = 10, 1800 m; MODEL.md §2.5).
# Not an ALGO of its own: train ALGO sdqn_plus with this file (README "Large fleets"), e.g.
#   python -m sb3_sdqn.train --algo sdqn_plus --env UAVNoma-v0 --gym-packages envs --device cpu \
#     --num-threads 1 --conf-file zoo_configs/fleet/sdqn_plus_fleet10.yml -f logs/fleet10 \
#     -tb tb/fleet10/sdqn_plus --eval-freq 18000 --eval-episodes 5 --save-freq 54000 --save-replay-buffer
# Everything is sdqn_plus.yml (sb3_sdqn.zoo.read_config: its section, then the keys below over it) except
# what the fleet changes: the episode (180 s × 10 UAVs = 1800 turns), the action blocks (υ = 10), γ per
# turn (a UAV's own turns are 10 turns apart: γ^10 = 0.94 per time step, as sdqn_plus.yml's 0.98^3) and
# the GIF's frames (one per time step of 10 turns).
UAVNoma-v0:
  base: ../sdqn_plus.yml
  n_timesteps: 540000  # 300 episodes × 1800 turns, the paper's budget in episodes
  policy_kwargs:
    net_arch: [128, 128]
    # moves × power gears per cluster-size block, n = 0..10: 1, 3, then 9 gears (MODEL.md §6)
    action_blocks: [[7, 1], [7, 3], [7, 9], [7, 9], [7, 9], [7, 9], [7, 9], [7, 9], [7, 9], [7, 9], [7, 9]]
    branching: true
    dueling: true
    set_key: users  # sdqn_plus.yml's set encoder of the own users
  gamma: 0.994  # per turn; 0.994^10 = 0.94 per own turn
  # The fleet run of docs/RESULTS.md was trained with ε reaching 0 at 5/6 of its budget, sdqn_plus.yml's
  # schedule until 2026-12-17 (now half): pinned here so the file is what that run trained.
  exploration_fraction: 0.8333333333333334
  env_kwargs:
    preset: fleet_10_50
    shaping_scale: 166.7  # Φ_u = the own users' mean-channel reward / (1 − γ), as sdqn_plus.yml's 50
    # Users start on the CCC, the default when that run was trained (now the paper's 150 m start).
    user_start_radius_m: 0.0
  env_wrapper:
    - sb3_sdqn.wrappers.EpisodeInfoReporter:
        sum_keys: [delivered_mb]
        rename: {delivered_mb: throughput_mb}
        animation_every: 10  # one frame per time step (U = 10 turns)

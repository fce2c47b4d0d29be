# Mutual learning: shared DQN with equal clusters (K/U users per UAV).
# Hyperparameters: the paper's, written once in sdqn.yml (MODEL.md §10.5); this file changes only
# the env (sb3_sdqn.zoo.read_config: sdqn.yml's section, then the keys below over it).
UAVNoma-v0:
  base: sdqn.yml
  env_kwargs: {equal_clusters: true}

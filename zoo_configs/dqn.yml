# Independent DQN (the paper's DQN baseline): one Q-network and one replay buffer per UAV,
# picked by the observation's "agent" key (sb3_sdqn.independent.IndependentDQN).
# Hyperparameters: the paper's, written once in sdqn.yml (MODEL.md §10.5); this file changes only
# the env (sb3_sdqn.zoo.read_config: sdqn.yml's section, then the keys below over it).
UAVNoma-v0:
  base: sdqn.yml
  env_kwargs: {observe_agent_index: true}

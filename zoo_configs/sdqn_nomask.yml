# SDQN-3D without masking: an all-ones mask; invalid actions are penalized (λ = 1).
# Hyperparameters: the paper's, written once in sdqn.yml (MODEL.md §10.5); this file changes only
# the env (sb3_sdqn.zoo.read_config: sdqn.yml's section, then the keys below over it).
UAVNoma-v0:
  base: sdqn.yml
  env_kwargs: {action_masking: false}

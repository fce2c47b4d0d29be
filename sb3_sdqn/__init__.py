"""sb3_sdqn: shared, action-masked DQN for Stable-Baselines3 (MODEL.md §10).

Works on any Gymnasium env with a ``Discrete`` action space and a ``Dict`` observation
``{"obs": Box, "action_mask": MultiBinary(n_actions)}`` (plus optional keys) that also exposes
``action_masks()`` (the sb3-contrib protocol). Never imports the domain package ``envs``.
"""

__version__ = "0.1.0"  # the one place: pyproject.toml reads it (``dynamic = ["version"]``)

from sb3_sdqn import ppo  # noqa: F401  (registers MaskedObsPPO with the safe loader)
from sb3_sdqn.callbacks import AtomicCheckpointCallback, InfoMetricsCallback, atomic_save, latest_checkpoint
from sb3_sdqn.dqn import MaskedSharedDQN
from sb3_sdqn.independent import (
    IndependentDQN,
    IndependentDQNPolicy,
    MultiAgentQNetwork,
    PerAgentReplayBuffer,
)
from sb3_sdqn.masking import masked_argmax, masked_max, sample_valid
from sb3_sdqn.policies import MaskedDQNPolicy, MaskedQNetwork, ObsKeysExtractor
from sb3_sdqn.safe_load import SafeLoadError, check_action_space, load_safe

__all__ = [
    "AtomicCheckpointCallback",
    "IndependentDQN",
    "IndependentDQNPolicy",
    "InfoMetricsCallback",
    "MaskedDQNPolicy",
    "MaskedQNetwork",
    "MaskedSharedDQN",
    "MultiAgentQNetwork",
    "ObsKeysExtractor",
    "PerAgentReplayBuffer",
    "SafeLoadError",
    "__version__",
    "atomic_save",
    "check_action_space",
    "latest_checkpoint",
    "load_safe",
    "masked_argmax",
    "masked_max",
    "sample_valid",
]

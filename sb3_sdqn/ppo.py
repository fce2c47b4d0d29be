"""MaskedObsPPO: sb3-contrib's MaskablePPO that also masks when ``predict`` is given no masks."""

from __future__ import annotations

from typing import Any

import numpy as np
from sb3_contrib import MaskablePPO
from sb3_contrib.common.maskable.policies import (
    MaskableActorCriticPolicy,
    MaskableMultiInputActorCriticPolicy,
)

from sb3_sdqn.policies import MASK_KEY
from sb3_sdqn.registry import register_safe
from sb3_sdqn.threads import apply_num_threads, check_num_threads


class MaskedObsPPO(MaskablePPO):
    """``MaskablePPO`` whose ``predict`` takes the mask from ``observation["action_mask"]`` by default.

    Why: training is masked (MaskablePPO asks the env's ``action_masks()``), but rl-zoo3's
    ``EvalCallback`` (via ``evaluate_policy``) and ``enjoy`` call ``model.predict(obs)`` without
    ``action_masks``, so plain MaskablePPO would be evaluated on unmasked actions. An explicit
    ``action_masks`` argument still takes precedence (copied, so a read-only mask such as
    ``env.unwrapped.action_masks()`` raises no torch warning). Everything else is MaskablePPO's.

    Takes every argument of MaskablePPO, plus:

    :param num_threads: torch CPU threads, as ``MaskedSharedDQN``'s (:mod:`sb3_sdqn.threads`):
        ``None`` (default) is one thread on a CPU device, ``n`` sets n, ``-1`` leaves torch's setting.
    """

    def __init__(
        self, policy: Any, env: Any, *args: Any, num_threads: int | None = None, **kwargs: Any
    ) -> None:
        self.num_threads = check_num_threads(num_threads)
        super().__init__(policy, env, *args, **kwargs)

    def _setup_model(self) -> None:
        """Why: apply ``num_threads`` when the model is built or loaded."""
        apply_num_threads(self.num_threads, self.device)
        super()._setup_model()

    def _excluded_save_params(self) -> list[str]:
        """Why: the thread count belongs to the machine, not the model (a load applies its own)."""
        return [*super()._excluded_save_params(), "num_threads"]

    def predict(  # type: ignore[override]
        self,
        observation: np.ndarray | dict[str, np.ndarray],
        state: tuple[np.ndarray, ...] | None = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = False,
        action_masks: np.ndarray | None = None,
    ) -> tuple[np.ndarray, tuple[np.ndarray, ...] | None]:
        if action_masks is None and isinstance(observation, dict):
            action_masks = observation.get(MASK_KEY)
        if action_masks is not None:  # a copy: an env's mask is often read-only, which torch warns about
            action_masks = np.array(action_masks)
        return super().predict(observation, state, episode_start, deterministic, action_masks=action_masks)


# On the safe loader's allow-list, and the default algorithm for these policies (over MaskablePPO).
register_safe(MaskedObsPPO, policies=(MaskableActorCriticPolicy, MaskableMultiInputActorCriticPolicy))

"""MaskedObsPPO: sb3-contrib's MaskablePPO that also masks when ``predict`` is given no masks."""

from __future__ import annotations

import numpy as np
from sb3_contrib import MaskablePPO

from sb3_sdqn.policies import MASK_KEY


class MaskedObsPPO(MaskablePPO):
    """``MaskablePPO`` whose ``predict`` takes the mask from ``observation["action_mask"]`` by default.

    Why: training is masked (MaskablePPO asks the env's ``action_masks()``), but rl-zoo3's
    ``EvalCallback`` (via ``evaluate_policy``) and ``enjoy`` call ``model.predict(obs)`` without
    ``action_masks``, so plain MaskablePPO would be evaluated on unmasked actions. An explicit
    ``action_masks`` argument still takes precedence (copied, so a read-only mask such as
    ``env.unwrapped.action_masks()`` raises no torch warning). Everything else is MaskablePPO's.
    """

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

"""Small, pure helpers for invalid-action masking (MODEL.md §10).

A mask is ``True`` (or non-zero) where an action is valid. Shapes: ``q`` and ``mask`` are
``[batch, n_actions]``. Rows with no valid action never produce ``NaN``: the fill is finite and the
"any valid" test selects a defined fallback, because ``(1 - done) · (−∞) = NaN`` for terminal rows.
"""

from __future__ import annotations

import numpy as np
import torch as th
from gymnasium import spaces


def as_bool_mask(mask: th.Tensor) -> th.Tensor:
    """Return ``mask`` as a bool tensor (the replay buffer stores ``MultiBinary`` as int8)."""
    return mask.bool()


def _penalized(q: th.Tensor, mask: th.Tensor) -> tuple[th.Tensor, float]:
    """``q − big · (1 − mask)``: ``q`` with ``big`` (a quarter of the dtype's max) off invalid actions.

    Adding a finite penalty is exact at valid actions (``q + 0``), about 3x faster on CPU than
    ``th.where`` on a bool mask, and no ``inf`` ever appears, so no ``0 · inf``.
    ``mask`` must be bool or 0/1 (``MultiBinary``).
    """
    big = float(th.finfo(q.dtype).max) / 4
    valid = mask.to(q.dtype, copy=True)  # copy: the in-place ops below must not touch the caller's mask
    return th.add(q, valid.sub_(1.0), alpha=big), big  # [batch, n_actions]


def masked_argmax(q: th.Tensor, mask: th.Tensor | None) -> th.Tensor:
    """Greedy action over the valid actions of each row.

    :param q: action values ``[batch, n_actions]``, finite with ``|q| < big / 2`` (4e37 in float32).
    :param mask: validity ``[batch, n_actions]`` (bool or 0/1), or ``None`` for no masking.
    :return: action indices ``[batch]`` (int64). A row with no valid action falls back to the
        unmasked argmax, so the result is always a real action index.
    """
    if mask is None:
        return q.argmax(dim=1)
    masked_q, big = _penalized(q, mask)
    action = masked_q.argmax(dim=1)  # [batch]
    any_valid = masked_q.gather(1, action.unsqueeze(1)).squeeze(1) > -0.5 * big  # [batch]
    return th.where(any_valid, action, q.argmax(dim=1))


def masked_max(q: th.Tensor, mask: th.Tensor | None) -> th.Tensor:
    """Max of ``q`` over the valid actions of each row (the Bellman target's max, MODEL.md §10 (c)).

    :param q: action values ``[batch, n_actions]``, finite with ``|q| < big / 2`` (4e37 in float32).
    :param mask: validity ``[batch, n_actions]`` (bool or 0/1), or ``None`` for no masking.
    :return: ``[batch]``; exactly 0 for a row with no valid action (never ``NaN`` or ``-inf``).
    """
    if mask is None:
        return q.amax(dim=1)
    masked_q, big = _penalized(q, mask)
    best = masked_q.amax(dim=1)  # [batch]
    return th.where(best > -0.5 * big, best, 0.0)


def sample_valid(
    rng: np.random.Generator | spaces.Discrete, mask: np.ndarray | None, n_actions: int = 0
) -> np.ndarray:
    """Draw one action per row uniformly among the valid ones (exploration, MODEL.md §10 (a)).

    Vectorized: a uniform key per action, invalid keys set to −1, argmax per row.

    :param rng: a ``np.random.Generator`` or a ``Discrete`` space (its seeded ``np_random`` is used,
        as SB3 seeds the action space).
    :param mask: validity ``[batch, n_actions]`` or ``[n_actions]`` (bool or 0/1); ``None`` = all valid
        (then ``n_actions`` or the space gives the width and one row is drawn).
    :param n_actions: number of actions when ``mask`` is ``None`` and ``rng`` is a Generator.
    :return: int64 actions ``[batch]`` (plus the space's ``start``). A row with no valid action draws
        uniformly over all actions.
    """
    start = 0
    if isinstance(rng, spaces.Discrete):
        n_actions, start, rng = int(rng.n), int(rng.start), rng.np_random
    if mask is None:
        if n_actions <= 0:
            raise ValueError(f"n_actions={n_actions}: give a mask, a Discrete space or n_actions >= 1")
        return start + rng.integers(n_actions, size=1)
    mask = np.asarray(mask)
    mask = mask.reshape(-1, mask.shape[-1])  # [batch, n_actions]
    keys = np.where(mask, rng.random(mask.shape), -1.0)  # [batch, n_actions]
    action = keys.argmax(axis=1)
    any_valid = mask.any(axis=1)
    if not any_valid.all():
        action = np.where(any_valid, action, rng.integers(mask.shape[1], size=len(action)))
    return start + action

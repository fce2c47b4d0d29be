"""Q-value heads for a concatenated, block-structured action space: dueling and action branching.

The paper's action space (MODEL.md §6) is the concatenation of one block per cluster size, and
each block is a product of two sub-actions, first-major: ``action = offset_b + i · n_second_b + j``
(for the UAVs: ``i`` the move, ``j`` the power gear). A flat head learns one output per joint action;
217 outputs each see a sliver of the data while the reward is close to additive in move and gear.

:class:`BlockQHead` keeps the joint Q-values (so masking, the masked Bellman max and Double DQN stay
exact and unchanged) but builds them from fewer, better-fed outputs:

- ``branching`` (Tavakoli et al. 2018, here as an additive decomposition of the joint value):
  ``Q(s, b, i, j) = A₁(s, i) + A₂(s, b, j)``, one first-action head shared by every block and one
  second-action head per block. Every transition trains its move's output, whatever its block.
- ``dueling`` (Wang et al. 2016): a value per block plus centred advantages,
  ``Q(s, b, ·) = V(s, b) + (A − mean over the block)``; with ``branching`` each branch is centred.
  The state-dependent level of the reward goes to ``V`` and does not drown the small differences
  between actions (docs/RESULTS.md, "What makes SDQN learn").

The layout is data (``action_blocks``), so this module knows nothing of UAVs.
"""

from __future__ import annotations

from collections.abc import Sequence

import torch as th
from stable_baselines3.common.torch_layers import create_mlp
from torch import nn


def check_action_blocks(action_blocks: Sequence[Sequence[int]], n_actions: int) -> list[tuple[int, int]]:
    """Validate ``action_blocks`` (one ``[n_first, n_second]`` per block) against ``n_actions``.

    :raises ValueError: naming ``action_blocks``, the bad value and what is allowed.
    """
    try:
        blocks = [(int(b[0]), int(b[1])) for b in action_blocks if len(b) == 2] if action_blocks else []
        ok = bool(blocks) and len(blocks) == len(action_blocks) and all(m > 0 and n > 0 for m, n in blocks)
    except (TypeError, ValueError, IndexError):
        ok = False
    if not ok:
        raise ValueError(
            f"action_blocks={action_blocks!r} is invalid: expected a non-empty list of [n_first, n_second] "
            "pairs of positive ints, one per block of the concatenated action space"
        )
    total = sum(m * n for m, n in blocks)
    if total != n_actions:
        raise ValueError(
            f"action_blocks={action_blocks!r} is invalid: the blocks hold {total} actions, the action "
            f"space has {n_actions}"
        )
    return blocks


def _segment_means(segment_of: th.Tensor, n_segments: int) -> th.Tensor:
    """``(n_items, n_segments)`` matrix M with ``x @ M`` the mean of ``x`` over each segment."""
    one_hot = nn.functional.one_hot(segment_of, n_segments).float()  # [n_items, n_segments]
    return one_hot / one_hot.sum(dim=0, keepdim=True)


class BlockQHead(nn.Module):
    """Hidden layers then joint Q-values ``[batch, n_actions]`` of a block-structured action space.

    :param features_dim: input size. :param net_arch: hidden layer widths.
    :param activation_fn: hidden activation. :param n_actions: joint actions.
    :param action_blocks: ``[n_first, n_second]`` per block (first-major within a block); ``None``:
        one block of ``n_actions × 1``.
    :param dueling: value per block + advantages centred over the block (per branch with branching).
    :param branching: first-action head shared by every block (needs equal ``n_first``) plus one
        second-action head per block, added.
    """

    def __init__(
        self,
        features_dim: int,
        net_arch: Sequence[int],
        activation_fn: type[nn.Module],
        n_actions: int,
        action_blocks: Sequence[Sequence[int]] | None = None,
        dueling: bool = False,
        branching: bool = False,
    ) -> None:
        super().__init__()
        blocks = check_action_blocks(action_blocks or [[n_actions, 1]], n_actions)
        if branching and len({m for m, _ in blocks}) != 1:
            raise ValueError(
                f"action_blocks={action_blocks!r} is invalid with branching=True: every block needs the "
                "same n_first (the first-action head is shared by all blocks)"
            )
        self.dueling, self.branching = bool(dueling), bool(branching)
        self.trunk = nn.Sequential(*create_mlp(features_dim, -1, list(net_arch), activation_fn))
        hidden = net_arch[-1] if net_arch else features_dim
        block_of = th.cat([th.full((m * n,), b) for b, (m, n) in enumerate(blocks)])  # [A]
        self.register_buffer("block_of", block_of, persistent=False)
        if self.branching:
            n_first = blocks[0][0]
            second_offsets = th.tensor([0] + [n for _, n in blocks]).cumsum(0)[:-1]
            first_of = th.cat([th.arange(m).repeat_interleave(n) for m, n in blocks])  # [A]
            second_of = th.cat(
                [th.arange(n).repeat(m) + o for (m, n), o in zip(blocks, second_offsets, strict=True)]
            )
            second_block = th.cat([th.full((n,), b) for b, (_, n) in enumerate(blocks)])  # [G]
            self.register_buffer("first_of", first_of, persistent=False)
            self.register_buffer("second_of", second_of, persistent=False)
            self.register_buffer("second_means", _segment_means(second_block, len(blocks)), persistent=False)
            self.register_buffer("second_block", second_block, persistent=False)
            self.first = nn.Linear(hidden, n_first)
            self.second = nn.Linear(hidden, len(second_block))
        else:
            self.advantage = nn.Linear(hidden, n_actions)
            self.register_buffer("action_means", _segment_means(block_of, len(blocks)), persistent=False)
        if self.dueling:
            self.value = nn.Linear(hidden, len(blocks))

    def forward(self, features: th.Tensor) -> th.Tensor:
        hidden = self.trunk(features)  # [batch, hidden]
        if self.branching:
            first, second = self.first(hidden), self.second(hidden)  # [batch, n_first], [batch, G]
            if self.dueling:
                first = first - first.mean(dim=1, keepdim=True)
                second = second - (second @ self.second_means).index_select(1, self.second_block)
            q = first.index_select(1, self.first_of) + second.index_select(1, self.second_of)  # [batch, A]
        else:
            q = self.advantage(hidden)  # [batch, A]
            if self.dueling:
                q = q - (q @ self.action_means).index_select(1, self.block_of)
        if self.dueling:
            q = q + self.value(hidden).index_select(1, self.block_of)
        return q

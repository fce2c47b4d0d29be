"""The concatenated action space: moves × power gears, one block per cluster size (MODEL.md §6).

An action is a 3D move and a power gear (total level ℓ, geometric split ratio ρ). The number of gears
depends on the size n of the UAV's cluster, so the shared network's output is the concatenation of one
block per n = 0..υ (paper §IV-B-3); a UAV's mask is its current block.

Layout (what the env and the policies index with): block n starts at ``offsets[n]`` and is move-major,

    action = offsets[n] + move · max(1, n_gears[n]) + gear,

with ``gear`` the row of :func:`power_gears` (level-major: ℓ₀ρ₀, ℓ₀ρ₁, …). The n = 0 block has one
"gear" per move: level 0 (the UAV transmits nothing), ratio 1. υ = 4, 3 levels × 3 ratios:
7 + 7·3 + 3·(7·9) = 217 actions.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

MOVES = np.array(
    [[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1], [0, 0, 0]], dtype=float
)
"""(7, 3) unit steps: +x, −x, +y, −y, up, down, hover (multiply by the step in m)."""
MOVES.setflags(write=False)
MOVE_NAMES = ("+x", "-x", "+y", "-y", "up", "down", "hover")
N_MOVES = len(MOVES)
UP, DOWN, HOVER = 4, 5, 6
_VERTICAL = np.array([False, False, False, False, True, True, False])


def _check_fractions(name: str, values: Sequence[float]) -> np.ndarray:
    arr = np.asarray(values, dtype=float)
    if arr.ndim != 1 or arr.size == 0 or not np.all((arr > 0) & (arr <= 1)):
        raise ValueError(f"{name}={values!r} is invalid: expected a non-empty list of numbers in (0, 1]")
    return arr


def power_gears(n_users: int, power_levels: Sequence[float], split_ratios: Sequence[float]) -> np.ndarray:
    """Power gears of a cluster of ``n_users``: rows (level_fraction ℓ, split_ratio ρ) (MODEL.md §6).

    n = 0: none, shape (0, 2). n = 1: one row per level with ρ = 1 (a single user takes all of ℓ·P_max).
    n ≥ 2: the level-major product levels × ratios.

    :param n_users: cluster size n ≥ 0.
    :param power_levels: ℓ ∈ (0, 1], fractions of P_max. :param split_ratios: ρ ∈ (0, 1].
    :return: (n_gears, 2) float array.
    """
    if isinstance(n_users, bool) or not isinstance(n_users, int | np.integer) or n_users < 0:
        raise ValueError(f"n_users={n_users!r} is invalid: expected an integer ≥ 0")
    levels = _check_fractions("power_levels", power_levels)
    ratios = _check_fractions("split_ratios", split_ratios)
    if n_users == 0:
        return np.zeros((0, 2))
    if n_users == 1:
        return np.stack([levels, np.ones_like(levels)], axis=1)
    return np.stack([np.repeat(levels, ratios.size), np.tile(ratios, levels.size)], axis=1)


@dataclass(frozen=True, eq=False)
class ActionTable:
    """Decoded action table; every per-action array has length ``n_actions`` (A). Arrays are read-only.

    :ivar max_users_per_uav: υ, the largest cluster size with a block.
    :ivar n_actions: A.
    :ivar offsets: (υ + 2,) int, block n is ``[offsets[n], offsets[n + 1])``.
    :ivar n_gears: (υ + 1,) int, gears of block n (0 for n = 0).
    :ivar cluster_size: (A,) int, the block of each action.
    :ivar move: (A,) int, index into :data:`MOVES`.
    :ivar gear: (A,) int, row of :func:`power_gears` (0 in the n = 0 block).
    :ivar level_fraction: (A,) float, ℓ (0 in the n = 0 block).
    :ivar split_ratio: (A,) float, ρ (1 for n ≤ 1).
    :ivar block_masks: (υ + 1, A) bool, row n is True exactly on block n.
    """

    max_users_per_uav: int
    n_actions: int
    offsets: np.ndarray
    n_gears: np.ndarray
    cluster_size: np.ndarray
    move: np.ndarray
    gear: np.ndarray
    level_fraction: np.ndarray
    split_ratio: np.ndarray
    block_masks: np.ndarray

    @classmethod
    def build(
        cls, max_users_per_uav: int, power_levels: Sequence[float], split_ratios: Sequence[float]
    ) -> ActionTable:
        """Concatenate the blocks n = 0..υ (MODEL.md §6).

        :param max_users_per_uav: υ ≥ 0. :param power_levels: ℓ ∈ (0, 1]. :param split_ratios: ρ ∈ (0, 1].
        """
        if isinstance(max_users_per_uav, bool) or not isinstance(max_users_per_uav, int | np.integer):
            raise ValueError(f"max_users_per_uav={max_users_per_uav!r} is invalid: expected an integer ≥ 0")
        if max_users_per_uav < 0:
            raise ValueError(f"max_users_per_uav={max_users_per_uav!r} is invalid: expected an integer ≥ 0")
        blocks = []
        for n in range(max_users_per_uav + 1):
            gears = power_gears(n, power_levels, split_ratios)
            if n == 0:
                gears = np.array([[0.0, 1.0]])  # moves only; an empty cluster transmits nothing
            n_rows = gears.shape[0]
            blocks.append(
                {
                    "cluster_size": np.full(N_MOVES * n_rows, n),
                    "move": np.repeat(np.arange(N_MOVES), n_rows),  # move-major
                    "gear": np.tile(np.arange(n_rows), N_MOVES),
                    "level_fraction": np.tile(gears[:, 0], N_MOVES),
                    "split_ratio": np.tile(gears[:, 1], N_MOVES),
                }
            )
        sizes = [len(b["move"]) for b in blocks]
        offsets = np.concatenate(([0], np.cumsum(sizes)))
        arrays = {key: np.concatenate([b[key] for b in blocks]) for key in blocks[0]}
        n_actions = int(offsets[-1])
        arrays["block_masks"] = arrays["cluster_size"][None, :] == np.arange(max_users_per_uav + 1)[:, None]
        arrays["offsets"] = offsets
        arrays["n_gears"] = np.array(
            [len(power_gears(n, power_levels, split_ratios)) for n in range(len(sizes))]
        )
        for value in arrays.values():
            value.setflags(write=False)
        return cls(max_users_per_uav=int(max_users_per_uav), n_actions=n_actions, **arrays)

    # ------------------------------------------------------------------ lookups
    def _check_size(self, cluster_size: int) -> int:
        n = int(cluster_size)
        if n != cluster_size or not 0 <= n <= self.max_users_per_uav:
            allowed = f"an integer in [0, {self.max_users_per_uav}]"
            raise ValueError(f"cluster_size={cluster_size!r} is invalid: expected {allowed}")
        return n

    def block(self, cluster_size: int) -> slice:
        """The action indices of block ``cluster_size`` as a slice."""
        n = self._check_size(cluster_size)
        return slice(int(self.offsets[n]), int(self.offsets[n + 1]))

    def mask(self, cluster_size: int, allowed_moves: np.ndarray | None = None) -> np.ndarray:
        """Valid actions of a UAV serving ``cluster_size`` users: its block, optionally minus moves.

        :param allowed_moves: (7,) bool from :func:`allowed_moves`, or ``None`` for all moves.
        :return: (A,) bool, a fresh array.
        """
        row = self.block_masks[self._check_size(cluster_size)]
        if allowed_moves is None:
            return row.copy()
        allowed = np.asarray(allowed_moves, dtype=bool)
        if allowed.shape != (N_MOVES,):
            raise ValueError(f"allowed_moves shape {allowed.shape} is invalid: expected ({N_MOVES},)")
        return row & allowed[self.move]

    def index(self, cluster_size: int, move: int, gear: int) -> int:
        """Action index of (cluster size, move, gear); inverse of :meth:`decode`."""
        n = self._check_size(cluster_size)
        if not 0 <= move < N_MOVES:
            raise ValueError(f"move={move!r} is invalid: expected an integer in [0, {N_MOVES})")
        n_rows = max(int(self.n_gears[n]), 1)
        if not 0 <= gear < n_rows:
            raise ValueError(f"gear={gear!r} is invalid: expected an integer in [0, {n_rows}) for n = {n}")
        return int(self.offsets[n]) + move * n_rows + gear

    def decode(self, action: int) -> tuple[int, int, float, float]:
        """(cluster size, move, level fraction, split ratio) of an action index."""
        if not 0 <= action < self.n_actions:
            raise ValueError(f"action={action!r} is invalid: expected an integer in [0, {self.n_actions})")
        return (
            int(self.cluster_size[action]),
            int(self.move[action]),
            float(self.level_fraction[action]),
            float(self.split_ratio[action]),
        )


# ---------------------------------------------------------------------- moves
def apply_move(
    xyz_m: np.ndarray, move: np.ndarray | int, step_m: float, lower_m: np.ndarray, upper_m: np.ndarray
) -> np.ndarray:
    """New UAV positions after one move; a move that would leave the box becomes hover (paper, MODEL.md §2).

    :param xyz_m: positions (..., 3), m. :param move: (...) int index into :data:`MOVES`, broadcast.
    :param step_m: step length (m). :param lower_m: (3,) box minimum, m. :param upper_m: (3,) box maximum.
    :return: positions (..., 3), a new array.
    """
    xyz = np.asarray(xyz_m, dtype=float)
    moved = xyz + step_m * MOVES[move]  # [..., 3]
    outside = ((moved < lower_m) | (moved > upper_m)).any(axis=-1, keepdims=True)
    return np.where(outside, xyz, moved)


def allowed_moves(
    xyz_m: np.ndarray, step_m: float, lower_m: np.ndarray, upper_m: np.ndarray, flight_dims: int = 3
) -> np.ndarray:
    """Which of the 7 moves stay inside the box (hover always); ``flight_dims == 2`` forbids up/down.

    :param xyz_m: position (3,) or (..., 3), m.
    :return: (7,) or (..., 7) bool.
    """
    if flight_dims not in (2, 3):
        raise ValueError(f"flight_dims={flight_dims!r} is invalid: expected 2 or 3")
    xyz = np.asarray(xyz_m, dtype=float)[..., None, :]  # [..., 1, 3]
    moved = xyz + step_m * MOVES  # [..., 7, 3]
    ok = ((moved >= lower_m) & (moved <= upper_m)).all(axis=-1)  # [..., 7]
    ok[..., HOVER] = True
    if flight_dims == 2:
        ok &= ~_VERTICAL
    return ok

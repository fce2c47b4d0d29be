"""Action table, power gears, masks and moves (MODEL.md §2, §6)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from envs.uav_noma.actions import (
    HOVER,
    MOVES,
    N_MOVES,
    ActionTable,
    allowed_moves,
    apply_move,
    power_gears,
)
from envs.uav_noma.noma import split_power

LEVELS = (1.0, 0.5, 0.25)
RATIOS = (0.25, 0.5, 0.75)
LOWER = np.array([0.0, 0.0, 20.0])
UPPER = np.array([1000.0, 1000.0, 150.0])


@pytest.fixture(scope="module")
def table() -> ActionTable:
    return ActionTable.build(4, LEVELS, RATIOS)


# ---------------------------------------------------------------------- power gears
def test_gear_counts_and_rows():
    assert power_gears(0, LEVELS, RATIOS).shape == (0, 2)
    np.testing.assert_array_equal(power_gears(1, LEVELS, RATIOS), [[1.0, 1.0], [0.5, 1.0], [0.25, 1.0]])
    two = power_gears(2, LEVELS, RATIOS)
    assert two.shape == (9, 2)
    # level-major: (1, .25), (1, .5), (1, .75), (.5, .25), ...
    np.testing.assert_array_equal(two[:4], [[1.0, 0.25], [1.0, 0.5], [1.0, 0.75], [0.5, 0.25]])
    np.testing.assert_array_equal(power_gears(4, LEVELS, RATIOS), two)


def test_gear_split_sums_to_level_and_weakest_gets_most():
    """n = 3, gear (ℓ = 0.5, ρ = 0.25), P_max = 1 W: P^u = 0.5 W, weights (1, 0.25, 0.0625)/1.3125
    → (0.380952, 0.095238, 0.023810) W for ranks 0 (weakest), 1, 2; sum = 0.5 W = ℓ·P_max."""
    level, ratio = power_gears(3, LEVELS, RATIOS)[6 - 3]  # row 3 = (0.5, 0.25)
    assert (level, ratio) == (0.5, 0.25)
    p = split_power(np.array([2, 0, 1]), np.zeros(3, dtype=int), [level * 1.0], [ratio])
    np.testing.assert_allclose(p, [0.0625 / 1.3125 * 0.5, 0.5 / 1.3125, 0.25 / 1.3125 * 0.5])
    np.testing.assert_allclose(p, [0.023810, 0.380952, 0.095238], atol=1e-6)
    assert p.sum() == pytest.approx(0.5)
    assert p[1] > p[2] > p[0]


def test_bad_gear_inputs_raise():
    with pytest.raises(ValueError, match="n_users=-1"):
        power_gears(-1, LEVELS, RATIOS)
    with pytest.raises(ValueError, match="power_levels"):
        power_gears(2, (1.0, 1.5), RATIOS)
    with pytest.raises(ValueError, match="split_ratios"):
        power_gears(2, LEVELS, ())


# ---------------------------------------------------------------------- table
def test_table_size_and_layout(table):
    # 7·1 (n = 0) + 7·3 (n = 1) + 3 · 7·9 (n = 2, 3, 4) = 7 + 21 + 189 = 217.
    assert table.n_actions == 217
    np.testing.assert_array_equal(table.offsets, [0, 7, 28, 91, 154, 217])
    np.testing.assert_array_equal(table.n_gears, [0, 3, 9, 9, 9])
    for name in ("cluster_size", "move", "gear", "level_fraction", "split_ratio"):
        assert getattr(table, name).shape == (217,)
    # Move-major inside a block: action 28 + 2·9 + 4 is n = 2, move +y, gear 4 = (ℓ 0.5, ρ 0.5).
    assert table.decode(28 + 2 * 9 + 4) == (2, 2, 0.5, 0.5)
    # The n = 0 block is the 7 moves at level 0; the n = 1 block has ρ = 1.
    np.testing.assert_array_equal(table.move[:7], np.arange(7))
    assert np.all(table.level_fraction[:7] == 0.0)
    assert np.all(table.split_ratio[7:28] == 1.0)
    assert not table.move.flags.writeable


def test_decode_index_round_trip(table):
    for a in range(table.n_actions):
        n, move, level, ratio = table.decode(a)
        gear = int(table.gear[a])
        assert table.index(n, move, gear) == a
        if n > 0:
            assert (level, ratio) == tuple(power_gears(n, LEVELS, RATIOS)[gear])


def test_mask_is_exactly_the_current_block(table):
    for n in range(5):
        mask = table.mask(n)
        expected = np.zeros(217, dtype=bool)
        expected[table.offsets[n] : table.offsets[n + 1]] = True
        np.testing.assert_array_equal(mask, expected)
        np.testing.assert_array_equal(table.block_masks[n], expected)
        assert table.block(n) == slice(int(table.offsets[n]), int(table.offsets[n + 1]))
    # Block masks partition the actions.
    np.testing.assert_array_equal(table.block_masks.sum(axis=0), np.ones(217))
    # With moves: only hover allowed → 9 actions of block 3, all with move 6.
    only_hover = np.zeros(7, dtype=bool)
    only_hover[HOVER] = True
    mask = table.mask(3, only_hover)
    assert mask.sum() == 9 and np.all(table.move[mask] == HOVER) and np.all(table.cluster_size[mask] == 3)


def test_table_rejects_bad_lookups(table):
    with pytest.raises(ValueError, match="cluster_size=5"):
        table.mask(5)
    with pytest.raises(ValueError, match="gear=9"):
        table.index(2, 0, 9)
    with pytest.raises(ValueError, match="gear=1"):
        table.index(0, 0, 1)
    with pytest.raises(ValueError, match="action=217"):
        table.decode(217)


@settings(max_examples=40, deadline=None)
@given(
    max_users=st.integers(0, 6),
    levels=st.lists(st.sampled_from([1.0, 0.75, 0.5, 0.25, 0.1]), min_size=1, max_size=4),
    ratios=st.lists(st.sampled_from([1.0, 0.8, 0.5, 0.3]), min_size=1, max_size=4),
)
def test_table_general_in_capacity_and_gears(max_users, levels, ratios):
    t = ActionTable.build(max_users, levels, ratios)
    n_l, n_r = len(levels), len(ratios)
    # 7 (n = 0) + 7·L (n = 1) + (υ − 1)·7·L·R (n ≥ 2)
    expected = 7 + (7 * n_l if max_users >= 1 else 0) + max(max_users - 1, 0) * 7 * n_l * n_r
    assert t.n_actions == expected
    np.testing.assert_array_equal(t.block_masks.sum(axis=0), np.ones(expected))
    for n in range(max_users + 1):
        block = t.cluster_size[t.block(n)]
        assert np.all(block == n) and len(block) == 7 * max(len(power_gears(n, levels, ratios)), 1)


# ---------------------------------------------------------------------- moves
def test_apply_move_steps_and_out_of_box_becomes_hover():
    xyz = np.array([[500.0, 500.0, 100.0], [998.0, 0.0, 150.0], [0.0, 1000.0, 20.0]])
    # +x: 500 → 505; +x from 998 → 1003 > 1000 → hover; −x from x = 0 → −5 → hover.
    np.testing.assert_array_equal(
        apply_move(xyz, np.array([0, 0, 1]), 5.0, LOWER, UPPER), [[505.0, 500.0, 100.0], xyz[1], xyz[2]]
    )
    # up from 150 → hover; down from 20 → hover; down from 100 → 95.
    np.testing.assert_array_equal(
        apply_move(xyz, np.array([5, 4, 5]), 5.0, LOWER, UPPER), [[500.0, 500.0, 95.0], xyz[1], xyz[2]]
    )
    # Landing exactly on the boundary is allowed: x = 995 + 5 = 1000.
    np.testing.assert_array_equal(
        apply_move(np.array([995.0, 3.0, 50.0]), 0, 5.0, LOWER, UPPER), [1000.0, 3.0, 50.0]
    )
    # All 7 moves of one UAV at once (the candidate batch): rows are xyz + 5·MOVES.
    centre = np.array([500.0, 500.0, 100.0])
    np.testing.assert_array_equal(
        apply_move(np.broadcast_to(centre, (7, 3)), np.arange(7), 5.0, LOWER, UPPER), centre + 5.0 * MOVES
    )


def test_allowed_moves_in_corners_and_2d():
    # Corner (0, 0) at the floor: −x, −y, down leave the box.
    np.testing.assert_array_equal(
        allowed_moves(np.array([0.0, 0.0, 20.0]), 5.0, LOWER, UPPER, 3), [1, 0, 1, 0, 1, 0, 1]
    )
    # Opposite top corner (1000, 1000, 150): +x, +y, up leave it.
    np.testing.assert_array_equal(
        allowed_moves(np.array([1000.0, 1000.0, 150.0]), 5.0, LOWER, UPPER, 3), [0, 1, 0, 1, 0, 1, 1]
    )
    # 2D in the middle: only the vertical moves are masked.
    np.testing.assert_array_equal(
        allowed_moves(np.array([500.0, 500.0, 100.0]), 5.0, LOWER, UPPER, 2), [1, 1, 1, 1, 0, 0, 1]
    )
    # 2D in the corner: horizontal out-of-box moves and vertical moves masked; hover stays.
    np.testing.assert_array_equal(
        allowed_moves(np.array([0.0, 1000.0, 100.0]), 5.0, LOWER, UPPER, 2), [1, 0, 0, 1, 0, 0, 1]
    )
    # Batched positions give (..., 7).
    assert allowed_moves(np.full((4, 2, 3), 50.0), 5.0, LOWER, UPPER).shape == (4, 2, 7)
    with pytest.raises(ValueError, match="flight_dims=1"):
        allowed_moves(np.zeros(3), 5.0, LOWER, UPPER, 1)


@settings(max_examples=60, deadline=None)
@given(
    x=st.floats(0, 1000),
    y=st.floats(0, 1000),
    z=st.floats(20, 150),
    move=st.integers(0, N_MOVES - 1),
)
def test_moves_stay_in_the_box_and_agree_with_allowed_moves(x, y, z, move):
    xyz = np.array([x, y, z])
    moved = apply_move(xyz, move, 5.0, LOWER, UPPER)
    assert np.all(moved >= LOWER) and np.all(moved <= UPPER)
    ok = allowed_moves(xyz, 5.0, LOWER, UPPER, 3)[move]
    np.testing.assert_array_equal(moved, xyz + 5.0 * MOVES[move] if ok else xyz)

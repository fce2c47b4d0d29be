"""NOMA/OMA rates, SIC order and the power split (MODEL.md §5, §6).

Hand-computed cases use N = 1 W, B = 1000 Hz and simple gains so every SINR is a fraction.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from envs.uav_noma.actions import power_gears
from envs.uav_noma.channel import draw_fading, mean_channel_gain
from envs.uav_noma.noma import (
    decoding_rank,
    equivalent_gain,
    noma_rates_bps,
    oma_rates_bps,
    split_power,
    uav_total_power_w,
    user_rates_bps,
)

B_HZ = 1000.0
N_W = 1.0


def rate(sinr: float, bandwidth_hz: float = B_HZ) -> float:
    return bandwidth_hz * math.log2(1.0 + sinr)


# Two UAVs; UAV 0 serves users 0 and 1 (2-user cluster), UAV 1 serves user 2 (1-user cluster).
GAIN_2 = np.array([[4.0, 1.0, 0.5], [1.0, 0.25, 2.0]])  # [U=2, K=3], g[u, k]
SERVING_2 = np.array([0, 0, 1])

# Two UAVs; UAV 0 serves users 0, 1, 2 (3-user cluster), UAV 1 serves user 3.
GAIN_3 = np.array([[4.0, 2.0, 1.0, 1.0], [3.0, 0.0, 0.25, 5.0]])  # [U=2, K=4]
SERVING_3 = np.array([0, 0, 0, 1])


def test_two_user_cluster_with_inter_cluster_interference():
    """P_max = 2 W, ℓ = 0.5 → P^0 = P^1 = 1 W; ρ = 0.5.

    G_0 = 4/(1·1 + 1) = 2, G_1 = 1/(1·0.25 + 1) = 0.8 → user 1 is weaker (rank 0), user 0 rank 1.
    Split w ∝ (ρ^0, ρ^1) = (1, 0.5)/1.5 → P_1 = 2/3 W, P_0 = 1/3 W.
    SINR_1 = (2/3)·1 / ((1/3)·1 + 1·0.25 + 1) = (2/3)/(19/12) = 8/19   (user 0's signal remains, own gain 1)
    SINR_0 = (1/3)·4 / (1·1 + 1) = 2/3                                (user 1 cancelled by SIC)
    SINR_2 = 1·2 / (1·0.5 + 1) = 4/3                                  (alone; interference from UAV 0's 1 W)
    """
    rates = user_rates_bps("noma", GAIN_2, SERVING_2, [0.5, 0.5], [0.5, 1.0], 2.0, N_W, B_HZ)
    np.testing.assert_allclose(rates, [rate(2 / 3), rate(8 / 19), rate(4 / 3)], rtol=1e-12)
    # = 1000·log2(5/3) = 736.966, 1000·log2(27/19) = 506.960, 1000·log2(7/3) = 1222.392
    np.testing.assert_allclose(rates, [736.965594, 506.959989, 1222.392421], atol=1e-5)


def test_three_user_cluster_where_interference_flips_the_order():
    """P^0 = P^1 = 1 W (ℓ = 1, P_max = 1), ρ = 0.5.

    Raw own gains in cluster 0: g = (4, 2, 1) → raw order user 2 < user 1 < user 0.
    G_0 = 4/(1·3 + 1) = 1, G_1 = 2/(0 + 1) = 2, G_2 = 1/(0.25 + 1) = 0.8 → order user 2 < user 0 < user 1:
    UAV 1's interference (gain 3 at user 0) makes the raw-strongest user 0 the middle one.
    Split (1, 0.5, 0.25)/1.75: rank 0 (user 2) 4/7 W, rank 1 (user 0) 2/7 W, rank 2 (user 1) 1/7 W.
    SINR_2 = (4/7)·1 / ((2/7 + 1/7)·1 + 0.25 + 1) = (4/7)/(47/28) = 16/47
    SINR_0 = (2/7)·4 / ((1/7)·4 + 3 + 1) = (8/7)/(32/7) = 1/4
    SINR_1 = (1/7)·2 / (0 + 1) = 2/7
    SINR_3 = 1·5 / (1·1 + 1) = 5/2
    """
    g_eq = equivalent_gain(GAIN_3, SERVING_3, np.array([1.0, 1.0]), N_W)
    np.testing.assert_allclose(g_eq, [1.0, 2.0, 0.8, 2.5])
    np.testing.assert_array_equal(decoding_rank(g_eq, SERVING_3), [1, 2, 0, 0])
    np.testing.assert_array_equal(decoding_rank(GAIN_3[SERVING_3, np.arange(4)], SERVING_3), [2, 1, 0, 0])

    rates = user_rates_bps("noma", GAIN_3, SERVING_3, [1.0, 1.0], [0.5, 0.5], 1.0, N_W, B_HZ)
    expected = [rate(1 / 4), rate(2 / 7), rate(16 / 47), rate(5 / 2)]
    np.testing.assert_allclose(rates, expected, rtol=1e-12)
    # = 1000·log2(5/4) = 321.928, 1000·log2(9/7) = 362.570, 1000·log2(63/47) = 422.691,
    #   1000·log2(7/2) = 1807.355
    np.testing.assert_allclose(rates, [321.928095, 362.570079, 422.691072, 1807.354922], atol=1e-5)
    # The same powers given directly reproduce the rates (order and P^s recomputed inside).
    user_power = np.array([2 / 7, 1 / 7, 4 / 7, 1.0])
    np.testing.assert_allclose(noma_rates_bps(GAIN_3, SERVING_3, user_power, N_W, B_HZ), expected, rtol=1e-12)


def test_oma_rates_by_hand():
    """Same gears as the 2-user case (P_0 = 1/3, P_1 = 2/3, P_2 = 1 W); cluster 0 splits B into 2 × 500 Hz.

    SINR_0 = (1/3)·4 / ((1 + 1)/2) = 4/3            → 500·log2(7/3)   = 611.196
    SINR_1 = (2/3)·1 / ((0.25 + 1)/2) = 16/15       → 500·log2(31/15) = 523.653
    SINR_2 = 1·2 / (0.5 + 1) = 4/3 (the whole band) → 1000·log2(7/3)  = 1222.392
    """
    rates = user_rates_bps("oma", GAIN_2, SERVING_2, [0.5, 0.5], [0.5, 1.0], 2.0, N_W, B_HZ)
    expected = [rate(4 / 3, 500.0), rate(16 / 15, 500.0), rate(4 / 3)]
    np.testing.assert_allclose(rates, expected, rtol=1e-12)
    np.testing.assert_allclose(rates, [611.196211, 523.652857, 1222.392421], atol=1e-5)
    np.testing.assert_allclose(oma_rates_bps(GAIN_2, SERVING_2, [1 / 3, 2 / 3, 1.0], N_W, B_HZ), expected)


def test_single_user_cluster_gets_the_whole_level_in_both_schemes():
    # One UAV, one user: P = ℓ·P_max = 0.25·4 = 1 W, SINR = 1·3/1 = 3 → 1000·log2(4) = 2000 bit/s.
    for access in ("noma", "oma"):
        rates = user_rates_bps(access, np.array([[3.0]]), np.array([0]), [0.25], [0.75], 4.0, N_W, B_HZ)
        np.testing.assert_allclose(rates, [2000.0])


def test_empty_cluster_transmits_nothing():
    """A third UAV with no users and strong links to everyone changes no rate: it sends 0 W."""
    gain = np.vstack([GAIN_2, [[50.0, 50.0, 50.0]]])  # [U=3, K=3]
    np.testing.assert_array_equal(
        uav_total_power_w([0.5, 0.5, 1.0], np.array([2, 1, 0]), 2.0), [1.0, 1.0, 0.0]
    )
    with_empty = user_rates_bps("noma", gain, SERVING_2, [0.5, 0.5, 1.0], [0.5, 1.0, 0.5], 2.0, N_W, B_HZ)
    without = user_rates_bps("noma", GAIN_2, SERVING_2, [0.5, 0.5], [0.5, 1.0], 2.0, N_W, B_HZ)
    np.testing.assert_allclose(with_empty, without, rtol=1e-12)


def test_zero_power_user_gets_zero_rate_and_no_interference():
    # UAV 1 at level 0: user 2 gets 0 bit/s and user 0 now sees only noise: SINR_0 = (1/3)·4/1 = 4/3.
    rates = user_rates_bps("noma", GAIN_2, SERVING_2, [0.5, 0.0], [0.5, 1.0], 2.0, N_W, B_HZ)
    assert rates[2] == 0.0
    assert rates[0] == pytest.approx(rate(4 / 3))


def test_equal_equivalent_gains_break_ties_by_user_index():
    # Users 0 and 1 identical: user 0 (lower index) is decoded first and gets the larger share 2/3.
    gain = np.array([[1.0, 1.0]])
    serving = np.array([0, 0])
    np.testing.assert_array_equal(decoding_rank(np.array([2.0, 2.0]), serving), [0, 1])
    p = split_power(np.array([0, 1]), serving, np.array([1.0]), np.array([0.5]))
    np.testing.assert_allclose(p, [2 / 3, 1 / 3])
    # SINR_0 = (2/3)/(1/3 + 1) = 1/2; SINR_1 = (1/3)/1 = 1/3.
    rates = user_rates_bps("noma", gain, serving, [1.0], [0.5], 1.0, N_W, B_HZ)
    np.testing.assert_allclose(rates, [rate(1 / 2), rate(1 / 3)])


def test_split_power_by_hand():
    # ranks (1, 2, 0) in one cluster, ρ = 0.5: (0.5, 0.25, 1)/1.75 = (2/7, 1/7, 4/7); ρ = 1: equal thirds.
    serving = np.array([0, 0, 0])
    np.testing.assert_allclose(split_power(np.array([1, 2, 0]), serving, [1.0], [0.5]), [2 / 7, 1 / 7, 4 / 7])
    np.testing.assert_allclose(split_power(np.array([1, 2, 0]), serving, [3.0], [1.0]), [1.0, 1.0, 1.0])


def test_more_interference_can_raise_a_rate_when_it_flips_the_order():
    """Monotonicity holds at a fixed SIC order only: the order (and so the gear's split) follows G.

    Cluster 0 = users 0, 1 (g = 1, 1.2), UAV 1 serves user 2; all P^u = 1 W, ρ = 0.5, N = 1.
    Before: G = (1, 1.2) → user 1 strong, P_1 = 1/3: SINR_1 = (1/3)·1.2/1 = 0.4.
    UAV 1 → user 1 gain 0 → 0.3: G_1 = 1.2/1.3 = 0.923 < 1 → user 1 weak, P_1 = 2/3:
    SINR_1 = (2/3)·1.2 / ((1/3)·1.2 + 0.3 + 1) = 0.8/1.7 = 0.470588 > 0.4.
    """
    before = np.array([[1.0, 1.2, 0.0], [0.0, 0.0, 1.0]])
    after = before.copy()
    after[1, 1] = 0.3
    serving = np.array([0, 0, 1])
    r_before = user_rates_bps("noma", before, serving, [1.0, 1.0], [0.5, 1.0], 1.0, N_W, B_HZ)
    r_after = user_rates_bps("noma", after, serving, [1.0, 1.0], [0.5, 1.0], 1.0, N_W, B_HZ)
    assert r_before[1] == pytest.approx(rate(0.4))
    assert r_after[1] == pytest.approx(rate(0.8 / 1.7))
    assert r_after[1] > r_before[1]


def test_bad_inputs_raise_with_the_value():
    with pytest.raises(ValueError, match="access='fdma'"):
        user_rates_bps("fdma", GAIN_2, SERVING_2, [1, 1], [0.5, 1], 1.0, N_W, B_HZ)
    with pytest.raises(ValueError, match="serving"):
        user_rates_bps("noma", GAIN_2, np.array([0, 0, 2]), [1, 1], [0.5, 1], 1.0, N_W, B_HZ)
    with pytest.raises(ValueError, match="gain shape"):
        user_rates_bps("noma", GAIN_2[:, :2], SERVING_2, [1, 1], [0.5, 1], 1.0, N_W, B_HZ)
    with pytest.raises(ValueError, match="noise_w=0"):
        noma_rates_bps(GAIN_2, SERVING_2, [1, 1, 1], 0, B_HZ)


# ---------------------------------------------------------------------- properties
@st.composite
def states(draw, max_uavs=4, max_users=10):
    """A random association, gains (zeros and extremes included), gears and noise."""
    n_uavs = draw(st.integers(1, max_uavs))
    n_users = draw(st.integers(1, max_users))
    serving = np.array(draw(st.lists(st.integers(0, n_uavs - 1), min_size=n_users, max_size=n_users)))
    gain = draw(hnp.arrays(float, (n_uavs, n_users), elements=st.floats(0.0, 1e3)))
    level = draw(hnp.arrays(float, n_uavs, elements=st.floats(0.0, 1.0)))
    ratio = draw(hnp.arrays(float, n_uavs, elements=st.floats(1e-3, 1.0)))
    noise = draw(st.floats(1e-15, 10.0))
    return gain, serving, level, ratio, noise


def _random_physical_state(seed: int, n_uavs: int, n_users: int):
    """Gains from the real channel at random geometry (continuous values: no ties)."""
    rng = np.random.default_rng(seed)
    uav = np.column_stack([rng.uniform(0, 1000, (n_uavs, 2)), rng.uniform(20, 150, n_uavs)])
    users = rng.uniform(0, 1000, (n_users, 2))
    gain = draw_fading(rng, (n_uavs, n_users)) * mean_channel_gain(uav, users, 2e9)
    serving = rng.integers(0, n_uavs, n_users)
    return rng, gain, serving, rng.uniform(0, 1, n_uavs), rng.uniform(0.1, 1, n_uavs)


@settings(max_examples=80, deadline=None)
@given(state=states(), access=st.sampled_from(["noma", "oma"]))
def test_rates_are_finite_and_nonnegative(state, access):
    gain, serving, level, ratio, noise = state
    rates = user_rates_bps(access, gain, serving, level, ratio, 0.79, noise, 15e3)
    assert rates.shape == serving.shape
    assert np.all(np.isfinite(rates)) and np.all(rates >= 0)
    # The step-by-step path (P^u → G → rank → split → rates from user powers) is just as safe.
    p_uav = uav_total_power_w(level, np.bincount(serving, minlength=len(level)), 0.79)
    rank = decoding_rank(equivalent_gain(gain, serving, p_uav, noise), serving)
    powers = split_power(rank, serving, p_uav, ratio)
    direct = (noma_rates_bps if access == "noma" else oma_rates_bps)(gain, serving, powers, noise, 15e3)
    assert np.all(np.isfinite(direct)) and np.all(direct >= 0)


@settings(max_examples=40, deadline=None)
@given(n=st.integers(1, 8), seed=st.integers(0, 2**32 - 1))
def test_every_gear_keeps_total_power_at_its_level_and_weakest_gets_most(n, seed):
    """Σ_k P_k = ℓ·P_max ≤ P_max (constraint 18e) and power is non-increasing in rank, for every gear."""
    rng = np.random.default_rng(seed)
    serving = np.zeros(n, dtype=int)
    rank = rng.permutation(n)
    p_max = 0.794
    for level, ratio in power_gears(n, (1.0, 0.5, 0.25), (0.25, 0.5, 0.75)):
        p = split_power(rank, serving, uav_total_power_w([level], [n], p_max), [ratio])
        assert p.sum() == pytest.approx(level * p_max, rel=1e-12)
        assert p.sum() <= p_max * (1 + 1e-12)
        by_rank = p[np.argsort(rank)]  # weakest first
        assert np.all(np.diff(by_rank) < 0)  # strictly: ρ < 1 for n ≥ 2 (n = 1 has nothing to compare)


@settings(max_examples=30, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    n_uavs=st.integers(1, 5),
    n_users=st.integers(1, 12),
    n_candidates=st.integers(1, 9),
    access=st.sampled_from(["noma", "oma"]),
)
def test_batched_candidates_equal_a_reference_loop(seed, n_uavs, n_users, n_candidates, access):
    """One call over a (n, U, K) batch equals n separate calls (the SB3-style reference loop)."""
    rng, gain, serving, level, ratio = _random_physical_state(seed, n_uavs, n_users)
    u = int(rng.integers(n_uavs))  # the acting UAV: its row, level and ratio vary per candidate
    gains = np.repeat(gain[None], n_candidates, axis=0)
    gains[:, u, :] *= rng.uniform(0.1, 10.0, (n_candidates, n_users))
    levels = np.repeat(level[None], n_candidates, axis=0)
    levels[:, u] = rng.choice([1.0, 0.5, 0.25], n_candidates)
    ratios = np.repeat(ratio[None], n_candidates, axis=0)
    ratios[:, u] = rng.choice([0.25, 0.5, 0.75], n_candidates)
    args = (1.0, 1.5e-9, 15e3)
    batched = user_rates_bps(access, gains, serving, levels, ratios, *args)
    loop = np.stack(
        [user_rates_bps(access, gains[i], serving, levels[i], ratios[i], *args) for i in range(n_candidates)]
    )
    assert batched.shape == (n_candidates, n_users)
    np.testing.assert_allclose(batched, loop, rtol=1e-12, atol=0)
    # Broadcasting: the same gains for every candidate given once.
    shared = user_rates_bps(access, gain, serving, levels, ratios, *args)
    loop = np.stack(
        [user_rates_bps(access, gain, serving, levels[i], ratios[i], *args) for i in range(n_candidates)]
    )
    np.testing.assert_allclose(shared, loop, rtol=1e-12, atol=0)


@settings(max_examples=60, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    n_uavs=st.integers(2, 4),
    n_users=st.integers(1, 10),
    factor=st.floats(1.0, 3.0),
    access=st.sampled_from(["noma", "oma"]),
)
def test_more_interference_never_raises_a_rate_at_a_fixed_order(seed, n_uavs, n_users, factor, access):
    """Scale up one interfering link and the noise; whenever the SIC order is unchanged, no rate rises.

    (An order flip can raise a rate, see test_more_interference_can_raise_a_rate_when_it_flips_the_order.)
    """
    rng, gain, serving, level, ratio = _random_physical_state(seed, n_uavs, n_users)
    k = int(rng.integers(n_users))
    s = (int(serving[k]) + 1 + int(rng.integers(n_uavs - 1))) % n_uavs  # any UAV but k's own
    louder = gain.copy()
    louder[s, k] *= factor
    p_uav = uav_total_power_w(level, np.bincount(serving, minlength=n_uavs), 1.0)
    for new_gain, new_noise in ((louder, 1.5e-9), (gain, 1.5e-9 * factor)):
        before_rank = decoding_rank(equivalent_gain(gain, serving, p_uav, 1.5e-9), serving)
        after_rank = decoding_rank(equivalent_gain(new_gain, serving, p_uav, new_noise), serving)
        assume(np.array_equal(before_rank, after_rank))
        before = user_rates_bps(access, gain, serving, level, ratio, 1.0, 1.5e-9, 15e3)
        after = user_rates_bps(access, new_gain, serving, level, ratio, 1.0, new_noise, 15e3)
        assert np.all(after <= before * (1 + 1e-12))


@settings(max_examples=40, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    n_uavs=st.integers(1, 4),
    n_users=st.integers(1, 12),
    access=st.sampled_from(["noma", "oma"]),
)
def test_permuting_users_permutes_rates(seed, n_uavs, n_users, access):
    rng, gain, serving, level, ratio = _random_physical_state(seed, n_uavs, n_users)
    perm = rng.permutation(n_users)
    args = (level, ratio, 1.0, 1.5e-9, 15e3)
    rates = user_rates_bps(access, gain, serving, *args)
    permuted = user_rates_bps(access, gain[:, perm], serving[perm], *args)
    np.testing.assert_allclose(permuted, rates[perm], rtol=1e-12)
    # Relabelling the UAVs changes nothing either.
    uav_perm = rng.permutation(n_uavs)
    inverse = np.argsort(uav_perm)
    relabelled = user_rates_bps(
        access, gain[uav_perm], inverse[serving], level[uav_perm], ratio[uav_perm], 1.0, 1.5e-9, 15e3
    )
    np.testing.assert_allclose(relabelled, rates, rtol=1e-12)


@settings(max_examples=60, deadline=None)
@given(
    shape=st.sampled_from([(1, 1, 7), (2, 3, 5), (3, 6, 63), (4, 9, 21)]),
    access=st.sampled_from(["noma", "oma"]),
    seed=st.integers(0, 2**16),
    ties=st.booleans(),
    empty=st.booleans(),
)
def test_acting_uav_rates_equal_the_generic_batch(shape, access, seed, ties, empty):
    """The O(n·K) fast path of the env equals user_rates_bps on the equivalent (n, U, K) batch."""
    from envs.uav_noma.noma import acting_uav_rates_bps

    n_uavs, n_users, n = shape
    rng = np.random.default_rng(seed)
    serving = rng.integers(0, n_uavs, n_users)
    if empty and n_uavs > 1:
        serving[serving == 0] = 1  # UAV 0 serves nobody
    gain = rng.exponential(size=(n_uavs, n_users)) * 10 ** rng.uniform(-12, -7, (n_uavs, n_users))
    uav_gain = rng.exponential(size=(n, n_users)) * 1e-9
    if ties and n_users > 1:
        gain[:, 1], uav_gain[:, 1] = gain[:, 0], uav_gain[:, 0]
    level, ratio = rng.choice([1, 0.5, 0.25], n_uavs), rng.choice([0.25, 0.5, 0.75], n_uavs)
    uav_level, uav_ratio = rng.choice([1, 0.5, 0.25], n), rng.choice([0.25, 0.5, 0.75], n)
    u = int(rng.integers(n_uavs))
    batch_gain = np.repeat(gain[None], n, 0)
    batch_gain[:, u] = uav_gain
    batch_level, batch_ratio = np.repeat(level[None], n, 0), np.repeat(ratio[None], n, 0)
    batch_level[:, u], batch_ratio[:, u] = uav_level, uav_ratio
    args = (0.79, 1.5e-9, 15e3)
    reference = user_rates_bps(access, batch_gain, serving, batch_level, batch_ratio, *args)
    fast = acting_uav_rates_bps(access, gain, serving, level, ratio, u, uav_gain, uav_level, uav_ratio, *args)
    np.testing.assert_allclose(fast, reference, rtol=1e-12, atol=1e-12)

"""Weighted K-means association with capacity repair (Algorithm 1, MODEL.md §9)."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from envs.uav_noma.clustering import Clustering, cluster_users


def xy(*x: float, y: float = 0.0) -> np.ndarray:
    """Points on the line y = const, for 1D-like hand-checkable layouts."""
    return np.stack([np.asarray(x, float), np.full(len(x), y)], axis=1)


def assert_valid(c: Clustering, n_users: int, n_uavs: int, capacity: int) -> None:
    assert (
        c.serving.shape == (n_users,) and c.sizes.shape == (n_uavs,) and c.centroids_xy_m.shape == (n_uavs, 2)
    )
    assert np.all((c.serving >= 0) & (c.serving < n_uavs))  # every user in exactly one cluster
    np.testing.assert_array_equal(np.bincount(c.serving, minlength=n_uavs), c.sizes)
    assert c.sizes.sum() == n_users
    assert c.sizes.max(initial=0) <= capacity


@st.composite
def layouts(draw: st.DrawFn) -> tuple[np.ndarray, np.ndarray, int, int]:
    n_uavs = draw(st.integers(1, 5))
    capacity = draw(st.integers(1, 5))
    n_users = draw(st.integers(1, n_uavs * capacity))
    # A coarse grid of coordinates makes coincident points (the degenerate case) common.
    coord = st.one_of(st.floats(0, 1000), st.sampled_from([0.0, 500.0, 1000.0]))
    users = draw(arrays(float, (n_users, 2), elements=coord))
    uavs = draw(arrays(float, (n_uavs, 2), elements=coord))
    return users, uavs, capacity, draw(st.integers(0, 2**32 - 1))


@settings(max_examples=60, deadline=None)
@given(layout=layouts())
def test_capacity_and_partition(layout: tuple[np.ndarray, np.ndarray, int, int]) -> None:
    users, uavs, capacity, seed = layout
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no warning leaks, even with coincident points
        c = cluster_users(users, uavs, capacity, uav_weight=2.0, seed=seed)
    assert_valid(c, len(users), len(uavs), capacity)


@settings(max_examples=30, deadline=None)
@given(layout=layouts())
def test_equal_mode_exact_sizes(layout: tuple[np.ndarray, np.ndarray, int, int]) -> None:
    users, uavs, capacity, seed = layout
    users = np.resize(users, (len(uavs) * capacity, 2))  # K = U·(K/U): equal-cluster mode
    c = cluster_users(users, uavs, capacity, seed=seed)
    np.testing.assert_array_equal(c.sizes, capacity)


@settings(max_examples=20, deadline=None)
@given(layout=layouts())
def test_deterministic_for_a_seed(layout: tuple[np.ndarray, np.ndarray, int, int]) -> None:
    users, uavs, capacity, seed = layout
    a = cluster_users(users, uavs, capacity, seed=seed)
    b = cluster_users(users.copy(), uavs.copy(), capacity, seed=seed)
    np.testing.assert_array_equal(a.serving, b.serving)
    np.testing.assert_array_equal(a.centroids_xy_m, b.centroids_xy_m)


def test_uav_weight_pulls_centroid() -> None:
    # Users at x = 0, 10 and 1000, 1010; UAV0 at x = 100, UAV1 at x = 900 (y = 0).
    users, uavs = xy(0, 10, 1000, 1010), xy(100, 900)
    c = cluster_users(users, uavs, capacity=2, uav_weight=2.0, seed=0)
    np.testing.assert_array_equal(c.serving, [0, 0, 1, 1])
    # Weighted means: (0 + 10 + 2·100) / 4 = 52.5 and (1000 + 1010 + 2·900) / 4 = 952.5.
    np.testing.assert_allclose(c.centroids_xy_m, [[52.5, 0], [952.5, 0]])
    c = cluster_users(users, uavs, capacity=2, uav_weight=1e-6, seed=0)
    # Negligible UAV weight: the user means 5 and 1005.
    np.testing.assert_allclose(c.centroids_xy_m, [[5, 0], [1005, 0]], atol=1e-3)


def test_lsa_matches_clusters_to_nearest_uav() -> None:
    # Three groups of two users; the UAVs are listed in another order than the groups.
    users = np.array([[100, 100], [110, 90], [900, 100], [890, 110], [500, 900], [510, 910]], float)
    uavs = np.array([[500, 850], [120, 100], [880, 120]], float)
    c = cluster_users(users, uavs, capacity=4, seed=3)
    np.testing.assert_array_equal(c.serving, [1, 1, 2, 2, 0, 0])
    np.testing.assert_array_equal(c.sizes, [2, 2, 2])
    # Centroid of UAV1's cluster: ((100 + 110 + 2·120) / 4, (100 + 90 + 2·100) / 4) = (112.5, 97.5).
    np.testing.assert_allclose(c.centroids_xy_m[1], [112.5, 97.5])


def test_repair_moves_farthest_user_to_nearest_cluster_with_room() -> None:
    # Cluster A: users 0, 10, 40 and UAV0 at 10 → centroid (0 + 10 + 40 + 2·10) / 5 = 14.
    # Cluster B: user and UAV1 at 200; cluster C: user and UAV2 at −1000.
    users, uavs = xy(0, 10, 40, 200, -1000), xy(10, 200, -1000)
    c = cluster_users(users, uavs, capacity=3, seed=0)
    np.testing.assert_array_equal(c.serving, [0, 0, 0, 1, 2])  # no repair needed
    np.testing.assert_allclose(c.centroids_xy_m[:, 0], [14, 200, -1000])
    c = cluster_users(users, uavs, capacity=2, seed=0)
    # A is one over: its farthest user is x = 40 (|40 − 14| = 26 > 14 > 4); B (160 m) is nearer than C.
    np.testing.assert_array_equal(c.serving, [0, 0, 1, 1, 2])
    np.testing.assert_array_equal(c.sizes, [2, 2, 1])


def test_all_users_at_origin_no_warning() -> None:
    users = np.full((6, 2), 500.0)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        stacked = cluster_users(users, np.full((3, 2), 500.0), capacity=2, seed=1)  # 1 distinct point
        spread = cluster_users(
            users, np.array([[400, 500], [500, 500], [620, 500]], float), capacity=4, seed=1
        )
    np.testing.assert_array_equal(stacked.sizes, [2, 2, 2])
    np.testing.assert_allclose(stacked.centroids_xy_m, 500.0)
    # Users and UAV1 coincide: all users join UAV1 (4, its capacity), the other two go to the nearer UAV0.
    np.testing.assert_array_equal(spread.sizes, [2, 4, 0])


def test_bad_input() -> None:
    with pytest.raises(ValueError, match="capacity"):
        cluster_users(np.zeros((7, 2)), np.zeros((3, 2)), capacity=2)  # 7 > 3·2
    with pytest.raises(ValueError, match="uav_xy_m"):
        cluster_users(np.zeros((2, 2)), np.zeros((3, 3)), capacity=2)
    with pytest.raises(ValueError, match="uav_weight"):
        cluster_users(np.zeros((2, 2)), np.zeros((3, 2)), capacity=2, uav_weight=0.0)

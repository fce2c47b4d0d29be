"""UAV–user association: weighted K-means with a capacity repair (paper Algorithm 1, MODEL.md §9).

The K users (weight 1) and the U UAV positions (weight ``uav_weight``, paper φ_UAV = 2·φ_User) are
clustered together on xy into U clusters, so a cluster forms around a UAV as well as around its users.
Clusters are matched one-to-one to UAVs by ``scipy.optimize.linear_sum_assignment`` on the UAV–centroid
distance. The repair then moves, while a cluster exceeds its capacity, its user farthest from the centroid
to the nearest cluster (user–centroid distance) that still has room. Equal-cluster mode is capacity K/U:
sizes never exceed K/U and sum to K, so each is exactly K/U.
"""

from __future__ import annotations

import functools
import warnings
from dataclasses import dataclass

import numpy as np
import sklearn
from scipy.optimize import linear_sum_assignment
from sklearn.cluster import KMeans
from sklearn.exceptions import ConvergenceWarning
from threadpoolctl import ThreadpoolController  # a scikit-learn dependency

__all__ = ["Clustering", "cluster_users"]

N_INIT = 3
"""Default K-means restarts (k-means++ seeding each; the paper's Algorithm 1 is a single random start).
Measured on 100 street layouts at t = 60/120 s, SSE above the best of 50 restarts, (U, K) = (3, 6) / (10, 50):
1 restart 16 % / 11 %, 3 restarts 3.6 % / 5.4 %, 10 restarts 0.6 % / 1.8 %; time at (3, 6) 0.8 / 1.3 / 2.9 ms.
Three remove most of the single-start loss at half the cost of ten; clustering runs only at t = 0, 60, 120,
so pass a larger ``n_init`` where cluster quality matters more than a few ms."""


@dataclass(frozen=True, eq=False)
class Clustering:
    """Result of :func:`cluster_users`.

    :param serving: (K,) int, index of the UAV serving each user.
    :param centroids_xy_m: (U, 2) weighted K-means centroid (m) of the cluster matched to each UAV, as fitted
        (users and UAV points, before the capacity repair moves any user).
    :param sizes: (U,) int, users per UAV after the repair; ``sizes.sum() == K``.
    """

    serving: np.ndarray
    centroids_xy_m: np.ndarray
    sizes: np.ndarray


def cluster_users(
    user_xy_m: np.ndarray,
    uav_xy_m: np.ndarray,
    capacity: int,
    uav_weight: float = 2.0,
    seed: int = 0,
    n_init: int = N_INIT,
) -> Clustering:
    """Associate users with UAVs (Algorithm 1).

    :param user_xy_m: (K, 2) user positions (m).
    :param uav_xy_m: (U, 2) UAV ground positions (m); altitude plays no part.
    :param capacity: most users per UAV (υ, or K/U in equal-cluster mode); needs K ≤ U·capacity.
    :param uav_weight: K-means sample weight of a UAV point; users weigh 1.
    :param seed: K-means ``random_state``; the result is a deterministic function of the inputs and seed.
    :param n_init: K-means restarts, the best SSE is kept (see :data:`N_INIT`).
    """
    users, uavs = _check_inputs(user_xy_m, uav_xy_m, capacity, uav_weight, seed)
    if isinstance(n_init, bool) or not isinstance(n_init, int | np.integer) or n_init < 1:
        raise ValueError(f"n_init={n_init!r} is invalid: expected an integer ≥ 1")
    K, U = len(users), len(uavs)

    points = np.concatenate([users, uavs])
    weights = np.concatenate([np.ones(K), np.full(U, float(uav_weight))])
    kmeans = KMeans(n_clusters=U, n_init=int(n_init), random_state=int(seed))
    # One OpenMP thread: on K + U ≤ a few hundred points the fit is one chunk anyway (same result), and
    # with a busy CPU the idle threads' spin-waits cost ~10 ms per Lloyd run instead of ~0.1 ms. The
    # inputs are checked above, so sklearn's own re-validation (~10 % of a fit this small) is skipped.
    with (
        _openmp_controller().limit(limits=1, user_api="openmp"),
        sklearn.config_context(assume_finite=True, skip_parameter_validation=True),
        warnings.catch_warnings(),
    ):
        # Fewer distinct points than U (all users at the CCC at t = 0 and UAVs stacked): sklearn warns and
        # returns duplicate centroids, which the matching and the repair handle.
        warnings.simplefilter("ignore", ConvergenceWarning)
        kmeans.fit(points, sample_weight=weights)
    centroids = kmeans.cluster_centers_  # (U, 2), cluster order

    uav_to_centroid = np.linalg.norm(uavs[:, None, :] - centroids[None, :, :], axis=-1)  # (U uav, U cluster)
    _, cluster_of_uav = linear_sum_assignment(uav_to_centroid)  # rows come back as 0..U-1
    uav_of_cluster = np.empty(U, dtype=np.int64)
    uav_of_cluster[cluster_of_uav] = np.arange(U)
    centroids = centroids[cluster_of_uav]  # (U, 2), UAV order
    serving = uav_of_cluster[kmeans.labels_[:K]]

    serving = _repair_capacity(users, centroids, serving, int(capacity))
    return Clustering(
        serving=serving,
        centroids_xy_m=centroids,
        sizes=np.bincount(serving, minlength=U),
    )


@functools.cache
def _openmp_controller() -> ThreadpoolController:
    """Built once: scanning the loaded libraries costs ~1 ms, ``limit`` on the result ~10 µs."""
    return ThreadpoolController()


def _repair_capacity(
    users: np.ndarray, centroids: np.ndarray, serving: np.ndarray, capacity: int
) -> np.ndarray:
    """Move farthest users of over-full clusters to the nearest cluster with room (Algorithm 1, lines 13-16).

    Each move cuts the total excess by one, so this ends after at most K moves. Ties go to the lowest index.
    """
    serving = serving.copy()
    U = len(centroids)
    distance = np.linalg.norm(users[:, None, :] - centroids[None, :, :], axis=-1)  # (K, U)
    sizes = np.bincount(serving, minlength=U)
    while (over := np.flatnonzero(sizes > capacity)).size:
        u = over[0]
        members = np.flatnonzero(serving == u)
        k = members[np.argmax(distance[members, u])]
        room = np.flatnonzero(sizes < capacity)  # never u itself: it is over capacity
        target = room[np.argmin(distance[k, room])]
        serving[k] = target
        sizes[u] -= 1
        sizes[target] += 1
    return serving


def _check_inputs(
    user_xy_m: np.ndarray, uav_xy_m: np.ndarray, capacity: int, uav_weight: float, seed: int
) -> tuple[np.ndarray, np.ndarray]:
    users = np.asarray(user_xy_m, dtype=float)
    uavs = np.asarray(uav_xy_m, dtype=float)
    if users.ndim != 2 or users.shape[1] != 2 or not np.all(np.isfinite(users)):
        raise ValueError(f"user_xy_m has shape {users.shape}: expected finite (K, 2) positions in m")
    if uavs.ndim != 2 or uavs.shape[1] != 2 or len(uavs) < 1 or not np.all(np.isfinite(uavs)):
        raise ValueError(f"uav_xy_m has shape {uavs.shape}: expected finite (U, 2) positions in m, U ≥ 1")
    if isinstance(capacity, bool) or not isinstance(capacity, int | np.integer) or capacity < 1:
        raise ValueError(f"capacity={capacity!r} is invalid: expected an integer ≥ 1")
    if len(users) > len(uavs) * capacity:
        raise ValueError(
            f"capacity={capacity!r} is invalid: {len(users)} users need at least "
            f"ceil(K/U) = {-(-len(users) // len(uavs))} per UAV"
        )
    if not (np.isfinite(uav_weight) and uav_weight > 0):
        raise ValueError(f"uav_weight={uav_weight!r} is invalid: expected a finite weight > 0")
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or not 0 <= seed < 2**32:
        raise ValueError(f"seed={seed!r} is invalid: expected an integer in [0, 2**32)")
    return users, uavs

"""State abstraction (paper eq. 22, MODEL.md §7): the acting UAV's view, own position and users first."""

from __future__ import annotations

import functools

import numpy as np


def serving_snr_db(gain: np.ndarray, serving: np.ndarray, max_power_w: float, noise_w: float) -> np.ndarray:
    """SNR of each user's serving link at full power, P_max·g_{u(k),k}/N, in dB.

    :param gain: power gains g, shape (U, K).
    :param serving: serving UAV of each user, shape (K,).
    :return: shape (K,), dB. Power-independent on purpose: the CSI describes the channel, not the action.
    """
    return snr_db_of_gain(gain[serving, np.arange(serving.shape[0])], max_power_w, noise_w)


def snr_db_of_gain(serving_gain: np.ndarray, max_power_w: float, noise_w: float) -> np.ndarray:
    """P_max·g/N in dB for serving-link gains g already picked out, any shape."""
    return 10.0 * np.log10(np.maximum(max_power_w * serving_gain / noise_w, 1e-30))


def csi_of_snr(snr_db: np.ndarray, csi_range_db: tuple[float, float]) -> np.ndarray:
    """CSI feature: the SNR (dB) mapped from ``csi_range_db`` to [0, 1] and clipped, any shape."""
    lo, hi = csi_range_db
    return np.minimum(np.maximum((snr_db - lo) / (hi - lo), 0.0), 1.0)  # = np.clip, in fewer calls


def abstract_state(
    acting_uav: int,
    uav_xyz_m: np.ndarray,
    snr_db: np.ndarray,
    serving: np.ndarray,
    lower_m: np.ndarray,
    upper_m: np.ndarray,
    csi_range_db: tuple[float, float],
) -> np.ndarray:
    """The abstracted state S of eq. 22, scaled to [0, 1], shape (3U + K,).

    Layout: [own xyz, the other UAVs' xyz in index order, CSI of own users sorted weakest→strongest,
    CSI of all other users grouped by serving UAV (index order), each group sorted weakest→strongest].
    Positions are scaled by the box; CSI is the clipped serving-link SNR mapped from ``csi_range_db``.

    :param uav_xyz_m: UAV positions, shape (U, 3), m.
    :param snr_db: serving-link SNR per user, shape (K,), dB.
    :param lower_m, upper_m: box corners (3,), m; a zero-width axis (2D flight) scales to 0.
    """
    span = np.where(upper_m > lower_m, upper_m - lower_m, 1.0)
    return state_of_csi(acting_uav, uav_xyz_m, csi_of_snr(snr_db, csi_range_db), serving, lower_m, span)


def state_of_csi(
    acting_uav: int,
    uav_xyz_m: np.ndarray,
    csi: np.ndarray,
    serving: np.ndarray,
    lower_m: np.ndarray,
    span_m: np.ndarray,
) -> np.ndarray:
    """:func:`abstract_state` from the CSI features (K,) of :func:`csi_of_snr` (the env keeps them per move).

    :param span_m: (3,) box size upper − lower, 1 on a zero-width axis; the env computes it once.
    """
    n_uavs = uav_xyz_m.shape[0]
    pos = (uav_xyz_m - lower_m) / span_m  # [U, 3]
    uav_order, group_rank = _uav_order(n_uavs, acting_uav)
    # group key: 0 for own users, 1 + rank among the others for the rest; lexsort sorts by the last key first
    user_order = np.lexsort((csi, group_rank[serving]))
    n_pos = 3 * n_uavs
    state = np.empty(n_pos + csi.shape[0], dtype=np.float32)  # assignment rounds to float32 like astype
    state[:n_pos] = pos[uav_order].ravel()
    state[n_pos:] = csi[user_order]
    return state


def own_users_in_csi_order(acting_uav: int, csi: np.ndarray, serving: np.ndarray) -> np.ndarray:
    """Indices of the acting UAV's users, weakest CSI first (the order of their slots in the state)."""
    own = np.flatnonzero(serving == acting_uav)
    return own[np.argsort(csi[own], kind="stable")]


USER_VELOCITY_FEATURES = ("vx", "vy")
"""Columns :func:`own_user_rows` appends with ``observe_user_velocity``: velocity / V_max."""
USER_ROW_FEATURES = ("dx", "dy", "dz", "csi", "valid")
"""Columns of :func:`own_user_rows`: the user's 3D offset from the UAV (in units of the offset scale), its
CSI (as in the state), and 1 for a served user (0 for a padding row)."""


def own_user_rows(
    acting_uav: int,
    uav_xyz_m: np.ndarray,
    user_xy_m: np.ndarray,
    csi: np.ndarray,
    serving: np.ndarray,
    capacity: int,
    scale_m: float,
    velocity: np.ndarray | None = None,
) -> np.ndarray:
    """The acting UAV's users as a set: one row per user, shape (υ, 5), columns :data:`USER_ROW_FEATURES`.

    Beyond the paper (MODEL.md §7.3). Rows in the order of the CSI in the state (weakest first), padded
    with zero rows. Why a set beside the flat state: the CSI order changes with every second's fading, so
    a flat input shows the same geometry in ever different slots; a network that encodes each row with
    shared weights and sums them (Zaheer et al. 2017, Deep Sets) sees it once, in any order. dz is the
    user's height below the UAV (users are on the ground), so a row holds the whole 3D offset.

    :param user_xy_m: user positions, shape (K, 2), m.
    :param scale_m: one unit per ``scale_m`` metres (``user_offset_scale_m``).
    :param velocity: optional (K, 2) user velocities, already scaled: appended as columns
        :data:`USER_VELOCITY_FEATURES`, shape (υ, 7). Why: between two of its turns a UAV's users move
        up to twice as far as it can; their velocity tells where its own users' rate is heading.
    """
    own = own_users_in_csi_order(acting_uav, csi, serving)
    n_features = len(USER_ROW_FEATURES) + (0 if velocity is None else len(USER_VELOCITY_FEATURES))
    rows = np.zeros((capacity, n_features), dtype=np.float32)
    if velocity is not None:
        rows[: own.size, len(USER_ROW_FEATURES) :] = velocity[own]
    rows[: own.size, :2] = (user_xy_m[own] - uav_xyz_m[acting_uav, :2]) / scale_m
    rows[: own.size, 2] = -uav_xyz_m[acting_uav, 2] / scale_m
    rows[: own.size, 3] = csi[own]
    rows[: own.size, 4] = 1.0
    return rows


def user_offsets(
    acting_uav: int,
    uav_xyz_m: np.ndarray,
    user_xy_m: np.ndarray,
    csi: np.ndarray,
    serving: np.ndarray,
    capacity: int,
    area_size_m: float,
    scale_m: float | None = None,
) -> np.ndarray:
    """Where the acting UAV's users are: (user − UAV) xy offsets, shape (2υ,).

    Beyond the paper (eq. 22 locates no user): users in the order of their CSI in the state (weakest
    first), as (x, y) pairs. ``scale_m=None``: offsets mapped from ±area to [0, 1], unused slots 0.5
    (zero offset); a 50 m offset is then a 0.025 change. ``scale_m`` in m: offset / scale_m (one
    unit per ``scale_m``, in ±area/scale_m), unused slots 0.

    :param user_xy_m: user positions, shape (K, 2), m.
    :param csi: CSI features (K,), which fix the order.
    :param capacity: υ, the most users a UAV serves.
    """
    own = own_users_in_csi_order(acting_uav, csi, serving)
    delta = user_xy_m[own] - uav_xyz_m[acting_uav, :2]  # [n_own, 2], m
    if scale_m is None:
        offsets = np.full((capacity, 2), 0.5, dtype=np.float32)
        offsets[: own.size] = delta / (2.0 * area_size_m) + 0.5
    else:
        offsets = np.zeros((capacity, 2), dtype=np.float32)
        offsets[: own.size] = delta / scale_m
    return offsets.ravel()


@functools.lru_cache(maxsize=1024)
def _uav_order(n_uavs: int, acting_uav: int) -> tuple[np.ndarray, np.ndarray]:
    """(acting UAV, then the others in index order; each UAV's place in that order), (U,) each, read-only."""
    uav_order = np.r_[acting_uav, np.delete(np.arange(n_uavs), acting_uav)]
    group_rank = np.empty(n_uavs, dtype=np.int64)
    group_rank[uav_order] = np.arange(n_uavs)
    uav_order.setflags(write=False)
    group_rank.setflags(write=False)
    return uav_order, group_rank

"""State abstraction (paper eq. 22, DESIGN §7): the acting UAV's view, own position and users first."""

from __future__ import annotations

import numpy as np


def serving_snr_db(gain: np.ndarray, serving: np.ndarray, max_power_w: float, noise_w: float) -> np.ndarray:
    """SNR of each user's serving link at full power, P_max·g_{u(k),k}/N, in dB.

    :param gain: power gains g, shape (U, K).
    :param serving: serving UAV of each user, shape (K,).
    :return: shape (K,), dB. Power-independent on purpose: the CSI describes the channel, not the action.
    """
    g = gain[serving, np.arange(serving.shape[0])]
    return 10.0 * np.log10(np.maximum(max_power_w * g / noise_w, 1e-30))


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
    n_uavs = uav_xyz_m.shape[0]
    span = np.where(upper_m > lower_m, upper_m - lower_m, 1.0)
    pos = (uav_xyz_m - lower_m) / span  # [U, 3]
    uav_order = np.r_[acting_uav, np.delete(np.arange(n_uavs), acting_uav)]
    lo, hi = csi_range_db
    csi = np.clip((snr_db - lo) / (hi - lo), 0.0, 1.0)  # [K]
    # group key: 0 for own users, 1 + rank among the others for the rest; lexsort sorts by the last key first
    group_rank = np.empty(n_uavs, dtype=np.int64)
    group_rank[uav_order] = np.arange(n_uavs)
    user_order = np.lexsort((csi, group_rank[serving]))
    return np.concatenate([pos[uav_order].ravel(), csi[user_order]]).astype(np.float32)

"""F6: worst-user outage of a single-carrier NOMA cluster vs its size (paper Fig. 6, MODEL.md §12).

The paper's scalability paragraph: one UAV, one carrier, n NOMA users; "the mean outage of the worst
users increases" with n; error bars = min and max of the mean outage over 1000 Monte-Carlo runs. Its
text fixes neither the geometry nor the power split, so this module defines one Monte-Carlo *draw*:

- one UAV, its ground point at the origin, altitude h ~ U(h_min, h_max) = U(20, 150) m;
- n users uniform in a disk of radius :data:`CLUSTER_RADIUS_M` round it (a cluster is local: a K-means
  cell of the default scenario spans a few hundred metres); the users of size n are the first n of the
  same draw (common random numbers, so sizes are compared on the same geometry);
- ``n_fading`` independent Rayleigh block-fading realizations |H|² ~ Exp(1) per link (MODEL.md §4);
- the UAV sends P_max at full level, split geometrically with ratio ρ (MODEL.md §6), SIC in ascending
  equivalent gain (MODEL.md §5), no other UAV (a single-carrier, single-cell system: no inter-cell term).

Worst-user outage of a draw = the fraction of its fading realizations in which the worst user (the
lowest rate in the cluster) is below R_QoS. The figure plots its mean over draws with min/max bars.
Everything is vectorized through :func:`envs.uav_noma.noma.user_rates_bps`.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from envs.uav_noma.channel import draw_fading, mean_channel_gain
from envs.uav_noma.config import ScenarioConfig
from envs.uav_noma.noma import user_rates_bps

CLUSTER_RADIUS_M = 300.0
"""Users of a cluster are uniform in a disk of this radius round the UAV's ground point (m)."""
CLUSTER_SIZES: tuple[int, ...] = (1, 2, 3, 4, 5, 6)
_CHUNK = 50  # draws per vectorized batch: (chunk, n_fading, n, n) intermediates stay small


def worst_user_outage(
    rng: np.random.Generator,
    cfg: ScenarioConfig,
    cluster_sizes: Sequence[int] = CLUSTER_SIZES,
    split_ratios: Sequence[float] | None = None,
    n_draws: int = 1000,
    n_fading: int = 1000,
    radius_m: float = CLUSTER_RADIUS_M,
    access: str | None = None,
) -> np.ndarray:
    """Worst-user outage in [0, 1] per (ρ, size, draw): shape (len(ρ), len(sizes), n_draws).

    :param rng: the only randomness (geometry and fading).
    :param cfg: radio parameters (P_max, B, noise, f_c, channel model, R_QoS, altitude range).
    :param split_ratios: ρ values; default ``cfg.split_ratios``.
    :param access: ``"noma"`` or ``"oma"`` (the FDMA control: same split, B/n each); default ``cfg.access``.
    """
    sizes = [int(n) for n in cluster_sizes]
    if not sizes or min(sizes) < 1:
        raise ValueError(f"cluster_sizes={cluster_sizes!r} is invalid: expected sizes ≥ 1")
    if n_draws < 1 or n_fading < 1:
        raise ValueError(f"n_draws={n_draws!r}, n_fading={n_fading!r} are invalid: expected ≥ 1 each")
    ratios = list(cfg.split_ratios if split_ratios is None else split_ratios)
    n_max = max(sizes)
    altitude = rng.uniform(cfg.min_altitude_m, cfg.max_altitude_m, n_draws)  # [D]
    radius = radius_m * np.sqrt(rng.uniform(size=(n_draws, n_max)))  # uniform on the disk, [D, n]
    angle = rng.uniform(0.0, 2 * np.pi, (n_draws, n_max))
    user_xy = np.stack([radius * np.cos(angle), radius * np.sin(angle)], axis=-1)  # [D, n, 2]
    uav_xyz = np.zeros((n_draws, 1, 3))
    uav_xyz[:, 0, 2] = altitude
    mean_gain = mean_channel_gain(uav_xyz, user_xy, cfg.carrier_frequency_hz, cfg.channel)  # [D, 1, n]
    fading = draw_fading(rng, (n_draws, n_fading, 1, n_max))  # [D, F, 1, n]

    outage = np.zeros((len(ratios), len(sizes), n_draws))
    for j, n in enumerate(sizes):
        serving = np.zeros(n, dtype=int)
        for start in range(0, n_draws, _CHUNK):
            stop = min(start + _CHUNK, n_draws)
            gain = fading[start:stop, :, :, :n] * mean_gain[start:stop, None, :, :n]  # [d, F, 1, n]
            for i, rho in enumerate(ratios):
                rates = user_rates_bps(
                    access or cfg.access,
                    gain,
                    serving,
                    np.ones((*gain.shape[:-2], 1)),  # full level
                    np.full((*gain.shape[:-2], 1), rho),
                    cfg.max_tx_power_w,
                    cfg.noise_power_w,
                    cfg.bandwidth_hz,
                )  # [d, F, n]
                outage[i, j, start:stop] = np.mean(rates.min(axis=-1) < cfg.qos_rate_bps, axis=-1)
    return outage

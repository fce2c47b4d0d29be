"""NOMA downlink with SIC, the OMA (FDMA) baseline, and the per-gear power split (MODEL.md §5, §6).

Paper eqs. 9–16 with docs/MODEL.md's corrections: powers multiply gains (P·g, not √P·g), and the residual
intra-cluster interference at a user is carried by the victim's own gain.

Shapes: ``gain`` is (..., U, K) (linear power gain g = |H|²·10^(−L/10) of every UAV–user link), per-UAV
quantities are (..., U), per-user quantities (..., K). ``serving`` (K,) holds the UAV index of each user;
it is the same for the whole batch. Leading dimensions broadcast, so the candidate actions of one UAV
are scored in one call (:func:`user_rates_bps`). Powers in W, rates in bit/s.

Decoding order (paper eq. 11, MODEL.md §5): ascending equivalent gain G_k = g_{u,k}/(Σ_{s≠u} P^s g_{s,k} + N)
inside each cluster; rank 0 is the weakest user, decoded first. A user at rank j cancels every weaker
user; the stronger users' signals remain as interference. Equal G is broken by user index: the lower
index counts as weaker (decoded first), so the order is a strict total order and ranks inside a cluster
of n users are exactly 0..n−1.

Pairwise comparisons are made only between users of one cluster: every user is laid next to its n−1
cluster mates in a (M, K) table (M = largest cluster − 1), built once per association and cached. This
is the (K, K) same-cluster-mask comparison with the masked-out pairs never computed: for K = 50 users
in clusters of ≤ 5 it compares 4·50 pairs instead of 50·50.

Inside, per-user arrays are laid out users first, the batch flattened last: (K, B), and the mate tables
(M, K, B). Gathers of users and sums over mates or cluster members then run over the leading axis,
numpy's fast path; on the env's tiny arrays that halves the cost of the slowest steps.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from envs.uav_noma.config import ACCESS_SCHEMES

_INV_LN2 = 1.0 / math.log(2.0)
_TINY = np.finfo(float).tiny  # looked up once: np.finfo costs a few µs per call


# ---------------------------------------------------------------------- association (cached per serving)
@dataclass(frozen=True, eq=False)
class _Clusters:
    """Index tables derived from ``serving`` once; all arrays read-only."""

    serving: np.ndarray  # (K,) intp, UAV of each user
    users: np.ndarray  # (K,) intp, arange(K)
    sizes: np.ndarray  # (U,) intp, |C_u|
    active: np.ndarray  # (U,) float, 1.0 where |C_u| > 0 (an empty cluster transmits 0 W)
    own_link: np.ndarray  # (K,) intp, flat index u(k)·K + k of each serving link in a (U, K) array
    members: np.ndarray  # (U, K) float one-hot, members[u, k] = v_{u,k} (``members @ x`` sums per cluster)
    is_member: np.ndarray  # (U, K, 1) bool, the same as a mask, one column per batch
    others: np.ndarray  # (U, K) float, 1 − members: the links that interfere
    size_of_user: np.ndarray  # (K, 1) float, |C_{u(k)}|
    mates: np.ndarray  # (M, K) intp, the cluster mates of user k (k itself in unused slots)
    mate_valid: np.ndarray  # (M, K, 1) bool, slot holds a real mate
    mate_lower: np.ndarray  # (M, K, 1) bool, real mate with a lower index (it is decoded first on a tie)


def _build_clusters(serving: np.ndarray, n_uavs: int) -> _Clusters:
    n_users = serving.shape[0]
    if n_users and (serving.min() < 0 or serving.max() >= n_uavs):
        raise ValueError(f"serving={serving.tolist()!r} is invalid: expected UAV indices in [0, {n_uavs})")
    users = np.arange(n_users)
    sizes = np.bincount(serving, minlength=n_uavs)
    members = np.zeros((n_uavs, n_users))
    members[serving, users] = 1.0
    # Users grouped by cluster, index order inside a cluster; position of each user in its cluster.
    grouped = np.argsort(serving, kind="stable")
    starts = np.concatenate(([0], np.cumsum(sizes)[:-1]))
    position = np.empty(n_users, dtype=np.intp)
    position[grouped] = np.arange(n_users) - starts[serving[grouped]]
    n_mates = max(int(sizes.max(initial=1)) - 1, 0)
    slot = np.arange(n_mates)[:, None]  # [M, 1]
    member = slot + (slot >= position)  # [M, K] j-th member of the cluster other than k itself
    valid = member < sizes[serving]
    flat = np.minimum(starts[serving] + member, max(n_users - 1, 0))
    mates = np.where(valid, grouped[flat] if n_users else flat, users)
    arrays = {
        "serving": serving,
        "users": users,
        "sizes": sizes,
        "active": (sizes > 0).astype(float),
        "own_link": serving * n_users + users,
        "members": members,
        "is_member": (members > 0)[:, :, None],
        "others": 1.0 - members,
        "size_of_user": sizes[serving].astype(float)[:, None],
        "mates": mates,
        "mate_valid": valid[:, :, None],
        "mate_lower": (valid & (member < position))[:, :, None],
    }
    for value in arrays.values():
        value.setflags(write=False)
    return _Clusters(**arrays)


@functools.lru_cache(maxsize=256)
def _cached_clusters(serving_bytes: bytes, n_uavs: int) -> _Clusters:
    serving = np.frombuffer(serving_bytes, dtype=np.intp).copy()
    return _build_clusters(serving, n_uavs)


def _clusters(serving: np.ndarray, n_uavs: int) -> _Clusters:
    s = np.asarray(serving)
    if s.ndim != 1 or not (s.dtype.kind in "iu" or s.size == 0):
        raise ValueError(f"serving={serving!r} is invalid: expected a 1-D integer array (K,) of UAV indices")
    return _cached_clusters(s.astype(np.intp, copy=False).tobytes(), n_uavs)


def _as_gain(gain: np.ndarray, cl: _Clusters) -> np.ndarray:
    g = np.asarray(gain, dtype=float)
    if g.ndim < 2 or g.shape[-1] != cl.users.shape[0]:
        raise ValueError(
            f"gain shape {g.shape} is invalid: expected (..., U, K) with K = len(serving) = {len(cl.users)}"
        )
    return g


def _check_positive(name: str, value: float) -> None:
    if not (value > 0 and math.isfinite(value)):
        raise ValueError(f"{name}={value!r} is invalid: expected a finite number > 0")


# ---------------------------------------------------------------------- building blocks (no validation)
def _users_first(x: np.ndarray, batch_shape: tuple[int, ...]) -> np.ndarray:
    """(..., N) broadcast to ``batch_shape`` + (N,), returned as a contiguous (N, B) array."""
    n = x.shape[-1]
    if x.shape[:-1] != batch_shape:
        x = np.broadcast_to(x, (*batch_shape, n))
    return np.ascontiguousarray(x.reshape(-1, n).T)


def _batch_first(y: np.ndarray, batch_shape: tuple[int, ...]) -> np.ndarray:
    """Inverse of :func:`_users_first`: (N, B) → ``batch_shape`` + (N,)."""
    return y.T.reshape(*batch_shape, y.shape[0])


def _own_and_interference(
    gain: np.ndarray, uav_power_w: np.ndarray, cl: _Clusters
) -> tuple[np.ndarray, np.ndarray]:
    """g_{u(k),k} and Σ_{s≠u(k)} P^s g_{s,k}, both (..., K) (batch first, as the inputs)."""
    own = gain[..., cl.serving, cl.users]  # [..., K]
    # Mask the serving links out before summing (exact; subtracting them from the total would cancel).
    inter = (uav_power_w[..., None, :] @ (gain * cl.others))[..., 0, :]  # [..., K]
    return own, inter


def _weaker_mates(equivalent_gain: np.ndarray, cl: _Clusters) -> np.ndarray:
    """(M, K, B) bool: mate slot j of user k is decoded before k (lower G, or equal G and lower index).

    :param equivalent_gain: G, (K, B).
    """
    g_mate = equivalent_gain[cl.mates]  # [M, K, B]
    # A lower-index mate is weaker also on a tie (≤), any other only if strictly lower (<). Unused slots
    # point at k itself with mate_lower False: G < G is False, so they never count.
    return np.where(cl.mate_lower, g_mate <= equivalent_gain, g_mate < equivalent_gain)


def _rank_from_weaker(weaker: np.ndarray, dtype: type = np.intp) -> np.ndarray:
    return weaker.sum(axis=0, dtype=dtype)  # [K, B] number of weaker users in the cluster


def _split(rank: np.ndarray, uav_power_w: np.ndarray, user_ratio: np.ndarray, cl: _Clusters) -> np.ndarray:
    """P_k = P^u·ρ_u^rank / Σ_{i∈C_u} ρ_u^rank_i, shape (K, B).

    :param rank: (K, B). :param uav_power_w: P^u, (U, B). :param user_ratio: ρ_{u(k)} per user, (K, B).
    """
    weight = np.power(user_ratio, rank)  # [K, B] ρ^j, j = rank (weakest gets most)
    total = cl.members @ weight  # [U, B] Σ ρ^j over each cluster
    # Guard: ranks from decoding_rank include 0 in every cluster, so the total is ≥ 1; tiny keeps 0/0 away.
    scale = np.divide(uav_power_w, np.maximum(total, _TINY, out=total), out=total)  # [U, B]
    weight *= scale[cl.serving]
    return weight


def _rates(
    access: str,
    own: np.ndarray,
    inter_noise: np.ndarray,
    user_power_w: np.ndarray,
    weaker: np.ndarray,
    cl: _Clusters,
    bandwidth_hz: float,
) -> np.ndarray:
    """R_k = B_k·log2(1 + SINR_k) in bit/s, (K, B). ``inter_noise`` ≥ N > 0, so nothing divides by 0."""
    if access == "noma":
        stronger = cl.mate_valid > weaker  # [M, K, B] real mate and not weaker → not cancelled
        # Σ_{i stronger} P_i, added slot by slot in mate order (what a sum over axis 0 does, same floats).
        # Why not einsum or .sum: on the env's tiny arrays their setup costs more than M − 1 additions.
        masked = np.where(stronger, user_power_w[cl.mates], 0.0)  # [M, K, B]
        intra = masked[0].copy() if len(masked) else np.zeros_like(own)
        for slot in masked[1:]:
            intra += slot
        intra *= own  # the victim's own gain on the intra term
        intra += inter_noise
        sinr = np.divide(user_power_w * own, intra, out=intra)
        rate = np.log1p(sinr, out=sinr)
        rate *= bandwidth_hz * _INV_LN2
        return rate
    # OMA/FDMA: B/|C_u| each, noise and interference power scale with the sub-band.
    n = cl.size_of_user
    sinr = n * user_power_w * own / inter_noise
    return np.log1p(sinr) * (bandwidth_hz * _INV_LN2 / n)


def _rates_from_gears(
    access: str,
    own: np.ndarray,
    inter_noise: np.ndarray,
    uav_power_w: np.ndarray,
    user_ratio: np.ndarray,
    cl: _Clusters,
    bandwidth_hz: float,
) -> np.ndarray:
    """G → SIC rank → geometric split → rates; every array users first: (K, B), ``uav_power_w`` (U, B)."""
    weaker = _weaker_mates(own / inter_noise, cl)  # [M, K, B]
    # A float rank: ρ**rank is the same number, and numpy's float power loop skips a cast.
    user_power = _split(_rank_from_weaker(weaker, float), uav_power_w, user_ratio, cl)
    return _rates(access, own, inter_noise, user_power, weaker, cl, bandwidth_hz)


# ---------------------------------------------------------------------- public API
def uav_total_power_w(
    level_fraction: np.ndarray, cluster_sizes: np.ndarray, max_power_w: float
) -> np.ndarray:
    """Total transmit power P^u = ℓ_u·P_max of every UAV, 0 W for an empty cluster (MODEL.md §6).

    :param level_fraction: ℓ_u ∈ [0, 1], shape (..., U).
    :param cluster_sizes: |C_u|, shape (U,).
    :param max_power_w: P_max (W).
    :return: P^u (W), shape (..., U); never exceeds P_max for ℓ ≤ 1 (constraint 18e).
    """
    return np.asarray(level_fraction, dtype=float) * (max_power_w * (np.asarray(cluster_sizes) > 0))


def equivalent_gain(
    gain: np.ndarray, serving: np.ndarray, uav_power_w: np.ndarray, noise_w: float
) -> np.ndarray:
    """Equivalent gain G_k = g_{u(k),k} / (Σ_{s≠u(k)} P^s·g_{s,k} + N) (paper eq. 10, with P not √P).

    :param gain: g (..., U, K). :param serving: (K,) UAV index per user.
    :param uav_power_w: P^s (..., U), W. :param noise_w: N (W), > 0.
    :return: G (1/W), shape (..., K).
    """
    _check_positive("noise_w", noise_w)
    uav_power_w = np.asarray(uav_power_w, dtype=float)
    cl = _clusters(serving, uav_power_w.shape[-1])
    own, inter = _own_and_interference(_as_gain(gain, cl), uav_power_w, cl)
    return own / (inter + noise_w)


def decoding_rank(equivalent_gain: np.ndarray, serving: np.ndarray) -> np.ndarray:
    """SIC rank of each user in its cluster: 0 = weakest (decoded first); ties go to the lower user index.

    :param equivalent_gain: G (..., K). :param serving: (K,).
    :return: ranks (..., K) int; inside a cluster of n users they are a permutation of 0..n−1.
    """
    s = np.asarray(serving)
    cl = _clusters(s, int(s.max(initial=-1)) + 1)
    g = np.asarray(equivalent_gain, dtype=float)
    batch = g.shape[:-1]
    return _batch_first(_rank_from_weaker(_weaker_mates(_users_first(g, batch), cl)), batch)


def split_power(
    rank: np.ndarray, serving: np.ndarray, uav_power_w: np.ndarray, split_ratio: np.ndarray
) -> np.ndarray:
    """Geometric NOMA power split: inside C_u, P_k = P^u·ρ^j / Σ_{i<n} ρ^i with j = rank (MODEL.md §6).

    More power to weaker users for ρ < 1; a single user gets P^u; Σ_{k∈C_u} P_k = P^u.

    :param rank: (..., K) from :func:`decoding_rank`. :param serving: (K,).
    :param uav_power_w: P^u (..., U), W. :param split_ratio: ρ_u ∈ (0, 1], (..., U).
    :return: user powers P_k (W), (..., K).
    """
    uav_power_w = np.asarray(uav_power_w, dtype=float)
    cl = _clusters(serving, uav_power_w.shape[-1])
    rank = np.asarray(rank)
    user_ratio = np.asarray(split_ratio, dtype=float)[..., cl.serving]  # [..., K]
    batch = np.broadcast_shapes(rank.shape[:-1], uav_power_w.shape[:-1], user_ratio.shape[:-1])
    user_power = _split(
        _users_first(rank, batch), _users_first(uav_power_w, batch), _users_first(user_ratio, batch), cl
    )
    return _batch_first(user_power, batch)


def _rates_from_user_power(
    access: str,
    gain: np.ndarray,
    serving: np.ndarray,
    user_power_w: np.ndarray,
    noise_w: float,
    bandwidth_hz: float,
) -> np.ndarray:
    _check_positive("noise_w", noise_w)
    _check_positive("bandwidth_hz", bandwidth_hz)
    gain = np.asarray(gain, dtype=float)
    cl = _clusters(serving, gain.shape[-2] if gain.ndim >= 2 else 0)
    gain = _as_gain(gain, cl)
    user_power_w = np.asarray(user_power_w, dtype=float)
    uav_power = user_power_w @ cl.members.T  # [..., U] P^s = Σ of its users' powers (eq. 9)
    own, inter = _own_and_interference(gain, uav_power, cl)
    batch = np.broadcast_shapes(own.shape[:-1], inter.shape[:-1])
    own, inter_noise = _users_first(own, batch), _users_first(inter + noise_w, batch)
    weaker = _weaker_mates(own / inter_noise, cl) if access == "noma" else None
    rates = _rates(access, own, inter_noise, _users_first(user_power_w, batch), weaker, cl, bandwidth_hz)
    return _batch_first(rates, batch)


def noma_rates_bps(
    gain: np.ndarray, serving: np.ndarray, user_power_w: np.ndarray, noise_w: float, bandwidth_hz: float
) -> np.ndarray:
    """NOMA rates with SIC in ascending-G order (MODEL.md §5), given every user's power.

    SINR_k = P_k g_{u,k} / (g_{u,k}·Σ_{i stronger in C_u} P_i + Σ_{s≠u} P^s g_{s,k} + N); P^s = Σ_{i∈C_s} P_i.

    :param gain: g (..., U, K). :param serving: (K,). :param user_power_w: P_k (..., K), W, ≥ 0.
    :param noise_w: N (W), > 0. :param bandwidth_hz: B (Hz).
    :return: R_k = B·log2(1 + SINR_k), bit/s, (..., K); finite and ≥ 0; 0 for a user given 0 W.
    """
    return _rates_from_user_power("noma", gain, serving, user_power_w, noise_w, bandwidth_hz)


def oma_rates_bps(
    gain: np.ndarray, serving: np.ndarray, user_power_w: np.ndarray, noise_w: float, bandwidth_hz: float
) -> np.ndarray:
    """OMA (FDMA) rates: user k gets B/|C_u| and its power P_k there (MODEL.md §5).

    SINR_k = P_k g_{u,k} / ((Σ_{s≠u} P^s g_{s,k} + N)/|C_u|), R_k = (B/|C_u|)·log2(1 + SINR_k).
    Arguments and return as :func:`noma_rates_bps`.
    """
    return _rates_from_user_power("oma", gain, serving, user_power_w, noise_w, bandwidth_hz)


def user_rates_bps(
    access: str,
    gain: np.ndarray,
    serving: np.ndarray,
    level_fraction: np.ndarray,
    split_ratio: np.ndarray,
    max_power_w: float,
    noise_w: float,
    bandwidth_hz: float,
) -> np.ndarray:
    """Every user's rate for the UAVs' power gears, in one vectorized pass (the env's hot path).

    P^u = ℓ_u·P_max (0 W for an empty cluster) → G (eq. 10) → SIC rank → geometric split → rates.
    The rank that orders the split is the decoding order (both ascending G). Leading dimensions of
    ``gain``, ``level_fraction`` and ``split_ratio`` broadcast: a batch of candidate actions of one UAV
    is scored in the same call.

    :param access: ``"noma"`` or ``"oma"``.
    :param gain: g (..., U, K). :param serving: (K,) UAV index per user.
    :param level_fraction: ℓ_u ∈ [0, 1], (..., U). :param split_ratio: ρ_u ∈ (0, 1], (..., U).
    :param max_power_w: P_max (W). :param noise_w: N (W), > 0. :param bandwidth_hz: B (Hz), > 0.
    :return: R_k (bit/s), shape broadcast(...) + (K,); finite and ≥ 0.
    """
    if access not in ACCESS_SCHEMES:
        raise ValueError(f"access={access!r} is invalid: expected one of {ACCESS_SCHEMES}")
    _check_positive("noise_w", noise_w)
    _check_positive("bandwidth_hz", bandwidth_hz)
    gain = np.asarray(gain, dtype=float)
    cl = _clusters(serving, gain.shape[-2] if gain.ndim >= 2 else 0)
    gain = _as_gain(gain, cl)
    uav_power = np.asarray(level_fraction, dtype=float) * (max_power_w * cl.active)  # [..., U]
    own, inter = _own_and_interference(gain, uav_power, cl)  # [..., K] each
    user_ratio = np.asarray(split_ratio, dtype=float)[..., cl.serving]  # [..., K] ρ of each user's UAV
    batch = np.broadcast_shapes(own.shape[:-1], inter.shape[:-1], user_ratio.shape[:-1])
    rates = _rates_from_gears(
        access,
        _users_first(own, batch),
        _users_first(inter + noise_w, batch),
        _users_first(uav_power, batch),
        _users_first(user_ratio, batch),
        cl,
        bandwidth_hz,
    )
    return _batch_first(rates, batch)


def acting_uav_rates_bps(
    access: str,
    gain: np.ndarray,
    serving: np.ndarray,
    level_fraction: np.ndarray,
    split_ratio: np.ndarray,
    acting_uav: int,
    uav_gain: np.ndarray,
    uav_level_fraction: np.ndarray,
    uav_split_ratio: np.ndarray,
    max_power_w: float,
    noise_w: float,
    bandwidth_hz: float,
) -> np.ndarray:
    """:func:`user_rates_bps` for n variants of one UAV's links and gear, the rest of the network fixed.

    Variant i replaces row ``acting_uav`` of ``gain`` by ``uav_gain[i]`` and that UAV's gear by
    (``uav_level_fraction[i]``, ``uav_split_ratio[i]``): the candidate actions of the acting UAV (MODEL.md §8)
    or the move it executes. Equal to :func:`user_rates_bps` on the (n, U, K) batch up to float rounding
    (sums are taken in another order), but O(n·K) instead of O(n·U·K): the interference of the other
    UAVs is summed once, and only the acting UAV's term varies.

    :param gain: g (U, K), the shared state. :param serving: (K,) UAV index per user.
    :param level_fraction: ℓ_s (U,). :param split_ratio: ρ_s (U,). The acting UAV's entries are unused.
    :param acting_uav: u, the UAV whose row and gear vary.
    :param uav_gain: g_{u,·} per variant, (n, K). :param uav_level_fraction: ℓ_u per variant, (n,).
    :param uav_split_ratio: ρ_u per variant, (n,).
    :param max_power_w: P_max (W). :param noise_w: N (W), > 0. :param bandwidth_hz: B (Hz), > 0.
    :return: R_k (bit/s), shape (n, K).
    """
    if access not in ACCESS_SCHEMES:
        raise ValueError(f"access={access!r} is invalid: expected one of {ACCESS_SCHEMES}")
    _check_positive("noise_w", noise_w)
    _check_positive("bandwidth_hz", bandwidth_hz)
    gain = np.asarray(gain, dtype=float)
    if gain.ndim != 2:
        raise ValueError(f"gain shape {gain.shape} is invalid: expected (U, K)")
    cl = _clusters(serving, gain.shape[0])
    gain = _as_gain(gain, cl)
    n_uavs, n_users = gain.shape
    u = int(acting_uav)
    if not 0 <= u < n_uavs:
        raise ValueError(f"acting_uav={acting_uav!r} is invalid: expected an index in [0, {n_uavs})")
    uav_gain = np.asarray(uav_gain, dtype=float)
    if uav_gain.ndim != 2 or uav_gain.shape[1] != n_users:
        raise ValueError(f"uav_gain shape {uav_gain.shape} is invalid: expected (n, K) with K = {n_users}")
    uav_power_w = np.asarray(uav_level_fraction, dtype=float) * (max_power_w * cl.active[u])  # [n]
    return acting_uav_rates_of(
        access,
        cl,
        gain,
        np.asarray(level_fraction, dtype=float),
        np.asarray(split_ratio, dtype=float),
        u,
        np.ascontiguousarray(uav_gain.T),
        uav_power_w,
        np.asarray(uav_split_ratio, dtype=float),
        max_power_w,
        noise_w,
        bandwidth_hz,
    ).T


def cluster_tables(serving: np.ndarray, n_uavs: int) -> _Clusters:
    """The index tables of an association (cached); pass them to :func:`acting_uav_rates_of`.

    :raises ValueError: for a ``serving`` that is not a 1-D integer array of indices in [0, n_uavs).
    """
    return _clusters(serving, n_uavs)


def acting_uav_rates_of(
    access: str,
    cl: _Clusters,
    gain: np.ndarray,
    level_fraction: np.ndarray,
    split_ratio: np.ndarray,
    u: int,
    uav_gain_users_first: np.ndarray,
    uav_power_w: np.ndarray,
    uav_split_ratio: np.ndarray,
    max_power_w: float,
    noise_w: float,
    bandwidth_hz: float,
) -> np.ndarray:
    """:func:`acting_uav_rates_bps` without its checks, users first: the env's hot path.

    Why apart: the env calls it once per turn with inputs it built itself (valid by construction), and
    the checks and conversions were a fifth of the call. Same arithmetic as :func:`acting_uav_rates_bps`,
    so the same floats.

    :param cl: :func:`cluster_tables` of the association. :param gain: g (U, K), float.
    :param level_fraction: ℓ_s (U,), float. :param split_ratio: ρ_s (U,), float (u's entries unused).
    :param uav_gain_users_first: g_{u,·} per variant, (K, n), C-contiguous.
    :param uav_power_w: P^u per variant (n,), W: ℓ_u·P_max, 0 for an empty cluster.
    :param uav_split_ratio: ρ_u per variant (n,).
    :return: R_k (bit/s), shape (K, n) (users first; ``.T`` for (n, K)).
    """
    n_uavs = gain.shape[0]
    power = level_fraction * (max_power_w * cl.active)  # [U]
    power[u] = 0.0
    # Every user's interference plus noise from the UAVs other than u, shared by all variants.
    rest = power @ (gain * cl.others)  # [K]
    rest += noise_w
    uav_power = np.empty((n_uavs, uav_power_w.shape[0]))  # [U, n] P^s of each variant: only row u varies
    uav_power[:] = power[:, None]
    uav_power[u] = uav_power_w
    g_u = uav_gain_users_first  # [K, n]
    in_cluster = cl.is_member[u]  # [K, 1] users served by u: their own gain varies, u does not interfere
    own = np.where(in_cluster, g_u, gain.take(cl.own_link)[:, None])  # [K, n]
    inter_noise = g_u * (cl.others[u][:, None] * uav_power[u])  # u's interference on the other clusters
    inter_noise += rest[:, None]
    user_ratio = np.where(in_cluster, uav_split_ratio, split_ratio[cl.serving][:, None])  # [K, n]
    return _rates_from_gears(access, own, inter_noise, uav_power, user_ratio, cl, bandwidth_hz)

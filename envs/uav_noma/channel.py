"""Air-to-ground channel: 3GPP TR 36.777 UMi-AV path loss and LoS probability, Rayleigh block fading.

MODEL.md §4 (paper eqs. 1–5). Every function is vectorized: link arrays have shape (..., U, K) and
leading batch dimensions broadcast (e.g. the 7 candidate positions of one UAV). Piecewise formulas are
evaluated on every link for every branch and then selected with ``np.where`` (Sionna style), with the
inputs of each branch made safe first so no branch ever warns.

Conventions: distances and heights in m, the carrier frequency in Hz (converted to GHz inside the
formulas, as 3GPP writes them), losses in dB, powers in W unless the name says dBm. Ground users are at
z = 0; ``height_m`` is the UAV altitude h.

Models (``model=``):

``"3gpp"``  TR 36.777 Table B-1 (LoS probability) and Table B-2 (path loss), UMi-AV scenario:
    PL_LoS  = max(FSPL, 30.9 + (22.25 − 0.5·log10 h)·log10 d + 20·log10 f_c)
    PL_NLoS = max(PL_LoS, 32.4 + (43.2 − 7.6·log10 h)·log10 d + 20·log10 f_c)
    P_LoS   = 1 if r ≤ d1 else d1/r + exp(−r/p1)·(1 − d1/r)
    d1 = max(294.05·log10 h − 432.94, 18),  p1 = 233.98·log10 h − 0.95
    (the tables state 22.5 m < h ≤ 300 m; MODEL.md §4 applies them over the whole [20, 150] m range.)
``"paper"`` eq. 1 and eq. 3 as printed (and as both reference codes run): no FSPL floor on PL_LoS,
    P_LoS = min(1, d1/r + exp((d1 − r)/p1)) for r > d1. The slope is 22.25 here too (eq. 1's
    "22.5" is a typo, MODEL.md §4).
"""

from __future__ import annotations

import math

import numpy as np

from envs.uav_noma.config import CHANNEL_MODELS

_FSPL_CONSTANT_DB = 20.0 * math.log10(40.0 * math.pi / 3.0)
"""20·log10(4π·10⁹/c) = 20·log10(40π/3) ≈ 32.44 dB: FSPL = this + 20·log10 d[m] + 20·log10 f_c[GHz]."""
_MIN_DISTANCE_M = 1.0
"""The 3D distance is clipped to ≥ 1 m so log10 d ≥ 0 (a UAV right above a user at h → 0)."""
_DB_TO_NEPER = math.log(10.0) / 10.0
"""10^(x/10) = exp(x·ln10/10); one ``np.exp`` is cheaper than ``np.power`` on arrays."""


# ---------------------------------------------------------------------- unit conversions
def dbm_to_w(p_dbm: np.ndarray | float) -> np.ndarray | float:
    """Power in dBm → W: P[W] = 10^((P[dBm] − 30)/10). Any shape; a float in gives a float out."""
    out = np.power(10.0, (np.asarray(p_dbm, dtype=float) - 30.0) / 10.0)
    return float(out) if out.ndim == 0 else out


def w_to_dbm(p_w: np.ndarray | float) -> np.ndarray | float:
    """Power in W → dBm: 10·log10(P[W]) + 30. 0 W gives −inf dBm.

    :raises ValueError: if a power is negative or NaN.
    """
    p = np.asarray(p_w, dtype=float)
    if not np.all(p >= 0):
        raise ValueError(f"p_w={p_w!r} is invalid: expected powers ≥ 0 W")
    with np.errstate(divide="ignore"):
        out = 10.0 * np.log10(p) + 30.0
    return float(out) if out.ndim == 0 else out


def noise_power_w(noise_psd_dbm_per_hz: float, bandwidth_hz: float) -> float:
    """Thermal noise power N = σ + 10·log10 B (dBm), returned in W (MODEL.md §5).

    :param noise_psd_dbm_per_hz: σ, noise power spectral density (dBm/Hz).
    :param bandwidth_hz: B (Hz), > 0.
    :return: N (W). −100 dBm/Hz over 15 kHz → −58.24 dBm → 1.5e-9 W.
    """
    if not (math.isfinite(bandwidth_hz) and bandwidth_hz > 0):
        raise ValueError(f"bandwidth_hz={bandwidth_hz!r} is invalid: expected a finite number > 0")
    if not math.isfinite(noise_psd_dbm_per_hz):
        raise ValueError(
            f"noise_psd_dbm_per_hz={noise_psd_dbm_per_hz!r} is invalid: expected a finite number"
        )
    return 10.0 ** ((noise_psd_dbm_per_hz + 10.0 * math.log10(bandwidth_hz) - 30.0) / 10.0)


# ---------------------------------------------------------------------- path loss (TR 36.777 Table B-2)
def _check_model(model: str) -> None:
    if model not in CHANNEL_MODELS:
        raise ValueError(f"model={model!r} is invalid: expected one of {CHANNEL_MODELS}")


def _check_frequency(carrier_frequency_hz: float) -> None:
    if not carrier_frequency_hz > 0:
        raise ValueError(f"carrier_frequency_hz={carrier_frequency_hz!r} is invalid: expected a number > 0")


def _los_loss_db(log_d: np.ndarray, log_h: np.ndarray, fc_term_db: float, model: str) -> np.ndarray:
    """PL_LoS from log10 d, log10 h and 20·log10 f_c[GHz]; shapes broadcast; a new array."""
    # Table B-2, UMi-AV LoS, 22.5 m < h ≤ 300 m. Scalars are folded first and link-sized temporaries are
    # updated in place: the link arrays are tiny, so the cost is the number of numpy calls.
    pl = (22.25 - 0.5 * log_h) * log_d
    pl += 30.9 + fc_term_db
    if model == "3gpp":
        # Free-space floor: binds only very close to the UAV (d < ~9 m at h = 20 m), see tests.
        fspl = 20.0 * log_d
        fspl += _FSPL_CONSTANT_DB + fc_term_db
        pl = np.maximum(pl, fspl)
    return pl


def _nlos_loss_db(
    log_d: np.ndarray, log_h: np.ndarray, pl_los_db: np.ndarray, fc_term_db: float
) -> np.ndarray:
    """PL_NLoS = max(PL_LoS, NLoS formula), Table B-2 UMi-AV NLoS (both models, paper eq. 1); a new array."""
    pl = (43.2 - 7.6 * log_h) * log_d
    pl += 32.4 + fc_term_db
    return np.maximum(pl_los_db, pl)


def _log_distance(distance_m: np.ndarray) -> np.ndarray:
    return np.log10(np.maximum(distance_m, _MIN_DISTANCE_M))


def path_loss_los_db(
    distance_m: np.ndarray | float,
    height_m: np.ndarray | float,
    carrier_frequency_hz: float,
    model: str = "3gpp",
) -> np.ndarray:
    """LoS path loss PL_LoS (dB), TR 36.777 Table B-2 UMi-AV (see the module docstring).

    :param distance_m: 3D distance d (m), any shape; clipped to ≥ 1 m.
    :param height_m: UAV altitude h (m), > 0, broadcast against ``distance_m``.
    :param carrier_frequency_hz: f_c (Hz).
    :param model: ``"3gpp"`` (FSPL floor) or ``"paper"`` (no floor).
    :return: PL_LoS (dB), the broadcast shape.
    """
    _check_model(model)
    _check_frequency(carrier_frequency_hz)
    fc_term = 20.0 * math.log10(carrier_frequency_hz / 1e9)
    return _los_loss_db(_log_distance(np.asarray(distance_m, float)), np.log10(height_m), fc_term, model)


def path_loss_nlos_db(
    distance_m: np.ndarray | float,
    height_m: np.ndarray | float,
    carrier_frequency_hz: float,
    model: str = "3gpp",
) -> np.ndarray:
    """NLoS path loss PL_NLoS = max(PL_LoS, 32.4 + (43.2 − 7.6·log10 h)·log10 d + 20·log10 f_c) (dB).

    Same arguments as :func:`path_loss_los_db`; PL_LoS inside the max follows ``model``.
    """
    _check_model(model)
    _check_frequency(carrier_frequency_hz)
    fc_term = 20.0 * math.log10(carrier_frequency_hz / 1e9)
    log_d, log_h = _log_distance(np.asarray(distance_m, float)), np.log10(height_m)
    return _nlos_loss_db(log_d, log_h, _los_loss_db(log_d, log_h, fc_term, model), fc_term)


def _los_probability(r: np.ndarray, log_h: np.ndarray, model: str) -> np.ndarray:
    # Table B-1, UMi-AV, 22.5 m < h ≤ 300 m.
    d1 = np.maximum(294.05 * log_h - 432.94, 18.0)
    p1 = 233.98 * log_h - 0.95
    # The r > d1 branch, on inputs where it is defined (d1 ≥ 18 m > 0). It needs no separate r ≤ d1
    # branch: there r_far = d1, d1/r_far = 1 exactly and both formulas give exactly 1.
    r_far = np.maximum(r, d1)
    ratio = d1 / r_far
    if model == "3gpp":
        p = np.exp(r_far / -p1)  # = exp(−r/p1) exactly; the sign goes on the smaller array
        p *= 1.0 - ratio
        p += ratio  # d1/r + exp(−r/p1)·(1 − d1/r)
    else:  # paper eq. 3 as printed: d1/r + exp((d1 − r)/p1), capped at 1
        p = np.exp((d1 - r_far) / p1)
        p += ratio
        p = np.minimum(p, 1.0)
    return p


def los_probability(
    ground_distance_m: np.ndarray | float, height_m: np.ndarray | float, model: str = "3gpp"
) -> np.ndarray:
    """LoS probability P_LoS ∈ [0, 1], TR 36.777 Table B-1 UMi-AV (``"3gpp"``) or paper eq. 3 (``"paper"``).

    :param ground_distance_m: r, horizontal UAV–user distance (m), ≥ 0, any shape.
    :param height_m: UAV altitude h (m), broadcast against ``ground_distance_m``; the model needs
        p1 = 233.98·log10 h − 0.95 > 0, i.e. h > 1.01 m (3GPP states 22.5 m < h ≤ 300 m).
    :return: P_LoS, the broadcast shape. r ≤ d1 gives exactly 1.
    """
    _check_model(model)
    return _los_probability(np.asarray(ground_distance_m, float), np.log10(height_m), model)


# ---------------------------------------------------------------------- links UAV × user
def expected_path_loss_db(
    uav_xyz_m: np.ndarray, user_xy_m: np.ndarray, carrier_frequency_hz: float, model: str = "3gpp"
) -> np.ndarray:
    """Expected path loss L = P_LoS·PL_LoS + (1 − P_LoS)·PL_NLoS (dB) of every UAV–user link (paper eq. 4).

    :param uav_xyz_m: UAV positions (..., U, 3) in m; z is the altitude h > 0.
    :param user_xy_m: ground user positions (K, 2) in m (or (..., K, 2), broadcast).
    :param carrier_frequency_hz: f_c (Hz).
    :param model: ``"3gpp"`` or ``"paper"`` (MODEL.md §4).
    :return: L (dB), shape (..., U, K).
    """
    _check_model(model)
    _check_frequency(carrier_frequency_hz)
    uav = np.asarray(uav_xyz_m, dtype=float)
    user = np.asarray(user_xy_m, dtype=float)
    if uav.shape[-1:] != (3,) or user.shape[-1:] != (2,):
        raise ValueError(
            f"uav_xyz_m shape {uav.shape} / user_xy_m shape {user.shape} are invalid: "
            "expected (..., U, 3) and (K, 2)"
        )
    dx = uav[..., :, None, 0] - user[..., None, :, 0]  # [..., U, K]
    dy = uav[..., :, None, 1] - user[..., None, :, 1]
    r2 = dx * dx
    r2 += dy * dy  # squared ground distance
    h = uav[..., :, 2:3]  # [..., U, 1]
    log_h = np.log10(h)
    log_d = np.maximum(r2 + h * h, _MIN_DISTANCE_M**2)
    log_d = np.log10(log_d, out=log_d)
    log_d *= 0.5  # log10 of the 3D distance
    fc_term = 20.0 * math.log10(carrier_frequency_hz / 1e9)
    pl_los = _los_loss_db(log_d, log_h, fc_term, model)
    pl_nlos = _nlos_loss_db(log_d, log_h, pl_los, fc_term)
    p_los = _los_probability(np.sqrt(r2, out=r2), log_h, model)
    # P·PL_LoS + (1 − P)·PL_NLoS = PL_NLoS + P·(PL_LoS − PL_NLoS), in place on PL_LoS
    pl_los -= pl_nlos
    pl_los *= p_los
    pl_los += pl_nlos
    return pl_los


def mean_channel_gain(
    uav_xyz_m: np.ndarray, user_xy_m: np.ndarray, carrier_frequency_hz: float, model: str = "3gpp"
) -> np.ndarray:
    """Mean power gain 10^(−L/10) (linear, dimensionless) of every link, shape (..., U, K).

    Arguments as :func:`expected_path_loss_db`. Multiply by :func:`draw_fading` for g (paper eq. 5).
    """
    gain = expected_path_loss_db(uav_xyz_m, user_xy_m, carrier_frequency_hz, model)
    gain *= -_DB_TO_NEPER
    return np.exp(gain, out=gain)


def draw_fading(rng: np.random.Generator, shape: tuple[int, ...]) -> np.ndarray:
    """Rayleigh block fading: power |H|² ~ Exp(1) (mean 1), one independent draw per link.

    :param rng: the caller's generator (the env's ``np_random``).
    :param shape: e.g. (U, K).
    :return: |H|², ``shape``, float64, ≥ 0.
    """
    if not isinstance(rng, np.random.Generator):
        raise ValueError(f"rng={rng!r} is invalid: expected a numpy.random.Generator")
    return rng.standard_exponential(shape)

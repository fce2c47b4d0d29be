"""Channel model (MODEL.md §4): 3GPP TR 36.777 UMi-AV and the paper's eq. 3 variant, noise, fading.

Hand computations use f_c = 2 GHz, so 20·log10 f_c = 20·0.30103 = 6.020600 dB, and
FSPL = 20·log10(40π/3) + 20·log10 d + 6.020600 = 32.441772 + 20·log10 d + 6.020600.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from envs.uav_noma.channel import (
    dbm_to_w,
    draw_fading,
    expected_path_loss_db,
    los_probability,
    mean_channel_gain,
    noise_power_w,
    path_loss_los_db,
    path_loss_nlos_db,
    w_to_dbm,
)

FC_HZ = 2.0e9


def _at(h_m: float, r_m: float, model: str) -> float:
    """Expected loss of one UAV at altitude h and one user at ground distance r (along x)."""
    return float(expected_path_loss_db(np.array([[r_m, 0.0, h_m]]), np.zeros((1, 2)), FC_HZ, model)[0, 0])


# ---------------------------------------------------------------------- units and noise
def test_noise_power_from_psd_and_bandwidth():
    """−100 dBm/Hz + 10·log10(15 000) = −100 + 41.760913 = −58.239087 dBm;
    in W: 1e-13 W/Hz · 15e3 Hz = 1.5e-9 W."""
    n_w = noise_power_w(-100.0, 15e3)
    assert n_w == pytest.approx(1.5e-9, rel=1e-12)
    assert w_to_dbm(n_w) == pytest.approx(-58.239087, abs=1e-6)


def test_dbm_w_round_trip():
    # 29 dBm = 10^((29 − 30)/10) W = 10^−0.1 = 0.794328 W; 30 dBm = 1 W; 0 dBm = 1 mW.
    assert dbm_to_w(29.0) == pytest.approx(0.7943282347, rel=1e-9)
    np.testing.assert_allclose(dbm_to_w(np.array([30.0, 0.0])), [1.0, 1e-3])
    assert w_to_dbm(1e-3) == pytest.approx(0.0, abs=1e-12)
    assert w_to_dbm(0.0) == -math.inf
    np.testing.assert_allclose(w_to_dbm(dbm_to_w(np.array([-58.2, 0.0, 29.0]))), [-58.2, 0.0, 29.0])


def test_bad_inputs_raise_with_the_value():
    with pytest.raises(ValueError, match="bandwidth_hz=0"):
        noise_power_w(-100.0, 0)
    with pytest.raises(ValueError, match="p_w"):
        w_to_dbm(-1.0)
    with pytest.raises(ValueError, match="model='umi'"):
        path_loss_los_db(100.0, 100.0, FC_HZ, model="umi")
    with pytest.raises(ValueError, match="uav_xyz_m shape"):
        expected_path_loss_db(np.zeros((2, 2)), np.zeros((3, 2)), FC_HZ)
    with pytest.raises(ValueError, match="rng"):
        draw_fading(np.random, (2, 3))


# ---------------------------------------------------------------------- path loss
@pytest.mark.parametrize("model", ["3gpp", "paper"])
def test_expected_loss_pure_los_point(model):
    """h = 100, r = 100: d1 = 294.05·2 − 432.94 = 155.16 ≥ r → P_LoS = 1 in both models.

    d = √(100² + 100²) = 141.421356, log10 d = 2.150515;
    PL_LoS = 30.9 + (22.25 − 0.5·2)·2.150515 + 6.020600 = 30.9 + 45.698444 + 6.020600 = 82.619044
    (FSPL = 32.441772 + 43.010300 + 6.020600 = 81.472672, lower: no floor).
    """
    assert _at(100.0, 100.0, model) == pytest.approx(82.619044, abs=1e-5)


def test_expected_loss_mixed_point_3gpp_vs_paper():
    """h = 100, r = 300: d = √100 000 = 316.227766, log10 d = 2.5 exactly.

    PL_LoS = 30.9 + 21.25·2.5 + 6.020600 = 90.045600;
    PL_NLoS = 32.4 + (43.2 − 7.6·2)·2.5 + 6.020600 = 108.420600.
    d1 = 155.16, p1 = 233.98·2 − 0.95 = 467.01.
    3gpp: P = 155.16/300 + e^(−300/467.01)·(1 − 155.16/300) = 0.517200 + 0.526037·0.482800 = 0.771170,
          L = 0.771170·90.045600 + 0.228830·108.420600 = 94.250343.
    paper: 0.517200 + e^((155.16 − 300)/467.01) = 0.517200 + 0.733342 > 1 → P = 1, L = 90.045600.
    """
    assert _at(100.0, 300.0, "3gpp") == pytest.approx(94.250343, abs=1e-5)
    assert _at(100.0, 300.0, "paper") == pytest.approx(90.045600, abs=1e-5)


def test_expected_loss_far_point_both_models():
    """h = 50, r = 800: log10 h = 1.698970, d = √(800² + 50²) = 801.560977, log10 d = 2.903937.

    PL_LoS = 30.9 + (22.25 − 0.849485)·2.903937 + 6.020600 = 99.066338
    PL_NLoS = 32.4 + (43.2 − 12.912172)·2.903937 + 6.020600 = 126.374531
    d1 = 294.05·1.698970 − 432.94 = 66.642130, p1 = 233.98·1.698970 − 0.95 = 396.575002
    3gpp: P = 66.642130/800 + e^(−800/396.575)·(1 − 0.083303) = 0.083303 + 0.133018·0.916697 = 0.205240
          L = 0.205240·99.066338 + 0.794760·126.374531 = 120.769807
    paper: P = 0.083303 + e^((66.642130 − 800)/396.575) = 0.083303 + 0.157358 = 0.240661
          L = 0.240661·99.066338 + 0.759339·126.374531 = 119.802510
    """
    assert _at(50.0, 800.0, "3gpp") == pytest.approx(120.769807, abs=1e-5)
    assert _at(50.0, 800.0, "paper") == pytest.approx(119.802510, abs=1e-5)


def test_fspl_floor_binds_only_in_3gpp():
    """d = 1 m (log10 d = 0): formula 30.9 + 0 + 6.020600 = 36.920600
    < FSPL 32.441772 + 0 + 6.020600 = 38.462372.

    A 0.5 m distance is clipped to 1 m. At h = d = 5 m (log 0.698970): formula
    30.9 + (22.25 − 0.349485)·0.698970 + 6.020600 = 52.228403
    < FSPL 32.441772 + 13.979400 + 6.020600 = 52.441772.
    """
    np.testing.assert_allclose(
        path_loss_los_db([1.0, 0.5], 100.0, FC_HZ, "3gpp"), [38.462372, 38.462372], atol=1e-6
    )
    np.testing.assert_allclose(
        path_loss_los_db([1.0, 0.5], 100.0, FC_HZ, "paper"), [36.920600, 36.920600], atol=1e-6
    )
    assert float(path_loss_los_db(5.0, 5.0, FC_HZ, "3gpp")) == pytest.approx(52.441772, abs=1e-6)
    assert float(path_loss_los_db(5.0, 5.0, FC_HZ, "paper")) == pytest.approx(52.228403, abs=1e-6)
    # Inside the design's altitude range the floor is inactive: h = 20, r = 10 (d = 22.360680).
    assert _at(20.0, 10.0, "3gpp") == pytest.approx(_at(20.0, 10.0, "paper"))


def test_nlos_max_with_los_binds_only_far_above_the_model_range():
    """h = d = 2000 m (log 3.301030): NLoS formula 32.4 + (43.2 − 25.087828)·3.301030 + 6.020600 = 98.209423
    is below PL_LoS = 30.9 + (22.25 − 1.650515)·3.301030 + 6.020600 = 104.920118, so PL_NLoS = PL_LoS.
    (For h ≤ 300 m the NLoS formula is always the larger: at h = 100, d = 316.23 it is 108.4206 vs 90.0456.)
    """
    assert float(path_loss_nlos_db(2000.0, 2000.0, FC_HZ, "3gpp")) == pytest.approx(104.920118, abs=1e-6)
    assert float(path_loss_nlos_db(2000.0, 2000.0, FC_HZ, "paper")) == pytest.approx(104.920118, abs=1e-6)
    assert float(path_loss_nlos_db(316.227766, 100.0, FC_HZ)) == pytest.approx(108.420600, abs=1e-5)


# ---------------------------------------------------------------------- LoS probability
@pytest.mark.parametrize("model", ["3gpp", "paper"])
def test_los_probability_is_one_up_to_d1(model):
    # h = 100: d1 = 155.16; h = 20: d1 = max(294.05·1.301030 − 432.94, 18) = max(−50.39, 18) = 18.
    np.testing.assert_array_equal(los_probability([0.0, 100.0, 155.16], 100.0, model), [1.0, 1.0, 1.0])
    np.testing.assert_array_equal(los_probability([0.0, 18.0], 20.0, model), [1.0, 1.0])


def test_los_probability_above_d1():
    """h = 100, r = 1000: d1/r = 0.155160.
    3gpp: 0.155160 + e^(−1000/467.01)·0.844840 = 0.155160 + 0.117504·0.844840 = 0.254432.
    paper: 0.155160 + e^((155.16 − 1000)/467.01) = 0.155160 + 0.163811 = 0.318971.
    h = 20 (d1 = 18, p1 = 233.98·1.301030 − 0.95 = 303.464998), r = 100:
    3gpp: 0.18 + e^(−100/303.465)·0.82 = 0.18 + 0.719264·0.82 = 0.769796.
    paper: min(1, 0.18 + e^(−82/303.465)) = 0.18 + 0.763217 = 0.943217.
    """
    np.testing.assert_allclose(los_probability(1000.0, 100.0, "3gpp"), 0.254432, atol=1e-6)
    np.testing.assert_allclose(los_probability(1000.0, 100.0, "paper"), 0.318971, atol=1e-6)
    np.testing.assert_allclose(los_probability(100.0, 20.0, "3gpp"), 0.769796, atol=1e-6)
    np.testing.assert_allclose(los_probability(100.0, 20.0, "paper"), 0.943217, atol=1e-6)


@settings(max_examples=60, deadline=None)
@given(
    r=st.floats(0.0, 5000.0),
    h=st.floats(20.0, 150.0),
    model=st.sampled_from(["3gpp", "paper"]),
)
def test_los_probability_in_unit_interval_and_nonincreasing(r, h, model):
    p, p_farther = los_probability(np.array([r, r + 10.0]), h, model)
    assert 0.0 <= p_farther <= p <= 1.0


# ---------------------------------------------------------------------- links, shapes, fading
def test_link_shapes_broadcast_and_gain_is_ten_to_minus_loss():
    rng = np.random.default_rng(0)
    uav = np.concatenate(
        [rng.uniform(0, 1000, (7, 3, 2)), rng.uniform(20, 150, (7, 3, 1))], axis=-1
    )  # [7, U, 3]
    users = rng.uniform(0, 1000, (5, 2))
    loss = expected_path_loss_db(uav, users, FC_HZ)
    assert loss.shape == (7, 3, 5)
    # Batch element 4, UAV 2, user 1 computed alone equals its entry in the batched call.
    assert _loss_one(uav[4, 2], users[1]) == pytest.approx(loss[4, 2, 1])
    np.testing.assert_allclose(mean_channel_gain(uav, users, FC_HZ), 10 ** (-loss / 10), rtol=1e-12)


def _loss_one(uav_xyz, user_xy):
    r = float(np.hypot(*(uav_xyz[:2] - user_xy)))
    return _at(float(uav_xyz[2]), r, "3gpp")


def test_directly_overhead_is_finite():
    loss = expected_path_loss_db(np.array([[3.0, 4.0, 20.0]]), np.array([[3.0, 4.0]]), FC_HZ)
    # r = 0 → P_LoS = 1, d = h = 20: 30.9 + (22.25 − 0.650515)·1.301030 + 6.020600
    # = 30.9 + 28.101578 + 6.020600 = 65.022178 (FSPL = 32.441772 + 26.020600 + 6.020600 = 64.482972 is lower)
    assert float(loss[0, 0]) == pytest.approx(65.022178, abs=1e-5)


def test_fading_is_unit_mean_exponential_and_reproducible():
    a = draw_fading(np.random.default_rng(7), (3, 4000))
    b = draw_fading(np.random.default_rng(7), (3, 4000))
    np.testing.assert_array_equal(a, b)
    assert a.shape == (3, 4000) and np.all(a >= 0)
    # Exp(1): mean 1, P(|H|² > 1) = e^−1 = 0.3679; 12 000 draws → std of the mean ≈ 0.009.
    assert a.mean() == pytest.approx(1.0, abs=0.04)
    assert np.mean(a > 1.0) == pytest.approx(math.exp(-1.0), abs=0.02)

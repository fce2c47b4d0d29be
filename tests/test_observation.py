"""State abstraction (eq. 22, MODEL.md §7): own UAV and users first, scaled to [0, 1]."""

import numpy as np
import pytest

from envs.uav_noma.observation import (
    USER_ROW_FEATURES,
    USER_VELOCITY_FEATURES,
    abstract_state,
    own_user_rows,
    serving_snr_db,
    user_offsets,
)

LOWER = np.array([0.0, 0.0, 20.0])
UPPER = np.array([1000.0, 1000.0, 150.0])


def test_serving_snr_at_full_power():
    gain = np.array([[1e-8, 1e-10], [1e-9, 1e-7]])
    serving = np.array([0, 1])
    # user 0: 1.0 W · 1e-8 / 1e-9 = 10 → 10 dB ; user 1: 1.0 · 1e-7 / 1e-9 = 100 → 20 dB
    np.testing.assert_allclose(serving_snr_db(gain, serving, 1.0, 1e-9), [10.0, 20.0])


def test_layout_own_uav_and_users_first_sorted_weakest_first():
    uav = np.array([[100.0, 200.0, 20.0], [500.0, 500.0, 150.0], [1000.0, 0.0, 85.0]])
    snr = np.array([0.0, 60.0, 20.0, -20.0, 40.0])  # → csi (snr+20)/80 = .25, 1, .5, 0, .75
    serving = np.array([1, 1, 0, 2, 1])
    s = abstract_state(1, uav, snr, serving, LOWER, UPPER, (-20.0, 60.0))
    assert s.dtype == np.float32 and s.shape == (3 * 3 + 5,)
    # own UAV 1, then UAVs 0 and 2; z scaled (h - 20) / 130
    np.testing.assert_allclose(s[:9], [0.5, 0.5, 1.0, 0.1, 0.2, 0.0, 1.0, 0.0, 65 / 130], rtol=1e-6)
    # own users (0, 1, 4) sorted: .25, .75, 1 ; then UAV 0's user 2 (.5) ; then UAV 2's user 3 (0)
    np.testing.assert_allclose(s[9:], [0.25, 0.75, 1.0, 0.5, 0.0], rtol=1e-6)


def test_user_offsets_in_csi_order_padded_to_capacity():
    uav = np.array([[100.0, 200.0, 20.0], [500.0, 500.0, 150.0]])
    users = np.array([[900.0, 500.0], [500.0, 100.0], [0.0, 0.0]])
    csi = np.array([0.8, 0.3, 0.5])
    serving = np.array([1, 1, 0])
    s = user_offsets(1, uav, users, csi, serving, capacity=3, area_size_m=1000.0)
    # own users 0 and 1, weakest CSI first: user 1 (0, −400) → (0.5, 0.3); user 0 (+400, 0) → (0.7, 0.5)
    np.testing.assert_allclose(s, [0.5, 0.3, 0.7, 0.5, 0.5, 0.5], rtol=1e-6)
    assert s.dtype == np.float32


def test_own_user_rows_hold_3d_offsets_csi_and_validity_in_csi_order():
    uav = np.array([[100.0, 200.0, 20.0], [500.0, 500.0, 150.0]])
    users = np.array([[900.0, 500.0], [500.0, 100.0], [0.0, 0.0]])
    csi = np.array([0.8, 0.3, 0.5])
    serving = np.array([1, 1, 0])
    rows = own_user_rows(1, uav, users, csi, serving, capacity=3, scale_m=50.0)
    assert USER_ROW_FEATURES == ("dx", "dy", "dz", "csi", "valid") and rows.dtype == np.float32
    # weakest first: user 1 (0, −400) m → (0, −8); user 0 (+400, 0) → (8, 0); dz = −150/50 = −3
    np.testing.assert_allclose(rows, [[0, -8, -3, 0.3, 1], [8, 0, -3, 0.8, 1], [0, 0, 0, 0, 0]], rtol=1e-6)


def test_csi_is_clipped_and_flat_axis_scales_to_zero():
    uav = np.array([[0.0, 0.0, 100.0]])
    s = abstract_state(0, uav, np.array([-50.0, 99.0]), np.array([0, 0]), LOWER * [1, 1, 0] + [0, 0, 100],
                       UPPER * [1, 1, 0] + [0, 0, 100], (-20.0, 60.0))  # fmt: skip
    assert s[2] == 0.0  # 2D flight: zero-height box
    np.testing.assert_allclose(s[3:], [0.0, 1.0])


@pytest.mark.parametrize("acting", [0, 1, 2])
def test_every_uav_sees_itself_first(acting):
    uav = np.arange(9, dtype=float).reshape(3, 3) * 10 + 20
    s = abstract_state(acting, uav, np.zeros(3), np.array([0, 1, 2]), LOWER, UPPER, (-20.0, 60.0))
    np.testing.assert_allclose(s[:3], (uav[acting] - LOWER) / (UPPER - LOWER), rtol=1e-6)


def test_own_user_rows_append_the_velocities_of_the_own_users_in_the_same_order():
    uav = np.array([[100.0, 200.0, 20.0], [500.0, 500.0, 150.0]])
    users = np.array([[900.0, 500.0], [500.0, 100.0], [0.0, 0.0]])
    velocity = np.array([[0.5, 0.0], [0.0, -1.0], [0.3, 0.3]])  # already / V_max
    rows = own_user_rows(1, uav, users, np.array([0.8, 0.3, 0.5]), np.array([1, 1, 0]), 3, 50.0, velocity)
    assert USER_VELOCITY_FEATURES == ("vx", "vy") and rows.shape == (3, 7)
    np.testing.assert_allclose(rows[:, 5:], [[0.0, -1.0], [0.5, 0.0], [0.0, 0.0]])  # user 1, user 0, pad


def test_env_user_velocity_is_the_last_steps_displacement_over_v_max():
    """Zero in the first second; then (p(t) − p(t − Δt)) / (Δt · V_max) per own user, in the CSI order."""
    import gymnasium as gym

    from envs.uav_noma.observation import own_users_in_csi_order

    env = gym.make(  # one UAV: it serves every user, so every row is checked
        "UAVNoma-v0",
        n_uavs=1,
        n_users=4,
        observe_user_set=True,
        user_offset_scale_m=50.0,
        observe_user_velocity=True,
    ).unwrapped
    obs, _ = env.reset(seed=5)
    assert obs["users"].shape == (env.cfg.capacity, 7) and not obs["users"][:, 5:].any()
    rng = np.random.default_rng(0)
    before = np.array(env.sim.user_xy_m)
    for turn in range(3 * env.cfg.n_uavs):
        obs, *_ = env.step(int(rng.choice(np.flatnonzero(obs["action_mask"]))))
        if turn % env.cfg.n_uavs == env.cfg.n_uavs - 1:  # a second has passed: obs is the next second's
            after = np.array(env.sim.user_xy_m)
            own = own_users_in_csi_order(env.sim.acting_uav, env._csi, np.array(env.sim.serving))
            expected = (after - before)[own] / env.cfg.step_s / env.cfg.max_user_speed_mps
            np.testing.assert_allclose(obs["users"][: own.size, 5:], expected, rtol=1e-5, atol=1e-7)
            assert env.observation_space["users"].contains(obs["users"])
            assert own.size == 4 and np.abs(obs["users"][:, 5:]).max() > 0.1  # the users do move
            before = after

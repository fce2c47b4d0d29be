"""Reward eq. 26 and the QoS rule of MODEL.md §8; batched candidate scoring against a reference loop."""

import numpy as np
import pytest

from envs.uav_noma.env import UAVNomaEnv
from envs.uav_noma.reward import candidate_rates_bps, qos_penalty_exponent, rates_bps, reward


def test_reward_formula():
    # 120 kb/s sum rate, scale 0.01 → 1.2 ; halved when λ = 1
    assert reward(120e3, 0, 0.01) == pytest.approx(1.2)
    assert reward(120e3, 1, 0.01) == pytest.approx(0.6)


def test_qos_rule():
    qos = 150.0
    ok = np.array([200.0, 300.0])
    bad = np.array([100.0, 300.0])
    some_fix = np.array([[100.0, 300.0], [160.0, 200.0]])  # second candidate meets QoS for everyone
    no_fix = np.array([[100.0, 300.0], [140.0, 400.0]])
    assert qos_penalty_exponent(ok, qos, some_fix) == 0  # nobody below QoS
    assert qos_penalty_exponent(bad, qos, some_fix) == 1
    assert qos_penalty_exponent(bad, qos, no_fix) == 0  # "λ would not rise where no action satisfies QoS"


def test_candidate_rates_match_stepping_each_action_from_a_copy():
    env = UAVNomaEnv(n_uavs=3, n_users=6)
    env.reset(seed=4)
    env.step(int(np.flatnonzero(env.action_masks())[5]))  # now UAV 1 acts
    u = env.sim.acting_uav
    valid = env.sim.valid_actions()
    batched = candidate_rates_bps(
        env.cfg, env.table, env.sim.links(), u, valid, env.sim.lower_m, env.sim.upper_m
    )
    assert batched.shape == (valid.size, 6)
    state = env.__dict__.copy()
    for row, a in zip(batched, valid, strict=True):  # reference: really take the action
        env.__dict__.update(state)
        _, _, _, _, info = env.step(int(a))
        np.testing.assert_allclose(row / 1e3, info["user_rates_kbps"], rtol=1e-12)
    env.__dict__.update(state)
    np.testing.assert_allclose(rates_bps(env.cfg, env.sim.links()).shape, (6,))

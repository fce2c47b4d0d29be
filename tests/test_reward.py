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


def test_candidate_rewards_and_action_mean_potential_hand_values():
    from envs.uav_noma.reward import action_mean_potential, candidate_rewards

    rates = np.array([[200.0, 300.0], [100.0, 50.0]])  # bit/s; only the first meets R_QoS = 150 for all
    # λ = (0, 1): 0.1 · (0.5 kb/s, 0.15 kb/s) / (1, 2)
    np.testing.assert_allclose(candidate_rewards(rates, 150.0, 0.1), [0.05, 0.0075])
    assert action_mean_potential(rates, 150.0, 0.1) == pytest.approx(0.02875)
    # no candidate meets QoS: λ never rises (eq. 26's "no action satisfies QoS")
    np.testing.assert_allclose(candidate_rewards(rates, 1e6, 1.0), [0.5, 0.15])


@pytest.mark.parametrize("shaping", ["action_mean", "mean_rate"])
def test_shaping_is_potential_based_the_discounted_return_moves_by_minus_phi_of_the_start(shaping):
    """Σ_k γ^k r'_k = Σ_k γ^k r_k − Φ(s_0) exactly (Φ = 0 at the end): the optimal policies are kept."""
    gamma, kwargs = 0.9, {"duration_s": 8.0, "n_uavs": 2, "n_users": 4}
    plain = UAVNomaEnv(**kwargs)
    shaped = UAVNomaEnv(**kwargs, reward_shaping=shaping, shaping_gamma=gamma, shaping_scale=3.0)
    obs, _ = plain.reset(seed=4)
    shaped.reset(seed=4)
    phi_0 = shaped._potential()
    rng = np.random.default_rng(0)
    plain_return = shaped_return = 0.0
    for k in range(16):
        action = int(rng.choice(np.flatnonzero(obs["action_mask"])))
        obs, r, terminated, _, info = plain.step(action)
        _, r_shaped, shaped_terminated, _, shaped_info = shaped.step(action)
        assert shaped_info["throughput_mb"] == info["throughput_mb"]  # the true throughput is untouched
        plain_return += gamma**k * r
        shaped_return += gamma**k * r_shaped
    assert terminated and shaped_terminated
    assert shaped_return == pytest.approx(plain_return - phi_0, rel=1e-9, abs=1e-9)


def test_bad_shaping_fields_are_rejected():
    with pytest.raises(ValueError, match="reward_shaping='potential'"):
        UAVNomaEnv(reward_shaping="potential")
    with pytest.raises(ValueError, match=r"shaping_gamma=1\.5"):
        UAVNomaEnv(shaping_gamma=1.5)
    with pytest.raises(ValueError, match="shaping_scale=0"):
        UAVNomaEnv(shaping_scale=0)


def test_agent_potential_is_the_acting_uavs_own_users_mean_rate_before_its_move():
    """info["agent_potential"] = scale · reward_scale · Σ_{k∈C_u} R̄_k (kb/s) before u's move; r unchanged."""
    kwargs = {"duration_s": 4.0, "n_uavs": 2, "n_users": 4}
    plain, env = (
        UAVNomaEnv(**kwargs),
        UAVNomaEnv(**kwargs, agent_potential="own_mean_rate", shaping_scale=3.0),
    )
    obs, _ = plain.reset(seed=2)
    env.reset(seed=2)
    rng = np.random.default_rng(1)
    for _ in range(8):
        u, links = env.sim.acting_uav, env.sim.links(mean_channel=True)
        own_rate_kbps = rates_bps(env.cfg, links)[links.serving == u].sum() / 1e3
        action = int(rng.choice(np.flatnonzero(obs["action_mask"])))
        obs, r, *_ = plain.step(action)
        _, r_env, _, _, info = env.step(action)
        assert info["agent_potential"] == pytest.approx(3.0 * 0.1 * own_rate_kbps, rel=1e-12)
        assert r_env == r  # the reward is untouched: the learner adds the shaping
    with pytest.raises(ValueError, match="agent_potential='own'"):
        UAVNomaEnv(agent_potential="own")


def test_agent_rewards_split_the_reward_by_serving_uav():
    """info["agent_rewards"][u] = reward_scale · Σ_{k∈C_u} R_k (kb/s) / 2^λ; the parts sum to r."""
    env = UAVNomaEnv(duration_s=4.0, n_uavs=3, n_users=6, agent_rewards=True)
    obs, _ = env.reset(seed=3)
    rng = np.random.default_rng(2)
    for _ in range(12):
        serving = np.array(env.sim.serving)
        obs, r, _, _, info = env.step(int(rng.choice(np.flatnonzero(obs["action_mask"]))))
        kbps = info["user_rates_kbps"]
        expected = [0.1 * kbps[serving == u].sum() / 2.0 ** info["qos_penalty"] for u in range(3)]
        assert info["agent_rewards"] == pytest.approx(expected, rel=1e-12)
        assert info["agent_rewards"].sum() == pytest.approx(r, rel=1e-12)


def test_mean_channel_reward_is_greedys_score_of_the_taken_action():
    """reward_channel="mean": r = the score greedy gives the executed action (|H|² = 1, the same λ rule);
    the throughput and the rate metrics stay faded, and agent_rewards split the mean-channel reward."""
    faded = UAVNomaEnv(duration_s=4.0, n_uavs=3, n_users=6, agent_rewards=True)
    mean = UAVNomaEnv(duration_s=4.0, n_uavs=3, n_users=6, agent_rewards=True, reward_channel="mean")
    faded.reset(seed=3)
    mean.reset(seed=3)
    rng = np.random.default_rng(2)
    differs = 0
    for _ in range(12):
        sim = mean.sim
        valid = sim.valid_actions()
        scores = candidate_rates_bps(
            sim.cfg, sim.table, sim.links(mean_channel=True), sim.acting_uav, valid, sim.lower_m, sim.upper_m
        )
        serving = np.array(sim.serving)
        a = int(rng.choice(valid))
        rates = scores[valid == a][0]
        lam = qos_penalty_exponent(rates, sim.cfg.qos_rate_bps, scores)
        _, r_faded, _, _, info_faded = faded.step(a)
        _, r, _, _, info = mean.step(a)
        assert r == pytest.approx(reward(rates.sum(), lam, 0.1), rel=1e-12)
        expected = [0.1 * rates[serving == u].sum() / 1e3 / 2.0**lam for u in range(3)]
        assert info["agent_rewards"] == pytest.approx(expected, rel=1e-12)
        assert info["throughput_mb"] == info_faded["throughput_mb"]
        assert np.array_equal(info["user_rates_kbps"], info_faded["user_rates_kbps"])
        differs += r != pytest.approx(r_faded, rel=1e-9)
    assert differs > 6  # with fading the two rewards are different signals


def test_mean_channel_reward_equals_the_faded_one_without_fading():
    envs_ = [UAVNomaEnv(duration_s=3.0, fading=False, reward_channel=c) for c in ("faded", "mean")]
    for env in envs_:
        env.reset(seed=5)
    rng = np.random.default_rng(0)
    for _ in range(9):
        a = int(rng.choice(np.flatnonzero(envs_[0].action_masks())))
        (_, r0, *_), (_, r1, *_) = (env.step(a) for env in envs_)
        assert r1 == pytest.approx(r0, rel=1e-12)


def test_reward_channel_is_validated():
    with pytest.raises(ValueError, match="reward_channel"):
        UAVNomaEnv(reward_channel="expected")

"""UAVNoma-v0: the Gymnasium contract, turn-based semantics (MODEL.md §2), variants and invariants."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env as gym_check_env
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from stable_baselines3.common.env_checker import check_env as sb3_check_env

import envs  # noqa: F401  (registers UAVNoma-v0)
from envs.uav_noma.env import UAVNomaEnv

SHORT = {"duration_s": 6.0, "recluster_interval_s": 2.0}

VARIANTS = {
    "default": {},
    "oma": {"access": "oma"},
    "paper_channel": {"channel": "paper"},
    "no_masking": {"action_masking": False},
    "2d": {"flight_dims": 2},
    "no_recluster": {"recluster_interval_s": None},
    "equal_clusters": {"equal_clusters": True},
    "mask_out_of_box": {"mask_out_of_box": True},
    "scenario_seed": {"scenario_seed": 3},
    "user_start": {"user_start_radius_m": 150.0},
    "no_fading": {"fading": False},
    "extra_obs": {
        "observe_agent_index": True,
        "observe_cluster_size": True,
        "observe_time_to_go": True,
        "observe_user_offsets": True,
    },
    "user_set": {"observe_user_set": True, "user_offset_scale_m": 50.0},
    "user_velocity": {"observe_user_set": True, "user_offset_scale_m": 50.0, "observe_user_velocity": True},
}


def random_valid_action(env, rng):
    return int(rng.choice(np.flatnonzero(env.unwrapped.action_masks())))


@pytest.mark.parametrize("variant", list(VARIANTS))
def test_gymnasium_and_sb3_env_checkers_pass(variant):
    env = gym.make("UAVNoma-v0", **{**SHORT, **VARIANTS[variant]}).unwrapped
    gym_check_env(env, skip_render_check=True)
    sb3_check_env(UAVNomaEnv(**{**SHORT, **VARIANTS[variant]}), warn=False)


def test_make_passes_config_fields_and_rejects_typos():
    env = gym.make("UAVNoma-v0", n_uavs=2, n_users=3)
    assert env.unwrapped.cfg.n_uavs == 2
    assert env.observation_space["obs"].shape == (3 * 2 + 3,)
    assert env.action_space.n == 217
    with pytest.raises(ValueError, match="did you mean 'n_users'"):
        gym.make("UAVNoma-v0", n_user=3)


def test_turn_order_time_and_termination():
    env = UAVNomaEnv(**SHORT)
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    uavs, times, delivered = [], [], []
    for k in range(6 * 3):
        _, _, terminated, truncated, info = env.step(random_valid_action(env, rng))
        uavs.append(info["uav"])
        times.append(info["t"])
        delivered.append(info["delivered_mb"])
        assert not truncated
        assert terminated == (k == 6 * 3 - 1)
    assert uavs == [0, 1, 2] * 6
    assert times == [float(t) for t in range(6) for _ in range(3)]
    # R(t) is booked once per time step, after the last UAV's turn
    assert all(d == 0.0 for d, u in zip(delivered, uavs, strict=True) if u != 2)
    assert info["throughput_mb"] == pytest.approx(sum(delivered))
    assert {"sum_rate_kbps", "user_rates_kbps", "min_rate_kbps", "qos_penalty", "invalid_action",
            "cluster_sizes", "t", "uav"} <= info.keys()  # fmt: skip


def test_mask_is_the_acting_uavs_block_and_matches_action_masks():
    env = UAVNomaEnv()
    obs, _ = env.reset(seed=3)
    for _ in range(9):
        u = env.sim.acting_uav
        n = env.sim.cluster_sizes[u]
        mask = env.action_masks()
        np.testing.assert_array_equal(obs["action_mask"].astype(bool), mask)
        lo, hi = env.table.offsets[n], env.table.offsets[n + 1]
        assert mask[lo:hi].all() and mask.sum() == hi - lo
        obs, *_ = env.step(int(np.flatnonzero(mask)[0]))


def test_action_masks_and_step_before_reset_say_call_reset_first():
    """Before the first reset no UAV acts: a clear ResetNeeded, not an AttributeError on a private field."""
    from sb3_contrib.common.maskable.utils import get_action_masks
    from stable_baselines3.common.vec_env import DummyVecEnv

    env = UAVNomaEnv(**SHORT)
    with pytest.raises(gym.error.ResetNeeded, match=r"action_masks\(\) was called before reset\(\)"):
        env.action_masks()
    with pytest.raises(gym.error.ResetNeeded, match=r"step\(\) was called before reset\(\)"):
        env.step(0)
    venv = DummyVecEnv([lambda: gym.make("UAVNoma-v0", **SHORT)])
    with pytest.raises(gym.error.ResetNeeded, match="call reset"):
        get_action_masks(venv)
    venv.reset()
    assert get_action_masks(venv).shape == (1, env.action_space.n)
    env.reset(seed=0)
    assert env.action_masks().any()


def test_episode_length_is_the_number_of_turns_until_terminated():
    env = UAVNomaEnv(n_uavs=2, n_users=4, duration_s=4.0, step_s=2.0)
    assert env.episode_length == (4 // 2) * 2
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    ends = [env.step(random_valid_action(env, rng))[2] for _ in range(env.episode_length)]
    assert ends == [False] * (env.episode_length - 1) + [True]
    assert gym.make("UAVNoma-v0", n_uavs=4, n_users=8).unwrapped.episode_length == 180 * 4


def test_invalid_action_without_masking_moves_keeps_gear_and_is_penalized():
    env = UAVNomaEnv(action_masking=False, fading=False)
    env.reset(seed=1)
    assert env.action_masks().all()
    u = env.sim.acting_uav
    n = int(env.sim.cluster_sizes[u])
    wrong_block = 4 if n != 4 else 1
    level, ratio = env.sim.level_fraction[u], env.sim.split_ratio[u]
    xyz = env.sim.uav_xyz_m[u].copy()
    a = env.table.index(wrong_block, 0, 0)  # move +x
    _, r, _, _, info = env.step(a)
    assert info["invalid_action"] and info["qos_penalty"] == 1
    assert env.sim.uav_xyz_m[u, 0] == pytest.approx(xyz[0] + 5.0)
    assert env.sim.level_fraction[u] == level and env.sim.split_ratio[u] == ratio
    assert r == pytest.approx(env.cfg.reward_scale * info["sum_rate_kbps"] / 2)


def test_2d_keeps_altitude_and_masks_vertical_moves():
    env = UAVNomaEnv(flight_dims=2, **SHORT)
    env.reset(seed=0)
    rng = np.random.default_rng(1)
    for _ in range(18):
        mask = env.action_masks()
        assert not mask[np.isin(env.table.move, [4, 5])].any()
        env.step(random_valid_action(env, rng))
        assert np.all(env.sim.uav_xyz_m[:, 2] == 100.0)


def test_reclustering_happens_at_every_interval_only():
    env = UAVNomaEnv(duration_s=10.0, recluster_interval_s=4.0, max_user_speed_mps=10.0)
    env.reset(seed=5)
    calls = []
    original = env._recluster
    env._recluster = lambda: (calls.append(env.sim.t_s), original())[1]
    rng = np.random.default_rng(0)
    done = False
    while not done:
        _, _, done, _, _ = env.step(random_valid_action(env, rng))
    assert calls == [4.0, 8.0]


def test_render_rgb_array():
    env = UAVNomaEnv(render_mode="rgb_array")
    env.reset(seed=0)
    frame = env.render()
    assert frame.dtype == np.uint8 and frame.ndim == 3 and frame.shape[2] == 3
    assert UAVNomaEnv().render() is None
    with pytest.raises(ValueError, match="render_mode"):
        UAVNomaEnv(render_mode="human")


def test_simulator_view_is_read_only():
    env = UAVNomaEnv()
    env.reset(seed=0)
    with pytest.raises(ValueError):
        env.sim.uav_xyz_m[0, 0] = 1.0


def rollout(env, seed):
    obs, _ = env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    trace = [obs["obs"].copy()]
    done = False
    while not done:
        obs, r, done, _, info = env.step(random_valid_action(env, rng))
        trace.append(np.r_[obs["obs"], r, info["user_rates_kbps"]])
    return np.concatenate(trace)


def test_same_seed_same_episode_and_other_seed_differs():
    a = rollout(UAVNomaEnv(**SHORT), 11)
    b = rollout(UAVNomaEnv(**SHORT), 11)
    c = rollout(UAVNomaEnv(**SHORT), 12)
    np.testing.assert_array_equal(a, b)
    assert a.shape != c.shape or not np.array_equal(a, c)


small_configs = st.fixed_dictionaries(
    {
        "n_uavs": st.integers(1, 4),
        "max_users_per_uav": st.integers(1, 4),
        "access": st.sampled_from(["noma", "oma"]),
        "channel": st.sampled_from(["3gpp", "paper"]),
        "flight_dims": st.sampled_from([2, 3]),
        "mask_out_of_box": st.booleans(),
        "action_masking": st.booleans(),
        "max_user_speed_mps": st.sampled_from([0.0, 10.0, 30.0]),
        "uav_step_m": st.sampled_from([5.0, 200.0]),
    }
).flatmap(lambda c: st.integers(1, c["n_uavs"] * c["max_users_per_uav"]).map(lambda k: {**c, "n_users": k}))


@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(cfg=small_configs, seed=st.integers(0, 2**16))
def test_invariants_under_random_valid_actions(cfg, seed):
    env = UAVNomaEnv(duration_s=5.0, recluster_interval_s=2.0, **cfg)
    env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    sim = env.sim
    done = False
    while not done:
        true_valid = sim.valid_actions()
        assert true_valid.size >= 1
        assert env.action_masks().any()
        _, r, done, _, info = env.step(int(rng.choice(true_valid)))
        assert np.all(sim.uav_xyz_m >= sim.lower_m) and np.all(sim.uav_xyz_m <= sim.upper_m)
        assert sim.serving.shape == (cfg["n_users"],)
        assert np.all((sim.serving >= 0) & (sim.serving < cfg["n_uavs"]))
        assert sim.cluster_sizes.sum() == cfg["n_users"]
        assert np.all(sim.cluster_sizes <= cfg["max_users_per_uav"])
        assert np.all(sim.level_fraction * env.cfg.max_tx_power_w <= env.cfg.max_tx_power_w * (1 + 1e-12))
        rates = info["user_rates_kbps"]
        assert np.all(np.isfinite(rates)) and np.all(rates >= 0)
        assert np.isfinite(r) and r >= 0
        assert not info["invalid_action"]


def test_reset_with_a_seed_repeats_the_episode_on_the_same_instance():
    """The map is drawn on the first reset only, without consuming the episode's random stream."""
    env = UAVNomaEnv(**SHORT)
    first = rollout(env, 21)
    rollout(env, 5)
    again = rollout(env, 21)
    np.testing.assert_array_equal(first, again)
    np.testing.assert_array_equal(first, rollout(UAVNomaEnv(**SHORT), 21))

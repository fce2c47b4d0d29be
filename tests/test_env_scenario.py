"""The scenario (MODEL.md §3.3, §13): ``scenario_seed`` fixes map, debris and destinations in every env;
``user_start_radius_m`` places the users round the CCC, the paper's three pairs by default."""

import re

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from envs.uav_noma.config import PAPER_USER_START_RADIUS_M, ScenarioConfig
from envs.uav_noma.env import UAVNomaEnv
from envs.uav_noma.mobility import user_start_points

TRAIN_SEED, EVAL_SEEDS = 0, list(range(10000, 10020))  # as experiments.evaluation (MODEL.md §12.1)


def user_track(env: UAVNomaEnv, seed: int) -> np.ndarray:
    """Every user's position at every time step of one episode under random valid actions: (T + 1, K, 2)."""
    env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    track, done = [env.sim.user_xy_m.copy()], False
    while not done:
        _, _, done, _, info = env.step(int(rng.choice(np.flatnonzero(env.action_masks()))))
        if info["uav"] == env.cfg.n_uavs - 1:
            track.append(env.sim.user_xy_m.copy())
    return np.stack(track)


def test_training_and_evaluation_envs_share_the_scenario():
    """Built apart and reset with other seeds: the same map, debris, destinations and user motion."""
    train = UAVNomaEnv(scenario_seed=5)
    track = user_track(train, TRAIN_SEED)
    assert track.shape == (181, 6, 2) and np.ptp(track[-1] - track[0]) > 100  # users do travel
    for seed in (EVAL_SEEDS[0], EVAL_SEEDS[-1]):
        evaluation = UAVNomaEnv(scenario_seed=5)
        np.testing.assert_array_equal(user_track(evaluation, seed), track)
        np.testing.assert_array_equal(evaluation.sim.street_map.speed_mps, train.sim.street_map.speed_mps)
        np.testing.assert_array_equal(evaluation.sim.destinations_xy_m, train.sim.destinations_xy_m)
    # and a later episode of the training env itself
    np.testing.assert_array_equal(user_track(train, 1), track)


def test_uav_starts_and_fading_follow_the_reset_seed():
    a, b = UAVNomaEnv(scenario_seed=5), UAVNomaEnv(scenario_seed=5)
    a.reset(seed=EVAL_SEEDS[0])
    b.reset(seed=EVAL_SEEDS[1])
    assert not np.array_equal(a.sim.uav_xyz_m, b.sim.uav_xyz_m)
    assert not np.array_equal(a.sim.fading, b.sim.fading)
    # The scenario takes nothing from the episode's stream: another scenario, the same UAV starts and fading.
    other = UAVNomaEnv(scenario_seed=6)
    other.reset(seed=EVAL_SEEDS[0])
    np.testing.assert_array_equal(other.sim.uav_xyz_m, a.sim.uav_xyz_m)
    np.testing.assert_array_equal(other.sim.fading, a.sim.fading)
    assert not np.array_equal(other.sim.destinations_xy_m, a.sim.destinations_xy_m)


def test_same_scenario_and_reset_seed_give_the_identical_episode():
    def rollout(env):
        obs, _ = env.reset(seed=3)
        rng, trace, done = np.random.default_rng(3), [obs["obs"]], False
        while not done:
            obs, r, done, _, info = env.step(int(rng.choice(np.flatnonzero(env.action_masks()))))
            trace.append(np.r_[obs["obs"], r, info["user_rates_kbps"]])
        return np.concatenate(trace)

    short = {"duration_s": 20.0, "recluster_interval_s": 5.0, "scenario_seed": 2}
    np.testing.assert_array_equal(rollout(UAVNomaEnv(**short)), rollout(UAVNomaEnv(**short)))


def test_scenario_seed_fixes_the_map_of_the_same_map_seed():
    scenario, mapped = UAVNomaEnv(scenario_seed=7), UAVNomaEnv(map_seed=7)
    scenario.reset(seed=0)
    mapped.reset(seed=0)
    np.testing.assert_array_equal(scenario.sim.street_map.speed_mps, mapped.sim.street_map.speed_mps)
    # map_seed alone leaves the destinations to the episode: another reset seed, other destinations
    first = mapped.sim.destinations_xy_m.copy()
    mapped.reset(seed=1)
    assert not np.array_equal(mapped.sim.destinations_xy_m, first)


@settings(max_examples=10, deadline=None)
@given(
    scenario_seeds=st.lists(st.integers(0, 2**63), min_size=2, max_size=2, unique=True),
    reset_seeds=st.lists(st.integers(0, 2**31 - 1), min_size=2, max_size=2),
    t_s=st.floats(0.0, 180.0),
)
def test_scenario_is_a_function_of_scenario_seed_alone(scenario_seeds, reset_seeds, t_s):
    envs = {}
    for scenario_seed in scenario_seeds:
        for reset_seed in reset_seeds:
            env = UAVNomaEnv(scenario_seed=scenario_seed)
            env.reset(seed=reset_seed)
            envs[scenario_seed, reset_seed] = env
    for scenario_seed in scenario_seeds:
        first, second = (envs[scenario_seed, s] for s in reset_seeds)
        np.testing.assert_array_equal(first.sim.destinations_xy_m, second.sim.destinations_xy_m)
        np.testing.assert_array_equal(first.sim.street_map.speed_mps, second.sim.street_map.speed_mps)
        np.testing.assert_array_equal(first._routes.waypoints_xy_m, second._routes.waypoints_xy_m)
        np.testing.assert_array_equal(first._routes.arrival_time_s, second._routes.arrival_time_s)
    one, two = (envs[s, reset_seeds[0]] for s in scenario_seeds)  # different scenario seeds differ
    assert not np.array_equal(one.sim.street_map.speed_mps, two.sim.street_map.speed_mps)
    assert not np.array_equal(one.sim.destinations_xy_m, two.sim.destinations_xy_m)


# ---------------------------------------------------------------------- bad values
@pytest.mark.parametrize(
    ("kwargs", "field", "allowed"),
    [
        ({"scenario_seed": -1}, "scenario_seed", "an integer ≥ 0 or None"),
        ({"scenario_seed": 1.5}, "scenario_seed", "an integer ≥ 0 or None"),
        ({"scenario_seed": True}, "scenario_seed", "an integer ≥ 0 or None"),
        ({"scenario_seed": "3"}, "scenario_seed", "an integer ≥ 0 or None"),
        ({"map_seed": True}, "map_seed", "an integer ≥ 0 or None"),
        ({"scenario_seed": 3, "map_seed": 7}, "map_seed", "None when scenario_seed is set"),
        ({"fixed_destinations": True}, "fixed_destinations", "False (the option was removed"),
        ({"fixed_destinations": True, "map_seed": 7}, "fixed_destinations", "set scenario_seed"),
        ({"user_start_radius_m": -1.0}, "user_start_radius_m", "a finite number ≥ 0"),
        ({"user_start_radius_m": float("nan")}, "user_start_radius_m", "a finite number ≥ 0"),
        ({"user_start_radius_m": True}, "user_start_radius_m", "a finite number ≥ 0"),
        ({"user_start_radius_m": 600.0}, "user_start_radius_m", "at most area_size_m / 2 = 500.0"),
    ],
)
def test_bad_scenario_values_are_rejected_naming_the_field(kwargs, field, allowed):
    value = kwargs[field]
    with pytest.raises(ValueError, match=rf"^{field}={re.escape(repr(value))} is invalid: expected ") as err:
        UAVNomaEnv(**kwargs)  # in config validation, before any work
    assert allowed in str(err.value)


def test_good_scenario_values_are_accepted():
    assert ScenarioConfig(scenario_seed=0).scenario_seed == 0
    assert ScenarioConfig(scenario_seed=2**70, user_start_radius_m=500.0).user_start_radius_m == 500.0
    assert ScenarioConfig(fixed_destinations=False).scenario_seed is None


# ---------------------------------------------------------------------- where users start
def test_users_start_on_the_ccc_with_radius_zero():
    env = UAVNomaEnv(user_start_radius_m=0.0)
    _, info = env.reset(seed=0)
    np.testing.assert_array_equal(env.sim.user_xy_m, np.broadcast_to(env.cfg.ccc_xy_m, (6, 2)))
    assert sorted(info["cluster_sizes"].tolist()) == [0, 2, 4]  # K-means has one point to split


@pytest.mark.parametrize("scenario_seed", [None, 0])
def test_the_default_scenario_serves_two_users_each_in_the_first_interval(scenario_seed):
    """The paper's Fig. 3 text: "during the first 60 secs ... 2 users each being served by all UAVs"."""
    assert ScenarioConfig().user_start_radius_m == PAPER_USER_START_RADIUS_M
    env = UAVNomaEnv(scenario_seed=scenario_seed)  # the default start
    for seed in [*range(20), *EVAL_SEEDS]:
        _, info = env.reset(seed=seed)
        assert info["cluster_sizes"].tolist() == [2, 2, 2], seed
        start = user_start_points(env.sim.street_map, env.cfg.ccc_xy_m, 6, 3, PAPER_USER_START_RADIUS_M)
        np.testing.assert_array_equal(env.sim.user_xy_m, start)


def test_every_zoo_config_trains_with_the_paper_first_interval():
    """What ``make train ALGO=...`` plays at t = 0 (the YAML's env_kwargs over the defaults): 2-2-2."""
    import gymnasium as gym

    from sb3_sdqn.zoo import config_path, read_config

    for algo in ("sdqn", "sdqn_plus", "dqn", "maskppo"):
        env_kwargs = read_config(config_path(algo), "UAVNoma-v0").get("env_kwargs") or {}
        env = gym.make("UAVNoma-v0", **env_kwargs)
        _, info = env.reset(seed=0)
        assert info["cluster_sizes"].tolist() == [2, 2, 2], algo


def test_users_leave_their_start_points_along_the_streets():
    env = UAVNomaEnv(user_start_radius_m=PAPER_USER_START_RADIUS_M, scenario_seed=1)
    track = user_track(env, 0)
    assert env.sim.street_map.is_street_xy(track).all()
    np.testing.assert_array_equal(track[-1], env.sim.destinations_xy_m)  # 180 s is enough here
    assert np.all(np.linalg.norm(np.diff(track, axis=0), axis=-1) <= env.cfg.max_user_speed_mps + 1e-9)


def test_the_users_on_the_ccc_episode_is_unchanged():
    """Values recorded before user_start_radius_m and scenario_seed existed, when every user started on
    the CCC (seed 0, hover turns): the generalization regime's runs play this start."""
    env = UAVNomaEnv(user_start_radius_m=0.0)
    env.reset(seed=0)
    for _ in range(30):
        obs, _, _, _, info = env.step(int(np.flatnonzero(env.action_masks())[-1]))
    np.testing.assert_allclose(
        obs["obs"][9:],
        [0.25973835587501526, 0.349712073802948, 0.36151185631752014, 0.3713769018650055,
         0.22354261577129364, 0.3183823227882385],
        rtol=1e-6,
    )  # fmt: skip
    np.testing.assert_allclose(
        env.sim.user_xy_m,
        [[515.0, 445.1126819281894], [505.0, 554.583588056206], [515.0, 445.1126819281894],
         [442.9182446612726, 505.0], [442.9182446612726, 505.0], [442.9182446612726, 505.0]],
        rtol=1e-12,
    )  # fmt: skip
    np.testing.assert_allclose(
        env.sim.uav_xyz_m[0], [484.8849481719935, 488.0247335049034, 93.70144847575537], rtol=1e-12
    )
    assert info["sum_rate_kbps"] == pytest.approx(24.26946152661884, rel=1e-9)
    assert info["throughput_mb"] == pytest.approx(0.22214604585084297, rel=1e-9)
    assert info["cluster_sizes"].tolist() == [4, 2, 0]

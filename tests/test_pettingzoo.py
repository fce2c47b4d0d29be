"""PettingZoo AEC and Parallel APIs of UAVNoma-v0 (MODEL.md §10.7) and sb3_sdqn's serializing adapter."""

import warnings

import gymnasium as gym
import numpy as np
import pytest

pettingzoo = pytest.importorskip("pettingzoo")
from gymnasium.utils.env_checker import check_env as gym_check_env  # noqa: E402
from pettingzoo.test import api_test, parallel_api_test, parallel_seed_test, seed_test  # noqa: E402
from stable_baselines3.common.env_checker import check_env as sb3_check_env  # noqa: E402

import envs  # noqa: F401, E402  (registers UAVNoma-v0)
from envs.uav_noma import aec_env, parallel_env  # noqa: E402
from envs.uav_noma.actions import allowed_moves  # noqa: E402
from envs.uav_noma.multiagent import UAVNomaAEC, UAVNomaParallel  # noqa: E402
from envs.uav_noma.observation import abstract_state, serving_snr_db  # noqa: E402
from sb3_sdqn import MaskedSharedDQN  # noqa: E402
from sb3_sdqn.multiagent import SerializedAECEnv  # noqa: E402

SHORT = {"duration_s": 6.0, "recluster_interval_s": 2.0}
VARIANTS = {
    "default": {},
    # UAVs start at 75–95 m under a 97 m ceiling: "up" is masked for some, per agent, by position
    "mask_out_of_box": {"mask_out_of_box": True, "max_altitude_m": 97.0, "fixed_altitude_m": 90.0},
    "2d": {"flight_dims": 2},
    "no_masking": {"action_masking": False},
    "extra_keys": {
        "observe_agent_index": True,
        "observe_cluster_size": True,
        "observe_time_to_go": True,
        "observe_user_set": True,
        "user_offset_scale_m": 50.0,
    },
    "u4": {"n_uavs": 4, "n_users": 7},
}


def config(variant):
    return {**SHORT, **VARIANTS[variant]}


def assert_same(a, b):
    """Exact equality of nested dicts / arrays / scalars."""
    if isinstance(a, dict):
        assert a.keys() == b.keys()
        for key in a:
            assert_same(a[key], b[key])
    else:
        np.testing.assert_array_equal(a, b)


def as_gym_obs(view):
    """A PettingZoo view as UAVNomaEnv's observation dict ("observation" is "obs" there)."""
    obs = dict(view)
    obs["obs"] = obs.pop("observation")
    return obs


@pytest.mark.parametrize("variant", ["default", "extra_keys"])
def test_pettingzoo_api_and_seed_tests_pass_without_warnings(variant):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        api_test(aec_env(**config(variant)), num_cycles=40)
        parallel_api_test(parallel_env(**config(variant)), num_cycles=40)
        seed_test(lambda: aec_env(**config(variant)), num_cycles=40)
        parallel_seed_test(lambda: parallel_env(**config(variant)), num_cycles=40)
    assert [str(w.message) for w in caught] == []


def test_agents_spaces_and_termination_at_t_end():
    env = aec_env(**SHORT)
    gym_env = gym.make("UAVNoma-v0", **SHORT)
    assert env.possible_agents == ["uav_0", "uav_1", "uav_2"]
    for agent in env.possible_agents:
        space = env.observation_space(agent)
        assert set(space.spaces) == {"observation", "action_mask"}
        assert space["observation"] == gym_env.observation_space["obs"]
        assert space["action_mask"] == gym_env.observation_space["action_mask"]
        assert env.action_space(agent) == gym_env.action_space
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    turns = 0
    for agent in env.agent_iter():
        obs, _, terminated, truncated, _ = env.last()
        assert not truncated
        if terminated:
            env.step(None)
            continue
        assert agent == f"uav_{turns % 3}"
        turns += 1
        env.step(int(rng.choice(np.flatnonzero(obs["action_mask"]))))
        assert all(env.terminations.values()) == (turns == 6 * 3)
    assert turns == 6 * 3 and env.agents == []
    extra = aec_env(**config("extra_keys")).observation_space("uav_1")
    assert set(extra.spaces) == {"observation", "action_mask", "agent", "users"}


@pytest.mark.parametrize("variant", list(VARIANTS))
def test_aec_env_is_the_gymnasium_env_turn_by_turn(variant):
    """Same seed, same actions: identical observations, masks, rewards, infos (rates) and termination;
    every agent observed at every turn (observe changes nothing)."""
    cfg = config(variant)
    gym_env = gym.make("UAVNoma-v0", **cfg)
    aec = aec_env(**cfg)
    rng = np.random.default_rng(1)
    for seed in (3, 4):
        gym_obs, gym_info = gym_env.reset(seed=seed)
        aec.reset(seed=seed)
        assert_same(aec.infos["uav_0"], gym_info)
        last_reward = dict.fromkeys(aec.possible_agents, 0.0)
        terminated = False
        while not terminated:
            views = {agent: aec.observe(agent) for agent in aec.agents}  # non-acting agents too
            agent = aec.agent_selection
            assert agent == f"uav_{gym_env.unwrapped.sim.acting_uav}"
            assert_same(as_gym_obs(views[agent]), gym_obs)
            obs, cumulative, *_ = aec.last()
            assert_same(obs, views[agent])
            assert cumulative == last_reward[agent]  # its own previous turn's reward
            mask = gym_env.unwrapped.action_masks()
            action = int(rng.choice(np.flatnonzero(mask if rng.random() < 0.9 else np.ones_like(mask))))
            gym_obs, reward, terminated, truncated, gym_info = gym_env.step(action)
            aec.step(action)
            assert not truncated and not any(aec.truncations.values())
            assert aec.rewards == {a: (reward if a == agent else 0.0) for a in aec.agents}
            assert_same(aec.infos[agent], gym_info)
            assert all(aec.terminations.values()) == terminated
            last_reward[agent] = reward
        final = {}
        assert_same(as_gym_obs(aec.observe("uav_0")), gym_obs)  # the terminal observation
        for agent in aec.agent_iter():  # the dead steps hand each agent its last turn's reward
            final[agent] = aec.last()[1]
            aec.step(None)
        assert final == last_reward


@pytest.mark.parametrize("variant", ["default", "mask_out_of_box", "extra_keys"])
def test_each_agent_observes_its_own_view_and_mask(variant):
    """observe(uav_v) is eq. 22 from v's point of view (observation.abstract_state on the simulator
    state) and v's own mask, at every turn, whoever is acting. Users start on the CCC: cluster sizes
    (0, 2, 4), so the agents' masks differ (the default start's 2-2-2 gives three equal masks)."""
    aec = aec_env(**config(variant), user_start_radius_m=0.0)
    aec.reset(seed=5)
    sim, cfg = aec.unwrapped.sim, aec.unwrapped.gym_env.cfg
    n = 3 * cfg.n_uavs + cfg.n_users
    rng = np.random.default_rng(5)
    masks_differ_from_acting = 0
    for agent in aec.agent_iter():
        if aec.terminations[agent]:
            aec.step(None)
            continue
        snr = serving_snr_db(sim.gain, sim.serving, cfg.max_tx_power_w, cfg.noise_power_w)
        for v, other in enumerate(aec.possible_agents):
            view = aec.observe(other)
            state = abstract_state(
                v, sim.uav_xyz_m, snr, sim.serving, sim.lower_m, sim.upper_m, cfg.csi_range_db
            )
            np.testing.assert_allclose(view["observation"][:n], state, atol=1e-6)
            moves = None
            if cfg.mask_out_of_box:
                moves = allowed_moves(
                    sim.uav_xyz_m[v], cfg.uav_step_m, sim.lower_m, sim.upper_m, cfg.flight_dims
                )
            expected = sim.table.mask(int(sim.cluster_sizes[v]), moves)
            np.testing.assert_array_equal(view["action_mask"], expected.astype(np.int8))
            if cfg.observe_agent_index:
                assert view["agent"] == v
            masks_differ_from_acting += other != agent and not np.array_equal(
                view["action_mask"], aec.observe(agent)["action_mask"]
            )
        aec.step(int(rng.choice(np.flatnonzero(aec.observe(agent)["action_mask"]))))
    assert masks_differ_from_acting > 0


@pytest.mark.parametrize("variant", ["default", "mask_out_of_box", "extra_keys", "u4"])
def test_parallel_env_is_the_aec_env_stepped_in_index_order(variant):
    cfg = config(variant)
    par, aec = parallel_env(**cfg), aec_env(**cfg)
    rng = np.random.default_rng(2)
    observations, infos = par.reset(seed=7)
    aec.reset(seed=7)
    assert_same(infos, aec.infos)
    steps = 0
    while par.agents:
        assert_same(observations, {a: aec.observe(a) for a in aec.agents})
        actions = {a: int(rng.choice(np.flatnonzero(obs["action_mask"]))) for a, obs in observations.items()}
        aec_rewards, aec_infos = {}, {}
        for agent in aec.possible_agents:  # index order
            assert aec.agent_selection == agent
            aec.step(actions[agent])
            aec_rewards[agent], aec_infos[agent] = aec.rewards[agent], aec.infos[agent]
        observations, rewards, terminations, truncations, infos = par.step(actions)
        steps += 1
        assert rewards == aec_rewards
        assert_same(infos, aec_infos)
        assert terminations == aec.terminations and truncations == aec.truncations
        assert not any(truncations.values())
    assert steps == 6 and all(terminations.values())
    assert_same(observations, {a: aec.observe(a) for a in aec.possible_agents})
    with pytest.raises(gym.error.ResetNeeded):
        par.step(actions)


def test_render_is_the_gymnasium_envs_frame():
    gym_env = gym.make("UAVNoma-v0", render_mode="rgb_array", **SHORT)
    gym_env.reset(seed=0)
    for env in (aec_env(render_mode="rgb_array", **SHORT), parallel_env(render_mode="rgb_array", **SHORT)):
        env.reset(seed=0)
        np.testing.assert_array_equal(env.render(), gym_env.render())
    assert aec_env(**SHORT).unwrapped.render() is None


def test_misuse_is_refused():
    aec = aec_env(**SHORT)
    aec.reset(seed=0)
    with pytest.raises(ValueError, match="step\\(None\\)"):
        aec.step(None)
    with pytest.raises(ValueError, match="action="):
        aec.step(10_000)
    par = parallel_env(**SHORT)
    par.reset(seed=0)
    with pytest.raises(ValueError, match="no action for"):
        par.step({"uav_0": 0})
    with pytest.raises(gym.error.ResetNeeded):
        UAVNomaAEC(**SHORT).gym_env.observation_of(0)
    assert isinstance(aec.unwrapped, UAVNomaAEC) and isinstance(par, UAVNomaParallel)


# ---------------------------------------------------------------- sb3_sdqn.multiagent.SerializedAECEnv
@pytest.mark.parametrize("variant", ["default", "extra_keys"])
def test_serialized_aec_env_is_the_gymnasium_env(variant):
    cfg = config(variant)
    adapter, gym_env = SerializedAECEnv(aec_env(**cfg)), gym.make("UAVNoma-v0", **cfg)
    assert adapter.observation_space == gym_env.observation_space
    rng = np.random.default_rng(3)
    obs, info = adapter.reset(seed=11)
    gym_obs, gym_info = gym_env.reset(seed=11)
    assert_same(obs, gym_obs)
    assert_same({k: v for k, v in info.items() if k != "agent"}, gym_info)
    terminated = False
    while not terminated:
        np.testing.assert_array_equal(adapter.action_masks(), gym_env.unwrapped.action_masks())
        action = int(rng.choice(np.flatnonzero(adapter.action_masks())))
        obs, reward, terminated, truncated, info = adapter.step(action)
        gym_obs, gym_reward, gym_terminated, gym_truncated, gym_info = gym_env.step(action)
        assert_same(obs, gym_obs)
        assert (reward, terminated, truncated) == (gym_reward, gym_terminated, gym_truncated)
        assert info.pop("agent") == f"uav_{gym_info['uav']}"
        assert_same(info, gym_info)
    assert adapter.aec_env.agents == []  # the dead steps were played


def test_serialized_aec_env_agent_key_passes_checkers_and_trains():
    adapter = SerializedAECEnv(aec_env(**SHORT), agent_key=True)
    gym_env = gym.make("UAVNoma-v0", observe_agent_index=True, **SHORT)
    assert adapter.observation_space == gym_env.observation_space
    obs, _ = adapter.reset(seed=0)
    assert obs["agent"] == 0
    gym_check_env(adapter, skip_render_check=True)
    sb3_check_env(SerializedAECEnv(aec_env(**SHORT)), warn=False)
    with pytest.raises(ValueError, match="already has 'agent'"):
        SerializedAECEnv(aec_env(observe_agent_index=True, **SHORT), agent_key=True)
    model = MaskedSharedDQN(
        "MaskedDQNPolicy", SerializedAECEnv(aec_env(**SHORT)), learning_starts=20, buffer_size=100, seed=0
    )
    model.learn(60)
    assert model.num_timesteps == 60


def test_serialized_aec_env_rejects_envs_without_a_shared_masked_space():
    class NoMask:
        possible_agents = ("a_0", "a_1")

        def observation_space(self, agent):
            return gym.spaces.Box(0, 1, (2,))

        def action_space(self, agent):
            return gym.spaces.Discrete(2 + (agent == "a_1"))

    with pytest.raises(ValueError, match="different spaces"):
        SerializedAECEnv(NoMask())
    NoMask.action_space = lambda self, agent: gym.spaces.Discrete(2)
    with pytest.raises(ValueError, match="action_mask"):
        SerializedAECEnv(NoMask())

"""SDQN+'s learning options: block Q-heads (dueling, branching) and own-turn bootstrapping.

Hand-computed values on tiny layouts; the shared own-turn buffer is checked against the same
scripted episode as the independent learners' buffer (tests/test_independent_dqn.py).
"""

from __future__ import annotations

import numpy as np
import pytest
import torch as th
from stable_baselines3.common.env_util import make_vec_env
from test_independent_dqn import GAMMA, TRUNCATED_ACTIONS, play
from toy_envs import MASKS, N_ACTIONS, make_toy_env

from sb3_sdqn import MaskedSharedDQN, PerAgentReplayBuffer
from sb3_sdqn.heads import BlockQHead, check_action_blocks
from sb3_sdqn.policies import SetObsExtractor

BLOCKS = [[2, 1], [2, 2]]  # block 0: actions 0, 1 (i = 0, 1); block 1: actions 2..5 (i, j) first-major


def head(**kwargs) -> BlockQHead:
    """An identity trunk (net_arch = []) over 1 input feature = 1, so each output is its bias."""
    return BlockQHead(1, [], th.nn.ReLU, 6, action_blocks=BLOCKS, **kwargs)


def set_bias(layer: th.nn.Linear, values: list[float]) -> None:
    with th.no_grad():
        layer.weight.zero_()
        layer.bias.copy_(th.tensor(values))


def test_branching_adds_the_shared_first_head_and_the_blocks_second_head():
    q_head = head(branching=True)
    set_bias(q_head.first, [10.0, 20.0])  # first sub-action i = 0, 1 (shared by both blocks)
    set_bias(q_head.second, [1.0, 2.0, 3.0])  # block 0: j = 0 → 1; block 1: j = 0, 1 → 2, 3
    q = q_head(th.ones(1, 1))
    # block 0: (i, j) = (0, 0), (1, 0); block 1: (0, 0), (0, 1), (1, 0), (1, 1)
    assert q.tolist() == [[11.0, 21.0, 12.0, 13.0, 22.0, 23.0]]


def test_dueling_branching_centres_each_branch_and_adds_the_blocks_value():
    q_head = head(branching=True, dueling=True)
    set_bias(q_head.first, [10.0, 20.0])  # centred: −5, +5
    set_bias(q_head.second, [1.0, 2.0, 3.0])  # centred per block: 0 | −0.5, +0.5
    set_bias(q_head.value, [100.0, 200.0])
    q = q_head(th.ones(1, 1))
    assert q.tolist() == [[95.0, 105.0, 194.5, 195.5, 204.5, 205.5]]


def test_dueling_without_branching_centres_the_advantages_within_each_block():
    q_head = head(dueling=True)
    set_bias(q_head.advantage, [1.0, 3.0, 0.0, 4.0, 8.0, 0.0])  # block means 2 and 3
    set_bias(q_head.value, [10.0, 20.0])
    assert q_head(th.ones(1, 1)).tolist() == [[9.0, 11.0, 17.0, 21.0, 25.0, 17.0]]


@pytest.mark.parametrize(
    "blocks, match",
    [([], "non-empty"), ([[2, 1], [2]], "pairs"), ([[2, 0]], "positive"), ([[2, 1], [2, 3]], "hold 8")],
)
def test_bad_action_blocks_are_rejected_naming_the_field(blocks, match):
    with pytest.raises(ValueError, match=f"action_blocks=.*{match}"):
        check_action_blocks(blocks, 6)


def test_branching_needs_the_same_first_size_in_every_block():
    with pytest.raises(ValueError, match="same n_first"):
        BlockQHead(1, [], th.nn.ReLU, 5, action_blocks=[[2, 1], [3, 1]], branching=True)


def test_masked_greedy_action_of_a_block_head_policy_is_valid():
    """The head changes how Q is built, not where masking applies: greedy actions stay valid."""
    env = make_vec_env(lambda: make_toy_env(), n_envs=1, seed=0)
    blocks = [[1, N_ACTIONS]]
    model = MaskedSharedDQN(
        "MaskedDQNPolicy",
        env,
        policy_kwargs=dict(net_arch=[8], action_blocks=blocks, branching=True, dueling=True),
        seed=0,
    )
    obs = {"obs": np.random.default_rng(0).random((4, 6)).astype(np.float32), "action_mask": MASKS}
    actions, _ = model.predict(obs, deterministic=True)
    assert all(MASKS[row, a] for row, a in enumerate(actions))


# ---------------------------------------------------------------------- own-turn bootstrapping
def own_turn_model(**kwargs) -> MaskedSharedDQN:
    env = make_vec_env(lambda: make_toy_env(n_agents=3, terminate=False, step_reward=True), n_envs=1, seed=0)
    params = dict(learning_starts=10_000, batch_size=4, policy_kwargs=dict(net_arch=[16]), seed=0)
    return MaskedSharedDQN("MaskedDQNPolicy", env, gamma=GAMMA, bootstrap="own_turn", **{**params, **kwargs})


def test_own_turn_links_each_agents_own_turns_in_one_shared_buffer():
    model = own_turn_model()
    buffer = model.replay_buffer
    assert isinstance(buffer, PerAgentReplayBuffer) and buffer.shared and len(buffer.buffers) == 1
    play(model, TRUNCATED_ACTIONS[:5])  # turns 0..4 by agents 0, 1, 2, 0, 1
    # complete: agent 0's turn 0 → 3 and agent 1's turn 1 → 4, both in the one buffer
    samples = buffer.buffers[0]._get_samples(np.array([0, 1]))
    # R_0 = 1 + ½·2 + ¼·3 = 2.75; R_1 = 2 + ½·3 + ¼·4 = 4.5; discount γ³ = 1/8 each
    assert samples.rewards.flatten().tolist() == [2.75, 4.5]
    assert samples.discounts.flatten().tolist() == [0.125, 0.125]
    assert samples.observations["agent"].flatten().tolist() == [0, 1]
    assert samples.next_observations["agent"].flatten().tolist() == [0, 1]  # each its own next view
    assert buffer.sample(8).rewards.shape == (8, 1)


def test_own_turn_needs_the_agent_key():
    env = make_vec_env(lambda: make_toy_env(), n_envs=1, seed=0)
    with pytest.raises(ValueError, match="agent_key='agent'"):
        MaskedSharedDQN("MaskedDQNPolicy", env, bootstrap="own_turn")


def test_unknown_bootstrap_is_rejected():
    env = make_vec_env(lambda: make_toy_env(n_agents=2), n_envs=1, seed=0)
    with pytest.raises(ValueError, match=r"bootstrap='own'.*next_turn.*own_turn"):
        MaskedSharedDQN("MaskedDQNPolicy", env, bootstrap="own")


def test_own_turn_learns_and_round_trips_through_a_safe_load(tmp_path):
    """A short run trains (gradient steps taken, no NaN); save + safe load keeps options and outputs."""
    model = own_turn_model(
        learning_starts=20,
        policy_kwargs=dict(net_arch=[16], action_blocks=[[1, N_ACTIONS]], dueling=True),
        double_q=True,
        loss="huber",
    )
    model.learn(200)
    assert model._n_updates > 0
    model.save(tmp_path / "plus.zip")
    loaded = MaskedSharedDQN.load(tmp_path / "plus.zip", safe=True, env=model.get_env())
    assert (loaded.bootstrap, loaded.double_q, loaded.loss) == ("own_turn", True, "huber")
    assert loaded.policy.head_kwargs == model.policy.head_kwargs
    obs = model.get_env().reset()
    with th.no_grad():
        q = model.q_net(model.policy.obs_to_tensor(obs)[0])
        q_loaded = loaded.q_net(loaded.policy.obs_to_tensor(obs)[0])
    assert th.isfinite(q).all() and th.allclose(q, q_loaded)


# ---------------------------------------------------------------------- advantage learning
def test_action_gap_subtracts_alpha_times_the_taken_actions_gap_under_the_current_mask():
    from stable_baselines3.common.type_aliases import DictReplayBufferSamples

    model = MaskedSharedDQN(
        "MaskedDQNPolicy",
        make_vec_env(lambda: make_toy_env(), n_envs=1, seed=0),
        policy_kwargs=dict(net_arch=[4]),
        gamma=0.5,
        action_gap=0.75,
    )
    set_bias(model.q_net_target.q_net[-1], [9.0, 8.0, 7.0, 4.0, 5.0])  # Q_target, whatever the state
    obs = {"obs": th.zeros(2, 6), "action_mask": th.tensor(MASKS[[0, 1]])}
    next_obs = {"obs": th.zeros(2, 6), "action_mask": th.tensor(MASKS[[2, 3]])}
    batch = DictReplayBufferSamples(
        observations=obs,
        actions=th.tensor([[1], [3]]),
        next_observations=next_obs,
        dones=th.zeros(2, 1),
        rewards=th.tensor([[1.0], [2.0]]),
    )
    # next max over valid: state 2 {1, 4} → 8, state 3 {0, 2, 4} → 9
    # gaps under the current mask: state 0 {0, 1}: 9 − 8 = 1; state 1 {2, 3}: 7 − 4 = 3
    # targets: 1 + 0.5·8 − 0.75·1 = 4.25; 2 + 0.5·9 − 0.75·3 = 4.25
    assert model._masked_target(batch).flatten().tolist() == [4.25, 4.25]


@pytest.mark.parametrize("alpha", [-0.1, 1.0, True])
def test_bad_action_gap_is_rejected(alpha):
    env = make_vec_env(lambda: make_toy_env(), n_envs=1, seed=0)
    with pytest.raises(ValueError, match=r"action_gap=.*\[0, 1\)"):
        MaskedSharedDQN("MaskedDQNPolicy", env, action_gap=alpha)


def test_probe_merges_overrides_into_the_sdqn_plus_config():
    from experiments.probe import probe_config

    hp, env_kwargs = probe_config(
        {"env": {"reward_shaping": "none"}, "policy_kwargs": {"net_arch": [8]}, "gamma": 0.5}
    )
    assert env_kwargs["reward_shaping"] == "none" and env_kwargs["observe_user_offsets"] is True
    assert hp["policy_kwargs"]["net_arch"] == [8] and hp["policy_kwargs"]["branching"] is True
    assert hp["gamma"] == 0.5 and hp["bootstrap"] == "own_turn" and "n_timesteps" not in hp


# ---------------------------------------------------------------------- set encoder
def set_space(n_items: int = 3, n_features: int = 3):
    from gymnasium import spaces

    return spaces.Dict(
        {
            "obs": spaces.Box(0, 1, (2,), np.float32),
            "users": spaces.Box(-5, 5, (n_items, n_features), np.float32),
            "action_mask": spaces.MultiBinary(4),
        }
    )


def test_set_encoder_sums_one_shared_encoding_per_real_row_after_the_flat_keys():
    extractor = SetObsExtractor(set_space(), set_arch=[1])
    set_bias(extractor.phi[0], [0.5])
    with th.no_grad():
        extractor.phi[0].weight.copy_(th.tensor([[1.0, 2.0, 0.0]]))  # φ(row) = relu(x + 2y + 0.5)
    obs = {
        "obs": th.tensor([[0.1, 0.2]]),
        "users": th.tensor([[[1.0, 1.0, 1.0], [-3.0, 0.0, 1.0], [4.0, 4.0, 0.0]]]),  # last row: padding
    }
    # rows: relu(3.5) + relu(−2.5) = 3.5; the padding row (12.5) weighs 0
    np.testing.assert_allclose(extractor(obs).detach().numpy(), [[0.1, 0.2, 3.5]], rtol=1e-6)
    assert extractor.features_dim == 3


def test_set_encoder_is_invariant_to_the_order_of_the_rows():
    th.manual_seed(0)
    extractor = SetObsExtractor(set_space(4, 5))
    users = th.randn(8, 4, 5)
    users[..., -1] = (th.rand(8, 4) > 0.3).float()
    obs = {"obs": th.rand(8, 2), "users": users}
    shuffled = {"obs": obs["obs"], "users": users[:, th.randperm(4)]}
    with th.no_grad():
        assert th.allclose(extractor(obs), extractor(shuffled), atol=1e-6)


def test_set_encoder_rejects_a_key_that_is_not_a_2d_box():
    with pytest.raises(ValueError, match="set_key='obs'"):
        SetObsExtractor(set_space(), set_key="obs")


def test_set_key_policy_trains_and_round_trips_through_a_safe_load(tmp_path):
    """``policy_kwargs: {set_key: users}`` (YAML can say it) builds the set encoder; a safe load keeps it."""
    import gymnasium as gym

    import envs  # noqa: F401

    env = gym.make(
        "UAVNoma-v0", n_uavs=1, n_users=2, duration_s=5.0, observe_user_set=True, user_offset_scale_m=50.0
    )
    model = MaskedSharedDQN(
        "MaskedDQNPolicy",
        env,
        policy_kwargs=dict(net_arch=[8], set_key="users", set_arch=[4]),
        learning_starts=5,
        buffer_size=100,
        seed=0,
    )
    model.learn(30)
    assert isinstance(model.q_net.features_extractor, SetObsExtractor) and model._n_updates > 0
    model.save(tmp_path / "set.zip")
    loaded = MaskedSharedDQN.load(tmp_path / "set.zip", safe=True)
    obs, _ = env.reset(seed=1)
    assert isinstance(loaded.q_net.features_extractor, SetObsExtractor)
    assert loaded.predict(obs, deterministic=True)[0] == model.predict(obs, deterministic=True)[0]


# ---------------------------------------------------------------------- per-agent potential shaping
def potential_buffer() -> PerAgentReplayBuffer:
    from gymnasium import spaces

    space = spaces.Dict({"obs": spaces.Box(0, 1, (1,), np.float32), "agent": spaces.Discrete(2)})
    return PerAgentReplayBuffer(
        16, space, spaces.Discrete(2), "cpu", gamma=0.5, shared=True, potential_key="agent_potential"
    )


def add_turn(buffer, agent, reward, potential, done=False):
    obs = {"obs": np.zeros((1, 1), np.float32), "agent": np.array([agent])}
    buffer.add(
        obs, obs, np.array([0]), np.array([reward]), np.array([done]), [{"agent_potential": potential}]
    )


def test_agent_potential_shapes_each_own_turn_transition_with_its_own_potential():
    """R = r_k + γ·r_{k+1} + γ²·Φ_i(s_{k+2}) − Φ_i(s_k): the other agent's potential never enters."""
    buffer = potential_buffer()
    add_turn(buffer, 0, reward=1.0, potential=10.0)  # turn 0: agent 0, Φ_0 = 10
    add_turn(buffer, 1, reward=2.0, potential=100.0)  # turn 1: agent 1, Φ_1 = 100
    add_turn(buffer, 0, reward=3.0, potential=14.0)  # turn 2: agent 0 again, Φ_0 = 14
    add_turn(buffer, 1, reward=4.0, potential=90.0, done=True)  # turn 3: agent 1, the episode ends
    rewards = buffer.buffers[0]._get_samples(np.arange(4)).rewards.flatten().tolist()
    # agent 0, turn 0 → 2: 1 + ½·2 + ¼·14 − 10 = −4.5; agent 1, turn 1 → 3: 2 + ½·3 + ¼·90 − 100 = −74
    # at the end (Φ = 0): agent 0 from turn 2: 3 + ½·4 − 14 = −9; agent 1 from turn 3: 4 − 90 = −86
    assert rewards == [-4.5, -74.0, -9.0, -86.0]


def test_agent_potential_missing_from_info_is_named():
    buffer = potential_buffer()
    obs = {"obs": np.zeros((1, 1), np.float32), "agent": np.array([0])}
    with pytest.raises(ValueError, match="potential_key='agent_potential'"):
        buffer.add(obs, obs, np.array([0]), np.array([1.0]), np.array([False]), [{}])


# ---------------------------------------------------------------------- local (per-agent) rewards
def test_reward_key_gives_each_agent_its_own_part_of_every_turns_reward():
    """R = r_k[i] + γ·r_{k+1}[i]: agent i collects its own part of each turn, not the team reward."""
    from gymnasium import spaces

    space = spaces.Dict({"obs": spaces.Box(0, 1, (1,), np.float32), "agent": spaces.Discrete(2)})
    buffer = PerAgentReplayBuffer(
        16, space, spaces.Discrete(2), "cpu", gamma=0.5, shared=True, reward_key="parts"
    )
    obs = {"obs": np.zeros((1, 1), np.float32), "agent": np.array([0])}
    turns = [(0, [1.0, 10.0]), (1, [2.0, 20.0]), (0, [3.0, 30.0]), (1, [4.0, 40.0])]
    for k, (agent, parts) in enumerate(turns):
        obs = {**obs, "agent": np.array([agent])}
        info = {"parts": np.array(parts)}
        buffer.add(obs, obs, np.array([0]), np.array([sum(parts)]), np.array([k == 3]), [info])
    rewards = buffer.buffers[0]._get_samples(np.arange(4)).rewards.flatten().tolist()
    # agent 0, turn 0 → 2: 1 + ½·2 = 2; agent 1, turn 1 → 3: 20 + ½·30 = 35; at the end: 3 + ½·4 = 5; 40
    assert rewards == [2.0, 35.0, 5.0, 40.0]
    with pytest.raises(ValueError, match=r"reward_key='parts'.*shape \(2,\)"):
        buffer.add(obs, obs, np.array([0]), np.array([1.0]), np.array([False]), [{"parts": np.ones(3)}])


# ---------------------------------------------------------------------- n-step returns on own turns
def test_n_steps_spans_n_own_turns_and_an_episode_end_completes_the_rest_early():
    """2 agents alternating, rewards 1..6, γ = ½, n = 2: each transition covers two own turns (4 turns)."""
    from gymnasium import spaces

    space = spaces.Dict({"obs": spaces.Box(0, 1, (1,), np.float32), "agent": spaces.Discrete(2)})
    buffer = PerAgentReplayBuffer(16, space, spaces.Discrete(2), "cpu", gamma=0.5, shared=True, n_steps=2)
    for k in range(6):
        obs = {"obs": np.full((1, 1), k / 10, np.float32), "agent": np.array([k % 2])}
        buffer.add(obs, obs, np.array([k]), np.array([k + 1.0]), np.array([k == 5]), [{}])
        if k == 3:  # each agent has two pending transitions and none is complete yet
            assert buffer.size() == 0 and buffer.n_pending() == 4
    samples = buffer.buffers[0]._get_samples(np.arange(6))
    # turn 0 → 4 (agent 0): 1 + ½·2 + ¼·3 + ⅛·4 = 3.25, γ⁴; turn 1 → 5 (agent 1): 2 + ½·3 + ¼·4 + ⅛·5
    # at the end, done: agent 0 from turns 2 and 4 (3 + ½·4 + ¼·5 + ⅛·6; 5 + ½·6), agent 1 from 3 and 5
    assert samples.rewards.flatten().tolist() == [3.25, 5.125, 7.0, 8.0, 8.0, 6.0]
    assert samples.discounts.flatten().tolist() == [0.0625, 0.0625, 0.0625, 0.25, 0.125, 0.5]
    assert samples.dones.flatten().tolist() == [0, 0, 1, 1, 1, 1]
    assert samples.actions.flatten().tolist() == [0, 1, 2, 4, 3, 5]
    # the next view of a complete transition is its agent's own view n turns later (turn 4, turn 5)
    assert samples.next_observations["obs"][:2].flatten().tolist() == pytest.approx([0.4, 0.5])
    with pytest.raises(ValueError, match="n_steps=0"):
        PerAgentReplayBuffer(16, space, spaces.Discrete(2), "cpu", shared=True, n_steps=0)


def test_n_steps_shapes_with_the_potential_of_the_view_n_own_turns_later():
    """R = Σ γ^j r + γ^m·Φ_i(s_{k+m}) − Φ_i(s_k): the potentials in between telescope away."""
    buffer = potential_buffer()
    buffer.n_steps = 2
    for k, (agent, potential) in enumerate([(0, 10.0), (1, 100.0), (0, 12.0), (1, 90.0), (0, 14.0)]):
        add_turn(buffer, agent, reward=1.0, potential=potential)
        assert buffer.size() == (1 if k == 4 else 0)
    # agent 0, turn 0 → 4: 1 + ½ + ¼ + ⅛ + 1/16·14 − 10 = −7.25
    assert buffer.buffers[0]._get_samples(np.arange(1)).rewards.item() == -7.25


def test_masked_shared_dqn_takes_own_turn_n_steps_from_the_buffer_kwargs():
    model = own_turn_model(replay_buffer_kwargs={"n_steps": 2}, learning_starts=8)
    assert model.replay_buffer.n_steps == 2
    model.learn(40)  # 3 agents, 6-turn truncated episodes: agent 0 acts at turns 0 and 3
    stored = model.replay_buffer.buffers[0]
    # agent 0's turn 0 spans its 2 own turns (6 turns, γ⁶); its turn 3 ends early at the truncation, on
    # its own terminal view (3 turns, γ³); the other agents' last transitions are dropped
    assert sorted(set(stored.discounts[: stored.size(), 0].tolist())) == [GAMMA**6, GAMMA**3]
    with pytest.raises(ValueError, match=r"n_steps=3.*replay_buffer_kwargs=\{'n_steps': n\}"):
        MaskedSharedDQN("MaskedDQNPolicy", model.get_env(), n_steps=3)

"""IndependentDQN: one Q-network and one replay buffer per agent, same compute as the shared DQN.

Agent i's transitions link its own consecutive turns (independent learners): reward = the discounted
sum of the rewards until its next turn, next obs = its own next view, discount γ^m for m turns.
"""

from __future__ import annotations

import pickle

import numpy as np
import pytest
import torch as th
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.vec_env import DummyVecEnv
from toy_envs import MASKS, N_ACTIONS, N_STATES, OBS_DIM, invalid_count, make_toy_env

from sb3_sdqn import IndependentDQN, IndependentDQNPolicy, MaskedSharedDQN, PerAgentReplayBuffer

SMALL = dict(net_arch=[16])
GAMMA = 0.5  # powers of 1/2 are exact in float32: the expected numbers below are exact
TIME = N_STATES  # obs["obs"][TIME] = t / max_steps (t = turns so far in the episode)


def make_vec(n_agents: int = 2, n_envs: int = 1, **env_kwargs):
    env_kwargs.setdefault("terminate", False)  # fixed 6-step episodes: the turn order is known
    return make_vec_env(lambda: make_toy_env(n_agents=n_agents, **env_kwargs), n_envs=n_envs, seed=0)


def make_model(cls=IndependentDQN, env=None, **kwargs):
    params = dict(
        learning_starts=20,
        batch_size=8,
        train_freq=1,
        target_update_interval=10_000,
        policy_kwargs=SMALL,
        seed=0,
    )
    params.update(kwargs)
    return cls("MaskedDQNPolicy", make_vec() if env is None else env, **params)


def snapshot(module: th.nn.Module) -> dict[str, th.Tensor]:
    return {k: v.detach().clone() for k, v in module.state_dict().items()}


def same(a: dict[str, th.Tensor], b: dict[str, th.Tensor]) -> bool:
    return all(th.equal(a[k], b[k]) for k in a)


def mixed_batch(agents: list[int], n_agents: int) -> dict[str, np.ndarray]:
    states = 1 + np.arange(len(agents)) % 3
    x = np.eye(OBS_DIM, dtype=np.float32)[states]
    x[:, N_STATES + 1] = np.asarray(agents) / n_agents
    return {"obs": x, "action_mask": MASKS[states], "agent": np.asarray(agents)}


def play(model, actions: list[int]) -> None:
    """Step the model's one env with scripted actions, storing each turn as SB3's rollout does."""
    env = model.get_env()
    if model._last_obs is None:
        model._last_obs = env.reset()
    for a in actions:
        action = np.array([a])
        new_obs, rewards, dones, infos = env.step(action)
        model._store_transition(model.replay_buffer, action, new_obs, rewards, dones, infos)


def scripted_model(terminate: bool, **kwargs):
    """3 agents, reward of turn k (0-based) = k + 1, 6-turn TimeLimit, γ = 1/2, no training."""
    env = make_vec(n_agents=3, terminate=terminate, step_reward=True)
    return make_model(env=env, gamma=GAMMA, learning_starts=10_000, **kwargs)


def stored(model, agent: int, index: int):
    """The ``index``-th complete transition of ``agent``'s buffer, as a one-row sample."""
    return model.replay_buffer.buffers[agent]._get_samples(np.array([index]))


def set_constant_q(model, agent_values: dict[int, list[float]]) -> None:
    """Make each listed agent's TARGET network output the given Q-values whatever the state."""
    for agent, values in agent_values.items():
        last = model.q_net_target.nets[agent].q_net[-1]
        with th.no_grad():
            last.weight.zero_()
            last.bias.copy_(th.tensor(values))


# Q_target of agent 0 = [9, 8, 7, 6, 5] everywhere; agents 1, 2: 100 (a leak would show)
HAND_SET_Q = {0: [9.0, 8.0, 7.0, 6.0, 5.0], 1: [100.0] * 5, 2: [100.0] * 5}
# Scripted truncated episode (6 turns, agents 0,1,2,0,1,2): toy dynamics state' = 1 + (state + a) mod 3
# turn k:   0    1    2    3    4    5   | terminal (t = 6, agent 6 mod 3 = 0)
# state:    0    1    2    1    1    2   | 1
# action:   0    3    1    2    3    1
# reward:   1    2    3    4    5    6
TRUNCATED_ACTIONS = [0, 3, 1, 2, 3, 1]


def test_an_agents_transition_spans_its_own_turns_and_only_complete_ones_are_sampled():
    model = scripted_model(terminate=False)
    buffer = model.replay_buffer
    play(model, TRUNCATED_ACTIONS[:3])
    # each agent acted once: three pending transitions, nothing sampleable yet
    assert [b.size() for b in buffer.buffers] == [0, 0, 0] and buffer.n_pending() == 3
    with pytest.raises(ValueError, match="no agent has a complete transition"):
        buffer.sample(4)
    play(model, TRUNCATED_ACTIONS[3:4])  # agent 0 acts again: its first transition is complete
    assert [b.size() for b in buffer.buffers] == [1, 0, 0] and buffer.n_pending() == 3
    batch = buffer.sample(4)
    assert buffer.last_sampled_agent == 0
    # R = r0 + γ r1 + γ² r2 = 1 + 0.5·2 + 0.25·3 = 2.75; discount γ³ = 0.125
    assert batch.rewards.flatten().tolist() == [2.75] * 4
    assert batch.discounts.flatten().tolist() == [0.125] * 4
    assert batch.dones.flatten().tolist() == [0.0] * 4
    assert batch.actions.flatten().tolist() == [0] * 4
    # obs = agent 0's view at turn 0 (state 0, t = 0); next obs = its own view at turn 3 (state 1, t = 3/6)
    assert batch.observations["agent"].flatten().tolist() == [0] * 4
    assert batch.observations["obs"][0, :TIME].tolist() == [1, 0, 0, 0]
    assert batch.next_observations["agent"].flatten().tolist() == [0] * 4
    assert batch.next_observations["obs"][0, :TIME].tolist() == [0, 1, 0, 0]
    assert batch.next_observations["obs"][0, TIME].item() == 0.5
    assert batch.next_observations["action_mask"][0].tolist() == MASKS[1].tolist()


def test_the_target_bootstraps_from_the_agents_own_next_view_with_gamma_to_the_turns():
    model = scripted_model(terminate=False)
    play(model, TRUNCATED_ACTIONS[:4])
    set_constant_q(model, HAND_SET_Q)
    # agent 0's next view is state 1, valid actions {2, 3}: max_valid Q_0 = max(7, 6) = 7
    # target = R + γ³ · 7 = 2.75 + 0.125 · 7 = 3.625 (the invalid 9 and the other agents' 100 unused)
    target = model._masked_target(stored(model, 0, 0))
    assert target.flatten().tolist() == [3.625]


def test_a_truncated_episode_completes_the_owner_of_the_terminal_view_and_drops_the_others():
    model = scripted_model(terminate=False)
    play(model, TRUNCATED_ACTIONS)
    buffer = model.replay_buffer
    # agent 0: turns 0 -> 3 and 3 -> terminal view (t = 6 is agent 0's turn); agents 1, 2: 1 -> 4, 2 -> 5;
    # agent 1's turn 4 and agent 2's turn 5 never see their own next view: dropped
    assert [b.size() for b in buffer.buffers] == [2, 1, 1] and buffer.n_pending() == 0
    expected = {  # (agent, index): (R, next-view time, next-view state)
        (0, 1): (4 + 0.5 * 5 + 0.25 * 6, 6 / 6, 1),  # 8.0
        (1, 0): (2 + 0.5 * 3 + 0.25 * 4, 4 / 6, 1),  # 4.5
        (2, 0): (3 + 0.5 * 4 + 0.25 * 5, 5 / 6, 2),  # 6.25
    }
    for (agent, index), (reward, next_time, next_state) in expected.items():
        sample = stored(model, agent, index)
        assert sample.rewards.item() == reward and sample.discounts.item() == 0.125
        assert sample.dones.item() == 0.0  # a truncation is not a done (SB3's timeout handling)
        assert sample.next_observations["agent"].item() == agent
        assert sample.next_observations["obs"][0, TIME].item() == pytest.approx(next_time)
        assert sample.next_observations["obs"][0, next_state].item() == 1.0
    set_constant_q(model, HAND_SET_Q)
    # agent 0's last transition bootstraps on the terminal view (state 1, valid {2, 3}):
    # 8.0 + 0.125 · max(7, 6) = 8.875
    assert model._masked_target(stored(model, 0, 1)).item() == 8.875


def test_truncation_counts_as_termination_without_timeout_handling():
    model = scripted_model(terminate=False, replay_buffer_kwargs=dict(handle_timeout_termination=False))
    play(model, TRUNCATED_ACTIONS)
    buffer = model.replay_buffer
    # like a termination: agent 1's turn 4 (m = 2) and agent 2's turn 5 (m = 1) complete with done = 1
    assert [b.size() for b in buffer.buffers] == [2, 2, 2]
    agent_1, agent_2 = stored(model, 1, 1), stored(model, 2, 1)
    assert (agent_1.rewards.item(), agent_1.discounts.item(), agent_1.dones.item()) == (5 + 0.5 * 6, 0.25, 1)
    assert (agent_2.rewards.item(), agent_2.discounts.item(), agent_2.dones.item()) == (6.0, 0.5, 1)
    assert stored(model, 0, 1).dones.item() == 1.0


def test_a_termination_mid_cycle_completes_every_pending_transition_as_done():
    model = scripted_model(terminate=True)
    buffer = model.replay_buffer
    # turn k:  0    1    2    3 (exit: terminated after 4 turns, before agents 1 and 2 act again)
    # state:   0    2    1    2
    # action:  1    1    3    4
    # reward:  1    2    3    4
    play(model, [1, 1, 3, 4])
    assert [b.size() for b in buffer.buffers] == [2, 1, 1] and buffer.n_pending() == 0
    expected = {  # (agent, index): (R, discount γ^m, done)
        (0, 0): (1 + 0.5 * 2 + 0.25 * 3, 0.125, 0.0),  # 2.75, own next view at turn 3
        (0, 1): (4.0, 0.5, 1.0),  # turn 3, m = 1
        (1, 0): (2 + 0.5 * 3 + 0.25 * 4, 0.125, 1.0),  # 4.5, turns 1..3
        (2, 0): (3 + 0.5 * 4, 0.25, 1.0),  # 5.0, turns 2..3
    }
    set_constant_q(model, HAND_SET_Q)
    for (agent, index), (reward, discount, done) in expected.items():
        sample = stored(model, agent, index)
        assert (sample.rewards.item(), sample.discounts.item(), sample.dones.item()) == (
            reward,
            discount,
            done,
        )
        # the ended ones bootstrap nothing: target = R (the terminal view's Q, 100 or 9, times 0)
        if done:
            assert sample.next_observations["obs"][0, TIME].item() == pytest.approx(4 / 6)
            assert model._masked_target(sample).item() == reward
    # the env auto-reset: the new episode's turns never link to the old one's
    play(model, [0, 3, 1])
    assert [b.size() for b in buffer.buffers] == [2, 1, 1] and buffer.n_pending() == 3
    play(model, [2])  # agent 0 again: R = 1 + 0.5·2 + 0.25·3 from the new episode's turns 0..2
    new = stored(model, 0, 2)
    assert (new.rewards.item(), new.discounts.item()) == (2.75, 0.125)
    assert new.observations["obs"][0, TIME].item() == 0.0
    assert new.next_observations["obs"][0, TIME].item() == 0.5


def test_pending_transitions_are_dropped_on_pickle_and_when_learn_resets_the_env():
    model = make_model(learning_starts=10_000)  # 2 agents, 6-turn truncated episodes
    buffer = model.replay_buffer
    model.learn(4)  # turns 0..3: agent 0's 0 -> 2, agent 1's 1 -> 3 complete; turns 2, 3 pending
    assert [b.size() for b in buffer.buffers] == [1, 1] and buffer.n_pending() == 2
    copy = pickle.loads(pickle.dumps(buffer))
    assert copy.n_pending() == 0 and [b.size() for b in copy.buffers] == [1, 1]
    assert buffer.n_pending() == 2  # pickling does not touch the live buffer
    model.learn(4, reset_num_timesteps=False)  # same episode: turns 4, 5 (truncated), new turns 0, 1
    # + agent 0: 2 -> 4, 4 -> terminal (its view); agent 1: 3 -> 5 (its turn 5 dropped)
    assert [b.size() for b in buffer.buffers] == [3, 2] and buffer.n_pending() == 2
    model.learn(4)  # resets the env: the 2 pending ones would link to the new episode's view
    assert [b.size() for b in buffer.buffers] == [4, 3]
    for b in buffer.buffers:  # every transition spans 2 turns: next time − time = 2 / 6
        n = b.size()
        gap = b.next_observations["obs"][:n, 0, TIME] - b.observations["obs"][:n, 0, TIME]
        assert np.allclose(gap, 2 / 6)


def test_missing_agent_key_raises():
    no_agent = make_vec_env(lambda: make_toy_env(), n_envs=1)
    with pytest.raises(ValueError, match="agent_key='agent'"):
        IndependentDQN("MaskedDQNPolicy", no_agent)
    with pytest.raises(ValueError, match="agent_key='uav'"):
        IndependentDQN("MaskedDQNPolicy", make_vec(), agent_key="uav")


def test_each_buffer_holds_only_its_agents_own_transitions_per_env():
    # two envs whose turn orders drift apart (6- and 5-turn truncated episodes): pending is per env
    env = DummyVecEnv(
        [lambda m=m: make_toy_env(max_steps=m, terminate=False, n_agents=3, step_reward=True) for m in (6, 5)]
    )
    env.seed(0)
    model = make_model(env=env, learning_starts=10_000, gamma=GAMMA)
    assert (
        isinstance(model.replay_buffer, PerAgentReplayBuffer) and type(model.policy) is IndependentDQNPolicy
    )
    model.learn(120)  # 60 turns per env
    # env 0: 10 episodes × (agent 0: 0->3, 3->terminal; agent 1: 1->4; agent 2: 2->5) = [20, 10, 10]
    # env 1: 12 episodes × (0->3, 1->4, 2->terminal at t = 5, agent 5 mod 3 = 2)      = [12, 12, 12]
    buffers = model.replay_buffer.buffers
    assert [b.size() for b in buffers] == [32, 22, 22] and model.replay_buffer.size() == 76
    for i, buffer in enumerate(buffers):
        n = buffer.size()
        assert (buffer.observations["agent"][:n] == i).all()
        assert np.allclose(buffer.observations["obs"][:n, 0, N_STATES + 1], i / 3)
        # the next state is the agent's OWN next view, 3 turns later
        assert (buffer.next_observations["agent"][:n] == i).all()
        assert (buffer.dones[:n] == 0).all() and (buffer.discounts[:n] == GAMMA**3).all()
        time = buffer.observations["obs"][:n, 0, TIME]
        max_steps = np.rint(3 / (buffer.next_observations["obs"][:n, 0, TIME] - time))  # 6 or 5
        assert set(max_steps.tolist()) == {5.0, 6.0}
        k = np.rint(time * max_steps)  # the turn, 0-based: its reward is k + 1
        expected = (k + 1) + GAMMA * (k + 2) + GAMMA**2 * (k + 3)
        assert np.allclose(buffer.rewards[:n, 0], expected)
    assert invalid_count(env) == 0


def test_a_gradient_step_updates_only_the_acting_agents_network():
    model = make_model()
    model.learn(20)  # warm-up only: training starts once num_timesteps > learning_starts = 20
    assert model._n_updates == 0
    nets, targets = model.q_net.nets, model.q_net_target.nets
    for expected_agent in (0, 1):
        before = [snapshot(net) for net in nets]
        target_before = snapshot(model.q_net_target)
        model.learn(1, reset_num_timesteps=False)
        # step 21 is turn (21 − 1) mod 6 = 2 of its episode -> agent 0; step 22 -> agent 1
        assert model.replay_buffer.last_sampled_agent == expected_agent
        other = 1 - expected_agent
        assert not same(snapshot(nets[expected_agent]), before[expected_agent])
        assert same(snapshot(nets[other]), before[other])
        assert same(snapshot(model.q_net_target), target_before)
    assert model._n_updates == 2
    assert len(targets) == 2


def test_total_gradient_steps_equal_the_shared_models_and_alternate_between_agents():
    counts = [0, 0]
    independent = make_model(learning_starts=50, train_freq=(2, "step"), gradient_steps=2)
    for i, buffer in enumerate(independent.replay_buffer.buffers):
        original = buffer.sample

        def counting(*args, _i=i, _original=original, **kwargs):
            counts[_i] += 1
            return _original(*args, **kwargs)

        buffer.sample = counting
    shared = make_model(MaskedSharedDQN, learning_starts=50, train_freq=(2, "step"), gradient_steps=2)
    # the shared network ignores the "agent" key: it reads "obs" only
    assert shared.q_net.features_extractor.features_dim == OBS_DIM
    independent.learn(200)
    shared.learn(200)
    # rollouts of 2 steps end at 2, 4, ..., 200; those after step 50 train twice: 75 × 2 = 150
    assert independent._n_updates == shared._n_updates == 150
    # each 2-step rollout holds one turn of agent 0 and one of agent 1
    assert counts == [75, 75]


def test_forward_and_predict_route_each_row_to_its_agents_network():
    model = make_model(env=make_vec(n_agents=3))
    batch = mixed_batch([2, 0, 2, 0], n_agents=3)
    obs_tensor, _ = model.policy.obs_to_tensor(batch)
    q = model.q_net(obs_tensor)  # [4, n_actions]
    for row, agent in enumerate(batch["agent"]):
        one = {k: v[row : row + 1] for k, v in obs_tensor.items()}
        th.testing.assert_close(q[row : row + 1], model.q_net.nets[agent](one))
    # a loss on the mixed batch reaches agents 0 and 2 only
    model.policy.optimizer.zero_grad()
    q.sum().backward()
    grads = [[p.grad for p in net.parameters()] for net in model.q_net.nets]
    assert all(g is not None for g in grads[0] + grads[2]) and all(g is None for g in grads[1])
    # greedy action = the masked argmax of the row's own network
    with th.no_grad():
        expected = [
            int(
                np.argmax(
                    np.where(batch["action_mask"][r], model.q_net.nets[a](obs_tensor)[r].numpy(), -np.inf)
                )
            )
            for r, a in enumerate(batch["agent"])
        ]
    assert model.predict(batch, deterministic=True)[0].tolist() == expected


def test_target_networks_are_synced_together():
    model = make_model(learning_starts=10, target_update_interval=1000)
    model.learn(60)
    online, target = model.q_net.nets, model.q_net_target.nets
    assert not any(same(snapshot(o), snapshot(t)) for o, t in zip(online, target, strict=True))
    model._n_calls = model.target_update_interval - 1
    model._on_step()  # the 1000th call: hard update (tau = 1) of every agent's target
    assert all(same(snapshot(o), snapshot(t)) for o, t in zip(online, target, strict=True))


def test_save_load_round_trip_with_replay_buffer(tmp_path):
    env = make_vec()
    model = make_model(env=env, learning_starts=30)
    model.learn(90)
    assert invalid_count(env) == 0
    model.save(tmp_path / "dqn.zip")
    model.save_replay_buffer(tmp_path / "buffer.pkl")
    batch = mixed_batch([0, 1, 1, 0, 1], n_agents=2)
    expected, _ = model.predict(batch, deterministic=True)
    assert (batch["action_mask"][np.arange(5), expected] == 1).all()

    loaded = IndependentDQN.load(tmp_path / "dqn.zip", env=make_vec())
    assert type(loaded.policy) is IndependentDQNPolicy and loaded.agent_key == "agent"
    assert loaded.predict(batch, deterministic=True)[0].tolist() == expected.tolist()
    loaded.load_replay_buffer(tmp_path / "buffer.pkl")
    # 15 six-turn episodes: agent 0 completes 3 per episode (the last on the terminal view), agent 1 two
    sizes = [45, 30]
    for old, new, size in zip(model.replay_buffer.buffers, loaded.replay_buffer.buffers, sizes, strict=True):
        assert new.size() == old.size() == size
        assert np.array_equal(new.observations["obs"], old.observations["obs"])
        assert np.array_equal(new.discounts, old.discounts)
        assert (new.discounts[:size] == np.float32(0.99**2)).all()  # 2 agents: γ² per transition
    assert loaded.replay_buffer.recent_agents == model.replay_buffer.recent_agents
    n_updates = loaded._n_updates
    loaded.learn(10, reset_num_timesteps=False)
    assert loaded._n_updates == n_updates + 10
    assert loaded.q_net.nets[0].q_net[-1].out_features == N_ACTIONS

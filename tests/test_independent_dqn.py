"""IndependentDQN: one Q-network and one replay buffer per agent, same compute as the shared DQN."""

from __future__ import annotations

import numpy as np
import pytest
import torch as th
from stable_baselines3.common.env_util import make_vec_env
from toy_envs import MASKS, N_ACTIONS, N_STATES, OBS_DIM, invalid_count, make_toy_env

from sb3_sdqn import IndependentDQN, IndependentDQNPolicy, MaskedSharedDQN, PerAgentReplayBuffer

SMALL = dict(net_arch=[16])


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


def test_missing_agent_key_raises():
    no_agent = make_vec_env(lambda: make_toy_env(), n_envs=1)
    with pytest.raises(ValueError, match="agent_key='agent'"):
        IndependentDQN("MaskedDQNPolicy", no_agent)
    with pytest.raises(ValueError, match="agent_key='uav'"):
        IndependentDQN("MaskedDQNPolicy", make_vec(), agent_key="uav")


def test_each_buffer_holds_only_its_agents_transitions():
    env = make_vec(n_agents=3, n_envs=2)
    model = make_model(env=env, learning_starts=10_000)
    assert (
        isinstance(model.replay_buffer, PerAgentReplayBuffer) and type(model.policy) is IndependentDQNPolicy
    )
    model.learn(120)  # 60 steps of 2 envs; 6-step episodes, agents 0,1,2,0,1,2: 120 / 3 = 40 each
    buffers = model.replay_buffer.buffers
    assert [b.size() for b in buffers] == [40, 40, 40] and model.replay_buffer.size() == 120
    for i, buffer in enumerate(buffers):
        n = buffer.size()
        assert (buffer.observations["agent"][:n] == i).all()
        assert np.allclose(buffer.observations["obs"][:n, 0, N_STATES + 1], i / 3)
        # the next state is the next agent's turn (the episode's last state is agent 6 mod 3 = 0's)
        assert (buffer.next_observations["agent"][:n] == (i + 1) % 3).all()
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
    for old, new in zip(model.replay_buffer.buffers, loaded.replay_buffer.buffers, strict=True):
        assert new.size() == old.size() == 45
        assert np.array_equal(new.observations["obs"], old.observations["obs"])
    assert loaded.replay_buffer.recent_agents == model.replay_buffer.recent_agents
    n_updates = loaded._n_updates
    loaded.learn(10, reset_num_timesteps=False)
    assert loaded._n_updates == n_updates + 10
    assert loaded.q_net.nets[0].q_net[-1].out_features == N_ACTIONS

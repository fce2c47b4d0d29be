"""IndependentDQN: the independent-DQN baseline ("dqn" in DESIGN §10).

One Q-network and one replay buffer per agent. The env says which agent acts through a
``Discrete(n_agents)`` observation key (``"agent"`` by default). At each env step the acting agent's
transition goes to its own buffer, and its network takes the gradient step(s) on a batch from that
buffer only, so the total compute equals ``MaskedSharedDQN``'s (same ``gradient_steps``,
``batch_size``, ``learning_starts``, ``target_update_interval`` and exploration). Target networks are
synced together.

Design: ``MaskedSharedDQN.train`` is reused unchanged. The policy's Q-network is a
``MultiAgentQNetwork`` that routes each observation row to its agent's ``MaskedQNetwork``, and the
replay buffer is a ``PerAgentReplayBuffer`` that routes ``add`` by agent and ``sample``s from the
buffer of the agent that acted last. The bootstrap ``Q_target(s')`` is routed by ``s'``'s own agent
key, i.e. in a turn-based env it is the next agent's target network that values the next state
(the serialized-MDP view DESIGN §2 takes for SDQN too).
"""

from __future__ import annotations

from typing import Any, ClassVar, TypeVar

import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3.common.buffers import BaseBuffer, DictReplayBuffer
from stable_baselines3.common.policies import BasePolicy
from stable_baselines3.common.type_aliases import DictReplayBufferSamples, MaybeCallback, PyTorchObs
from stable_baselines3.common.vec_env import VecNormalize
from torch import nn

from sb3_sdqn.dqn import MaskedSharedDQN
from sb3_sdqn.masking import masked_argmax
from sb3_sdqn.policies import MaskedDQNPolicy, MaskedQNetwork, observation_mask

SelfIndependentDQN = TypeVar("SelfIndependentDQN", bound="IndependentDQN")

_MAX_RECENT = 4096  # acting agents remembered between training rounds


def _check_agent_key(observation_space: spaces.Space, agent_key: str) -> int:
    """Return ``n_agents``; ValueError if ``observation_space[agent_key]`` is not a Discrete space."""
    sub = observation_space.spaces.get(agent_key) if isinstance(observation_space, spaces.Dict) else None
    if not isinstance(sub, spaces.Discrete):
        keys = list(observation_space.spaces) if isinstance(observation_space, spaces.Dict) else None
        raise ValueError(
            f"agent_key={agent_key!r}: the observation must be a spaces.Dict with a Discrete(n_agents) "
            f"key telling which agent acts; got keys {keys} of {observation_space}"
        )
    return int(sub.n)


class MultiAgentQNetwork(BasePolicy):
    """``n_agents`` independent ``MaskedQNetwork``s; each row goes to the net of ``obs[agent_key]``.

    A batch from one agent (every training batch) takes a fast path through that net alone, so the
    other agents' parameters get no gradient at all (not even a zero one that Adam would act on).
    """

    def __init__(
        self,
        observation_space: spaces.Dict,
        action_space: spaces.Discrete,
        nets: list[MaskedQNetwork],
        agent_key: str = "agent",
    ) -> None:
        super().__init__(observation_space, action_space)
        self.nets = nn.ModuleList(nets)
        self.agent_key = agent_key

    def forward(self, obs: PyTorchObs) -> th.Tensor:
        """Q-values ``[batch, n_actions]``, each row from its own agent's network."""
        agent = obs[self.agent_key].reshape(-1).long()  # type: ignore[index]  # [batch]
        first = int(agent[0])
        if bool((agent == first).all()):
            return self.nets[first](obs)  # [batch, n_actions]
        q: th.Tensor | None = None
        for i in agent.unique().tolist():
            rows = (agent == i).nonzero().squeeze(1)
            q_i = self.nets[i]({k: v[rows] for k, v in obs.items()})  # type: ignore[union-attr]
            q = q_i.new_empty(len(agent), q_i.shape[1]) if q is None else q
            q = q.index_copy(0, rows, q_i)
        return q  # type: ignore[return-value]

    def _predict(
        self, observation: PyTorchObs, deterministic: bool = True, action_masks: th.Tensor | None = None
    ) -> th.Tensor:
        return masked_argmax(self(observation), observation_mask(observation, action_masks))


class IndependentDQNPolicy(MaskedDQNPolicy):
    """``MaskedDQNPolicy`` whose online and target Q-networks hold one network per agent.

    :param agent_key: observation key (``Discrete(n_agents)``) telling which agent acts.
    Other arguments: as ``MaskedDQNPolicy``. One Adam optimizer over all agents' parameters is
    equivalent to one per agent, since Adam's state is per parameter and an agent's parameters get
    no gradient from another agent's batch.
    """

    q_net: MultiAgentQNetwork  # type: ignore[assignment]
    q_net_target: MultiAgentQNetwork  # type: ignore[assignment]

    def __init__(
        self, observation_space: spaces.Dict, *args: Any, agent_key: str = "agent", **kwargs: Any
    ) -> None:
        self.n_agents = _check_agent_key(observation_space, agent_key)
        self.agent_key = agent_key  # set before super().__init__, which builds the nets
        super().__init__(observation_space, *args, **kwargs)

    def make_q_net(self) -> MultiAgentQNetwork:  # type: ignore[override]
        """Why: one independent masked Q-network (own features extractor) per agent."""
        nets = [MaskedDQNPolicy.make_q_net(self) for _ in range(self.n_agents)]
        q_net = MultiAgentQNetwork(self.observation_space, self.action_space, nets, self.agent_key)  # type: ignore[arg-type]
        return q_net.to(self.device)

    def _get_constructor_parameters(self) -> dict[str, Any]:
        """Why: ``agent_key`` must travel with a policy saved on its own (``policy.save``)."""
        return {**super()._get_constructor_parameters(), "agent_key": self.agent_key}


class PerAgentReplayBuffer(DictReplayBuffer):
    """One ``DictReplayBuffer`` (capacity ``buffer_size`` each) per agent, routed by ``obs[agent_key]``.

    ``add`` stores each env's transition in the buffer of the agent that acted (the agent of
    ``obs``, not of ``next_obs``). ``sample`` draws from the buffer of an agent that acted since
    the last training round, newest first, so with one env and ``train_freq=1`` it is the agent
    that just acted. With several (``train_freq = k`` steps and ``gradient_steps = k``, or
    ``n_envs > 1``) it cycles through them, the start rotating by round, so each gradient step
    uses one agent's transitions only and every acting agent gets its share.

    :param agent_key: observation key (``Discrete(n_agents)``) telling which agent acts.
    Other arguments: as ``DictReplayBuffer``.
    """

    def __init__(
        self,
        buffer_size: int,
        observation_space: spaces.Dict,
        action_space: spaces.Space,
        device: th.device | str = "auto",
        n_envs: int = 1,
        optimize_memory_usage: bool = False,
        handle_timeout_termination: bool = True,
        agent_key: str = "agent",
    ) -> None:
        if optimize_memory_usage:
            raise ValueError("optimize_memory_usage=True: DictReplayBuffer does not support it; use False")
        n_agents = _check_agent_key(observation_space, agent_key)
        BaseBuffer.__init__(self, buffer_size, observation_space, action_space, device, n_envs=n_envs)
        self.agent_key = agent_key
        self.optimize_memory_usage = False
        self.handle_timeout_termination = handle_timeout_termination
        self.buffers = [
            DictReplayBuffer(
                buffer_size, observation_space, action_space, device, 1, False, handle_timeout_termination
            )
            for _ in range(n_agents)
        ]
        self.recent_agents: list[int] = []  # agents that acted since the last training round
        self.last_sampled_agent: int | None = None
        self._n_sampled = 0  # batches drawn in the current training round
        self._n_rounds = 0  # training rounds so far (rotates the first agent of a round)

    @property
    def device(self) -> th.device:  # type: ignore[override]
        return self._device

    @device.setter
    def device(self, value: th.device) -> None:
        # load_replay_buffer() resets the device on the outer buffer only
        self._device = value
        for buffer in self.__dict__.get("buffers", ()):
            buffer.device = value

    def add(  # type: ignore[override]
        self,
        obs: dict[str, np.ndarray],
        next_obs: dict[str, np.ndarray],
        action: np.ndarray,
        reward: np.ndarray,
        done: np.ndarray,
        infos: list[dict[str, Any]],
    ) -> None:
        agents = np.asarray(obs[self.agent_key]).reshape(-1).astype(np.int64).tolist()  # [n_envs]
        if self._n_sampled:  # a training round has ended: a new round starts with these agents
            self.recent_agents, self._n_sampled = [], 0
            self._n_rounds += 1
        self.recent_agents.extend(agents)
        del self.recent_agents[:-_MAX_RECENT]  # bounded during a long warm-up
        if self.n_envs == 1:
            self.buffers[agents[0]].add(obs, next_obs, action, reward, done, infos)
            return
        for i, agent in enumerate(agents):
            row = slice(i, i + 1)
            self.buffers[agent].add(
                {k: v[row] for k, v in obs.items()},
                {k: v[row] for k, v in next_obs.items()},
                np.asarray(action)[row],
                np.asarray(reward)[row],
                np.asarray(done)[row],
                infos[row],
            )

    def sample(self, batch_size: int, env: VecNormalize | None = None) -> DictReplayBufferSamples:  # type: ignore[override]
        agents = self.recent_agents or [i for i, b in enumerate(self.buffers) if b.size() > 0]
        if not agents:
            raise ValueError(
                "PerAgentReplayBuffer.sample: every agent's buffer is empty; add transitions first"
            )
        agent = agents[-1 - (self._n_sampled + self._n_rounds) % len(agents)]
        self._n_sampled += 1
        self.last_sampled_agent = agent
        return self.buffers[agent].sample(batch_size, env=env)

    def _get_samples(
        self, batch_inds: np.ndarray, env: VecNormalize | None = None
    ) -> DictReplayBufferSamples:  # type: ignore[override]
        raise NotImplementedError("indices are per agent: use sample() or buffers[agent]._get_samples()")

    def size(self) -> int:
        return sum(b.size() for b in self.buffers)

    def reset(self) -> None:
        for b in self.buffers:
            b.reset()
        self.recent_agents, self._n_sampled, self._n_rounds = [], 0, 0


class IndependentDQN(MaskedSharedDQN):
    """Independent DQN: one masked Q-network and one replay buffer per agent.

    Takes every argument of ``MaskedSharedDQN`` (hence of SB3's ``DQN``), plus:

    :param agent_key: observation key, ``Discrete(n_agents)``, telling which agent acts.
    ``buffer_size`` is the capacity of each agent's buffer.
    """

    policy_aliases: ClassVar[dict[str, type[BasePolicy]]] = {
        "MaskedDQNPolicy": IndependentDQNPolicy,
        "MultiInputPolicy": IndependentDQNPolicy,
        "IndependentDQNPolicy": IndependentDQNPolicy,
    }
    policy: IndependentDQNPolicy  # type: ignore[assignment]

    def __init__(
        self,
        policy: str | type[IndependentDQNPolicy],
        env: Any,
        *args: Any,
        agent_key: str = "agent",
        **kwargs: Any,
    ) -> None:
        self.agent_key = agent_key
        super().__init__(policy, env, *args, **kwargs)

    def _setup_model(self) -> None:
        """Why: plug in the per-agent policy and buffers (and check the agent key) before SB3 builds them."""
        _check_agent_key(self.observation_space, self.agent_key)
        if not issubclass(self.policy_class, IndependentDQNPolicy):
            raise ValueError(
                f"policy={self.policy_class.__name__}: IndependentDQN needs IndependentDQNPolicy"
            )
        if self.replay_buffer_class not in (None, PerAgentReplayBuffer):
            raise ValueError(
                f"replay_buffer_class={self.replay_buffer_class.__name__}: "
                "IndependentDQN always uses PerAgentReplayBuffer"
            )
        self.replay_buffer_class = PerAgentReplayBuffer
        self.replay_buffer_kwargs = {**self.replay_buffer_kwargs, "agent_key": self.agent_key}
        self.policy_kwargs = {**self.policy_kwargs, "agent_key": self.agent_key}
        super()._setup_model()

    def learn(
        self: SelfIndependentDQN,
        total_timesteps: int,
        callback: MaybeCallback = None,
        log_interval: int = 4,
        tb_log_name: str = "IndependentDQN",
        reset_num_timesteps: bool = True,
        progress_bar: bool = False,
    ) -> SelfIndependentDQN:
        """Why: only to name the TensorBoard run after this class."""
        return super().learn(
            total_timesteps, callback, log_interval, tb_log_name, reset_num_timesteps, progress_bar
        )

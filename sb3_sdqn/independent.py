"""IndependentDQN: the independent-DQN baseline ("dqn" in MODEL.md §10).

One Q-network and one replay buffer per agent. The env says which agent acts through a
``Discrete(n_agents)`` observation key (``"agent"`` by default). At each env step the acting agent's
network takes the gradient step(s) on a batch from its own buffer only, so the total compute equals
``MaskedSharedDQN``'s (same ``gradient_steps``, ``batch_size``, ``learning_starts``,
``target_update_interval`` and exploration). Target networks are synced together.

Independent learners: for agent i the other agents are part of the environment. In a turn-based env
(MODEL.md §2: agents act in turns, one env step is one agent's decision) agent i's transition links its
OWN consecutive turns k and k + m (m = U turns in a round-robin order):
``(s_k, a_k, R = Σ_{j<m} γ^j r_{k+j}, s_{k+m}, γ^m)``. Every counter counts turns, so m turns are
discounted by γ^m (MODEL.md §10). ``PerAgentReplayBuffer`` builds these transitions from the
per-turn ones SB3 hands it and returns ``discounts = γ^m`` per sample, which
``MaskedSharedDQN._masked_target`` uses instead of γ. The bootstrap ``max Q_target(s_{k+m})`` is
then agent i's own target network (``s_{k+m}`` is agent i's view, routed by its agent key).

Design: ``MaskedSharedDQN.train`` is reused unchanged. The policy's Q-network is a
``MultiAgentQNetwork`` that routes each observation row to its agent's ``MaskedQNetwork``, and the
replay buffer is a ``PerAgentReplayBuffer`` that ``sample``s from the buffer of the agent that acted
last.
"""

from __future__ import annotations

from typing import Any, ClassVar, TypeVar

import torch as th
from gymnasium import spaces
from stable_baselines3.common.policies import BasePolicy
from stable_baselines3.common.type_aliases import MaybeCallback, PyTorchObs
from torch import nn

from sb3_sdqn.buffers import PerAgentReplayBuffer, check_agent_key
from sb3_sdqn.dqn import MaskedSharedDQN
from sb3_sdqn.masking import masked_argmax
from sb3_sdqn.policies import MaskedDQNPolicy, MaskedQNetwork, observation_mask
from sb3_sdqn.registry import register_safe

SelfIndependentDQN = TypeVar("SelfIndependentDQN", bound="IndependentDQN")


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
        self.n_agents = check_agent_key(observation_space, agent_key)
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


class IndependentDQN(MaskedSharedDQN):
    """Independent DQN: one masked Q-network and one replay buffer per agent.

    Takes every argument of ``MaskedSharedDQN`` (hence of SB3's ``DQN``), plus:

    :param agent_key: observation key, ``Discrete(n_agents)``, telling which agent acts.
    ``buffer_size`` is the capacity of each agent's buffer. Agent i learns from its own consecutive
    turns, ``gamma`` per turn (``PerAgentReplayBuffer``).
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
        if kwargs.pop("bootstrap", "own_turn") != "own_turn":
            raise ValueError("bootstrap: IndependentDQN always bootstraps each agent from its own next turn")
        super().__init__(policy, env, *args, agent_key=agent_key, **kwargs)

    def _setup_model(self) -> None:
        """Why: plug in the per-agent policy and one buffer per agent before SB3 builds them."""
        check_agent_key(self.observation_space, self.agent_key)
        if not issubclass(self.policy_class, IndependentDQNPolicy):
            raise ValueError(
                f"policy={self.policy_class.__name__}: IndependentDQN needs IndependentDQNPolicy"
            )
        if self.replay_buffer_class not in (None, PerAgentReplayBuffer):
            raise ValueError(
                f"replay_buffer_class={self.replay_buffer_class.__name__}: "
                "IndependentDQN always uses PerAgentReplayBuffer"
            )
        self._use_own_turn_buffer(shared=False)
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


register_safe(IndependentDQN, policies=(IndependentDQNPolicy,))  # on the safe loader's allow-list

"""Replay buffers that link each agent's OWN consecutive turns in a turn-based multi-agent env.

In a turn-based env (MODEL.md §2: agents act in turns, one env step is one agent's decision)
SB3 stores ``(s_k, a_k, r_k, s_{k+1})`` with ``s_{k+1}`` the NEXT agent's view. The buffers here
turn those into each agent's own transitions ``(s_k, a_k, R = Σ_{j<m} γ^j r_{k+j}, s_{k+m}, γ^m)``,
linking agent i's turn k to its next turn k + m, and return ``discounts = γ^m`` per sample, which
``MaskedSharedDQN._masked_target`` uses instead of γ.

- ``PerAgentReplayBuffer(shared=False)``: one buffer per agent (independent learners, ``dqn``).
- ``PerAgentReplayBuffer(shared=True)``: every agent's own-turn transitions in ONE buffer, for one
  shared network (parameter sharing over per-agent trajectories): ``MaskedSharedDQN(bootstrap=
  "own_turn")``. The acting agent must be named by a ``Discrete(n_agents)`` observation key.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3.common.buffers import BaseBuffer, DictReplayBuffer
from stable_baselines3.common.type_aliases import DictReplayBufferSamples
from stable_baselines3.common.vec_env import VecNormalize

from sb3_sdqn.registry import register_safe

_MAX_RECENT = 4096  # acting agents remembered between training rounds


def check_agent_key(observation_space: spaces.Space, agent_key: str) -> int:
    """Return ``n_agents``; ValueError if ``observation_space[agent_key]`` is not a Discrete space."""
    sub = observation_space.spaces.get(agent_key) if isinstance(observation_space, spaces.Dict) else None
    if not isinstance(sub, spaces.Discrete):
        keys = list(observation_space.spaces) if isinstance(observation_space, spaces.Dict) else None
        raise ValueError(
            f"agent_key={agent_key!r}: the observation must be a spaces.Dict with a Discrete(n_agents) "
            f"key telling which agent acts; got keys {keys} of {observation_space}"
        )
    return int(sub.n)


class LeanDictReplayBuffer(DictReplayBuffer):
    """SB3's ``DictReplayBuffer`` with a one-env ``_get_samples`` that gathers each array once.

    Why: SB3 indexes every array with a drawn env index per sample and then copies the gathered
    rows again into a tensor (``th.tensor``), about 180 µs per batch of 128 here against 60 µs for
    one gather; with one env (the paper's setting) every row is env 0, and a fresh gather needs no
    second copy. The samples are identical, and so is the global NumPy RNG: with one env SB3's
    ``randint(0, 1)`` draws nothing. Several envs or a ``VecNormalize`` env take SB3's path.
    """

    def _get_samples(  # type: ignore[override]
        self, batch_inds: np.ndarray, env: VecNormalize | None = None
    ) -> DictReplayBufferSamples:
        if self.n_envs != 1 or env is not None:
            return super()._get_samples(batch_inds, env)

        def gather(array: np.ndarray) -> th.Tensor:  # rows of env 0, as a tensor on self.device
            return th.as_tensor(array[batch_inds, 0], device=self.device)

        dones = self.dones[batch_inds, 0] * (1 - self.timeouts[batch_inds, 0])  # a timeout is not an end
        return DictReplayBufferSamples(
            observations={key: gather(obs) for key, obs in self.observations.items()},
            actions=gather(self.actions),
            next_observations={key: gather(obs) for key, obs in self.next_observations.items()},
            dones=th.as_tensor(dones.reshape(-1, 1), device=self.device),
            rewards=th.as_tensor(self.rewards[batch_inds, 0].reshape(-1, 1), device=self.device),
        )


class AgentReplayBuffer(LeanDictReplayBuffer):
    """One agent's buffer: a one-env ``DictReplayBuffer`` that also stores each transition's discount.

    ``sample`` returns ``discounts`` (``[batch, 1]``, γ^m for a transition spanning m turns).
    ``dones`` are stored as given (the caller already turned a truncation into ``done = 0``).
    """

    def __init__(
        self,
        buffer_size: int,
        observation_space: spaces.Dict,
        action_space: spaces.Space,
        device: th.device | str = "auto",
    ) -> None:
        super().__init__(buffer_size, observation_space, action_space, device, 1, False, False)
        self.discounts = np.zeros((self.buffer_size, 1), dtype=np.float32)

    def add_transition(
        self,
        obs: dict[str, np.ndarray],
        next_obs: dict[str, np.ndarray],
        action: np.ndarray,
        reward: float,
        done: bool,
        discount: float,
    ) -> None:
        """Store one transition (``obs``/``next_obs`` rows of shape ``[1, ...]``)."""
        self.discounts[self.pos, 0] = discount
        # fresh dicts: DictReplayBuffer.add rebinds Discrete keys in the dict it is given
        self.add(dict(obs), dict(next_obs), action, np.array([reward]), np.array([float(done)]), [{}])

    def _get_samples(  # type: ignore[override]
        self, batch_inds: np.ndarray, env: VecNormalize | None = None
    ) -> DictReplayBufferSamples:
        samples = super()._get_samples(batch_inds, env)
        return samples._replace(discounts=self.to_torch(self.discounts[batch_inds]))  # [batch, 1]


@dataclass
class _Pending:
    """An agent's transition still collecting the rewards of the other agents' turns."""

    obs: dict[str, np.ndarray]  # the agent's view at its turn, rows [1, ...]
    action: np.ndarray  # [1]
    reward: float  # Σ_{j<m} γ^j r_{k+j} so far
    discount: float  # γ^m, m = turns covered so far
    potential: float = 0.0  # Φ_i(s_k) with potential_key, else 0


class PerAgentReplayBuffer(DictReplayBuffer):
    """Each agent's own-turn transitions: one ``AgentReplayBuffer`` per agent, or one for all (``shared``).

    ``add`` gets SB3's per-turn transitions ``(s_k, a_k, r_k, s_{k+1})``, where ``s_{k+1}`` is the
    next agent's view, and turns them into each agent's own transitions. Per env it keeps one
    pending transition per agent: ``(s_k, a_k)`` of agent i's last turn with the discounted sum
    ``R = Σ_j γ^j r_{k+j}`` of the rewards since then. When agent i acts again at turn k + m, the
    pending transition is completed with next obs = agent i's view ``s_{k+m}``, ``done = 0`` and
    discount γ^m, and stored in agent i's buffer (the one buffer with ``shared=True``). Pending
    transitions are never sampled.

    At an episode end (SB3 puts the terminal observation in ``next_obs``):

    - terminated (or truncated with ``handle_timeout_termination=False``): every pending transition
      of that env is completed with ``done = 1`` and next obs = the terminal observation (whatever
      agent's view it is: with ``done = 1`` its value is multiplied by 0).
    - truncated (``infos["TimeLimit.truncated"]``, SB3's timeout handling): the pending transition
      of the agent whose view the terminal observation is (its ``agent_key``) is completed with
      ``done = 0``, bootstrapping from that agent's own network. The other pending transitions are
      DROPPED: their agent's next view never came, and bootstrapping one agent's value from
      another agent's view would couple the learners again. A truncated episode thus loses up to
      U − 1 transitions (MODEL.md §2: the UAV env ends by termination, not truncation).

    ``shared=True``: ``sample`` draws uniformly from the one buffer of all agents' transitions.
    Otherwise ``sample`` draws from the buffer of an agent that acted since the last training round, newest
    first, so with one env and ``train_freq=1`` it is the agent that just acted. With several
    (``train_freq = k`` steps and ``gradient_steps = k``, or ``n_envs > 1``) it cycles through them,
    the start rotating by round, so each gradient step uses one agent's transitions only and every
    acting agent gets its share. An agent with no complete transition yet (its first turns) is
    skipped for the next one in that cycle, else any agent with data.

    The pending transitions are dropped when the buffer is pickled (``save_replay_buffer``,
    ``copy.deepcopy``) and when ``MaskedSharedDQN.learn`` resets the env: they belong to an episode
    that the next ``learn`` does not continue. Dropping one is always safe (the agent's next turn
    starts a new one); it loses at most one transition per agent and env.

    :param gamma: discount per turn (the algorithm passes its ``gamma``).
    :param agent_key: observation key (``Discrete(n_agents)``) telling which agent acts.
    :param shared: one buffer (capacity ``buffer_size``) for every agent's transitions, for one shared
        network; ``False``: one buffer of capacity ``buffer_size`` per agent (independent learners).
    :param potential_key: an ``info`` key holding Φ_i(s_k), a potential of the acting agent i's own turn
        state; each own-turn transition then gets the potential-based shaping term γ^m·Φ_i(s_{k+m}) −
        Φ_i(s_k) (Ng et al. 1999 on agent i's own turns; Φ = 0 at a termination). Why here and not in
        the env's reward: every turn's reward enters every agent's sum, so a shaping term added there
        would credit agent i with the other agents' potential changes too. With it, a truncated
        episode drops every pending transition (the owner's next potential never came).
    :param reward_key: an ``info`` key holding the turn's reward split by agent, shape (n_agents,); each
        agent's own-turn sum then collects its own part only (a local reward: the other agents' users
        leave its target), instead of the env's team reward. ``None``: the env's reward.
    :param n_steps: own turns per transition (n-step returns on each agent's own turns, as in Rainbow):
        agent i's turn k is completed at its n-th next turn k + m, R summing the m turns' rewards and
        the discount γ^m; its n − 1 own turns in between contribute their rewards, not their values.
        Each agent keeps up to n pending transitions per env (one started at each of its last n
        turns). An episode end completes them early, each with the turns it covers. 1: the default.
    Other arguments: as ``DictReplayBuffer``. With ``VecNormalize`` reward scaling, the (linear)
    scale and the clip apply to the sum R at sampling time.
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
        gamma: float = 0.99,
        agent_key: str = "agent",
        shared: bool = False,
        potential_key: str | None = None,
        reward_key: str | None = None,
        n_steps: int = 1,
    ) -> None:
        if isinstance(n_steps, bool) or not isinstance(n_steps, int) or n_steps < 1:
            raise ValueError(f"n_steps={n_steps!r}: own turns per transition, an integer >= 1")
        if optimize_memory_usage:
            raise ValueError("optimize_memory_usage=True: DictReplayBuffer does not support it; use False")
        if not 0.0 <= gamma <= 1.0:
            raise ValueError(f"gamma={gamma}: must be in [0, 1]")
        n_agents = check_agent_key(observation_space, agent_key)
        BaseBuffer.__init__(self, buffer_size, observation_space, action_space, device, n_envs=n_envs)
        self.agent_key = agent_key
        self.gamma = float(gamma)
        self.optimize_memory_usage = False
        self.handle_timeout_termination = handle_timeout_termination
        self.buffers = [
            AgentReplayBuffer(buffer_size, observation_space, action_space, device)
            for _ in range(1 if shared else n_agents)
        ]
        self.shared = bool(shared)
        self.potential_key = potential_key
        self.reward_key = reward_key
        self.n_agents = n_agents
        self.n_steps = n_steps
        # per env, by agent: the transitions of its last turns, oldest first; the i-th oldest of
        # n pending covers n − i of its own turns, so a full list's oldest is due at the next one
        self._pending: list[dict[int, list[_Pending]]] = [{} for _ in range(n_envs)]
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

    def __getstate__(self) -> dict[str, Any]:
        """Why: a pickled buffer outlives its episode; pending transitions are dropped (class docstring)."""
        return {**self.__dict__, "_pending": [{} for _ in range(self.n_envs)]}

    def add(  # type: ignore[override]
        self,
        obs: dict[str, np.ndarray],
        next_obs: dict[str, np.ndarray],
        action: np.ndarray,
        reward: np.ndarray,
        done: np.ndarray,
        infos: list[dict[str, Any]],
    ) -> None:
        """One turn per env: complete the acting agent's pending transition, start its new one."""
        agents = np.asarray(obs[self.agent_key]).reshape(-1).astype(np.int64).tolist()  # [n_envs]
        if self._n_sampled:  # a training round has ended: a new round starts with these agents
            self.recent_agents, self._n_sampled = [], 0
            self._n_rounds += 1
        self.recent_agents.extend(agents)
        del self.recent_agents[:-_MAX_RECENT]  # bounded during a long warm-up
        action = np.asarray(action)
        reward = np.asarray(reward, dtype=np.float64).reshape(-1)  # [n_envs]
        done = np.asarray(done).reshape(-1)  # [n_envs]
        for env, agent in enumerate(agents):
            row = slice(env, env + 1)
            view = {k: np.array(v[row]) for k, v in obs.items()}  # agent's view s_k, rows [1, ...]
            potential = self._potential(infos[env])  # Φ_agent(s_k)
            rewards = self._rewards(infos[env], float(reward[env]))  # this turn's reward per agent
            pending = self._pending[env]
            own = pending.setdefault(agent, [])
            if len(own) == self.n_steps:  # the oldest started n own turns ago: this view ends it
                oldest = own.pop(0)
                oldest.reward += oldest.discount * potential - oldest.potential
                self._complete(agent, oldest, view, done=False)
            for other_agent, transitions in pending.items():  # every pending one collects this turn
                for other in transitions:
                    other.reward += other.discount * rewards[other_agent]
                    other.discount *= self.gamma
            own.append(_Pending(view, np.array(action[row]), rewards[agent], self.gamma, potential))
            if done[env]:
                self._end_episode(env, {k: np.array(v[row]) for k, v in next_obs.items()}, infos[env])

    def _end_episode(self, env: int, terminal_obs: dict[str, np.ndarray], info: dict[str, Any]) -> None:
        """Complete or drop env ``env``'s pending transitions at its episode end (class docstring)."""
        truncated = self.handle_timeout_termination and bool(info.get("TimeLimit.truncated", False))
        owner = int(np.asarray(terminal_obs[self.agent_key]).reshape(-1)[0])  # whose view it is
        for agent, transitions in self._pending[env].items():
            for pending in transitions:
                if not truncated:
                    pending.reward -= pending.potential  # Φ = 0 at a termination
                    self._complete(agent, pending, terminal_obs, done=True)
                elif agent == owner and self.potential_key is None:
                    self._complete(agent, pending, terminal_obs, done=False)
        self._pending[env] = {}

    def _potential(self, info: dict[str, Any]) -> float:
        """Φ of the acting agent's turn state from ``info`` (0 without ``potential_key``)."""
        if self.potential_key is None:
            return 0.0
        if self.potential_key not in info:
            raise ValueError(
                f"potential_key={self.potential_key!r}: not in the step's info (keys {sorted(info)}); "
                "the env must report the acting agent's potential at every step"
            )
        return float(info[self.potential_key])

    def _rewards(self, info: dict[str, Any], reward: float) -> list[float]:
        """This turn's reward of each agent: the team reward for all, or ``info[reward_key]``."""
        if self.reward_key is None:
            return [reward] * self.n_agents
        parts = np.asarray(info.get(self.reward_key, ()), dtype=np.float64).reshape(-1)
        if parts.shape != (self.n_agents,):
            raise ValueError(
                f"reward_key={self.reward_key!r}: info must hold one reward per agent, shape "
                f"({self.n_agents},); got shape {parts.shape} (keys {sorted(info)})"
            )
        return parts.tolist()

    def _complete(self, agent: int, pending: _Pending, next_obs: dict[str, np.ndarray], done: bool) -> None:
        self.buffers[0 if self.shared else agent].add_transition(
            pending.obs, next_obs, pending.action, pending.reward, done, pending.discount
        )

    def drop_pending(self) -> None:
        """Forget every pending transition (call when the envs are reset outside an episode end)."""
        self._pending = [{} for _ in range(self.n_envs)]

    def n_pending(self) -> int:
        """Pending (incomplete, not sampleable) transitions, summed over envs and agents."""
        return sum(len(transitions) for pending in self._pending for transitions in pending.values())

    def sample(self, batch_size: int, env: VecNormalize | None = None) -> DictReplayBufferSamples:  # type: ignore[override]
        """A batch of complete transitions (one agent's unless ``shared``) with ``discounts`` [batch, 1]."""
        if all(b.size() == 0 for b in self.buffers):
            raise ValueError(
                "PerAgentReplayBuffer.sample: no agent has a complete transition yet; add transitions "
                "until an agent acts twice (or its episode ends)"
            )
        if self.shared:
            self._n_sampled += 1
            return self.buffers[0].sample(batch_size, env=env)
        agents = self.recent_agents or [i for i, b in enumerate(self.buffers) if b.size() > 0]
        turn = self._n_sampled + self._n_rounds
        ready = (agents[-1 - (turn + j) % len(agents)] for j in range(len(agents)))
        agent = next((a for a in ready if self.buffers[a].size() > 0), None)
        if agent is None:  # no recent agent has data yet: any agent that has
            agent = next(i for i, b in enumerate(self.buffers) if b.size() > 0)
        self._n_sampled += 1
        self.last_sampled_agent = agent
        return self.buffers[agent].sample(batch_size, env=env)

    def _get_samples(
        self, batch_inds: np.ndarray, env: VecNormalize | None = None
    ) -> DictReplayBufferSamples:  # type: ignore[override]
        raise NotImplementedError("indices are per agent: use sample() or buffers[agent]._get_samples()")

    def size(self) -> int:
        """Complete transitions, summed over agents (pending ones excluded)."""
        return sum(b.size() for b in self.buffers)

    def reset(self) -> None:
        for b in self.buffers:
            b.reset()
        self.drop_pending()
        self.recent_agents, self._n_sampled, self._n_rounds = [], 0, 0


# On the safe loader's allow-list; zips saved before the move name sb3_sdqn.independent.
register_safe(buffers=(PerAgentReplayBuffer,), former_modules=("sb3_sdqn.independent",))
register_safe(buffers=(LeanDictReplayBuffer,))

"""PettingZoo AEC and Parallel APIs of UAVNoma-v0: the same simulator, one agent per UAV (MODEL.md §10.7).

Both envs wrap one :class:`~envs.uav_noma.env.UAVNomaEnv` and copy none of its physics.

- Agents ``uav_0 … uav_{U−1}``. ``observe(agent)`` is the agent's OWN view of the current state, what
  ``UAVNomaEnv`` returns when it is that UAV's turn (eq. 22 from its point of view, with its own action
  mask): ``{"observation": obs["obs"], "action_mask": obs["action_mask"]}`` plus the extra keys the config
  asks for (``"agent"`` with ``observe_agent_index``, ``"users"`` with ``observe_user_set``), named as
  in ``UAVNomaEnv``. A UAV that is not acting gets its view too (``UAVNomaEnv.observation_of``).
- :class:`UAVNomaAEC` is exactly the turn-based serialization (MODEL.md §2.4): one UAV per ``step``, in
  index order. Right after ``step(a)`` of UAV u, ``rewards[uav_u]`` is the Gymnasium env's reward of that
  turn (every other agent gets 0) and ``infos[uav_u]`` its ``info``. PettingZoo's ``last()`` returns the
  reward accumulated since the agent last acted, i.e. its own previous turn's reward (U turns earlier);
  each agent's final turn reward reaches it in its dead step after termination.
- :class:`UAVNomaParallel`: one ``step(actions)`` is one time step. The UAVs act in index order, as in
  the AEC env, so UAV u's action executes in the state left by UAVs 0..u−1 (it was chosen from the view
  at the start of the time step); ``rewards[uav_u]`` is its own turn's reward, ``infos[uav_u]`` its info.
- Every agent terminates at t = T (the service ends); no truncations. ``render()`` is ``UAVNomaEnv``'s.

``pettingzoo`` is an optional dependency (extra ``multiagent``); :func:`envs.uav_noma.aec_env` and
:func:`envs.uav_noma.parallel_env` import this module only when called.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

try:
    from pettingzoo import AECEnv, ParallelEnv
    from pettingzoo.utils.wrappers import OrderEnforcingWrapper
except ImportError as error:  # pragma: no cover - depends on the installation
    raise ImportError(
        "envs.uav_noma.multiagent needs pettingzoo: pip install 'pettingzoo>=1.24' (extra 'multiagent')"
    ) from error

from envs.uav_noma.env import SimulatorView, UAVNomaEnv

METADATA = {"render_modes": ["rgb_array"], "render_fps": 10, "name": "uav_noma_v0", "is_parallelizable": True}


class _UAVAgents:
    """What both APIs share: the wrapped env, the agents, their (cached) spaces and their views."""

    metadata = METADATA

    def _setup(self, render_mode: str | None, config: dict[str, Any]) -> None:
        self.gym_env = UAVNomaEnv(render_mode=render_mode, **config)
        self.render_mode = render_mode
        self.possible_agents = [f"uav_{u}" for u in range(self.gym_env.cfg.n_uavs)]
        self.agents: list[str] = []
        self._index = {agent: u for u, agent in enumerate(self.possible_agents)}
        inner = self.gym_env.observation_space
        keys = {"observation": inner["obs"], "action_mask": inner["action_mask"]}
        keys.update({k: space for k, space in inner.spaces.items() if k not in ("obs", "action_mask")})
        # One space object per agent (PettingZoo's tests want the same object back; seeding is per agent).
        self._observation_spaces = {a: spaces.Dict(dict(keys)) for a in self.possible_agents}
        self._action_spaces = {a: spaces.Discrete(self.gym_env.action_space.n) for a in self.possible_agents}

    @property
    def sim(self) -> SimulatorView:
        """The simulator's read-only view (scripted policies: ``GreedyPolicy(env.unwrapped)``)."""
        return self.gym_env.sim

    def observation_space(self, agent: str) -> spaces.Dict:
        return self._observation_spaces[agent]

    def action_space(self, agent: str) -> spaces.Discrete:
        return self._action_spaces[agent]

    def observe(self, agent: str) -> dict[str, np.ndarray]:
        """The agent's own view of the current state (even when it is not its turn)."""
        obs = self.gym_env.observation_of(self._index[agent])
        obs["observation"] = obs.pop("obs")
        return obs

    def render(self) -> np.ndarray | None:
        return self.gym_env.render()

    def close(self) -> None:
        self.gym_env.close()


class UAVNomaAEC(_UAVAgents, AECEnv):
    """PettingZoo AEC env: the turn-based serialization of ``UAVNoma-v0``, one UAV per ``step``.

    :param render_mode: ``None`` or ``"rgb_array"``.
    :param config: ``ScenarioConfig`` fields (or ``config=`` a config / mapping), as ``gym.make``.
    """

    def __init__(self, render_mode: str | None = None, **config: Any) -> None:
        super().__init__()
        self._setup(render_mode, config)

    def reset(self, seed: int | None = None, options: dict | None = None) -> None:
        _, info = self.gym_env.reset(seed=seed, options=options)
        self.agents = self.possible_agents[:]
        self.rewards = dict.fromkeys(self.agents, 0.0)
        self._cumulative_rewards = dict.fromkeys(self.agents, 0.0)
        self.terminations = dict.fromkeys(self.agents, False)
        self.truncations = dict.fromkeys(self.agents, False)
        self.infos = {agent: dict(info) for agent in self.agents}
        self.agent_selection = self.possible_agents[self.gym_env.sim.acting_uav]

    def step(self, action: int | None) -> None:
        agent = self.agent_selection
        if self.terminations[agent] or self.truncations[agent]:
            self._was_dead_step(action)
            return
        if action is None:
            raise ValueError(f"{agent} is alive: step(None) is only for terminated agents")
        self._cumulative_rewards[agent] = 0.0
        _, reward, terminated, truncated, info = self.gym_env.step(action)
        self.rewards = dict.fromkeys(self.agents, 0.0)
        self.rewards[agent] = reward
        self.infos[agent] = info
        if terminated or truncated:
            self.terminations = dict.fromkeys(self.agents, bool(terminated))
            self.truncations = dict.fromkeys(self.agents, bool(truncated and not terminated))
        self.agent_selection = self.possible_agents[self.gym_env.sim.acting_uav]
        self._accumulate_rewards()


class UAVNomaParallel(_UAVAgents, ParallelEnv):
    """PettingZoo Parallel env: one ``step`` is one time step, every UAV acting once, in index order.

    :param render_mode: ``None`` or ``"rgb_array"``.
    :param config: ``ScenarioConfig`` fields (or ``config=`` a config / mapping), as ``gym.make``.
    """

    def __init__(self, render_mode: str | None = None, **config: Any) -> None:
        self._setup(render_mode, config)

    def reset(self, seed: int | None = None, options: dict | None = None) -> tuple[dict, dict]:
        _, info = self.gym_env.reset(seed=seed, options=options)
        self.agents = self.possible_agents[:]
        return {a: self.observe(a) for a in self.agents}, {a: dict(info) for a in self.agents}

    def step(self, actions: dict[str, int]) -> tuple[dict, dict, dict, dict, dict]:
        if not self.agents:
            raise gym.error.ResetNeeded("UAVNomaParallel.step() after the episode ended: call reset()")
        missing = [agent for agent in self.agents if agent not in actions]
        if missing:
            raise ValueError(f"no action for {missing}: every UAV acts in every time step")
        rewards, infos = {}, {}
        terminated = truncated = False
        for agent in self.agents:  # index order, as the AEC env's turns
            _, rewards[agent], terminated, truncated, infos[agent] = self.gym_env.step(actions[agent])
        observations = {a: self.observe(a) for a in self.agents}
        terminations = dict.fromkeys(self.agents, bool(terminated))
        truncations = dict.fromkeys(self.agents, bool(truncated and not terminated))
        if terminated or truncated:
            self.agents = []
        return observations, rewards, terminations, truncations, infos


def aec_env(render_mode: str | None = None, **config: Any) -> AECEnv:
    """:class:`UAVNomaAEC` behind PettingZoo's ``OrderEnforcingWrapper`` (``.unwrapped`` is the env)."""
    return OrderEnforcingWrapper(UAVNomaAEC(render_mode=render_mode, **config))


def parallel_env(render_mode: str | None = None, **config: Any) -> UAVNomaParallel:
    """:class:`UAVNomaParallel` with these ``ScenarioConfig`` fields."""
    return UAVNomaParallel(render_mode=render_mode, **config)


__all__ = ["METADATA", "UAVNomaAEC", "UAVNomaParallel", "aec_env", "parallel_env"]

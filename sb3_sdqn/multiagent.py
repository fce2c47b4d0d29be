"""One Gymnasium env from a PettingZoo AEC env: its agents' turns in one stream, for a shared policy.

:class:`SerializedAECEnv` takes any PettingZoo ``AECEnv`` whose agents share one ``Discrete`` action
space and one ``Dict`` observation space holding ``"observation"`` and ``"action_mask"`` (PettingZoo's
masking convention), and makes it the single-agent env that ``MaskedSharedDQN``, ``MaskedObsPPO`` and
SB3 expect (MODEL.md §10.1, §10.7): one ``step`` is one agent's turn (``agent_selection``), the
observation is that agent's ``{"obs", "action_mask"}`` (``"observation"`` renamed ``"obs"``; the env's
other keys kept; ``agent_key=True`` adds ``"agent"``, the agent's index in ``possible_agents``), and
``action_masks()`` returns the mask (sb3-contrib protocol).

- Reward of a step: the acting agent's reward of its own turn, ``rewards[agent]`` right after
  ``aec.step`` (what a turn-based env whose agents are rewarded on their own turn gives; rewards that
  the same ``aec.step`` hands to OTHER agents are not counted).
- ``info``: ``infos[agent]`` right after its turn, plus ``"agent"`` (its name).
- The episode ends when the AEC episode ends (no live agent left; the dead steps ``step(None)`` are
  played here): ``terminated`` if the acting agent's turn terminated it, else ``truncated``; the
  observation returned then is the view of the agent selected after that turn. Agents that end earlier
  than the others leave the stream without ending it.

It duck-types the AEC API and imports neither ``pettingzoo`` nor any env package.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

OBSERVATION_KEY, MASK_KEY, AGENT_KEY = "observation", "action_mask", "agent"


class SerializedAECEnv(gym.Env):
    """A PettingZoo AEC env with action masks, serialized turn by turn into one Gymnasium env.

    :param aec_env: the PettingZoo ``AECEnv`` (wrapped or not); its agents must share their spaces.
    :param agent_key: add ``"agent"`` (``Discrete(len(possible_agents))``), the acting agent's index.
    """

    def __init__(self, aec_env: Any, agent_key: bool = False) -> None:
        self.aec_env = aec_env
        self.possible_agents = list(aec_env.possible_agents)
        first = self.possible_agents[0]
        inner, action_space = aec_env.observation_space(first), aec_env.action_space(first)
        for agent in self.possible_agents[1:]:
            if aec_env.observation_space(agent) != inner or aec_env.action_space(agent) != action_space:
                raise ValueError(f"agents {first} and {agent} have different spaces: no shared policy")
        if not isinstance(action_space, spaces.Discrete):
            raise ValueError(f"the agents' action space is {action_space}: expected Discrete")
        if not (isinstance(inner, spaces.Dict) and {OBSERVATION_KEY, MASK_KEY} <= set(inner.spaces)):
            raise ValueError(
                f"the agents' observation space is {inner}: expected a Dict with "
                f"'{OBSERVATION_KEY}' and '{MASK_KEY}' (PettingZoo's action-mask convention)"
            )
        self._extra_keys = [k for k in inner.spaces if k not in (OBSERVATION_KEY, MASK_KEY)]
        if agent_key and AGENT_KEY in self._extra_keys:
            raise ValueError(f"the observation already has '{AGENT_KEY}': pass agent_key=False")
        obs_spaces = {"obs": inner[OBSERVATION_KEY], MASK_KEY: spaces.MultiBinary(int(action_space.n))}
        obs_spaces.update({k: inner[k] for k in self._extra_keys})
        if agent_key:
            obs_spaces[AGENT_KEY] = spaces.Discrete(len(self.possible_agents))
        self.agent_key = agent_key
        self.observation_space = spaces.Dict(obs_spaces)
        self.action_space = spaces.Discrete(int(action_space.n))
        self.metadata = dict(getattr(aec_env, "metadata", {}))
        self.render_mode = getattr(aec_env, "render_mode", None)
        self._index = {agent: i for i, agent in enumerate(self.possible_agents)}
        self._mask: np.ndarray | None = None

    @property
    def agent(self) -> str:
        """The agent whose turn it is."""
        return self.aec_env.agent_selection

    def reset(self, *, seed: int | None = None, options: dict | None = None) -> tuple[dict, dict]:
        super().reset(seed=seed)
        self.aec_env.reset(seed=seed, options=options)
        self._play_dead_steps()
        agent = self.agent
        return self._observe(agent), {**self.aec_env.infos[agent], AGENT_KEY: agent}

    def step(self, action: int) -> tuple[dict, float, bool, bool, dict]:
        if self._mask is None:
            raise gym.error.ResetNeeded("SerializedAECEnv.step() was called before reset()")
        aec, agent = self.aec_env, self.agent
        aec.step(int(action))
        reward = float(aec.rewards[agent])
        info = {**aec.infos[agent], AGENT_KEY: agent}
        terminated, truncated = bool(aec.terminations[agent]), bool(aec.truncations[agent])
        done = all(aec.terminations[a] or aec.truncations[a] for a in aec.agents)
        if done:  # the episode is over: the view of the agent selected next, then every dead step
            obs = self._observe(self.agent)
            self._play_dead_steps()
            return obs, reward, terminated, truncated and not terminated, info
        self._play_dead_steps()  # agents that ended early leave the stream
        return self._observe(self.agent), reward, False, False, info

    def action_masks(self) -> np.ndarray:
        """The acting agent's mask, shape (n_actions,), bool (sb3-contrib protocol)."""
        if self._mask is None:
            raise gym.error.ResetNeeded("SerializedAECEnv.action_masks() was called before reset()")
        return self._mask

    def render(self) -> Any:
        return self.aec_env.render()

    def close(self) -> None:
        self.aec_env.close()

    def _play_dead_steps(self) -> None:
        aec = self.aec_env
        while aec.agents and (aec.terminations[aec.agent_selection] or aec.truncations[aec.agent_selection]):
            aec.step(None)

    def _observe(self, agent: str) -> dict[str, Any]:
        inner = self.aec_env.observe(agent)
        mask = np.asarray(inner[MASK_KEY], dtype=np.int8)
        self._mask = mask.astype(bool)
        obs = {"obs": inner[OBSERVATION_KEY], MASK_KEY: mask}
        obs.update({k: inner[k] for k in self._extra_keys})
        if self.agent_key:
            obs[AGENT_KEY] = np.int64(self._index[agent])
        return obs


__all__ = ["SerializedAECEnv"]

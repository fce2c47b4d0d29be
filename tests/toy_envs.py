"""A tiny masked env for the sb3_sdqn tests (no UAVs: sb3_sdqn must work on any masked env).

Description
    States 0..3; state 0 is the reset state and is never reached again. Each state allows a
    different set of the 5 actions (``MASKS``), so the mask changes across states and the reset
    mask ``MASKS[0]`` is unlike every other: a stored next-state mask tells which state it came from.
Action and observation
    ``Discrete(5)``. ``Dict({"obs": Box(0, 1, (6,)), "action_mask": MultiBinary(5)}
    [+ "agent": Discrete(n_agents)])``; ``obs = [one-hot(state) (4), t / max_steps, agent / n_agents]``.
Rewards
    A valid action pays ``REWARDS[state, action]`` (0 or 1). An invalid action pays ``INVALID_REWARD``
    = 10 (the lure that makes an unmasked learner prefer it), leaves the state unchanged and is
    counted in ``invalid_count``. With ``step_reward=True`` every step pays its 1-based index t instead
    (known returns for the multi-agent buffer tests), the state still moving as above.
Episode end
    Valid action 4 ("exit", allowed in states 2 and 3) terminates when ``terminate=True``;
    ``TimeLimit(max_steps)`` truncates.
Info (known numbers for the callback tests; t = 1-based step index in the episode)
    ``step_index = t``, ``rate_kbps = 100·t``, ``even = (t % 2 == 0)``, ``sizes = [t, 2t]``,
    ``invalid`` (bool).
Agents
    With ``n_agents >= 1``, agents act in turns: ``agent = (t − 1) mod n_agents`` for the t-th step.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.wrappers import TimeLimit

MASKS = np.array(
    [
        [1, 1, 0, 0, 0],  # state 0 (reset only)
        [0, 0, 1, 1, 0],  # state 1
        [0, 1, 0, 0, 1],  # state 2
        [1, 0, 1, 0, 1],  # state 3
    ],
    dtype=np.int8,
)
REWARDS = np.array(
    [
        [1, 0, 0, 0, 0],
        [0, 0, 0, 1, 0],
        [0, 1, 0, 0, 0],
        [0, 0, 1, 0, 0],
    ],
    dtype=np.float32,
)
INVALID_REWARD = 10.0
N_ACTIONS = MASKS.shape[1]
N_STATES = MASKS.shape[0]
OBS_DIM = N_STATES + 2


class ToyMaskedEnv(gym.Env):
    """See the module docstring."""

    metadata = {"render_modes": []}  # noqa: RUF012

    def __init__(
        self,
        max_steps: int = 6,
        terminate: bool = True,
        n_agents: int = 0,
        mask_in_obs: bool = True,
        step_reward: bool = False,
    ):
        self.max_steps, self.terminate, self.n_agents = max_steps, terminate, n_agents
        self.step_reward = step_reward
        self.mask_in_obs = mask_in_obs
        obs_spaces: dict[str, spaces.Space] = {"obs": spaces.Box(0.0, 1.0, (OBS_DIM,), np.float32)}
        if mask_in_obs:
            obs_spaces["action_mask"] = spaces.MultiBinary(N_ACTIONS)
        if n_agents >= 1:
            obs_spaces["agent"] = spaces.Discrete(n_agents)
        self.observation_space = spaces.Dict(obs_spaces)
        self.action_space = spaces.Discrete(N_ACTIONS)
        self.invalid_count = 0
        self.state, self.t = 0, 0

    def _agent(self) -> int:
        return self.t % self.n_agents if self.n_agents >= 1 else 0

    def _obs(self) -> dict[str, np.ndarray]:
        x = np.zeros(OBS_DIM, np.float32)
        x[self.state] = 1.0
        x[N_STATES] = self.t / self.max_steps
        x[N_STATES + 1] = self._agent() / max(self.n_agents, 1)
        obs = {"obs": x}
        if self.mask_in_obs:
            obs["action_mask"] = MASKS[self.state].copy()
        if self.n_agents >= 1:
            obs["agent"] = self._agent()
        return obs

    def action_masks(self) -> np.ndarray:
        return MASKS[self.state].astype(bool)

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        self.state, self.t = 0, 0
        return self._obs(), {}

    def step(self, action):
        action = int(action)
        valid = bool(MASKS[self.state, action])
        terminated = False
        if valid:
            reward = float(REWARDS[self.state, action])
            terminated = self.terminate and action == 4
            self.state = 1 + (self.state + action) % 3
        else:
            reward = INVALID_REWARD
            self.invalid_count += 1
        self.t += 1
        t = self.t
        reward = float(t) if self.step_reward else reward
        info = {
            "step_index": t,
            "rate_kbps": 100.0 * t,
            "even": t % 2 == 0,
            "sizes": [t, 2 * t],
            "invalid": not valid,
        }
        return self._obs(), reward, terminated, False, info


def make_toy_env(
    max_steps: int = 6,
    terminate: bool = True,
    n_agents: int = 0,
    mask_in_obs: bool = True,
    step_reward: bool = False,
) -> gym.Env:
    """``ToyMaskedEnv`` wrapped in ``TimeLimit(max_steps)`` (the truncation)."""
    env = ToyMaskedEnv(max_steps, terminate, n_agents, mask_in_obs, step_reward)
    return TimeLimit(env, max_episode_steps=max_steps)


def invalid_count(vec_env) -> int:
    """Invalid actions executed so far, summed over the envs of a DummyVecEnv."""
    return sum(env.unwrapped.invalid_count for env in vec_env.envs)

"""Sanity check of the learner where DQN is known to learn: MaskedSharedDQN against SB3's DQN.

Two problems, neither of them the UAV simulator (``make sanity``; a benchmark, not part of ``make test``):

1. CartPole-v1 with rl-zoo3's tuned DQN hyperparameters (read from the installed rl-zoo3's
   ``hyperparams/dqn.yml``), 50,000 steps. SB3's DQN sees the plain env; MaskedSharedDQN sees it as
   ``Dict({"obs": Box, "action_mask": MultiBinary(2)})`` with every action valid, so both solve the same
   problem with the same network input. MaskedSharedDQN runs with ``loss="huber"`` (SB3 DQN's loss; the
   paper's is MSE). Each trained model plays 10 deterministic episodes; a seed's score is their mean
   return (500 is the cap). The two lists of seeds are compared with a Mann-Whitney U test: the
   question is whether the masked learner is the same algorithm where masks change nothing.
2. A masked gridworld where masking changes the optimum (:class:`MaskedGridWorld`): a wall that only the
   mask enforces stands between the start and the goal. Ignoring the mask, the best return is the
   straight path's; obeying it, a detour's. Both optima come from ``scipy.sparse.csgraph``; the check is
   that MaskedSharedDQN's greedy policy reaches the masked optimum and never picks a masked action.

Run: ``make sanity`` or ``.venv/bin/python benchmarks/sanity.py [--seeds N] [--steps N] [--out FILE]``.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import rl_zoo3
import torch as th
import yaml
from gymnasium import spaces
from scipy import sparse
from scipy.sparse.csgraph import shortest_path
from scipy.stats import mannwhitneyu
from stable_baselines3 import DQN

from sb3_sdqn import MaskedSharedDQN

CARTPOLE = "CartPole-v1"
EVAL_EPISODES = 10
MOVES = np.array([(-1, 0), (1, 0), (0, -1), (0, 1)])  # up, down, left, right (row, column)


# ---------------------------------------------------------------------- CartPole, masks that change nothing
class AllValidMask(gym.ObservationWrapper, gym.utils.RecordConstructorArgs):
    """``obs`` → ``{"obs": obs, "action_mask": all ones}``: the observation MaskedSharedDQN expects."""

    def __init__(self, env: gym.Env) -> None:
        gym.utils.RecordConstructorArgs.__init__(self)  # lets gymnasium rebuild the wrapper from its spec
        gym.ObservationWrapper.__init__(self, env)
        n_actions = int(env.action_space.n)
        self._mask = np.ones(n_actions, dtype=np.int8)
        self.observation_space = spaces.Dict(
            {"obs": env.observation_space, "action_mask": spaces.MultiBinary(n_actions)}
        )

    def observation(self, observation: np.ndarray) -> dict[str, np.ndarray]:
        return {"obs": observation, "action_mask": self._mask.copy()}

    def action_masks(self) -> np.ndarray:
        return self._mask.astype(bool)


def zoo_hyperparams(env_id: str = CARTPOLE) -> dict[str, Any]:
    """rl-zoo3's tuned DQN hyperparameters for ``env_id``, as SB3 keyword arguments (plus ``n_timesteps``).

    Why the restricted ``eval``: rl-zoo3 writes ``policy_kwargs`` as a Python expression string
    (``"dict(net_arch=[256, 256])"``) and evaluates it itself; only ``dict`` is in scope here.
    """
    path = Path(rl_zoo3.__file__).parent / "hyperparams" / "dqn.yml"
    params = dict(yaml.safe_load(path.read_text())[env_id])
    if isinstance(params.get("policy_kwargs"), str):
        params["policy_kwargs"] = eval(params["policy_kwargs"], {"__builtins__": {}}, {"dict": dict})
    params.pop("policy")
    return params


def mean_return(model: Any, env: gym.Env, episodes: int, seed: int) -> tuple[float, int]:
    """Mean undiscounted return of ``model``'s deterministic policy, and how many masked actions it chose."""
    returns, masked_picks = [], 0
    for episode in range(episodes):
        obs, _ = env.reset(seed=seed + episode)
        done, total = False, 0.0
        while not done:
            action, _ = model.predict(obs, deterministic=True)
            if isinstance(obs, dict) and not obs["action_mask"][int(action)]:
                masked_picks += 1
            obs, reward, terminated, truncated, _ = env.step(int(action))
            total += float(reward)
            done = terminated or truncated
        returns.append(total)
    return float(np.mean(returns)), masked_picks


def cartpole_seed(seed: int, steps: int | None) -> dict[str, float]:
    """Train SB3's DQN and MaskedSharedDQN on CartPole-v1 with one seed; their mean evaluation returns."""
    params = zoo_hyperparams()
    n_timesteps = int(params.pop("n_timesteps"))
    n_timesteps = n_timesteps if steps is None else steps
    row: dict[str, float] = {"seed": seed}
    for name, make in (
        ("sb3_dqn", lambda: DQN("MlpPolicy", gym.make(CARTPOLE), seed=seed, **params)),
        (
            "masked_shared_dqn",
            lambda: MaskedSharedDQN(
                "MaskedDQNPolicy", AllValidMask(gym.make(CARTPOLE)), seed=seed, loss="huber", **params
            ),
        ),
    ):
        start = time.perf_counter()
        model = make().learn(n_timesteps)
        env = model.get_env().envs[0]  # the same wrapping as in training, Monitor included
        row[name], _ = mean_return(model, env, EVAL_EPISODES, seed=10_000)
        row[f"{name}_s"] = time.perf_counter() - start
    return row


# ---------------------------------------------------------------------- a gridworld where masks matter
class MaskedGridWorld(gym.Env):
    """A grid with a wall that only the action mask enforces: masking changes the optimal return.

    Cells (row, column) of an ``n_rows`` × ``n_columns`` grid; start top-left, goal top-right; a wall
    down column ``n_columns // 2`` leaves a gap in the bottom row only. Actions: up, down, left, right.
    Moves off the grid are no-ops and masked; moves into the wall are masked but, if taken anyway,
    executed: an agent that ignores the mask walks straight through (its optimum is ``n_columns − 1``
    steps), one that obeys it detours through the gap. Reward −1 per step; the episode ends at the goal
    or is truncated after ``max_steps``. Observation: the one-hot cell as ``"obs"`` and the mask.
    """

    def __init__(self, n_rows: int = 4, n_columns: int = 5, max_steps: int = 40) -> None:
        for name, value, low in (
            ("n_rows", n_rows, 2),
            ("n_columns", n_columns, 3),
            ("max_steps", max_steps, 1),
        ):
            if not isinstance(value, int) or value < low:
                raise ValueError(f"{name}={value!r} is invalid: expected an int >= {low}")
        self.n_rows, self.n_columns, self.max_steps = n_rows, n_columns, max_steps
        self.start, self.goal = (0, 0), (0, n_columns - 1)
        self.wall = {(row, n_columns // 2) for row in range(n_rows - 1)}
        n_cells = n_rows * n_columns
        self.observation_space = spaces.Dict(
            {
                "obs": spaces.Box(0.0, 1.0, (n_cells,), np.float32),
                "action_mask": spaces.MultiBinary(len(MOVES)),
            }
        )
        self.action_space = spaces.Discrete(len(MOVES))
        self._cell, self._steps = self.start, 0

    def _inside(self, cell: tuple[int, int]) -> bool:
        return 0 <= cell[0] < self.n_rows and 0 <= cell[1] < self.n_columns

    def _index(self, cell: tuple[int, int]) -> int:
        """The cell's position in the one-hot observation and in the shortest-path graph."""
        return cell[0] * self.n_columns + cell[1]

    def _target(self, cell: tuple[int, int], action: int) -> tuple[int, int]:
        return (cell[0] + int(MOVES[action, 0]), cell[1] + int(MOVES[action, 1]))

    def mask_of(self, cell: tuple[int, int]) -> np.ndarray:
        """Valid actions in ``cell``: moves that stay on the grid and out of the wall, (4,) int8."""
        targets = [self._target(cell, a) for a in range(len(MOVES))]
        return np.array([self._inside(t) and t not in self.wall for t in targets], dtype=np.int8)

    def action_masks(self) -> np.ndarray:
        return self.mask_of(self._cell).astype(bool)

    def _observation(self) -> dict[str, np.ndarray]:
        one_hot = np.zeros(self.n_rows * self.n_columns, dtype=np.float32)
        one_hot[self._index(self._cell)] = 1.0
        return {"obs": one_hot, "action_mask": self.mask_of(self._cell)}

    def reset(self, *, seed: int | None = None, options: dict | None = None) -> tuple[dict, dict]:
        super().reset(seed=seed)
        self._cell, self._steps = self.start, 0
        return self._observation(), {}

    def step(self, action: int) -> tuple[dict, float, bool, bool, dict]:
        target = self._target(self._cell, int(action))
        if self._inside(target):  # a masked move into the wall is executed: only the mask forbids it
            self._cell = target
        self._steps += 1
        terminated = self._cell == self.goal
        return self._observation(), -1.0, terminated, self._steps >= self.max_steps, {}

    def optimal_return(self, masked: bool) -> float:
        """The best return from the start: −(shortest path length), over valid moves only if ``masked``."""
        n_cells = self.n_rows * self.n_columns
        rows, columns = [], []
        for row in range(self.n_rows):
            for column in range(self.n_columns):
                cell = (row, column)
                allowed = self.mask_of(cell) if masked else np.ones(len(MOVES), dtype=np.int8)
                for action in np.flatnonzero(allowed):
                    target = self._target(cell, int(action))
                    if self._inside(target):
                        rows.append(self._index(cell))
                        columns.append(self._index(target))
        graph = sparse.csr_matrix((np.ones(len(rows)), (rows, columns)), shape=(n_cells, n_cells))
        distances = shortest_path(graph, indices=self._index(self.start), unweighted=True)
        return -float(distances[self._index(self.goal)])


GRID_PARAMS: dict[str, Any] = {
    "learning_rate": 1e-3,
    "buffer_size": 10_000,
    "learning_starts": 500,
    "batch_size": 64,
    "gamma": 0.95,
    "train_freq": 1,
    "target_update_interval": 250,
    "exploration_fraction": 0.5,
    "exploration_final_eps": 0.05,
    "policy_kwargs": {"net_arch": [64]},
}
"""Chosen by hand once for this toy (no tuning): enough exploration to find the gap in 5,000 steps."""


def gridworld_seed(seed: int, steps: int = 5_000) -> dict[str, float]:
    """Train MaskedSharedDQN on :class:`MaskedGridWorld`; its greedy return, masked picks, and both optima."""
    env = MaskedGridWorld()
    model = MaskedSharedDQN("MaskedDQNPolicy", env, seed=seed, **GRID_PARAMS).learn(steps)
    achieved, masked_picks = mean_return(model, MaskedGridWorld(), episodes=1, seed=seed)
    return {
        "seed": seed,
        "return": achieved,
        "masked_picks": masked_picks,
        "masked_optimum": env.optimal_return(masked=True),
        "unmasked_optimum": env.optimal_return(masked=False),
    }


def write_json(path: Path | None, result: dict[str, Any]) -> None:
    """Write ``result`` to ``path`` (after every seed, so a stopped run keeps what it measured)."""
    if path is not None:
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(result, indent=1) + "\n")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=10, help="training seeds per learner (default 10)")
    parser.add_argument("--steps", type=int, default=None, help="CartPole steps (default: rl-zoo3's 50,000)")
    parser.add_argument("--grid-steps", type=int, default=5_000, help="gridworld steps (default 5,000)")
    parser.add_argument("--out", type=Path, default=None, help="also write the results as JSON here")
    args = parser.parse_args()
    for name, value in (("--seeds", args.seeds), ("--steps", args.steps), ("--grid-steps", args.grid_steps)):
        if value is not None and value < 1:
            parser.error(f"{name}={value} is invalid: expected an int >= 1")
    if args.out is not None and args.out.suffix != ".json":
        parser.error(f"--out={args.out} is invalid: expected a path ending in .json")
    th.set_num_threads(1)  # both learners alike: two threads on a busy 2-core machine are many times slower

    result: dict[str, Any] = {"cartpole": [], "gridworld": []}
    print(f"Masked gridworld, MaskedSharedDQN, {args.grid_steps} steps, {args.seeds} seeds")
    grid = result["gridworld"]
    for seed in range(args.seeds):
        grid.append(gridworld_seed(seed, args.grid_steps))
        write_json(args.out, result)
    optimum = grid[0]["masked_optimum"]
    found = sum(row["return"] == optimum and row["masked_picks"] == 0 for row in grid)
    print(
        f"  optimum with the mask {optimum:.0f}, without it {grid[0]['unmasked_optimum']:.0f}; "
        f"greedy returns {[row['return'] for row in grid]}; "
        f"masked picks {sum(row['masked_picks'] for row in grid)}; "
        f"{found} of {args.seeds} seeds found the masked optimum",
        flush=True,
    )

    print(f"CartPole-v1, rl-zoo3's DQN hyperparameters, {args.seeds} seeds; {EVAL_EPISODES} episodes each")
    cartpole = result["cartpole"]
    for seed in range(args.seeds):
        row = cartpole_seed(seed, args.steps)
        cartpole.append(row)
        write_json(args.out, result)
        print(
            f"  seed {seed}: SB3 DQN {row['sb3_dqn']:6.1f} ({row['sb3_dqn_s']:.0f} s)   "
            f"MaskedSharedDQN {row['masked_shared_dqn']:6.1f} ({row['masked_shared_dqn_s']:.0f} s)",
            flush=True,
        )
    sb3 = [row["sb3_dqn"] for row in cartpole]
    masked = [row["masked_shared_dqn"] for row in cartpole]
    result["mann_whitney_p"] = float(mannwhitneyu(sb3, masked).pvalue) if args.seeds > 1 else float("nan")
    write_json(args.out, result)
    print(
        f"  median SB3 DQN {np.median(sb3):.1f}, MaskedSharedDQN {np.median(masked):.1f}; seeds at 500: "
        f"{sum(r == 500 for r in sb3)} and {sum(r == 500 for r in masked)}; "
        f"Mann-Whitney U p = {result['mann_whitney_p']:.2f}"
    )


if __name__ == "__main__":
    main()

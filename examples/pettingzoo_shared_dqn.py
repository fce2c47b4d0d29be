"""Train ONE shared, masked DQN for every UAV through the PettingZoo AEC env of UAVNoma-v0.

The route (README "Multi-agent API (PettingZoo)", docs/MODEL.md §10.7)::

    envs.uav_noma.aec_env(...)              PettingZoo AECEnv, agents uav_0..uav_{U-1}, masks in observe()
      -> sb3_sdqn.multiagent.SerializedAECEnv   one Gymnasium env, one step per agent turn
      -> sb3_sdqn.MaskedSharedDQN               one network and one replay buffer for all agents

then plays a few evaluation episodes (deterministic, seeds 10000, 10001, ... as in MODEL.md §12) through
the same PettingZoo route with the trained network, the untrained network, and the scripted ``random``
and ``greedy`` references, and prints each one's mean episode throughput (Mb).

    nice -n 10 python examples/pettingzoo_shared_dqn.py                 # 21 600 turns (40 episodes), ~1.5 min
    nice -n 10 python examples/pettingzoo_shared_dqn.py --preset paper  # the paper's SDQN network

``--preset plus`` (default) uses SDQN+ v1's ingredients (zoo_configs/sdqn_plus_v1.yml, MODEL.md §14): the
adapter's ``agent_key=True`` tells the own-turn replay buffer whose turn it is; ``--preset paper``
uses zoo_configs/sdqn.yml's network and loss. Both shorten the warm-up and the ε schedule to the budget.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from envs.uav_noma import aec_env
from envs.uav_noma.policies import GreedyPolicy, RandomPolicy
from sb3_sdqn import MaskedSharedDQN
from sb3_sdqn.multiagent import SerializedAECEnv

PLUS_ENV = {  # zoo_configs/sdqn_plus_v1.yml env_kwargs, less observe_agent_index (the adapter adds "agent")
    "observe_user_offsets": True,
    "user_offset_scale_m": 50.0,
    "observe_cluster_size": True,
    "observe_time_to_go": True,
    "reward_shaping": "action_mean",
    "shaping_gamma": 0.98,
}
PLUS_MODEL = {
    "policy_kwargs": {
        "net_arch": [128, 128],
        "action_blocks": [[7, 1], [7, 3], [7, 9], [7, 9], [7, 9]],
        "branching": True,
        "dueling": True,
    },
    "bootstrap": "own_turn",
    "double_q": True,
    "loss": "huber",
    "learning_rate": 5e-4,
    "gamma": 0.98,
}
PAPER_MODEL = {"policy_kwargs": {"net_arch": [70]}, "loss": "mse", "learning_rate": 1e-3, "gamma": 0.99}
EVAL_SEED = 10_000  # the first evaluation seed of MODEL.md §12


def make_env(preset: str, seed: int | None = None) -> SerializedAECEnv:
    """The PettingZoo AEC env of UAVNoma-v0, serialized for a shared policy."""
    plus = preset == "plus"
    return SerializedAECEnv(aec_env(**(PLUS_ENV if plus else {})), agent_key=plus)


def episode_throughput(env: SerializedAECEnv, act, seed: int) -> float:
    """Play one episode with ``act(obs) -> action``; the delivered data, Mb."""
    obs, _ = env.reset(seed=seed)
    done = False
    while not done:
        obs, _, terminated, truncated, info = env.step(act(obs))
        done = terminated or truncated
    return float(info["throughput_mb"])


def evaluate(preset: str, model: MaskedSharedDQN, episodes: int) -> dict[str, float]:
    """Mean episode throughput (Mb) of each policy on the same evaluation seeds."""
    results = {}
    for name in ("network", "random", "greedy"):
        env = make_env(preset)
        if name == "network":

            def act(obs):
                return int(model.predict(obs, deterministic=True)[0])
        else:
            policy = (RandomPolicy if name == "random" else GreedyPolicy)(env.aec_env.unwrapped, seed=0)

            def act(obs, policy=policy):
                return int(policy.predict(obs)[0])

        results[name] = float(np.mean([episode_throughput(env, act, EVAL_SEED + i) for i in range(episodes)]))
    return results


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--preset", choices=("plus", "paper"), default="plus")
    parser.add_argument("--turns", type=int, default=21_600, help="training turns (540 per episode)")
    parser.add_argument("--learning-starts", type=int, default=1_000)
    parser.add_argument("--eval-episodes", type=int, default=5)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)

    env = make_env(args.preset)
    model = MaskedSharedDQN(
        "MaskedDQNPolicy",
        env,
        buffer_size=10_000,
        batch_size=128,
        learning_starts=args.learning_starts,
        target_update_interval=1_000,
        exploration_initial_eps=0.9,
        exploration_final_eps=0.0,
        exploration_fraction=0.8,
        seed=args.seed,
        **(PLUS_MODEL if args.preset == "plus" else PAPER_MODEL),
    )
    untrained = evaluate(args.preset, model, args.eval_episodes)["network"]
    start = time.perf_counter()
    model.learn(args.turns)
    seconds = time.perf_counter() - start
    results = evaluate(args.preset, model, args.eval_episodes)
    print(f"preset {args.preset}: trained {args.turns} turns in {seconds:.0f} s (seed {args.seed})")
    print(f"mean episode throughput over {args.eval_episodes} evaluation episodes (seeds {EVAL_SEED}..):")
    rows = {"shared DQN, trained": results["network"], "shared DQN, untrained": untrained}
    rows.update({"random": results["random"], "greedy": results["greedy"]})
    for name, mb in rows.items():
        print(f"  {name:<22} {mb:7.2f} Mb  ({mb / results['greedy']:.0%} of greedy)")


if __name__ == "__main__":
    main()

"""Save one rendered frame of UAVNoma-v0 (the README picture): ``python -m experiments.frame``."""

from __future__ import annotations

import argparse
from pathlib import Path

import gymnasium as gym
import matplotlib.image
import numpy as np

import envs  # noqa: F401  (registers UAVNoma-v0)
from envs.uav_noma.policies import RandomPolicy


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--out", type=Path, default=Path("docs/frame.png"))
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--t", type=float, default=90.0, help="time of the frame (s)")
    args = parser.parse_args()
    env = gym.make("UAVNoma-v0", render_mode="rgb_array")
    obs, _ = env.reset(seed=args.seed)
    policy = RandomPolicy(env, seed=args.seed)
    while env.unwrapped.sim.t_s < args.t:
        action, _ = policy.predict(obs)
        obs, *_ = env.step(int(action))
    frame = env.render()
    args.out.parent.mkdir(parents=True, exist_ok=True)
    matplotlib.image.imsave(args.out, np.asarray(frame))
    print(f"wrote {args.out} ({frame.shape[1]}x{frame.shape[0]} px, t = {env.unwrapped.sim.t_s:.0f} s)")


if __name__ == "__main__":
    main()

"""Where the greedy reference's throughput comes from: moving, or choosing power gears?

The greedy reference (DESIGN §10) scores every valid action one step ahead on the mean channel. This
diagnostic restricts it to (a) hovering with the best gear, (b) the best move with a fixed middle gear,
and compares both with the full greedy on the fixed evaluation episodes (DESIGN §12). It measures how
much of a policy's throughput needs the UAV to follow its users, which the abstracted state of eq. 22
(own position, other UAVs, sorted CSI) does not locate.

Run: ``python -m experiments.ablation [--docs docs]`` → ``<docs>/figures/greedy_ablation.csv``.
"""

from __future__ import annotations

import argparse
import csv
import types
from pathlib import Path
from typing import Any

import numpy as np

from envs.uav_noma.actions import HOVER
from envs.uav_noma.policies import GreedyPolicy
from envs.uav_noma.reward import candidate_rates_bps
from experiments import stats
from experiments.evaluation import EVAL_SEEDS, evaluate


class RestrictedGreedy(GreedyPolicy):
    """The greedy reference over a subset of the valid actions.

    :param moves: ``"all"`` or ``"hover"`` (only the hover move).
    :param gears: ``"all"`` or ``"middle"`` (only the cluster size's middle gear).
    """

    def __init__(self, env: Any, seed: int | None = None, moves: str = "all", gears: str = "all") -> None:
        super().__init__(env, seed)
        self.moves, self.gears = moves, gears

    def _act(self, sim: Any) -> int:
        cfg, table, u = sim.cfg, sim.table, sim.acting_uav
        valid = sim.valid_actions()
        keep = np.ones(valid.size, dtype=bool)
        if self.moves == "hover":
            keep &= table.move[valid] == HOVER
        n = int(sim.cluster_sizes[u])
        if self.gears == "middle" and table.n_gears[n] > 0:
            keep &= table.gear[valid] == table.n_gears[n] // 2
        valid = valid[keep] if keep.any() else valid
        rates = candidate_rates_bps(
            cfg, table, sim.links(mean_channel=True), u, valid, sim.lower_m, sim.upper_m
        )
        meets = np.all(rates >= cfg.qos_rate_bps, axis=1)
        score = rates.sum(axis=1) / 2.0 ** ((~meets) & meets.any())
        return int(valid[np.argmax(score)])


VARIANTS = {
    "greedy (moves and gears)": {"moves": "all", "gears": "all"},
    "hover, best gear": {"moves": "hover", "gears": "all"},
    "best move, middle gear": {"moves": "all", "gears": "middle"},
    "hover, middle gear": {"moves": "hover", "gears": "middle"},
}


def run(n_episodes: int = len(EVAL_SEEDS)) -> list[dict[str, Any]]:
    """Evaluate every variant on the first ``n_episodes`` evaluation seeds; one row per variant."""
    rows = []
    for label, restriction in VARIANTS.items():

        def build(envs: list, r: dict = restriction) -> RestrictedGreedy:
            return RestrictedGreedy(types.SimpleNamespace(envs=envs), 0, **r)

        est = stats.mean_ci(evaluate(build, {}, n_episodes=n_episodes).throughput_mb)
        rows.append({"policy": label, "mean_mb": est.value, "ci_low_mb": est.low, "ci_high_mb": est.high})
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--docs", type=Path, default=Path("docs"))
    parser.add_argument("--episodes", type=int, default=len(EVAL_SEEDS))
    args = parser.parse_args()
    rows = run(args.episodes)
    out = args.docs / "figures" / "greedy_ablation.csv"
    out.parent.mkdir(parents=True, exist_ok=True)
    with open(out, "w", newline="") as file:
        writer = csv.DictWriter(file, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    for row in rows:
        print(
            f"{row['policy']:28s} {row['mean_mb']:7.2f} Mb  [{row['ci_low_mb']:.2f}, {row['ci_high_mb']:.2f}]"
        )
    print(f"wrote {out}")


if __name__ == "__main__":
    main()

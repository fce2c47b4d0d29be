"""Scripted reference policies (MODEL.md §10) with SB3's ``predict`` signature.

They read the simulator through the env's read-only :class:`~envs.uav_noma.env.SimulatorView`
(``env.unwrapped.sim``), so they work with ``evaluate_policy`` on a gym env or a ``DummyVecEnv``
(anything with an ``envs`` list). They act on the TRUE valid actions, also when masking is off.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from envs.uav_noma.actions import apply_move, power_gears
from envs.uav_noma.reward import candidate_rates_bps


class ScriptedPolicy:
    """Base class: one decision per acting UAV, batched over the envs of a VecEnv.

    :param env: a ``UAVNomaEnv`` (possibly wrapped) or a VecEnv with an ``envs`` attribute.
    :param seed: seed of the policy's own random generator.
    """

    def __init__(self, env: Any, seed: int | None = None) -> None:
        self._envs = list(env.envs) if hasattr(env, "envs") else [env]
        self.rng = np.random.default_rng(seed)

    def predict(
        self,
        observation: dict[str, np.ndarray],
        state: Any = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = False,
    ) -> tuple[np.ndarray, Any]:
        """Return (actions, state) like ``BaseAlgorithm.predict``; batched iff the observation is."""
        batched = np.ndim(observation["action_mask"]) == 2
        actions = np.array([self._act(env.unwrapped.sim) for env in self._envs])
        return (actions if batched else actions[0]), state

    def _act(self, sim: Any) -> int:
        raise NotImplementedError


class RandomPolicy(ScriptedPolicy):
    """Uniform over the acting UAV's valid actions."""

    def _act(self, sim: Any) -> int:
        return int(self.rng.choice(sim.valid_actions()))


class CircularPolicy(ScriptedPolicy):
    """Fly a circle of ``radius_m`` round the cluster centroid at ``altitude_m``, middle power gear.

    The target point advances at the UAV's own speed (ω = step/radius per Δt); UAV u starts at angle
    2πu/U. Each turn the UAV takes the valid move that brings it closest to the target point.
    """

    def __init__(self, env: Any, seed: int | None = None, radius_m: float = 100.0, altitude_m: float = 100.0):
        super().__init__(env, seed)
        self.radius_m, self.altitude_m = radius_m, altitude_m

    def _act(self, sim: Any) -> int:
        cfg, table, u = sim.cfg, sim.table, sim.acting_uav
        mine = sim.serving == u
        centre = sim.user_xy_m[mine].mean(axis=0) if mine.any() else sim.uav_xyz_m[u, :2]
        omega = cfg.uav_step_m / cfg.step_s / self.radius_m  # rad/s
        angle = 2 * np.pi * u / cfg.n_uavs + omega * sim.t_s
        target = np.r_[centre + self.radius_m * np.array([np.cos(angle), np.sin(angle)]), self.altitude_m]
        valid = sim.valid_actions()
        n = int(sim.cluster_sizes[u])
        gears = len(power_gears(n, cfg.power_levels, cfg.split_ratios))
        middle = gears // 2
        moves = np.unique(table.move[valid])
        landed = apply_move(np.broadcast_to(sim.uav_xyz_m[u], (len(moves), 3)), moves, cfg.uav_step_m,
                            sim.lower_m, sim.upper_m)  # fmt: skip
        best = moves[np.argmin(np.linalg.norm(landed - target, axis=1))]
        candidates = valid[table.move[valid] == best]
        if gears:  # prefer the middle gear of this cluster size when it is valid
            preferred = candidates[(candidates - table.offsets[n]) % gears == middle]
            candidates = preferred if len(preferred) else candidates
        return int(candidates[0])


class GreedyPolicy(ScriptedPolicy):
    """One-step look-ahead over the valid actions on the mean channel (the model-based reference).

    Scores every candidate by the reward rule of §8, R(t)/2^λ, with |H|² = 1, in one batched call.
    """

    def _act(self, sim: Any) -> int:
        cfg, u = sim.cfg, sim.acting_uav
        valid = sim.valid_actions()
        rates = candidate_rates_bps(
            cfg, sim.table, sim.links(mean_channel=True), u, valid, sim.lower_m, sim.upper_m
        )
        meets = np.all(rates >= cfg.qos_rate_bps, axis=1)  # [n]
        penalty = (~meets) & meets.any()
        score = rates.sum(axis=1) / 2.0**penalty
        return int(valid[np.argmax(score)])


SCRIPTED_POLICIES: dict[str, type[ScriptedPolicy]] = {
    "random": RandomPolicy,
    "circular": CircularPolicy,
    "greedy": GreedyPolicy,
}

__all__ = ["SCRIPTED_POLICIES", "CircularPolicy", "GreedyPolicy", "RandomPolicy", "ScriptedPolicy"]

"""The greedy ablation diagnostic: restricted greedy policies only take the allowed actions."""

import types

import gymnasium as gym
import numpy as np

import envs  # noqa: F401  (registers UAVNoma-v0)
from envs.uav_noma.actions import HOVER
from experiments.ablation import VARIANTS, RestrictedGreedy, run


def test_restricted_greedy_keeps_to_its_actions():
    env = gym.make("UAVNoma-v0", duration_s=4.0)
    obs, _ = env.reset(seed=0)
    sim, table = env.unwrapped.sim, env.unwrapped.table
    hover = RestrictedGreedy(types.SimpleNamespace(envs=[env]), moves="hover", gears="middle")
    for _ in range(12):
        a = int(hover.predict(obs)[0])
        n = int(sim.cluster_sizes[sim.acting_uav])
        assert a in sim.valid_actions() and table.move[a] == HOVER
        if table.n_gears[n]:
            assert table.gear[a] == table.n_gears[n] // 2
        obs, *_ = env.step(a)


def test_run_reports_every_variant_with_a_ci():
    rows = run(n_episodes=2)
    assert [r["policy"] for r in rows] == list(VARIANTS)
    for r in rows:
        assert np.isfinite([r["mean_mb"], r["ci_low_mb"], r["ci_high_mb"]]).all()
        assert r["ci_low_mb"] <= r["mean_mb"] <= r["ci_high_mb"]

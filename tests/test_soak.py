"""The soak (benchmarks/soak.py) at 10⁴ turns, and proof that its invariant checks can fail.

``make soak`` runs the same code at 10⁶ turns.
"""

from __future__ import annotations

import re

import numpy as np
import pytest
from benchmark_scripts import load_benchmark

from envs.uav_noma.config import ScenarioConfig
from envs.uav_noma.env import SimulatorView, UAVNomaEnv

soak = load_benchmark("soak")
SMALL = {"duration_s": 4.0, "n_uavs": 2, "n_users": 3}  # 8 turns an episode


def test_soak_of_ten_thousand_turns_holds_every_invariant():
    counts = soak.run(10_000, turns_per_config=500, seed_value=0)
    assert counts.turns == 10_000
    assert counts.configs == 20  # 10⁴ / 500 generated configs
    assert counts.episodes >= counts.configs  # ≥ one episode each, more when episodes are short
    state_checks = counts.turns + counts.configs  # after every step and after each first reset
    for name in soak.INVARIANTS:
        expected = counts.turns if name == "rates_finite_nonnegative" else state_checks
        assert counts.checks[name] == expected, name
    assert counts.n_checks == 7 * state_checks + counts.turns == 80_140
    summary = f"soak: 10000 turns, 20 configs, {counts.episodes} episodes, 80140 checks, 0 failures"
    assert counts.summary() == summary


def test_generated_configs_are_valid_and_varied():
    configs = []

    @soak.given(soak.scenario_configs())
    @soak.settings(max_examples=60, deadline=None, database=None)
    def collect(config):
        configs.append(ScenarioConfig(**config))  # raises if a drawn config were invalid

    collect()
    assert len(configs) == 60
    for field in ("access", "channel", "flight_dims", "action_masking", "equal_clusters", "fading"):
        assert len({getattr(c, field) for c in configs}) == 2, field
    assert {c.n_uavs for c in configs} >= {1, 4}
    assert any(c.recluster_interval_s is None for c in configs)


# Faults injected through the env's public surface (``sim`` properties, ``step``), so the checks are
# shown to fire without depending on the env's internals.
def _shifted(name, change):
    real = getattr(SimulatorView, name)
    return property(lambda self: change(self, real.fget(self)))


@pytest.mark.parametrize(
    ("name", "change", "invariant", "turn"),
    [
        ("uav_xyz_m", lambda sim, xyz: xyz + np.array([0.0, 0.0, 1e3]), "uav_in_box", 0),
        ("user_xy_m", lambda sim, xy: xy - 1e4, "user_in_area", 0),
        ("serving", lambda sim, serving: serving + sim.cfg.n_uavs, "one_cluster_per_user", 0),
        ("level_fraction", lambda sim, level: level * 2.0, "power_le_pmax", 0),
    ],
)
def test_a_broken_state_is_caught(monkeypatch, name, change, invariant, turn):
    monkeypatch.setattr(SimulatorView, name, _shifted(name, change))
    with pytest.raises(soak.InvariantError, match=rf"invariant {invariant} failed at turn {turn}"):
        soak.soak_config(SMALL, 0, 10, soak.Counts())


def test_an_oversized_cluster_is_caught(monkeypatch):
    """Everyone on UAV 0 (serving and sizes consistent), capacity υ = 1: only the capacity check fires."""
    monkeypatch.setattr(SimulatorView, "serving", _shifted("serving", lambda sim, s: np.zeros_like(s)))
    sizes = _shifted(
        "cluster_sizes", lambda sim, sizes: np.bincount([0] * sim.cfg.n_users, minlength=len(sizes))
    )
    monkeypatch.setattr(SimulatorView, "cluster_sizes", sizes)
    config = {**SMALL, "n_users": 2, "max_users_per_uav": 1}
    with pytest.raises(
        soak.InvariantError, match=r"invariant cluster_size_le_capacity failed at turn 0: sizes=\[2, 0\]"
    ):
        soak.soak_config(config, 0, 10, soak.Counts())


def test_no_valid_action_is_caught(monkeypatch):
    monkeypatch.setattr(SimulatorView, "valid_actions", lambda self: np.array([], dtype=np.int64))
    with pytest.raises(soak.InvariantError, match=r"invariant valid_action_exists failed at turn 0"):
        soak.soak_config(SMALL, 0, 10, soak.Counts())


def test_a_negative_rate_is_caught(monkeypatch):
    real = UAVNomaEnv.step

    def step(self, action):
        obs, reward, terminated, truncated, info = real(self, action)
        info["user_rates_kbps"] = info["user_rates_kbps"] - 1e6
        info["sum_rate_kbps"] = float(info["user_rates_kbps"].sum())
        return obs, reward, terminated, truncated, info

    monkeypatch.setattr(UAVNomaEnv, "step", step)
    with pytest.raises(soak.InvariantError, match=r"invariant rates_finite_nonnegative failed at turn 1"):
        soak.soak_config(SMALL, 0, 10, soak.Counts())


def test_cli_prints_the_counts(capsys):
    assert soak.main(["--turns", "300", "--turns-per-config", "100", "--seed", "3"]) == 0
    captured = capsys.readouterr()
    out = captured.out
    assert out.startswith("soak: 300 turns, 3 configs, ")
    assert ", 0 failures\n" in out and "power_le_pmax 303" in out
    # the progress bar goes to stderr only: turns done of all, elapsed<ETA, from 0 to 300
    assert "it/s" not in out and "turn/s" not in out
    updates = re.findall(r"soak: +\d+%\|.*?\| (\d+)/(\d+) \[[\d:]+<[\d:?]+", captured.err)
    done = [int(n) for n, _ in updates]
    assert done[0] == 0 and done[-1] == 300 and done == sorted(done)
    assert {int(total) for _, total in updates} == {300}


def test_no_progress_leaves_stderr_empty(capsys):
    assert soak.main(["--turns", "20", "--turns-per-config", "20", "--no-progress"]) == 0
    captured = capsys.readouterr()
    assert captured.err == "" and captured.out.startswith("soak: 20 turns, 1 configs, ")

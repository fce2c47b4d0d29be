"""The sanity benchmark's problems (benchmarks/sanity.py): hand-computed optima, masks, and one short run.

``make sanity`` runs the full comparison (10 seeds of CartPole-v1 per learner, 10 of the gridworld).
"""

from __future__ import annotations

import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import rl_zoo3
import yaml
from benchmark_scripts import load_benchmark
from gymnasium.utils.env_checker import check_env

sanity = load_benchmark("sanity")


def test_gridworld_optima_by_hand():
    env = sanity.MaskedGridWorld()  # 4 × 5, wall in column 2 on rows 0–2, gap in row 3
    # Masked: down 3 to the gap row, right 4, up 3. Unmasked: straight right along row 0.
    assert env.optimal_return(masked=True) == -10.0
    assert env.optimal_return(masked=False) == -4.0
    small = sanity.MaskedGridWorld(n_rows=2, n_columns=3)  # wall at (0, 1): down, right, right, up
    assert small.optimal_return(masked=True) == -4.0
    assert small.optimal_return(masked=False) == -2.0


def test_gridworld_masks_walls_and_edges_but_executes_a_masked_move():
    env = sanity.MaskedGridWorld()
    obs, _ = env.reset(seed=0)
    np.testing.assert_array_equal(obs["action_mask"], [0, 1, 0, 1])  # up, down, left, right at (0, 0)
    obs, reward, terminated, truncated, _ = env.step(3)  # right, to (0, 1)
    np.testing.assert_array_equal(obs["action_mask"], [0, 1, 1, 0])  # right leads into the wall
    assert (reward, terminated, truncated) == (-1.0, False, False)
    obs, *_ = env.step(3)  # masked, executed anyway: the agent stands in the wall at (0, 2)
    assert obs["obs"][2] == 1.0 and obs["obs"].sum() == 1.0
    obs, _, terminated, *_ = env.step(3)
    obs, _, terminated, *_ = env.step(3)  # (0, 4): the goal, 4 steps through the wall
    assert terminated
    np.testing.assert_array_equal(env.action_masks(), obs["action_mask"].astype(bool))


def test_gridworld_truncates_after_max_steps():
    env = sanity.MaskedGridWorld(max_steps=2)
    env.reset(seed=0)
    assert env.step(1)[3] is False
    assert env.step(1)[3] is True


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"n_rows": 1}, "n_rows=1 is invalid: expected an int >= 2"),
        ({"n_columns": 2.5}, "n_columns=2.5 is invalid: expected an int >= 3"),
        ({"max_steps": 0}, "max_steps=0 is invalid: expected an int >= 1"),
    ],
)
def test_gridworld_rejects_bad_sizes(kwargs, message):
    with pytest.raises(ValueError, match=message):
        sanity.MaskedGridWorld(**kwargs)


def test_both_problems_pass_gymnasiums_env_checker():
    check_env(sanity.MaskedGridWorld(), skip_render_check=True)
    wrapped = sanity.AllValidMask(gym.make("CartPole-v1"))
    obs, _ = wrapped.reset(seed=0)
    assert wrapped.observation_space.contains(obs)
    np.testing.assert_array_equal(obs["action_mask"], [1, 1])
    check_env(wrapped, skip_render_check=True)  # warns only of CartPole's infinite bounds


def test_cartpole_hyperparameters_are_rl_zoo3s():
    expected = yaml.safe_load((Path(rl_zoo3.__file__).parent / "hyperparams" / "dqn.yml").read_text())
    params = sanity.zoo_hyperparams()
    assert params["policy_kwargs"] == {"net_arch": [256, 256]}  # parsed from rl-zoo3's string
    for key in ("learning_rate", "train_freq", "gradient_steps", "target_update_interval", "n_timesteps"):
        assert params[key] == expected["CartPole-v1"][key]
    assert "policy" not in params


def test_masked_shared_dqn_finds_the_masked_optimum():
    """3,000 steps (~6 s): the greedy policy detours through the gap and never picks a masked action."""
    row = sanity.gridworld_seed(seed=0, steps=3_000)
    assert row["return"] == row["masked_optimum"] == -10.0
    assert row["masked_picks"] == 0


def test_cli_rejects_bad_counts_before_training(monkeypatch, capsys, tmp_path):
    out = tmp_path / "sanity.json"
    monkeypatch.setattr(sys, "argv", ["sanity.py", "--seeds", "0", "--out", str(out)])
    with pytest.raises(SystemExit):
        sanity.main()
    assert "--seeds=0 is invalid: expected an int >= 1" in capsys.readouterr().err
    assert not out.exists()

"""The greedy ablation diagnostic: restricted greedy policies only take the allowed actions."""

import csv
import types
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import envs  # noqa: F401  (registers UAVNoma-v0)
from envs.uav_noma.actions import HOVER
from experiments import ablation
from experiments.ablation import VARIANTS, RestrictedGreedy, reward_signal_to_noise, run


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


def test_reward_signal_to_noise_rows():
    rows = reward_signal_to_noise(n_episodes=1, every=60, n_draws=20)
    assert 1 <= len(rows) <= 540 // 60  # turns 0, 60, ... of UAVs that serve users
    for r in rows:
        assert r["signal_bps"] >= 0  # best move minus the median move
        assert r["noise_bps"] > 0  # Rayleigh fading always moves the sum rate
        assert r["ratio"] == r["signal_bps"] / r["noise_bps"]


def test_report_reads_the_signal_to_noise_rows(tmp_path: Path):
    from experiments.report import _snr_lines

    assert _snr_lines(tmp_path) == ([], None)  # not measured yet: the report says nothing
    (tmp_path / "figures").mkdir()
    with open(tmp_path / "figures" / "reward_snr.csv", "w", newline="") as file:
        writer = csv.DictWriter(file, fieldnames=["signal_bps", "noise_bps", "ratio"])
        writer.writeheader()
        writer.writerows({"signal_bps": s, "noise_bps": 100.0, "ratio": s / 100} for s in (1.0, 2.0, 3.0))
    lines, finding = _snr_lines(tmp_path)
    assert "ratio of 0.020" in finding  # the median of 0.01, 0.02, 0.03
    assert "2·(1.96/ratio)² ≈ 19,208 turns" in lines[0]  # 2·98²


def test_true_rewards_are_what_the_env_pays_on_the_mean_channel():
    from experiments.ablation import true_rewards

    env = gym.make("UAVNoma-v0", fading=False, duration_s=5.0)
    env.reset(seed=3)
    sim, rng = env.unwrapped.sim, np.random.default_rng(0)
    for _ in range(9):
        valid = sim.valid_actions()
        expected = true_rewards(sim, valid)
        i = int(rng.integers(valid.size))
        _, paid, *_ = env.step(int(valid[i]))
        assert paid == pytest.approx(expected[i], rel=1e-9)


def test_q_ranking_rows_of_an_untrained_network():
    from experiments.ablation import q_ranking
    from sb3_sdqn.dqn import MaskedSharedDQN

    kwargs = {"fading": False, "duration_s": 10.0}
    model = MaskedSharedDQN("MaskedDQNPolicy", gym.make("UAVNoma-v0", **kwargs), seed=0, device="cpu")
    rows = q_ranking(model, kwargs, n_episodes=1, every=3)
    assert rows and len(rows) <= 10 * 3 // 3
    for r in rows:
        assert -1 <= r["spearman"] <= 1 or np.isnan(r["spearman"])  # NaN: all rewards equal
        assert r["regret_of_gap"] >= 0 and r["reward_std"] >= 0
        assert 0 <= r["q_centred_rmse"] <= r["q_rmse"] + 1e-12  # centring removes the common offset


def test_regression_ceiling_data_targets_and_both_encoders_are_consistent():
    """The data's targets are the centred true rewards; both networks fit and play (tiny sizes)."""
    import torch

    states, masks, targets = ablation._regression_data(1, seed=0)
    assert states["obs"].shape[0] == states["users"].shape[0] == masks.shape[0] == targets.shape[0] == 540
    assert np.allclose((targets * masks).sum(axis=1), 0.0, atol=1e-4)  # centred over the valid actions
    assert np.all(targets[masks == 0] == 0)
    x = {k: torch.as_tensor(v[:4]) for k, v in states.items()}
    for encoder in ablation.ENCODERS:
        net = ablation._regression_net(encoder, x, targets.shape[1])
        assert net(x).shape == (4, targets.shape[1])
    with pytest.raises(ValueError, match="encoder='cnn'"):
        ablation._regression_net("cnn", x, targets.shape[1])


def test_move_gear_decomposition_takes_each_part_from_the_named_policy():
    """keep="move": greedy's move, the network's best gear for it; keep="gear": the network's move."""
    env = gym.make("UAVNoma-v0", duration_s=3.0).unwrapped
    env.reset(seed=4)
    sim, table = env.sim, env.sim.table
    q = np.random.default_rng(0).normal(size=(1, table.n_actions))
    greedy_move = table.move[ablation.GreedyPolicy(types.SimpleNamespace(envs=[]))._act(sim)]
    valid = sim.valid_actions()
    own_move = table.move[valid[np.argmax(q[0, valid])]]
    chosen = {}
    for keep in (None, "move", "gear"):
        policy = ablation._Combined(lambda obs: q, [env], keep)
        chosen[keep] = int(policy.predict({"obs": np.zeros((1, 1))})[0][0])
        assert chosen[keep] in valid
    assert chosen[None] == valid[np.argmax(q[0, valid])]
    assert table.move[chosen["move"]] == greedy_move
    same_move = valid[table.move[valid] == greedy_move]
    assert chosen["move"] == same_move[np.argmax(q[0, same_move])]
    assert table.move[chosen["gear"]] == own_move


def test_move_scores_take_the_best_gear_of_each_move():
    """Actions 0..3 with moves 2, 2, 5, 0: move 2 → max(1, 4), move 5 → −3, move 0 → 0, others −inf."""
    table = types.SimpleNamespace(move=np.array([2, 2, 5, 0, 6]))
    best = ablation.move_scores(table, np.array([0, 1, 2, 3]), np.array([1.0, 4.0, -3.0, 0.0]))
    assert best.tolist() == [0.0, -np.inf, 4.0, -np.inf, -np.inf, -3.0, -np.inf]


@pytest.mark.parametrize("flag", ["--decompose", "--move-ranking"])
def test_diagnostics_without_a_trained_model_name_it(flag: str, tmp_path: Path, monkeypatch, capsys):
    monkeypatch.setattr("sys.argv", ["ablation", flag, str(tmp_path)])
    with pytest.raises(SystemExit):
        ablation.main()
    assert f"{flag}: no trained model (logs/*/*/UAVNoma-v0.zip) in ['{tmp_path}']" in capsys.readouterr().err


def test_move_ranking_csv_is_reported_as_a_table(tmp_path: Path):
    """ablation --move-ranking's CSV becomes one column per run in RESULTS.md, with its command."""
    from experiments.report import _move_ranking_lines

    assert _move_ranking_lines(tmp_path) == []  # no CSV, no section
    row = {"run": "results/F7/sdqn_plus/seed0", "turns": 300, "greedy_move_agreement": 0.383}
    row |= {"spearman_moves": 0.541, "regret_of_spread": 0.246, "q_spread_moves": 12.28}
    row |= {"q_spread_gears": 59.25, "score_spread_of_best": 0.042, "mean_altitude_m": 87.5}
    ablation._write_rows(
        [row, {**row, "run": "results/F7/sdqn_plus/seed1"}], tmp_path / "figures" / "move_ranking.csv"
    )
    lines = _move_ranking_lines(tmp_path)
    assert "--move-ranking results/F7/sdqn_plus/seed0 results/F7/sdqn_plus/seed1" in lines[0]
    assert "| its best move is greedy's | 38% | 38% |" in lines
    assert "| Spearman ρ, Q vs greedy's score over the moves | 0.54 | 0.54 |" in lines
    assert "| mean altitude (m) | 87.5 | 87.5 |" in lines


def test_start_effect_plays_each_reference_at_both_starts_on_the_same_episodes():
    """Two episodes: CCC figures equal a plain evaluation at r = 0, the change is their paired ratio."""
    from experiments.evaluation import evaluate

    rows = ablation.start_effect(n_episodes=2)
    assert [r["policy"] for r in rows] == ["greedy", "circular", "random"]
    circular = rows[1]
    ccc = evaluate("circular", {"user_start_radius_m": 0.0}, 2).throughput_mb
    pairs = evaluate("circular", {"user_start_radius_m": 150.0}, 2).throughput_mb
    assert circular["ccc_mb"] == pytest.approx(ccc.mean())
    assert circular["pairs_mb"] == pytest.approx(pairs.mean())
    assert circular["change"] == pytest.approx(pairs.mean() / ccc.mean() - 1)
    assert circular["episodes_up"] == int((pairs > ccc).sum()) and circular["n_episodes"] == 2


def test_report_reads_the_start_effect_rows(tmp_path: Path):
    """Changes with their CIs, and the shares of greedy at each start: circular 4/16 = 25 % → 5/20 = 25 %."""
    from experiments.report import _start_effect_lines

    assert _start_effect_lines(tmp_path) == []  # not measured: nothing said
    base = {"episodes_up": 2, "n_episodes": 20}
    base |= {"first_interval_ccc_kbps": 1.0, "first_interval_pairs_kbps": 2.0}
    rows = [
        {"policy": "greedy", "ccc_mb": 16.0, "pairs_mb": 20.0, "change": 0.25, "ci_low": 0.1, "ci_high": 0.4},
        {"policy": "circular", "ccc_mb": 4.0, "pairs_mb": 5.0, "change": 0.25, "ci_low": 0.2, "ci_high": 0.3},
    ]
    ablation._write_rows([{**r, **base} for r in rows], tmp_path / "figures" / "start_effect.csv")
    (line,) = _start_effect_lines(tmp_path)
    assert "greedy +25.0 % [+10.0, +40.0], circular +25.0 % [+20.0, +30.0]" in line
    assert "circular's share 25.0 → 25.0 %" in line
    assert "not comparable across the regimes" in line  # their starts differ (the default here)
    (line,) = _start_effect_lines(tmp_path, starts_differ=False)  # both regimes start users in pairs
    assert "pairs (the default since 2026-12-22) instead of on the CCC" in line
    assert "not comparable between runs with users on the CCC and in pairs, and a share" in line

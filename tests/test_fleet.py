"""``python -m experiments.fleet``: SDQN+ at a large-fleet preset, its curve and its report section."""

import json

import pytest

from experiments import fleet
from experiments.report import _fleet_section
from experiments.results import read_rows

TINY = {"duration_s": 10.0}  # 10 time steps × 10 UAVs = 100 turns per episode
TINY_PARAMS = {"learning_starts": 20, "batch_size": 16}


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"episodes": 0}, "episodes"),
        ({"episodes": 5, "eval_every": 6}, "eval_every"),
        ({"episodes": 5, "eval_episodes": 21}, "eval_episodes"),
        ({"episodes": 5, "eval_episodes": 1}, "eval_episodes"),
        ({"episodes": 5, "seed": -1}, "seed"),
        ({"episodes": 5, "params": ["gamma"]}, "params"),
        ({"episodes": 5, "env_kwargs": {"n_users": -3}}, "n_users"),
    ],
)
def test_bad_input_is_one_value_error_before_anything_is_written(tmp_path, kwargs, field):
    kwargs = {"eval_every": 1, **kwargs}
    with pytest.raises(ValueError, match=field):
        fleet.plan(results=tmp_path, **kwargs)
    assert list(tmp_path.iterdir()) == []


def test_a_run_with_another_spec_is_refused_unless_forced(tmp_path):
    folder, spec = fleet.plan(3, eval_every=1, results=tmp_path, env_kwargs=TINY)
    assert folder == tmp_path / "fleet" / "fleet_10_50" / "sdqn_plus" / "seed0"
    assert spec["turns_per_episode"] == 100
    assert spec["train"]["n_timesteps"] == 300 and "100" in spec["train"]["extra_args"]
    folder.mkdir(parents=True)
    (folder / "spec.json").write_text(json.dumps(spec))
    assert fleet.plan(3, eval_every=1, results=tmp_path, env_kwargs=TINY)[1] == spec  # the same: resumes
    with pytest.raises(ValueError, match="another run's"):
        fleet.plan(4, eval_every=1, results=tmp_path, env_kwargs=TINY)
    assert fleet.plan(4, eval_every=1, results=tmp_path, env_kwargs=TINY, force=True)[1]["episodes"] == 4


def test_the_fleet_config_is_sdqn_plus_at_the_preset():
    env = fleet.fleet_env_kwargs()
    assert env["preset"] == "fleet_10_50"
    assert env["agent_rewards"] is True  # inherited from sdqn_plus.yml through ``base``
    assert env["shaping_scale"] == pytest.approx(166.7)


def _write_figure(docs, curve, greedy, circular):
    rows = [["sdqn_plus", e, 10, m, m - 1, m + 1, "episodes"] for e, m in curve]
    rows += [["greedy", 0, 10, greedy, greedy - 1, greedy + 1, "episodes"]]
    rows += [["circular", 0, 10, circular, circular - 1, circular + 1, "episodes"]]
    (docs / "figures").mkdir(parents=True)
    fleet.write_csv(docs / "figures" / "fleet_10_50.csv", fleet.CSV_HEADER, rows)
    meta = {
        "preset": "fleet_10_50", "n_uavs": 10, "n_users": 50, "seed": 0, "episodes": 20, "eval_every": 10,
        "n_eval_episodes": 10, "turns_per_episode": 1800, "params": {}, "env_kwargs": {},
        "conf_file": str(fleet.CONF_FILE), "command": "python -m experiments.fleet --episodes 20",
        "train_command": "python -m sb3_sdqn.train --algo sdqn_plus", "train_wall_s": 600, "eval_wall_s": 5,
    }  # fmt: skip
    (docs / "figures" / "fleet_10_50.json").write_text(json.dumps(meta))


def test_report_section_reads_the_final_and_best_checkpoints(tmp_path):
    assert _fleet_section(tmp_path) == []  # not run: no section
    _write_figure(tmp_path, curve=[(10, 12.0), (20, 10.0)], greedy=20.0, circular=5.0)
    text = "\n".join(_fleet_section(tmp_path))
    assert "| SDQN+, final (episode 20) | 10.00 [9.00, 11.00] | 50 % |" in text
    assert "| SDQN+, best checkpoint (episode 10) | 12.00 [11.00, 13.00] | 60 % |" in text
    assert "| circular | 5.00 [4.00, 6.00] | 25 % |" in text
    assert "(10 min of training here)" in text and "python -m experiments.fleet --episodes 20" in text


@pytest.mark.slow
def test_tiny_fleet_run_trains_evaluates_and_resumes(tmp_path):
    results, docs = tmp_path / "results", tmp_path / "docs"
    folder, spec = fleet.plan(2, 1, 2, params=TINY_PARAMS, env_kwargs=TINY, results=results)
    meta = fleet.run_fleet(folder, spec, 2, docs)
    rows = read_rows(docs / "figures" / "fleet_10_50.csv")
    assert [(r["policy"], float(r["episode"])) for r in rows] == [
        ("sdqn_plus", 1.0), ("sdqn_plus", 2.0), ("greedy", 0.0), ("circular", 0.0)
    ]  # fmt: skip
    assert all(float(r["mean"]) > 0 for r in rows)
    assert (docs / "figures" / "fleet_10_50.png").stat().st_size > 0
    assert meta["train_wall_s"] > 0
    zips = sorted(folder.glob("logs/sdqn_plus/*/*.zip"))
    again = fleet.run_fleet(folder, spec, 2, docs)  # finished: evaluated again, not retrained
    assert sorted(folder.glob("logs/sdqn_plus/*/*.zip")) == zips
    assert again["train_wall_s"] == meta["train_wall_s"]
    assert read_rows(docs / "figures" / "fleet_10_50.csv") == rows  # deterministic evaluation

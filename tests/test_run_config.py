"""A run's configuration takes one path: ``read_config`` and ``merge_env_kwargs`` (sb3_sdqn.zoo), ``run``.

- Every ALGO resolves to exactly the hyperparameters its YAML held before the DQN family was written
  once (``sdqn.yml`` as the ``base`` of the others): the values below were copied from the YAMLs of
  commit 8da1ea8, when each file still spelt out all of them.
- A ``--env-kwargs`` override and the same setting in the YAML give the same env in preflight, in
  training (the env the model is trained on) and in enjoy (the env built for the saved run).
- The command line and :func:`sb3_sdqn.train.run` are one: ``parse_cli(config.argv()) == config``;
  bad dicts fail before anything is written.
"""

from __future__ import annotations

import argparse
import functools
import sys
from pathlib import Path
from typing import Any

import pytest
import yaml

from envs.uav_noma.config import ScenarioConfig
from envs.uav_noma.env import UAVNomaEnv
from sb3_sdqn import enjoy, train, zoo
from sb3_sdqn.cli_checks import CLIError
from sb3_sdqn.train import RunConfig, parse_cli, preflight
from sb3_sdqn.wrappers import ANIMATION_ENV_VAR, REPORT_ENV_VAR
from sb3_sdqn.zoo import config_path, merge_env_kwargs, read_config

ENV_ID = "UAVNoma-v0"

# ---------------------------------------------------------------------- the configs, as they were
REPORTER = [
    {
        "sb3_sdqn.wrappers.EpisodeInfoReporter": {
            "sum_keys": ["delivered_mb"],
            "rename": {"delivered_mb": "throughput_mb"},
            "animation_every": 3,
        }
    }
]
METRICS = [
    {
        "sb3_sdqn.callbacks.InfoMetricsCallback": {
            "sum_keys": ["delivered_mb"],
            "step_keys": ["sum_rate_kbps", "min_rate_kbps", "qos_penalty", "altitude_m"],
            "count_keys": ["invalid_action"],
            "hist_keys": ["cluster_sizes"],
            "rename": {
                "delivered_mb": "throughput_mb",
                "sum_rate_kbps": "mean_sum_rate_kbps",
                "min_rate_kbps": "mean_min_rate_kbps",
                "qos_penalty": "qos_penalty_rate",
                "altitude_m": "mean_altitude_m",
                "invalid_action": "invalid_actions",
            },
        }
    }
]
PAPER_DQN = {
    "n_timesteps": 162000,
    "policy": "MaskedDQNPolicy",
    "policy_kwargs": {"net_arch": [70]},
    "learning_rate": 0.001,
    "loss": "mse",
    "buffer_size": 10000,
    "batch_size": 128,
    "learning_starts": 10000,
    "train_freq": 1,
    "gradient_steps": 1,
    "target_update_interval": 2000,
    "exploration_initial_eps": 0.9,
    "exploration_final_eps": 0.0,
    "exploration_fraction": 0.8333333333333334,
    "gamma": 0.99,
    "env_wrapper": REPORTER,
    "callback": METRICS,
}
EXPECTED: dict[str, dict[str, Any]] = {
    "sdqn": {**PAPER_DQN, "env_kwargs": {}},
    "dqn": {**PAPER_DQN, "env_kwargs": {"observe_agent_index": True}},
    "mutual": {**PAPER_DQN, "env_kwargs": {"equal_clusters": True}},
    "sdqn2d": {**PAPER_DQN, "env_kwargs": {"flight_dims": 2}},
    "sdqn_nomask": {**PAPER_DQN, "env_kwargs": {"action_masking": False}},
    "sdqn_oma": {**PAPER_DQN, "env_kwargs": {"access": "oma"}},
    "sdqn_norecluster": {**PAPER_DQN, "env_kwargs": {"recluster_interval_s": None}},
    "sdqn_plus_v1": {
        "n_timesteps": 162000,
        "policy": "MaskedDQNPolicy",
        "policy_kwargs": {
            "net_arch": [128, 128],
            "action_blocks": [[7, 1], [7, 3], [7, 9], [7, 9], [7, 9]],
            "branching": True,
            "dueling": True,
        },
        "bootstrap": "own_turn",
        "double_q": True,
        "loss": "huber",
        "learning_rate": 0.0005,
        "buffer_size": 50000,
        "batch_size": 128,
        "learning_starts": 10000,
        "train_freq": 1,
        "gradient_steps": 1,
        "target_update_interval": 2000,
        "exploration_initial_eps": 0.9,
        "exploration_final_eps": 0.0,
        "exploration_fraction": 0.8333333333333334,
        "gamma": 0.98,
        "env_kwargs": {
            "observe_agent_index": True,
            "observe_user_offsets": True,
            "user_offset_scale_m": 50.0,
            "observe_cluster_size": True,
            "observe_time_to_go": True,
            "reward_shaping": "action_mean",
            "shaping_gamma": 0.98,
        },
        "env_wrapper": REPORTER,
        "callback": METRICS,
    },
    "maskppo": {
        "n_timesteps": 162000,
        "policy": "MultiInputPolicy",
        "policy_kwargs": "dict(net_arch=dict(pi=[70], vf=[70]), activation_fn=nn.ReLU, "
        "features_extractor_class=get_class_by_name('sb3_sdqn.policies.ObsKeysExtractor'))",
        "n_steps": 2160,
        "batch_size": 216,
        "n_epochs": 10,
        "learning_rate": 0.0003,
        "gamma": 0.99,
        "gae_lambda": 0.95,
        "clip_range": 0.2,
        "ent_coef": 0.0,
        "env_kwargs": {},
        "env_wrapper": REPORTER,
        "callback": METRICS,
    },
}
# SDQN+ = v1 with a set encoder, the per-agent potential instead of the action-mean shaping, a local reward,
# advantage learning and ε reaching 0 at half the budget.
EXPECTED["sdqn_plus"] = {
    **EXPECTED["sdqn_plus_v1"],
    "exploration_fraction": 0.5,
    "action_gap": 0.9,
    "policy_kwargs": {**EXPECTED["sdqn_plus_v1"]["policy_kwargs"], "set_key": "users"},
    "replay_buffer_kwargs": {"potential_key": "agent_potential", "reward_key": "agent_rewards"},
    "env_kwargs": {
        **EXPECTED["sdqn_plus_v1"]["env_kwargs"],
        "reward_shaping": "none",
        "agent_potential": "own_mean_rate",
        "shaping_scale": 50.0,
        "observe_user_set": True,
        "agent_rewards": True,
    },
}


def test_every_algo_has_a_config_and_a_class():
    assert zoo.config_algos() == sorted(EXPECTED)
    assert set(zoo.config_algos()) <= set(zoo.ALGO_CLASSES)


@pytest.mark.parametrize("algo", sorted(EXPECTED))
def test_resolved_hyperparameters_are_unchanged(algo: str, tmp_path: Path):
    """What rl-zoo3 gets (our ExperimentManager's read_hyperparameters): the values of the old YAMLs."""
    zoo.register()
    manager = zoo.ExperimentManager(
        argparse.Namespace(), algo, ENV_ID, str(tmp_path), config=str(config_path(algo))
    )
    hyperparams, saved = manager.read_hyperparameters()
    assert hyperparams == EXPECTED[algo]
    assert list(saved) == sorted(EXPECTED[algo]) and dict(saved) == EXPECTED[algo]
    assert read_config(config_path(algo), ENV_ID) == EXPECTED[algo]


def test_the_dqn_family_writes_the_paper_hyperparameters_once():
    """Every DQN-family file but sdqn.yml is sdqn.yml plus its env_kwargs (SDQN+ has its own values)."""
    for algo in EXPECTED:
        section = yaml.safe_load(config_path(algo).read_text())[ENV_ID]
        if algo in ("sdqn", "sdqn_plus_v1", "maskppo"):
            assert "base" not in section
        elif algo == "sdqn_plus":
            assert section["base"] == "sdqn_plus_v1.yml"
        else:
            assert section == {"base": "sdqn.yml", "env_kwargs": EXPECTED[algo]["env_kwargs"]}, algo


# ---------------------------------------------------------------------- merging and reading
def test_merge_env_kwargs_is_key_by_key_later_layers_win():
    yaml_kwargs = {"equal_clusters": True, "n_users": 6}
    merged = merge_env_kwargs(yaml_kwargs, {"n_users": 4}, None, {"fading": False})
    assert merged == {"equal_clusters": True, "n_users": 4, "fading": False}
    assert yaml_kwargs == {"equal_clusters": True, "n_users": 6}  # inputs untouched
    assert merge_env_kwargs(None) == {}


def _write(path: Path, section: dict[str, Any]) -> Path:
    path.write_text(yaml.safe_dump({ENV_ID: section}))
    return path


def test_a_base_is_resolved_relative_to_its_file_and_env_kwargs_merge(tmp_path: Path):
    _write(tmp_path / "a.yml", {"gamma": 0.9, "batch_size": 32, "env_kwargs": {"n_users": 6, "fading": True}})
    (tmp_path / "sub").mkdir()
    b = _write(
        tmp_path / "sub" / "b.yml", {"base": "../a.yml", "gamma": 0.5, "env_kwargs": {"fading": False}}
    )
    c = _write(tmp_path / "c.yml", {"base": "sub/b.yml", "batch_size": 8})
    assert read_config(b, ENV_ID) == {
        "gamma": 0.5,
        "batch_size": 32,
        "env_kwargs": {"n_users": 6, "fading": False},
    }
    assert read_config(c, ENV_ID) == {
        "gamma": 0.5,
        "batch_size": 8,
        "env_kwargs": {"n_users": 6, "fading": False},
    }


def test_bad_bases_fail_naming_the_file(tmp_path: Path):
    missing = _write(tmp_path / "m.yml", {"base": "nope.yml"})
    with pytest.raises(CLIError, match=r"m\.yml: base .*nope\.yml: no such file"):
        read_config(missing, ENV_ID)
    _write(tmp_path / "x.yml", {"base": "y.yml"})
    loop = _write(tmp_path / "y.yml", {"base": "x.yml"})
    with pytest.raises(CLIError, match="is circular"):
        read_config(loop, ENV_ID)


def test_a_python_config_is_read_as_rl_zoo3_reads_it(tmp_path: Path):
    config = tmp_path / "conf.py"
    config.write_text(f"hyperparams = {{{ENV_ID!r}: {{'gamma': 0.5, 'env_kwargs': {{'fading': False}}}}}}\n")
    assert read_config(config, ENV_ID) == {"gamma": 0.5, "env_kwargs": {"fading": False}}
    with pytest.raises(CLIError, match="no such file"):
        read_config(tmp_path / "missing.py", ENV_ID)


def test_preflight_checks_the_env_training_gets():
    """The old bug: with --env-kwargs, preflight made an env without the YAML's observe_agent_index."""
    zoo.register()
    config = RunConfig("dqn", ENV_ID, env_kwargs={"fading": False}, gym_packages=("envs",))
    assert preflight(config) == {"observe_agent_index": True, "fading": False}


# ---------------------------------------------------------------------- one env in every phase
@pytest.fixture()
def built_envs(monkeypatch: pytest.MonkeyPatch) -> list[ScenarioConfig]:
    """The config of every UAVNomaEnv made while the test runs (preflight, training, enjoy)."""
    configs: list[ScenarioConfig] = []
    init = UAVNomaEnv.__init__

    @functools.wraps(init)
    def recording(self: UAVNomaEnv, *args: Any, **kwargs: Any) -> None:
        init(self, *args, **kwargs)
        configs.append(self.cfg)

    monkeypatch.setattr(UAVNomaEnv, "__init__", recording)
    monkeypatch.setattr(sys, "argv", ["prog"])  # enjoy sets it
    for name in (REPORT_ENV_VAR, ANIMATION_ENV_VAR):  # enjoy sets them; restored after the test
        monkeypatch.setenv(name, "")
    return configs


ENV_WANTED = {"observe_agent_index": True, "fading": False, "duration_s": 10.0}
TINY = {"learning_starts": 40, "batch_size": 16, "buffer_size": 200}
COMMON = [
    "--algo",
    "sdqn",
    "--env",
    ENV_ID,
    "--gym-packages",
    "envs",
    "--device",
    "cpu",
    "--num-threads",
    "1",
]


@pytest.mark.parametrize(
    ("yaml_env_kwargs", "cli"),
    [
        (ENV_WANTED, []),
        ({**ENV_WANTED, "fading": True}, ["--env-kwargs", "fading:False"]),  # overrides one key, keeps two
    ],
    ids=["yaml", "cli-override"],
)
def test_one_env_in_preflight_training_and_enjoy(
    tmp_path: Path, built_envs: list[ScenarioConfig], yaml_env_kwargs: dict, cli: list[str]
):
    conf = _write(
        tmp_path / "conf.yml", {"base": str(config_path("sdqn")), **TINY, "env_kwargs": yaml_env_kwargs}
    )
    logs = tmp_path / "logs"
    expected = ScenarioConfig.from_mapping(ENV_WANTED)
    budget = ["-n", "90", "--eval-freq", "-1", "--seed", "0"]  # 3 episodes of 10 s × 3 UAVs
    train.main([*COMMON, "--conf-file", str(conf), "-f", str(logs), *budget, *cli])
    assert len(built_envs) >= 2 and set(built_envs) == {expected}  # preflight's, then training's
    run = logs / "sdqn" / f"{ENV_ID}_1"
    saved = yaml.load((run / ENV_ID / "config.yml").read_text(), Loader=yaml.UnsafeLoader)
    assert dict(saved["env_kwargs"]) == ENV_WANTED

    built_envs.clear()
    enjoy.main([*COMMON, "-f", str(logs), "-n", "6", "--deterministic"])
    assert len(built_envs) >= 2 and set(built_envs) == {expected}  # preflight's, then the played one


# ---------------------------------------------------------------------- the command line and run()
def test_the_command_line_is_the_run_config():
    config = RunConfig(
        "mutual",
        ENV_ID,
        env_kwargs={"n_users": 4, "access": "oma", "recluster_interval_s": None, "fading": False},
        eval_env_kwargs={"duration_s": 20.0},
        hyperparams={"learning_rate": 0.01, "policy_kwargs": {"net_arch": [64, 64]}},
        seed=3,
        n_timesteps=600,
        log_folder="/tmp/x/logs",
        tensorboard_log="tb",
        conf_file="zoo_configs/mutual.yml",
        gym_packages=("envs",),
        trained_agent="latest",
        unsafe_load=True,
        extra_args=("--eval-freq", "-1", "--save-freq", "300", "--save-replay-buffer"),
    )
    assert parse_cli(config.argv()) == config
    assert parse_cli(["--algo", "sdqn"]) == RunConfig("sdqn", "CartPole-v1")  # rl-zoo3's defaults
    assert "--env-kwargs" not in config.zoo_argv(None) and "-params" not in config.zoo_argv(None)


@pytest.mark.parametrize(
    ("options", "message"),
    [
        ({"env_kwargs": {"n_uavs": 0}}, "env_kwargs {'n_uavs': 0}: n_uavs=0 is invalid"),
        ({"env_kwargs": ["n_uavs", 4]}, "--env-kwargs ['n_uavs', 4]: expected a mapping"),
        ({"extra_args": ["--env-kwargs", "n_uavs:4"]}, "--env-kwargs in extra_args"),
        ({"extra_args": ["--env-kw", "n_uavs:4"]}, "--env-kw in extra_args"),  # rl-zoo3 would take it
        ({"extra_args": ["--seed", "3"]}, "--seed in extra_args"),
    ],
)
def test_run_refuses_bad_input_before_writing(tmp_path: Path, options: dict, message: str):
    with pytest.raises(CLIError, match=message.replace("[", r"\[").replace("(", r"\(")):
        train.run("sdqn", ENV_ID, gym_packages=["envs"], log_folder=str(tmp_path / "logs"), **options)
    assert list(tmp_path.iterdir()) == []

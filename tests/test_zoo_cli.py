"""End-to-end tests of the training pipeline: zoo YAMLs, ``sb3_sdqn.train/enjoy/tune`` and the Makefile.

The CLI runs are real processes on UAVNoma-v0 with tiny budgets (600 turns: one 540-turn episode
plus a bit, so one episode's metrics are logged). They are started together by one module fixture
(one worker per core), and each test then checks one result.
"""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
import zipfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import gymnasium as gym
import numpy as np
import optuna
import pytest
import rl_zoo3.enjoy
import rl_zoo3.exp_manager
import rl_zoo3.hyperparams_opt
import rl_zoo3.train
import rl_zoo3.utils
import yaml
from sb3_contrib import MaskablePPO
from stable_baselines3 import DQN

import envs  # noqa: F401  (registers UAVNoma-v0)
from envs.uav_noma.config import ScenarioConfig
from sb3_sdqn import zoo
from sb3_sdqn.dqn import MaskedSharedDQN
from sb3_sdqn.independent import IndependentDQN
from sb3_sdqn.ppo import MaskedObsPPO
from sb3_sdqn.wrappers import EpisodeInfoReporter

ROOT = Path(__file__).resolve().parents[1]
ENV_ID = "UAVNoma-v0"
ALGOS = sorted(p.stem for p in (ROOT / "zoo_configs").glob("*.yml"))
DQN_FAMILY = [a for a in ALGOS if a != "maskppo"]
EPISODE = 540  # turns: 180 s × 3 UAVs
TINY = 600
TINY_PARAMS = {"maskppo": ["n_steps:300", "batch_size:100", "n_epochs:2"]}  # default: learning_starts:100
EXPECTED_ENV_KWARGS = {
    "sdqn": {},
    "dqn": {"observe_agent_index": True},
    "mutual": {"equal_clusters": True},
    "sdqn2d": {"flight_dims": 2},
    "sdqn_nomask": {"action_masking": False},
    "sdqn_oma": {"access": "oma"},
    "sdqn_norecluster": {"recluster_interval_s": None},
    "sdqn_plus_v1": {
        "observe_agent_index": True,
        "observe_user_offsets": True,
        "user_offset_scale_m": 50.0,
        "observe_cluster_size": True,
        "observe_time_to_go": True,
        "reward_shaping": "action_mean",
        "shaping_gamma": 0.98,
    },
    "sdqn_plus": {
        "observe_agent_index": True,
        "observe_user_offsets": True,
        "user_offset_scale_m": 50.0,
        "observe_cluster_size": True,
        "observe_time_to_go": True,
        "reward_shaping": "none",
        "shaping_gamma": 0.98,
        "agent_potential": "own_mean_rate",
        "shaping_scale": 50.0,
        "observe_user_set": True,
        "agent_rewards": True,
    },
    "maskppo": {},
}
SCALAR_TAGS = {
    "metrics/throughput_mb",
    "metrics/mean_sum_rate_kbps",
    "metrics/mean_min_rate_kbps",
    "metrics/qos_penalty_rate",
    "metrics/invalid_actions",
    "metrics/mean_altitude_m",
}
HIST_TAG = "metrics/cluster_sizes"
THROUGHPUT = re.compile(r"^Episode throughput_mb: (\S+)$", re.MULTILINE)
MAKE_ALGO = "sdqn"  # trained through `make train` (with eval, checkpoints and a resume)
# enjoy once per algorithm class (the other MaskedSharedDQN variants take sdqn's path); dqn's model
# only loads if enjoy rebuilds the env from the run's config (its extra "agent" observation key).
ENJOY_ALGOS = ["dqn", "maskppo", MAKE_ALGO]
ANIMATION_TURNS = 30  # animation_every = 3 in the YAML → 1 reset frame + 10


# ---------------------------------------------------------------------- helpers
def _env() -> dict[str, str]:
    """The test's environment minus an outer make's flags (`make test X=...` must not leak in).

    One OpenMP thread per process: the runs go one per core, and oversubscribed thread pools
    (scikit-learn's k-means, torch) slow everything down many times on 2 cores.
    """
    drop = {"MAKEFLAGS", "MFLAGS", "MAKELEVEL", "SB3_SDQN_REPORT", "SB3_SDQN_ANIMATION"}
    return {**{k: v for k, v in os.environ.items() if k not in drop}, "OMP_NUM_THREADS": "1"}


def _run(cmd: list[str]) -> subprocess.CompletedProcess:
    return subprocess.run(cmd, cwd=ROOT, env=_env(), capture_output=True, text=True, timeout=300)


def _make(*args: str) -> list[str]:
    """`make` on this interpreter's venv, never (re)building it (`-o` marks the stamp as up to date)."""
    venv = Path(sys.prefix)
    return ["make", "--no-print-directory", "-o", f"{venv}/.installed", f"VENV={venv}", *args]


def _zoo(module: str, algo: str, logs: Path, *args: str) -> list[str]:
    """``python -m <module>`` on ``algo`` (enjoy reads ``logs``; train and tune get ``-f`` in ``args``)."""
    common = f"--algo {algo} --env {ENV_ID} --gym-packages envs --device cpu --num-threads 1".split()
    folder = ["-f", str(logs)] if module.endswith("enjoy") else []
    return [sys.executable, "-m", module, *common, *folder, *args]


def _tiny_params(algo: str) -> list[str]:
    return ["-params", *TINY_PARAMS.get(algo, ["learning_starts:100"])]


def _chain(*cmds: list[str]) -> list[subprocess.CompletedProcess]:
    """Run commands in order, stopping after the first failure."""
    results = []
    for cmd in cmds:
        results.append(_run(cmd))
        if results[-1].returncode != 0:
            break
    return results


def _check(result: subprocess.CompletedProcess) -> str:
    command = " ".join(result.args)
    assert result.returncode == 0, f"{command}\n{result.stdout[-3000:]}\n{result.stderr[-3000:]}"
    return result.stdout


def _run_dir(logs: Path, algo: str, run: int = 1) -> Path:
    return logs / algo / f"{ENV_ID}_{run}"


def _zip_data(path: Path) -> dict:
    """The JSON ``data`` entry of an SB3 zip (plain values such as ``num_timesteps``)."""
    with zipfile.ZipFile(path) as archive:
        return json.loads(archive.read("data"))


# mutual trains with a command-line override on top of its YAML env_kwargs
CLI_ENV_OVERRIDES = {"mutual": {"duration_s": 60.0}}
CLI_ENV_KWARGS = {"mutual": ["--env-kwargs", "duration_s:60.0"]}


# ---------------------------------------------------------------------- the CLI runs (one fixture)
@pytest.fixture(scope="module")
def runs(tmp_path_factory: pytest.TempPathFactory) -> dict:
    """Train every ALGO on a tiny budget, play each model once, and tune one trial, in parallel."""
    base = tmp_path_factory.mktemp("zoo")
    logs, tb = base / "logs", base / "tb"
    make_vars = [f"LOG_DIR={logs}", f"TB_DIR={tb}", f"ALGO={MAKE_ALGO}"]
    tiny_args = "ARGS=" + " ".join(_tiny_params(MAKE_ALGO))
    first = f"N_TIMESTEPS={TINY} EVAL_FREQ=300 EVAL_EPISODES=1 SAVE_FREQ=300".split()
    resume = ["RESUME=latest", "N_TIMESTEPS=900", "EVAL_FREQ=-1", "SAVE_FREQ=300"]
    storage = f"sqlite:///{base / 'optuna.db'}"
    tune = ["--conf-file", "zoo_configs/sdqn.yml", "-f", str(base / "tune"), "--n-trials", "1"]
    tune += ["--n-timesteps", "300", "--n-evaluations", "1", "--eval-episodes", "1"]
    jobs: dict[str, tuple[list[str], ...]] = {
        "make": (
            _make("train", *make_vars, *first, tiny_args),
            _make("train", *make_vars, *resume, tiny_args),
            _make("enjoy", *make_vars),  # ENJOY_STEPS unset: one episode of the run's config
        ),
        "tune": (_zoo("sb3_sdqn.tune", "sdqn", logs, *tune, "--storage", storage, *_tiny_params("sdqn")),),
    }
    for algo in ALGOS:
        if algo == MAKE_ALGO:
            continue
        config = ["--conf-file", f"zoo_configs/{algo}.yml", "-tb", str(tb / algo)]
        budget = ["-n", str(TINY), "--eval-freq", "-1", "--seed", "0", *_tiny_params(algo)]
        budget += CLI_ENV_KWARGS.get(algo, [])
        train = _zoo("sb3_sdqn.train", algo, logs, *config, "-f", str(logs), *budget)
        play = _zoo("sb3_sdqn.enjoy", algo, logs, "-n", str(EPISODE), "--deterministic")
        jobs[algo] = (train, play) if algo in ENJOY_ALGOS else (train,)
    # a U=4 run with 20 s episodes (80 turns, own log folder): enjoy's default plays one of its episodes
    u4_logs, u4_env = base / "logs_u4", ["--env-kwargs", "n_uavs:4", "duration_s:20.0"]
    u4_train = ["--conf-file", "zoo_configs/sdqn.yml", "-f", str(u4_logs), "-n", "100", "--eval-freq", "-1"]
    jobs["u4"] = (
        _zoo("sb3_sdqn.train", "sdqn", u4_logs, *u4_train, *u4_env, *_tiny_params("sdqn")),
        _zoo("sb3_sdqn.enjoy", "sdqn", u4_logs, "--deterministic"),
    )
    gif = base / "dqn.gif"
    jobs["dqn"] += (_zoo("sb3_sdqn.enjoy", "dqn", logs, "-n", str(ANIMATION_TURNS), "--animation", str(gif)),)
    order = sorted(jobs, key=lambda name: -len(jobs[name]))  # longest chains first
    with ThreadPoolExecutor(max_workers=os.cpu_count() or 2) as pool:
        futures = {name: pool.submit(_chain, *jobs[name]) for name in order}
        results = {name: future.result() for name, future in futures.items()}
    return {"base": base, "logs": logs, "tb": tb, "gif": gif, "results": results}


def _train_result(runs: dict, algo: str) -> subprocess.CompletedProcess:
    return runs["results"]["make" if algo == MAKE_ALGO else algo][0]


def _enjoy_result(runs: dict, algo: str) -> subprocess.CompletedProcess:
    results = runs["results"]["make" if algo == MAKE_ALGO else algo]
    assert len(results) >= (3 if algo == MAKE_ALGO else 2), "an earlier command of this chain failed"
    return results[2 if algo == MAKE_ALGO else 1]


# ---------------------------------------------------------------------- configs and registration
def test_zoo_configs_are_the_design_experiments():
    """One YAML per learning experiment of MODEL.md §10; each names UAVNoma-v0 and its env_kwargs."""
    assert sorted(EXPECTED_ENV_KWARGS) == ALGOS
    for algo in ALGOS:
        path = ROOT / "zoo_configs" / f"{algo}.yml"
        assert list(yaml.safe_load(path.read_text())) == [ENV_ID]
        env_kwargs = zoo.read_config(path, ENV_ID)["env_kwargs"]  # a base resolved
        assert env_kwargs == EXPECTED_ENV_KWARGS[algo]
        ScenarioConfig.from_mapping(env_kwargs)  # raises on a misspelt key


def test_sdqn_config_has_the_paper_hyperparameters():
    """MODEL.md §10: 70-ReLU MLP, Adam 1e-3, MSE, buffer 10 000 = learning_starts, batch 128, ..."""
    hp = yaml.safe_load((ROOT / "zoo_configs" / "sdqn.yml").read_text())[ENV_ID]
    assert hp["policy_kwargs"] == {"net_arch": [70]}  # activation: SB3's DQN default, ReLU
    assert (hp["learning_rate"], hp["loss"], hp["gamma"]) == (1e-3, "mse", 0.99)
    assert (hp["buffer_size"], hp["learning_starts"], hp["batch_size"]) == (10_000, 10_000, 128)
    assert (hp["train_freq"], hp["gradient_steps"], hp["target_update_interval"]) == (1, 1, 2000)
    assert (hp["exploration_initial_eps"], hp["exploration_final_eps"]) == (0.9, 0.0)
    assert hp["exploration_fraction"] == pytest.approx(250 / 300)
    assert hp["n_timesteps"] == 300 * EPISODE  # 300 episodes × 540 turns = 162 000


def test_dqn_family_configs_differ_only_by_env_kwargs():
    """A variant is a config field (MODEL.md §1): everything but env_kwargs equals sdqn.yml.

    SDQN+ (beyond the paper) is the exception: its own hyperparameters are the point of it.
    (tests/test_run_config.py checks that each file names sdqn.yml as its base and the exact values.)
    """

    def without_env_kwargs(algo: str) -> dict:
        hp = zoo.read_config(ROOT / "zoo_configs" / f"{algo}.yml", ENV_ID)
        return {k: v for k, v in hp.items() if k != "env_kwargs"}

    reference = without_env_kwargs("sdqn")
    for algo in (a for a in DQN_FAMILY if not a.startswith("sdqn_plus")):
        assert without_env_kwargs(algo) == reference, algo
    maskppo = without_env_kwargs("maskppo")
    assert (maskppo["callback"], maskppo["env_wrapper"]) == (reference["callback"], reference["env_wrapper"])
    assert maskppo["n_timesteps"] == reference["n_timesteps"] and maskppo["n_steps"] % EPISODE == 0


def test_register_is_idempotent_and_reaches_every_rl_zoo3_module():
    zoo.register()
    zoo.register()
    algos = rl_zoo3.utils.ALGOS
    assert algos is rl_zoo3.train.ALGOS is rl_zoo3.enjoy.ALGOS is rl_zoo3.exp_manager.ALGOS
    assert {a: algos[a] for a in ALGOS} == {a: zoo.ALGO_CLASSES[a] for a in ALGOS}
    assert algos["sdqn"] is MaskedSharedDQN and algos["dqn"] is IndependentDQN  # dqn = independent DQN
    assert algos["maskppo"] is MaskedObsPPO and algos["sb3dqn"] is DQN
    for name in zoo.ALGO_CLASSES:
        assert name in rl_zoo3.hyperparams_opt.HYPERPARAMS_SAMPLER
        assert name in rl_zoo3.hyperparams_opt.HYPERPARAMS_CONVERTER


def test_dqn_sampler_output_is_the_converted_trial_params():
    """rl-zoo3 re-creates a trial (--trial-id) with the converter: it must give the sampler's output."""
    params = {
        "learning_rate": 3e-3,
        "batch_size": 64,
        "buffer_size": 50_000,
        "target_update_interval": 1000,
        "exploration_fraction": 0.5,
        "gamma": 0.95,
        "net_width": 70,
    }
    sampled = zoo.sample_masked_dqn_params(optuna.trial.FixedTrial(params), 217, 1, {})
    assert sampled == zoo.convert_masked_dqn_params(params)
    assert sampled["policy_kwargs"] == {"net_arch": [70]} and "net_width" not in sampled
    ppo = zoo.convert_maskppo_params(
        {"one_minus_gamma": 0.01, "one_minus_gae_lambda": 0.05, "net_arch": "tiny", "activation_fn": "relu"}
    )
    assert ppo["policy_kwargs"]["features_extractor_class"].__name__ == "ObsKeysExtractor"


def test_unknown_algo_fails_before_writing_anything(tmp_path: Path):
    logs, tb = tmp_path / "logs", tmp_path / "tb"
    result = _run(_make("train", "ALGO=nope", f"LOG_DIR={logs}", f"TB_DIR={tb}"))
    assert result.returncode != 0
    assert "unknown ALGO 'nope'" in result.stderr
    assert all(algo in result.stderr for algo in ALGOS)
    assert not logs.exists() and not tb.exists()


def test_cli_rejects_unknown_algo_listing_ours(monkeypatch: pytest.MonkeyPatch, capsys):
    from sb3_sdqn import train

    monkeypatch.setattr(sys, "argv", ["sb3_sdqn.train"])
    with pytest.raises(SystemExit) as exit_info:
        train.main(["--algo", "nope", "--env", ENV_ID])
    assert exit_info.value.code != 0
    err = capsys.readouterr().err
    assert "invalid choice: 'nope'" in err and all(f"'{algo}'" in err for algo in ALGOS)


def test_train_warns_on_the_cli_when_the_budget_ends_before_learning_starts(tmp_path: Path):
    """`make train ALGO=sdqn N_TIMESTEPS=3000` would end before the YAML's learning_starts=10 000."""
    config = ["--conf-file", "zoo_configs/sdqn.yml", "-f", str(tmp_path), "--eval-freq", "-1"]
    result = _run(_zoo("sb3_sdqn.train", "sdqn", tmp_path, *config, "-n", "30", "--seed", "0"))
    _check(result)
    assert "n_timesteps=30 <= learning_starts=10000: this run takes no gradient step" in result.stderr
    assert (_run_dir(tmp_path, "sdqn") / f"{ENV_ID}.zip").is_file()  # the run itself still completes


# ---------------------------------------------------------------------- training runs
@pytest.mark.parametrize("algo", ALGOS)
def test_train_writes_model_and_tensorboard_metrics(runs: dict, algo: str):
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    _check(_train_result(runs, algo))
    run = _run_dir(runs["logs"], algo)
    assert (run / f"{ENV_ID}.zip").is_file()
    assert _zip_data(run / f"{ENV_ID}.zip")["num_timesteps"] >= TINY
    config = yaml.load((run / ENV_ID / "config.yml").read_text(), Loader=yaml.UnsafeLoader)
    # --env-kwargs override the YAML's key by key (mutual keeps equal_clusters)
    assert dict(config["env_kwargs"]) == {**EXPECTED_ENV_KWARGS[algo], **CLI_ENV_OVERRIDES.get(algo, {})}

    events = sorted((runs["tb"] / algo).rglob("events.out.tfevents.*"))
    assert events, f"no TensorBoard event file under {runs['tb'] / algo}"
    accumulator = EventAccumulator(str(events[0]), size_guidance={"scalars": 0, "histograms": 0})
    accumulator.Reload()
    tags = accumulator.Tags()
    assert set(tags["scalars"]) >= SCALAR_TAGS, sorted(tags["scalars"])
    assert HIST_TAG in tags["histograms"]
    throughput = [e.value for e in accumulator.Scalars("metrics/throughput_mb")]
    assert throughput and min(throughput) > 0
    invalid = [e.value for e in accumulator.Scalars("metrics/invalid_actions")]
    if algo == "sdqn_nomask":  # random actions over all 217 indices: most are outside the block
        assert min(invalid) > 0
    else:  # masked: an invalid action is never executed
        assert max(invalid) == 0
    sizes = accumulator.Histograms(HIST_TAG)[0].histogram_value
    assert sizes.min >= 0 and sizes.max <= 4  # cluster sizes 0..υ


@pytest.mark.parametrize("algo", ENJOY_ALGOS)
def test_enjoy_plays_the_saved_model_and_prints_throughput(runs: dict, algo: str):
    out = _check(_enjoy_result(runs, algo))
    assert f"{_run_dir(runs['logs'], algo, 2 if algo == MAKE_ALGO else 1)}/{ENV_ID}.zip" in out
    values = [float(v) for v in THROUGHPUT.findall(out)]
    assert len(values) == 1 and values[0] > 0  # one full episode played
    assert "Episode Length 540" in out
    if algo == MAKE_ALGO:  # `make enjoy` without ENJOY_STEPS
        assert "Playing one episode: 540 steps" in out


def test_enjoy_default_plays_one_episode_of_the_runs_own_config(runs: dict):
    """No -n: the episode length comes from the run's env (n_uavs=4, duration_s=20 → 20 × 4 turns)."""
    train, *play = runs["results"]["u4"]
    _check(train)
    out = _check(play[0])
    assert "Playing one episode: 80 steps" in out
    assert len(THROUGHPUT.findall(out)) == 1 and "Episode Length 80" in out


def test_episode_steps_reads_the_envs_own_length():
    from sb3_sdqn.enjoy import episode_steps

    assert episode_steps(gym.make(ENV_ID, n_uavs=4, n_users=8)) == 180 * 4  # 720, not the Makefile's old 540
    assert episode_steps(gym.make(ENV_ID, duration_s=10.0, step_s=0.5)) == 20 * 3
    assert episode_steps(gym.make("CartPole-v1")) == 500  # the registered max_episode_steps
    from toy_envs import ToyMaskedEnv

    assert episode_steps(ToyMaskedEnv()) is None  # neither: enjoy keeps rl-zoo3's -n default


def test_make_train_writes_every_artifact(runs: dict):
    """`make train` alone: final model, best model, checkpoints with replay buffers, config, TensorBoard."""
    out = _check(runs["results"]["make"][0])
    run = _run_dir(runs["logs"], MAKE_ALGO)
    for name in (f"{ENV_ID}.zip", "replay_buffer.pkl", "best_model.zip", "evaluations.npz"):
        assert (run / name).is_file(), name
    for steps in (300, 600):
        assert (run / f"rl_model_{steps}_steps.zip").is_file()
        assert (run / f"rl_model_replay_buffer_{steps}_steps.pkl").is_file()
    assert {p.name for p in (run / ENV_ID).iterdir()} >= {"config.yml", "args.yml", "command.txt"}
    assert list((runs["tb"] / MAKE_ALGO / ENV_ID).glob("MaskedSharedDQN_1/events.out.tfevents.*"))
    assert "Eval num_timesteps=300" in out


def test_make_train_resume_latest_continues_counters_and_buffer(runs: dict):
    out = _check(runs["results"]["make"][1])
    first = _run_dir(runs["logs"], MAKE_ALGO)
    assert f"Resuming from the latest checkpoint: {first}/rl_model_600_steps.zip" in out
    assert f"Loading checkpoint replay buffer {first}/rl_model_replay_buffer_600_steps.pkl" in out
    resumed = _run_dir(runs["logs"], MAKE_ALGO, 2)
    # 600 steps restored + 300 trained = the total budget N_TIMESTEPS=900 (not 600 + 900).
    assert _zip_data(resumed / f"{ENV_ID}.zip")["num_timesteps"] == 900
    assert (resumed / "rl_model_900_steps.zip").is_file()
    assert not (resumed / "rl_model_300_steps.zip").exists()  # counters continued: 600 + 300


def test_enjoy_animation_writes_a_gif(runs: dict):
    from PIL import Image

    out = _check(runs["results"]["dqn"][2])
    with Image.open(runs["gif"]) as gif:
        assert gif.n_frames == 1 + ANIMATION_TURNS // 3
        assert gif.size == (600, 600)
    assert f"written to {runs['gif']}" in out


def test_tune_runs_a_trial_in_the_named_study(runs: dict):
    _check(runs["results"]["tune"][0])
    storage = f"sqlite:///{runs['base'] / 'optuna.db'}"
    study = optuna.load_study(study_name=f"sdqn_{ENV_ID}", storage=storage)
    trials = study.get_trials(states=[optuna.trial.TrialState.COMPLETE])
    assert len(trials) == 1
    assert set(trials[0].params) == {
        "learning_rate",
        "batch_size",
        "buffer_size",
        "target_update_interval",
        "exploration_fraction",
        "gamma",
        "net_width",
    }


# ---------------------------------------------------------------------- in-process checks
def test_plain_maskable_ppo_trains_on_the_uav_env():
    """sb3-contrib's MaskablePPO, unchanged, learns on UAVNoma-v0 and acts only validly with masks."""
    env = gym.make(ENV_ID)
    model = MaskablePPO("MultiInputPolicy", env, n_steps=128, batch_size=64, n_epochs=1, seed=0, device="cpu")
    model.learn(256)
    assert model.num_timesteps >= 256
    obs, _ = env.reset(seed=1)
    for _ in range(60):
        masks = np.array(env.unwrapped.action_masks())
        action, _ = model.predict(obs, action_masks=masks, deterministic=True)
        obs, _, _, _, info = env.step(action)
        assert not info["invalid_action"]


def test_masked_obs_ppo_predict_takes_the_mask_from_the_observation():
    """Mask all actions but one in the observation: even an untrained model must pick it."""
    env = gym.make(ENV_ID)
    model = MaskedObsPPO("MultiInputPolicy", env, n_steps=64, batch_size=64, seed=0, device="cpu")
    obs, _ = env.reset(seed=0)
    for only in (0, 100, 216):
        mask = np.zeros_like(obs["action_mask"])
        mask[only] = 1
        for deterministic in (True, False):
            action, _ = model.predict({**obs, "action_mask": mask}, deterministic=deterministic)
            assert int(action) == only
    explicit = np.zeros_like(obs["action_mask"])
    explicit[5] = 1  # an explicit action_masks argument wins over the observation's
    assert int(model.predict({**obs, "action_mask": mask}, action_masks=explicit)[0]) == 5


def test_episode_info_reporter_prints_the_episode_sum(capsys: pytest.CaptureFixture):
    rename = {"delivered_mb": "tp"}
    env = EpisodeInfoReporter(gym.make(ENV_ID), sum_keys=["delivered_mb"], rename=rename, report=True)
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    done, steps = False, 0
    while not done:
        action = rng.choice(np.flatnonzero(env.unwrapped.action_masks()))
        _, _, terminated, truncated, info = env.step(action)
        done, steps = terminated or truncated, steps + 1
    assert steps == EPISODE
    printed = re.findall(r"^Episode tp: (\S+)$", capsys.readouterr().out, re.MULTILINE)
    # Σ_t R(t)·Δt over the episode = the env's cumulative throughput at the end.
    assert [float(v) for v in printed] == [pytest.approx(info["throughput_mb"], rel=1e-5)]
    with pytest.raises(ValueError, match="rename keys"):
        EpisodeInfoReporter(gym.make(ENV_ID), sum_keys=["delivered_mb"], rename={"sum_rate": "x"})


def test_cli_argument_rewrites():
    """enjoy: --animation adds an rgb_array env kwarg to the one --env-kwargs; tune: its defaults."""
    from sb3_sdqn.enjoy import RGB_ARRAY, enjoy_args
    from sb3_sdqn.tune import tune_args

    args, gif = enjoy_args(["--algo", "sdqn", "--env-kwargs", "fading:False", "--animation", "a.gif"])
    assert gif == "a.gif"
    assert args == ["--algo", "sdqn", "--env-kwargs", RGB_ARRAY, "fading:False", "--no-render"]
    assert enjoy_args(["--no-render"]) == (["--no-render"], None)
    args = tune_args(["--algo", "mutual", "--env", ENV_ID])
    assert args[args.index("--study-name") + 1] == f"mutual_{ENV_ID}"
    assert "--optimize-hyperparameters" in args and "--no-optim-plots" in args
    assert tune_args(["--study-name", "s", "-optimize", "--no-optim-plots"]) == [
        "--study-name",
        "s",
        "-optimize",
        "--no-optim-plots",
    ]


def test_latest_run_checkpoint_prefers_the_newest_run(tmp_path: Path):
    def fake_zip(path: Path) -> None:
        path.parent.mkdir(parents=True, exist_ok=True)
        with zipfile.ZipFile(path, "w") as archive:
            archive.writestr("data", "{}")

    fake_zip(tmp_path / "sdqn" / f"{ENV_ID}_1" / "rl_model_900_steps.zip")
    fake_zip(tmp_path / "sdqn" / f"{ENV_ID}_2" / "rl_model_300_steps.zip")
    (tmp_path / "sdqn" / f"{ENV_ID}_3").mkdir()  # a run killed before its first checkpoint
    (tmp_path / "sdqn" / f"{ENV_ID}_2" / "rl_model_600_steps.zip").write_bytes(b"truncated")
    found = zoo.latest_run_checkpoint(tmp_path, "sdqn", ENV_ID)
    assert found == tmp_path / "sdqn" / f"{ENV_ID}_2" / "rl_model_300_steps.zip"
    assert zoo.latest_run_checkpoint(tmp_path, "dqn", ENV_ID) is None
    buffer = found.with_name("rl_model_replay_buffer_300_steps.pkl")
    assert zoo.checkpoint_replay_buffer(found) is None  # no buffer saved next to it yet
    buffer.write_bytes(b"")
    assert zoo.checkpoint_replay_buffer(found) == buffer
    assert zoo.checkpoint_replay_buffer(found.with_name(f"{ENV_ID}.zip")) is None  # not a checkpoint

"""Bad input to `make train`, `python -m sb3_sdqn.train` and `sb3_sdqn.enjoy`: one line, exit 2, no files.

Each case asserts the message, the exit code, that stderr is that single line (no traceback) and
that no file or folder appeared. Most cases call the entry point in this process (the checks run
before rl-zoo3 starts); the ones that must be real processes (``make``, a failure inside rl-zoo3's
set-up, code that a malicious run folder would execute) run as subprocesses.
"""

from __future__ import annotations

import base64
import json
import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import cloudpickle
import pytest

from sb3_sdqn import enjoy, train

ROOT = Path(__file__).resolve().parents[1]
ENV_ID = "UAVNoma-v0"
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
TINY = ["-n", "200", "--eval-freq", "-1", "--seed", "0", "-params", "learning_starts:50", "buffer_size:500"]
CONF = ["--conf-file", str(ROOT / "zoo_configs" / "sdqn.yml")]


def _env() -> dict[str, str]:
    drop = {"MAKEFLAGS", "MFLAGS", "MAKELEVEL", "SB3_SDQN_REPORT", "SB3_SDQN_ANIMATION", "SB3_SDQN_TRACEBACK"}
    return {**{k: v for k, v in os.environ.items() if k not in drop}, "OMP_NUM_THREADS": "1"}


def _files(root: Path) -> set[Path]:
    return {p.relative_to(root) for p in root.rglob("*")}


@pytest.fixture(scope="module")
def trained(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """One tiny sdqn run (run folder with config, final model and checkpoints at 100 and 200)."""
    logs = tmp_path_factory.mktemp("trained") / "logs"
    cmd = [
        sys.executable,
        "-m",
        "sb3_sdqn.train",
        *COMMON,
        *CONF,
        "-f",
        str(logs),
        "--save-freq",
        "100",
        *TINY,
    ]
    result = subprocess.run(cmd, cwd=ROOT, env=_env(), capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr[-3000:]
    return logs


@pytest.fixture()
def work(tmp_path: Path, trained: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """A private copy of the trained logs (``work/logs``), the cwd, and ``sys.argv`` restored after."""
    shutil.copytree(trained, tmp_path / "logs")
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(sys, "argv", ["prog"])
    return tmp_path


def _in_process(main, args: list[str], capsys: pytest.CaptureFixture) -> tuple[int, str]:
    with pytest.raises(SystemExit) as exit_info:
        main(args)
    err = capsys.readouterr().err
    return exit_info.value.code, err


def _one_line(err: str, prog: str, message: str) -> None:
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith(f"{prog}: error: ") and message in lines[0], lines[0]
    assert "Traceback" not in err


def _model(work: Path) -> Path:
    return work / "logs" / "sdqn" / f"{ENV_ID}_1" / "rl_model_200_steps.zip"


def _truncated(work: Path) -> Path:
    path = work / "truncated.zip"
    path.write_bytes(_model(work).read_bytes()[:1000])
    return path


def _corrupt(work: Path) -> Path:
    raw = bytearray(_model(work).read_bytes())
    raw[200:260] = bytes(60)
    path = work / "corrupt.zip"
    path.write_bytes(bytes(raw))
    return path


def _yaml(work: Path, text: str) -> Path:
    path = work / "bad.yml"
    path.write_text(text)
    return path


# ---------------------------------------------------------------------- train
TRAIN_CASES = {
    "unknown algo": (lambda w: ["--algo", "nope"], "argument --algo: invalid choice: 'nope' (choose from"),
    "unknown env": (lambda w: ["--env", "Nope-v0"], "--env Nope-v0: Environment `Nope` doesn't exist"),
    "missing yaml": (lambda w: ["--conf-file", "missing.yml"], "--conf-file missing.yml: no such file"),
    "malformed yaml": (
        lambda w: ["--conf-file", str(_yaml(w, "UAVNoma-v0: {n_timesteps: [1,\n"))],
        "bad.yml: not valid YAML at line 2, column 1: expected the node content, but found '<stream end>'",
    ),
    "yaml without the env": (
        lambda w: ["--conf-file", str(_yaml(w, "CartPole-v1: {n_timesteps: 10}\n"))],
        "bad.yml: no section 'UAVNoma-v0' (or 'default'); it has ['CartPole-v1']",
    ),
    "yaml env_kwargs typo": (
        lambda w: [
            "--conf-file",
            str(_yaml(w, "UAVNoma-v0: {policy: MaskedDQNPolicy, env_kwargs: {n_uav: 4}}\n")),
        ],
        "env_kwargs {'n_uav': 4}: unknown config key(s) 'n_uav' (did you mean 'n_uavs'?)",
    ),
    "bad env_kwargs value": (
        lambda w: ["--env-kwargs", "n_uavs:0"],
        "env_kwargs {'n_uavs': 0}: n_uavs=0 is invalid: expected an integer ≥ 1",
    ),
    "impossible env_kwargs": (
        lambda w: ["--env-kwargs", "n_users:20"],
        "n_users=20 is invalid: expected at most n_uavs × max_users_per_uav = 12",
    ),
    "env_kwargs not python": (lambda w: ["--env-kwargs", "n_uavs:three"], "cannot evaluate 'three'"),
    "truncated zip": (
        lambda w: ["--trained-agent", str(_truncated(w))],
        "truncated.zip: not a readable zip (truncated or corrupt?)",
    ),
    "corrupt zip": (
        lambda w: ["--trained-agent", str(_corrupt(w))],
        "corrupt.zip: entry 'data' is unreadable (truncated or corrupt?): Bad CRC-32 for file 'data'",
    ),
    "missing zip": (lambda w: ["--trained-agent", "nope.zip"], "--trained-agent nope.zip: no such file"),
    "zip for another action space": (
        lambda w: ["--trained-agent", str(_model(w)), "--env-kwargs", "max_users_per_uav:2"],
        "the model was trained for action space Discrete(217), but the env's is Discrete(91)",
    ),
    "nothing to resume": (
        lambda w: ["--trained-agent", "latest", "-f", str(w / "empty")],
        "--trained-agent latest: no complete checkpoint",
    ),
    "log folder under a file": (
        lambda w: ["-f", str(_yaml(w, "") / "logs")],
        "bad.yml/logs: ",  # "--log-folder <tmp>/bad.yml/logs: <tmp>/bad.yml is not a folder"
    ),
    "tensorboard folder under a file": (
        lambda w: ["-tb", str(_yaml(w, "") / "tb")],
        "bad.yml is not a folder",
    ),
}


@pytest.mark.parametrize("case", list(TRAIN_CASES))
def test_train_bad_input(work: Path, capsys: pytest.CaptureFixture, case: str):
    make_args, message = TRAIN_CASES[case]
    extra = make_args(work)
    before = _files(work)
    args = [*COMMON, *CONF, "-f", str(work / "logs"), *TINY, *extra]  # later flags win
    code, err = _in_process(train.main, args, capsys)
    assert code == 2
    _one_line(err, "sb3_sdqn.train", message)
    assert _files(work) == before  # nothing written


def test_train_bad_input_in_a_real_process_leaves_no_run_folder(tmp_path: Path):
    """A hyperparameter that only the model rejects fails inside rl-zoo3's set-up, after it made the
    run folder: the folder is removed and the error is still one line with exit code 2."""
    logs, tb = tmp_path / "logs", tmp_path / "tb"
    cmd = [sys.executable, "-m", "sb3_sdqn.train", *COMMON, *CONF, "-f", str(logs), "-tb", str(tb), *TINY]
    result = subprocess.run(
        [*cmd, "loss:'l1'"], cwd=ROOT, env=_env(), capture_output=True, text=True, timeout=300
    )
    assert result.returncode == 2
    _one_line(result.stderr, "sb3_sdqn.train", "loss='l1': must be one of ['huber', 'mse']")
    assert not (logs / "sdqn" / f"{ENV_ID}_1").exists()
    assert _files(tmp_path) <= {Path("logs"), Path("logs/sdqn")}  # at most the empty parents rl-zoo3 made


def test_make_train_unknown_algo(tmp_path: Path):
    venv = Path(sys.prefix)
    cmd = ["make", "--no-print-directory", "-o", f"{venv}/.installed", f"VENV={venv}", "train", "ALGO=nope"]
    result = subprocess.run(
        [*cmd, f"LOG_DIR={tmp_path / 'logs'}", f"TB_DIR={tmp_path / 'tb'}"],
        cwd=ROOT, env=_env(), capture_output=True, text=True, timeout=60,
    )  # fmt: skip
    assert result.returncode == 2
    assert "unknown ALGO 'nope'; valid ALGOs (zoo_configs/*.yml): dqn maskppo mutual sdqn" in result.stderr
    assert result.stderr.count("\n") == 1 and list(tmp_path.iterdir()) == []


# ---------------------------------------------------------------------- enjoy
def _payload_zip(work: Path, marker: Path) -> None:
    """Plant a pickled payload (it creates ``marker`` when unpickled) in the run's final model."""
    model = work / "logs" / "sdqn" / f"{ENV_ID}_1" / f"{ENV_ID}.zip"
    with zipfile.ZipFile(model) as archive:
        members = {name: archive.read(name) for name in archive.namelist()}
    data = json.loads(members["data"])
    payload = type("Payload", (), {"__reduce__": lambda self: (open, (str(marker), "w"))})()
    data["notes"] = {
        ":type:": "<class 'Payload'>",
        ":serialized:": base64.b64encode(cloudpickle.dumps(payload)).decode(),
    }
    members["data"] = json.dumps(data).encode()
    with zipfile.ZipFile(model, "w") as archive:
        for name, content in members.items():
            archive.writestr(name, content)


ENJOY_CASES = {
    "unknown algo": (lambda w: ["--algo", "nope"], "argument --algo: invalid choice: 'nope'"),
    "no trained model": (
        lambda w: ["-f", str(w / "empty")],
        "no model to play for --algo sdqn --env UAVNoma-v0",
    ),
    "corrupt model": (
        lambda w: (_corrupt(w).replace(w / "logs" / "sdqn" / f"{ENV_ID}_1" / f"{ENV_ID}.zip"), [])[1],
        f"{ENV_ID}.zip: entry 'data' is unreadable (truncated or corrupt?): Bad CRC-32",
    ),
    "model for another action space": (
        lambda w: ["--env-kwargs", "max_users_per_uav:2"],
        "the model was trained for action space Discrete(217), but the env's is Discrete(91)",
    ),
    "bad env_kwargs": (lambda w: ["--env-kwargs", "access:'cdma'"], "access='cdma' is invalid"),
    "animation not a gif": (
        lambda w: ["--animation", "out.mp4"],
        "--animation out.mp4: expected a .gif path",
    ),
    "animation folder under a file": (
        lambda w: ["--animation", str(_yaml(w, "") / "out.gif")],
        "bad.yml is not a folder",
    ),
    "algo without a safe loader": (lambda w: ["--algo", "a2c"], "--algo a2c (A2C) has no safe loader"),
}


@pytest.mark.parametrize("case", list(ENJOY_CASES))
def test_enjoy_bad_input(work: Path, capsys: pytest.CaptureFixture, case: str):
    make_args, message = ENJOY_CASES[case]
    extra = make_args(work)
    before = _files(work)
    code, err = _in_process(enjoy.main, [*COMMON, "-f", str(work / "logs"), "-n", "10", *extra], capsys)
    assert code == 2
    _one_line(err, "sb3_sdqn.enjoy", message)
    assert _files(work) == before


def _enjoy_process(work: Path, *extra: str) -> subprocess.CompletedProcess:
    cmd = [sys.executable, "-m", "sb3_sdqn.enjoy", *COMMON, "-f", str(work / "logs"), "-n", "10", *extra]
    return subprocess.run(cmd, cwd=work, env=_env(), capture_output=True, text=True, timeout=300)


def test_enjoy_refuses_a_malicious_model_and_unsafe_load_would_run_it(work: Path):
    marker = work / "pwned"
    _payload_zip(work, marker)
    result = _enjoy_process(work)
    assert result.returncode == 2
    _one_line(result.stderr, "sb3_sdqn.enjoy", "refusing field 'notes': it is pickled (<class 'Payload'>)")
    assert not marker.exists()

    result = _enjoy_process(work, "--unsafe-load")  # the control: SB3's load unpickles it
    assert result.returncode == 0, result.stderr[-2000:]
    assert marker.exists()


def test_enjoy_refuses_a_run_folder_whose_yaml_runs_code(work: Path):
    marker = work / "pwned"
    config = work / "logs" / "sdqn" / f"{ENV_ID}_1" / ENV_ID / "config.yml"
    config.write_text(f"!!python/object/apply:os.system ['touch {marker}']\n")
    result = _enjoy_process(work)
    assert result.returncode == 2
    _one_line(result.stderr, "sb3_sdqn.enjoy", "config.yml: refusing a YAML tag that builds a Python object")
    assert not marker.exists()

    _enjoy_process(work, "--unsafe-load")  # the control: rl-zoo3's yaml.UnsafeLoader runs it
    assert marker.exists()

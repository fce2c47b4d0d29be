"""``python -m sb3_sdqn.train``: rl-zoo3's ``train`` with this project's algorithms registered.

Every flag is rl-zoo3's (``python -m sb3_sdqn.train --help``); this module only

- registers the algorithms (:func:`sb3_sdqn.zoo.register`) before rl-zoo3 builds its ``--algo``
  choices (so ``python -m rl_zoo3.train --algo sdqn`` cannot work, MODEL.md §10);
- swaps in :class:`sb3_sdqn.zoo.ExperimentManager` (rl-zoo3's, with the eval-env, checkpoint and
  resume fixes listed there);
- without ``--conf-file``, uses this project's YAML of ``--algo`` (:func:`sb3_sdqn.zoo.config_path`,
  installed with the package), where it has one; other algorithms keep rl-zoo3's own;
- accepts ``--trained-agent latest``: the newest complete checkpoint of ``--algo`` on ``--env``
  under ``--log-folder`` (its replay buffer is loaded with it);
- loads ``--trained-agent`` with the safe loader (:func:`sb3_sdqn.safe_load.load_safe`, nothing
  unpickled but the run's own replay buffer); ``--unsafe-load`` uses SB3's ``load`` instead;
- checks every input before anything is written (:func:`preflight`): ``--algo``, ``--env`` and
  ``--gym-packages``, the YAML, the ``env_kwargs`` (one ``gymnasium.make``), ``--trained-agent``
  (readable, same spaces) and the log folders (writable). Bad input gives one line on stderr
  (``sb3_sdqn.train: error: ...``), exit code 2 and no new files; a failure while rl-zoo3 sets the
  run up also removes the run folder it had created.

The env package is not imported here (``sb3_sdqn`` never imports ``envs``): pass
``--gym-packages envs``. Example (``--conf-file zoo_configs/sdqn.yml`` is the default)::

    python -m sb3_sdqn.train --algo sdqn --env UAVNoma-v0 --gym-packages envs \\
        -tb tb/sdqn --save-freq 16200 --save-replay-buffer
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import rl_zoo3.train
import rl_zoo3.utils

from sb3_sdqn import cli_checks, threads
from sb3_sdqn.cli_checks import CLIError
from sb3_sdqn.zoo import ExperimentManager, config_path, latest_run_checkpoint, register

PROG = "sb3_sdqn.train"
LATEST = "latest"
UNSAFE_FLAG = "--unsafe-load"


def resolve_latest(argv: Sequence[str]) -> list[str]:
    """Replace ``-i/--trained-agent latest`` by the newest complete checkpoint's path.

    :raises CLIError: when no complete checkpoint exists (nothing has been written yet).
    """
    parser = argparse.ArgumentParser(add_help=False, allow_abbrev=False)
    parser.add_argument("-i", "--trained-agent", default="")
    parser.add_argument("-f", "--log-folder", default="logs")
    parser.add_argument("--algo", default="ppo")
    parser.add_argument("--env", default="CartPole-v1")
    known, _ = parser.parse_known_args(argv)
    if known.trained_agent != LATEST:
        return list(argv)
    found = latest_run_checkpoint(known.log_folder, known.algo, known.env)
    if found is None:
        raise CLIError(
            f"--trained-agent latest: no complete checkpoint rl_model_<steps>_steps.zip under "
            f"{known.log_folder}/{known.algo}/{known.env}_*/ (train with --save-freq first)"
        )
    print(f"Resuming from the latest checkpoint: {found}")
    return [*argv, "--trained-agent", str(found)]  # argparse keeps the last occurrence


def with_default_config(argv: Sequence[str]) -> list[str]:
    """``argv`` plus ``--conf-file <this project's YAML of --algo>`` when it names none and one exists.

    Why: rl-zoo3's default is its own ``hyperparams/<algo>.yml``, which has no entry for this project's
    algorithms, so an installed package would need the repository's relative path.
    """
    parser = argparse.ArgumentParser(add_help=False, allow_abbrev=False)
    parser.add_argument("-conf", "--conf-file", default=None)
    parser.add_argument("--algo", default="ppo")
    known, _ = parser.parse_known_args(argv)
    path = config_path(known.algo)
    if known.conf_file is not None or not path.is_file():
        return list(argv)
    return [*argv, "--conf-file", str(path)]


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # type: ignore[override]
        raise CLIError(message)


def _store_dict(flag: str, values: list[str] | None) -> dict[str, Any] | None:
    """rl-zoo3's ``StoreDict`` parsing (``key:<python expression>``), errors as :class:`CLIError`."""
    if values is None:
        return None
    out: dict[str, Any] = {}
    for item in values:
        key, _, text = item.partition(":")
        try:
            out[key] = eval(text)  # rl-zoo3 evals these too: the user's own command line
        except Exception as e:
            raise CLIError(f"{flag} {item!r}: cannot evaluate {text!r}: {e}") from None
    return out


def parse_known(argv: Sequence[str]) -> argparse.Namespace:
    """The flags :func:`preflight` checks (rl-zoo3's names and defaults); the rest is left to rl-zoo3."""
    parser = _Parser(add_help=False, allow_abbrev=False)
    parser.add_argument("--algo", default="ppo")
    parser.add_argument("--env", default="CartPole-v1")
    parser.add_argument("-f", "--log-folder", default="logs")
    parser.add_argument("-tb", "--tensorboard-log", default="")
    parser.add_argument("-i", "--trained-agent", default="")
    parser.add_argument("-conf", "--conf-file", default=None)
    parser.add_argument("--gym-packages", nargs="+", default=[])
    parser.add_argument("--env-kwargs", nargs="+", default=None)
    parser.add_argument("--eval-env-kwargs", nargs="+", default=None)
    parser.add_argument("-params", "--hyperparams", nargs="+", default=None)
    known, _ = parser.parse_known_args(list(argv))
    for flag in ("env_kwargs", "eval_env_kwargs", "hyperparams"):
        setattr(known, flag, _store_dict("--" + flag.replace("_", "-"), getattr(known, flag)))
    return known


def preflight(argv: Sequence[str], unsafe: bool = False) -> argparse.Namespace:
    """Check the inputs of a training run before anything is written; raise :class:`CLIError`.

    Call after :func:`register` and :func:`resolve_latest`.
    """
    args = parse_known(argv)
    check_algo_and_env(args.algo, args.gym_packages, args.env)
    config = args.conf_file or str(Path(rl_zoo3.train.__file__).parent / "hyperparams" / f"{args.algo}.yml")
    section: dict[str, Any] = {}
    if config.endswith((".yml", ".yaml")):
        section = cli_checks.read_config(config, args.env)
    elif config.endswith(".py") and not Path(config).is_file():
        raise CLIError(f"--conf-file {config}: no such file")
    env_kwargs = args.env_kwargs if args.env_kwargs else dict(section.get("env_kwargs") or {})
    env = cli_checks.make_env(args.env, env_kwargs)
    try:
        if args.eval_env_kwargs:
            cli_checks.make_env(args.env, args.eval_env_kwargs, what="--eval-env-kwargs").close()
        cli_checks.check_writable_folder("--log-folder", args.log_folder)
        if args.tensorboard_log:
            cli_checks.check_writable_folder("--tensorboard-log", args.tensorboard_log)
        if args.trained_agent:
            algo_class = rl_zoo3.utils.ALGOS[args.algo]
            cli_checks.check_trained_agent(args.trained_agent, _allow_listed(algo_class), env, unsafe)
    finally:
        env.close()
    return args


def check_algo_and_env(algo: str, gym_packages: list[str], env_id: str) -> None:
    """A registered ALGO (argparse's wording) and an env id the gym packages register, or CLIError."""
    algos = list(rl_zoo3.utils.ALGOS)
    if algo not in algos:
        raise CLIError(
            f"argument --algo: invalid choice: {algo!r} (choose from {', '.join(map(repr, algos))})"
        )
    cli_checks.import_packages(gym_packages)
    _check_env_id(env_id)


def _check_env_id(env_id: str) -> None:
    import gymnasium as gym

    try:
        gym.spec(env_id)
    except gym.error.Error as e:
        raise CLIError(f"--env {env_id}: {e} (is its package in --gym-packages?)") from None


def _allow_listed(algo_class: type) -> type | None:
    from sb3_sdqn.safe_load import ALGORITHMS

    return algo_class if any(issubclass(algo_class, c) for c in ALGORITHMS) else None


def _train(argv: list[str]) -> None:
    unsafe = UNSAFE_FLAG in argv
    argv = [a for a in argv if a != UNSAFE_FLAG]
    register()
    argv = with_default_config(argv)
    if {"-h", "--help"} & set(argv):
        print(f"{PROG}: also --trained-agent latest and {UNSAFE_FLAG}; rl-zoo3's flags follow.\n")
    else:
        argv = resolve_latest(argv)
        args = preflight(argv, unsafe)
    rl_zoo3.train.ExperimentManager = ExperimentManager  # train() looks the class up in its module
    ExperimentManager.unsafe_load = unsafe
    sys.argv = [sys.argv[0], *argv]
    if {"-h", "--help"} & set(argv):
        rl_zoo3.train.train()
        return
    roots = [Path(args.log_folder) / args.algo] + (
        [Path(args.tensorboard_log)] if args.tensorboard_log else []
    )
    new = cli_checks.NewFiles(roots)
    try:
        rl_zoo3.train.train()
    except Exception as e:
        if ExperimentManager.training_started:  # keep the (complete) checkpoints written so far
            raise
        new.remove()  # a failed set-up (e.g. a hyperparameter the model rejects): leave nothing behind
        if os.environ.get(cli_checks.TRACEBACK_ENV_VAR, "") not in ("", "0"):
            raise
        raise CLIError(str(e) if isinstance(e, ValueError) else f"{type(e).__name__}: {e}") from None
    except BaseException:
        if not ExperimentManager.training_started:
            new.remove()
        raise


def main(argv: Sequence[str] | None = None) -> None:
    """Check the inputs, register, then run ``rl_zoo3.train.train()`` on ``argv`` (default: argv[1:])."""
    args = list(sys.argv[1:] if argv is None else argv)
    with threads.set_by_cli():  # rl-zoo3 sets torch's thread count from --num-threads: models keep it
        cli_checks.run_cli(PROG, lambda: _train(args))


if __name__ == "__main__":
    main()

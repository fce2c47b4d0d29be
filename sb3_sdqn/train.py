"""``python -m sb3_sdqn.train`` and :func:`run`: rl-zoo3's ``train`` with this project's algorithms.

A run's configuration takes one path. The CLI parses its flags once (:func:`parse_cli`: the
``--env-kwargs``, ``--eval-env-kwargs`` and ``-params`` strings become dicts there, and only there)
and calls :func:`run`, which Python callers such as the results campaign call with dicts directly.
:func:`run`

- registers the algorithms (:func:`sb3_sdqn.zoo.register`) before rl-zoo3 builds its ``--algo``
  choices (so ``python -m rl_zoo3.train --algo sdqn`` cannot work, MODEL.md §10);
- without ``conf_file`` (``--conf-file``), uses this project's YAML of the algorithm
  (:func:`sb3_sdqn.zoo.config_path`, installed with the package), where it has one; other
  algorithms keep rl-zoo3's own;
- accepts ``trained_agent="latest"`` (``--trained-agent latest``): the newest complete checkpoint of
  the algorithm on the env under the log folder (its replay buffer is loaded with it);
- loads ``--trained-agent`` with the safe loader (:func:`sb3_sdqn.safe_load.load_safe`, nothing
  unpickled but the run's own replay buffer); ``unsafe_load`` (``--unsafe-load``) uses SB3's ``load``;
- checks every input before anything is written (:func:`preflight`): the algorithm, the env and its
  gym packages, the config, the env (one ``gymnasium.make`` with the env training will get), the
  trained agent (readable, same spaces) and the log folders (writable). Bad input is one
  :class:`~sb3_sdqn.cli_checks.CLIError` naming the field (on the CLI: one line on stderr,
  ``sb3_sdqn.train: error: ...``, exit code 2) and no new files; a failure while rl-zoo3 sets the
  run up also removes the run folder it had created;
- runs rl-zoo3's ``train()`` on the plain flags, with :class:`sb3_sdqn.zoo.ExperimentManager` (the
  fixes listed there) given the dicts: the env is the config's ``env_kwargs`` with ``env_kwargs``
  merged over it key by key (:func:`sb3_sdqn.zoo.merge_env_kwargs`), the very env preflight made.

The env package is not imported here (``sb3_sdqn`` never imports ``envs``): pass
``--gym-packages envs``. Example (``--conf-file zoo_configs/sdqn.yml`` is the default)::

    python -m sb3_sdqn.train --algo sdqn --env UAVNoma-v0 --gym-packages envs \\
        -tb tb/sdqn --save-freq 16200 --save-replay-buffer

is, from Python::

    run("sdqn", "UAVNoma-v0", gym_packages=["envs"], tensorboard_log="tb/sdqn",
        extra_args=["--save-freq", "16200", "--save-replay-buffer"])
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import functools
import os
import sys
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import rl_zoo3.train
import rl_zoo3.utils

from sb3_sdqn import cli_checks, threads
from sb3_sdqn.cli_checks import CLIError
from sb3_sdqn.zoo import (
    ExperimentManager,
    Overrides,
    config_path,
    latest_run_checkpoint,
    merge_env_kwargs,
    read_config,
    register,
)

PROG = "sb3_sdqn.train"
LATEST = "latest"
UNSAFE_FLAG = "--unsafe-load"


@dataclass(frozen=True)
class RunConfig:
    """One training run: :func:`run`'s arguments. Defaults are rl-zoo3's.

    :param algo: the ALGO (``--algo``).
    :param env_id: the env id (``--env``).
    :param env_kwargs: env settings over the config's ``env_kwargs``, key by key (``--env-kwargs``).
    :param eval_env_kwargs: the eval env's settings (``--eval-env-kwargs``; empty: the training env).
    :param hyperparams: hyperparameters replacing the config's (``-params``).
    :param seed: ``--seed`` (-1: a random one).
    :param n_timesteps: ``-n/--n-timesteps`` (-1: the config's).
    :param log_folder: ``-f/--log-folder``.
    :param tensorboard_log: ``-tb/--tensorboard-log`` ("": none).
    :param conf_file: ``--conf-file`` (None: :func:`default_conf_file`).
    :param gym_packages: ``--gym-packages``, imported first (they register the env).
    :param trained_agent: ``-i/--trained-agent``: a zip to continue, or ``"latest"`` ("": none).
    :param unsafe_load: ``--unsafe-load``.
    :param extra_args: any other rl-zoo3 ``train`` flags, as on its command line.
    """

    algo: str
    env_id: str
    env_kwargs: Mapping[str, Any] = field(default_factory=dict)
    eval_env_kwargs: Mapping[str, Any] = field(default_factory=dict)
    hyperparams: Mapping[str, Any] = field(default_factory=dict)
    seed: int = -1
    n_timesteps: int = -1
    log_folder: str = "logs"
    tensorboard_log: str = ""
    conf_file: str | None = None
    gym_packages: Sequence[str] = ()
    trained_agent: str = ""
    unsafe_load: bool = False
    extra_args: Sequence[str] = ()

    def argv(self) -> list[str]:
        """The equivalent ``python -m sb3_sdqn.train`` command line (:func:`parse_cli` reads it back)."""
        return [
            *self.zoo_argv(self.conf_file),
            *_dict_flag("--env-kwargs", self.env_kwargs),
            *_dict_flag("--eval-env-kwargs", self.eval_env_kwargs),
            *_dict_flag("-params", self.hyperparams),
            *([UNSAFE_FLAG] if self.unsafe_load else []),
        ]

    def zoo_argv(self, conf_file: str | None) -> list[str]:
        """The flags rl-zoo3 parses itself: everything but the dicts (given as dicts) and our own flag."""
        argv = ["--algo", self.algo, "--env", self.env_id]
        if self.gym_packages:
            argv += ["--gym-packages", *self.gym_packages]
        if conf_file is not None:
            argv += ["--conf-file", str(conf_file)]
        argv += ["-f", str(self.log_folder)]
        if self.tensorboard_log:
            argv += ["-tb", str(self.tensorboard_log)]
        if self.trained_agent:
            argv += ["--trained-agent", str(self.trained_agent)]
        if self.seed != -1:
            argv += ["--seed", str(self.seed)]
        if self.n_timesteps != -1:
            argv += ["--n-timesteps", str(self.n_timesteps)]
        return [*argv, *self.extra_args]


def _dict_flag(flag: str, values: Mapping[str, Any]) -> list[str]:
    """rl-zoo3's ``key:<python expression>`` syntax, for a command line that a person pastes."""
    return [flag, *(f"{key}:{value!r}" for key, value in values.items())] if values else []


_OWNED_FLAGS = (
    "--algo", "--env", "-f", "--log-folder", "-tb", "--tensorboard-log", "-i", "--trained-agent",
    "-conf", "--conf-file", "--gym-packages", "--env-kwargs", "--eval-env-kwargs", "-params",
    "--hyperparams", "--seed", "-n", "--n-timesteps", UNSAFE_FLAG,
)  # fmt: skip
"""The flags that are :class:`RunConfig` fields, never ``extra_args``."""


def default_conf_file(algo: str) -> str | None:
    """This project's YAML of ``algo`` if it has one, else None (rl-zoo3's ``hyperparams/<algo>.yml``).

    Why: rl-zoo3's default has no entry for this project's algorithms, so an installed package would
    need the repository's relative path.
    """
    path = config_path(algo)
    return str(path) if path.is_file() else None


def run(algo: str, env_id: str, **options: Any) -> None:
    """Train ``algo`` on ``env_id`` through rl-zoo3; ``options`` are the other :class:`RunConfig` fields.

    :raises CLIError: for bad input (before anything is written), or for a failure while rl-zoo3 sets
        the run up (what it had written is removed; ``$SB3_SDQN_TRACEBACK`` re-raises the original).
    """
    run_config(RunConfig(algo, env_id, **options))


def run_config(config: RunConfig) -> None:
    """:func:`run` on a :class:`RunConfig`."""
    register()
    config = _resolved(config)
    preflight(config)
    argv = config.zoo_argv(config.conf_file or default_conf_file(config.algo))
    overrides = Overrides(config.env_kwargs, config.eval_env_kwargs, config.hyperparams, config.unsafe_load)
    roots = [Path(config.log_folder) / config.algo]
    roots += [Path(config.tensorboard_log)] if config.tensorboard_log else []
    manager = functools.partial(ExperimentManager, overrides=overrides)  # rl-zoo3's train() makes it
    ExperimentManager.training_started = False
    with (
        threads.set_by_cli(),  # rl-zoo3 sets torch's thread count from --num-threads: models keep it
        _replaced(rl_zoo3.train, "ExperimentManager", manager),
        _replaced(sys, "argv", [sys.argv[0], *argv]),
    ):
        _train(roots)


def _resolved(config: RunConfig) -> RunConfig:
    """``config`` with its dicts checked (and copied), and ``trained_agent="latest"`` found."""
    changes: dict[str, Any] = {}
    for name, flag in (("env_kwargs", "--env-kwargs"), ("eval_env_kwargs", "--eval-env-kwargs")):
        changes[name] = _checked_dict(flag, getattr(config, name))
    changes["hyperparams"] = _checked_dict("-params", config.hyperparams)
    for arg in config.extra_args:
        name = str(arg).partition("=")[0]
        if name.startswith("-") and any(
            owned == name or (name.startswith("--") and len(name) > 2 and owned.startswith(name))
            for owned in _OWNED_FLAGS
        ):  # an abbreviation too: rl-zoo3's parser would take it and the field would be ignored
            raise CLIError(f"{name} in extra_args: give it as run()'s own argument (flag {name} in full)")
    if config.trained_agent == LATEST:
        found = latest_run_checkpoint(config.log_folder, config.algo, config.env_id)
        if found is None:
            raise CLIError(
                f"--trained-agent latest: no complete checkpoint rl_model_<steps>_steps.zip under "
                f"{config.log_folder}/{config.algo}/{config.env_id}_*/ (train with --save-freq first)"
            )
        print(f"Resuming from the latest checkpoint: {found}")
        changes["trained_agent"] = str(found)
    return dataclasses.replace(config, **changes)


def _checked_dict(flag: str, values: Any) -> dict[str, Any]:
    if values is None:
        return {}
    if not isinstance(values, Mapping) or not all(isinstance(key, str) for key in values):
        raise CLIError(f"{flag} {values!r}: expected a mapping of names to values")
    return dict(values)


@contextlib.contextmanager
def _replaced(owner: Any, name: str, value: Any) -> Iterator[None]:
    saved = getattr(owner, name)
    setattr(owner, name, value)
    try:
        yield
    finally:
        setattr(owner, name, saved)


def _train(roots: list[Path]) -> None:
    """``rl_zoo3.train.train()``; a failure during its set-up removes what it wrote under ``roots``."""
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


def parse_cli(argv: Sequence[str]) -> RunConfig:
    """The :class:`RunConfig` of a ``python -m sb3_sdqn.train`` command line (rl-zoo3's flag names).

    The :class:`RunConfig` fields are parsed here; every other flag goes to ``extra_args`` as it is.
    """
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
    parser.add_argument("--seed", type=int, default=-1)
    parser.add_argument("-n", "--n-timesteps", type=int, default=-1)
    parser.add_argument(UNSAFE_FLAG, action="store_true")
    known, rest = parser.parse_known_args(list(argv))
    return RunConfig(
        known.algo,
        known.env,
        env_kwargs=_store_dict("--env-kwargs", known.env_kwargs) or {},
        eval_env_kwargs=_store_dict("--eval-env-kwargs", known.eval_env_kwargs) or {},
        hyperparams=_store_dict("--hyperparams", known.hyperparams) or {},
        seed=known.seed,
        n_timesteps=known.n_timesteps,
        log_folder=known.log_folder,
        tensorboard_log=known.tensorboard_log,
        conf_file=known.conf_file,
        gym_packages=tuple(known.gym_packages),
        trained_agent=known.trained_agent,
        unsafe_load=known.unsafe_load,
        extra_args=tuple(rest),
    )


def preflight(config: RunConfig) -> dict[str, Any]:
    """Check the inputs of a training run before anything is written; raise :class:`CLIError`.

    Call after :func:`register`, with ``trained_agent`` resolved (not ``"latest"``).

    :returns: the env training will get: the config's ``env_kwargs`` merged with ``env_kwargs``.
    """
    check_algo_and_env(config.algo, list(config.gym_packages), config.env_id)
    conf_file = config.conf_file or default_conf_file(config.algo)
    if conf_file is None:  # rl-zoo3's own hyperparams/<algo>.yml
        conf_file = str(Path(rl_zoo3.train.__file__).parent / "hyperparams" / f"{config.algo}.yml")
    section = read_config(conf_file, config.env_id)
    env_kwargs = merge_env_kwargs(section.get("env_kwargs"), config.env_kwargs)
    env = cli_checks.make_env(config.env_id, env_kwargs)
    try:
        if config.eval_env_kwargs:
            cli_checks.make_env(config.env_id, config.eval_env_kwargs, what="--eval-env-kwargs").close()
        cli_checks.check_writable_folder("--log-folder", config.log_folder)
        if config.tensorboard_log:
            cli_checks.check_writable_folder("--tensorboard-log", config.tensorboard_log)
        if config.trained_agent:
            algo_class = rl_zoo3.utils.ALGOS[config.algo]
            cli_checks.check_trained_agent(
                config.trained_agent, _allow_listed(algo_class), env, config.unsafe_load
            )
    finally:
        env.close()
    return env_kwargs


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


def _help(argv: list[str]) -> None:
    print(f"{PROG}: also --trained-agent latest and {UNSAFE_FLAG}; rl-zoo3's flags follow.\n")
    register()
    with _replaced(sys, "argv", [sys.argv[0], *(a for a in argv if a != UNSAFE_FLAG)]):
        rl_zoo3.train.train()  # argparse prints the help and exits


def main(argv: Sequence[str] | None = None) -> None:
    """``run`` on a command line (default: ``sys.argv[1:]``): :func:`parse_cli`, then :func:`run_config`."""
    args = list(sys.argv[1:] if argv is None else argv)
    if {"-h", "--help"} & set(args):
        cli_checks.run_cli(PROG, lambda: _help(args))
    else:
        cli_checks.run_cli(PROG, lambda: run_config(parse_cli(args)))


if __name__ == "__main__":
    main()

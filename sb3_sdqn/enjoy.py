"""``python -m sb3_sdqn.enjoy``: rl-zoo3's ``enjoy`` with this project's algorithms registered.

On top of rl-zoo3's flags (``--help``) it prints each episode's sums of the ``info`` keys that the
run's ``EpisodeInfoReporter`` env wrapper names (for UAVNoma-v0: ``Episode throughput_mb: ...``).
Without ``-n/--n-timesteps`` it plays one whole episode of the run's own env config (the env's
``episode_length``, e.g. 180 s × U UAVs turns for UAVNoma-v0, or its ``max_episode_steps``) instead
of rl-zoo3's 1000 steps. It takes one flag of its own:

``--animation PATH.gif``
    record the first episode (or the part played, if ``-n`` ends it early) as a GIF; the env is made
    with ``render_mode="rgb_array"``.

``--unsafe-load``
    load the model with SB3's ``load`` and let rl-zoo3 read the run folder as it does. By default the
    zip is read by the safe loader (:func:`sb3_sdqn.safe_load.load_safe`: nothing in it is unpickled)
    and the run folder is checked first (:func:`sb3_sdqn.cli_checks.check_run_folder`: no Python
    YAML tags, no ``eval``'d ``normalize``, wrappers from trusted packages only, no pickles), because
    a model shared by someone else can otherwise run their code. Use it only for files you trust.

Every input is checked before the episode starts (algorithm, env, run folder and model, that the
model's action space is the env's, the animation folder); bad input is one line on stderr
(``sb3_sdqn.enjoy: error: ...``) and exit code 2.

The env played is the run's own: the ``env_kwargs`` of its ``config.yml`` (the env it was trained
on), then those of its ``args.yml`` (the training command line's) and ``--env-kwargs`` merged over
them key by key (:func:`sb3_sdqn.zoo.merge_env_kwargs`). rl-zoo3's ``enjoy`` would instead *replace*
the config's with ``args.yml``'s, so a run trained with ``--env-kwargs`` would be played without its
YAML's ``env_kwargs``; here rl-zoo3 builds the env from the merged dict that the checks used.

``--no-render`` is always passed (rl-zoo3 would otherwise open a "human" window). Example::

    python -m sb3_sdqn.enjoy --algo sdqn --env UAVNoma-v0 --gym-packages envs -f logs \\
        --deterministic --animation sdqn.gif
"""

from __future__ import annotations

import argparse
import contextlib
import io
import os
import sys
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

import rl_zoo3.enjoy
import rl_zoo3.utils
from huggingface_sb3 import EnvironmentName

from sb3_sdqn import cli_checks, threads
from sb3_sdqn.cli_checks import CLIError
from sb3_sdqn.train import UNSAFE_FLAG, _allow_listed, _Parser, _store_dict, check_algo_and_env
from sb3_sdqn.wrappers import ANIMATION_ENV_VAR, REPORT_ENV_VAR
from sb3_sdqn.zoo import merge_env_kwargs, register, safe_loading

PROG = "sb3_sdqn.enjoy"

RGB_ARRAY = "render_mode:'rgb_array'"  # rl-zoo3's StoreDict syntax: key:<python expression>


def enjoy_args(argv: Sequence[str]) -> tuple[list[str], str | None]:
    """Split off ``--animation``; return rl-zoo3's arguments and the animation path (or None)."""
    parser = argparse.ArgumentParser(add_help=False, allow_abbrev=False)
    parser.add_argument("--animation", default=None)
    known, rest = parser.parse_known_args(argv)
    if known.animation is not None:
        if "--env-kwargs" in rest:  # a repeated --env-kwargs would replace the first: merge into it
            at = rest.index("--env-kwargs") + 1
            rest = [*rest[:at], RGB_ARRAY, *rest[at:]]
        else:
            rest = [*rest, "--env-kwargs", RGB_ARRAY]
    if "--no-render" not in rest:
        rest.append("--no-render")
    return rest, known.animation


def episode_steps(env: Any) -> int | None:
    """Steps in one episode of ``env`` (a ``gymnasium.make`` env), or None when the env does not say.

    The env's own ``episode_length`` (episodes of a fixed length, as UAVNoma-v0's), else the
    registered ``max_episode_steps`` (an upper bound: the episode may end earlier).
    """
    length = getattr(env.unwrapped, "episode_length", None)
    if length is None and env.spec is not None:
        length = env.spec.max_episode_steps
    return None if length is None else int(length)


def preflight(argv: Sequence[str], animation: str | None, unsafe: bool) -> tuple[int | None, dict[str, Any]]:
    """Check an ``enjoy`` run's inputs (after :func:`register`); raise :class:`CLIError`.

    :returns: the steps in one episode of the run's env (:func:`episode_steps`), or None; and the
        run's env (module docstring), the one checked against the model.
    """
    parser = _Parser(add_help=False, allow_abbrev=False)
    parser.add_argument("--algo", default="ppo")
    parser.add_argument("--env", default="CartPole-v1")
    parser.add_argument("-f", "--folder", default="rl-trained-agents")
    parser.add_argument("--exp-id", type=int, default=0)
    parser.add_argument("--load-best", action="store_true")
    parser.add_argument("--load-checkpoint", type=int, default=None)
    parser.add_argument("--load-last-checkpoint", action="store_true")
    parser.add_argument("--gym-packages", nargs="+", default=[])
    parser.add_argument("--env-kwargs", nargs="+", default=None)
    parser.add_argument("--reward-log", default="")
    args, _ = parser.parse_known_args(list(argv))
    check_algo_and_env(args.algo, args.gym_packages, args.env)
    algo_class = rl_zoo3.utils.ALGOS[args.algo]
    if not unsafe and _allow_listed(algo_class) is None:
        raise CLIError(
            f"--algo {args.algo} ({algo_class.__name__}) has no safe loader; pass {UNSAFE_FLAG} "
            "(UNSAFE_LOAD=1) only if you trust the model file"
        )
    env_name = EnvironmentName(args.env)
    try:
        with contextlib.redirect_stdout(io.StringIO()):  # its "Loading latest experiment" note comes later
            _, model_path, log_path = rl_zoo3.utils.get_model_path(
                args.exp_id,
                args.folder,
                args.algo,
                env_name,
                args.load_best,
                args.load_checkpoint,
                args.load_last_checkpoint,
            )
    except (AssertionError, ValueError) as e:
        raise CLIError(
            f"no model to play for --algo {args.algo} --env {args.env} in {args.folder}: {e}"
        ) from None
    stats_path = Path(log_path) / env_name
    config = cli_checks.read_run_config(stats_path) if unsafe else cli_checks.check_run_folder(stats_path)
    trained_cli: dict[str, Any] = {}
    run_args = stats_path / "args.yml"
    if run_args.is_file():
        saved = cli_checks.read_run_yaml(run_args, trusted=unsafe) or {}
        if isinstance(saved, dict) and isinstance(saved.get("env_kwargs"), dict):
            trained_cli = saved["env_kwargs"]
    env_kwargs = merge_env_kwargs(
        config.get("env_kwargs"), trained_cli, _store_dict("--env-kwargs", args.env_kwargs)
    )
    env = cli_checks.make_env(args.env, env_kwargs)
    try:
        cli_checks.check_trained_agent(model_path, _allow_listed(algo_class), env, unsafe)
        steps = episode_steps(env)
    finally:
        env.close()
    if animation is not None:
        if Path(animation).suffix.lower() != ".gif":
            raise CLIError(f"--animation {animation}: expected a .gif path")
        cli_checks.check_writable_folder("--animation", Path(animation).parent)
    if args.reward_log:
        cli_checks.check_writable_folder("--reward-log", args.reward_log)
    return steps, env_kwargs


@contextlib.contextmanager
def building_env_with(env_kwargs: dict[str, Any]) -> Iterator[None]:
    """While active, rl-zoo3's ``enjoy`` builds its env with ``env_kwargs`` (not its own merge)."""
    original = rl_zoo3.enjoy.create_test_env

    def create_test_env(*args: Any, **kwargs: Any) -> Any:
        if "env_kwargs" not in kwargs:  # rl-zoo3 2.9 passes it by name
            raise RuntimeError("rl_zoo3.enjoy no longer passes env_kwargs= to create_test_env")
        return original(*args, **{**kwargs, "env_kwargs": dict(env_kwargs)})

    rl_zoo3.enjoy.create_test_env = create_test_env
    try:
        yield
    finally:
        rl_zoo3.enjoy.create_test_env = original


def _enjoy(argv: list[str]) -> None:
    unsafe = UNSAFE_FLAG in argv
    args, animation = enjoy_args([a for a in argv if a != UNSAFE_FLAG])
    register()
    building_env: contextlib.AbstractContextManager[None] = contextlib.nullcontext()
    if {"-h", "--help"} & set(args):
        print(
            f"sb3_sdqn.enjoy: also --animation PATH.gif (record the first episode) and {UNSAFE_FLAG} "
            "(SB3's unpickling load, for trusted files); rl-zoo3's flags follow.\n"
        )
    else:
        steps, env_kwargs = preflight(args, animation, unsafe)
        building_env = building_env_with(env_kwargs)
        if steps is not None and not {"-n", "--n-timesteps"} & set(args):
            print(f"Playing one episode: {steps} steps (-n/--n-timesteps to change)")
            args = [*args, "--n-timesteps", str(steps)]
    os.environ[REPORT_ENV_VAR] = "1"
    if animation is not None:
        os.environ[ANIMATION_ENV_VAR] = animation
    sys.argv = [sys.argv[0], *args]
    with safe_loading(enabled=not unsafe), building_env:
        rl_zoo3.enjoy.enjoy()


def main(argv: Sequence[str] | None = None) -> None:
    """Check the inputs, register, then run ``rl_zoo3.enjoy.enjoy()`` on ``argv`` (default: argv[1:])."""
    args = list(sys.argv[1:] if argv is None else argv)
    with threads.set_by_cli():  # rl-zoo3 sets torch's thread count from --num-threads: models keep it
        cli_checks.run_cli(PROG, lambda: _enjoy(args))


if __name__ == "__main__":
    main()

"""``python -m sb3_sdqn.train``: rl-zoo3's ``train`` with this project's algorithms registered.

Every flag is rl-zoo3's (``python -m sb3_sdqn.train --help``); this module only

- registers the algorithms (:func:`sb3_sdqn.zoo.register`) before rl-zoo3 builds its ``--algo``
  choices (so ``python -m rl_zoo3.train --algo sdqn`` cannot work, DESIGN §10);
- swaps in :class:`sb3_sdqn.zoo.ExperimentManager` (rl-zoo3's, with the eval-env, checkpoint and
  resume fixes listed there);
- accepts ``--trained-agent latest``: the newest complete checkpoint of ``--algo`` on ``--env``
  under ``--log-folder`` (its replay buffer is loaded with it).

The env package is not imported here (``sb3_sdqn`` never imports ``envs``): pass
``--gym-packages envs``. Example::

    python -m sb3_sdqn.train --algo sdqn --env UAVNoma-v0 --gym-packages envs \\
        --conf-file zoo_configs/sdqn.yml -tb tb/sdqn --save-freq 16200 --save-replay-buffer
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

import rl_zoo3.train

from sb3_sdqn.zoo import ExperimentManager, latest_run_checkpoint, register

LATEST = "latest"


def resolve_latest(argv: Sequence[str]) -> list[str]:
    """Replace ``-i/--trained-agent latest`` by the newest complete checkpoint's path.

    :raises SystemExit: when no complete checkpoint exists (nothing has been written yet).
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
        raise SystemExit(
            f"--trained-agent latest: no complete checkpoint rl_model_<steps>_steps.zip under "
            f"{known.log_folder}/{known.algo}/{known.env}_*/ (train with --save-freq first)"
        )
    print(f"Resuming from the latest checkpoint: {found}")
    return [*argv, "--trained-agent", str(found)]  # argparse keeps the last occurrence


def main(argv: Sequence[str] | None = None) -> None:
    """Register, then run ``rl_zoo3.train.train()`` on ``argv`` (default: ``sys.argv[1:]``)."""
    args = resolve_latest(sys.argv[1:] if argv is None else argv)
    register()
    rl_zoo3.train.ExperimentManager = ExperimentManager  # train() looks the class up in its module
    sys.argv = [sys.argv[0], *args]
    rl_zoo3.train.train()


if __name__ == "__main__":
    main()

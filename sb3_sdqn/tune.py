"""``python -m sb3_sdqn.tune``: ``sb3_sdqn.train`` with ``--optimize-hyperparameters`` (Optuna).

Adds, unless given: ``-optimize``, ``--study-name <algo>_<env>`` (fixed per algorithm, so every
process or machine pointed at the same ``--storage`` joins one study) and ``--no-optim-plots``
(headless). Every other flag is rl-zoo3's, e.g.::

    python -m sb3_sdqn.tune --algo sdqn --env UAVNoma-v0 --gym-packages envs \\
        --conf-file zoo_configs/sdqn.yml --storage sqlite:///logs/optuna.db --n-trials 10
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from sb3_sdqn import train


def tune_args(argv: Sequence[str]) -> list[str]:
    """``argv`` plus the defaults above."""
    parser = argparse.ArgumentParser(add_help=False, allow_abbrev=False)
    parser.add_argument("--algo", default="ppo")
    parser.add_argument("--env", default="CartPole-v1")
    parser.add_argument("--study-name", default=None)
    known, _ = parser.parse_known_args(argv)
    args = list(argv)
    if not {"-optimize", "--optimize-hyperparameters"} & set(args):
        args.append("--optimize-hyperparameters")
    if known.study_name is None:
        args += ["--study-name", f"{known.algo}_{known.env}"]
    if "--no-optim-plots" not in args:
        args.append("--no-optim-plots")
    return args


def main(argv: Sequence[str] | None = None) -> None:
    """Run ``sb3_sdqn.train.main`` on :func:`tune_args` of ``argv`` (default: ``sys.argv[1:]``)."""
    train.main(tune_args(sys.argv[1:] if argv is None else argv))


if __name__ == "__main__":
    main()

"""``python -m sb3_sdqn.enjoy``: rl-zoo3's ``enjoy`` with this project's algorithms registered.

On top of rl-zoo3's flags (``--help``) it prints each episode's sums of the ``info`` keys that the
run's ``EpisodeInfoReporter`` env wrapper names (for UAVNoma-v0: ``Episode throughput_mb: ...``),
and takes one flag of its own:

``--animation PATH.gif``
    record the first episode (or the part played, if ``-n`` ends it early) as a GIF; the env is made
    with ``render_mode="rgb_array"``.

``--no-render`` is always passed (rl-zoo3 would otherwise open a "human" window). Example::

    python -m sb3_sdqn.enjoy --algo sdqn --env UAVNoma-v0 --gym-packages envs -f logs \\
        -n 540 --deterministic --animation sdqn.gif
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Sequence

import rl_zoo3.enjoy

from sb3_sdqn.wrappers import ANIMATION_ENV_VAR, REPORT_ENV_VAR
from sb3_sdqn.zoo import register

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


def main(argv: Sequence[str] | None = None) -> None:
    """Register, then run ``rl_zoo3.enjoy.enjoy()`` on ``argv`` (default: ``sys.argv[1:]``)."""
    args, animation = enjoy_args(sys.argv[1:] if argv is None else argv)
    if {"-h", "--help"} & set(args):
        print("sb3_sdqn.enjoy also takes --animation PATH.gif (records the first episode).\n")
    os.environ[REPORT_ENV_VAR] = "1"
    if animation is not None:
        os.environ[ANIMATION_ENV_VAR] = animation
    register()
    sys.argv = [sys.argv[0], *args]
    rl_zoo3.enjoy.enjoy()


if __name__ == "__main__":
    main()

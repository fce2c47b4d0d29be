"""Torch's CPU thread count for this project's models: one thread unless told otherwise.

Why: the paper's network is tiny (15→70→217, batch 128), so torch's default of one thread per core
only adds synchronisation: the README's Python example took 80 s with the default threads and
19.5 s with one (2-core machine), and the CLIs always ran with ``--num-threads 1``. So
``MaskedSharedDQN``, ``IndependentDQN`` and ``MaskedObsPPO`` take ``num_threads``:

- ``None`` (default): one thread on a CPU device; on a GPU, torch's setting is left alone. Inside
  the CLIs (``python -m sb3_sdqn.train/enjoy/tune``, :func:`set_by_cli`) rl-zoo3 has already set
  the count from ``--num-threads``, which is kept.
- ``n ≥ 1``: ``torch.set_num_threads(n)``.
- ``-1``: leave torch's thread count as it is (rl-zoo3's ``--num-threads -1``).

It is applied when the model is built and when it is loaded (``_setup_model``), and it is not
saved in the zip: the thread count belongs to the machine, not to the model.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator
from typing import Any

import torch as th

KEEP = -1
"""``num_threads`` value that leaves torch's thread count as it is."""

_cli_sets_threads = False


@contextlib.contextmanager
def set_by_cli() -> Iterator[None]:
    """While active, ``num_threads=None`` keeps torch's count (the CLI set it from ``--num-threads``)."""
    global _cli_sets_threads
    saved, _cli_sets_threads = _cli_sets_threads, True
    try:
        yield
    finally:
        _cli_sets_threads = saved


def check_num_threads(num_threads: Any) -> int | None:
    """``num_threads`` if it is None, -1 or an int ≥ 1; else ValueError naming the value."""
    if num_threads is None or (
        isinstance(num_threads, int)
        and not isinstance(num_threads, bool)
        and (num_threads >= 1 or num_threads == KEEP)
    ):
        return num_threads
    raise ValueError(
        f"num_threads={num_threads!r}: expected None (one thread on a CPU device), an int ≥ 1, "
        f"or {KEEP} (leave torch's thread count as it is)"
    )


def apply_num_threads(num_threads: int | None, device: th.device) -> None:
    """Set torch's intra-op thread count as ``num_threads`` says (module docstring) for ``device``."""
    num_threads = check_num_threads(num_threads)
    if num_threads is None:
        num_threads = KEEP if _cli_sets_threads or th.device(device).type != "cpu" else 1
    if num_threads != KEEP and th.get_num_threads() != num_threads:
        th.set_num_threads(num_threads)

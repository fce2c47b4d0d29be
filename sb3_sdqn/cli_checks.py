"""Input checks for ``python -m sb3_sdqn.train`` / ``enjoy``: bad input fails early with one clear line.

Why: rl-zoo3 checks little and late. A missing YAML, a typo in ``env_kwargs``, a truncated zip or an
unwritable log folder surface as a traceback after it has already created the run folder. Here every
input is checked before rl-zoo3 writes anything; a failure is a :class:`CLIError` that the entry
points print as one line on stderr (``<prog>: error: <message>``) with exit code 2
(:func:`run_cli`), and :class:`NewFiles` removes what a failed start left behind.

``enjoy`` opens a run folder that may come from someone else. rl-zoo3 reads its ``config.yml`` and
``args.yml`` with ``yaml.UnsafeLoader`` (a YAML tag can construct any Python object), ``eval``s a
string ``normalize`` entry, imports the ``env_wrapper`` classes the config names and unpickles
``vecnormalize.pkl``. :func:`check_run_folder` refuses all of that unless the user opts out.
"""

from __future__ import annotations

import collections
import contextlib
import importlib
import os
import shutil
import sys
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any, NoReturn

import yaml

from sb3_sdqn.safe_load import SafeLoadError, load_safe

TRACEBACK_ENV_VAR = "SB3_SDQN_TRACEBACK"
"""Set to ``1`` to re-raise unexpected errors with their traceback (for debugging)."""

TRUSTED_MODULES = ("sb3_sdqn.", "stable_baselines3.", "sb3_contrib.", "rl_zoo3.", "gymnasium.wrappers.")
"""Module prefixes a run folder's ``env_wrapper`` / ``vec_env_wrapper`` / ``callback`` entries may name."""


class CLIError(Exception):
    """Bad command-line input; the message is the one line printed."""


# ---------------------------------------------------------------------- running an entry point
def fail(prog: str, message: str, code: int = 2) -> NoReturn:
    """Print ``<prog>: error: <message>`` (one line) on stderr and exit with ``code``."""
    print(f"{prog}: error: {' '.join(str(message).split())}", file=sys.stderr, flush=True)
    raise SystemExit(code)


def run_cli(prog: str, body: Callable[[], None]) -> None:
    """Run ``body``; a :class:`CLIError` (or a ``SafeLoadError``) becomes one line and exit code 2.

    Any other exception is also reported as one line (exit code 1) unless ``$SB3_SDQN_TRACEBACK``
    is set, which re-raises it with its traceback. ``KeyboardInterrupt`` exits with 130.
    """
    try:
        body()
    except (CLIError, SafeLoadError) as e:
        fail(prog, str(e))
    except KeyboardInterrupt:
        fail(prog, "interrupted", 130)
    except SystemExit:
        raise
    except Exception as e:
        if os.environ.get(TRACEBACK_ENV_VAR, "") not in ("", "0"):
            raise
        fail(prog, f"{type(e).__name__}: {e} (set {TRACEBACK_ENV_VAR}=1 for the traceback)", 1)


class NewFiles:
    """Remove what was created under ``roots`` since construction (the output of a failed start).

    For a root that existed, its new entries are removed; for one that did not, the new folder on
    the way to it under its nearest existing ancestor. Nothing that existed before is touched.
    """

    def __init__(self, roots: Iterable[str | os.PathLike]) -> None:
        self.before: list[tuple[Path, Path, set[str]]] = []  # (root, nearest existing ancestor, its entries)
        for root in roots:
            root = Path(root).absolute()
            anchor = root
            while not anchor.exists() and anchor.parent != anchor:
                anchor = anchor.parent
            entries = set(os.listdir(anchor)) if anchor.is_dir() else set()
            self.before.append((root, anchor, entries))

    def created(self) -> list[Path]:
        """The new entries that :meth:`remove` would delete."""
        found: set[Path] = set()
        for root, anchor, entries in self.before:
            if not anchor.is_dir():
                continue
            new = set(os.listdir(anchor)) - entries
            if anchor != root:
                new &= {root.relative_to(anchor).parts[0]}
            found.update(anchor / name for name in new)
        return sorted(found)

    def remove(self) -> None:
        for target in self.created():
            if target.is_dir() and not target.is_symlink():
                shutil.rmtree(target, ignore_errors=True)
            else:
                with contextlib.suppress(FileNotFoundError):
                    target.unlink()


@contextlib.contextmanager
def cleanup_on_failure(roots: Iterable[str | os.PathLike]) -> Iterator[NewFiles]:
    """Remove what was created under ``roots`` if the block raises (then re-raise)."""
    new = NewFiles(roots)
    try:
        yield new
    except BaseException:
        new.remove()
        raise


# ---------------------------------------------------------------------- checks
def check_choice(name: str, value: str, choices: Sequence[str]) -> None:
    if value not in choices:
        import difflib

        near = difflib.get_close_matches(value, choices, n=1)
        hint = f" (did you mean {near[0]!r}?)" if near else ""
        raise CLIError(f"unknown {name} {value!r}{hint}; valid: {', '.join(choices)}")


def yaml_error_text(e: Exception) -> str:
    """`` at line L, column C: <problem>`` for a YAML syntax error, else ``: <error>``."""
    mark = getattr(e, "problem_mark", None)
    if isinstance(e, yaml.MarkedYAMLError) and mark is not None:
        return f" at line {mark.line + 1}, column {mark.column + 1}: {e.problem}"
    return f": {e}"


def import_packages(packages: Iterable[str]) -> None:
    for name in packages:
        try:
            importlib.import_module(name)
        except ImportError as e:
            raise CLIError(f"--gym-packages {name}: cannot import it: {e}") from None


def make_env(env_id: str, env_kwargs: Mapping[str, Any] | None, what: str = "env_kwargs") -> Any:
    """``gymnasium.make(env_id, **env_kwargs)``, any failure as a :class:`CLIError` naming the kwargs."""
    import gymnasium as gym

    try:
        return gym.make(env_id, **dict(env_kwargs or {}))
    except gym.error.Error as e:
        raise CLIError(f"--env {env_id}: {e}") from None
    except Exception as e:  # the env's own validation (ValueError, TypeError, ...)
        raise CLIError(f"{what} {dict(env_kwargs or {})}: {e}") from None


def check_writable_folder(flag: str, path: str | os.PathLike) -> None:
    """``path`` is a folder that can be written, or can be created (its nearest existing ancestor is)."""
    path = Path(path)
    probe = path
    while not probe.exists():
        if probe.parent == probe:
            break
        probe = probe.parent
    if not probe.is_dir():
        raise CLIError(f"{flag} {path}: {probe} is not a folder")
    if not os.access(probe, os.W_OK | os.X_OK):
        raise CLIError(f"{flag} {path}: {probe} is not writable")


def check_trained_agent(path: str | os.PathLike, algo_class: type | None, env: Any, unsafe: bool) -> None:
    """The zip is complete, loads (safely, unless ``unsafe``) and fits ``env``'s spaces."""
    path = Path(path)
    if not path.is_file():
        raise CLIError(f"--trained-agent {path}: no such file")
    if path.suffix != ".zip":
        raise CLIError(f"--trained-agent {path}: expected a .zip model")
    if unsafe or algo_class is None:
        from sb3_sdqn.safe_load import check_action_space, read_zip

        read_zip(path)  # readable and complete, weights plain tensors (nothing unpickled)
        check_action_space(path, env.action_space)
        return
    from stable_baselines3.common.vec_env import DummyVecEnv

    load_safe(path, algo_class, env=DummyVecEnv([lambda: env]))  # a VecEnv: SB3 prints no wrapping notes


# ---------------------------------------------------------------------- a run folder from elsewhere
class _RestrictedLoader(yaml.SafeLoader):
    """YAML ``SafeLoader`` plus the two Python tags rl-zoo3 writes: ordered dicts and tuples."""


def _ordered_dict(loader: yaml.Loader, node: yaml.Node) -> collections.OrderedDict:
    (items,) = loader.construct_sequence(node, deep=True)
    return collections.OrderedDict((k, v) for k, v in items)


_RestrictedLoader.add_constructor(
    "tag:yaml.org,2002:python/object/apply:collections.OrderedDict", _ordered_dict
)
_RestrictedLoader.add_constructor(
    "tag:yaml.org,2002:python/tuple", lambda loader, node: tuple(loader.construct_sequence(node))
)


def read_run_yaml(path: Path, trusted: bool = False) -> Any:
    """Read a run folder's YAML with no object construction beyond ordered dicts and tuples.

    ``trusted``: read it as rl-zoo3 does (``yaml.UnsafeLoader``), for ``--unsafe-load``.
    """
    loader = yaml.UnsafeLoader if trusted else _RestrictedLoader
    try:
        return yaml.load(
            path.read_text(), Loader=loader
        )  # _RestrictedLoader: a SafeLoader, no arbitrary tags
    except yaml.constructor.ConstructorError as e:
        raise CLIError(
            f"{path}: refusing a YAML tag that builds a Python object ({e.problem}); "
            "pass --unsafe-load (UNSAFE_LOAD=1) only if you trust this run folder"
        ) from None
    except (yaml.YAMLError, UnicodeDecodeError, OSError) as e:
        raise CLIError(f"{path}: not valid YAML{yaml_error_text(e)}") from None


def _named_classes(entry: Any) -> list[str]:
    """Class names of an rl-zoo3 ``env_wrapper``-style entry: a name, a {name: kwargs} or a list of them."""
    if entry is None:
        return []
    if isinstance(entry, str):
        return [entry]
    if isinstance(entry, dict):
        return [str(k) for k in entry]
    if isinstance(entry, list):
        return [name for item in entry for name in _named_classes(item)]
    return [repr(entry)]


def read_run_config(stats_path: str | os.PathLike) -> dict[str, Any]:
    """A trusted run folder's ``config.yml`` as rl-zoo3 reads it (``--unsafe-load``), or ``{}``."""
    path = Path(stats_path) / "config.yml"
    content = read_run_yaml(path, trusted=True) if path.is_file() else None
    return dict(content) if isinstance(content, dict) else {}


def check_run_folder(stats_path: str | os.PathLike) -> dict[str, Any]:
    """Check what rl-zoo3's ``enjoy`` would execute from a run folder (``<run>/<env>/``).

    :return: the run's hyperparameters (``config.yml``), read safely.
    :raises CLIError: for a YAML Python tag, a string ``normalize`` (rl-zoo3 ``eval``s it), a wrapper or
        callback outside :data:`TRUSTED_MODULES`, or a ``vecnormalize.pkl`` (a pickle).
    """
    stats_path = Path(stats_path)
    config: dict[str, Any] = {}
    for name in ("config.yml", "args.yml"):
        if (stats_path / name).is_file():
            content = read_run_yaml(stats_path / name)
            if name == "config.yml" and isinstance(content, dict):
                config = dict(content)
    if isinstance(config.get("normalize"), str):
        raise CLIError(
            f"{stats_path / 'config.yml'}: refusing normalize={config['normalize']!r}: rl-zoo3 eval()s it; "
            "pass --unsafe-load only if you trust this run folder"
        )
    for key in ("env_wrapper", "vec_env_wrapper", "callback"):
        for name in _named_classes(config.get(key)):
            if not name.startswith(TRUSTED_MODULES):
                raise CLIError(
                    f"{stats_path / 'config.yml'}: refusing {key} {name!r}: not in "
                    f"{', '.join(TRUSTED_MODULES)}; pass --unsafe-load only if you trust this run folder"
                )
    if (stats_path / "vecnormalize.pkl").exists():
        raise CLIError(
            f"{stats_path / 'vecnormalize.pkl'}: a pickle, which can run code when loaded; "
            "pass --unsafe-load only if you trust this run folder"
        )
    return config

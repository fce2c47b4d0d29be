"""The safe loader's allow-list: the classes a model zip may name, registered by the modules that define them.

Why a registry: :mod:`sb3_sdqn.safe_load` must know the project's algorithms, policies and buffers,
but the algorithm modules call the safe loader (``MaskedSharedDQN.load(safe=True)``). Each module
registers its own classes here at import time, so the loader imports no algorithm module and the
package's arrows point one way: algorithms → registry ← loader. This module imports nothing of
the project.

A zip names a class by ``__module__`` and the class name (its pickle is never decoded); the loader
looks that name up in :data:`POLICY_CLASSES`, :data:`BUFFER_CLASSES` or :data:`KWARG_CLASSES`.
"""

from __future__ import annotations

from collections.abc import Iterable

ALGORITHMS: dict[type, tuple[type, ...]] = {}
"""Allow-listed algorithm → the policy classes it may load (a subclass counts as its nearest listed base)."""

DEFAULT_ALGORITHM: dict[type, type] = {}
"""Policy class → the algorithm ``load_safe`` builds when it is given none (the most derived one)."""

POLICY_CLASSES: dict[str, type] = {}
"""``module.Name`` → a policy class a zip's ``policy_class`` may name."""

BUFFER_CLASSES: dict[str, type] = {}
"""``module.Name`` → a replay or rollout buffer class a zip's ``*_buffer_class`` may name."""

KWARG_CLASSES: dict[str, type] = {}
"""``module.Name`` → a class a pickled ``policy_kwargs`` may name (activations, extractors, optimizers)."""


def qualified(cls: type) -> str:
    """``module.Qualname`` of ``cls``: the name a zip gives it."""
    return f"{cls.__module__}.{cls.__qualname__}"


def register_safe(
    algorithm: type | None = None,
    *,
    policies: Iterable[type] = (),
    buffers: Iterable[type] = (),
    kwarg_classes: Iterable[type] = (),
    former_modules: Iterable[str] = (),
) -> None:
    """Put classes on the safe-load allow-list.

    :param algorithm: an algorithm class; it may load zips whose policy is one of ``policies``.
    :param policies: policy classes (allowed as a zip's ``policy_class``; with ``algorithm``, the
        policies it uses, and ``algorithm`` becomes their default unless a subclass of it already is).
    :param buffers: replay / rollout buffer classes.
    :param kwarg_classes: classes allowed as ``policy_kwargs`` values.
    :param former_modules: modules these classes lived in before (zips saved then name them).
    """
    policies, former_modules = tuple(policies), tuple(former_modules)
    if algorithm is not None:
        ALGORITHMS[algorithm] = policies
        for policy in policies:
            current = DEFAULT_ALGORITHM.get(policy)
            if current is None or issubclass(algorithm, current):
                DEFAULT_ALGORITHM[policy] = algorithm
    tables = ((POLICY_CLASSES, policies), (BUFFER_CLASSES, buffers), (KWARG_CLASSES, kwarg_classes))
    for table, classes in tables:
        for cls in classes:
            for module in (cls.__module__, *former_modules):
                table[f"{module}.{cls.__qualname__}"] = cls

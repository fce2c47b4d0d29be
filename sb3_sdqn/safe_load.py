"""Load an SB3 model zip without unpickling anything: the safe way to open a model you did not train.

Why: SB3's ``load`` cloudpickles every field of the zip's ``data`` entry that JSON cannot hold
(policy class, spaces, schedules, ...). Unpickling runs whatever callable the file names, so opening
a stranger's zip with ``MaskedSharedDQN.load(path)`` can run a stranger's code.

:func:`load_safe` reads only

- ``data`` with :mod:`json`. Each pickled field (``{":type:": ..., ":serialized:": <base64 pickle>,
  <JSON-safe attributes>}``) is rebuilt from its JSON-safe attributes and an allow-list, or dropped
  when the model rebuilds it anyway; the base64 pickle is never decoded. A pickled field that is not
  on the list, or whose ``:type:`` is not the one expected, is refused;
- the ``*.pth`` weights with ``torch.load(..., weights_only=True)`` (tensors and plain containers).

What is rebuilt, and from what:

==========================================  ====================================================
field                                       rebuilt from
==========================================  ====================================================
``policy_class``                            ``__module__`` + the class name in its method reprs,
                                            looked up in :data:`POLICY_CLASSES`
``observation_space``, ``action_space``     their JSON attributes and reprs (``Dict``, ``Box``,
                                            ``Discrete``, ``MultiBinary``, ``MultiDiscrete``);
                                            with ``env=`` they must match the env's
``learning_rate``, ``clip_range``, ...      constant / linear schedules from their JSON numbers
``policy_kwargs``                           JSON values; ``<class '...'>`` strings via
                                            :data:`KWARG_CLASSES` (activations, extractors, optimizers)
``replay_buffer_class``, ``rollout_...``    :data:`BUFFER_CLASSES`, else the algorithm's default
``train_freq``                              ``train_freq_json`` (written by ``MaskedSharedDQN``),
                                            a ``train_freq=`` argument, or the class default
``lr_schedule``, ``exploration_schedule``   dropped: ``_setup_model`` rebuilds them
``_last_obs``, ``ep_info_buffer``, ...      dropped: ``learn`` resets them
==========================================  ====================================================

Algorithms on the allow-list (:data:`ALGORITHMS`): ``MaskedSharedDQN``, ``IndependentDQN``,
``MaskablePPO`` (and ``MaskedObsPPO``), SB3's ``DQN`` and ``PPO``.
"""

from __future__ import annotations

import inspect
import io
import json
import os
import re
import warnings
import zipfile
import zlib
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import numpy as np
import torch as th
from gymnasium import spaces
from sb3_contrib import MaskablePPO
from sb3_contrib.common.maskable.buffers import MaskableDictRolloutBuffer, MaskableRolloutBuffer
from sb3_contrib.common.maskable.policies import (
    MaskableActorCriticPolicy,
    MaskableMultiInputActorCriticPolicy,
)
from stable_baselines3 import DQN, PPO
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.buffers import DictReplayBuffer, DictRolloutBuffer, ReplayBuffer, RolloutBuffer
from stable_baselines3.common.policies import ActorCriticPolicy, MultiInputActorCriticPolicy
from stable_baselines3.common.torch_layers import CombinedExtractor, FlattenExtractor, NatureCNN
from stable_baselines3.common.utils import ConstantSchedule, FloatSchedule, LinearSchedule, get_device
from stable_baselines3.common.vec_env import VecEnv
from stable_baselines3.dqn.policies import DQNPolicy
from stable_baselines3.dqn.policies import MultiInputPolicy as DQNMultiInputPolicy
from torch import nn

from sb3_sdqn.buffers import PerAgentReplayBuffer
from sb3_sdqn.dqn import MaskedSharedDQN
from sb3_sdqn.independent import IndependentDQN, IndependentDQNPolicy
from sb3_sdqn.policies import MaskedDQNPolicy, ObsKeysExtractor
from sb3_sdqn.ppo import MaskedObsPPO

SERIALIZED = ":serialized:"
TYPE = ":type:"


class SafeLoadError(ValueError):
    """A zip that :func:`load_safe` refuses or cannot read; the message names the file and the reason."""


def _qualified(cls: type) -> str:
    return f"{cls.__module__}.{cls.__qualname__}"


ALGORITHMS: dict[type[BaseAlgorithm], tuple[type, ...]] = {
    IndependentDQN: (IndependentDQNPolicy,),
    MaskedSharedDQN: (MaskedDQNPolicy,),
    DQN: (DQNPolicy, DQNMultiInputPolicy),
    MaskablePPO: (MaskableActorCriticPolicy, MaskableMultiInputActorCriticPolicy),
    PPO: (ActorCriticPolicy, MultiInputActorCriticPolicy),
}
"""Allow-listed algorithms (a subclass counts as its nearest listed base) → the policy classes it may use."""

DEFAULT_ALGORITHM: dict[type, type[BaseAlgorithm]] = {
    IndependentDQNPolicy: IndependentDQN,
    MaskedDQNPolicy: MaskedSharedDQN,
    DQNPolicy: DQN,
    DQNMultiInputPolicy: DQN,
    MaskableActorCriticPolicy: MaskedObsPPO,
    MaskableMultiInputActorCriticPolicy: MaskedObsPPO,
    ActorCriticPolicy: PPO,
    MultiInputActorCriticPolicy: PPO,
}
"""The algorithm :func:`load_safe` builds when ``algo_class`` is None (the zip does not name one)."""

POLICY_CLASSES: dict[str, type] = {_qualified(c): c for c in DEFAULT_ALGORITHM}
"""Policy classes a zip may name, by ``module.qualname``."""

KWARG_CLASSES: dict[str, type] = {
    _qualified(c): c
    for c in (
        nn.ReLU,
        nn.Tanh,
        nn.ELU,
        nn.LeakyReLU,
        nn.SiLU,
        nn.GELU,
        nn.Sigmoid,
        nn.SELU,
        nn.Softplus,
        ObsKeysExtractor,
        CombinedExtractor,
        FlattenExtractor,
        NatureCNN,
        th.optim.Adam,
        th.optim.AdamW,
        th.optim.RMSprop,
        th.optim.SGD,
    )
}
"""Classes a pickled ``policy_kwargs`` may name (as SB3's ``str(value)``: ``<class 'module.Name'>``)."""

BUFFER_CLASSES: dict[str, type] = {
    _qualified(c): c
    for c in (
        ReplayBuffer,
        DictReplayBuffer,
        PerAgentReplayBuffer,
        RolloutBuffer,
        DictRolloutBuffer,
        MaskableRolloutBuffer,
        MaskableDictRolloutBuffer,
    )
}
"""Replay / rollout buffer classes a zip may name."""

# Modules whose classes moved: zips written before name the old module (same classes).
_MOVED_MODULES = {"sb3_sdqn.independent": "sb3_sdqn.buffers"}
_CLASS_TYPES = ("<class 'abc.ABCMeta'>", "<class 'type'>")
_SCHEDULE_TYPES = {
    "<class 'stable_baselines3.common.utils.FloatSchedule'>",
    "<class 'stable_baselines3.common.utils.ConstantSchedule'>",
    "<class 'stable_baselines3.common.utils.LinearSchedule'>",
    "<class 'rl_zoo3.utils.SimpleLinearSchedule'>",
}
# Pickled fields the model resets (``learn``) or rebuilds (``_setup_model``): dropped, never decoded.
_DROPPED: dict[str, tuple[str, ...]] = {
    "_last_obs": ("collections.OrderedDict", "dict", "numpy.ndarray"),
    "_last_original_obs": ("collections.OrderedDict", "dict", "numpy.ndarray"),
    "_last_episode_starts": ("numpy.ndarray",),
    "ep_info_buffer": ("collections.deque",),
    "ep_success_buffer": ("collections.deque",),
    "lr_schedule": tuple(t[8:-2] for t in _SCHEDULE_TYPES),
    "exploration_schedule": tuple(t[8:-2] for t in _SCHEDULE_TYPES),
}
_SCHEDULE_FIELDS = ("learning_rate", "clip_range", "clip_range_vf", "ent_coef")
_BUFFER_FIELDS = ("replay_buffer_class", "rollout_buffer_class")
_SPACE_FIELDS = ("observation_space", "action_space")
_TRAIN_FREQ_TYPE = "<class 'stable_baselines3.common.type_aliases.TrainFreq'>"
_METHOD_REPR = re.compile(r"<function ([\w.]+)\.\w+ at 0x[0-9a-f]+>")
_CLASS_REPR = re.compile(r"<class '([\w.]+)'>")
_MAX_DATA_BYTES = 64 * 2**20  # the JSON of a normal zip is a few kB


# ---------------------------------------------------------------------- public API
def load_safe(
    path: str | os.PathLike | io.BufferedIOBase,
    algo_class: type[BaseAlgorithm] | None = None,
    env: Any = None,
    device: th.device | str = "cpu",
    custom_objects: Mapping[str, Any] | None = None,
    **kwargs: Any,
) -> BaseAlgorithm:
    """Load an SB3 model zip with no unpickling (see the module docstring for what is rebuilt).

    Same result as ``algo_class.load(path, env=env, device=device, **kwargs)`` for the zips it
    accepts, except that the episode-statistics buffers start empty, ``_last_obs`` is reset, and a
    DQN zip without ``train_freq_json`` (not written by ``MaskedSharedDQN``) gets the class's default
    ``train_freq`` unless ``train_freq=`` is passed (with a warning).

    :param path: the model zip (a path or an open binary file).
    :param algo_class: the algorithm to build (an allow-listed class or a subclass); ``None``: the
        default for the zip's policy class (:data:`DEFAULT_ALGORITHM`).
    :param env: the env to run the model on (its spaces must match the zip's), or None for predict only.
    :param device: torch device of the rebuilt model.
    :param custom_objects: values that replace zip fields of the same name (trusted: they come from
        the caller), as in SB3's ``load``.
    :param kwargs: attributes set on the model after loading, as in SB3's ``load``.
    :raises SafeLoadError: (a ``ValueError``) when the file is unreadable, truncated or corrupt,
        holds a pickled field that is not on the allow-list, names a class not on it, has spaces
        unlike ``env``'s, or its weights do not fit the rebuilt policy.
    """
    path = Path(path) if isinstance(path, str | os.PathLike) else path  # or an open binary file
    device = get_device(device)
    data, params, pytorch_variables = read_zip(path, device)
    custom_objects = dict(custom_objects or {})
    policy_class = custom_objects.pop("policy_class", None) or _policy_class(path, data.get("policy_class"))
    algo_class = _algorithm(path, algo_class, policy_class)
    data = {key: value for key, value in data.items() if key not in custom_objects}
    data = _rebuild_fields(path, data, algo_class, kwargs)
    data.update(custom_objects)
    data["policy_class"] = policy_class
    _check_keys(path, data, algo_class)
    if isinstance(data.get("policy_kwargs"), dict):
        data["policy_kwargs"].pop("device", None)
        if "policy_kwargs" in kwargs and kwargs["policy_kwargs"] != data["policy_kwargs"]:
            raise SafeLoadError(
                f"{path}: policy_kwargs={kwargs['policy_kwargs']!r} differ from the stored "
                f"{data['policy_kwargs']!r}; leave policy_kwargs out when loading"
            )
    if env is not None:
        env = algo_class._wrap_env(env, data["verbose"] if isinstance(data.get("verbose"), int) else 0)
        _check_env_spaces(path, data, env)
        data["_last_obs"] = None
        data["n_envs"] = env.num_envs
    else:
        for key in _SPACE_FIELDS:
            if isinstance(data[key], _SpaceSpec):
                data[key] = _to_space(path, key, data[key])
    return _build(path, algo_class, data, kwargs, params, pytorch_variables, env, device)


def check_action_space(path: str | os.PathLike, action_space: spaces.Space) -> None:
    """Raise :class:`SafeLoadError` unless the zip's action space equals ``action_space``.

    Reads only the zip's JSON (no weights, nothing unpickled): a cheap check before a long run.
    """
    path = Path(path)
    with _open_zip(path) as archive:
        data = _read_data(path, archive)
    field = data.get("action_space")
    if not isinstance(field, dict):
        raise SafeLoadError(f"{path}: no action_space in the zip's data")
    saved = _space_spec(path, "action_space", field)
    if not saved.matches(action_space):
        raise SafeLoadError(
            f"{path}: the model was trained for action space {saved}, but the env's is {action_space}; "
            "use a model trained on this env configuration"
        )


def read_zip(
    path: str | os.PathLike | io.BufferedIOBase, device: th.device | str = "cpu"
) -> tuple[dict[str, Any], dict[str, Any], dict[str, Any] | None]:
    """Read a model zip's JSON ``data`` (pickled fields left encoded) and its weights (``weights_only``).

    :return: ``(data, params, pytorch_variables)`` as SB3's ``load_from_zip_file``, except that
        pickled fields stay the JSON dicts they are in the file.
    :raises SafeLoadError: on anything that is not a complete SB3 zip of plain tensors.
    """
    path = Path(path) if isinstance(path, str | os.PathLike) else path
    with _open_zip(path) as archive:
        data = _read_data(path, archive)
        names = archive.namelist()
        if "policy.pth" not in names:
            raise SafeLoadError(f"{path}: no policy.pth (the weights) in the zip; members: {names}")
        params: dict[str, Any] = {}
        pytorch_variables = None
        for name in names:
            if not name.endswith(".pth"):
                continue
            obj = _read_weights(path, archive, name, device)
            if name in ("pytorch_variables.pth", "tensors.pth"):
                pytorch_variables = obj
            else:
                params[name[: -len(".pth")]] = obj
    return data, params, pytorch_variables


# ---------------------------------------------------------------------- reading the zip
def _open_zip(path: Path) -> zipfile.ZipFile:
    try:
        return zipfile.ZipFile(path)
    except FileNotFoundError:
        raise SafeLoadError(f"{path}: no such file") from None
    except IsADirectoryError:
        raise SafeLoadError(f"{path}: is a folder, not a model zip") from None
    except (zipfile.BadZipFile, OSError, EOFError, ValueError) as e:
        raise SafeLoadError(f"{path}: not a readable zip (truncated or corrupt?): {e}") from None


def _read_member(path: Path, archive: zipfile.ZipFile, name: str) -> bytes:
    try:
        if archive.getinfo(name).file_size > _MAX_DATA_BYTES and name == "data":
            raise SafeLoadError(f"{path}: the data entry is over {_MAX_DATA_BYTES} bytes; refusing")
        return archive.read(name)
    except KeyError:
        raise SafeLoadError(f"{path}: no '{name}' entry (truncated, or not an SB3 model zip)") from None
    except (zipfile.BadZipFile, zlib.error, OSError, EOFError, ValueError, NotImplementedError) as e:
        raise SafeLoadError(f"{path}: entry '{name}' is unreadable (truncated or corrupt?): {e}") from None


def _read_data(path: Path, archive: zipfile.ZipFile) -> dict[str, Any]:
    raw = _read_member(path, archive, "data")
    try:
        data = json.loads(raw.decode("utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError) as e:
        raise SafeLoadError(f"{path}: the 'data' entry is not valid JSON: {e}") from None
    if not isinstance(data, dict):
        raise SafeLoadError(f"{path}: the 'data' entry is a JSON {type(data).__name__}, expected an object")
    return data


def _read_weights(path: Path, archive: zipfile.ZipFile, name: str, device: th.device | str) -> Any:
    raw = _read_member(path, archive, name)
    try:
        return th.load(io.BytesIO(raw), map_location=device, weights_only=True)
    except Exception as e:  # torch raises UnpicklingError, RuntimeError, EOFError, ... by cause
        raise SafeLoadError(
            f"{path}: '{name}' is not a plain tensor file (torch.load(weights_only=True) refused it): "
            f"{str(e).splitlines()[0] if str(e) else type(e).__name__}"
        ) from None


# ---------------------------------------------------------------------- classes
def _is_pickled(value: Any) -> bool:
    return isinstance(value, dict) and SERIALIZED in value


def _policy_class(path: Path, field: Any) -> type:
    """The allow-listed policy class a pickled ``policy_class`` field names in its JSON attributes."""
    if not _is_pickled(field):
        raise SafeLoadError(f"{path}: policy_class is missing or not an SB3 class entry")
    return _named_class(path, "policy_class", field, POLICY_CLASSES)


def _named_class(path: Path, key: str, field: dict[str, Any], allowed: Mapping[str, type]) -> type:
    """Look up ``__module__`` + the class name (from its method reprs) of a pickled class in ``allowed``."""
    if field.get(TYPE) not in _CLASS_TYPES:
        raise SafeLoadError(f"{path}: refusing field '{key}': pickled {field.get(TYPE)}, expected a class")
    module = field.get("__module__")
    names = {m.group(1) for v in field.values() if isinstance(v, str) for m in _METHOD_REPR.finditer(v)}
    names = {n for n in names if "<" not in n}
    if len(names) > 1:
        raise SafeLoadError(
            f"{path}: refusing field '{key}': its methods name several classes {sorted(names)}"
        )
    candidates = [
        cls
        for cls in allowed.values()
        if cls.__module__ in (module, _MOVED_MODULES.get(module)) and (not names or cls.__qualname__ in names)
    ]
    if len(candidates) != 1:
        named = f"{module}.{next(iter(names))}" if names else f"a class of module {module!r}"
        raise SafeLoadError(
            f"{path}: refusing field '{key}': {named} is not on the safe-load allow-list "
            f"({', '.join(sorted(allowed))}); load it with safe=False only if you trust the file"
        )
    return candidates[0]


def _algorithm(path: Path, algo_class: type[BaseAlgorithm] | None, policy_class: type) -> type[BaseAlgorithm]:
    if algo_class is None:
        return DEFAULT_ALGORITHM[policy_class]
    base = next((c for c in algo_class.__mro__ if c in ALGORITHMS), None)
    if base is None:
        raise SafeLoadError(
            f"algo_class={algo_class.__name__} is not on the safe-load allow-list "
            f"({', '.join(c.__name__ for c in ALGORITHMS)}); use its own load() for trusted files"
        )
    if policy_class not in ALGORITHMS[base]:
        raise SafeLoadError(
            f"{path}: the zip's policy {policy_class.__name__} is not one {algo_class.__name__} uses "
            f"({', '.join(c.__name__ for c in ALGORITHMS[base])}); was it saved by another algorithm?"
        )
    return algo_class


def _kwarg_value(path: Path, key: str, value: Any) -> Any:
    if isinstance(value, str) and (m := _CLASS_REPR.fullmatch(value)):
        if m.group(1) not in KWARG_CLASSES:
            raise SafeLoadError(
                f"{path}: refusing policy_kwargs['{key}'] = {m.group(1)}: not on the safe-load allow-list "
                f"({', '.join(sorted(KWARG_CLASSES))})"
            )
        return KWARG_CLASSES[m.group(1)]
    if isinstance(value, str) and value[:1] in "<{[(":
        raise SafeLoadError(f"{path}: refusing policy_kwargs['{key}'] = {value[:80]!r}: a pickled object")
    return value


def _policy_kwargs(path: Path, field: Any) -> dict[str, Any]:
    if not _is_pickled(field):
        if not isinstance(field, dict):
            raise SafeLoadError(f"{path}: policy_kwargs is a {type(field).__name__}, expected a mapping")
        return dict(field)
    if field.get(TYPE) != "<class 'dict'>":
        raise SafeLoadError(
            f"{path}: refusing field 'policy_kwargs': pickled {field.get(TYPE)}, expected a dict"
        )
    return {k: _kwarg_value(path, k, v) for k, v in field.items() if k not in (TYPE, SERIALIZED)}


# ---------------------------------------------------------------------- schedules
def _number(path: Path, key: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not np.isfinite(value):
        raise SafeLoadError(f"{path}: {key}={value!r} is not a finite number")
    return float(value)


def _schedule_from_repr(path: Path, key: str, text: Any) -> Callable[[float], float]:
    """``ConstantSchedule(val=x)``, ``LinearSchedule(start=, end=, end_fraction=)``,
    ``SimpleLinearSchedule(initial_value=x)`` or ``FloatSchedule(<one of those>)`` → a schedule."""
    spec = _parse(path, key, text) if isinstance(text, str) else None
    if not isinstance(spec, _Call):
        raise SafeLoadError(f"{path}: refusing field '{key}': schedule {text!r} is not a known schedule")
    if spec.name == "FloatSchedule" and len(spec.args) == 1 and not spec.kwargs:
        return FloatSchedule(_schedule_from_spec(path, key, spec.args[0]))
    return _schedule_from_spec(path, key, spec)


def _schedule_from_spec(path: Path, key: str, spec: Any) -> Callable[[float], float]:
    if isinstance(spec, _Call) and not spec.args:
        kw = {k: _number(path, f"{key}.{k}", v) for k, v in spec.kwargs.items()}
        if spec.name == "ConstantSchedule" and set(kw) == {"val"}:
            return ConstantSchedule(kw["val"])
        if spec.name == "LinearSchedule" and set(kw) == {"start", "end", "end_fraction"}:
            return LinearSchedule(kw["start"], kw["end"], kw["end_fraction"])
        if spec.name == "SimpleLinearSchedule" and set(kw) == {"initial_value"}:
            return LinearSchedule(kw["initial_value"], 0.0, 1.0)  # initial·progress_remaining
    raise SafeLoadError(f"{path}: refusing field '{key}': schedule {spec!r} is not a known schedule")


def _schedule(path: Path, key: str, field: dict[str, Any]) -> Callable[[float], float]:
    kind = field.get(TYPE)
    if kind not in _SCHEDULE_TYPES:
        raise SafeLoadError(
            f"{path}: refusing field '{key}': pickled {kind} (e.g. a function) cannot be rebuilt safely; "
            f"pass {key}=<value> when loading, or load with safe=False if you trust the file"
        )
    name = kind[8:-2].rsplit(".", 1)[1]
    if name == "FloatSchedule":
        return _schedule_from_repr(path, key, f"FloatSchedule({field.get('value_schedule')})")
    attrs = ", ".join(f"{k}={v!r}" for k, v in field.items() if k not in (TYPE, SERIALIZED, "_np_random"))
    return _schedule_from_repr(path, key, f"{name}({attrs})")


# ---------------------------------------------------------------------- field rebuild
def _rebuild_fields(
    path: Path, data: dict[str, Any], algo_class: type[BaseAlgorithm], kwargs: Mapping[str, Any]
) -> dict[str, Any]:
    """Replace every pickled field by its rebuilt value, drop the ones the model rebuilds, refuse the rest."""
    out: dict[str, Any] = {}
    for key, value in data.items():
        if key == "policy_class":
            continue
        if key == "policy_kwargs":
            out[key] = _policy_kwargs(path, value)
        elif not _is_pickled(value):
            out[key] = value
        elif key in _SPACE_FIELDS:
            out[key] = _space_spec(path, key, value)
        elif key in _DROPPED:
            _check_type(path, key, value, _DROPPED[key])
        elif key in _SCHEDULE_FIELDS:
            out[key] = _schedule(path, key, value)
        elif key in _BUFFER_FIELDS:
            out[key] = _named_class(path, key, value, BUFFER_CLASSES)
        elif key == "train_freq":
            if value.get(TYPE) != _TRAIN_FREQ_TYPE:
                raise SafeLoadError(f"{path}: refusing field 'train_freq': pickled {value.get(TYPE)}")
        else:
            raise SafeLoadError(
                f"{path}: refusing field '{key}': it is pickled ({value.get(TYPE)}) and not on the "
                "safe-load allow-list; load it with safe=False only if you trust the file"
            )
    if _is_pickled(data.get("train_freq")) and "train_freq" not in kwargs:
        out["train_freq"] = _train_freq(path, data, algo_class)
    for key in _SPACE_FIELDS:
        if key not in out:
            raise SafeLoadError(f"{path}: no {key} in the zip's data")
    return out


def _check_type(path: Path, key: str, field: dict[str, Any], allowed: tuple[str, ...]) -> None:
    if field.get(TYPE) not in {f"<class '{t}'>" for t in allowed}:
        raise SafeLoadError(
            f"{path}: refusing field '{key}': pickled {field.get(TYPE)}, expected one of {sorted(allowed)}"
        )


def _train_freq(path: Path, data: Mapping[str, Any], algo_class: type[BaseAlgorithm]) -> Any:
    """``train_freq`` is stored only pickled; ``MaskedSharedDQN`` adds a JSON copy, ``train_freq_json``."""
    mirror = data.get("train_freq_json")
    if isinstance(mirror, list) and len(mirror) == 2 and mirror[1] in ("step", "episode"):
        return (int(_number(path, "train_freq_json", mirror[0])), mirror[1])
    value: Any = 4  # OffPolicyAlgorithm subclasses' usual default
    for cls in algo_class.__mro__:
        parameter = inspect.signature(cls.__init__).parameters.get("train_freq")
        if parameter is not None and parameter.default is not inspect.Parameter.empty:
            value = parameter.default
            break
    warnings.warn(
        f"{path}: train_freq is stored only as a pickle; using {algo_class.__name__}'s default "
        f"{value!r} (pass train_freq=... to continue training with another)",
        stacklevel=3,
    )
    return value


def _check_keys(path: Path, data: Mapping[str, Any], algo_class: type[BaseAlgorithm]) -> None:
    """Refuse keys that would shadow a method or a class attribute when set on the model."""
    bad = sorted(k for k in data if not k.isidentifier() or k.startswith("__") or hasattr(algo_class, k))
    if bad:
        raise SafeLoadError(
            f"{path}: refusing data keys {bad}: they would replace methods of {algo_class.__name__}"
        )


def _check_env_spaces(path: Path, data: dict[str, Any], env: VecEnv) -> None:
    for key, env_space in (("action_space", env.action_space), ("observation_space", env.observation_space)):
        saved = data[key]
        saved_spec = saved if isinstance(saved, _SpaceSpec) else None
        if saved_spec is not None and not saved_spec.matches(env_space):
            raise SafeLoadError(
                f"{path}: the model was trained for {key.replace('_', ' ')} {saved_spec}, but the env's is "
                f"{env_space}; use a model trained on this env configuration"
            )
        if saved_spec is None and saved != env_space:  # a trusted custom_objects space
            raise SafeLoadError(f"{path}: {key} {saved} differs from the env's {env_space}")
        data[key] = env_space


def _build(
    path: Path,
    algo_class: type[BaseAlgorithm],
    data: dict[str, Any],
    kwargs: Mapping[str, Any],
    params: dict[str, Any],
    pytorch_variables: dict[str, Any] | None,
    env: VecEnv | None,
    device: th.device | str,
) -> BaseAlgorithm:
    """The rest of SB3's ``BaseAlgorithm.load``, with its errors turned into :class:`SafeLoadError`."""
    try:
        model = algo_class(policy=data["policy_class"], env=env, device=device, _init_setup_model=False)  # type: ignore[call-arg]
        model.__dict__.update(data)
        model.__dict__.update(kwargs)
        model._setup_model()
    except (TypeError, ValueError, KeyError, AttributeError, IndexError, AssertionError, RuntimeError) as e:
        raise SafeLoadError(
            f"{path}: could not rebuild {algo_class.__name__} from the zip's data: {e}"
        ) from None
    try:
        model.set_parameters(params, exact_match=True, device=device)
        for name, value in (pytorch_variables or {}).items():
            if value is not None:
                _set_variable(model, name, value)
    except (RuntimeError, ValueError, KeyError, AttributeError, TypeError) as e:
        raise SafeLoadError(
            f"{path}: the weights do not fit the rebuilt {data['policy_class'].__name__} "
            f"(another network size or env?): {str(e).splitlines()[0]}"
        ) from None
    if model.use_sde:
        model.policy.reset_noise()  # type: ignore[operator]
    return model


def _set_variable(model: BaseAlgorithm, name: str, value: th.Tensor) -> None:
    """``recursive_setattr(model, name + '.data', value)`` limited to attributes that hold tensors."""
    target: Any = model
    for part in name.split("."):
        if not part.isidentifier() or part.startswith("_"):
            raise KeyError(f"pytorch variable {name!r}")
        target = getattr(target, part)
    if not isinstance(target, th.Tensor) or not isinstance(value, th.Tensor):
        raise TypeError(f"pytorch variable {name!r} is not a tensor")
    target.data = value.data


# ---------------------------------------------------------------------- spaces
_DTYPES = {
    name: np.dtype(name)
    for name in (
        "float16",
        "float32",
        "float64",
        "int8",
        "int16",
        "int32",
        "int64",
        "uint8",
        "uint16",
        "uint32",
        "uint64",
        "bool",
    )
}


class _SpaceSpec:
    """A space as read from the zip: kind + plain values; bounds may be ``None`` (truncated by numpy)."""

    def __init__(self, kind: str, **values: Any) -> None:
        self.kind, self.values = kind, values

    def __repr__(self) -> str:
        if self.kind == "Dict":
            return "Dict(" + ", ".join(f"{k!r}: {v}" for k, v in self.values["spaces"].items()) + ")"
        if self.kind == "Box":
            v = self.values
            return f"Box(shape={v['shape']}, dtype={v['dtype']})"
        if self.kind == "Discrete":
            start = self.values["start"]
            return f"Discrete({self.values['n']}" + (f", start={start})" if start else ")")
        if self.kind == "MultiBinary":
            shape = self.values["shape"]
            return f"MultiBinary({shape[0] if len(shape) == 1 else shape})"
        return f"{self.kind}(" + ", ".join(f"{k}={v}" for k, v in self.values.items()) + ")"

    def matches(self, space: spaces.Space) -> bool:
        """True if ``space`` has this kind, shape, size and dtype, and the same bounds where known."""
        v = self.values
        if self.kind == "Dict":
            return (
                isinstance(space, spaces.Dict)
                and set(space.spaces) == set(v["spaces"])
                and all(s.matches(space.spaces[k]) for k, s in v["spaces"].items())
            )
        if self.kind == "Discrete":
            return isinstance(space, spaces.Discrete) and (int(space.n), int(space.start)) == (
                v["n"],
                v["start"],
            )
        if self.kind == "MultiBinary":
            return isinstance(space, spaces.MultiBinary) and tuple(space.shape) == v["shape"]
        if self.kind == "MultiDiscrete":
            return isinstance(space, spaces.MultiDiscrete) and np.array_equal(space.nvec, v["nvec"])
        if not isinstance(space, spaces.Box) or tuple(space.shape) != v["shape"] or space.dtype != v["dtype"]:
            return False
        return all(
            bound is None
            or np.allclose(np.broadcast_to(bound, space.shape), ref, rtol=1e-6, atol=1e-6, equal_nan=True)
            for bound, ref in ((v["low"], space.low), (v["high"], space.high))
        )


def _space_spec(path: Path, key: str, field: dict[str, Any]) -> _SpaceSpec:
    """Read a pickled gymnasium space from its JSON attributes (the pickle is not decoded)."""
    kind = field.get(TYPE)
    match = re.fullmatch(r"<class 'gymnasium\.spaces\.\w+\.(\w+)'>", kind or "")
    name = match.group(1) if match else None
    if name == "Dict":
        inner = _parse(path, key, field.get("spaces"))
        if not isinstance(inner, dict):
            raise SafeLoadError(f"{path}: {key}: the Dict's 'spaces' entry is not readable")
        return _SpaceSpec("Dict", spaces={k: _spec_of(path, key, v) for k, v in inner.items()})
    if name == "Box":
        shape = field.get("_shape")
        if not isinstance(shape, list) or not all(isinstance(n, int) for n in shape):
            raise SafeLoadError(f"{path}: {key}: the Box has no shape")
        low, high = (field.get(f"{b}_repr") or field.get(b) for b in ("low", "high"))  # *_repr: lazy
        text = f"Box({low}, {high}, {tuple(shape)}, {field.get('dtype')})"
        return _spec_of(path, key, _parse(path, key, text))
    if name == "Discrete":
        return _spec_of(
            path,
            key,
            _Call(
                "Discrete",
                [_int_field(path, key, field, "n")],
                {"start": _int_field(path, key, field, "start")},
            ),
        )
    if name == "MultiBinary":
        return _spec_of(path, key, _Call("MultiBinary", [field.get("n")], {}))
    if name == "MultiDiscrete":
        return _spec_of(path, key, _parse(path, key, f"MultiDiscrete({field.get('nvec')})"))
    raise SafeLoadError(
        f"{path}: refusing field '{key}': pickled {kind} is not a space type the safe loader rebuilds "
        "(Dict, Box, Discrete, MultiBinary, MultiDiscrete)"
    )


def _int_field(path: Path, key: str, field: Mapping[str, Any], name: str) -> int:
    value = field.get(name, 0 if name == "start" else None)
    try:
        return int(str(value))
    except ValueError:
        raise SafeLoadError(f"{path}: {key}.{name}={value!r} is not an integer") from None


def _spec_of(path: Path, key: str, call: Any) -> _SpaceSpec:
    """A parsed space repr (``Box(...)``, ``Discrete(...)``, ``{...}``, ``Dict(...)``) → a checked spec."""
    if isinstance(call, dict):
        return _SpaceSpec("Dict", spaces={k: _spec_of(path, key, v) for k, v in call.items()})
    if not isinstance(call, _Call):
        raise SafeLoadError(f"{path}: refusing {key}: {call!r} is not a space")
    args, kw = call.args, call.kwargs
    try:
        if call.name == "Dict" and not args:
            return _SpaceSpec("Dict", spaces={k: _spec_of(path, key, v) for k, v in kw.items()})
        if call.name == "Discrete" and len(args) == 1 and set(kw) <= {"start"}:
            return _SpaceSpec("Discrete", n=_positive_int(args[0]), start=int(kw.get("start", 0)))
        if call.name == "MultiBinary" and len(args) == 1 and not kw:
            shape = (args[0],) if isinstance(args[0], int) else tuple(args[0])
            return _SpaceSpec("MultiBinary", shape=tuple(_positive_int(n) for n in shape))
        if call.name == "MultiDiscrete" and len(args) == 1 and not kw:
            return _SpaceSpec("MultiDiscrete", nvec=np.asarray(args[0], dtype=np.int64))
        if call.name == "Box" and len(args) == 4 and not kw and isinstance(args[3], _Name):
            shape = tuple(_positive_int(n) for n in args[2])
            dtype = _DTYPES[args[3].name]
            low, high = (None if b is _TRUNCATED else np.asarray(b, dtype=np.float64) for b in args[:2])
            return _SpaceSpec("Box", low=low, high=high, shape=shape, dtype=dtype)
    except (TypeError, ValueError, KeyError, OverflowError) as e:
        raise SafeLoadError(f"{path}: {key}: cannot rebuild {call!r}: {e}") from None
    raise SafeLoadError(f"{path}: refusing {key}: {call!r} is not a space the safe loader rebuilds")


def _positive_int(value: Any) -> int:
    if isinstance(value, bool) or not isinstance(value, int | float) or value != int(value) or value < 1:
        raise ValueError(f"{value!r} is not a positive integer")
    return int(value)


def _to_space(path: Path, key: str, spec: _SpaceSpec) -> spaces.Space:
    """Build the gymnasium space of a spec (needed when no ``env`` is given)."""
    v = spec.values
    if spec.kind == "Dict":
        return spaces.Dict({k: _to_space(path, key, s) for k, s in v["spaces"].items()})
    if spec.kind == "Discrete":
        return spaces.Discrete(v["n"], start=v["start"])
    if spec.kind == "MultiBinary":
        return spaces.MultiBinary(list(v["shape"]) if len(v["shape"]) > 1 else v["shape"][0])
    if spec.kind == "MultiDiscrete":
        return spaces.MultiDiscrete(v["nvec"])
    if v["low"] is None or v["high"] is None:
        raise SafeLoadError(
            f"{path}: {key}: the Box bounds are truncated in the zip (numpy prints '...'); pass env= "
            "so the spaces come from the env"
        )
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the precision warning of a float64 → float32 cast
        return spaces.Box(
            np.broadcast_to(v["low"], v["shape"]).astype(v["dtype"]),
            np.broadcast_to(v["high"], v["shape"]).astype(v["dtype"]),
            v["shape"],
            v["dtype"],
        )


# ---------------------------------------------------------------------- a tiny repr parser
class _Name:
    def __init__(self, name: str) -> None:
        self.name = name

    def __repr__(self) -> str:
        return self.name


class _Call:
    def __init__(self, name: str, args: list[Any], kwargs: dict[str, Any]) -> None:
        self.name, self.args, self.kwargs = name, args, kwargs

    def __repr__(self) -> str:
        inner = [repr(a) for a in self.args] + [f"{k}={v!r}" for k, v in self.kwargs.items()]
        return f"{self.name}({', '.join(inner)})"


_TRUNCATED = _Name("...")
_TOKEN = re.compile(
    r"\s*(?:(?P<number>[+-]?(?:\d+\.?\d*(?:[eE][+-]?\d+)?|\.\d+(?:[eE][+-]?\d+)?|inf|nan)(?![\w.]))"
    r"|(?P<string>'[^'\\]*'|\"[^\"\\]*\")|(?P<name>[A-Za-z_]\w*)|(?P<dots>\.\.\.)|(?P<punct>[()\[\]{},:=]))"
)
_MAX_TEXT = 2**20


def _tokens(path: Path, key: str, text: str) -> list[tuple[str, str]]:
    if len(text) > _MAX_TEXT:
        raise SafeLoadError(f"{path}: {key}: the space description is over {_MAX_TEXT} characters")
    out, pos = [], 0
    text = text.rstrip()
    while pos < len(text):
        m = _TOKEN.match(text, pos)
        if m is None or m.end() == pos:
            raise SafeLoadError(f"{path}: {key}: cannot read {text!r} at position {pos}")
        kind = m.lastgroup
        assert kind is not None
        out.append((kind, m.group(kind)))
        pos = m.end()
    return out


def _parse(path: Path, key: str, text: Any) -> Any:
    """Parse the reprs SB3 writes next to a pickle (space and schedule reprs, numpy array strings).

    Data only: numbers, strings, names, tuples, lists (comma or space separated), dicts and
    ``Name(args, k=v)`` / ``Dict('k': v)`` calls, which become :class:`_Call` records. Nothing is
    evaluated or imported.
    """
    if not isinstance(text, str):
        raise SafeLoadError(f"{path}: {key}: expected a text description, got {type(text).__name__}")
    tokens = _tokens(path, key, text)
    parser = _Parser(tokens, lambda msg: SafeLoadError(f"{path}: {key}: cannot read {text!r}: {msg}"))
    value = parser.value()
    if parser.pos != len(tokens):
        raise parser.error("trailing text")
    return value


class _Parser:
    def __init__(self, tokens: list[tuple[str, str]], error: Callable[[str], SafeLoadError]) -> None:
        self.tokens, self.pos, self.error = tokens, 0, error

    def peek(self) -> tuple[str, str]:
        return self.tokens[self.pos] if self.pos < len(self.tokens) else ("end", "")

    def take(self, text: str | None = None) -> tuple[str, str]:
        token = self.peek()
        if token[0] == "end" or (text is not None and token[1] != text):
            raise self.error(f"expected {text or 'more'} at token {self.pos}")
        self.pos += 1
        return token

    def value(self) -> Any:
        kind, text = self.take()
        if kind == "number":
            number = float(text)
            return int(number) if re.fullmatch(r"[+-]?\d+", text) else number
        if kind == "string":
            return text[1:-1]
        if kind == "dots":
            return _TRUNCATED
        if kind == "name":
            if text in ("True", "False", "None"):
                return {"True": True, "False": False, "None": None}[text]
            if self.peek()[1] == "(":
                return self.call(text)
            return _Name(text)
        if text == "(":
            items = self.sequence(")")
            return tuple(items)
        if text == "[":
            items = self.sequence("]", commas_optional=True)
            return _TRUNCATED if any(i is _TRUNCATED for i in items) else items
        if text == "{":
            return self.pairs("}")
        raise self.error(f"unexpected {text!r}")

    def sequence(self, close: str, commas_optional: bool = False) -> list[Any]:
        items: list[Any] = []
        while self.peek()[1] != close:
            items.append(self.value())
            if self.peek()[1] == ",":
                self.take(",")
            elif not commas_optional and self.peek()[1] != close:
                raise self.error(f"expected ',' or {close!r}")
        self.take(close)
        return items

    def pairs(self, close: str) -> dict[str, Any]:
        out: dict[str, Any] = {}
        while self.peek()[1] != close:
            kind, text = self.take()
            if kind != "string":
                raise self.error("expected a quoted key")
            self.take(":")
            out[text[1:-1]] = self.value()
            if self.peek()[1] == ",":
                self.take(",")
        self.take(close)
        return out

    def call(self, name: str) -> _Call:
        self.take("(")
        if name == "Dict" and self.peek()[0] == "string":  # gymnasium's Dict('k': space, ...)
            return _Call(name, [], self.pairs(")"))
        args: list[Any] = []
        kwargs: dict[str, Any] = {}
        while self.peek()[1] != ")":
            if (
                self.peek()[0] == "name"
                and self.pos + 1 < len(self.tokens)
                and self.tokens[self.pos + 1][1] == "="
            ):
                key = self.take()[1]
                self.take("=")
                kwargs[key] = self.value()
            else:
                args.append(self.value())
            if self.peek()[1] == ",":
                self.take(",")
            elif self.peek()[1] != ")":
                raise self.error("expected ',' or ')'")
        self.take(")")
        return _Call(name, args, kwargs)

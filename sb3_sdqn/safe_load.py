"""Load an SB3 model zip without unpickling anything: the safe way to open a model you did not train.

SB3's ``load`` unpickles every ``data`` field JSON cannot hold, which runs whatever the file names.
:func:`load_safe` rebuilds those fields from the JSON attributes SB3 writes next to each pickle and
hands them to SB3's own ``load`` as ``custom_objects``, which SB3 never unpickles. Guarantees:

- No ``:serialized:`` pickle in ``data`` is ever decoded: every pickled field is rebuilt (or
  reset) from its JSON attributes or refused, and the loader checks that each one is in
  ``custom_objects`` before SB3 reads the file. SB3 reads the very bytes that were checked.
- Weights (``*.pth``) are read with ``torch.load(weights_only=True)``; only ``policy`` and
  ``policy.optimizer`` state dicts are accepted, and no ``pytorch_variables`` (SB3 would
  ``setattr`` them by name).
- Anything outside the allow-list is refused with :class:`SafeLoadError` naming the field: an
  unknown pickled field, a class not registered (:mod:`sb3_sdqn.registry`), a data key that would
  shadow a method or that SB3 never saves (``env``: SB3's ``load`` would ``gym.make`` it), spaces
  unlike ``env``'s, weights that do not fit the rebuilt policy.
- Reprs in the JSON (spaces, schedules) are parsed with :func:`ast.parse`, never evaluated: the walk
  accepts literals and calls to the constructors in :data:`_SPACES` and :data:`_SCHEDULES` only.

Classes are looked up by name in the registry (the project's algorithms register themselves; SB3's
``DQN``, ``PPO`` and sb3-contrib's ``MaskablePPO`` are registered here). ``lr_schedule``,
``_last_obs``, ``ep_info_buffer``, ... are reset to None: ``_setup_model`` and ``learn`` rebuild them.
"""

from __future__ import annotations

import ast
import inspect
import io
import json
import os
import re
import traceback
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
from sb3_contrib.common.maskable import buffers as mbuffers
from sb3_contrib.common.maskable import policies as mp
from stable_baselines3 import DQN, PPO
from stable_baselines3.common import buffers, policies, torch_layers
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.utils import ConstantSchedule, FloatSchedule, LinearSchedule, get_device
from stable_baselines3.dqn import policies as dqn_policies
from torch import nn

from sb3_sdqn import registry
from sb3_sdqn.registry import ALGORITHMS, register_safe

__all__ = ["ALGORITHMS", "SafeLoadError", "check_action_space", "load_safe", "read_zip"]

register_safe(DQN, policies=(dqn_policies.DQNPolicy, dqn_policies.MultiInputPolicy))
register_safe(PPO, policies=(policies.ActorCriticPolicy, policies.MultiInputActorCriticPolicy))
register_safe(MaskablePPO, policies=(mp.MaskableActorCriticPolicy, mp.MaskableMultiInputActorCriticPolicy))
register_safe(
    buffers=(
        *(buffers.ReplayBuffer, buffers.DictReplayBuffer, buffers.RolloutBuffer, buffers.DictRolloutBuffer),
        *(mbuffers.MaskableRolloutBuffer, mbuffers.MaskableDictRolloutBuffer),
    ),
    kwarg_classes=(
        *(nn.ReLU, nn.Tanh, nn.ELU, nn.LeakyReLU, nn.SiLU, nn.GELU, nn.Sigmoid, nn.SELU, nn.Softplus),
        *(torch_layers.CombinedExtractor, torch_layers.FlattenExtractor, torch_layers.NatureCNN),
        *(th.optim.Adam, th.optim.AdamW, th.optim.RMSprop, th.optim.SGD),
    ),
)

TYPE, SERIALIZED = ":type:", ":serialized:"
_STATE_DICTS = {"policy", "policy.optimizer"}  # _get_torch_save_params() of every allow-listed algorithm
_CLASS_TYPES = ("<class 'abc.ABCMeta'>", "<class 'type'>")
_SCHEDULE_NAMES = ("FloatSchedule", "ConstantSchedule", "LinearSchedule")
_SCHEDULE_TYPES = {f"<class 'stable_baselines3.common.utils.{n}'>": n for n in _SCHEDULE_NAMES}
_SCHEDULE_TYPES["<class 'rl_zoo3.utils.SimpleLinearSchedule'>"] = "SimpleLinearSchedule"
_OBS, _ARRAY = ("<class 'collections.OrderedDict'>", "<class 'dict'>"), ("<class 'numpy.ndarray'>",)
# Pickled fields the model resets (``learn``) or rebuilds (``_setup_model``): None, never decoded.
_RESET = dict.fromkeys(("_last_obs", "_last_original_obs"), _OBS + _ARRAY) | {"_last_episode_starts": _ARRAY}
_RESET |= dict.fromkeys(("ep_info_buffer", "ep_success_buffer"), ("<class 'collections.deque'>",))
_RESET |= dict.fromkeys(("lr_schedule", "exploration_schedule"), tuple(_SCHEDULE_TYPES))
_SCHEDULE_FIELDS = ("learning_rate", "clip_range", "clip_range_vf", "ent_coef")
_BUFFER_FIELDS = ("replay_buffer_class", "rollout_buffer_class")
_TRAIN_FREQ_TYPE = "<class 'stable_baselines3.common.type_aliases.TrainFreq'>"
_METHOD_REPR = re.compile(r"<function ([\w.]+)\.\w+ at 0x[0-9a-f]+>")
_CLASS_REPR = re.compile(r"<class '([\w.]+)'>")
_SPACE_TYPE = re.compile(r"<class 'gymnasium\.spaces\.\w+\.(\w+)'>")
_MAX_DATA_BYTES = 64 * 2**20  # the JSON of a normal zip is a few kB
# SB3's _excluded_save_params: never in a zip SB3 wrote. ``env`` above all: SB3's load would pass it
# to the constructor, which gym.make()s a string (and imports the module of a "module:Env" id).
_NEVER_SAVED = {"env", "device", "policy", "replay_buffer", "rollout_buffer", "_vec_normalize_env"}
_NEVER_SAVED |= {"_episode_storage", "_logger", "_custom_logger", "q_net", "q_net_target"}
_LOAD_ERRORS = (TypeError, ValueError, KeyError, AttributeError, IndexError, AssertionError, RuntimeError)


class SafeLoadError(ValueError):
    """A zip that :func:`load_safe` refuses or cannot read; the message names the file and the reason."""


# ---------------------------------------------------------------------- public API
def load_safe(
    path: str | os.PathLike | io.BufferedIOBase,
    algo_class: type[BaseAlgorithm] | None = None,
    env: Any = None,
    device: th.device | str = "cpu",
    custom_objects: Mapping[str, Any] | None = None,
    **kwargs: Any,
) -> BaseAlgorithm:
    """SB3's ``algo_class.load(path, env=env, device=device, **kwargs)`` with nothing unpickled.

    Same result for the zips SB3 accepts, except that the episode-statistics buffers start empty,
    ``_last_obs`` is reset, and a DQN zip without ``train_freq_json`` (written by ``MaskedSharedDQN``)
    gets DQN's default ``train_freq`` (warns) unless ``train_freq=`` is passed. ``algo_class``: an
    allow-listed algorithm or a subclass (``None``: the zip's policy's default); ``env``'s spaces must
    match the zip's; ``custom_objects`` (trusted) and ``kwargs`` as in SB3's ``load``.

    :raises SafeLoadError: (a ``ValueError``) when the file is unreadable, truncated or corrupt,
        holds a pickled field that is not on the allow-list, names a class not on it, has spaces
        unlike ``env``'s, or its weights do not fit the rebuilt policy (or a ``Box`` numpy truncated).
    """
    raw, data, params, pytorch_variables = _read_archive(path, device := get_device(device))
    variables = sorted(pytorch_variables or {})
    if set(params) - _STATE_DICTS or "policy" not in params or variables:
        got = f"weights {sorted(params)} and pytorch variables {variables}"
        raise SafeLoadError(
            f"{path}: refusing {got}: expected the state dicts {sorted(_STATE_DICTS)} and no variables"
        )
    objects = dict(custom_objects or {})
    policy_class = objects.get("policy_class") or _named_class(path, "policy_class", data)
    algo_class = _algorithm(path, algo_class, policy_class)
    objects = {**_rebuild_fields(path, data, kwargs, skip=objects), **objects, "policy_class": policy_class}
    # keys SB3 would set on the model over a method or class attribute, and those SB3 never saves
    bad = (k for k in data if not k.isidentifier() or k.startswith("__") or hasattr(algo_class, k))
    if bad := sorted({*bad, *(_NEVER_SAVED & data.keys())}):
        why = f"they would replace methods of {algo_class.__name__} or are never saved by SB3"
        raise SafeLoadError(f"{path}: refusing data keys {bad}: {why}")
    if unread := sorted(k for k, v in data.items() if _is_pickled(v) and k not in objects):
        raise SafeLoadError(f"{path}: refusing pickled fields {unread}")  # cannot happen: checked anyway
    if env is not None:
        verbose = data.get("verbose")
        env = algo_class._wrap_env(env, verbose if isinstance(verbose, int) else 0)
        for key in ("action_space", "observation_space"):
            if objects[key] != (env_space := getattr(env, key)):
                raise _mismatch(path, key, _describe(objects[key]), env_space)
    load = BaseAlgorithm.load.__func__  # type: ignore[attr-defined]  # not a subclass's override (safe=)
    try:
        return load(algo_class, io.BytesIO(raw), env=env, device=device, custom_objects=objects, **kwargs)
    except _LOAD_ERRORS as e:
        if _raised_in(e, "set_parameters"):
            why = f"the weights do not fit the rebuilt {policy_class.__name__} (another network size or env?)"
        else:
            why = f"could not rebuild {algo_class.__name__} from the zip's data and the load arguments"
        raise SafeLoadError(f"{path}: {why}: {_first_line(e)}") from None


def check_action_space(path: str | os.PathLike, action_space: spaces.Space) -> None:
    """Raise :class:`SafeLoadError` unless the zip's action space equals ``action_space``.

    Reads only the zip's JSON (no weights, nothing unpickled): a cheap check before a long run.
    """
    data = _read_archive(path)[1]
    if (saved := _space(path, "action_space", data.get("action_space"))) != action_space:
        raise _mismatch(path, "action_space", saved, action_space)


def read_zip(
    path: str | os.PathLike | io.BufferedIOBase, device: th.device | str = "cpu"
) -> tuple[dict[str, Any], dict[str, Any], dict[str, Any] | None]:
    """``(data, params, pytorch_variables)`` as SB3's ``load_from_zip_file``, but pickled fields stay
    the JSON dicts they are in the file; :class:`SafeLoadError` unless a complete zip of plain tensors."""
    return _read_archive(path, get_device(device))[1:]


def _mismatch(path: Any, key: str, saved: Any, env_space: Any) -> SafeLoadError:
    why = f"but the env's is {env_space}; use a model trained on this env configuration"
    return SafeLoadError(f"{path}: the model was trained for {key.replace('_', ' ')} {saved}, {why}")


# ---------------------------------------------------------------------- reading the zip
def _read_member(path: Any, archive: zipfile.ZipFile, name: str) -> bytes:
    try:
        if name == "data" and archive.getinfo(name).file_size > _MAX_DATA_BYTES:
            raise SafeLoadError(f"{path}: the data entry is over {_MAX_DATA_BYTES} bytes; refusing")
        return archive.read(name)
    except KeyError:
        raise SafeLoadError(f"{path}: no '{name}' entry (truncated, or not an SB3 model zip)") from None
    except (zipfile.BadZipFile, zlib.error, OSError, EOFError, ValueError, NotImplementedError) as e:
        raise SafeLoadError(f"{path}: entry '{name}' is unreadable (truncated or corrupt?): {e}") from None


def _read_archive(path: Any, device: th.device | None = None) -> tuple[bytes, dict, dict, dict | None]:
    """``(raw, data, params, pytorch_variables)``; no weights without ``device``. The file is read once:
    the bytes checked here are the bytes SB3 then loads."""
    try:
        raw = Path(path).read_bytes() if isinstance(path, str | os.PathLike) else path.read()
    except OSError as e:
        why = {FileNotFoundError: "no such file", IsADirectoryError: "is a folder, not a model zip"}
        raise SafeLoadError(f"{path}: {why.get(type(e), f'cannot read it: {e}')}") from None
    try:
        archive = zipfile.ZipFile(io.BytesIO(raw))
    except (zipfile.BadZipFile, OSError, EOFError, ValueError) as e:
        raise SafeLoadError(f"{path}: not a readable zip (truncated or corrupt?): {e}") from None
    params: dict[str, Any] = {}
    variables: dict[str, Any] | None = None
    with archive:
        try:
            data = json.loads(_read_member(path, archive, "data").decode("utf-8"))
        except (UnicodeDecodeError, json.JSONDecodeError) as e:
            raise SafeLoadError(f"{path}: the 'data' entry is not valid JSON: {e}") from None
        if not isinstance(data, dict):
            why = f"is a JSON {type(data).__name__}, expected an object"
            raise SafeLoadError(f"{path}: the 'data' entry {why}")
        if device is None:
            return raw, data, params, variables
        if "policy.pth" not in (names := archive.namelist()):
            raise SafeLoadError(f"{path}: no policy.pth (the weights) in the zip; members: {names}")
        for name in (n for n in names if n.endswith(".pth")):
            member = _read_member(path, archive, name)
            try:
                obj = th.load(io.BytesIO(member), map_location=device, weights_only=True)
            except Exception as e:  # torch raises UnpicklingError, RuntimeError, EOFError, ... by cause
                why = "is not a plain tensor file (torch.load(weights_only=True) refused it)"
                raise SafeLoadError(f"{path}: '{name}' {why}: {_first_line(e)}") from None
            if name in ("pytorch_variables.pth", "tensors.pth"):
                variables = obj
            else:
                params[name.removesuffix(".pth")] = obj
    return raw, data, params, variables


# ---------------------------------------------------------------------- rebuilding the pickled fields
def _is_pickled(value: Any) -> bool:
    return isinstance(value, dict) and SERIALIZED in value  # SB3's json_to_data test, to the letter


def _refuse(path: Any, key: str, why: str) -> SafeLoadError:
    return SafeLoadError(f"{path}: refusing field '{key}': {why}")


def _rebuild_fields(path: Any, data: Mapping[str, Any], kwargs: Mapping[str, Any], skip: Mapping) -> dict:
    """``custom_objects`` for every pickled field (but those in ``skip``): rebuilt, reset, or refused."""
    out: dict[str, Any] = {}
    for key, field in data.items():
        kind = field.get(TYPE) if _is_pickled(field) else None
        if key in skip or key == "policy_class":
            continue
        if key == "policy_kwargs":
            out[key] = _policy_kwargs(path, field)
        elif key in ("observation_space", "action_space"):
            out[key] = _space(path, key, field)
        elif not _is_pickled(field):
            continue  # a JSON value: SB3 reads it as it is
        elif key in _RESET:
            if kind not in _RESET[key]:
                raise _refuse(path, key, f"pickled {kind}, expected one of {list(_RESET[key])}")
            out[key] = None
        elif key in _SCHEDULE_FIELDS:
            out[key] = _schedule(path, key, field)
        elif key in _BUFFER_FIELDS:
            out[key] = _named_class(path, key, data)
        elif key == "train_freq":
            if kind != _TRAIN_FREQ_TYPE:
                raise _refuse(path, key, f"pickled {kind}")
            out[key] = kwargs["train_freq"] if "train_freq" in kwargs else _train_freq(path, data)
        else:
            why = f"it is pickled ({kind}) and not on the safe-load allow-list; load it with safe=False"
            raise _refuse(path, key, f"{why} only if you trust the file")
    if missing := [k for k in ("observation_space", "action_space") if k not in out and k not in skip]:
        raise SafeLoadError(f"{path}: no {missing[0]} in the zip's data")
    return out


def _named_class(path: Any, key: str, data: Mapping[str, Any]) -> type:
    """Look up ``__module__`` + the class name (from its method reprs) of a pickled class in the registry."""
    allowed = registry.POLICY_CLASSES if key == "policy_class" else registry.BUFFER_CLASSES
    if not _is_pickled(field := data.get(key)):
        raise SafeLoadError(f"{path}: {key} is missing or not an SB3 class entry")
    if field.get(TYPE) not in _CLASS_TYPES:
        raise _refuse(path, key, f"pickled {field.get(TYPE)}, expected a class")
    module = field.get("__module__")
    names = {m.group(1) for v in field.values() if isinstance(v, str) for m in _METHOD_REPR.finditer(v)}
    if len(names) > 1:
        raise _refuse(path, key, f"its methods name several classes {sorted(names)}")
    found = {c for q, c in allowed.items() if (m := q.rpartition("."))[0] == module and names <= {m[2]}}
    if len(found) != 1:
        named = f"{module}.{next(iter(names))}" if names else f"a class of module {module!r}"
        why = f"{named} is not on the safe-load allow-list ({', '.join(sorted(allowed))})"
        raise _refuse(path, key, f"{why}; load it with safe=False only if you trust the file")
    return found.pop()


def _algorithm(path: Any, algo_class: type[BaseAlgorithm] | None, policy_class: type) -> type[BaseAlgorithm]:
    """``algo_class`` if it is allowed to load ``policy_class``, or the policy's default algorithm."""
    if algo_class is None:
        if policy_class not in registry.DEFAULT_ALGORITHM:
            raise SafeLoadError(f"{path}: no algorithm is registered for {policy_class.__name__}; pass one")
        return registry.DEFAULT_ALGORITHM[policy_class]
    if (base := next((c for c in algo_class.__mro__ if c in ALGORITHMS), None)) is None:
        listed = ", ".join(c.__name__ for c in ALGORITHMS)
        why = f"is not on the safe-load allow-list ({listed}); use its own load() for trusted files"
        raise SafeLoadError(f"algo_class={algo_class.__name__} {why}")
    if policy_class not in ALGORITHMS[base]:
        uses = f"{algo_class.__name__} uses ({', '.join(c.__name__ for c in ALGORITHMS[base])})"
        why = f"is not one {uses}; was it saved by another algorithm?"
        raise SafeLoadError(f"{path}: the zip's policy {policy_class.__name__} {why}")
    return algo_class


def _policy_kwargs(path: Any, field: Any) -> dict[str, Any]:
    """JSON values; a pickled dict's ``<class 'module.Name'>`` values looked up in the registry."""
    if not _is_pickled(field):
        if not isinstance(field, dict):
            raise SafeLoadError(f"{path}: policy_kwargs is a {type(field).__name__}, expected a mapping")
        return dict(field)
    if field.get(TYPE) != "<class 'dict'>":
        raise _refuse(path, "policy_kwargs", f"pickled {field.get(TYPE)}, expected a dict")
    out = {}
    for key, value in ((k, v) for k, v in field.items() if k not in (TYPE, SERIALIZED)):
        if isinstance(value, str) and (m := _CLASS_REPR.fullmatch(value)):
            if (value := registry.KWARG_CLASSES.get(m.group(1))) is None:
                why = f"not on the safe-load allow-list ({', '.join(sorted(registry.KWARG_CLASSES))})"
                raise SafeLoadError(f"{path}: refusing policy_kwargs['{key}'] = {m.group(1)}: {why}")
        elif isinstance(value, str) and value[:1] in "<{[(":
            raise SafeLoadError(f"{path}: refusing policy_kwargs['{key}'] = {value[:80]!r}: a pickled object")
        out[key] = value
    return out


def _train_freq(path: Any, data: Mapping[str, Any]) -> Any:
    """``train_freq`` is stored only pickled; ``MaskedSharedDQN`` adds a JSON copy, ``train_freq_json``."""
    mirror = data.get("train_freq_json")
    if isinstance(mirror, list) and len(mirror) == 2 and mirror[1] in ("step", "episode"):
        try:
            return (_count(mirror[0]), mirror[1])
        except ValueError as e:
            raise SafeLoadError(f"{path}: train_freq_json: {e}") from None
    value = inspect.signature(DQN.__init__).parameters["train_freq"].default  # the allow-listed DQNs'
    why = "(pass train_freq=... to continue training with another)"
    warnings.warn(
        f"{path}: train_freq is stored only as a pickle; using DQN's default {value!r} {why}", stacklevel=4
    )
    return value


def _raised_in(error: BaseException | None, function: str) -> bool:
    """True if ``error`` (or an error it was raised while handling) passed through ``function``."""
    while error is not None:
        if any(frame.f_code.co_name == function for frame, _ in traceback.walk_tb(error.__traceback__)):
            return True
        error = error.__context__
    return False


def _first_line(error: BaseException) -> str:
    return str(error).splitlines()[0] if str(error).strip() else type(error).__name__


# ---------------------------------------------------------------------- spaces and schedules
_DTYPES = {n: np.dtype(n) for n in ("float16", "float32", "float64", "bool")}
_DTYPES |= {f"{s}int{b}": np.dtype(f"{s}int{b}") for s in ("", "u") for b in (8, 16, 32, 64)}


def _count(value: Any) -> int:
    if isinstance(value, bool) or not isinstance(value, int | float) or value != int(value) or value < 1:
        raise ValueError(f"{value!r} is not a positive integer")
    return int(value)


def _finite(value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not np.isfinite(value):
        raise ValueError(f"{value!r} is not a finite number")
    return float(value)


def _box(low: Any, high: Any, shape: Any, dtype: Any) -> spaces.Box:
    shape = tuple(_count(n) for n in shape)
    if np.prod(shape, dtype=float) > 2**26:  # the bounds are built in memory
        raise ValueError(f"shape {shape} is over 2**26 values")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the precision warning of a float64 → float32 cast
        bounds = [np.broadcast_to(np.asarray(b), shape).astype(_DTYPES[dtype]) for b in (low, high)]
        return spaces.Box(bounds[0], bounds[1], shape, _DTYPES[dtype])


def _dict(inner: Any) -> spaces.Dict:
    if not isinstance(inner, dict) or not all(isinstance(s, spaces.Space) for s in inner.values()):
        raise ValueError(f"{inner!r} is not a mapping of spaces")
    return spaces.Dict(inner)


_SPACES: dict[str, Callable[..., Any]] = {
    "Box": _box,
    "Dict": _dict,
    "Discrete": lambda n, start=0: spaces.Discrete(_count(n), start=int(start)),
    "MultiBinary": lambda n: spaces.MultiBinary(_count(n) if isinstance(n, int) else [_count(i) for i in n]),
    "MultiDiscrete": lambda nvec: spaces.MultiDiscrete(
        np.asarray([_count(n) for n in np.ravel(nvec)]).reshape(np.shape(nvec))
    ),
}


def _space(path: Any, key: str, field: Any) -> spaces.Space:
    """A pickled gymnasium space rebuilt from its JSON attributes (the pickle is not decoded)."""
    if not _is_pickled(field):
        raise SafeLoadError(f"{path}: no {key} in the zip's data")
    kind = m.group(1) if (m := _SPACE_TYPE.fullmatch(str(field.get(TYPE)))) else None
    if kind not in _SPACES:
        why = f"pickled {field.get(TYPE)} is not a space type the safe loader rebuilds ({', '.join(_SPACES)})"
        raise _refuse(path, key, why)
    f = field.get  # the call its JSON attributes describe (attacker text: only parsed, by _evaluate)
    low, high = f("low_repr") or f("low"), f("high_repr") or f("high")
    text = {
        "Dict": f"Dict({f('spaces')})",
        "Box": f"Box({low}, {high}, {f('_shape')}, {f('dtype')})",
        "Discrete": f"Discrete({f('n')}, start={f('start', 0)})",
    }.get(kind, f"{kind}({f('nvec' if kind == 'MultiDiscrete' else 'n')})")
    if not isinstance(space := _evaluate(path, key, text, _SPACES), getattr(spaces, kind)):
        raise _refuse(path, key, f"its attributes describe {space!r}, not a {kind}")
    return space


def _describe(space: Any) -> str:
    """A space as the errors show it: Box bounds left out (they are long and rarely the difference)."""
    if isinstance(space, spaces.Dict):
        return "Dict(" + ", ".join(f"{k!r}: {_describe(s)}" for k, s in space.spaces.items()) + ")"
    return f"Box(shape={space.shape}, dtype={space.dtype})" if isinstance(space, spaces.Box) else str(space)


_SCHEDULES: dict[str, Callable[..., Any]] = {
    "ConstantSchedule": lambda val: ConstantSchedule(_finite(val)),
    "LinearSchedule": lambda start, end, end_fraction: LinearSchedule(
        *map(_finite, (start, end, end_fraction))
    ),
    "SimpleLinearSchedule": lambda initial_value: LinearSchedule(_finite(initial_value), 0.0, 1.0),
    "FloatSchedule": lambda value_schedule: FloatSchedule(  # a schedule rebuilt from its repr, or a number
        value_schedule if callable(value_schedule) else _finite(value_schedule)
    ),
}


def _schedule(path: Any, key: str, field: Mapping[str, Any]) -> Callable[[float], float]:
    """A constant or linear schedule: the call its JSON attributes describe (``FloatSchedule``: a repr)."""
    if (name := _SCHEDULE_TYPES.get(field.get(TYPE))) is None:
        why = f"pickled {field.get(TYPE)} (e.g. a function) cannot be rebuilt safely; pass {key}=<value>"
        raise _refuse(path, key, f"{why} when loading, or load with safe=False if you trust the file")
    attrs = ", ".join(f"{k}={v}" for k, v in field.items() if k not in (TYPE, SERIALIZED))
    return _evaluate(path, key, f"{name}({attrs})", _SCHEDULES)


# ---------------------------------------------------------------------- a data-only repr reader
# numpy prints arrays without commas ("[-4.8 -inf]", "[[1 2]\n [3 4]]"): a gap between two values
# becomes a comma (quoted strings are kept as they are), then the text is Python syntax for ast.parse.
_GAP = re.compile(r"('[^'\\]*'|\"[^\"\\]*\")|(?<=[\w.\]])\s+(?=[-+\w.\[])")
_NAMES = {"inf": float("inf"), "nan": float("nan")}
_MAX_TEXT = 2**20


def _evaluate(path: Any, key: str, text: Any, builders: Mapping[str, Callable[..., Any]]) -> Any:
    """A repr SB3 wrote (spaces, schedules, numpy arrays) read as data: parsed, never evaluated."""
    if not isinstance(text, str) or len(text) > _MAX_TEXT:
        raise SafeLoadError(f"{path}: {key}: expected a text description under {_MAX_TEXT} characters")

    def call(name: str, args: list, kw: dict) -> Any:  # builders[name](*args, **kw): the only code reached
        if name not in builders:
            raise _refuse(
                path, key, f"{name}(...) is not one the safe loader rebuilds ({', '.join(builders)})"
            )
        try:
            return builders[name](*args, **kw)
        except (TypeError, ValueError, KeyError, OverflowError, AssertionError) as e:
            raise SafeLoadError(f"{path}: {key}: cannot rebuild {name}(...): {_first_line(e)}") from None

    try:
        return _walk(ast.parse(_GAP.sub(lambda m: m.group(1) or ",", text.strip()), mode="eval").body, call)
    except SafeLoadError:
        raise
    except (SyntaxError, ValueError, RecursionError, MemoryError) as e:
        why = "nested too deeply" if isinstance(e, RecursionError | MemoryError) else _first_line(e)
        raise SafeLoadError(f"{path}: {key}: cannot read {text[:200]!r}: {why}") from None


def _walk(node: ast.AST, call: Callable[[str, list, dict], Any]) -> Any:
    """The value of a parsed repr; ``call`` (a builder) is the only code it reaches."""
    match node:
        case ast.Constant(value=value) if value is Ellipsis:  # numpy's "..." in a long array (a Box's bounds)
            raise ValueError("numpy printed it truncated ('...'): the values are not in the zip")
        case ast.Constant(value=int() | float() | str() | None as value):
            return value
        case ast.UnaryOp(op=ast.USub() | ast.UAdd() as op, operand=operand):
            if isinstance(value := _walk(operand, call), bool) or not isinstance(value, int | float):
                raise ValueError("a sign before a non-number")
            return -value if isinstance(op, ast.USub) else value
        case ast.Name(id=name) if name in _NAMES or name in _DTYPES:
            return _NAMES.get(name, name)
        case ast.Tuple(elts=items):
            return tuple(_walk(i, call) for i in items)
        case ast.List(elts=items):
            return [_walk(i, call) for i in items]
        case ast.Dict(keys=keys, values=values) if all(isinstance(k, ast.Constant) for k in keys):
            return {_walk(k, call): _walk(v, call) for k, v in zip(keys, values, strict=True)}
        case ast.Call(func=ast.Name(id=name), args=args, keywords=kws) if all(k.arg for k in kws):
            return call(name, [_walk(a, call) for a in args], {k.arg: _walk(k.value, call) for k in kws})
    raise ValueError(f"unexpected {type(node).__name__}")

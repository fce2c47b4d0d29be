"""RL-Baselines3-Zoo integration: algorithm names, Optuna samplers, and a patched experiment manager.

MODEL.md §10: training goes through rl-zoo3 (eval, checkpoints, TensorBoard, Optuna). rl-zoo3 looks an
algorithm up by name in three module-level dicts (``rl_zoo3.utils.ALGOS``, which ``rl_zoo3.train``,
``rl_zoo3.enjoy`` and ``rl_zoo3.exp_manager`` import by reference, and ``rl_zoo3.hyperparams_opt``'s
``HYPERPARAMS_SAMPLER`` / ``HYPERPARAMS_CONVERTER``). :func:`register` adds ours to them.

Every experiment of MODEL.md §10 is its own name, so its logs land in ``logs/<name>/<env>_<run>``:

=====================  ===================  =====================================================
name                   class                what differs (``zoo_configs/<name>.yml``)
=====================  ===================  =====================================================
``sdqn``               MaskedSharedDQN      the proposal
``mutual``             MaskedSharedDQN      ``equal_clusters: true`` (mutual-learning benchmark)
``sdqn2d``             MaskedSharedDQN      ``flight_dims: 2``
``sdqn_nomask``        MaskedSharedDQN      ``action_masking: false``
``sdqn_oma``           MaskedSharedDQN      ``access: oma``
``sdqn_norecluster``   MaskedSharedDQN      ``recluster_interval_s: null``
``dqn``                IndependentDQN       ``observe_agent_index: true``: one net and buffer per UAV
``maskppo``            MaskedObsPPO         sb3-contrib MaskablePPO, evaluated with masks
``sb3dqn``             SB3 DQN              plain DQN, masks ignored (reference; no YAML)
=====================  ===================  =====================================================

In this project ``dqn`` IS the paper's independent-DQN baseline (MODEL.md §10), not SB3's DQN: rl-zoo3's
``dqn`` entry is replaced, and SB3's plain DQN stays reachable as ``sb3dqn``.

**Configs.** The paper's hyperparameters are written once, in ``sdqn.yml``; the other DQN-family YAMLs
name it as their ``base`` and add only their ``env_kwargs`` (:func:`read_config` resolves them).
``sdqn_plus.yml`` and ``maskppo.yml`` have hyperparameters of their own. A run's env is its config's
``env_kwargs`` with the command line's ``--env-kwargs`` (and a campaign variant's) merged over it key
by key, by :func:`merge_env_kwargs` alone: preflight, training, enjoy and the campaign all call it.
"""

from __future__ import annotations

import contextlib
import importlib
import os
import re
from collections import OrderedDict
from collections.abc import Callable, Iterable, Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from pprint import pprint
from typing import Any, ClassVar

import optuna
import rl_zoo3.exp_manager
import rl_zoo3.hyperparams_opt as zoo_opt
import rl_zoo3.utils
import yaml
from huggingface_sb3 import EnvironmentName
from stable_baselines3 import DQN
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.callbacks import BaseCallback, CheckpointCallback
from stable_baselines3.common.vec_env import VecEnv

from sb3_sdqn.callbacks import AtomicCheckpointCallback, latest_checkpoint
from sb3_sdqn.cli_checks import CLIError, yaml_error_text
from sb3_sdqn.dqn import MaskedSharedDQN
from sb3_sdqn.independent import IndependentDQN
from sb3_sdqn.policies import ObsKeysExtractor
from sb3_sdqn.ppo import MaskedObsPPO

SHARED_DQN_NAMES = (
    "sdqn", "mutual", "sdqn2d", "sdqn_nomask", "sdqn_oma", "sdqn_norecluster", "sdqn_plus", "sdqn_plus_v1"
)  # fmt: skip
"""The experiments that train ``MaskedSharedDQN`` (each has its ``zoo_configs/<name>.yml``)."""

ALGO_CLASSES: dict[str, type[BaseAlgorithm]] = {
    **dict.fromkeys(SHARED_DQN_NAMES, MaskedSharedDQN),
    "dqn": IndependentDQN,
    "maskppo": MaskedObsPPO,
    "sb3dqn": DQN,
}
"""Every name this project adds to rl-zoo3's ``ALGOS``."""

NET_WIDTHS = (32, 70, 128, 256)
"""Hidden-layer widths the DQN sampler tries (70 is the paper's, MODEL.md §10)."""


# ---------------------------------------------------------------------- Optuna: the DQN family
def convert_masked_dqn_params(params: dict[str, Any]) -> dict[str, Any]:
    """Turn an Optuna trial's ``params`` (as suggested) into model keyword arguments.

    Only ``net_width`` needs converting: to ``policy_kwargs={"net_arch": [net_width]}`` (one hidden
    layer, as the paper's network). rl-zoo3 calls this to re-create a trial (``--trial-id``).
    """
    hyperparams = dict(params)
    hyperparams["policy_kwargs"] = {"net_arch": [int(hyperparams.pop("net_width"))]}
    return hyperparams


def sample_masked_dqn_params(
    trial: optuna.Trial, n_actions: int, n_envs: int, additional_args: dict[str, Any]
) -> dict[str, Any]:
    """Optuna search space for ``MaskedSharedDQN`` / ``IndependentDQN`` (rl-zoo3 sampler signature).

    Samples learning rate, batch size, buffer size, target update interval (turns), exploration
    fraction, γ (per turn: a time step of U turns is discounted by γ^U, MODEL.md §10) and the hidden
    width. The rest (MSE loss, one gradient step per turn, ε 0.9 → 0, ...) stays as in the YAML.
    """
    params = {
        "learning_rate": trial.suggest_float("learning_rate", 1e-4, 1e-2, log=True),
        "batch_size": trial.suggest_categorical("batch_size", [32, 64, 128, 256]),
        "buffer_size": trial.suggest_categorical("buffer_size", [5_000, 10_000, 50_000, 100_000]),
        "target_update_interval": trial.suggest_categorical(
            "target_update_interval", [500, 1000, 2000, 5000]
        ),
        "exploration_fraction": trial.suggest_float("exploration_fraction", 0.1, 0.9),
        "gamma": trial.suggest_categorical("gamma", [0.9, 0.95, 0.98, 0.99, 0.995]),
        "net_width": trial.suggest_categorical("net_width", list(NET_WIDTHS)),
    }
    return convert_masked_dqn_params(params)


# ---------------------------------------------------------------------- Optuna: MaskablePPO
def _read_obs_only(hyperparams: dict[str, Any]) -> dict[str, Any]:
    """Keep the mask out of the network's input: rl-zoo3's PPO search replaces ``policy_kwargs``."""
    policy_kwargs = hyperparams.get("policy_kwargs", {})
    hyperparams["policy_kwargs"] = {**policy_kwargs, "features_extractor_class": ObsKeysExtractor}
    return hyperparams


def convert_maskppo_params(params: dict[str, Any]) -> dict[str, Any]:
    """rl-zoo3's on-policy converter, plus ``ObsKeysExtractor`` (the network reads ``"obs"`` only)."""
    return _read_obs_only(zoo_opt.convert_onpolicy_params(params))


def sample_maskppo_params(
    trial: optuna.Trial, n_actions: int, n_envs: int, additional_args: dict[str, Any]
) -> dict[str, Any]:
    """rl-zoo3's PPO search space, plus ``ObsKeysExtractor`` (the network reads ``"obs"`` only)."""
    return _read_obs_only(zoo_opt.sample_ppo_params(trial, n_actions, n_envs, additional_args))


SAMPLERS: dict[str, Callable[..., dict[str, Any]]] = {
    **dict.fromkeys((*SHARED_DQN_NAMES, "dqn"), sample_masked_dqn_params),
    "maskppo": sample_maskppo_params,
    "sb3dqn": zoo_opt.sample_dqn_params,
}
CONVERTERS: dict[str, Callable[[dict[str, Any]], dict[str, Any]]] = {
    **dict.fromkeys((*SHARED_DQN_NAMES, "dqn"), convert_masked_dqn_params),
    "maskppo": convert_maskppo_params,
    "sb3dqn": zoo_opt.convert_offpolicy_params,
}


def config_dir() -> Path:
    """The folder of the zoo YAMLs: the installed package ``zoo_configs`` (a checkout's ``zoo_configs/``)."""
    import zoo_configs  # data only: ``<algo>.yml`` files beside an empty ``__init__.py``

    return Path(zoo_configs.__file__).resolve().parent


def config_path(algo: str) -> Path:
    """The zoo YAML of ``algo`` (``zoo_configs/<algo>.yml``), the ``--conf-file`` used when none is given.

    The path may not exist (an algorithm without a YAML, e.g. ``sb3dqn``); see :func:`config_algos`.
    """
    return config_dir() / f"{algo}.yml"


def config_algos() -> list[str]:
    """The ALGOs that have a zoo YAML, sorted (the Makefile's ``ALGOS`` globs the same files)."""
    return sorted(p.stem for p in config_dir().glob("*.yml"))


BASE_KEY = "base"
"""A YAML section's key naming the file whose section (same env) it starts from; see :func:`read_config`."""


def merge_env_kwargs(
    config_kwargs: Mapping[str, Any] | None, *overrides: Mapping[str, Any] | None
) -> dict[str, Any]:
    """A run's env: the config's ``env_kwargs``, then each override over it key by key (None: none).

    The one place env settings are merged. Order: the config (YAML) < the command line's
    ``--env-kwargs`` < a campaign budget < a campaign variant. Why key by key: rl-zoo3 *replaces* the
    YAML's ``env_kwargs`` with ``--env-kwargs``, so ``ALGO=mutual ARGS='--env-kwargs n_users:9'`` would
    silently lose ``equal_clusters: true``, the very thing that makes it "mutual".
    """
    merged: dict[str, Any] = dict(config_kwargs or {})
    for layer in overrides:
        merged.update(layer or {})
    return merged


def read_config(path: str | os.PathLike, env_id: str) -> dict[str, Any]:
    """The hyperparameters of ``env_id`` (else ``default``) in a zoo config, as training uses them.

    ``path`` is what rl-zoo3's ``--conf-file`` takes: a YAML file, a ``.py`` file defining
    ``hyperparams`` (run, as rl-zoo3 runs it) or a module name with ``hyperparams``. A YAML section
    with ``base: <file>`` (relative to its own folder) is that file's section with this one's keys
    over it; ``env_kwargs`` merge key by key (:func:`merge_env_kwargs`), every other key replaces.

    :raises CLIError: naming the file, for a missing or malformed config, a missing section, a
        section or ``env_kwargs`` that is not a mapping, or a missing or circular ``base``.
    """
    return _read_section(str(path), env_id, ())


def _read_section(config: str, env_id: str, chain: tuple[Path, ...]) -> dict[str, Any]:
    content = _read_hyperparams_dict(config)
    if not isinstance(content, dict):
        raise CLIError(f"--conf-file {config}: expected a mapping of env ids to hyperparameters")
    section = content.get(env_id, content.get("default"))
    if section is None:
        raise CLIError(
            f"--conf-file {config}: no section {env_id!r} (or 'default'); it has {sorted(content)}"
        )
    if not isinstance(section, dict):
        raise CLIError(
            f"--conf-file {config}: section {env_id!r} is a {type(section).__name__}, expected a mapping"
        )
    section = dict(section)
    env_kwargs = section.get("env_kwargs", {})
    if env_kwargs is not None and not isinstance(env_kwargs, dict):
        raise CLIError(f"--conf-file {config}: env_kwargs is {env_kwargs!r}, expected a mapping")
    if BASE_KEY not in section:
        return section
    base = Path(config).parent / str(section.pop(BASE_KEY))
    here = Path(config).resolve()
    if base.resolve() in (*chain, here):
        raise CLIError(f"--conf-file {config}: base {base} is circular")
    if not base.is_file():
        raise CLIError(f"--conf-file {config}: base {base}: no such file")
    resolved = _read_section(str(base), env_id, (*chain, here))
    if "env_kwargs" in section:
        section["env_kwargs"] = merge_env_kwargs(resolved.get("env_kwargs"), section["env_kwargs"])
    return {**resolved, **section}


def _read_hyperparams_dict(config: str) -> Any:
    """The whole config as rl-zoo3's ``read_hyperparameters`` loads it (every env's section)."""
    if config.endswith((".yml", ".yaml")):
        path = Path(config)
        if not path.is_file():
            raise CLIError(f"--conf-file {config}: no such file")
        try:
            return yaml.safe_load(path.read_text())
        except (yaml.YAMLError, UnicodeDecodeError, OSError) as e:
            raise CLIError(f"--conf-file {config}: not valid YAML{yaml_error_text(e)}") from None
    try:
        if config.endswith(".py"):
            if not Path(config).is_file():
                raise CLIError(f"--conf-file {config}: no such file")
            namespace: dict[str, Any] = {}
            exec(Path(config).read_text(), namespace)  # rl-zoo3 runs it too: the user's own config
            return namespace["hyperparams"]
        return importlib.import_module(config).hyperparams
    except CLIError:
        raise
    except Exception as e:
        raise CLIError(f"--conf-file {config}: cannot read hyperparams: {type(e).__name__}: {e}") from None


def register() -> None:
    """Add this project's algorithms, samplers and converters to rl-zoo3's lookup dicts.

    Idempotent (it sets the same entries each time). Must run before ``rl_zoo3.train.train()`` /
    ``rl_zoo3.enjoy.enjoy()`` build their parsers: ``--algo`` choices are read from ``ALGOS`` then.
    """
    rl_zoo3.utils.ALGOS.update(ALGO_CLASSES)
    zoo_opt.HYPERPARAMS_SAMPLER.update(SAMPLERS)
    zoo_opt.HYPERPARAMS_CONVERTER.update(CONVERTERS)


# ---------------------------------------------------------------------- experiment manager
@dataclass(frozen=True)
class Overrides:
    """A run's dict-valued command-line settings, handed to :class:`ExperimentManager` as dicts.

    :param env_kwargs: ``--env-kwargs``, merged over the config's (:func:`merge_env_kwargs`).
    :param eval_env_kwargs: ``--eval-env-kwargs`` (empty: the eval env is the training env).
    :param hyperparams: ``-params``, replacing the config's values.
    :param unsafe_load: load ``--trained-agent`` with SB3's unpickling ``load``.
    """

    env_kwargs: Mapping[str, Any] = field(default_factory=dict)
    eval_env_kwargs: Mapping[str, Any] = field(default_factory=dict)
    hyperparams: Mapping[str, Any] = field(default_factory=dict)
    unsafe_load: bool = False


class ExperimentManager(rl_zoo3.exp_manager.ExperimentManager):
    """rl-zoo3's ``ExperimentManager`` with the fixes this project needs; everything else unchanged.

    1. Eval env kwargs: rl-zoo3 builds the eval env with the *command-line* ``--env-kwargs`` (``{}``
       when none), not the YAML's ``env_kwargs``, so ``sdqn_oma`` would be evaluated on NOMA and
       ``dqn`` (extra ``"agent"`` key) would crash. Here the eval env gets the training env's kwargs
       unless ``--eval-env-kwargs`` is given.
    2. ``--save-freq`` checkpoints: rl-zoo3 adds SB3's ``CheckpointCallback`` without the replay
       buffer and with in-place writes; here it is ``AtomicCheckpointCallback`` saving the replay
       buffer when ``--save-replay-buffer`` is set (resume needs both, MODEL.md §10).
    3. Resume buffer: ``-i`` loads ``replay_buffer.pkl`` only (the final run's); a checkpoint
       ``<prefix>_<N>_steps.zip`` here also loads its own ``<prefix>_replay_buffer_<N>_steps.pkl``.
    4. Resume counters: rl-zoo3 calls ``learn(n_timesteps)`` with ``reset_num_timesteps=True``, so
       ε, ``learning_starts`` and the step count would restart at 0. Here a resumed run continues
       its counters (:class:`ContinueCounters`) and trains up to ``n_timesteps``, the total budget.
    5. Resume load: the ``-i`` zip is read with the safe loader (nothing unpickled; the replay
       buffer, the run's own, is still SB3's pickle) unless ``unsafe_load`` is set.
    6. Config: read by :func:`read_config` (a YAML's ``base`` resolved), and the env is
       :func:`merge_env_kwargs` of its ``env_kwargs`` and ``--env-kwargs`` (rl-zoo3 replaces them).
    7. Dicts: ``overrides`` (from :func:`sb3_sdqn.train.run`) are the run's ``--env-kwargs``,
       ``--eval-env-kwargs`` and ``-params`` as dicts, so they never pass through rl-zoo3's
       ``key:<python expression>`` strings; ``args.yml`` still records them.

    ``training_started`` tells the CLI whether a failure happened during set-up (its output is
    then removed) or during training (checkpoints are kept).
    """

    unsafe_load: bool = False
    training_started: ClassVar[bool] = False

    def __init__(self, *args: Any, overrides: Overrides | None = None, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        if overrides is None:
            return
        self.unsafe_load = overrides.unsafe_load
        self.custom_hyperparams = dict(overrides.hyperparams) or None
        self.env_kwargs = dict(overrides.env_kwargs)
        self._eval_env_kwargs_args = dict(overrides.eval_env_kwargs) or None
        self.eval_env_kwargs = self._eval_env_kwargs_args or self.env_kwargs
        namespace = self.args  # what rl-zoo3 writes to args.yml: as if given on its command line
        namespace.hyperparams, namespace.env_kwargs = self.custom_hyperparams, dict(self.env_kwargs) or None
        namespace.eval_env_kwargs = self._eval_env_kwargs_args

    def learn(self, model: BaseAlgorithm) -> None:
        type(self).training_started = True
        super().learn(model)

    def read_hyperparameters(self) -> tuple[dict[str, Any], dict[str, Any]]:
        """Fix 6: rl-zoo3's ``read_hyperparameters`` (2.9), reading with :func:`read_config`.

        Rewritten rather than extended: rl-zoo3's reads the file itself (it knows no ``base``) and
        replaces the YAML's ``env_kwargs`` with ``--env-kwargs``. Like rl-zoo3's, the config's
        section is updated by an Optuna trial's and ``-params``' values; ``saved`` is sorted.
        """
        print(f"Loading hyperparameters from: {self.config}")
        hyperparams = read_config(self.config, self.env_name.gym_id)
        if self.storage and self.study_name and self.trial_id:
            print("Loading from Optuna study...")
            hyperparams.update(self.load_trial(self.storage, self.study_name, self.trial_id))
        hyperparams.update(self.custom_hyperparams or {})
        self.env_kwargs = merge_env_kwargs(hyperparams.get("env_kwargs"), self.env_kwargs)
        if self.env_kwargs or "env_kwargs" in hyperparams:  # config.yml then records the env
            hyperparams["env_kwargs"] = self.env_kwargs
        saved = OrderedDict((key, hyperparams[key]) for key in sorted(hyperparams))
        print("Default hyperparameters for environment (ones being tuned will be overridden):")
        pprint(saved)
        return hyperparams, saved

    def _preprocess_hyperparams(self, hyperparams: dict[str, Any]) -> tuple[Any, ...]:
        result = super()._preprocess_hyperparams(hyperparams)
        if self._eval_env_kwargs_args is None:  # fix 1
            self.eval_env_kwargs = self.env_kwargs
        return result

    def create_callbacks(self) -> None:
        super().create_callbacks()
        for i, callback in enumerate(self.callbacks):  # fix 2: only the one rl-zoo3 made for --save-freq
            if type(callback) is CheckpointCallback:
                self.callbacks[i] = AtomicCheckpointCallback(
                    save_freq=callback.save_freq,
                    save_path=callback.save_path,
                    name_prefix=callback.name_prefix,
                    save_replay_buffer=self.save_replay_buffer,
                    save_vecnormalize=True,
                    verbose=callback.verbose,
                )

    def _load_pretrained_agent(self, hyperparams: dict[str, Any], env: VecEnv) -> BaseAlgorithm:
        with safe_loading(enabled=not self.unsafe_load, names=[self.algo]):  # fix 5
            model = super()._load_pretrained_agent(hyperparams, env)
        buffer = checkpoint_replay_buffer(self.trained_agent)  # fix 3
        if buffer is not None and hasattr(model, "load_replay_buffer"):
            print(f"Loading checkpoint replay buffer {buffer}")
            model.load_replay_buffer(buffer, truncate_last_traj=self.truncate_last_trajectory)
        if model.num_timesteps > 0:  # fix 4; first, so the progress bar sees the restored count
            self.callbacks.insert(0, ContinueCounters(model.num_timesteps, model._episode_num))
        return model


class ContinueCounters(BaseCallback):
    """Restore a loaded model's step and episode counters once ``learn`` has reset them.

    Why: rl-zoo3 resumes with ``learn(n_timesteps, reset_num_timesteps=True)``, which zeroes
    ``num_timesteps``. Restored at training start (after SB3's reset, before the first step), the
    loop goes on from the checkpoint's step to ``n_timesteps``, so ε, ``learning_starts`` and the
    checkpoint names continue. (Passing ``reset_num_timesteps=False`` instead would mean copying
    rl-zoo3's ``learn``.)

    :param num_timesteps: the loaded model's ``num_timesteps``.
    :param episode_num: the loaded model's ``_episode_num``.
    """

    def __init__(self, num_timesteps: int, episode_num: int) -> None:
        super().__init__()
        self.resume_timesteps, self.resume_episodes = int(num_timesteps), int(episode_num)

    def _on_training_start(self) -> None:
        self.model.num_timesteps = self.model._num_timesteps_at_start = self.resume_timesteps
        self.model._episode_num = self.resume_episodes
        print(f"Resuming at step {self.resume_timesteps} (episode {self.resume_episodes})")

    def _on_step(self) -> bool:
        return True


class SafeLoader:
    """Stands in for an algorithm class in rl-zoo3's ``ALGOS``: ``load`` goes through ``load_safe``.

    rl-zoo3's ``enjoy`` and ``-i`` only call ``ALGOS[algo].load(path, ...)``. An algorithm that is not
    on the safe loader's allow-list is refused with a hint to ``--unsafe-load``.
    """

    def __init__(self, algo_class: type[BaseAlgorithm], name: str) -> None:
        self.algo_class, self.name = algo_class, name

    def load(
        self, path: str | os.PathLike, env: Any = None, device: Any = "auto", **kwargs: Any
    ) -> BaseAlgorithm:
        from sb3_sdqn.safe_load import ALGORITHMS, SafeLoadError, load_safe

        if not any(issubclass(self.algo_class, c) for c in ALGORITHMS):
            raise SafeLoadError(
                f"--algo {self.name} ({self.algo_class.__name__}) has no safe loader (it supports "
                f"{', '.join(c.__name__ for c in ALGORITHMS)}); pass --unsafe-load (UNSAFE_LOAD=1) "
                "only if you trust the model file"
            )
        kwargs.pop("print_system_info", None)
        return load_safe(path, self.algo_class, env=env, device=device, **kwargs)


@contextlib.contextmanager
def safe_loading(enabled: bool = True, names: Iterable[str] | None = None) -> Iterator[None]:
    """While active, ``rl_zoo3.utils.ALGOS[name].load`` is the safe loader (for ``names``, default all)."""
    algos = rl_zoo3.utils.ALGOS
    saved = dict(algos)
    if enabled:
        for name in list(algos) if names is None else names:
            if name in algos and not isinstance(algos[name], SafeLoader):
                algos[name] = SafeLoader(algos[name], name)  # type: ignore[assignment]
    try:
        yield
    finally:
        algos.clear()
        algos.update(saved)


_CHECKPOINT = re.compile(r"(?P<prefix>.+)_(?P<steps>\d+)_steps\.zip")


def checkpoint_replay_buffer(model_path: str | os.PathLike) -> Path | None:
    """The replay buffer saved with checkpoint ``<prefix>_<N>_steps.zip``, if it exists, else None."""
    path = Path(model_path)
    match = _CHECKPOINT.fullmatch(path.name)
    if match is None:
        return None
    buffer = path.with_name(f"{match['prefix']}_replay_buffer_{match['steps']}_steps.pkl")
    return buffer if buffer.is_file() else None


def latest_run_checkpoint(log_folder: str | os.PathLike, algo: str, env_id: str) -> Path | None:
    """Newest complete checkpoint of ``algo`` on ``env_id``: in the newest run folder that has one.

    Runs are ``<log_folder>/<algo>/<env>_<id>`` (rl-zoo3's layout); a resumed run gets a new id and
    continues the step count, so the highest id with a complete checkpoint holds the newest one.
    """
    env_name = EnvironmentName(env_id)
    runs = []
    for run in Path(log_folder, algo).glob(f"{env_name}_*"):
        run_id = run.name[len(env_name) + 1 :]
        if run.is_dir() and run_id.isdigit():
            runs.append((int(run_id), run))
    for _, run in sorted(runs, reverse=True):
        if (found := latest_checkpoint(run)) is not None:
            return found
    return None

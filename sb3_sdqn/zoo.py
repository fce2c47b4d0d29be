"""RL-Baselines3-Zoo integration: algorithm names, Optuna samplers, and a patched experiment manager.

MODEL.md §10: training goes through rl-zoo3 (eval, checkpoints, TensorBoard, Optuna). rl-zoo3 looks an
algorithm up by name in three module-level dicts (``rl_zoo3.utils.ALGOS``, which ``rl_zoo3.train``,
``rl_zoo3.enjoy`` and ``rl_zoo3.exp_manager`` import by reference, and ``rl_zoo3.hyperparams_opt``'s
``HYPERPARAMS_SAMPLER`` / ``HYPERPARAMS_CONVERTER``). :func:`register` adds ours to them.

Every experiment of MODEL.md §10 is its own name, so its logs land in ``logs/<name>/<env>_<run>``:

=====================  ===================  =====================================================
name                   class                what differs (only ``env_kwargs`` in its YAML)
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
"""

from __future__ import annotations

import contextlib
import os
import re
from collections.abc import Callable, Iterable, Iterator
from pathlib import Path
from typing import Any, ClassVar

import optuna
import rl_zoo3.exp_manager
import rl_zoo3.hyperparams_opt as zoo_opt
import rl_zoo3.utils
from huggingface_sb3 import EnvironmentName
from stable_baselines3 import DQN
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.callbacks import BaseCallback, CheckpointCallback
from stable_baselines3.common.vec_env import VecEnv

from sb3_sdqn.callbacks import AtomicCheckpointCallback, latest_checkpoint
from sb3_sdqn.dqn import MaskedSharedDQN
from sb3_sdqn.independent import IndependentDQN
from sb3_sdqn.policies import ObsKeysExtractor
from sb3_sdqn.ppo import MaskedObsPPO

SHARED_DQN_NAMES = ("sdqn", "mutual", "sdqn2d", "sdqn_nomask", "sdqn_oma", "sdqn_norecluster", "sdqn_plus")
"""The experiments that train ``MaskedSharedDQN`` (they differ only by ``env_kwargs``)."""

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
    """The ALGOs that have a zoo YAML, sorted."""
    return sorted(p.stem for p in config_dir().glob("*.yml"))


def register() -> None:
    """Add this project's algorithms, samplers and converters to rl-zoo3's lookup dicts.

    Idempotent (it sets the same entries each time). Must run before ``rl_zoo3.train.train()`` /
    ``rl_zoo3.enjoy.enjoy()`` build their parsers: ``--algo`` choices are read from ``ALGOS`` then.
    """
    rl_zoo3.utils.ALGOS.update(ALGO_CLASSES)
    zoo_opt.HYPERPARAMS_SAMPLER.update(SAMPLERS)
    zoo_opt.HYPERPARAMS_CONVERTER.update(CONVERTERS)


# ---------------------------------------------------------------------- experiment manager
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

    6. ``--env-kwargs`` override the YAML's ``env_kwargs`` key by key instead of replacing them.

    ``training_started`` tells the CLI whether a failure happened during set-up (its output is
    then removed) or during training (checkpoints are kept).
    """

    unsafe_load: ClassVar[bool] = False
    training_started: ClassVar[bool] = False

    def learn(self, model: BaseAlgorithm) -> None:
        type(self).training_started = True
        super().learn(model)

    def read_hyperparameters(self) -> tuple[dict[str, Any], dict[str, Any]]:
        """Fix 6: ``--env-kwargs`` override the YAML's ``env_kwargs`` key by key.

        rl-zoo3 replaces the whole dict, so ``ALGO=mutual ARGS='--env-kwargs n_users:4'`` would
        silently drop ``equal_clusters: true``, the very thing that makes it "mutual".
        """
        cli_kwargs, self.env_kwargs = dict(self.env_kwargs), {}
        hyperparams, saved = super().read_hyperparameters()
        merged = {**(hyperparams.get("env_kwargs") or {}), **cli_kwargs}
        self.env_kwargs = merged
        if merged:
            hyperparams["env_kwargs"] = saved["env_kwargs"] = merged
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

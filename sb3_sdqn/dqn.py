"""MaskedSharedDQN: SB3's DQN with invalid-action masking everywhere it picks or scores an action.

MODEL.md §10. One Q-network and one replay buffer shared by every agent of a turn-based env (the
paper's SDQN). Masks are applied in (a) random exploration, warm-up included, (b) greedy selection,
in collection and in ``predict(..., action_masks=...)``, and (c) the Bellman target's max over the
next state's valid actions. The env may be any Gymnasium env with a ``Discrete`` action space and a
``Dict`` observation holding ``"action_mask"`` (``MultiBinary(n_actions)``).
"""

from __future__ import annotations

import io
import os
import warnings
from typing import Any, ClassVar, TypeVar

import numpy as np
import torch as th
from gymnasium import spaces
from sb3_contrib.common.maskable.utils import get_action_masks
from stable_baselines3 import DQN
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.noise import ActionNoise
from stable_baselines3.common.policies import BasePolicy
from stable_baselines3.common.type_aliases import (
    DictReplayBufferSamples,
    GymEnv,
    MaybeCallback,
    ReplayBufferSamples,
)
from torch.nn import functional

from sb3_sdqn.buffers import LeanDictReplayBuffer, PerAgentReplayBuffer, check_agent_key
from sb3_sdqn.masking import as_bool_mask, masked_argmax, masked_max, sample_valid
from sb3_sdqn.policies import MASK_KEY, MaskedDQNPolicy, observation_mask
from sb3_sdqn.registry import register_safe
from sb3_sdqn.safe_load import load_safe
from sb3_sdqn.threads import apply_num_threads, check_num_threads

SelfMaskedSharedDQN = TypeVar("SelfMaskedSharedDQN", bound="MaskedSharedDQN")

LOSSES = {"mse": functional.mse_loss, "huber": functional.smooth_l1_loss}
BOOTSTRAPS = ("next_turn", "own_turn")


def warn_if_no_gradient_step(total_timesteps: int, learning_starts: int) -> None:
    """Warn when training ends (``num_timesteps = total_timesteps``) before a gradient step can be taken.

    SB3 trains only once ``num_timesteps > learning_starts``; a shorter run just fills the replay
    buffer with random warm-up actions and saves an untrained network.
    """
    if total_timesteps <= learning_starts:
        warnings.warn(
            f"n_timesteps={total_timesteps} <= learning_starts={learning_starts}: this run takes no "
            "gradient step (it only collects random warm-up turns); train longer (--n-timesteps, "
            "N_TIMESTEPS, learn(total_timesteps)) or lower learning_starts",
            UserWarning,
            stacklevel=3,
        )


class MaskedSharedDQN(DQN):
    """Shared, action-masked DQN (SDQN).

    Takes every argument of SB3's ``DQN`` (same order and defaults), plus:

    :param loss: ``"mse"`` (the paper, default) or ``"huber"`` (SB3's ``smooth_l1_loss``).
    :param double_q: double-DQN target: the online network picks the next action (masked argmax),
        the target network scores it.
    :param bootstrap: ``"next_turn"`` (the paper's serialization: a turn's target is the NEXT
        agent's view) or ``"own_turn"``: each agent's transition links its own consecutive turns,
        the rewards in between discounted and summed, bootstrapped from its own next view with
        γ^m (one shared network and buffer; :class:`sb3_sdqn.buffers.PerAgentReplayBuffer` with
        ``shared=True``). Needs a ``Discrete(n_agents)`` observation key ``agent_key``.
    :param agent_key: observation key telling which agent acts (``bootstrap="own_turn"``).
    :param action_gap: α ∈ [0, 1) of advantage learning (Bellemare et al. 2016, "Increasing the action
        gap"): the target loses ``α · (max_{a valid} Q_target(s, a) − Q_target(s, a_taken))``, which
        widens the gaps between actions' values by up to 1/(1 − α) and keeps the greedy policy.
        0 (default): the Bellman target.
    :param num_threads: torch CPU threads (:mod:`sb3_sdqn.threads`): ``None`` (default) is one
        thread on a CPU device (~4× faster than torch's default for this tiny network), ``n`` sets
        n, ``-1`` leaves torch's setting. Applied when the model is built or loaded; not saved.

    Not supported with Dict observations (SB3 limits): ``optimize_memory_usage`` and ``n_steps > 1``;
    with ``bootstrap="own_turn"``, ``replay_buffer_kwargs={"n_steps": n}`` gives n-step returns over each
    agent's own turns (:class:`sb3_sdqn.buffers.PerAgentReplayBuffer`).
    A ``VecNormalize`` wrapper must leave the mask alone (``norm_obs_keys=["obs"]``; SB3 refuses
    to normalize a ``MultiBinary`` key anyway).
    """

    policy_aliases: ClassVar[dict[str, type[BasePolicy]]] = {
        "MaskedDQNPolicy": MaskedDQNPolicy,
        "MultiInputPolicy": MaskedDQNPolicy,
    }
    policy: MaskedDQNPolicy

    def __init__(
        self,
        policy: str | type[MaskedDQNPolicy],
        env: Any,
        *args: Any,
        loss: str = "mse",
        double_q: bool = False,
        bootstrap: str = "next_turn",
        agent_key: str = "agent",
        action_gap: float = 0.0,
        num_threads: int | None = None,
        **kwargs: Any,
    ) -> None:
        if isinstance(action_gap, bool) or not (isinstance(action_gap, int | float) and 0 <= action_gap < 1):
            raise ValueError(f"action_gap={action_gap!r}: must be a number in [0, 1)")
        if loss not in LOSSES:
            raise ValueError(f"loss={loss!r}: must be one of {sorted(LOSSES)}")
        if bootstrap not in BOOTSTRAPS:
            raise ValueError(f"bootstrap={bootstrap!r}: must be one of {list(BOOTSTRAPS)}")
        self.loss = loss
        self.double_q = bool(double_q)
        self.bootstrap = bootstrap
        self.agent_key = agent_key
        self.action_gap = float(action_gap)
        self.num_threads = check_num_threads(num_threads)
        super().__init__(policy, env, *args, **kwargs)

    def _setup_model(self) -> None:
        """Why: reject what SB3 cannot do with Dict observations with a clear message (SB3 asserts);
        and default to :class:`sb3_sdqn.buffers.LeanDictReplayBuffer` (SB3's samples, gathered once)."""
        if self.optimize_memory_usage:
            raise ValueError(
                "optimize_memory_usage=True: SB3's DictReplayBuffer does not support it; use False"
            )
        if self.n_steps != 1:
            raise ValueError(
                f"n_steps={self.n_steps}: SB3's n-step buffer takes no Dict observations; use 1, or "
                "bootstrap='own_turn' with replay_buffer_kwargs={'n_steps': n} (n own turns per transition)"
            )
        if not isinstance(self.observation_space, spaces.Dict):
            raise ValueError(
                f"observation_space={self.observation_space}: {type(self).__name__} needs a spaces.Dict "
                f"with keys 'obs' and '{MASK_KEY}'"
            )
        if MASK_KEY not in self.observation_space.spaces:
            warnings.warn(
                f"observation has no '{MASK_KEY}' key: actions are masked via env.action_masks() "
                "(slower), and the Bellman target is NOT masked",
                stacklevel=2,
            )
        if self.bootstrap == "own_turn":
            self._use_own_turn_buffer(shared=True)
        elif self.replay_buffer_class is None:  # SB3 would pick DictReplayBuffer: the same samples, faster
            self.replay_buffer_class = LeanDictReplayBuffer
        apply_num_threads(self.num_threads, self.device)
        super()._setup_model()
        # SB3 stores train_freq only pickled; this JSON copy lets load(safe=True) restore it.
        self.train_freq_json = [int(self.train_freq.frequency), self.train_freq.unit.value]

    def _use_own_turn_buffer(self, shared: bool) -> None:
        """Plug in ``PerAgentReplayBuffer`` (own-turn transitions) before SB3 builds the buffer."""
        check_agent_key(self.observation_space, self.agent_key)
        if self.replay_buffer_class not in (None, PerAgentReplayBuffer):
            raise ValueError(
                f"replay_buffer_class={self.replay_buffer_class.__name__}: own-turn bootstrapping "
                "uses PerAgentReplayBuffer; leave replay_buffer_class unset"
            )
        self.replay_buffer_class = PerAgentReplayBuffer
        self.replay_buffer_kwargs = {
            **self.replay_buffer_kwargs,
            "agent_key": self.agent_key,
            "gamma": self.gamma,  # the buffer sums rewards over turns and returns γ^m
            "shared": shared,
        }

    def _setup_learn(
        self,
        total_timesteps: int,
        callback: MaybeCallback = None,
        reset_num_timesteps: bool = True,
        tb_log_name: str = "run",
        progress_bar: bool = False,
    ) -> tuple[int, BaseCallback]:
        """Why: when SB3 resets the env here, pending own-turn transitions would link to the new episode;
        and a run that ends before ``learning_starts`` (SB3 then trains nothing, silently) must say so."""
        env_reset = reset_num_timesteps or self._last_obs is None  # SB3's condition for env.reset()
        result = super()._setup_learn(
            total_timesteps, callback, reset_num_timesteps, tb_log_name, progress_bar
        )
        if env_reset and isinstance(self.replay_buffer, PerAgentReplayBuffer):
            self.replay_buffer.drop_pending()
        warn_if_no_gradient_step(result[0], self.learning_starts)
        return result

    def _sample_action(
        self, learning_starts: int, action_noise: ActionNoise | None = None, n_envs: int = 1
    ) -> tuple[np.ndarray, np.ndarray]:
        """Why: SB3 draws warm-up actions from the whole action space; draw among valid ones.

        Masks come from the last observation (no env call per step); ``env.action_masks()`` is the
        fallback when the observation has no mask key.
        """
        masks = self._last_obs.get(MASK_KEY) if isinstance(self._last_obs, dict) else None
        env_masks = get_action_masks(self.env) if masks is None else None
        if self.num_timesteps < learning_starts:
            action = sample_valid(self.action_space, masks if env_masks is None else env_masks)
        elif masks is not None:
            action = self._rollout_action(self._last_obs)  # type: ignore[arg-type]
        else:
            action, _ = self.predict(self._last_obs, deterministic=False, action_masks=env_masks)  # type: ignore[arg-type]
        return action, action

    def _rollout_action(self, observation: dict[str, np.ndarray]) -> np.ndarray:
        """:meth:`predict` (ε-greedy, masked) on the rollout's own observation, without SB3's conversion.

        Why: ``policy.predict`` deep-copies the observation and re-checks every key's shape on each call
        (~70 µs, ~3 % of a trained step of the paper's network). The rollout's ``_last_obs`` is always a
        VecEnv batch of the policy's observation space, fresh from the VecEnv, so it goes to the network
        as it is: the same draws, the same forward pass and the same actions as :meth:`predict`.
        """
        if np.random.rand() < self.exploration_rate:
            return self._explore(observation, None)
        self.policy.set_training_mode(False)
        with th.no_grad():
            obs = {key: th.as_tensor(value, device=self.device) for key, value in observation.items()}
            return self.policy._predict(obs, deterministic=False).cpu().numpy().reshape(-1)

    def _explore(
        self, observation: np.ndarray | dict[str, np.ndarray], action_masks: np.ndarray | None
    ) -> np.ndarray:
        """ε's uniformly random valid action(s): one per observation of a batch, else one."""
        n_actions = int(self.action_space.n)
        masks = action_masks if action_masks is not None else observation_mask(observation)
        masks = np.ones((1, n_actions), bool) if masks is None else np.asarray(masks).reshape(-1, n_actions)
        if not self.policy.is_vectorized_observation(observation):
            return sample_valid(self.action_space, masks[:1]).squeeze(axis=0)
        n_batch = len(next(iter(observation.values())))  # type: ignore[union-attr]
        return sample_valid(self.action_space, np.broadcast_to(masks, (n_batch, n_actions)))

    def predict(
        self,
        observation: np.ndarray | dict[str, np.ndarray],
        state: tuple[np.ndarray, ...] | None = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = False,
        action_masks: np.ndarray | None = None,
    ) -> tuple[np.ndarray, tuple[np.ndarray, ...] | None]:
        """ε-greedy action among the valid ones.

        Why: SB3's ε-random action ignores masks and its ``predict`` takes no ``action_masks``.

        :param action_masks: ``[n_actions]`` or ``[n_envs, n_actions]``; overrides
            ``observation["action_mask"]`` (sb3-contrib protocol).
        """
        if not deterministic and np.random.rand() < self.exploration_rate:
            return self._explore(observation, action_masks), state
        return self.policy.predict(
            observation, state, episode_start, deterministic, action_masks=action_masks
        )

    @th.no_grad()
    def _masked_target(self, replay_data: DictReplayBufferSamples | ReplayBufferSamples) -> th.Tensor:
        """Bellman target ``r + γ (1 − done) · max_{a' valid in s'} Q_target(s', a')``, shape ``[batch, 1]``.

        Why: SB3 maxes over all next actions, so an invalid action's (never trained, often
        over-estimated) value leaks into every target. The next state's mask is
        ``next_observations["action_mask"]``: on truncation SB3 stores the terminal observation
        there (``infos["terminal_observation"]``), so it is the terminal state's mask, not the
        reset state's. A next state with no valid action contributes 0 (finite, never NaN).
        ``double_q``: the online network's masked argmax picks ``a'``, the target network scores it.
        """
        next_obs = replay_data.next_observations
        next_mask = observation_mask(next_obs)
        next_q_target = self.q_net_target(next_obs)  # [batch, n_actions]
        if self.double_q:
            best = masked_argmax(self.q_net(next_obs), next_mask)  # [batch]
            next_q = next_q_target.gather(1, best.unsqueeze(1)).squeeze(1)  # [batch]
            if next_mask is not None:
                next_q = th.where(as_bool_mask(next_mask).any(dim=1), next_q, th.zeros_like(next_q))
        else:
            next_q = masked_max(next_q_target, next_mask)  # [batch]
        discounts = getattr(replay_data, "discounts", None)
        discounts = self.gamma if discounts is None else discounts
        target = replay_data.rewards + (1 - replay_data.dones) * discounts * next_q.reshape(-1, 1)
        if self.action_gap:
            target = target - self.action_gap * self._action_gap_term(replay_data)
        return target

    def _action_gap_term(self, replay_data: DictReplayBufferSamples | ReplayBufferSamples) -> th.Tensor:
        """``max_{a valid in s} Q_target(s, a) − Q_target(s, a_taken)`` ≥ 0, shape ``[batch, 1]``."""
        obs = replay_data.observations
        q = self.q_net_target(obs)  # [batch, n_actions]
        best = masked_max(q, observation_mask(obs)).reshape(-1, 1)  # [batch, 1]
        return (best - q.gather(1, replay_data.actions.long())).clamp(min=0.0)

    def _td_loss(self, replay_data: DictReplayBufferSamples | ReplayBufferSamples) -> th.Tensor:
        """TD loss (``self.loss``) of the taken actions' Q-values against ``_masked_target``."""
        current_q = self.q_net(replay_data.observations).gather(1, replay_data.actions.long())  # [batch, 1]
        return LOSSES[self.loss](current_q, self._masked_target(replay_data))

    def train(self, gradient_steps: int, batch_size: int = 100) -> None:
        """Why: SB3's ``DQN.train`` uses an unmasked target and a fixed Huber loss; else the same (it
        clips the gradients of the optimizer's parameters, the online network, as SB3 in effect does)."""
        self.policy.set_training_mode(True)
        self._update_learning_rate(self.policy.optimizer)
        losses = []
        # the optimizer's parameters: SB3 clips policy.parameters(), which walks the target network too
        trained = [p for group in self.policy.optimizer.param_groups for p in group["params"]]
        for _ in range(gradient_steps):
            replay_data = self.replay_buffer.sample(batch_size, env=self._vec_normalize_env)  # type: ignore[union-attr]
            loss = self._td_loss(replay_data)
            losses.append(loss.item())
            self.policy.optimizer.zero_grad()
            loss.backward()
            th.nn.utils.clip_grad_norm_(trained, self.max_grad_norm)
            self.policy.optimizer.step()
        self._n_updates += gradient_steps
        self.logger.record("train/n_updates", self._n_updates, exclude="tensorboard")
        self.logger.record("train/loss", np.mean(losses))

    @classmethod
    def load(  # type: ignore[override]
        cls: type[SelfMaskedSharedDQN],
        path: str | os.PathLike | io.BufferedIOBase,
        env: GymEnv | None = None,
        device: th.device | str = "auto",
        custom_objects: dict[str, Any] | None = None,
        print_system_info: bool = False,
        force_reset: bool = True,
        safe: bool = False,
        **kwargs: Any,
    ) -> SelfMaskedSharedDQN:
        """SB3's ``load``; with ``safe=True``, :func:`sb3_sdqn.safe_load.load_safe` (nothing unpickled).

        Why: SB3's ``load`` unpickles the zip's non-JSON fields, which runs any code a crafted file
        names. Use ``safe=True`` for a zip you did not write; ``safe=False`` (default) is SB3's
        behaviour, for trusted files. Safe loading always resets the env (``force_reset``) and
        ignores ``print_system_info``.

        :raises ValueError: (``SafeLoadError``) with ``safe=True``, when the zip is unreadable, holds
            a pickled field or class outside the allow-list, or does not fit ``env``.
        """
        if safe:
            return load_safe(path, cls, env=env, device=device, custom_objects=custom_objects, **kwargs)  # type: ignore[return-value,arg-type]
        return super().load(
            path,
            env=env,
            device=device,
            custom_objects=custom_objects,
            print_system_info=print_system_info,
            force_reset=force_reset,
            **kwargs,
        )

    def _excluded_save_params(self) -> list[str]:
        """Why: the thread count belongs to the machine, not the model (a load applies its own)."""
        return [*super()._excluded_save_params(), "num_threads"]

    def learn(
        self: SelfMaskedSharedDQN,
        total_timesteps: int,
        callback: MaybeCallback = None,
        log_interval: int = 4,
        tb_log_name: str = "MaskedSharedDQN",
        reset_num_timesteps: bool = True,
        progress_bar: bool = False,
    ) -> SelfMaskedSharedDQN:
        """Why: only to name the TensorBoard run after this class (SB3's DQN says "DQN")."""
        return super().learn(
            total_timesteps=total_timesteps,
            callback=callback,
            log_interval=log_interval,
            tb_log_name=tb_log_name,
            reset_num_timesteps=reset_num_timesteps,
            progress_bar=progress_bar,
        )


register_safe(MaskedSharedDQN, policies=(MaskedDQNPolicy,))  # on the safe loader's allow-list

"""Q-network and policy that read chosen Dict keys and mask greedy actions (MODEL.md §10).

The observation is ``Dict({"obs": Box, "action_mask": MultiBinary(n_actions)} [+ other keys])``.
By default the network reads ``"obs"`` only (the paper's input); other keys (the mask, an agent
index) are routed around it. Greedy actions are restricted to ``observation["action_mask"]``, or to
an explicit ``action_masks`` argument, which takes precedence.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3.common.preprocessing import get_flattened_obs_dim
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor
from stable_baselines3.common.type_aliases import PyTorchObs, Schedule
from stable_baselines3.dqn.policies import DQNPolicy, QNetwork
from torch import nn

from sb3_sdqn.heads import BlockQHead
from sb3_sdqn.masking import masked_argmax
from sb3_sdqn.registry import register_safe

MASK_KEY = "action_mask"


def observation_mask(observation: PyTorchObs, action_masks: th.Tensor | None = None) -> th.Tensor | None:
    """The mask to apply: ``action_masks`` if given, else ``observation["action_mask"]``, else None."""
    if action_masks is not None:
        return action_masks
    if isinstance(observation, dict):
        return observation.get(MASK_KEY)
    return None


class ObsKeysExtractor(BaseFeaturesExtractor):
    """Flatten and concatenate only the chosen keys of a Dict observation.

    Why not SB3's ``CombinedExtractor``: it feeds every key, so the mask and an agent index would
    enter the network. The paper's input is the state abstraction alone (``"obs"``); feeding the
    mask is the option ``keys=("obs", "action_mask")``.

    :param observation_space: a ``spaces.Dict`` holding every key in ``keys``.
    :param keys: the keys to read, in order. Discrete keys arrive one-hot (SB3 preprocessing).
    """

    def __init__(self, observation_space: spaces.Dict, keys: Sequence[str] = ("obs",)) -> None:
        if not isinstance(observation_space, spaces.Dict):
            raise ValueError(
                f"observation_space={observation_space}: ObsKeysExtractor needs a spaces.Dict "
                "(e.g. {'obs': Box, 'action_mask': MultiBinary})"
            )
        keys = (keys,) if isinstance(keys, str) else tuple(keys)
        missing = [k for k in keys if k not in observation_space.spaces]
        if not keys or missing:
            raise ValueError(
                f"keys={keys}: each key must be one of the observation keys {list(observation_space.spaces)}"
            )
        super().__init__(observation_space, sum(get_flattened_obs_dim(observation_space[k]) for k in keys))
        self.keys = keys

    @property
    def input_keys(self) -> tuple[str, ...]:
        """The observation keys ``forward`` reads (``MaskedQNetwork.extract_features`` preprocesses these)."""
        return self.keys

    def forward(self, observations: dict[str, th.Tensor]) -> th.Tensor:
        if len(self.keys) == 1:
            return observations[self.keys[0]].flatten(1)  # [batch, features_dim]
        return th.cat([observations[k].flatten(1) for k in self.keys], dim=1)


class SetObsExtractor(BaseFeaturesExtractor):
    """The chosen flat keys plus a sum-pooled encoding of a set-valued key (Deep Sets, Zaheer et al. 2017).

    Why: when a key holds items in an order that carries no meaning from one step to the next (e.g. the
    users of a cluster, sorted by this second's fading), an MLP over the flat vector must learn the same
    function once per slot; a shared per-item encoder φ, summed over the items, learns it once and is
    invariant to the order. The flat keys still go in as they are (the order may matter there).

    :param observation_space: a ``spaces.Dict`` holding ``keys`` and ``set_key``.
    :param keys: flat keys, as :class:`ObsKeysExtractor`.
    :param set_key: a Box key of shape ``(n_items, n_features)``; the last feature of a row is 1 for a
        real item and 0 for a padding row (padding rows add nothing to the sum).
    :param set_arch: hidden widths of φ; the last is the width of the pooled encoding.
    """

    def __init__(
        self,
        observation_space: spaces.Dict,
        keys: Sequence[str] = ("obs",),
        set_key: str = "users",
        set_arch: Sequence[int] = (64, 64),
    ) -> None:
        flat = ObsKeysExtractor(observation_space, keys)
        item_space = observation_space.spaces.get(set_key)
        if not isinstance(item_space, spaces.Box) or len(item_space.shape) != 2 or not set_arch:
            raise ValueError(
                f"set_key={set_key!r}, set_arch={list(set_arch)}: set_key must name a 2-D Box key of "
                f"{list(observation_space.spaces)} (items × features) and set_arch be non-empty"
            )
        super().__init__(observation_space, flat.features_dim + int(set_arch[-1]))
        self.flat, self.set_key = flat, set_key
        layers: list[nn.Module] = []
        width = item_space.shape[1]
        for hidden in set_arch:
            layers += [nn.Linear(width, int(hidden)), nn.ReLU()]
            width = int(hidden)
        self.phi = nn.Sequential(*layers)

    @property
    def input_keys(self) -> tuple[str, ...]:
        """The observation keys ``forward`` reads: the flat keys and the set key."""
        return (*self.flat.keys, self.set_key)

    def forward(self, observations: dict[str, th.Tensor]) -> th.Tensor:
        items = observations[self.set_key]  # [batch, n_items, n_features]
        pooled = (self.phi(items) * items[..., -1:]).sum(dim=1)  # padding rows weigh 0
        return th.cat([self.flat(observations), pooled], dim=1)


class MaskedQNetwork(QNetwork):
    """``QNetwork`` whose greedy action is restricted to the valid actions.

    Same arguments as SB3's ``QNetwork``, plus the head options of :class:`sb3_sdqn.heads.BlockQHead`
    (``action_blocks``, ``dueling``, ``branching``; all off: SB3's flat MLP, the paper's network).
    """

    def __init__(
        self,
        *args: Any,
        action_blocks: Sequence[Sequence[int]] | None = None,
        dueling: bool = False,
        branching: bool = False,
        **kwargs: Any,
    ) -> None:
        super().__init__(*args, **kwargs)
        self.head_kwargs = {"action_blocks": action_blocks, "dueling": dueling, "branching": branching}
        if action_blocks is not None or dueling or branching:
            # Why: replace SB3's flat MLP by the block head; forward() and masking are unchanged.
            self.q_net = BlockQHead(
                self.features_dim,
                self.net_arch,
                self.activation_fn,
                int(self.action_space.n),
                **self.head_kwargs,
            )

    def _get_constructor_parameters(self) -> dict[str, Any]:
        return {**super()._get_constructor_parameters(), **self.head_kwargs}

    def extract_features(self, obs: PyTorchObs, features_extractor: BaseFeaturesExtractor) -> th.Tensor:
        """SB3's preprocessing and extractor, on the keys the extractor reads only (``input_keys``).

        Why: SB3 preprocesses every key first, e.g. the mask into a [batch, n_actions] float copy and an
        agent index into a one-hot, three times per gradient step, and the extractor then drops them.
        An extractor without ``input_keys`` gets every key, as in SB3.
        """
        keys = getattr(features_extractor, "input_keys", None)
        if isinstance(obs, dict) and keys is not None:
            obs = {key: obs[key] for key in keys}
        return super().extract_features(obs, features_extractor)

    def _predict(
        self, observation: PyTorchObs, deterministic: bool = True, action_masks: th.Tensor | None = None
    ) -> th.Tensor:
        """Why: SB3's argmax ranges over all actions; a greedy action must be valid (MODEL.md §10 (b))."""
        return masked_argmax(self(observation), observation_mask(observation, action_masks))


def default_optimizer_kwargs(
    optimizer_class: type[th.optim.Optimizer], optimizer_kwargs: dict[str, Any] | None
) -> dict[str, Any] | None:
    """``optimizer_kwargs``, with Adam's fused implementation unless the caller chose one.

    Why: PyTorch's default Adam on CPU loops over the parameter tensors in Python (about ten ops
    each); the fused kernel does the same update in one call, which made the paper configuration's
    training 1.10× faster in ``make bench``. ``fused``, ``foreach`` or a non-Adam optimizer given by the
    caller are kept.
    """
    if optimizer_class is not th.optim.Adam:
        return optimizer_kwargs
    given = dict(optimizer_kwargs or {})
    if "fused" in given or "foreach" in given:
        return given
    return {**given, "fused": True}


class MaskedDQNPolicy(DQNPolicy):
    """DQN policy (online + target ``MaskedQNetwork``) for Dict observations with an action mask.

    Same arguments as SB3's ``DQNPolicy``; the default features extractor differs
    (``ObsKeysExtractor`` reading ``"obs"``). ``predict`` accepts ``action_masks`` (sb3-contrib
    protocol), which overrides the observation's mask.

    :param action_blocks: layout of a concatenated action space, ``[n_first, n_second]`` per block
        (first-major), e.g. UAVNoma-v0's ``[[7, 1], [7, 3], [7, 9], [7, 9], [7, 9]]`` (moves × gears).
    :param dueling: value per block plus centred advantages (:class:`sb3_sdqn.heads.BlockQHead`).
    :param branching: a first-action head shared by all blocks plus a second-action head per block.
    :param set_key: a set-valued observation key to encode with :class:`SetObsExtractor` (``"obs"`` still
        read flat); ``None``: the given ``features_extractor_class``. A name, so a YAML can choose it.
    :param set_arch: hidden widths of the set encoder (with ``set_key``).
    """

    q_net: MaskedQNetwork
    q_net_target: MaskedQNetwork

    def __init__(
        self,
        observation_space: spaces.Dict,
        action_space: spaces.Discrete,
        lr_schedule: Schedule,
        net_arch: list[int] | None = None,
        activation_fn: type[nn.Module] = nn.ReLU,
        features_extractor_class: type[BaseFeaturesExtractor] = ObsKeysExtractor,
        features_extractor_kwargs: dict[str, Any] | None = None,
        normalize_images: bool = True,
        optimizer_class: type[th.optim.Optimizer] = th.optim.Adam,
        optimizer_kwargs: dict[str, Any] | None = None,
        action_blocks: Sequence[Sequence[int]] | None = None,
        dueling: bool = False,
        branching: bool = False,
        set_key: str | None = None,
        set_arch: Sequence[int] = (64, 64),
    ) -> None:
        self.head_kwargs = {"action_blocks": action_blocks, "dueling": dueling, "branching": branching}
        self.set_kwargs = {"set_key": set_key, "set_arch": list(set_arch)}
        if set_key is not None:  # why here: a YAML names a key, not a class
            features_extractor_class = SetObsExtractor
            features_extractor_kwargs = {**self.set_kwargs, **(features_extractor_kwargs or {})}
        optimizer_kwargs = default_optimizer_kwargs(optimizer_class, optimizer_kwargs)
        super().__init__(
            observation_space,
            action_space,
            lr_schedule,
            net_arch,
            activation_fn,
            features_extractor_class,
            features_extractor_kwargs,
            normalize_images,
            optimizer_class,
            optimizer_kwargs,
        )

    def set_training_mode(self, mode: bool) -> None:
        """SB3's switch of the online network, skipped when this policy already set ``mode`` last.

        Why: SB3 calls it two or three times per env step (collection, ``train``) and each call walks
        every module through ``nn.Module.__setattr__`` (~20 µs, a tenth of a trained step of the paper's
        network); a switch that is needed sets the same flags directly. The record is cleared by
        :meth:`train` (so ``policy.train()``/``eval()`` stay exact); a sub-network switched on its own
        bypasses it: switch through the policy.
        """
        if mode == getattr(self, "_training_mode_set", None):
            return
        modules = list(self.q_net.modules())
        if all(type(module).train is nn.Module.train for module in modules):
            # what SB3's walk sets (the policy's and the online network's flags), without its
            # recursive nn.Module.__setattr__ calls; a module with its own train() gets SB3's walk
            for module in (self, *modules):
                object.__setattr__(module, "training", mode)
        else:
            super().set_training_mode(mode)
        self._training_mode_set = mode

    def train(self, mode: bool = True) -> MaskedDQNPolicy:
        """``nn.Module.train``; clears :meth:`set_training_mode`'s record (every module may change)."""
        self._training_mode_set = None
        return super().train(mode)

    def make_q_net(self) -> MaskedQNetwork:
        """Why: build the masking ``QNetwork`` subclass instead of SB3's (one per call, not shared)."""
        net_args = self._update_features_extractor(self.net_args, features_extractor=None)
        return MaskedQNetwork(**net_args, **self.head_kwargs).to(self.device)

    def _get_constructor_parameters(self) -> dict[str, Any]:
        """Why: the head options must travel with a policy saved on its own (``policy.save``)."""
        return {**super()._get_constructor_parameters(), **self.head_kwargs, **self.set_kwargs}

    def _predict(
        self, obs: PyTorchObs, deterministic: bool = True, action_masks: th.Tensor | None = None
    ) -> th.Tensor:
        return self.q_net._predict(obs, deterministic=deterministic, action_masks=action_masks)

    def predict(
        self,
        observation: np.ndarray | dict[str, np.ndarray],
        state: tuple[np.ndarray, ...] | None = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = False,
        action_masks: np.ndarray | None = None,
    ) -> tuple[np.ndarray, tuple[np.ndarray, ...] | None]:
        """Greedy action; ``action_masks`` ``[n_actions]`` or ``[batch, n_actions]`` overrides the obs mask.

        Why: SB3's ``BasePolicy.predict`` has no mask argument; without one it is used unchanged.
        """
        if action_masks is None:
            return super().predict(observation, state, episode_start, deterministic)
        self.set_training_mode(False)
        obs_tensor, vectorized_env = self.obs_to_tensor(observation)
        # np.array copies: an env's mask is often a read-only view, which torch.as_tensor warns about
        masks = th.as_tensor(np.array(action_masks), device=self.device).reshape(-1, int(self.action_space.n))
        with th.no_grad():
            actions = self._predict(obs_tensor, deterministic=deterministic, action_masks=masks)
        actions = actions.cpu().numpy().reshape(-1)
        return (actions if vectorized_env else actions.squeeze(axis=0)), state


register_safe(
    kwarg_classes=(ObsKeysExtractor, SetObsExtractor)
)  # a policy_kwargs class the safe loader accepts

"""LeanDictReplayBuffer: SB3's DictReplayBuffer samples, gathered once (sb3_sdqn.buffers)."""

from __future__ import annotations

import numpy as np
import pytest
import torch as th
from gymnasium import spaces
from hypothesis import given, settings
from hypothesis import strategies as st
from stable_baselines3.common.buffers import DictReplayBuffer
from toy_envs import make_toy_env

from sb3_sdqn import MaskedSharedDQN
from sb3_sdqn.buffers import LeanDictReplayBuffer

OBS_SPACE = spaces.Dict({"obs": spaces.Box(0.0, 1.0, (3,), np.float32), "action_mask": spaces.MultiBinary(4)})
ACTION_SPACE = spaces.Discrete(4)


def filled(cls: type[DictReplayBuffer], n_envs: int, n_adds: int, seed: int) -> DictReplayBuffer:
    """A buffer of capacity 8 after ``n_adds`` seeded adds (it wraps past 8), some of them timeouts."""
    rng = np.random.default_rng(seed)
    buffer = cls(8, OBS_SPACE, ACTION_SPACE, "cpu", n_envs=n_envs)
    for _ in range(n_adds):

        def obs() -> dict[str, np.ndarray]:
            return {
                "obs": rng.random((n_envs, 3), dtype=np.float32),
                "action_mask": rng.integers(0, 2, (n_envs, 4)).astype(np.int8),
            }

        done = rng.random(n_envs) < 0.3
        infos = [{"TimeLimit.truncated": bool(rng.random() < 0.5)} for _ in range(n_envs)]
        buffer.add(obs(), obs(), rng.integers(0, 4, (n_envs, 1)), rng.random(n_envs), done, infos)
    return buffer


def assert_same_samples(lean: object, sb3: object) -> None:
    """Every field equal in value, dtype and shape (dict fields key by key)."""
    for field in sb3._fields:  # type: ignore[attr-defined]
        a, b = getattr(lean, field), getattr(sb3, field)
        if a is None or b is None:
            assert a is None and b is None, field
            continue
        pairs = [(a[k], b[k]) for k in b] if isinstance(b, dict) else [(a, b)]
        for x, y in pairs:
            assert x.dtype == y.dtype and x.shape == y.shape, field
            assert th.equal(x, y), field


@settings(max_examples=30, deadline=None)
@given(n_adds=st.integers(1, 20), seed=st.integers(0, 10**6), batch=st.integers(1, 16))
def test_one_env_samples_equal_sb3_and_draw_the_same_random_numbers(
    n_adds: int, seed: int, batch: int
) -> None:
    lean, sb3 = filled(LeanDictReplayBuffer, 1, n_adds, seed), filled(DictReplayBuffer, 1, n_adds, seed)
    np.random.seed(seed)
    lean_samples = lean.sample(batch)
    after_lean = np.random.get_state()[1].copy()
    np.random.seed(seed)
    sb3_samples = sb3.sample(batch)
    assert_same_samples(lean_samples, sb3_samples)
    assert np.array_equal(after_lean, np.random.get_state()[1])  # the global RNG moved alike


def test_several_envs_take_sb3s_path() -> None:
    lean, sb3 = filled(LeanDictReplayBuffer, 3, 12, 0), filled(DictReplayBuffer, 3, 12, 0)
    np.random.seed(1)
    lean_samples = lean.sample(10)
    np.random.seed(1)
    assert_same_samples(lean_samples, sb3.sample(10))


@pytest.mark.parametrize(
    ("kwargs", "expected"),
    [({}, LeanDictReplayBuffer), ({"replay_buffer_class": DictReplayBuffer}, DictReplayBuffer)],
)
def test_masked_shared_dqn_defaults_to_the_lean_buffer(kwargs: dict, expected: type) -> None:
    model = MaskedSharedDQN("MaskedDQNPolicy", make_toy_env(), learning_starts=5, buffer_size=50, **kwargs)
    assert type(model.replay_buffer) is expected

"""``num_threads``: one torch thread on a CPU device by default, kept out of the zip (sb3_sdqn.threads)."""

from __future__ import annotations

import json
import zipfile

import pytest
import torch as th
from stable_baselines3.common.env_util import make_vec_env
from toy_envs import make_toy_env

from sb3_sdqn import IndependentDQN, MaskedSharedDQN, load_safe, threads
from sb3_sdqn.ppo import MaskedObsPPO

TINY = {
    MaskedSharedDQN: dict(learning_starts=10, buffer_size=100, policy_kwargs=dict(net_arch=[8])),
    IndependentDQN: dict(learning_starts=10, buffer_size=100, policy_kwargs=dict(net_arch=[8])),
    MaskedObsPPO: dict(n_steps=16, batch_size=8, policy_kwargs=dict(net_arch=[8])),
}
OTHER = 3  # a count none of the defaults picks (set_num_threads accepts more threads than cores)


@pytest.fixture(autouse=True)
def restore_torch_threads():
    saved = th.get_num_threads()
    th.set_num_threads(OTHER)
    yield
    th.set_num_threads(saved)


def make(cls, **kwargs):
    env = make_vec_env(lambda: make_toy_env(n_agents=2 if cls is IndependentDQN else 0), n_envs=1, seed=0)
    return cls("MultiInputPolicy", env, device="cpu", seed=0, **TINY[cls], **kwargs)


@pytest.mark.parametrize("cls", list(TINY), ids=lambda c: c.__name__)
def test_default_is_one_thread_on_cpu_and_num_threads_overrides_it(cls):
    assert th.get_num_threads() == OTHER
    make(cls)
    assert th.get_num_threads() == 1  # the CLI's --num-threads 1, now the Python API's default too
    make(cls, num_threads=2)
    assert th.get_num_threads() == 2
    th.set_num_threads(OTHER)
    model = make(cls, num_threads=threads.KEEP)
    assert th.get_num_threads() == OTHER and model.num_threads == threads.KEEP


def test_inside_the_clis_the_default_keeps_their_num_threads():
    """rl-zoo3 has set the count from --num-threads before building the model: the default keeps it."""
    with threads.set_by_cli():
        make(MaskedSharedDQN)
        assert th.get_num_threads() == OTHER
        make(MaskedSharedDQN, num_threads=2)  # an explicit value still wins
        assert th.get_num_threads() == 2
    make(MaskedSharedDQN)
    assert th.get_num_threads() == 1


def test_a_gpu_device_keeps_torch_threads():
    threads.apply_num_threads(None, th.device("cuda"))  # no GPU needed: only the device type is read
    assert th.get_num_threads() == OTHER
    threads.apply_num_threads(None, th.device("cpu"))
    assert th.get_num_threads() == 1


@pytest.mark.parametrize("value", [0, -2, 1.5, "2", True])
def test_bad_num_threads_raise_a_value_error_naming_it(value):
    with pytest.raises(ValueError, match=rf"num_threads={value!r}: expected None .*an int ≥ 1, or -1"):
        make(MaskedSharedDQN, num_threads=value)
    with pytest.raises(ValueError, match=r"num_threads="):
        MaskedObsPPO("MultiInputPolicy", make_toy_env(), num_threads=value)


@pytest.mark.parametrize("cls", list(TINY), ids=lambda c: c.__name__)
def test_num_threads_is_not_saved_and_every_load_applies_its_own(cls, tmp_path):
    model = make(cls, num_threads=2)
    model.learn(20)
    path = tmp_path / "model.zip"
    model.save(path)
    with zipfile.ZipFile(path) as archive:
        assert "num_threads" not in json.loads(archive.read("data"))
    th.set_num_threads(OTHER)
    loaded = cls.load(path, device="cpu")
    assert th.get_num_threads() == 1 and loaded.num_threads is None  # the default, not the saver's 2
    th.set_num_threads(OTHER)
    safe = load_safe(path, cls, device="cpu")
    assert th.get_num_threads() == 1 and safe.num_threads is None
    load_safe(path, cls, device="cpu", num_threads=2)
    assert th.get_num_threads() == 2
    with pytest.raises(ValueError, match=r"num_threads=0"):
        load_safe(path, cls, device="cpu", num_threads=0)

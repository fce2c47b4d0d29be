"""Safe loading (``sb3_sdqn.load_safe`` / ``load(path, safe=True)``): nothing in a zip is unpickled.

The security tests plant a payload whose unpickling creates a marker file: the safe loader must
refuse (or ignore) it and the marker must not appear, while plain SB3 ``load`` on the same zip
creates it (the control: the payload really is live).
"""

from __future__ import annotations

import base64
import io
import json
import os
import zipfile
from pathlib import Path

import cloudpickle
import gymnasium as gym
import numpy as np
import pytest
import torch as th
from stable_baselines3 import A2C, DQN
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.utils import LinearSchedule
from toy_envs import MASKS, N_ACTIONS, make_toy_env

import envs  # noqa: F401  (registers UAVNoma-v0)
from sb3_sdqn import IndependentDQN, MaskedSharedDQN, SafeLoadError, check_action_space, load_safe
from sb3_sdqn.policies import ObsKeysExtractor
from sb3_sdqn.ppo import MaskedObsPPO


class _Payload:
    """Unpickling this creates the file ``marker`` (what an attacker's zip would do, harmlessly)."""

    def __init__(self, marker: Path) -> None:
        self.marker = str(marker)

    def __reduce__(self):
        return (open, (self.marker, "w"))


def _pickled(obj: object, **json_attrs: object) -> dict:
    """A ``data`` field as SB3 writes a non-JSON value: ``:type:``, base64 cloudpickle, JSON attributes."""
    return {
        ":type:": str(type(obj)),
        ":serialized:": base64.b64encode(cloudpickle.dumps(obj)).decode(),
        **json_attrs,
    }


def _rewrite(src: Path, dst: Path, data: dict | None = None, members: dict[str, bytes] | None = None) -> Path:
    """Copy zip ``src`` to ``dst``, replacing its ``data`` JSON and/or other members."""
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w") as zout:
        for name in zin.namelist():
            content = zin.read(name)
            if name == "data" and data is not None:
                content = json.dumps(data).encode()
            if members and name in members:
                content = members[name]
            zout.writestr(name, content)
    return dst


def _data(path: Path) -> dict:
    with zipfile.ZipFile(path) as archive:
        return json.loads(archive.read("data"))


def _observations(env: gym.Env, n: int = 40, seed: int = 0) -> dict[str, np.ndarray]:
    """``n`` observations of ``env`` under random valid actions, stacked into a batch."""
    rng = np.random.default_rng(seed)
    obs, _ = env.reset(seed=seed)
    rows = []
    for _ in range(n):
        rows.append(obs)
        obs, _, terminated, truncated, _ = env.step(int(rng.choice(np.flatnonzero(obs["action_mask"]))))
        if terminated or truncated:
            obs, _ = env.reset()
    return {k: np.stack([np.asarray(r[k]) for r in rows]) for k in rows[0]}


@pytest.fixture(scope="module")
def zips(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """Tiny trained models (toy env) and one untrained UAVNoma-v0 model, saved by SB3's own ``save``."""
    folder = tmp_path_factory.mktemp("zips")
    dqn_args = dict(learning_starts=16, buffer_size=200, batch_size=8, train_freq=(2, "step"), seed=0)
    models = {
        "sdqn": MaskedSharedDQN(
            "MaskedDQNPolicy",
            make_toy_env(),
            policy_kwargs={"net_arch": [16]},
            learning_rate=3e-3,
            **dqn_args,
        ),
        "dqn": IndependentDQN("MaskedDQNPolicy", make_toy_env(n_agents=2), **dqn_args),
        "maskppo": MaskedObsPPO(
            "MultiInputPolicy",
            make_toy_env(),
            n_steps=32,
            batch_size=16,
            n_epochs=2,
            seed=0,
            learning_rate=LinearSchedule(1e-3, 1e-4, 1.0),
            policy_kwargs={
                "net_arch": [16],
                "activation_fn": th.nn.Tanh,
                "features_extractor_class": ObsKeysExtractor,
            },
        ),
    }
    for name, model in models.items():
        model.learn(64)
        model.save(folder / f"{name}.zip")
    uav = MaskedSharedDQN(
        "MaskedDQNPolicy", gym.make("UAVNoma-v0"), policy_kwargs={"net_arch": [8]}, buffer_size=10
    )
    uav.save(folder / "uav.zip")
    return {name: folder / f"{name}.zip" for name in (*models, "uav")}


# ---------------------------------------------------------------------- the payload tests
def test_payload_in_an_unlisted_field_is_refused_and_never_runs(zips, tmp_path):
    marker = tmp_path / "pwned"
    data = _data(zips["sdqn"])
    data["notes"] = _pickled(_Payload(marker))
    crafted = _rewrite(zips["sdqn"], tmp_path / "crafted.zip", data)

    with pytest.raises(SafeLoadError, match=r"refusing field 'notes': it is pickled .*_Payload"):
        load_safe(crafted)
    with pytest.raises(ValueError, match="refusing field 'notes'"):
        MaskedSharedDQN.load(crafted, safe=True)
    assert not marker.exists()

    MaskedSharedDQN.load(crafted)  # control: SB3's load unpickles the field and runs the payload
    assert marker.exists()


def test_payload_as_the_policy_class_is_refused_and_never_runs(zips, tmp_path):
    marker = tmp_path / "pwned"
    data = _data(zips["sdqn"])
    data["policy_class"] = _pickled(_Payload(marker), __module__="sb3_sdqn.policies")
    crafted = _rewrite(zips["sdqn"], tmp_path / "crafted.zip", data)

    with pytest.raises(SafeLoadError, match=r"refusing field 'policy_class': pickled <class '.*_Payload'>"):
        load_safe(crafted, MaskedSharedDQN)
    assert not marker.exists()

    with pytest.raises(Exception):  # noqa: B017  (SB3 then fails on the bogus class, after running it)
        MaskedSharedDQN.load(crafted)
    assert marker.exists()


def test_payload_disguised_as_a_valid_field_is_never_decoded(zips, tmp_path):
    """A payload under a genuine field's ``:type:`` and JSON attributes: the safe loader rebuilds the
    field from those attributes and never touches the pickle, so the model loads and the code never runs."""
    marker = tmp_path / "pwned"
    data = _data(zips["sdqn"])
    payload = _pickled(_Payload(marker))[":serialized:"]
    for key in ("policy_class", "observation_space", "action_space", "_last_obs", "exploration_schedule"):
        data[key][":serialized:"] = payload
    crafted = _rewrite(zips["sdqn"], tmp_path / "crafted.zip", data)

    model = load_safe(crafted, env=make_toy_env())
    action, _ = model.predict(make_toy_env().reset(seed=0)[0], deterministic=True)
    assert MASKS[0, int(action)] == 1  # a working, masked model
    assert not marker.exists()

    with pytest.raises(Exception):  # noqa: B017
        MaskedSharedDQN.load(crafted)
    assert marker.exists()


def test_pickled_objects_in_the_weights_are_refused(zips, tmp_path):
    marker = tmp_path / "pwned"
    buffer = io.BytesIO()
    th.save({"q_net.q_net.0.weight": _Payload(marker)}, buffer)
    crafted = _rewrite(zips["sdqn"], tmp_path / "crafted.zip", members={"policy.pth": buffer.getvalue()})

    with pytest.raises(SafeLoadError, match=r"'policy\.pth' is not a plain tensor file"):
        load_safe(crafted)
    assert not marker.exists()

    with zipfile.ZipFile(crafted) as archive:  # control: a full unpickle of that member runs it
        th.load(io.BytesIO(archive.read("policy.pth")), weights_only=False)
    assert marker.exists()


@pytest.mark.parametrize(
    ("key", "value", "message"),
    [
        (
            "policy_kwargs",
            _pickled({"x": 1}, net_arch=[16], activation_fn="<class 'os.system'>"),
            r"policy_kwargs\['activation_fn'\] = os\.system: not on the safe-load allow-list",
        ),
        (
            "learning_rate",
            _pickled(os.getcwd),
            r"refusing field 'learning_rate': pickled <class 'builtin_function_or_method'>",
        ),
        (
            "replay_buffer_class",
            _pickled(dict, __module__="builtins"),
            r"refusing field 'replay_buffer_class': a class of module 'builtins' is not on the safe-load",
        ),
        ("__class__", 3, r"refusing data keys \['__class__'\]"),
        ("predict", 3, r"refusing data keys \['predict'\]"),
    ],
)
def test_fields_outside_the_allow_list_are_refused_by_name(zips, tmp_path, key, value, message):
    data = _data(zips["sdqn"])
    data[key] = value
    with pytest.raises(SafeLoadError, match=message):
        load_safe(_rewrite(zips["sdqn"], tmp_path / "crafted.zip", data))


def test_algorithms_outside_the_allow_list_and_foreign_policies_are_refused(zips):
    with pytest.raises(SafeLoadError, match=r"algo_class=A2C is not on the safe-load allow-list"):
        load_safe(zips["sdqn"], A2C)
    with pytest.raises(
        SafeLoadError, match=r"policy MaskableMultiInputActorCriticPolicy is not one MaskedSharedDQN"
    ):
        MaskedSharedDQN.load(zips["maskppo"], safe=True)


# ---------------------------------------------------------------------- round trips
@pytest.mark.parametrize(
    ("name", "algo", "make_env"),
    [
        ("sdqn", MaskedSharedDQN, make_toy_env),
        ("dqn", IndependentDQN, lambda: make_toy_env(n_agents=2)),
        ("maskppo", MaskedObsPPO, make_toy_env),
    ],
)
def test_safe_load_acts_exactly_like_sb3_load(zips, name, algo, make_env):
    trusted = algo.load(zips[name], env=make_env())
    safe = load_safe(zips[name], env=make_env())  # the algorithm inferred from the policy class
    assert type(safe) is algo and safe.policy_class is trusted.policy_class
    obs = _observations(make_env())
    actions, _ = safe.predict(obs, deterministic=True)
    expected, _ = trusted.predict(obs, deterministic=True)
    np.testing.assert_array_equal(actions, expected)
    assert obs["action_mask"][np.arange(len(actions)), actions].all()  # masked, as the trusted model
    for key, tensor in trusted.policy.state_dict().items():
        assert th.equal(safe.policy.state_dict()[key], tensor), key
    for attr in ("num_timesteps", "_n_updates", "gamma", "batch_size", "n_envs", "_episode_num"):
        assert getattr(safe, attr) == getattr(trusted, attr), attr
    for progress in (1.0, 0.5, 0.0):
        assert safe.lr_schedule(progress) == pytest.approx(trusted.lr_schedule(progress))
    assert safe.observation_space == trusted.observation_space
    assert safe.action_space == trusted.action_space


def test_safe_load_restores_dqn_training_state_from_json(zips):
    trusted = MaskedSharedDQN.load(zips["sdqn"])
    safe = MaskedSharedDQN.load(zips["sdqn"], safe=True)  # no env: spaces rebuilt from the zip
    assert safe.train_freq == trusted.train_freq and safe.train_freq.frequency == 2  # via train_freq_json
    assert safe.exploration_rate == trusted.exploration_rate
    assert safe.exploration_schedule(0.5) == pytest.approx(trusted.exploration_schedule(0.5))
    assert safe.learning_rate == 3e-3 and safe.policy.q_net.q_net[0].out_features == 16
    ppo = load_safe(zips["maskppo"])
    assert ppo.policy_kwargs["activation_fn"] is th.nn.Tanh
    assert ppo.policy_kwargs["features_extractor_class"] is ObsKeysExtractor
    assert ppo.lr_schedule(0.0) == pytest.approx(1e-4) and ppo.clip_range(0.3) == pytest.approx(0.2)


def test_box_bounds_with_infinities_are_rebuilt():
    model = DQN("MlpPolicy", "CartPole-v1", buffer_size=10, learning_starts=0)
    buffer = io.BytesIO()
    model.save(buffer)
    path = Path(os.environ.get("TMPDIR", "/tmp")) / f"cartpole_{os.getpid()}.zip"
    try:
        path.write_bytes(buffer.getvalue())
        with pytest.warns(UserWarning, match="train_freq is stored only as a pickle"):
            loaded = load_safe(path)
        assert loaded.observation_space == model.observation_space  # [-4.8, -inf, -0.419, -inf] ...
        assert np.isinf(loaded.observation_space.high[1]) and loaded.train_freq.frequency == 4
        obs = np.zeros((5, 4), np.float32)
        np.testing.assert_array_equal(
            loaded.predict(obs, deterministic=True)[0], model.predict(obs, deterministic=True)[0]
        )
    finally:
        path.unlink(missing_ok=True)


# ---------------------------------------------------------------------- broken files
def _truncated(src: Path, dst: Path) -> Path:
    dst.write_bytes(src.read_bytes()[: src.stat().st_size // 2])
    return dst


def _corrupt(src: Path, dst: Path) -> Path:
    raw = bytearray(src.read_bytes())
    with zipfile.ZipFile(src) as archive:
        info = archive.getinfo("policy.pth")
    start = info.header_offset + 30 + len(info.filename) + len(info.extra)  # the member's bytes
    for i in range(start + 10, start + 40):
        raw[i] ^= 0xFF
    dst.write_bytes(bytes(raw))
    return dst


@pytest.mark.parametrize(
    ("make", "message"),
    [
        # half a zip: the central directory is gone (zipfile may then find a nested .pth zip's)
        (_truncated, r"not a readable zip \(truncated or corrupt\?\)|no 'data' entry \(truncated"),
        (
            _corrupt,
            r"'policy\.pth' is unreadable \(truncated or corrupt\?\)|'policy\.pth' is not a plain tensor",
        ),
        (lambda src, dst: (dst.write_bytes(b""), dst)[1], r"not a readable zip"),
        (lambda src, dst: (dst.write_text("hello"), dst)[1], r"not a readable zip"),
        (lambda src, dst: dst.with_name("missing.zip"), r"no such file"),
        (
            lambda src, dst: _rewrite(src, dst, members={"data": b"{not json"}),
            r"'data' entry is not valid JSON",
        ),
        (lambda src, dst: _rewrite(src, dst, members={"data": b"[1, 2]"}), r"JSON list, expected an object"),
    ],
    ids=["truncated", "corrupt", "empty", "text", "missing", "bad-json", "json-list"],
)
def test_broken_zips_give_one_clear_value_error(zips, tmp_path, make, message):
    path = make(zips["sdqn"], tmp_path / "broken.zip")
    with pytest.raises(ValueError, match=message) as info:
        MaskedSharedDQN.load(path, safe=True)
    assert str(path) in str(info.value) and "\n" not in str(info.value)


def test_a_zip_for_another_action_space_is_refused(zips):
    small = gym.make("UAVNoma-v0", max_users_per_uav=2)  # υ = 2: 7 + 21 + 63 = 91 actions
    assert small.action_space.n == 91
    message = r"trained for action space Discrete\(217\), but the env's is Discrete\(91\)"
    with pytest.raises(SafeLoadError, match=message):
        MaskedSharedDQN.load(zips["uav"], env=small, safe=True)
    with pytest.raises(SafeLoadError, match=message):
        check_action_space(zips["uav"], small.action_space)
    check_action_space(zips["uav"], gym.make("UAVNoma-v0").action_space)  # the right env passes

    more_users = gym.make("UAVNoma-v0", n_users=7)  # same actions, 3U + K = 16 observations
    with pytest.raises(SafeLoadError, match=r"trained for observation space Dict\(.*Box\(shape=\(15,\)"):
        MaskedSharedDQN.load(zips["uav"], env=more_users, safe=True)


def test_weights_that_do_not_fit_the_policy_are_refused(zips, tmp_path):
    data = _data(zips["sdqn"])
    data["policy_kwargs"] = {"net_arch": [32]}  # the weights are for [16]
    with pytest.raises(SafeLoadError, match=r"the weights do not fit the rebuilt MaskedDQNPolicy"):
        load_safe(_rewrite(zips["sdqn"], tmp_path / "crafted.zip", data))


def test_vec_env_and_n_actions_of_the_toy_env(zips):
    env = make_vec_env(make_toy_env, n_envs=2)
    model = load_safe(zips["sdqn"], env=env)
    assert model.n_envs == 2 and model.action_space.n == N_ACTIONS

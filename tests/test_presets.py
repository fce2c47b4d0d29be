"""Scenario presets (MODEL.md §2.5): one validated mechanism, ``preset: <name>`` in ``env_kwargs``."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import envs  # noqa: F401  (registers UAVNoma-v0)
from envs.uav_noma.config import PRESET_KEY, SCENARIO_PRESETS, ScenarioConfig
from envs.uav_noma.env import UAVNomaEnv

# name: (U, K, υ, area side in m, actions) as documented in MODEL.md §2.5 and the README
DOCUMENTED = {
    "paper": (3, 6, 4, 1000.0, 217),
    "fleet_10_50": (10, 50, 10, 1800.0, 595),
    "fleet_20_100": (20, 100, 10, 2600.0, 595),
    "fleet_50_500": (50, 500, 20, 4000.0, 1225),
}


def test_the_documented_presets_are_the_presets():
    assert sorted(SCENARIO_PRESETS) == sorted(DOCUMENTED)
    assert ScenarioConfig.preset("paper") == ScenarioConfig()  # the paper is the defaults


@pytest.mark.parametrize("name", sorted(DOCUMENTED))
def test_preset_builds_resets_and_steps(name: str):
    n_uavs, n_users, capacity, area_m, n_actions = DOCUMENTED[name]
    env = gym.make("UAVNoma-v0", preset=name)
    cfg = env.unwrapped.cfg
    assert (cfg.n_uavs, cfg.n_users, cfg.capacity, cfg.area_size_m) == (n_uavs, n_users, capacity, area_m)
    assert env.action_space.n == n_actions and env.observation_space["obs"].shape == (3 * n_uavs + n_users,)
    assert cfg.n_users <= cfg.n_uavs * cfg.capacity
    obs, info = env.reset(seed=0)
    assert env.observation_space.contains(obs) and info["cluster_sizes"].sum() == n_users
    assert info["cluster_sizes"].max() <= capacity
    rng = np.random.default_rng(0)
    for _ in range(2 * n_uavs):  # two time steps: every UAV acts twice
        obs, reward, terminated, truncated, info = env.step(
            int(rng.choice(np.flatnonzero(obs["action_mask"])))
        )
        assert env.observation_space.contains(obs) and np.isfinite(reward) and not (terminated or truncated)
    assert info["t"] == 1.0 and env.unwrapped.episode_length == 180 * n_uavs


def test_smallest_large_preset_passes_the_gymnasium_env_checker():
    check_env(UAVNomaEnv(preset="fleet_10_50"), skip_render_check=True)


def test_preset_is_a_base_the_other_keys_override():
    cfg = ScenarioConfig.from_mapping({PRESET_KEY: "fleet_10_50", "n_users": 40, "access": "oma"})
    assert (cfg.n_uavs, cfg.n_users, cfg.capacity, cfg.access) == (10, 40, 10, "oma")
    assert ScenarioConfig.preset("fleet_20_100", fading=False) == ScenarioConfig(
        **SCENARIO_PRESETS["fleet_20_100"], fading=False
    )
    assert UAVNomaEnv({"preset": "fleet_10_50"}, n_uavs=12).cfg.n_uavs == 12  # kwargs over the mapping


@pytest.mark.parametrize("bad", ["fleet_10", "", "PAPER", 3, None])
def test_unknown_preset_names_the_field_the_value_and_the_allowed_names(bad):
    allowed = str(sorted(SCENARIO_PRESETS)).replace("[", r"\[").replace("]", r"\]")
    with pytest.raises(ValueError, match=rf"^preset={bad!r} is invalid: expected one of {allowed}$"):
        ScenarioConfig.from_mapping({"preset": bad})
    with pytest.raises(ValueError, match=r"preset="):
        gym.make("UAVNoma-v0", preset=bad)


def test_a_preset_key_near_miss_is_suggested_and_a_built_config_takes_no_preset():
    with pytest.raises(ValueError, match=r"'prest' \(did you mean 'preset'\?\)"):
        ScenarioConfig.from_mapping({"prest": "paper"})
    with pytest.raises(ValueError, match=r"preset='paper' is invalid"):
        ScenarioConfig.from_mapping(ScenarioConfig(), preset="paper")


# What the fleet file sets; exploration_fraction pins the 5/6 its reported run was trained with.
CHANGED = ("n_timesteps", "policy_kwargs", "gamma", "env_kwargs", "env_wrapper", "exploration_fraction")


def test_fleet_zoo_config_trains_sdqn_plus_on_the_10_uav_preset():
    from sb3_sdqn.zoo import config_path, read_config

    fleet = read_config(config_path("sdqn_plus").parent / "fleet" / "sdqn_plus_fleet10.yml", "UAVNoma-v0")
    base = read_config(config_path("sdqn_plus"), "UAVNoma-v0")
    assert fleet["env_kwargs"] == {
        **base["env_kwargs"],
        "preset": "fleet_10_50",
        "shaping_scale": 166.7,
        "user_start_radius_m": 0.0,  # the start of the committed fleet run (then the default)
    }
    env = UAVNomaEnv(**fleet["env_kwargs"])
    blocks = fleet["policy_kwargs"]["action_blocks"]
    assert sum(a * b for a, b in blocks) == env.action_space.n == 595  # one block per cluster size 0..υ
    assert fleet["policy_kwargs"]["set_key"] == base["policy_kwargs"]["set_key"] == "users"
    assert fleet["env_kwargs"]["shaping_scale"] == pytest.approx(1 / (1 - fleet["gamma"]), rel=1e-3)
    assert fleet["gamma"] ** 10 == pytest.approx(base["gamma"] ** 3, abs=2e-3)  # per own turn, as the base
    assert fleet["n_timesteps"] == 300 * env.episode_length
    assert (fleet["exploration_fraction"], base["exploration_fraction"]) == (pytest.approx(5 / 6), 0.5)
    assert fleet["env_wrapper"][0]["sb3_sdqn.wrappers.EpisodeInfoReporter"]["animation_every"] == 10
    assert {k: v for k, v in fleet.items() if k not in CHANGED} == {
        k: v for k, v in base.items() if k not in CHANGED
    }


def test_sdqn_plus_removals_spell_out_the_yaml_they_remove_from() -> None:
    """A removal replaces a whole dict of zoo_configs/sdqn_plus.yml: the registry's copies must match it."""
    from experiments import registry
    from sb3_sdqn.zoo import config_path, read_config

    base = read_config(config_path("sdqn_plus"), "UAVNoma-v0")
    assert base["policy_kwargs"] == registry.SDQN_PLUS_POLICY
    assert base["replay_buffer_kwargs"] == registry.SDQN_PLUS_BUFFER
    for name, (_, params, env_kwargs) in registry.SDQN_PLUS_REMOVALS.items():
        changed = {k for k, v in params.items() if base.get(k) != v}
        changed |= {k for k, v in env_kwargs.items() if base["env_kwargs"].get(k) != v}
        assert changed, f"{name} changes nothing"

"""Speed work must not change behaviour: digests of long trajectories, captured before the optimisation.

Each digest is a SHA-256 over every observation (all keys), mask, reward, sum rate, λ and association
of ``TURNS`` turns (resets included) under random valid actions of a fixed generator, for one config
each: the default, options that take other code paths, and a large fleet. The training digest covers
the TD losses of the first gradient steps of a seeded ``MaskedSharedDQN``. The expected values were
recorded with the code before the speed work of issue 14 (commit fb2e978); a changed digest means a
changed trajectory, i.e. a behaviour change, not a tolerance problem. They were recorded while users
started on the CCC by default, so every config but ``paper_start_scenario`` keeps that start
(:data:`RECORDED_START`); ``default`` is the default scenario apart from it.

The trajectory digests hold bit-exact floats, and numpy's transcendental loops (log, exp, power, ...)
round some results differently (in the last bits) on its AVX-512 code paths than on its AVX2 ones. They
were recorded on AVX2, so they are computed in a subprocess with numpy's dispatch capped there
(:data:`SIMD_CAP`): on an AVX-512 machine the same code otherwise gives other digests for the same
behaviour.
"""

from __future__ import annotations

import hashlib
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

try:  # numpy's own record of the SIMD code paths it found and dispatches to (numpy ≥ 2; 1.26: numpy.core)
    from numpy._core._multiarray_umath import __cpu_dispatch__, __cpu_features__
except ImportError:  # pragma: no cover
    from numpy.core._multiarray_umath import __cpu_dispatch__, __cpu_features__

from envs.uav_noma.env import UAVNomaEnv

SIMD_CAP = "X86_V3"
"""numpy's dispatch level the trajectory digests were recorded on (AVX2, x86-64-v3)."""
TURNS = 2000
SEED = 7
RECORDED_START = {"user_start_radius_m": 0.0}
"""The default start when the digests were recorded (now the paper's 150 m, MODEL.md §3.3)."""
CONFIGS: dict[str, dict] = {
    "default": {},
    "paper_start_scenario": {"user_start_radius_m": 150.0, "scenario_seed": 3},
    "sdqn_plus": {
        "observe_agent_index": True,
        "observe_user_offsets": True,
        "user_offset_scale_m": 50.0,
        "observe_cluster_size": True,
        "observe_time_to_go": True,
        "observe_user_set": True,
        "reward_shaping": "action_mean",
        "shaping_gamma": 0.98,
        "agent_potential": "own_mean_rate",
    },
    "mean_rate_oma_2d": {"reward_shaping": "mean_rate", "access": "oma", "flight_dims": 2},
    "box_mask_paper_channel": {"mask_out_of_box": True, "channel": "paper", "fading": False},
    "no_mask_equal": {"action_masking": False, "equal_clusters": True},
    "fleet_10_50": {"n_uavs": 10, "n_users": 50, "max_users_per_uav": 8, "area_size_m": 1600.0},
}
EXPECTED = {
    "box_mask_paper_channel": "66d2d53cb2979accceeae5a9e4ae234b885068956b0c0e78829db1de0396de58",
    "default": "715cbd0887745c61134c4dd0dbafc3c09bedccaefae526da90d364660d863b2f",
    "fleet_10_50": "3e70618c815ef2b8679bf79065cc716afde17005f54283372d9f3b7350f1f794",
    "mean_rate_oma_2d": "3f31d455254a5437fb1c17c2c294ee9ad85449b92c6f9a5f877ed90c571ebfdb",
    "no_mask_equal": "4d778759be682a1503f33b09ebd5d3443ed59b3c42b45136e6448fe8bb624db8",
    "paper_start_scenario": "12e4688b3c158ba1ae883cf81f46afec86e637bec9d5a2948f0102eab416ef50",
    "sdqn_plus": "f3c633d9380defcbb45ba54915283ff44cdafd931422bb424abc991e3ec9a4f7",
    "losses": "88690bff53f74e2ef93a1c336ee06c05417ecd714e3784af4f94b539564a1622",
}


def trajectory_digest(config: dict, seed: int = SEED, turns: int = TURNS) -> str:
    """SHA-256 (hex) of every output of ``turns`` turns of random actions from a fixed generator."""
    env = UAVNomaEnv(**{**RECORDED_START, **config})
    rng = np.random.default_rng(seed)
    sha = hashlib.sha256()
    obs, _ = env.reset(seed=seed)
    episode = 0
    for _ in range(turns):
        valid = np.flatnonzero(obs["action_mask"])
        action = int(rng.choice(valid)) if rng.random() < 0.95 else int(rng.integers(env.action_space.n))
        if not env.cfg.action_masking or action in valid:
            obs, reward, terminated, _, info = env.step(action)
        else:  # an invalid index with masking on: replace by a valid one (the env rejects nothing)
            obs, reward, terminated, _, info = env.step(int(valid[0]))
        for key in sorted(obs):
            sha.update(np.ascontiguousarray(obs[key]).tobytes())
        sha.update(np.array([reward, info["sum_rate_kbps"], info["qos_penalty"]], np.float64).tobytes())
        sha.update(np.asarray(info["user_rates_kbps"], np.float64).tobytes())
        sha.update(np.asarray(env.sim.serving, np.int64).tobytes())
        sha.update(np.asarray(env.sim.uav_xyz_m, np.float64).tobytes())
        for key in ("shaping", "agent_potential"):
            if key in info:
                sha.update(np.float64(info[key]).tobytes())
        if terminated:
            episode += 1
            obs, _ = env.reset(seed=seed + episode)
    return sha.hexdigest()


def losses_digest() -> str:
    """SHA-256 of the TD losses of ``tests.test_determinism.training_losses(0)`` (bit-exact floats)."""
    from test_determinism import training_losses

    return hashlib.sha256(np.array(training_losses(0), np.float64).tobytes()).hexdigest()


@pytest.fixture(scope="module")
def capped_digests() -> dict[str, str]:
    """Every config's trajectory digest, computed in a subprocess with numpy's SIMD dispatch capped."""
    if not __cpu_features__.get(SIMD_CAP):
        pytest.skip(f"the digests were recorded on numpy's {SIMD_CAP} code paths, which this CPU lacks")
    above = " ".join(f for f in __cpu_dispatch__ if f != SIMD_CAP)
    env = {**os.environ, "NPY_DISABLE_CPU_FEATURES": above}
    done = subprocess.run(
        [sys.executable, __file__, "--trajectories"], env=env, capture_output=True, text=True, check=True
    )
    return json.loads(done.stdout)


@pytest.mark.parametrize("name", sorted(CONFIGS))
def test_trajectory_is_unchanged(name: str, capped_digests: dict[str, str]) -> None:
    assert capped_digests[name] == EXPECTED[name]


def test_training_losses_are_unchanged() -> None:
    assert losses_digest() == EXPECTED["losses"]


if __name__ == "__main__":  # print the digests of this code (to record them: run with the SIMD cap)
    sys.path.insert(0, str(Path(__file__).parent))
    if sys.argv[1:] == ["--trajectories"]:  # for capped_digests: JSON on stdout
        print(json.dumps({name: trajectory_digest(CONFIGS[name]) for name in CONFIGS}))
        sys.exit(0)
    for name in sorted(CONFIGS):
        print(f"    {name!r}: {trajectory_digest(CONFIGS[name])!r},")
    print(f"    'losses': {losses_digest()!r},")

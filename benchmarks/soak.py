"""Soak test of UAVNoma-v0: many random valid turns over hypothesis-generated valid configs.

Every turn (and after every reset) it checks the env's invariants (MODEL.md §2–§9):

=============================  ==========================================================================
invariant                      what is checked
=============================  ==========================================================================
``uav_in_box``                 every UAV inside [0, area]² × [h_min, h_max] (2D: at ``fixed_altitude_m``)
``user_in_area``               every user inside [0, area]²
``one_cluster_per_user``       ``serving`` holds one UAV index in [0, U) per user; sizes = its counts
``cluster_size_le_capacity``   every cluster ≤ υ (equal-cluster mode: exactly K/U)
``valid_action_exists``        the acting UAV has ≥ 1 valid action, and the observation's mask shows it
``power_le_pmax``              per UAV, Σ of its users' powers (``envs.uav_noma.noma.split_power``) ≤ P_max,
                               = ℓ·P_max for a non-empty cluster; every user power finite and ≥ 0
``rates_finite_nonnegative``   user rates, sum rate and reward finite and ≥ 0; sum rate = Σ user rates
``obs_in_space``               the observation lies in ``observation_space``
=============================  ==========================================================================

Actions are drawn uniformly from the observation's mask (without masking that is every action, so
the invalid-action path is soaked too). Run ``make soak`` (10⁶ turns) or::

    .venv/bin/python benchmarks/soak.py --turns 1000000 [--turns-per-config 2000] [--seed 0]

It prints ``soak: <turns> turns, <configs> configs, <episodes> episodes, <checks> checks, 0 failures``
and the per-invariant counts; on a violation hypothesis shrinks the config, prints it, and the exit
code is 1. A progress bar (turns done of all, rate, ETA) goes to stderr; ``--no-progress`` hides it.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import sys
import time
import warnings
from collections import Counter
from collections.abc import Sequence

import gymnasium as gym
import numpy as np
from hypothesis import HealthCheck, given, seed, settings
from hypothesis import strategies as st
from tqdm import tqdm

import envs  # noqa: F401  (registers UAVNoma-v0)
from envs.uav_noma.config import ScenarioConfig
from envs.uav_noma.noma import decoding_rank, equivalent_gain, split_power, uav_total_power_w

INVARIANTS = (
    "uav_in_box",
    "user_in_area",
    "one_cluster_per_user",
    "cluster_size_le_capacity",
    "valid_action_exists",
    "power_le_pmax",
    "rates_finite_nonnegative",
    "obs_in_space",
)
_REL_TOL = 1e-9  # power sums are float sums of a geometric split


class InvariantError(AssertionError):
    """An env invariant failed; the message names it, the turn and the values."""


@dataclasses.dataclass
class Counts:
    """What a soak run did."""

    turns: int = 0
    configs: int = 0
    episodes: int = 0
    checks: Counter = dataclasses.field(default_factory=Counter)
    warnings: Counter = dataclasses.field(default_factory=Counter)
    """Warnings the env raised (e.g. numpy overflow), by ``category: message (file:line)``."""

    @property
    def n_checks(self) -> int:
        return sum(self.checks.values())

    def summary(self) -> str:
        return (
            f"soak: {self.turns} turns, {self.configs} configs, {self.episodes} episodes, "
            f"{self.n_checks} checks, 0 failures"
        )


# ---------------------------------------------------------------------- valid configs
@st.composite
def scenario_configs(draw: st.DrawFn) -> dict:
    """``ScenarioConfig`` keyword arguments that are valid by construction (short episodes, small maps)."""
    n_uavs = draw(st.integers(1, 4))
    equal = draw(st.booleans())
    if equal:
        per_uav = draw(st.integers(1, 4))
        n_users, max_users = n_uavs * per_uav, draw(st.integers(per_uav, 4))
    else:
        max_users = draw(st.integers(1, 4))
        n_users = draw(st.integers(1, n_uavs * max_users))
    area = draw(st.sampled_from([400.0, 600.0, 800.0, 1000.0]))  # the CCC (centre) is on a street
    min_alt = draw(st.floats(10.0, 60.0))
    max_alt = min_alt + draw(st.floats(10.0, 150.0))
    init_lo = draw(st.floats(min_alt, max_alt))
    init_hi = draw(st.floats(init_lo, max_alt))
    step_s = draw(st.sampled_from([0.5, 1.0, 2.0]))
    fraction = st.floats(0.05, 1.0)
    return {
        "n_uavs": n_uavs,
        "n_users": n_users,
        "max_users_per_uav": max_users,
        "equal_clusters": equal,
        "area_size_m": area,
        "min_altitude_m": min_alt,
        "max_altitude_m": max_alt,
        "uav_init_radius_m": draw(st.floats(0.0, area / 2)),
        "uav_init_altitude_m": (init_lo, init_hi),
        "fixed_altitude_m": draw(st.floats(min_alt, max_alt)),
        "uav_step_m": draw(st.floats(1.0, 60.0)),  # large steps hit the box often
        "step_s": step_s,
        "duration_s": step_s * draw(st.integers(2, 40)),
        "recluster_interval_s": draw(st.one_of(st.none(), st.integers(1, 10).map(lambda n: n * step_s))),
        "carrier_frequency_hz": draw(st.floats(0.7e9, 6e9)),
        "bandwidth_hz": draw(st.floats(1e3, 1e6)),
        "noise_psd_dbm_per_hz": draw(st.floats(-174.0, -80.0)),
        "max_tx_power_dbm": draw(st.floats(0.0, 46.0)),
        "qos_rate_bps": draw(st.floats(0.0, 5e3)),
        "access": draw(st.sampled_from(["noma", "oma"])),
        "channel": draw(st.sampled_from(["3gpp", "paper"])),
        "fading": draw(st.booleans()),
        "power_levels": tuple(draw(st.lists(fraction, min_size=1, max_size=3))),
        "split_ratios": tuple(draw(st.lists(fraction, min_size=1, max_size=3))),
        "action_masking": draw(st.booleans()),
        "mask_out_of_box": draw(st.booleans()),
        "flight_dims": draw(st.sampled_from([2, 3])),
        "cluster_uav_weight": draw(st.floats(0.5, 4.0)),
        "max_user_speed_mps": draw(st.floats(0.0, 30.0)),
        "debris_max_fraction": draw(st.floats(0.0, 0.9)),
        "min_destination_distance_m": draw(st.floats(0.0, area / 4)),
        **draw(
            st.one_of(
                st.fixed_dictionaries({"map_seed": st.one_of(st.none(), st.integers(0, 2**31 - 1))}),
                st.fixed_dictionaries({"scenario_seed": st.integers(0, 2**31 - 1)}),
            )
        ),
        "user_start_radius_m": draw(st.sampled_from([0.0, 0.0, area / 8, area / 4])),
        "observe_agent_index": draw(st.booleans()),
        "observe_cluster_size": draw(st.booleans()),
        "observe_time_to_go": draw(st.booleans()),
    }


# ---------------------------------------------------------------------- invariants
def _fail(name: str, turn: int, detail: str) -> None:
    raise InvariantError(f"invariant {name} failed at turn {turn}: {detail}")


def check_state(env: gym.Env, obs: dict, turn: int, counts: Counts) -> None:
    """The invariants of the state the env is in (positions, association, masks, power, observation)."""
    core = env.unwrapped
    cfg: ScenarioConfig = core.cfg
    sim = core.sim
    xyz, lower, upper = sim.uav_xyz_m, sim.lower_m, sim.upper_m
    z_lo, z_hi = (
        (cfg.fixed_altitude_m,) * 2 if cfg.flight_dims == 2 else (cfg.min_altitude_m, cfg.max_altitude_m)
    )
    box_ok = np.all(xyz >= lower) and np.all(xyz <= upper) and np.all(xyz[:, :2] >= 0)
    box_ok = (
        box_ok and np.all(xyz[:, :2] <= cfg.area_size_m) and np.all((xyz[:, 2] >= z_lo) & (xyz[:, 2] <= z_hi))
    )
    if not box_ok:
        _fail("uav_in_box", turn, f"uav_xyz_m={xyz.tolist()} outside {lower.tolist()}..{upper.tolist()}")
    users = sim.user_xy_m
    if not (np.all(np.isfinite(users)) and np.all(users >= 0) and np.all(users <= cfg.area_size_m)):
        _fail("user_in_area", turn, f"user_xy_m={users.tolist()}")

    serving, sizes = sim.serving, sim.cluster_sizes
    if not (
        serving.shape == (cfg.n_users,)
        and np.issubdtype(serving.dtype, np.integer)
        and np.all((serving >= 0) & (serving < cfg.n_uavs))
        and np.array_equal(sizes, np.bincount(serving, minlength=cfg.n_uavs))
    ):
        _fail("one_cluster_per_user", turn, f"serving={serving.tolist()} sizes={sizes.tolist()}")
    expected = np.full(cfg.n_uavs, cfg.n_users // cfg.n_uavs) if cfg.equal_clusters else None
    if sizes.max() > cfg.capacity or (expected is not None and not np.array_equal(sizes, expected)):
        _fail("cluster_size_le_capacity", turn, f"sizes={sizes.tolist()} capacity={cfg.capacity}")

    valid = sim.valid_actions()
    mask = np.asarray(obs["action_mask"], dtype=bool)
    exposed_ok = np.array_equal(np.flatnonzero(mask), valid) if cfg.action_masking else mask.all()
    if valid.size == 0 or not exposed_ok or not np.array_equal(core.action_masks(), mask):
        _fail("valid_action_exists", turn, f"valid={valid.tolist()} mask={np.flatnonzero(mask).tolist()}")

    p_max = cfg.max_tx_power_w
    uav_power = uav_total_power_w(sim.level_fraction, sizes, p_max)  # (U,) W
    rank = decoding_rank(equivalent_gain(sim.gain, serving, uav_power, cfg.noise_power_w), serving)
    user_power = split_power(rank, serving, uav_power, sim.split_ratio)  # (K,) W
    per_uav = np.bincount(serving, weights=user_power, minlength=cfg.n_uavs)
    if not (
        np.all(np.isfinite(user_power))
        and np.all(user_power >= 0)
        and np.all(per_uav <= p_max * (1 + _REL_TOL))
        and np.allclose(per_uav, uav_power, rtol=_REL_TOL, atol=0)
    ):
        _fail("power_le_pmax", turn, f"per-UAV power {per_uav.tolist()} W, P_max {p_max} W")

    if not core.observation_space.contains(obs):
        _fail("obs_in_space", turn, f"obs={ {k: np.asarray(v).tolist() for k, v in obs.items()} }")
    counts.checks.update(("uav_in_box", "user_in_area", "one_cluster_per_user", "cluster_size_le_capacity"))
    counts.checks.update(("valid_action_exists", "power_le_pmax", "obs_in_space"))


def check_outputs(reward: float, info: dict, turn: int, counts: Counts) -> None:
    """The invariants of one step's outputs (rates and reward)."""
    rates = np.asarray(info["user_rates_kbps"], dtype=float)
    total = float(info["sum_rate_kbps"])
    if not (
        np.all(np.isfinite(rates))
        and np.all(rates >= 0)
        and math.isfinite(total)
        and math.isclose(total, float(rates.sum()), rel_tol=1e-9, abs_tol=1e-12)
        and math.isfinite(float(reward))
        and reward >= 0
    ):
        _fail("rates_finite_nonnegative", turn, f"rates={rates.tolist()} kb/s, sum={total}, reward={reward}")
    counts.checks["rates_finite_nonnegative"] += 1


# ---------------------------------------------------------------------- the soak
def soak_config(config: dict, env_seed: int, turns: int, counts: Counts) -> None:
    """Play ``turns`` turns of one config with random actions from the mask, checking every turn."""
    env = gym.make("UAVNoma-v0", disable_env_checker=True, **config)
    rng = np.random.default_rng(env_seed)
    obs, _ = env.reset(seed=env_seed)
    counts.configs += 1
    counts.episodes += 1
    check_state(env, obs, counts.turns, counts)
    for _ in range(turns):
        action = int(rng.choice(np.flatnonzero(obs["action_mask"])))
        obs, reward, terminated, truncated, info = env.step(action)
        counts.turns += 1
        check_outputs(float(reward), info, counts.turns, counts)
        if terminated or truncated:
            obs, _ = env.reset()
            counts.episodes += 1
        check_state(env, obs, counts.turns, counts)
    env.close()


def run(turns: int, turns_per_config: int = 2_000, seed_value: int = 0, progress: bool = False) -> Counts:
    """Soak ``turns`` turns over ``ceil(turns / turns_per_config)`` hypothesis-generated configs.

    :param progress: show a progress bar on stderr (turns done of ``turns``, rate, ETA; one update
        per config).
    :raises InvariantError: on the first violation (after hypothesis has shrunk the config).
    """
    if turns < 1 or turns_per_config < 1:
        raise ValueError(f"turns={turns}, turns_per_config={turns_per_config}: expected integers ≥ 1")
    counts = Counts()
    n_configs = math.ceil(turns / turns_per_config)
    bar = tqdm(total=turns, desc="soak", unit="turn", file=sys.stderr, disable=not progress)

    @seed(seed_value)
    @settings(
        max_examples=n_configs,
        deadline=None,
        database=None,
        suppress_health_check=list(HealthCheck),
        print_blob=True,
    )
    @given(config=scenario_configs(), env_seed=st.integers(0, 2**31 - 1))
    def soak_one(config: dict, env_seed: int) -> None:
        left = turns - counts.turns
        if left > 0:
            soak_config(config, env_seed, min(turns_per_config, left), counts)
            bar.update(counts.turns - bar.n)

    def count(message, category, filename, lineno, file=None, line=None) -> None:
        counts.warnings[f"{category.__name__}: {message} ({filename.rsplit('/', 1)[-1]}:{lineno})"] += 1

    with warnings.catch_warnings(), bar:
        warnings.simplefilter("always")
        warnings.showwarning = count  # counted and reported, not printed thousands of times
        soak_one()
        while counts.turns < turns:  # only if hypothesis ran fewer examples than asked
            soak_config({}, counts.configs, min(turns_per_config, turns - counts.turns), counts)
            bar.update(counts.turns - bar.n)
    return counts


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--turns", type=int, default=1_000_000, help="turns to play in all (default 10⁶)")
    parser.add_argument("--turns-per-config", type=int, default=2_000, help="turns per generated config")
    parser.add_argument("--seed", type=int, default=0, help="hypothesis seed (the configs drawn)")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")
    args = parser.parse_args(argv)
    start = time.perf_counter()
    try:
        counts = run(args.turns, args.turns_per_config, args.seed, progress=not args.no_progress)
    except InvariantError as e:
        print(f"soak: FAILED: {e}", file=sys.stderr)
        return 1
    print(counts.summary())
    print("checks per invariant: " + ", ".join(f"{k} {counts.checks[k]}" for k in INVARIANTS))
    for warning, n in counts.warnings.most_common():
        print(f"warning ×{n}: {warning}")
    print(f"{time.perf_counter() - start:.1f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""Scenario configuration: every parameter of the paper's simulation table and of docs/MODEL.md.

One frozen dataclass, validated on construction. Quantities are stored in SI units (m, s, Hz, W-derived
dBm values are kept in dBm because the paper states them so); the field name carries the unit.
"""

from __future__ import annotations

import dataclasses
import difflib
import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

ACCESS_SCHEMES = ("noma", "oma")
CHANNEL_MODELS = ("3gpp", "paper")
REWARD_SHAPINGS = ("none", "action_mean", "mean_rate")
AGENT_POTENTIALS = ("none", "own_mean_rate")
REWARD_CHANNELS = ("faded", "mean")


def on_street_line(corner_m: np.ndarray | float, pitch_m: float, width_m: float) -> np.ndarray:
    """Whether a raster cell whose lower corner is at ``corner_m`` (m, along x or y) lies on a street line:
    within ``width_m`` after a multiple of ``pitch_m`` (MODEL.md §3). Shared by the street map and the
    config's check that the CCC is on a street."""
    offset_m = np.mod(corner_m, pitch_m)
    offset_m = np.where(np.isclose(offset_m, pitch_m), 0.0, offset_m)  # float residue of k·pitch
    return offset_m < width_m


PRESET_KEY = "preset"
"""The ``env_kwargs`` / :meth:`ScenarioConfig.from_mapping` key naming a scenario preset."""
SCENARIO_PRESETS: dict[str, dict[str, Any]] = {
    "paper": {},
    "fleet_10_50": {"n_uavs": 10, "n_users": 50, "max_users_per_uav": 10, "area_size_m": 1800.0},
    "fleet_20_100": {"n_uavs": 20, "n_users": 100, "max_users_per_uav": 10, "area_size_m": 2600.0},
    "fleet_50_500": {"n_uavs": 50, "n_users": 500, "max_users_per_uav": 20, "area_size_m": 4000.0},
}
"""Named scenarios (MODEL.md §2.5): the fields each sets over the defaults (``"paper"``: none, Table III).

Large fleets keep the paper's area per UAV (1 km² / 3 UAVs; side 1000·√(U/3) m, rounded to a multiple
of 200 m so that the CCC, the centre, stays on a street corner) and its headroom υ = 2·K/U (the paper:
υ = 4 for 6 users on 3 UAVs), so weighted K-means clusters rarely hit the capacity repair after t = 0.
The action space is 7·(1 + 3 + 9·(υ − 1)) actions: 595 for υ = 10, 1225 for υ = 20."""
PAPER_USER_START_RADIUS_M = 150.0
"""``user_start_radius_m`` of the paper's first interval (MODEL.md §3.3): three pairs 150 m from the CCC,
as far out as the UAVs may start, so weighted K-means serves "2 users each" at t = 0 (U, K = 3, 6)."""


@dataclass(frozen=True)
class ScenarioConfig:
    """The UAV-NOMA scenario. Defaults are the paper's Table III and docs/MODEL.md.

    Build it from keyword arguments (YAML ``env_kwargs`` pass straight through) or with
    :meth:`from_mapping`, which rejects unknown keys and suggests the nearest valid name and also takes
    ``preset: <name>`` (:data:`SCENARIO_PRESETS`, the other keys over it); :meth:`preset` does the same.
    """

    # --- agents and area (MODEL.md §2) ---
    n_uavs: int = 3
    """U, number of UAVs (aerial base stations)."""
    n_users: int = 6
    """K, number of ground users (rescue teams)."""
    max_users_per_uav: int = 4
    """υ, cluster capacity; the action table has blocks for cluster sizes 0..υ (MODEL.md §6)."""
    area_size_m: float = 1000.0
    """Side of the square service area; x, y ∈ [0, area_size_m] (m)."""
    min_altitude_m: float = 20.0
    """h_min (m)."""
    max_altitude_m: float = 150.0
    """h_max (m)."""
    uav_init_radius_m: float = 150.0
    """UAVs start at random xy within this distance of the CCC (m), MODEL.md §2."""
    uav_init_altitude_m: tuple[float, float] = (75.0, 95.0)
    """Initial altitude range, uniform (m), MODEL.md §2 ("near the mean allowable altitude")."""
    uav_step_m: float = 5.0
    """Distance of one move along one axis per time step (m); paper: UAV speed 5 m/s."""

    # --- time (MODEL.md §2) ---
    duration_s: float = 180.0
    """T, service duration (s); the episode terminates at t = T."""
    step_s: float = 1.0
    """Δt, one time step (s)."""
    recluster_interval_s: float | None = 60.0
    """T_r (s); ``None`` disables re-clustering (the "no re-clustering" variant, MODEL.md §9)."""

    # --- radio (MODEL.md §4, §5) ---
    carrier_frequency_hz: float = 2.0e9
    """f_c (Hz)."""
    bandwidth_hz: float = 15.0e3
    """B (Hz)."""
    noise_psd_dbm_per_hz: float = -100.0
    """σ, AWGN power spectral density (dBm/Hz); noise power = σ + 10·log10 B (MODEL.md §5)."""
    max_tx_power_dbm: float = 29.0
    """P_max per UAV (dBm)."""
    qos_rate_bps: float = 150.0
    """R_QoS (bit/s); paper: 0.15 kb/s (MODEL.md §8)."""
    access: str = "noma"
    """Multiple access: ``"noma"`` (SIC, MODEL.md §5) or ``"oma"`` (FDMA baseline)."""
    channel: str = "3gpp"
    """Path-loss / LoS model: ``"3gpp"`` (TR 36.777 UMi-AV) or ``"paper"`` (eq. 3 as printed), MODEL.md §4."""
    fading: bool = True
    """Rayleigh block fading, |H|² ~ Exp(1) redrawn every step; ``False`` uses the mean channel."""
    csi_range_db: tuple[float, float] = (-20.0, 60.0)
    """SNR range (dB) mapped to [0, 1] in the observation's CSI entries (MODEL.md §7)."""

    # --- actions (MODEL.md §6) ---
    power_levels: tuple[float, ...] = (1.0, 0.5, 0.25)
    """Total power levels ℓ as fractions of P_max."""
    split_ratios: tuple[float, ...] = (0.25, 0.5, 0.75)
    """Geometric split ratios ρ: user j (weakest first) gets w_j ∝ ρ^j."""
    action_masking: bool = True
    """Expose the real mask; ``False`` exposes an all-ones mask and penalizes invalid actions (§6)."""
    mask_out_of_box: bool = False
    """Also mask moves that would leave the box (default: they become hover, as in the paper)."""
    flight_dims: int = 3
    """3 (paper) or 2: vertical moves masked, altitude fixed at ``fixed_altitude_m``."""
    fixed_altitude_m: float = 100.0
    """Altitude of every UAV in the 2D variant (m)."""

    # --- clustering (MODEL.md §9) ---
    equal_clusters: bool = False
    """Equal-cluster mode (mutual-learning benchmark): υ = K/U users per UAV, exactly."""
    cluster_uav_weight: float = 2.0
    """K-means sample weight of a UAV position (users weigh 1)."""

    # --- mobility (MODEL.md §3) ---
    max_user_speed_mps: float = 10.0
    """V_max (m/s)."""
    debris_max_fraction: float = 0.7
    """Debris cost C ~ U(0, fraction·V_max); local speed V_max − C."""
    cell_size_m: float = 10.0
    """Raster cell of the street map (m)."""
    street_pitch_m: float = 100.0
    """Distance between parallel streets (m)."""
    street_width_m: float = 20.0
    """Street width (m)."""
    min_destination_distance_m: float = 200.0
    """Destinations are street cells at least this far from the CCC (m)."""
    user_start_radius_m: float = PAPER_USER_START_RADIUS_M
    """Where users start (MODEL.md §3.3): r > 0 splits the users round-robin into U groups (user k in
    group k mod U); group j starts at the street-cell centre nearest to CCC + r·(cos 2πj/U, sin 2πj/U)
    (m); 0 puts every user on the CCC. No randomness. The default, :data:`PAPER_USER_START_RADIUS_M`, is
    the paper's "users start off close to the CCC", served "2 users each" in the first interval."""
    scenario_seed: int | None = None
    """The paper regime (MODEL.md §13): one seed for everything that defines the scenario, the street map,
    its debris and every user's destination (and so route), identical in every env that sets it, whatever
    its reset seeds; the map is the one ``map_seed`` = scenario_seed would give. Only the UAV starts, the
    K-means starts and the fading follow the reset seed. ``None``: destinations are redrawn every episode.
    Excludes ``map_seed``."""
    map_seed: int | None = None
    """Seed of the street map and debris only (destinations still redrawn every episode); ``None``: drawn
    from the env's first reset seed (or from ``scenario_seed``)."""
    fixed_destinations: bool = False
    """Removed; only ``False`` is accepted. ``True`` used to draw destinations once per env from its first
    reset, so a fresh evaluation env got other destinations than training: use ``scenario_seed``."""

    # --- reward and observation (MODEL.md §7, §8) ---
    reward_scale: float = 0.1
    """Reward = reward_scale · R(t)[kb/s] / 2^λ."""
    reward_shaping: str = "none"
    """``"none"`` (the paper), ``"action_mean"`` or ``"mean_rate"``: potential-based shaping
    r + γ_s·Φ(s') − Φ(s) (beyond the paper; it keeps the optimal policies) with Φ = the mean reward over
    the acting UAV's valid actions, or Φ = ``shaping_scale`` × the mean-channel reward of the current
    geometry. ``info["throughput_mb"]`` stays the true throughput."""
    shaping_gamma: float = 0.99
    """γ_s of the shaping, per turn; equal to the learner's γ, the optimal policies are kept exactly."""
    agent_potential: str = "none"
    """``"own_mean_rate"``: ``info["agent_potential"]`` = Φ_u of the acting UAV u's turn state, before
    its move: ``shaping_scale`` × the mean-channel reward of u's own users (beyond the paper). The reward
    is unchanged; a learner that links each UAV's own turns adds γ^m·Φ_u(s') − Φ_u(s) itself
    (``sb3_sdqn.buffers.PerAgentReplayBuffer(potential_key=...)``, MODEL.md §14)."""
    shaping_scale: float = 1.0
    """``"mean_rate"`` only: Φ = shaping_scale · reward_scale · R̄(s), R̄ the mean-channel sum rate (kb/s)
    of the current positions and gears; 1/(1 − γ) makes Φ the return of keeping it."""
    reward_channel: str = "faded"
    """The channel the reward's rates (and λ) are computed on: ``"faded"`` (the paper: this second's
    |H|²) or ``"mean"`` (|H|² = 1, as greedy scores; beyond the paper, MODEL.md §8): a learning signal
    without the fading's variance. ``info["throughput_mb"]`` and the rate metrics stay the faded ones."""
    agent_rewards: bool = False
    """Add ``info["agent_rewards"]``, shape (U,): the turn's reward before shaping split by serving UAV,
    r_u = reward_scale · Σ_{k∈C_u} R_k[kb/s] / 2^λ (Σ_u r_u = r). For a learner that credits each UAV
    with its own users' rate only (beyond the paper, MODEL.md §14); the reward itself is unchanged."""
    observe_agent_index: bool = False
    """Add a ``"agent"`` key (Discrete(U)) to the observation: the acting UAV (independent-DQN baseline)."""
    observe_cluster_size: bool = False
    """Append a one-hot of the acting UAV's cluster size (0..υ) to ``"obs"``."""
    observe_time_to_go: bool = False
    """Append (T − t)/T to ``"obs"``."""
    observe_user_offsets: bool = False
    """Append the horizontal offsets of the acting UAV's users (beyond the paper: eq. 22 has no user
    geometry), in the order of their CSI in the state, padded to the capacity υ (2υ values)."""
    user_offset_scale_m: float | None = None
    """With ``observe_user_offsets``: ``None`` maps offsets of ±area to [0, 1] (a 50 m offset is a 0.025
    change); a length in m gives one unit per that length (e.g. 50: a usable input scale)."""

    observe_user_set: bool = False
    """Add a ``"users"`` key: the acting UAV's users as rows (dx, dy, dz, CSI, valid), shape (υ, 5),
    offsets in units of ``user_offset_scale_m`` (required), for a set encoder (MODEL.md §7.3)."""
    observe_user_velocity: bool = False
    """With ``observe_user_set``: two more columns per row, the user's velocity over the last time step
    (vx, vy) / ``max_user_speed_mps`` (0 in the first second), shape (υ, 7) (MODEL.md §7.3)."""

    # ------------------------------------------------------------------ validation
    def __post_init__(self) -> None:
        # Normalize tuples (YAML gives lists) so the dataclass stays hashable and frozen.
        for name in ("uav_init_altitude_m", "csi_range_db", "power_levels", "split_ratios"):
            value = getattr(self, name)
            if not isinstance(value, tuple):
                object.__setattr__(self, name, tuple(value))
        self._validate()

    def _validate(self) -> None:
        _check_int(self, "n_uavs", 1)
        _check_int(self, "n_users", 1)
        _check_int(self, "max_users_per_uav", 1)
        for name in (
            "area_size_m",
            "uav_step_m",
            "duration_s",
            "step_s",
            "carrier_frequency_hz",
            "bandwidth_hz",
            "cell_size_m",
            "street_pitch_m",
            "street_width_m",
        ):
            _check_positive(self, name)
        _check_nonnegative(self, "uav_init_radius_m")
        _check_nonnegative(self, "max_user_speed_mps")
        _check_nonnegative(self, "min_destination_distance_m")
        _check_nonnegative(self, "qos_rate_bps")
        _check_positive(self, "reward_scale")
        _check_positive(self, "cluster_uav_weight")
        if isinstance(self.shaping_gamma, bool) or not (
            isinstance(self.shaping_gamma, int | float) and 0 <= self.shaping_gamma <= 1
        ):
            _fail("shaping_gamma", self.shaping_gamma, "a number in [0, 1]")
        if self.user_offset_scale_m is not None:
            _check_positive(self, "user_offset_scale_m")
        if self.observe_user_velocity and not self.observe_user_set:
            _fail("observe_user_velocity", True, "False unless observe_user_set is on (the rows it extends)")
        if self.observe_user_set and self.user_offset_scale_m is None:
            _fail("user_offset_scale_m", None, "a length in m when observe_user_set is on (the rows' unit)")
        _check_positive(self, "shaping_scale")
        _check_finite(self, "noise_psd_dbm_per_hz")
        _check_finite(self, "max_tx_power_dbm")
        for name, allowed in (
            ("access", ACCESS_SCHEMES),
            ("channel", CHANNEL_MODELS),
            ("flight_dims", (2, 3)),
            ("reward_shaping", REWARD_SHAPINGS),
            ("agent_potential", AGENT_POTENTIALS),
            ("reward_channel", REWARD_CHANNELS),
        ):
            if getattr(self, name) not in allowed:
                _fail(name, getattr(self, name), f"one of {allowed}")
        self._validate_relations()

    def _validate_relations(self) -> None:
        """Checks that involve several fields or sequences."""
        if self.min_altitude_m < 0 or not math.isfinite(self.min_altitude_m):
            _fail("min_altitude_m", self.min_altitude_m, "a finite number ≥ 0")
        if not self.min_altitude_m < self.max_altitude_m:
            _fail("max_altitude_m", self.max_altitude_m, f"a value > min_altitude_m ({self.min_altitude_m})")
        if self.n_users > self.n_uavs * self.max_users_per_uav:
            _fail(
                "n_users",
                self.n_users,
                f"at most n_uavs × max_users_per_uav = {self.n_uavs * self.max_users_per_uav}",
            )
        if self.equal_clusters and self.n_users % self.n_uavs:
            _fail("n_users", self.n_users, f"a multiple of n_uavs ({self.n_uavs}) when equal_clusters=True")
        if not self.min_altitude_m <= self.fixed_altitude_m <= self.max_altitude_m:
            _fail(
                "fixed_altitude_m",
                self.fixed_altitude_m,
                f"in [{self.min_altitude_m}, {self.max_altitude_m}]",
            )
        lo, hi = _pair(self, "uav_init_altitude_m")
        if not self.min_altitude_m <= lo <= hi <= self.max_altitude_m:
            _fail(
                "uav_init_altitude_m",
                self.uav_init_altitude_m,
                f"(lo, hi) with {self.min_altitude_m} ≤ lo ≤ hi ≤ {self.max_altitude_m}",
            )
        lo, hi = _pair(self, "csi_range_db")
        if not lo < hi:
            _fail("csi_range_db", self.csi_range_db, "(lo, hi) with lo < hi")
        if not self.power_levels or any(not 0 < p <= 1 for p in self.power_levels):
            _fail("power_levels", self.power_levels, "a non-empty list of fractions in (0, 1]")
        if not self.split_ratios or any(not 0 < r <= 1 for r in self.split_ratios):
            _fail("split_ratios", self.split_ratios, "a non-empty list of ratios in (0, 1]")
        if not 0 <= self.debris_max_fraction < 1:
            _fail("debris_max_fraction", self.debris_max_fraction, "a fraction in [0, 1)")
        if self.street_width_m >= self.street_pitch_m:
            _fail("street_width_m", self.street_width_m, f"less than street_pitch_m ({self.street_pitch_m})")
        if self.user_start_radius_m == 0 and not self._ccc_on_street():  # users start there: fail now
            _fail(
                "area_size_m",
                self.area_size_m,
                f"a side whose centre (the CCC, where users start when user_start_radius_m = 0) lies on a "
                f"street: within street_width_m ({self.street_width_m}) after a multiple of street_pitch_m "
                f"({self.street_pitch_m}) in x or y, on the cell_size_m ({self.cell_size_m}) raster "
                "(e.g. a multiple of 2 × street_pitch_m)",
            )
        if self.recluster_interval_s is not None and not self.recluster_interval_s > 0:
            _fail("recluster_interval_s", self.recluster_interval_s, "a positive number of seconds or None")
        self._validate_scenario()
        if self.uav_init_radius_m > self.area_size_m / 2:
            _fail(
                "uav_init_radius_m",
                self.uav_init_radius_m,
                f"at most area_size_m / 2 = {self.area_size_m / 2}",
            )

    def _ccc_on_street(self) -> bool:
        """Whether the centre's cell is a street cell, by the street map's raster rule (x = y)."""
        corner_m = math.floor(self.area_size_m / 2 / self.cell_size_m + 1e-9) * self.cell_size_m
        return bool(on_street_line(corner_m, self.street_pitch_m, self.street_width_m))

    def _validate_scenario(self) -> None:
        """The seeds of the scenario and where users start (MODEL.md §3.3, §13)."""
        for name in ("map_seed", "scenario_seed"):
            value = getattr(self, name)
            if value is not None and (isinstance(value, bool) or not isinstance(value, int) or value < 0):
                _fail(name, value, "an integer ≥ 0 or None")
        if self.scenario_seed is not None and self.map_seed is not None:
            _fail(
                "map_seed",
                self.map_seed,
                f"None when scenario_seed is set (scenario_seed={self.scenario_seed} fixes the map and its "
                "debris too; set one of the two)",
            )
        if self.fixed_destinations is not False:
            _fail(
                "fixed_destinations",
                self.fixed_destinations,
                "False (the option was removed: it fixed destinations per env only, so evaluation envs got "
                "others; set scenario_seed=<int ≥ 0> to fix map, debris and destinations in every env)",
            )
        _check_nonnegative(self, "user_start_radius_m")
        if self.user_start_radius_m > self.area_size_m / 2:
            _fail(
                "user_start_radius_m",
                self.user_start_radius_m,
                f"at most area_size_m / 2 = {self.area_size_m / 2}",
            )

    # ------------------------------------------------------------------ construction
    @classmethod
    def field_names(cls) -> tuple[str, ...]:
        """Names of the configurable fields."""
        return tuple(f.name for f in dataclasses.fields(cls))

    @classmethod
    def preset(cls, name: str, **overrides: Any) -> ScenarioConfig:
        """The named scenario of :data:`SCENARIO_PRESETS`, with ``overrides`` (config fields) over it.

        :raises ValueError: naming the field, the value and the allowed names for an unknown preset; as
            :meth:`from_mapping` for a bad override.
        """
        return cls.from_mapping({PRESET_KEY: name, **overrides})

    @classmethod
    def from_mapping(
        cls, values: Mapping[str, Any] | ScenarioConfig | None = None, **overrides: Any
    ) -> ScenarioConfig:
        """Build a config from a mapping (e.g. YAML ``env_kwargs``) plus keyword overrides.

        The key ``preset`` names a scenario of :data:`SCENARIO_PRESETS`: its fields first, every other key
        over them (``{preset: fleet_10_50, n_users: 40}`` is the 10-UAV fleet with 40 users).

        :raises ValueError: on an unknown key (naming the nearest valid one), an unknown preset or an
            impossible value.
        """
        if isinstance(values, ScenarioConfig):
            if PRESET_KEY in overrides:
                _fail(PRESET_KEY, overrides[PRESET_KEY], "no preset over a built ScenarioConfig")
            return dataclasses.replace(values, **overrides) if overrides else values
        merged = {**(values or {}), **overrides}
        if PRESET_KEY in merged:
            name = merged.pop(PRESET_KEY)
            if not isinstance(name, str) or name not in SCENARIO_PRESETS:
                _fail(PRESET_KEY, name, f"one of {sorted(SCENARIO_PRESETS)}")
            merged = {**SCENARIO_PRESETS[name], **merged}
        valid = cls.field_names()
        unknown = [k for k in merged if k not in valid]
        if unknown:
            hints = []
            for key in unknown:
                near = difflib.get_close_matches(key, (*valid, PRESET_KEY), n=1)
                hints.append(f"{key!r}" + (f" (did you mean {near[0]!r}?)" if near else ""))
            raise ValueError(
                f"unknown config key(s) {', '.join(hints)}; valid keys: {', '.join(valid)} "
                f"(and {PRESET_KEY!r}, one of {sorted(SCENARIO_PRESETS)})"
            )
        return cls(**merged)

    # ------------------------------------------------------------------ derived quantities
    @property
    def n_steps(self) -> int:
        """Number of time steps T/Δt in an episode."""
        return round(self.duration_s / self.step_s)

    @property
    def capacity(self) -> int:
        """Users per UAV allowed: υ, or K/U in equal-cluster mode (MODEL.md §9)."""
        return self.n_users // self.n_uavs if self.equal_clusters else self.max_users_per_uav

    @property
    def ccc_xy_m(self) -> tuple[float, float]:
        """Disaster control centre: the centre of the area (m), MODEL.md §2."""
        return (self.area_size_m / 2, self.area_size_m / 2)

    @property
    def max_tx_power_w(self) -> float:
        """P_max in W."""
        return 10 ** ((self.max_tx_power_dbm - 30) / 10)

    @property
    def noise_power_w(self) -> float:
        """Noise power N = σ + 10·log10 B, in W (MODEL.md §5)."""
        return 10 ** ((self.noise_psd_dbm_per_hz + 10 * math.log10(self.bandwidth_hz) - 30) / 10)


# ---------------------------------------------------------------------- helpers
def _fail(name: str, value: Any, allowed: str) -> None:
    raise ValueError(f"{name}={value!r} is invalid: expected {allowed}")


def _check_int(cfg: ScenarioConfig, name: str, minimum: int) -> None:
    value = getattr(cfg, name)
    if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
        _fail(name, value, f"an integer ≥ {minimum}")


def _check_positive(cfg: ScenarioConfig, name: str) -> None:
    value = getattr(cfg, name)
    if (
        isinstance(value, bool)
        or not isinstance(value, int | float)
        or not math.isfinite(value)
        or value <= 0
    ):
        _fail(name, value, "a finite number > 0")


def _check_nonnegative(cfg: ScenarioConfig, name: str) -> None:
    value = getattr(cfg, name)
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value) or value < 0:
        _fail(name, value, "a finite number ≥ 0")


def _check_finite(cfg: ScenarioConfig, name: str) -> None:
    value = getattr(cfg, name)
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        _fail(name, value, "a finite number")


def _pair(cfg: ScenarioConfig, name: str) -> tuple[float, float]:
    value = getattr(cfg, name)
    if len(value) != 2:
        _fail(name, value, "a pair (lo, hi)")
    return float(value[0]), float(value[1])

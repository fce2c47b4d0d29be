"""UAVNoma-v0: the turn-based Gymnasium shell around the UAV-NOMA simulation (MODEL.md §2, §7, §8, §10).

## Description
U UAVs serve K mobile users clustered to them (weighted K-means, §9) with NOMA (§5). One ``step`` is
ONE UAV's decision (a 3D move and a power gear); UAV u sees the state left by UAV u−1's move. After
the last UAV's turn the sum rate R(t) is booked, users move one Δt along their routes (§3), fading is
redrawn, and at every T_r users are re-clustered.

## Action space
``Discrete(A)``: the concatenation over cluster sizes n = 0..υ of 7 moves × gears(n) (§6); 217 for υ = 4.
Only the acting UAV's block is valid (``action_mask``). Without masking, an invalid index executes its
move, keeps the previous power gear and is penalized (λ = 1).

## Observation space
``Dict``: ``"obs"`` Box(0, 1, (3U + K [+ υ+1] [+ 1],), float32), the abstracted state of eq. 22 (§7);
``"action_mask"`` MultiBinary(A); optionally ``"agent"`` Discrete(U), the acting UAV.

## Rewards
r = reward_scale · R(t)[kb/s] / 2^λ after the acting UAV's move, λ as in §8. With
``reward_shaping`` on: r + γ_s·Φ(s') − Φ(s), Φ the mean reward over the acting UAV's valid actions
(``"action_mean"``) or the mean-channel reward of the geometry (``"mean_rate"``), 0 at the end;
``info["shaping"]`` is the added term (MODEL.md §8).

## Episode end
``terminated=True`` at t = T (the service ends): T/Δt·U env steps. Never truncated by the env itself.

## Version history
v0: initial version.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from envs.uav_noma.actions import HOVER, MOVES, ActionTable, allowed_moves, apply_move
from envs.uav_noma.channel import draw_fading, mean_channel_gain
from envs.uav_noma.clustering import cluster_users
from envs.uav_noma.config import ScenarioConfig
from envs.uav_noma.mobility import (
    StreetMap,
    draw_destinations,
    make_street_map,
    plan_routes,
    positions_on,
    user_start_points,
)
from envs.uav_noma.noma import acting_uav_rates_bps, acting_uav_rates_of, cluster_tables
from envs.uav_noma.observation import csi_of_snr, own_user_rows, snr_db_of_gain, state_of_csi, user_offsets
from envs.uav_noma.reward import (
    LinkState,
    action_mean_potential,
    candidate_rates_bps,
    mean_rate_potential,
    own_mean_rate_potential,
    qos_penalty_exponent,
    rates_bps,
    reward,
)

_SEED_SPAN = 2**31 - 1
_MAP_STREAM = 0x3A9  # spawn keys: independent streams of one seed (the map of a reset seed, ...)
_DESTINATION_STREAM = 0xDE5  # ... the destinations of a scenario_seed
_ALL_MOVES = np.arange(len(MOVES))


@dataclass(frozen=True, eq=False)
class _TurnActions:
    """The acting UAV's valid actions, decoded once per turn (arrays read-only)."""

    mask: np.ndarray  # (A,) bool, the true mask
    row_of: np.ndarray  # (A,) int, row of each action in the arrays below, −1 if invalid
    move: np.ndarray  # (n,) int, move of each valid action (ascending action index)
    level_fraction: np.ndarray  # (n,) float
    split_ratio: np.ndarray  # (n,) float
    power_w: np.ndarray  # (n,) float, the UAV's total power P^u = ℓ·P_max (0 W for an empty cluster), W
    mask_int8: np.ndarray  # (A,) int8, ``mask`` as the observation holds it

    @classmethod
    def of(cls, table: ActionTable, mask: np.ndarray, max_power_w: float, cluster_size: int) -> _TurnActions:
        actions = np.flatnonzero(mask)
        row_of = np.full(table.n_actions, -1)
        row_of[actions] = np.arange(actions.size)
        level_fraction = table.level_fraction[actions]
        arrays = (
            mask,
            row_of,
            table.move[actions],
            level_fraction,
            table.split_ratio[actions],
            level_fraction * (max_power_w * float(cluster_size > 0)),  # as noma.acting_uav_rates_bps
            mask.astype(np.int8),
        )
        for value in arrays:
            value.setflags(write=False)
        return cls(*arrays)


class SimulatorView:
    """Read-only handle on the simulator state, for scripted policies, figures and tests.

    Every array property returns a non-writeable view; mutate the env only through ``step``/``reset``.
    """

    def __init__(self, env: UAVNomaEnv) -> None:
        self._env = env

    @staticmethod
    def _ro(array: np.ndarray) -> np.ndarray:
        view = array.view()
        view.flags.writeable = False
        return view

    cfg = property(lambda self: self._env.cfg, doc="The ScenarioConfig.")
    table = property(lambda self: self._env.table, doc="The ActionTable.")
    street_map = property(lambda self: self._env._street_map, doc="The StreetMap (frozen).")
    lower_m = property(lambda self: self._ro(self._env._lower_m), doc="Box lower corner (3,), m.")
    upper_m = property(lambda self: self._ro(self._env._upper_m), doc="Box upper corner (3,), m.")
    acting_uav = property(lambda self: self._env._turn, doc="Index of the UAV whose turn it is.")
    t_s = property(lambda self: self._env._step_index * self._env.cfg.step_s, doc="Time t (s).")
    uav_xyz_m = property(lambda self: self._ro(self._env._uav_xyz), doc="UAV positions (U, 3), m.")
    user_xy_m = property(lambda self: self._ro(self._env._user_xy), doc="User positions (K, 2), m.")
    destinations_xy_m = property(lambda self: self._ro(self._env._destinations_xy), doc="(K, 2), m.")
    serving = property(lambda self: self._ro(self._env._serving), doc="Serving UAV per user (K,).")
    cluster_sizes = property(lambda self: self._ro(self._env._sizes), doc="Users per UAV (U,).")
    fading = property(lambda self: self._ro(self._env._fading), doc="|H|² (U, K).")
    gain = property(lambda self: self._ro(self._env._gain), doc="Power gain g (U, K).")
    mean_gain = property(lambda self: self._ro(self._env._mean_gain), doc="10^(−L/10) (U, K).")
    level_fraction = property(lambda self: self._ro(self._env._level), doc="Power level per UAV (U,).")
    split_ratio = property(lambda self: self._ro(self._env._ratio), doc="Split ratio per UAV (U,).")

    def links(self, mean_channel: bool = False) -> LinkState:
        """The current :class:`LinkState`; ``mean_channel`` replaces fading by 1 (the greedy reference)."""
        env = self._env
        fading = np.ones_like(env._fading) if mean_channel else env._fading
        gain = env._mean_gain if mean_channel else env._gain
        return LinkState(env._uav_xyz, env._user_xy, fading, gain, env._serving, env._level, env._ratio)

    def valid_actions(self) -> np.ndarray:
        """Indices of the acting UAV's valid actions (the true mask, also when masking is off)."""
        return np.flatnonzero(self._env._true_mask())


class UAVNomaEnv(gym.Env):
    """Turn-based multi-UAV NOMA env; see the module docstring for spaces, reward and episode end.

    :param config: a :class:`ScenarioConfig` or a mapping of its fields (YAML ``env_kwargs``).
    :param render_mode: ``None`` or ``"rgb_array"``.
    :param kwargs: config fields, merged over ``config``.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 10}  # noqa: RUF012

    def __init__(
        self,
        config: ScenarioConfig | Mapping[str, Any] | None = None,
        render_mode: str | None = None,
        **kwargs: Any,
    ) -> None:
        self.cfg = ScenarioConfig.from_mapping(config, **kwargs)
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode={render_mode!r} is invalid: expected None or 'rgb_array'")
        self.render_mode = render_mode
        cfg = self.cfg
        self.table = ActionTable.build(cfg.capacity, cfg.power_levels, cfg.split_ratios)
        altitude = (cfg.fixed_altitude_m, cfg.fixed_altitude_m) if cfg.flight_dims == 2 else None
        z_lo, z_hi = altitude or (cfg.min_altitude_m, cfg.max_altitude_m)
        # 2D flight: a zero-height box turns up/down into hover (MODEL.md §6: "2D" masks up/down).
        self._lower_m = np.array([0.0, 0.0, z_lo])
        self._upper_m = np.array([cfg.area_size_m, cfg.area_size_m, z_hi])
        self._ccc = np.array(cfg.ccc_xy_m)

        n_obs = 3 * cfg.n_uavs + cfg.n_users
        n_obs += (cfg.capacity + 1) * cfg.observe_cluster_size + cfg.observe_time_to_go
        n_obs += 2 * cfg.capacity * cfg.observe_user_offsets
        low, high = np.zeros(n_obs, np.float32), np.ones(n_obs, np.float32)
        if cfg.observe_user_offsets and cfg.user_offset_scale_m is not None:  # the last 2υ entries
            bound = cfg.area_size_m / cfg.user_offset_scale_m
            low[n_obs - 2 * cfg.capacity :], high[n_obs - 2 * cfg.capacity :] = -bound, bound
        obs_spaces: dict[str, spaces.Space] = {
            "obs": spaces.Box(low, high, (n_obs,), np.float32),
            "action_mask": spaces.MultiBinary(self.table.n_actions),
        }
        if cfg.observe_agent_index:
            obs_spaces["agent"] = spaces.Discrete(cfg.n_uavs)
        if cfg.observe_user_set:
            obs_spaces["users"] = _user_rows_space(cfg, z_hi)
        self.observation_space = spaces.Dict(obs_spaces)
        self.action_space = spaces.Discrete(self.table.n_actions)
        self.sim = SimulatorView(self)
        # Derived constants, read on every turn (the config computes them from dB on each access).
        self._max_power_w = cfg.max_tx_power_w
        self._noise_w = cfg.noise_power_w
        self._span_m = np.where(self._upper_m > self._lower_m, self._upper_m - self._lower_m, 1.0)
        # Without out-of-box masking or 2D flight the valid actions are a whole block: decode each once.
        self._mask_is_block = not (cfg.mask_out_of_box or cfg.flight_dims == 2)
        self._block_actions = [
            _TurnActions.of(self.table, m, self._max_power_w, n) for n, m in enumerate(self.table.block_masks)
        ]
        self._size_one_hot = np.eye(cfg.capacity + 1, dtype=np.float32)
        self._all_ones_int8 = np.ones(self.table.n_actions, dtype=np.int8)  # the mask without masking
        self._street_map: StreetMap | None = None
        self._destination_cells: np.ndarray | None = None
        self._step_index = 0
        self._turn = 0
        self._turn_actions: _TurnActions | None = None  # set by reset()

    # ------------------------------------------------------------------ gym API
    def reset(self, *, seed: int | None = None, options: dict | None = None) -> tuple[dict, dict]:
        super().reset(seed=seed)
        cfg, rng = self.cfg, self.np_random
        if self._street_map is None:  # drawn once per env (MODEL.md §3)
            self._street_map = make_street_map(self._map_rng(seed), cfg)
            self._user_start_xy = user_start_points(
                self._street_map, self._ccc, cfg.n_users, cfg.n_uavs, cfg.user_start_radius_m
            )
        if self._destination_cells is None or cfg.scenario_seed is None:
            # The scenario's destinations come from scenario_seed alone (MODEL.md §13), never from `rng`,
            # so every env that sets it has the same routes and the episode's stream is left untouched.
            scenario = cfg.scenario_seed is not None
            self._destination_cells = draw_destinations(
                np.random.default_rng([cfg.scenario_seed, _DESTINATION_STREAM]) if scenario else rng,
                self._street_map,
                cfg.n_users,
                self._ccc,
                cfg.min_destination_distance_m,
            )
            self._routes = plan_routes(self._street_map, self._user_start_xy, self._destination_cells)
            self._destinations_xy = self._street_map.cell_center_m(self._destination_cells)
            # every user's position at t = 0, Δt, ..., T: a function of the routes and t alone (§3.3)
            self._user_track = positions_on(self._routes, np.arange(cfg.n_steps + 1) * cfg.step_s)
            self._user_track.setflags(write=False)
        self._user_xy = self._user_track[0]
        self._user_velocity = np.zeros_like(self._user_xy)  # m/s over the last time step; none yet

        radius = cfg.uav_init_radius_m * np.sqrt(rng.uniform(size=cfg.n_uavs))  # uniform on the disk
        angle = rng.uniform(0.0, 2 * np.pi, size=cfg.n_uavs)
        altitude = rng.uniform(*cfg.uav_init_altitude_m, size=cfg.n_uavs)
        if cfg.flight_dims == 2:
            altitude[:] = cfg.fixed_altitude_m
        self._uav_xyz = np.column_stack(
            [self._ccc[0] + radius * np.cos(angle), self._ccc[1] + radius * np.sin(angle), altitude]
        )
        # Before its first decision a UAV sends at the first (full) level with the middle split.
        self._level = np.full(cfg.n_uavs, cfg.power_levels[0])
        self._ratio = np.full(cfg.n_uavs, cfg.split_ratios[len(cfg.split_ratios) // 2])
        self._step_index, self._turn = 0, 0
        self._throughput_bit = 0.0
        self._recluster()
        self._new_time_step_channel()
        self._start_turn()
        return self._observation(), {"t": 0.0, "uav": 0, "cluster_sizes": self._sizes.copy()}

    def step(self, action: int) -> tuple[dict, float, bool, bool, dict]:
        cfg = self.cfg
        a = int(action)
        if not 0 <= a < self.table.n_actions:
            raise ValueError(f"action={action!r} is invalid: expected an int in [0, {self.table.n_actions})")
        u, turn = self._turn, self._require_reset("step")
        potential = self._potential() if cfg.reward_shaping != "none" else 0.0  # Φ(s), before the move
        agent_potential = None
        if cfg.agent_potential == "own_mean_rate":  # Φ_u(s), before the move
            links = self.sim.links(mean_channel=True)
            agent_potential = own_mean_rate_potential(cfg, links, u, cfg.shaping_scale)
        row = int(turn.row_of[a])
        valid = row >= 0
        uav_gain = self._moved_gain[u]  # [7, K] g_{u,·} at each move's position, fixed within the time step
        if valid:
            # Score every valid action from the state before the move (the λ rule, MODEL.md §8). The executed
            # action is one of them, so its rates are a row of the same batch.
            candidates = self._candidate_rates()
            rates = candidates[row]
        else:  # an invalid index keeps the previous gear (MODEL.md §6)
            candidates = None
            rates = self._acting_uav_rates(
                u, uav_gain[self.table.move[a : a + 1]], self._level[u : u + 1], self._ratio[u : u + 1]
            )[0]
        mean_candidates = self._mean_candidate_rates() if cfg.reward_channel == "mean" and valid else None
        self._move_uav(u, int(self.table.move[a]), a if valid else None)
        penalty = 1 if not valid else qos_penalty_exponent(rates, cfg.qos_rate_bps, candidates)
        sum_rate = float(rates.sum())
        reward_rates, reward_penalty = rates, penalty
        if cfg.reward_channel == "mean":  # the same rule on |H|² = 1, after the move (MODEL.md §8)
            reward_rates = rates_bps(cfg, self.sim.links(mean_channel=True))
            if valid:
                reward_penalty = qos_penalty_exponent(reward_rates, cfg.qos_rate_bps, mean_candidates)
        r = reward(float(reward_rates.sum()), reward_penalty, cfg.reward_scale)

        info = {
            "uav": u,
            "t": self._step_index * cfg.step_s,
            "sum_rate_kbps": sum_rate / 1e3,
            "user_rates_kbps": rates / 1e3,
            "min_rate_kbps": float(rates.min()) / 1e3,
            "qos_penalty": penalty,
            "invalid_action": not valid,
            "cluster_sizes": self._sizes.copy(),
            "altitude_m": float(self._uav_xyz[u, 2]),
            "delivered_mb": 0.0,
        }
        if agent_potential is not None:
            info["agent_potential"] = agent_potential
        if cfg.agent_rewards:  # r split by serving UAV: the same λ, so the parts sum to r
            own_rates = np.bincount(self._serving, weights=reward_rates, minlength=cfg.n_uavs)
            info["agent_rewards"] = cfg.reward_scale * (own_rates / 1e3) / 2.0**reward_penalty
        terminated = False
        if u == cfg.n_uavs - 1:  # book R(t), then advance the world by Δt (MODEL.md §2)
            delivered = sum_rate * cfg.step_s
            self._throughput_bit += delivered
            info["delivered_mb"] = delivered / 1e6
            terminated = self._advance_time()
        else:
            self._turn = u + 1
        info["throughput_mb"] = self._throughput_bit / 1e6
        self._start_turn()
        if cfg.reward_shaping != "none":
            next_potential = 0.0 if terminated else self._potential()
            info["shaping"] = cfg.shaping_gamma * next_potential - potential
            r += info["shaping"]
        return self._observation(), r, terminated, False, info

    def action_masks(self) -> np.ndarray:
        """Mask of the acting UAV's actions (sb3-contrib protocol), shape (A,), bool, read-only.

        :raises gymnasium.error.ResetNeeded: before the first ``reset()`` (no UAV is acting yet).
        """
        self._require_reset("action_masks")
        return self._exposed_mask()

    @property
    def episode_length(self) -> int:
        """Env steps (turns) in every episode: T/Δt time steps × U UAVs (MODEL.md §2)."""
        return self.cfg.n_steps * self.cfg.n_uavs

    def render(self) -> np.ndarray | None:
        if self.render_mode != "rgb_array":
            return None
        from envs.uav_noma.render import render_frame  # matplotlib only when rendering

        cfg = self.cfg
        return render_frame(
            self._street_map,
            self._user_xy,
            self._uav_xyz,
            self._serving,
            self._destinations_xy,
            self._step_index * cfg.step_s,
            cfg.area_size_m,
            cfg.max_altitude_m,
            title=f"{cfg.access.upper()}  U={cfg.n_uavs} K={cfg.n_users}",
        )

    # ------------------------------------------------------------------ any UAV's view (MODEL.md §10.7)
    def observation_of(self, u: int) -> dict[str, np.ndarray]:
        """UAV u's observation of the current state (mask included), as ``step`` would return it were
        it u's turn now; changes no state. Used by the PettingZoo envs (``envs.uav_noma.multiagent``).
        """
        self._require_reset("observation_of")
        if not 0 <= u < self.cfg.n_uavs:
            raise ValueError(f"u={u!r} is invalid: expected an int in [0, {self.cfg.n_uavs})")
        saved = self._turn, self._turn_actions, self._turn_candidates
        try:
            self._turn = u
            self._start_turn()  # u's valid actions in the current state
            return self._observation()
        finally:
            self._turn, self._turn_actions, self._turn_candidates = saved

    # ------------------------------------------------------------------ internals
    def _map_rng(self, seed: int | None) -> np.random.Generator:
        """Generator of the street map: ``scenario_seed`` or ``map_seed`` (the same map for the same
        value), else derived from the first reset's seed.

        Kept apart from ``self.np_random`` so that ``reset(seed=s)`` gives the same episode on the
        first and on every later call (the map is drawn only on the first).
        """
        fixed = self.cfg.map_seed if self.cfg.scenario_seed is None else self.cfg.scenario_seed
        if fixed is not None:
            return np.random.default_rng(fixed)
        if seed is not None:
            return np.random.default_rng([seed, _MAP_STREAM])  # an independent stream of the same seed
        return np.random.default_rng(int(self.np_random.integers(_SEED_SPAN)))

    def _advance_time(self) -> bool:
        """Users move, fading is redrawn, re-clustering at every T_r; returns ``terminated``."""
        cfg = self.cfg
        self._step_index += 1
        self._turn = 0
        t = self._step_index * cfg.step_s
        previous, self._user_xy = self._user_xy, self._user_track[self._step_index]  # positions_at(routes, t)
        self._user_velocity = (self._user_xy - previous) / cfg.step_s
        if self._step_index >= cfg.n_steps:
            return True
        interval = cfg.recluster_interval_s
        if interval is not None and abs(t / interval - round(t / interval)) < 1e-9:  # t = T_r, 2·T_r, ...
            self._recluster()
        self._new_time_step_channel()
        return False

    def _recluster(self) -> None:
        cfg = self.cfg
        result = cluster_users(
            self._user_xy,
            self._uav_xyz[:, :2],
            cfg.capacity,
            cfg.cluster_uav_weight,
            int(self.np_random.integers(_SEED_SPAN)),
        )
        self._serving = np.asarray(result.serving)
        self._sizes = np.bincount(self._serving, minlength=cfg.n_uavs)
        self._clusters = cluster_tables(self._serving, cfg.n_uavs)
        self._own_link = self._serving * cfg.n_users + np.arange(cfg.n_users)  # flat index of g_{u(k),k}
        self._is_member = self._serving == np.arange(cfg.n_uavs)[:, None]  # [U, K] user k served by UAV u

    def _new_time_step_channel(self) -> None:
        """Block fading: one |H|² draw per link per time step, shared by state, order and rate (§4).

        A UAV moves only on its own turn, so its 7 reachable positions are known now: their links are
        computed here in one batched call, for the candidate scoring and the executed move alike.
        """
        cfg = self.cfg
        shape = (cfg.n_uavs, cfg.n_users)
        self._fading = draw_fading(self.np_random, shape) if cfg.fading else np.ones(shape)
        # [U, 7, ·]: each UAV after each move (the UAV positions broadcast against the 7 moves)
        xyz = self._uav_xyz[:, None, :]
        self._moved_xyz = apply_move(xyz, _ALL_MOVES, cfg.uav_step_m, self._lower_m, self._upper_m)
        self._moved_mean_gain = mean_channel_gain(
            self._moved_xyz, self._user_xy, cfg.carrier_frequency_hz, cfg.channel
        )
        self._moved_gain = self._fading[:, None, :] * self._moved_mean_gain
        # [U, K, 7] the same gains users first, the layout the candidate scoring reads (noma.py)
        self._moved_gain_users_first = np.ascontiguousarray(self._moved_gain.transpose(0, 2, 1))
        self._mean_gain = self._moved_mean_gain[:, HOVER].copy()  # hover = where the UAVs are now
        self._gain = self._moved_gain[:, HOVER].copy()
        # The CSI features of the observation (serving-link SNR) per move, so a move just picks its row.
        snr = snr_db_of_gain(self._moved_gain, self._max_power_w, self._noise_w)
        self._moved_csi = csi_of_snr(snr, cfg.csi_range_db)  # [U, 7, K], meaningful where u serves k
        self._csi = self._moved_csi[:, HOVER].take(self._own_link)  # [K]

    def _move_uav(self, u: int, move: int, action: int | None) -> None:
        """UAV u takes ``move`` (and the gear of ``action`` unless it is ``None``): its row of the links.

        Arrays are replaced, never mutated in place, so views handed out earlier keep the old state.
        """
        xyz = self._uav_xyz.copy()
        xyz[u] = self._moved_xyz[u, move]
        self._uav_xyz = xyz
        mean_gain = self._mean_gain.copy()
        mean_gain[u] = self._moved_mean_gain[u, move]
        self._mean_gain = mean_gain
        gain = self._gain.copy()
        gain[u] = self._moved_gain[u, move]
        self._gain = gain
        self._csi = np.where(self._is_member[u], self._moved_csi[u, move], self._csi)
        if action is not None and self._sizes[u] > 0:  # an empty cluster keeps its (unused) gear
            self._level = self._level.copy()
            self._ratio = self._ratio.copy()
            self._level[u], self._ratio[u] = self.table.level_fraction[action], self.table.split_ratio[action]

    def _acting_uav_rates(
        self, u: int, uav_gain: np.ndarray, level_fraction: np.ndarray, split_ratio: np.ndarray
    ) -> np.ndarray:
        """Rates (n, K) if UAV u had links ``uav_gain`` (n, K) and these gears, the rest as now."""
        cfg = self.cfg
        return acting_uav_rates_bps(
            cfg.access,
            self._gain,
            self._serving,
            self._level,
            self._ratio,
            u,
            uav_gain,
            level_fraction,
            split_ratio,
            self._max_power_w,
            self._noise_w,
            cfg.bandwidth_hz,
        )

    def _candidate_rates(self) -> np.ndarray:
        """User rates (n_valid, K) of the acting UAV's valid actions from this turn's state, once per turn.

        Through :func:`acting_uav_rates_of` (no checks: every input is the env's own), the same floats
        as :meth:`_acting_uav_rates`.
        """
        if self._turn_candidates is None:
            cfg, u, turn = self.cfg, self._turn, self._turn_actions
            self._turn_candidates = acting_uav_rates_of(
                cfg.access,
                self._clusters,
                self._gain,
                self._level,
                self._ratio,
                u,
                self._moved_gain_users_first[u][:, turn.move],  # [K, n] g_{u,·} at each action's move
                turn.power_w,
                turn.split_ratio,
                self._max_power_w,
                self._noise_w,
                cfg.bandwidth_hz,
            ).T
        return self._turn_candidates

    def _potential(self) -> float:
        """Φ of this turn's state for ``reward_shaping`` (``envs.uav_noma.reward``'s potentials)."""
        cfg = self.cfg
        if cfg.reward_shaping == "mean_rate":
            return mean_rate_potential(cfg, self.sim.links(mean_channel=True), cfg.shaping_scale)
        if not self._turn_actions.move.size:  # no valid action (possible with out-of-box masking)
            return 0.0
        return action_mean_potential(self._candidate_rates(), cfg.qos_rate_bps, cfg.reward_scale)

    def _mean_candidate_rates(self) -> np.ndarray:
        """User rates (n_valid, K) of the acting UAV's valid actions on the mean channel (greedy's scores)."""
        sim = self.sim
        return candidate_rates_bps(
            self.cfg,
            self.table,
            sim.links(mean_channel=True),
            self._turn,
            sim.valid_actions(),
            self._lower_m,
            self._upper_m,
        )

    def _start_turn(self) -> None:
        """Decode the acting UAV's valid actions once: its block, minus disallowed moves."""
        cfg, u = self.cfg, self._turn
        self._turn_candidates: np.ndarray | None = None
        n = self._sizes[u]
        if self._mask_is_block:
            self._turn_actions = self._block_actions[n]
            return
        moves_ok = allowed_moves(
            self._uav_xyz[u], cfg.uav_step_m, self._lower_m, self._upper_m, cfg.flight_dims
        )
        if not cfg.mask_out_of_box:  # 2D only: out-of-box xy moves still become hover
            moves_ok = moves_ok | _horizontal_moves()
        self._turn_actions = _TurnActions.of(
            self.table, self.table.block_masks[n] & moves_ok[self.table.move], self._max_power_w, n
        )

    def _require_reset(self, method: str) -> _TurnActions:
        """The acting UAV's decoded actions; ``ResetNeeded`` (not an AttributeError) before ``reset()``."""
        if self._turn_actions is None:
            raise gym.error.ResetNeeded(
                f"UAVNomaEnv.{method}() was called before reset(): call reset() first"
            )
        return self._turn_actions

    def _true_mask(self) -> np.ndarray:
        """The acting UAV's block, minus disallowed moves (out-of-box option, 2D); read-only."""
        return self._turn_actions.mask

    def _exposed_mask(self) -> np.ndarray:
        if self.cfg.action_masking:
            return self._true_mask()
        return np.ones(self.table.n_actions, dtype=bool)

    def _observation(self) -> dict[str, np.ndarray]:
        cfg, u = self.cfg, self._turn
        state = state_of_csi(u, self._uav_xyz, self._csi, self._serving, self._lower_m, self._span_m)
        extras = []
        if cfg.observe_cluster_size:
            extras.append(self._size_one_hot[self._sizes[u]])
        if cfg.observe_time_to_go:
            extras.append(np.array([1.0 - self._step_index / cfg.n_steps], dtype=np.float32))
        if cfg.observe_user_offsets:
            extras.append(
                user_offsets(
                    u,
                    self._uav_xyz,
                    self._user_xy,
                    self._csi,
                    self._serving,
                    cfg.capacity,
                    cfg.area_size_m,
                    cfg.user_offset_scale_m,
                )
            )
        if extras:
            state = np.concatenate([state, *extras])
        mask = self._turn_actions.mask_int8.copy() if cfg.action_masking else self._all_ones_int8.copy()
        obs = {"obs": state, "action_mask": mask}
        if cfg.observe_agent_index:
            obs["agent"] = np.int64(u)
        if cfg.observe_user_set:
            velocity = None
            if cfg.observe_user_velocity:
                velocity = self._user_velocity / max(cfg.max_user_speed_mps, 1e-9)  # V_max = 0: all zero
            obs["users"] = own_user_rows(
                u,
                self._uav_xyz,
                self._user_xy,
                self._csi,
                self._serving,
                cfg.capacity,
                cfg.user_offset_scale_m,
                velocity,
            )
        return obs


def _user_rows_space(cfg: ScenarioConfig, z_hi: float) -> spaces.Box:
    """Bounds of :func:`own_user_rows`: xy within ±area, dz within [−h_max, 0], CSI and valid in [0, 1]."""
    reach, depth = cfg.area_size_m / cfg.user_offset_scale_m, z_hi / cfg.user_offset_scale_m
    low, high = [-reach, -reach, -depth, 0.0, 0.0], [reach, reach, 0.0, 1.0, 1.0]
    if cfg.observe_user_velocity:  # velocity / V_max: a user never exceeds V_max
        low, high = [*low, -1.0, -1.0], [*high, 1.0, 1.0]
    return spaces.Box(
        np.tile(np.array(low, np.float32), (cfg.capacity, 1)),
        np.tile(np.array(high, np.float32), (cfg.capacity, 1)),
        dtype=np.float32,
    )


def _horizontal_moves() -> np.ndarray:
    """Moves +x, −x, +y, −y and hover (MODEL.md §2 order)."""
    return np.array([True, True, True, True, False, False, True])

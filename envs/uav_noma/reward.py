"""Reward (paper eq. 26, MODEL.md §8) and the vectorized scoring of one UAV's candidate actions.

The QoS rule needs to know whether *some* valid action of the acting UAV would have met QoS for every
user, and the greedy reference picks the best candidate: both score all candidates in one batched call.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from envs.uav_noma.actions import MOVES, ActionTable, apply_move
from envs.uav_noma.channel import mean_channel_gain
from envs.uav_noma.config import ScenarioConfig
from envs.uav_noma.noma import acting_uav_rates_bps, user_rates_bps


@dataclass(frozen=True)
class LinkState:
    """What a rate evaluation needs, frozen at one instant. Arrays are not copied.

    :param uav_xyz_m: (U, 3) m. :param user_xy_m: (K, 2) m. :param fading: |H|², (U, K).
    :param gain: g = |H|²·10^(−L/10), (U, K). :param serving: (K,) UAV index per user.
    :param level_fraction: (U,) total power of each UAV as a fraction of P_max.
    :param split_ratio: (U,) geometric split ratio ρ of each UAV.
    """

    uav_xyz_m: np.ndarray
    user_xy_m: np.ndarray
    fading: np.ndarray
    gain: np.ndarray
    serving: np.ndarray
    level_fraction: np.ndarray
    split_ratio: np.ndarray


def rates_bps(cfg: ScenarioConfig, links: LinkState) -> np.ndarray:
    """User rates R_k (bit/s), shape (K,), for the current positions and power gears (MODEL.md §5)."""
    return user_rates_bps(
        cfg.access,
        links.gain,
        links.serving,
        links.level_fraction,
        links.split_ratio,
        cfg.max_tx_power_w,
        cfg.noise_power_w,
        cfg.bandwidth_hz,
    )


def candidate_rates_bps(
    cfg: ScenarioConfig,
    table: ActionTable,
    links: LinkState,
    acting_uav: int,
    actions: np.ndarray,
    lower_m: np.ndarray,
    upper_m: np.ndarray,
) -> np.ndarray:
    """User rates (bit/s) if UAV ``acting_uav`` had taken each of ``actions`` from ``links``' state.

    Only 7 distinct positions exist, so the channel is evaluated once per move and indexed per action;
    only the acting UAV's links and gear differ, so the rates come from :func:`acting_uav_rates_bps`.

    :param actions: action indices, shape (n,), all from the UAV's current block.
    :return: shape (n, K).
    """
    u = acting_uav
    moved = apply_move(links.uav_xyz_m[u], np.arange(len(MOVES)), cfg.uav_step_m, lower_m, upper_m)  # [7, 3]
    move_gain = links.fading[u] * mean_channel_gain(
        moved, links.user_xy_m, cfg.carrier_frequency_hz, cfg.channel
    )  # [7, K]
    return acting_uav_rates_bps(
        cfg.access,
        links.gain,
        links.serving,
        links.level_fraction,
        links.split_ratio,
        u,
        move_gain[table.move[actions]],  # [n, K]
        table.level_fraction[actions],
        table.split_ratio[actions],
        cfg.max_tx_power_w,
        cfg.noise_power_w,
        cfg.bandwidth_hz,
    )


def qos_penalty_exponent(rates: np.ndarray, qos_rate_bps: float, candidate_rates: np.ndarray | None) -> int:
    """λ of eq. 26: 1 if a user is below R_QoS and some candidate meets QoS for all users, else 0.

    :param rates: achieved rates (K,), bit/s.
    :param candidate_rates: rates (n, K) of the UAV's valid candidates; ``None`` means "not evaluated".
    """
    if candidate_rates is None or rates.min(initial=np.inf) >= qos_rate_bps:
        return 0
    # "some candidate has every user at QoS" = the best candidate's worst user is at QoS
    return int(candidate_rates.min(axis=1, initial=np.inf).max(initial=-np.inf) >= qos_rate_bps)


def reward(sum_rate_bps: float, penalty_exponent: int, reward_scale: float) -> float:
    """r = reward_scale · R(t)[kb/s] / 2^λ (eq. 26)."""
    return reward_scale * (sum_rate_bps / 1e3) / (2.0**penalty_exponent)


def candidate_rewards(candidate_rates: np.ndarray, qos_rate_bps: float, reward_scale: float) -> np.ndarray:
    """The reward of eq. 26 each candidate would earn, shape (n,), from their rates (n, K) in bit/s.

    λ per candidate as :func:`qos_penalty_exponent`: 1 where a user is below R_QoS while some candidate
    meets QoS for every user.
    """
    meets = candidate_rates.min(axis=1, initial=np.inf) >= qos_rate_bps  # [n]
    penalty = (~meets) & meets.any()
    return reward_scale * (candidate_rates.sum(axis=1) / 1e3) / 2.0**penalty


def mean_rate_potential(cfg: ScenarioConfig, mean_links: LinkState, scale: float) -> float:
    """Φ(s) = scale · reward_scale · R̄(s)[kb/s]: the mean-channel sum rate of the current geometry and gears.

    Beyond the paper. With scale = 1/(1 − γ) it is the return of keeping today's mean rate forever, so
    r + γ·Φ(s') − Φ(s) credits a move at once with the (discounted, lasting) change of the mean-channel
    sum rate it causes, and fading does not enter Φ.
    """
    return scale * cfg.reward_scale * float(rates_bps(cfg, mean_links).sum()) / 1e3


def own_mean_rate_potential(cfg: ScenarioConfig, mean_links: LinkState, uav: int, scale: float) -> float:
    """Φ_u(s) = scale · reward_scale · Σ_{k∈C_u} R̄_k(s)[kb/s]: UAV u's own users' mean-channel rate.

    Beyond the paper (MODEL.md §8, §14). A per-agent potential for a learner that links each UAV's own
    turns: between two of u's turns the system potential also moves with the other UAVs' moves, which
    u's action did not cause; u's own users' rate moves mostly with u's own move.
    """
    own = mean_links.serving == uav
    return scale * cfg.reward_scale * float(rates_bps(cfg, mean_links)[own].sum()) / 1e3


def action_mean_potential(candidate_rates: np.ndarray, qos_rate_bps: float, reward_scale: float) -> float:
    """Φ(s): the mean reward over the acting UAV's valid actions in turn state s (beyond the paper).

    As a potential, r' = r + γ·Φ(s') − Φ(s) (Ng, Harada & Russell 1999) keeps every optimal policy
    and, at γ = 0, is the reward minus the mean over the UAV's own alternatives: the level of R(t)
    that no action of this UAV changes (the other UAVs' users, this second's fading) cancels.
    """
    return float(candidate_rewards(candidate_rates, qos_rate_bps, reward_scale).mean())

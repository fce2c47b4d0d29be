"""Where the greedy reference's throughput comes from: moving, or choosing power gears?

The greedy reference (MODEL.md §10) scores every valid action one step ahead on the mean channel. This
diagnostic restricts it to (a) hovering with the best gear, (b) the best move with a fixed middle gear,
and compares both with the full greedy on the fixed evaluation episodes (MODEL.md §12). It measures how
much of a policy's throughput needs the UAV to follow its users, which the abstracted state of eq. 22
(own position, other UAVs, sorted CSI) does not locate.

A second diagnostic, :func:`reward_signal_to_noise`, measures how well one turn's reward tells the moves
apart: the spread of the mean-channel reward over the 7 moves (best gear each) against the spread that
Rayleigh fading alone gives the reward of one fixed action.

A third, :func:`q_ranking`, asks whether a trained Q-network ranks a turn's actions as their true
one-step rewards do; on the mean channel (``fading=False``) those rewards are exact, and for a run
trained with γ = 0 its Q-values should equal them.

A fourth, :func:`regression_ceiling` (SDQN+, MODEL.md §14), bounds the one-step problem from above:
SDQN+'s network regressed on the exact centred one-step reward of EVERY valid action of every visited
turn (full information, no exploration or bootstrapping), then played greedily on the validation
episodes, alone and with either its move or its gear replaced by the greedy reference's.

Run: ``python -m experiments.ablation [--docs docs] [--q-run results/D1/sdqn_bandit/seed0]`` →
``<docs>/figures/greedy_ablation.csv``, ``reward_snr.csv`` and (when the run exists) ``q_ranking.csv``;
``python -m experiments.ablation --regression-ceiling`` → ``regression_ceiling.csv`` only;
``--encoder set`` (a set encoder of the own users beside the flat state) and ``--regression-episodes N``
write ``regression_ceiling_<encoder>_<N>.csv`` instead.

A fifth, :func:`move_gear_decomposition`, asks the same of a TRAINED run: ``python -m experiments.ablation
--decompose results/F7/sdqn_plus/seed0 ...`` → ``move_gear_decomposition.csv`` (validation episodes).
A sixth, :func:`move_ranking`, looks at the moves alone: ``--move-ranking RUN ...`` → ``move_ranking.csv``.
"""

from __future__ import annotations

import argparse
import dataclasses
import types
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from envs.uav_noma.actions import HOVER, MOVES
from envs.uav_noma.channel import draw_fading
from envs.uav_noma.config import PAPER_USER_START_RADIUS_M
from envs.uav_noma.policies import GreedyPolicy
from envs.uav_noma.reward import candidate_rates_bps, candidate_rewards
from experiments import stats
from experiments.evaluation import EVAL_SEEDS, evaluate, load_model
from experiments.launch import zoo_env_kwargs
from experiments.metrics import RECLUSTER_S
from experiments.registry import GENERALIZATION_REGIME_ENV, SDQN_BANDIT
from experiments.results import played_env_kwargs, read_spec, write_csv

DIAGNOSTIC_ENV = dict(GENERALIZATION_REGIME_ENV)
"""The env of the diagnostics here: the generalization regime's (the default start, the paper's pairs), the
one their tables in docs/ were measured on."""
CCC_START_M = 0.0
"""``user_start_radius_m`` with every user on the CCC: the start :func:`start_effect` compares with the
paper's (the default until 2026-12-22, MODEL.md §3.3)."""

SDQN_PLUS_BLOCKS = [[7, 1], [7, 3], [7, 9], [7, 9], [7, 9]]
"""Moves × gears per cluster-size block (zoo_configs/sdqn_plus.yml's ``action_blocks``)."""


def turn_rates_bps(sim: Any, actions: np.ndarray, links: Any = None) -> np.ndarray:
    """User rates (n, K), bit/s, had the acting UAV taken each of ``actions``; default: the mean channel."""
    links = sim.links(mean_channel=True) if links is None else links
    return candidate_rates_bps(sim.cfg, sim.table, links, sim.acting_uav, actions, sim.lower_m, sim.upper_m)


class RestrictedGreedy(GreedyPolicy):
    """The greedy reference over a subset of the valid actions.

    :param moves: ``"all"`` or ``"hover"`` (only the hover move).
    :param gears: ``"all"`` or ``"middle"`` (only the cluster size's middle gear).
    """

    def __init__(self, env: Any, seed: int | None = None, moves: str = "all", gears: str = "all") -> None:
        super().__init__(env, seed)
        self.moves, self.gears = moves, gears

    def _act(self, sim: Any) -> int:
        cfg, table, u = sim.cfg, sim.table, sim.acting_uav
        valid = sim.valid_actions()
        keep = np.ones(valid.size, dtype=bool)
        if self.moves == "hover":
            keep &= table.move[valid] == HOVER
        n = int(sim.cluster_sizes[u])
        if self.gears == "middle" and table.n_gears[n] > 0:
            keep &= table.gear[valid] == table.n_gears[n] // 2
        valid = valid[keep] if keep.any() else valid
        rates = turn_rates_bps(sim, valid)
        meets = np.all(rates >= cfg.qos_rate_bps, axis=1)
        score = rates.sum(axis=1) / 2.0 ** ((~meets) & meets.any())
        return int(valid[np.argmax(score)])


VARIANTS = {
    "greedy (moves and gears)": {"moves": "all", "gears": "all"},
    "hover, best gear": {"moves": "hover", "gears": "all"},
    "best move, middle gear": {"moves": "all", "gears": "middle"},
    "hover, middle gear": {"moves": "hover", "gears": "middle"},
}


def run(n_episodes: int = len(EVAL_SEEDS)) -> list[dict[str, Any]]:
    """Evaluate every variant on the first ``n_episodes`` evaluation seeds; one row per variant."""
    rows = []
    for label, restriction in VARIANTS.items():

        def build(envs: list, r: dict = restriction) -> RestrictedGreedy:
            return RestrictedGreedy(types.SimpleNamespace(envs=envs), 0, **r)

        est = stats.mean_ci(evaluate(build, DIAGNOSTIC_ENV, n_episodes=n_episodes).throughput_mb)
        rows.append({"policy": label, "mean_mb": est.value, "ci_low_mb": est.low, "ci_high_mb": est.high})
    return rows


def reward_signal_to_noise(
    n_episodes: int = 4, every: int = 7, n_draws: int = 100, seed: int = 0
) -> list[dict[str, float]]:
    """Move signal vs fading noise of one turn's reward, along greedy trajectories (evaluation seeds).

    At every ``every``-th turn of a UAV that serves users: *signal* = best − median over the 7 moves of
    the mean-channel sum rate (best gear per move); *noise* = std of the sum rate of the greedy action
    over ``n_draws`` fresh fading draws of every link (what redrawing fading each second does to it).

    :return: one row per sampled turn: ``signal_bps``, ``noise_bps``, ``ratio``.
    """
    env = gym.make("UAVNoma-v0", **DIAGNOSTIC_ENV)
    sim, rng, rows = env.unwrapped.sim, np.random.default_rng(seed), []
    table = sim.table
    for episode_seed in EVAL_SEEDS[:n_episodes]:
        obs, _ = env.reset(seed=episode_seed)
        policy, done, turn = GreedyPolicy(env, seed), False, 0
        while not done:
            u = sim.acting_uav
            if turn % every == 0 and sim.cluster_sizes[u] > 0:
                valid, mean = sim.valid_actions(), sim.links(mean_channel=True)
                rates = turn_rates_bps(sim, valid, mean).sum(axis=1)
                moves = table.move[valid]
                best_per_move = np.array([rates[moves == m].max() for m in np.unique(moves)])
                chosen = valid[[np.argmax(rates)]]
                noisy = []
                for _ in range(n_draws):
                    fading = draw_fading(rng, mean.gain.shape)
                    links = dataclasses.replace(mean, fading=fading, gain=fading * mean.gain)
                    noisy.append(turn_rates_bps(sim, chosen, links).sum())
                signal, noise = best_per_move.max() - np.median(best_per_move), float(np.std(noisy))
                rows.append({"signal_bps": signal, "noise_bps": noise, "ratio": signal / noise})
            action, _ = policy.predict(obs)
            obs, _, terminated, truncated, _ = env.step(int(action))
            done, turn = terminated or truncated, turn + 1
    return rows


def true_rewards(sim: Any, valid: np.ndarray) -> np.ndarray:
    """The reward eq. 26 gives each valid action of the acting UAV now, on the mean channel, shape (n,)."""
    cfg = sim.cfg
    return candidate_rewards(turn_rates_bps(sim, valid), cfg.qos_rate_bps, cfg.reward_scale)


def q_ranking(
    model: Any, env_kwargs: dict[str, Any], n_episodes: int = 2, every: int = 5
) -> list[dict[str, float]]:
    """A Q-network's values of a turn's valid actions against their true one-step rewards.

    Plays the model's greedy policy on the first evaluation episodes; at every ``every``-th turn of a UAV
    with users: Spearman ρ between Q and the true reward over the valid actions, the regret of the chosen
    action as a fraction of the best − median reward gap, the RMS error of Q against the reward (the
    target of a γ = 0 learner), the same with both centred on their mean over the actions (the error in
    the differences between actions, which is what ranking needs) and the std of the reward over the
    actions (the differences it must resolve).
    """
    import torch
    from scipy.stats import spearmanr

    env = gym.make("UAVNoma-v0", **env_kwargs)
    sim, rows = env.unwrapped.sim, []
    for episode_seed in EVAL_SEEDS[:n_episodes]:
        obs, _ = env.reset(seed=episode_seed)
        done, turn = False, 0
        while not done:
            if turn % every == 0 and sim.cluster_sizes[sim.acting_uav] > 0:
                valid = sim.valid_actions()
                target = true_rewards(sim, valid)
                with torch.no_grad():
                    q = model.q_net(model.policy.obs_to_tensor(obs)[0])[0].numpy()[valid]
                gap = target.max() - np.median(target)
                rows.append(
                    {
                        "spearman": float(spearmanr(q, target).statistic),
                        "regret_of_gap": float((target.max() - target[np.argmax(q)]) / gap)
                        if gap > 0
                        else 0.0,
                        "q_rmse": float(np.sqrt(np.mean((q - target) ** 2))),
                        "q_centred_rmse": float(np.std((q - q.mean()) - (target - target.mean()))),
                        "reward_std": float(target.std()),
                    }
                )
            action, _ = model.predict(obs, deterministic=True)
            obs, _, terminated, truncated, _ = env.step(int(action))
            done, turn = terminated or truncated, turn + 1
    return rows


REGRESSION_ENV = {
    **DIAGNOSTIC_ENV,
    "fading": False,
    "observe_user_offsets": True,
    "user_offset_scale_m": 50.0,
    "observe_cluster_size": True,
    "observe_time_to_go": True,
}
"""L0's env (mean channel) with SDQN+'s state (zoo_configs/sdqn_plus.yml)."""


def _regression_data(n_episodes: int, seed: int) -> tuple[dict[str, np.ndarray], np.ndarray, np.ndarray]:
    """(obs keys "obs" and "users", mask, centred one-step reward of every action) of greedy/random turns.

    Training episodes ``0..n_episodes-1``; at each turn the greedy or (half the time) a random valid
    action is taken, so the data cover states off greedy's path too. The "users" rows (MODEL.md §7.3)
    are a separate key: the flat state, and so the MLP's data, are the same with or without them.
    """
    env = gym.make("UAVNoma-v0", **REGRESSION_ENV, observe_user_set=True)
    sim, rng = env.unwrapped.sim, np.random.default_rng(seed)
    greedy = GreedyPolicy(env)
    observations, users, masks, targets = [], [], [], []
    for episode in range(n_episodes):
        obs, _ = env.reset(seed=episode)
        done = False
        while not done:
            valid = sim.valid_actions()
            target = np.zeros(sim.table.n_actions, dtype=np.float32)
            rewards = true_rewards(sim, valid)
            target[valid] = rewards - rewards.mean()
            observations.append(obs["obs"])
            users.append(obs["users"])
            masks.append(obs["action_mask"])
            targets.append(target)
            action = greedy._act(sim) if rng.random() < 0.5 else int(rng.choice(valid))
            obs, _, terminated, truncated, _ = env.step(action)
            done = terminated or truncated
    states = {"obs": np.array(observations), "users": np.array(users)}
    return states, np.array(masks, dtype=np.float32), np.array(targets)


class _Combined:
    """Greedy play of Q-values; ``keep="move"``/``"gear"`` takes that part from the greedy reference.

    :param q_values: batched observation → Q-values, shape (n_envs, A).
    """

    def __init__(self, q_values: Any, envs: list, keep: str | None) -> None:
        self.q_values, self.envs, self.keep = q_values, envs, keep

    def predict(
        self, observation: dict[str, np.ndarray], deterministic: bool = True
    ) -> tuple[np.ndarray, None]:
        q = self.q_values(observation)
        return np.array([self._act(env.unwrapped.sim, q[i]) for i, env in enumerate(self.envs)]), None

    def _act(self, sim: Any, q: np.ndarray) -> int:
        table, valid = sim.table, sim.valid_actions()
        greedy_action = GreedyPolicy(types.SimpleNamespace(envs=[]))._act(sim)
        if self.keep == "move":  # the greedy move, the network's best gear for it
            valid = valid[table.move[valid] == table.move[greedy_action]]
        elif self.keep == "gear":  # the network's move, the greedy reference's best gear for that move
            move = table.move[valid[np.argmax(q[valid])]]
            valid = valid[table.move[valid] == move]
            return int(valid[np.argmax(true_rewards(sim, valid))])
        return int(valid[np.argmax(q[valid])])


ENCODERS = ("mlp", "set")
"""The regression ceiling's inputs: the flat state (SDQN+'s MLP), or it plus a set encoder of the users."""


def _regression_net(encoder: str, x: dict[str, Any], n_actions: int) -> Any:
    """SDQN+'s head on the flat state, or on it plus :class:`sb3_sdqn.policies.SetObsExtractor`'s pooling."""
    import torch
    from gymnasium import spaces

    from sb3_sdqn.heads import BlockQHead
    from sb3_sdqn.policies import SetObsExtractor

    if encoder not in ENCODERS:
        raise ValueError(f"encoder={encoder!r} is invalid: expected one of {list(ENCODERS)}")
    obs_space = spaces.Dict(
        {k: spaces.Box(-np.inf, np.inf, tuple(v.shape[1:]), np.float32) for k, v in x.items()}
    )
    extractor = SetObsExtractor(obs_space, set_key="users") if encoder == "set" else None
    width = extractor.features_dim if extractor is not None else x["obs"].shape[1]
    head = BlockQHead(width, [128, 128], torch.nn.ReLU, n_actions, SDQN_PLUS_BLOCKS, True, True)

    class Net(torch.nn.Module):
        def __init__(self) -> None:
            super().__init__()
            self.extractor, self.head = extractor, head

        def forward(self, batch: dict[str, Any]) -> Any:
            return self.head(batch["obs"] if self.extractor is None else self.extractor(batch))

    return Net()


def regression_ceiling(
    n_episodes: int = 30, iterations: int = 30_000, n_eval: int = 10, seed: int = 0, encoder: str = "mlp"
) -> list[dict[str, Any]]:
    """Fit SDQN+'s network to every action's one-step reward, then play it (module docstring).

    :param encoder: ``"mlp"`` (SDQN+'s network) or ``"set"`` (plus a set encoder of the own users).
    :return: one row per policy: ``policy``, ``mean_mb`` (validation episodes), plus the fit's
        ``rmse`` and the target's ``reward_diff_std`` on the first row.
    """
    import torch

    torch.set_num_threads(1)  # a small network: one thread is fastest, and it shares the cores
    torch.manual_seed(seed)
    states, masks, targets = _regression_data(n_episodes, seed)
    with_rows = {**REGRESSION_ENV, "observe_user_set": True}
    x = {k: torch.as_tensor(v) for k, v in states.items()}
    m, y = torch.as_tensor(masks), torch.as_tensor(targets)
    net = _regression_net(encoder, x, y.shape[1])
    optimizer = torch.optim.Adam(net.parameters(), lr=5e-4)
    generator = torch.Generator().manual_seed(seed)
    for _ in range(iterations):
        rows = torch.randint(len(y), (128,), generator=generator)
        loss = (((net({k: v[rows] for k, v in x.items()}) - y[rows]) ** 2) * m[rows]).sum() / m[rows].sum()
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
    with torch.no_grad():
        rmse = float(((((net(x) - y) ** 2) * m).sum() / m.sum()).sqrt())

    def q_values(observation: dict[str, np.ndarray]) -> np.ndarray:
        with torch.no_grad():
            return net({k: torch.as_tensor(observation[k]) for k in ("obs", "users")}).numpy()

    out = _decomposition(q_values, with_rows, n_eval)  # the rows are a key more: the episodes are the same
    out[0].update(rmse=rmse, reward_diff_std=float(y[m > 0].std()), turns=len(y))
    return out


def _decomposition(q_values: Any, env_kwargs: dict[str, Any], n_eval: int) -> list[dict[str, Any]]:
    """Greedy play of ``q_values`` on the validation episodes, alone, with the greedy reference's move,
    with the greedy reference's best gear for its own move, and the greedy reference itself."""
    from experiments.evaluation import VALIDATION_SEEDS

    out = []
    for label, keep in (
        ("network", None),
        ("greedy move, network gear", "move"),
        ("network move, best gear", "gear"),
    ):
        result = evaluate(
            lambda envs, k=keep: _Combined(q_values, envs, k), env_kwargs, n_eval, seeds=VALIDATION_SEEDS
        )
        out.append({"policy": label, "mean_mb": float(result.throughput_mb.mean())})
    greedy = evaluate("greedy", env_kwargs, n_eval, seeds=VALIDATION_SEEDS)
    out.append({"policy": "greedy", "mean_mb": float(greedy.throughput_mb.mean())})
    return out


def move_gear_decomposition(run: Path, n_eval: int = 10) -> list[dict[str, Any]]:
    """Which head of a trained run loses throughput: its moves or its gears (validation episodes).

    Plays the run's final model (``<run>/logs/*/*/UAVNoma-v0.zip``, on its own env) alone, with the
    greedy reference's move and its own best gear for it, with its own move and the greedy reference's
    best gear for that move, and the greedy reference. A row per policy, the run folder in each.
    """
    import torch

    spec = read_spec(run)
    (final,) = run.glob("logs/*/*/UAVNoma-v0.zip")
    model = load_model(final, spec["algo"])

    def q_values(observation: dict[str, np.ndarray]) -> np.ndarray:
        with torch.no_grad():
            return model.q_net(model.policy.obs_to_tensor(observation)[0]).numpy()

    return [{"run": str(run), **row} for row in _decomposition(q_values, played_env_kwargs(run), n_eval)]


def move_scores(table: Any, valid: np.ndarray, values: np.ndarray) -> np.ndarray:
    """The best of ``values`` (n,) over each move's valid gears, shape (7,); −inf for a move not allowed."""
    best = np.full(len(MOVES), -np.inf)
    np.maximum.at(best, table.move[valid], values)
    return best


def move_ranking(run: Path, n_eval: int = 2) -> dict[str, Any]:
    """Do a trained run's move preferences follow the one-step gain the greedy reference moves by?

    Plays the run's final model on the first ``n_eval`` validation episodes. At every turn of a UAV with
    users whose moves differ: the Q-value of each move (its best gear) against the greedy reference's
    score of that move (its best gear, mean channel, :func:`true_rewards`). Returns one row: how often
    the network's best move is the greedy one, Spearman ρ over the moves, the regret of the network's
    move as a fraction of the best − worst score, the Q spread over the moves and over the gears of the
    chosen move (reward units), the score spread over the moves as a fraction of the best, and the mean
    altitude (m) the network flies at.
    """
    import torch
    from scipy.stats import spearmanr

    from experiments.evaluation import VALIDATION_SEEDS

    spec = read_spec(run)
    (final,) = run.glob("logs/*/*/UAVNoma-v0.zip")
    model = load_model(final, spec["algo"])
    env = gym.make("UAVNoma-v0", **played_env_kwargs(run))
    sim, turns, altitude = env.unwrapped.sim, [], []
    for episode_seed in VALIDATION_SEEDS[:n_eval]:
        obs, _ = env.reset(seed=episode_seed)
        done = False
        while not done:
            valid = sim.valid_actions()
            with torch.no_grad():
                q = model.q_net(model.policy.obs_to_tensor(obs)[0])[0].numpy()
            q_move = move_scores(sim.table, valid, q[valid])
            score = move_scores(sim.table, valid, true_rewards(sim, valid))
            allowed = np.isfinite(q_move)
            spread = np.ptp(score[allowed])
            if sim.cluster_sizes[sim.acting_uav] > 0 and allowed.sum() > 2 and spread > 0:
                chosen = int(np.argmax(q_move))
                gears = valid[sim.table.move[valid] == chosen]
                turns.append(
                    (
                        chosen == int(np.argmax(score)),
                        spearmanr(q_move[allowed], score[allowed]).statistic,
                        (score.max() - score[chosen]) / spread,
                        np.ptp(q_move[allowed]),
                        np.ptp(q[gears]),
                        spread / score.max(),
                    )
                )
            altitude.append(float(sim.uav_xyz_m[sim.acting_uav, 2]))
            action, _ = model.predict(obs, deterministic=True)
            obs, _, terminated, truncated, _ = env.step(int(action))
            done = terminated or truncated
    agree, rho, regret, q_moves, q_gears, score_spread = np.nanmean(np.array(turns, dtype=float), axis=0)
    return {
        "run": str(run),
        "turns": len(turns),
        "greedy_move_agreement": float(agree),
        "spearman_moves": float(rho),
        "regret_of_spread": float(regret),
        "q_spread_moves": float(q_moves),
        "q_spread_gears": float(q_gears),
        "score_spread_of_best": float(score_spread),
        "mean_altitude_m": float(np.mean(altitude)),
    }


START_POLICIES = ("greedy", "circular", "random")


def start_effect(n_episodes: int = len(EVAL_SEEDS)) -> list[dict[str, Any]]:
    """The users' start alone: the scripted references on the generalization regime's evaluation
    episodes with users on the CCC and in the paper's three pairs, episode by episode.

    Why: the default start changed from the CCC to the pairs on 2026-12-22 (MODEL.md §13.2), so runs made
    before and after differ in it; this measures what the start alone does to policies that do not learn.
    The ratio is paired by episode (same map, same seed).
    """
    starts = (CCC_START_M, PAPER_USER_START_RADIUS_M)
    rows = []
    for policy in START_POLICIES:
        played = [evaluate(policy, {**DIAGNOSTIC_ENV, "user_start_radius_m": r}, n_episodes) for r in starts]
        ccc, pairs = (p.throughput_mb for p in played)
        ccc_rate, pairs_rate = (p.sum_rate_kbps[:, : int(RECLUSTER_S)].mean() for p in played)  # Δt = 1 s
        est = stats.statistic_ci((pairs, ccc), stats.ratio_of_means, paired=True)
        rows.append(
            {
                "policy": policy,
                "ccc_mb": float(ccc.mean()),
                "pairs_mb": float(pairs.mean()),
                "change": est.value,
                "ci_low": est.low,
                "ci_high": est.high,
                "episodes_up": int((pairs > ccc).sum()),
                "n_episodes": n_episodes,
                "first_interval_ccc_kbps": float(ccc_rate),
                "first_interval_pairs_kbps": float(pairs_rate),
            }
        )
    return rows


def _write_rows(rows: list[dict[str, Any]], out: Path) -> None:
    """One CSV row per dict, the columns of the first (a missing value is written empty)."""
    out.parent.mkdir(parents=True, exist_ok=True)
    header = list(rows[0])
    write_csv(out, header, [[row.get(k, "") for k in header] for row in rows])
    print(f"wrote {out}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--docs", type=Path, default=Path("docs"))
    parser.add_argument("--episodes", type=int, default=len(EVAL_SEEDS))
    parser.add_argument("--q-run", type=Path, default=Path("results") / SDQN_BANDIT / "seed0")
    parser.add_argument("--snr-episodes", type=int, default=4, help="episodes of the signal-to-noise check")
    parser.add_argument("--regression-ceiling", action="store_true", help="only the SDQN+ regression ceiling")
    parser.add_argument("--encoder", choices=ENCODERS, default="mlp", help="the regression ceiling's network")
    parser.add_argument("--regression-episodes", type=int, default=30, help="the regression ceiling's data")
    parser.add_argument(
        "--decompose",
        type=Path,
        nargs="+",
        help="only the move/gear decomposition of these trained run folders (their logs/ with the model)",
    )
    parser.add_argument(
        "--move-ranking",
        type=Path,
        nargs="+",
        help="only the move ranking (Q per move against greedy's one-step score) of these trained runs",
    )
    parser.add_argument(
        "--start-effect",
        action="store_true",
        help="only the users' start alone: the scripted references on the CCC vs in the paper's pairs",
    )
    args = parser.parse_args()
    if args.start_effect:
        rows = start_effect(args.episodes)
        for row in rows:
            print(
                f"{row['policy']:9s} CCC {row['ccc_mb']:6.2f} Mb, pairs {row['pairs_mb']:6.2f} Mb: "
                f"{100 * row['change']:+.1f} % [{100 * row['ci_low']:+.1f}, {100 * row['ci_high']:+.1f}], "
                f"up on {row['episodes_up']} of {row['n_episodes']} episodes"
            )
        _write_rows(rows, args.docs / "figures" / "start_effect.csv")
        return
    for flag, runs in (("--decompose", args.decompose), ("--move-ranking", args.move_ranking)):
        missing = [str(run) for run in runs or () if not any(run.glob("logs/*/*/UAVNoma-v0.zip"))]
        if missing:
            parser.error(f"{flag}: no trained model (logs/*/*/UAVNoma-v0.zip) in {missing}")
    if args.move_ranking:
        rows = [move_ranking(run) for run in args.move_ranking]
        for row in rows:
            print(", ".join(f"{k} {v:.3f}" if isinstance(v, float) else f"{k} {v}" for k, v in row.items()))
        _write_rows(rows, args.docs / "figures" / "move_ranking.csv")
        return
    if args.decompose:
        rows = [row for run in args.decompose for row in move_gear_decomposition(run)]
        for row in rows:
            print(f"{row['run']:45s} {row['policy']:28s} {row['mean_mb']:7.2f} Mb")
        _write_rows(rows, args.docs / "figures" / "move_gear_decomposition.csv")
        return
    if args.regression_ceiling:
        rows = regression_ceiling(args.regression_episodes, encoder=args.encoder)
        for row in rows:
            print(f"{row['policy']:28s} {row['mean_mb']:7.2f} Mb")
        default = (args.encoder, args.regression_episodes) == ("mlp", 30)
        name = "regression_ceiling" + ("" if default else f"_{args.encoder}_{args.regression_episodes}")
        _write_rows(
            [{k: row.get(k, "") for k in rows[0]} for row in rows], args.docs / "figures" / f"{name}.csv"
        )
        return
    rows = run(args.episodes)
    for row in rows:
        print(
            f"{row['policy']:28s} {row['mean_mb']:7.2f} Mb  [{row['ci_low_mb']:.2f}, {row['ci_high_mb']:.2f}]"
        )
    _write_rows(rows, args.docs / "figures" / "greedy_ablation.csv")
    snr = reward_signal_to_noise(args.snr_episodes)
    print(f"median move signal / fading noise: {np.median([r['ratio'] for r in snr]):.3f} ({len(snr)} turns)")
    _write_rows(snr, args.docs / "figures" / "reward_snr.csv")
    if args.q_run.is_dir():
        from sb3_sdqn.zoo import merge_env_kwargs

        spec = read_spec(args.q_run)
        env_kwargs = merge_env_kwargs(
            zoo_env_kwargs(spec["algo"]), spec["budget"]["env_kwargs"], played_env_kwargs(args.q_run)
        )
        (final,) = args.q_run.glob("logs/*/*/UAVNoma-v0.zip")
        ranks = q_ranking(load_model(final, spec["algo"]), env_kwargs)
        print(f"{args.q_run}: median Spearman ρ(Q, reward) {np.median([r['spearman'] for r in ranks]):.2f}")
        _write_rows(ranks, args.docs / "figures" / "q_ranking.csv")


if __name__ == "__main__":
    main()

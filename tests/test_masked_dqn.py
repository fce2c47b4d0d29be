"""MaskedSharedDQN: masking in exploration, greedy play and the Bellman target (MODEL.md §10)."""

from __future__ import annotations

import json
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest
import torch as th
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from stable_baselines3 import DQN
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.type_aliases import DictReplayBufferSamples
from toy_envs import MASKS, N_ACTIONS, N_STATES, OBS_DIM, ToyMaskedEnv, invalid_count, make_toy_env

from sb3_sdqn import MaskedDQNPolicy, MaskedSharedDQN, ObsKeysExtractor
from sb3_sdqn.masking import masked_argmax, masked_max, sample_valid

TESTS_DIR = Path(__file__).parent
SMALL = dict(net_arch=[16])


def make_vec(n_envs: int = 1, seed: int = 0, **env_kwargs):
    return make_vec_env(lambda: make_toy_env(**env_kwargs), n_envs=n_envs, seed=seed)


def make_model(cls=MaskedSharedDQN, env=None, **kwargs):
    params = dict(
        learning_starts=50,
        batch_size=16,
        train_freq=1,
        target_update_interval=50,
        exploration_fraction=0.5,
        policy_kwargs=SMALL,
        seed=0,
    )
    params.update(kwargs)
    policy = params.pop("policy", "MaskedDQNPolicy")
    return cls(policy, make_vec() if env is None else env, **params)


def set_linear(q_net, bias, weight=None) -> None:
    """Set a ``net_arch=[]`` Q-network (one Linear layer) by hand: q(s) = W s + bias."""
    layer = q_net.q_net[0]
    with th.no_grad():
        layer.weight.copy_(th.zeros_like(layer.weight) if weight is None else th.as_tensor(weight))
        layer.bias.copy_(th.as_tensor(bias, dtype=th.float32))


def samples(next_mask, rewards, dones, actions=None) -> DictReplayBufferSamples:
    """A hand-built batch: obs content is irrelevant (weights are 0), only masks, r, done matter."""
    batch = len(rewards)
    obs = {"obs": th.zeros(batch, OBS_DIM), "action_mask": th.ones(batch, N_ACTIONS, dtype=th.int8)}
    next_obs = {"obs": th.zeros(batch, OBS_DIM), "action_mask": th.as_tensor(next_mask, dtype=th.int8)}
    actions = th.zeros(batch, 1, dtype=th.int64) if actions is None else th.as_tensor(actions).reshape(-1, 1)
    return DictReplayBufferSamples(
        observations=obs,
        actions=actions,
        next_observations=next_obs,
        dones=th.as_tensor(dones, dtype=th.float32).reshape(-1, 1),
        rewards=th.as_tensor(rewards, dtype=th.float32).reshape(-1, 1),
    )


# ---------------------------------------------------------------- masking helpers


def test_masked_argmax_and_max_hand_values():
    q = th.tensor([[1.0, 5.0, 3.0], [2.0, 0.0, 9.0], [4.0, 4.0, 7.0]])
    mask = th.tensor([[1, 0, 1], [0, 1, 0], [0, 0, 0]], dtype=th.int8)
    # row 0: valid {0, 2} -> best 3 at 2; row 1: valid {1} -> 0 at 1; row 2: none -> unmasked argmax 2, max 0
    assert masked_argmax(q, mask).tolist() == [2, 1, 2]
    assert masked_max(q, mask).tolist() == [3.0, 0.0, 0.0]
    assert masked_max(q, mask.bool()).tolist() == [3.0, 0.0, 0.0]
    assert masked_max(q, None).tolist() == [5.0, 9.0, 7.0]
    # the caller's float mask is not modified by the in-place penalty
    float_mask = mask.float()
    masked_max(q, float_mask)
    assert float_mask.tolist() == mask.float().tolist()


@settings(max_examples=60, deadline=None)
@given(
    q=arrays(np.float32, (4, 6), elements=st.floats(-1e6, 1e6, width=32)),
    mask=arrays(np.bool_, (4, 6)),
)
def test_masked_helpers_match_a_reference_loop(q, mask):
    got_max = masked_max(th.as_tensor(q), th.as_tensor(mask)).numpy()
    got_arg = masked_argmax(th.as_tensor(q), th.as_tensor(mask)).numpy()
    for row in range(4):
        valid = [a for a in range(6) if mask[row, a]]
        if valid:
            assert got_max[row] == max(q[row, a] for a in valid)  # exact: no arithmetic at valid entries
            assert mask[row, got_arg[row]] and q[row, got_arg[row]] == got_max[row]
        else:
            assert got_max[row] == 0.0
            assert got_arg[row] == int(np.argmax(q[row]))
    assert np.isfinite(got_max).all()


def test_sample_valid_is_uniform_over_valid_actions():
    rng = np.random.default_rng(0)
    mask = np.tile(np.array([0, 1, 0, 1, 0], dtype=np.int8), (4000, 1))
    draws = sample_valid(rng, mask)
    assert set(np.unique(draws)) == {1, 3}
    assert 0.45 < np.mean(draws == 1) < 0.55  # 4000 draws: sd of the share is 0.008
    # a row with no valid action falls back to all actions
    fallback = sample_valid(rng, np.zeros((3000, 5), dtype=bool))
    assert set(np.unique(fallback)) == set(range(5))
    # a seeded Discrete space works as the generator (SB3 seeds the action space)
    space = ToyMaskedEnv().action_space
    space.seed(1)
    assert sample_valid(space, MASKS[1]).tolist()[0] in (2, 3)


# ---------------------------------------------------------------- no invalid action is ever executed


def test_zero_invalid_actions_in_warmup_exploration_and_greedy_play():
    env = make_vec(terminate=True)
    model = make_model(env=env, learning_starts=100, exploration_initial_eps=1.0, exploration_final_eps=0.2)
    model.learn(400)  # 100 warm-up steps, then ε from 1 to 0.2 with training
    assert model._n_updates == 300
    assert invalid_count(env) == 0

    play = make_vec(seed=1)
    obs = play.reset()
    for deterministic in (True, False):
        model.exploration_rate = 0.0 if deterministic else 1.0
        for _ in range(100):
            action, _ = model.predict(obs, deterministic=deterministic)
            obs, *_ = play.step(action)
    assert invalid_count(play) == 0


def test_plain_dqn_executes_many_invalid_actions():
    """The control: the same env and budget without masks (proves the test above can fail)."""
    env = make_vec(terminate=True)
    model = make_model(
        DQN, env=env, policy="MultiInputPolicy", learning_starts=100, exploration_final_eps=0.2
    )
    model.learn(400)
    # random play alone picks an invalid action about half of the time (3/5 or 2/5 per state)
    assert invalid_count(env) > 100


def test_masks_from_env_action_masks_when_the_obs_has_no_mask_key():
    env = make_vec(mask_in_obs=False)
    with pytest.warns(UserWarning, match="no 'action_mask' key"):
        model = make_model(env=env, learning_starts=60)
    model.learn(150)
    assert invalid_count(env) == 0
    assert model._n_updates == 90


# ---------------------------------------------------------------- masked Bellman target


def target_model(**kwargs) -> MaskedSharedDQN:
    return make_model(gamma=0.5, policy_kwargs=dict(net_arch=[]), **kwargs)


def test_target_maxes_over_next_valid_actions_only():
    model = target_model()
    # Q_target(s', ·) = [10, 2, 10, 10, 10]: only action 1 is valid next, so its 2 counts, not 10
    set_linear(model.q_net_target, [10.0, 2.0, 10.0, 10.0, 10.0])
    only_1 = [0, 1, 0, 0, 0]
    batch = samples([only_1, only_1, [0] * N_ACTIONS], rewards=[1.0, 3.0, -1.0], dones=[0.0, 1.0, 0.0])
    target = model._masked_target(batch).reshape(-1)
    # r + γ (1 − done) Q: 1 + 0.5·1·2 = 2 ; 3 + 0.5·0·2 = 3 ; all invalid: −1 + 0.5·1·0 = −1 (finite)
    assert target.tolist() == [2.0, 3.0, -1.0]
    # the unmasked SB3 target would have used 10: 1 + 0.5·10 = 6
    with th.no_grad():
        assert float(model.q_net_target(batch.next_observations).max(dim=1).values[0]) == 10.0


def test_all_invalid_next_row_never_gives_nan_even_with_huge_values():
    model = target_model()
    set_linear(model.q_net_target, [1e30, -1e30, 1e37, 0.0, 5.0])
    batch = samples([[0] * N_ACTIONS, [0, 0, 0, 0, 1]], rewards=[0.5, 0.5], dones=[1.0, 0.0])
    target = model._masked_target(batch).reshape(-1)
    assert th.isfinite(target).all()
    assert target.tolist() == [0.5, 0.5 + 0.5 * 5.0]


def test_double_q_scores_the_online_masked_argmax_with_the_target_net():
    model = target_model(double_q=True)
    # online prefers invalid 0, 2, 4 (100); among the valid {1, 3} it prefers 3
    set_linear(model.q_net, [100.0, 0.0, 100.0, 1.0, 100.0])
    set_linear(model.q_net_target, [10.0, 7.0, 10.0, 6.0, 10.0])
    batch = samples([[0, 1, 0, 1, 0], [0] * N_ACTIONS], rewards=[1.0, 1.0], dones=[0.0, 0.0])
    # double: 1 + 0.5·Q_target(s', 3) = 1 + 0.5·6 = 4 ; all-invalid row: 1 + 0 = 1
    assert model._masked_target(batch).reshape(-1).tolist() == [4.0, 1.0]
    model.double_q = False  # plain: 1 + 0.5·max(7, 6) = 4.5
    assert model._masked_target(batch).reshape(-1).tolist()[0] == 4.5


def test_huber_and_mse_losses_differ_on_the_same_batch():
    mse, huber = target_model(), target_model(loss="huber")
    for model in (mse, huber):
        set_linear(model.q_net, [0.0, 0.0, 0.0, 0.0, 0.0])
        set_linear(model.q_net_target, [0.0, 4.0, 0.0, 0.0, 0.0])
    batch = samples([[0, 1, 0, 0, 0]] * 2, rewards=[1.0, 0.25], dones=[0.0, 1.0])
    # Q(s, 0) = 0; targets 1 + 0.5·4 = 3 and 0.25; mse = (9 + 0.0625)/2 ; huber = ((3 − 0.5) + 0.5·0.0625)/2
    assert mse._td_loss(batch).item() == pytest.approx((9.0 + 0.0625) / 2)
    assert huber._td_loss(batch).item() == pytest.approx((2.5 + 0.03125) / 2)


# ---------------------------------------------------------------- truncation: terminal obs in the buffer


def test_truncated_transitions_store_the_terminal_state_mask():
    env = make_vec(max_steps=4, terminate=False)
    model = make_model(env=env, learning_starts=10_000, buffer_size=1000)
    model.learn(40)  # 10 episodes of 4 steps, all ended by TimeLimit
    buf = model.replay_buffer
    n = buf.size()
    timeouts = buf.timeouts[:n, 0].astype(bool)
    dones = buf.dones[:n, 0].astype(bool)
    assert n == 40 and timeouts.sum() == 10 and (dones == timeouts).all()
    next_x = buf.next_observations["obs"][:n, 0]
    next_mask = buf.next_observations["action_mask"][:n, 0]
    next_state = next_x[:, :N_STATES].argmax(axis=1)
    # every stored next mask is the mask of the stored next state...
    assert (next_mask == MASKS[next_state]).all()
    # ...and on truncation that is the terminal state (t = max_steps), never the reset state 0
    assert (next_x[timeouts, N_STATES] == 1.0).all()
    assert (next_state[timeouts] != 0).all()
    assert not (next_mask[timeouts] == MASKS[0]).all(axis=1).any()
    # SB3 bootstraps through truncations: the sampled `dones` are 0 there
    sample = buf._get_samples(np.flatnonzero(timeouts))
    assert sample.dones.sum() == 0


# ---------------------------------------------------------------- predict(action_masks=...)


def test_predict_action_masks_override_the_observation_mask():
    model = make_model()
    env = ToyMaskedEnv()
    obs, _ = env.reset()  # state 0: obs mask allows {0, 1}
    only_4 = np.array([0, 0, 0, 0, 1], dtype=bool)
    model.exploration_rate = 0.0
    greedy = {int(model.predict(obs, deterministic=True, action_masks=only_4)[0]) for _ in range(20)}
    model.exploration_rate = 1.0  # every action is an ε-random one
    random_ = {int(model.predict(obs, deterministic=False, action_masks=only_4)[0]) for _ in range(50)}
    assert greedy == {4} and random_ == {4}
    # without the argument, the observation's mask applies
    assert {int(model.predict(obs, deterministic=False)[0]) for _ in range(50)} == {0, 1}
    # vectorized obs, one mask per row
    batch = {k: np.stack([v] * 3) for k, v in obs.items()}
    masks = np.eye(N_ACTIONS, dtype=bool)[[2, 3, 4]]
    for rate in (0.0, 1.0):
        model.exploration_rate = rate
        action, _ = model.predict(batch, deterministic=False, action_masks=masks)
        assert action.tolist() == [2, 3, 4]


@pytest.mark.parametrize("rate", [0.0, 0.3, 1.0])
def test_the_rollouts_action_is_predicts(rate: float):
    """Training's shortcut (no SB3 conversion of the VecEnv batch): predict's draws and actions, valid."""
    model = make_model(env=make_vec(n_envs=3))
    model.exploration_rate = rate
    vec = model.get_env()
    batches = [vec.reset()] + [vec.step(np.zeros(3, dtype=int))[0] for _ in range(4)]
    for batch in batches:
        np.random.seed(7)  # ε's coin
        model.action_space.seed(7)  # ε's action
        expected, _ = model.predict(batch, deterministic=False)
        np.random.seed(7)
        model.action_space.seed(7)
        action = model._rollout_action(batch)
        assert action.shape == (3,) and action.tolist() == expected.tolist()
        assert batch["action_mask"][np.arange(3), action].all()


@pytest.mark.parametrize("algo", ["sdqn", "maskppo"])
@pytest.mark.parametrize("deterministic", [True, False])
def test_predict_with_a_read_only_mask_raises_no_warning(algo, deterministic):
    """``predict(obs, action_masks=env.unwrapped.action_masks())``: the env's mask is a read-only view."""
    from sb3_sdqn.ppo import MaskedObsPPO

    env = ToyMaskedEnv()
    obs, _ = env.reset()
    only_3 = np.array([0, 0, 0, 1, 0], dtype=bool)
    only_3.flags.writeable = False
    if algo == "sdqn":
        model = make_model()
        model.exploration_rate = 0.0 if deterministic else 1.0
    else:
        model = MaskedObsPPO("MultiInputPolicy", make_vec(), n_steps=32, batch_size=16, seed=0)
    warn_always = th.is_warn_always_enabled()
    th.set_warn_always(True)  # torch gives this warning once per process: make it show every time
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("error")  # torch's "NumPy array is not writable" UserWarning would raise
            actions = {
                int(model.predict(obs, deterministic=deterministic, action_masks=only_3)[0]) for _ in range(5)
            }
    finally:
        th.set_warn_always(warn_always)
    assert actions == {3}
    assert not only_3.flags.writeable  # the caller's array is left as it was


@pytest.mark.parametrize("state", range(N_STATES))
def test_untrained_model_with_one_valid_action_always_picks_it(state):
    model = make_model(seed=state)
    env = ToyMaskedEnv()
    env.reset()
    env.state = state
    obs = env._obs()
    valid = np.flatnonzero(MASKS[state])
    for action in valid:
        mask = np.eye(N_ACTIONS, dtype=bool)[action]
        picks = [int(model.predict(obs, deterministic=True, action_masks=mask)[0]) for _ in range(10)]
        assert picks == [action] * 10


# ---------------------------------------------------------------- policy, save / load, bad input


def test_policy_aliases_and_extractor_keys():
    model = make_model(policy="MultiInputPolicy")
    assert type(model.policy) is MaskedDQNPolicy
    extractor = model.q_net.features_extractor
    assert isinstance(extractor, ObsKeysExtractor) and extractor.features_dim == OBS_DIM
    fed = make_model(
        policy_kwargs=dict(net_arch=[8], features_extractor_kwargs=dict(keys=("obs", "action_mask")))
    )
    assert fed.q_net.features_extractor.features_dim == OBS_DIM + N_ACTIONS
    with pytest.raises(ValueError, match="keys"):
        make_model(policy_kwargs=dict(features_extractor_kwargs=dict(keys=("obsx",))))


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        (
            dict(optimize_memory_usage=True, replay_buffer_kwargs=dict(handle_timeout_termination=False)),
            "optimize",
        ),
        (dict(n_steps=3), "n_steps=3"),
        (dict(loss="l2"), "loss='l2'"),
    ],
)
def test_unsupported_options_raise_clear_value_errors(kwargs, match):
    with pytest.raises(ValueError, match=match):
        make_model(**kwargs)


def test_non_dict_observation_space_raises():
    with pytest.raises(ValueError, match=r"spaces\.Dict"):
        MaskedSharedDQN("MaskedDQNPolicy", "CartPole-v1")


LOAD_SCRIPT = """
import json, sys
import numpy as np
sys.path.insert(0, {tests!r})
from stable_baselines3.common.env_util import make_vec_env
from toy_envs import make_toy_env
from sb3_sdqn import MaskedSharedDQN
model = MaskedSharedDQN.load({path!r}, env=make_vec_env(lambda: make_toy_env(), n_envs=1))
batch = {{k: np.asarray(v) for k, v in json.loads(sys.stdin.read()).items()}}
batch["action_mask"] = batch["action_mask"].astype(np.int8)
action, _ = model.predict(batch, deterministic=True)
print(json.dumps(dict(action=action.tolist(), loss=model.loss, double_q=model.double_q)))
"""


def test_save_load_round_trip_in_process_and_in_a_fresh_process(tmp_path):
    model = make_model(loss="huber", double_q=True)
    model.learn(120)
    path = tmp_path / "sdqn.zip"
    model.save(path)
    rng = np.random.default_rng(0)
    states = rng.integers(1, N_STATES, size=32)
    batch = {"obs": np.eye(OBS_DIM, dtype=np.float32)[states], "action_mask": MASKS[states]}
    batch["obs"][:, N_STATES] = rng.random(32, dtype=np.float32)
    expected, _ = model.predict(batch, deterministic=True)
    assert (MASKS[states, expected] == 1).all()

    loaded = MaskedSharedDQN.load(path, env=make_vec())
    assert (loaded.loss, loaded.double_q, type(loaded.policy)) == ("huber", True, MaskedDQNPolicy)
    assert loaded.predict(batch, deterministic=True)[0].tolist() == expected.tolist()

    script = LOAD_SCRIPT.format(tests=str(TESTS_DIR), path=str(path))
    payload = json.dumps({k: v.tolist() for k, v in batch.items()})
    out = subprocess.run(
        [sys.executable, "-c", script], input=payload, capture_output=True, text=True, check=True, timeout=120
    )
    result = json.loads(out.stdout.strip().splitlines()[-1])
    assert result == dict(action=expected.tolist(), loss="huber", double_q=True)


def test_learn_names_the_tensorboard_run(tmp_path):
    model = make_model(tensorboard_log=str(tmp_path))
    model.learn(10)
    assert (tmp_path / "MaskedSharedDQN_1").is_dir()


@pytest.mark.parametrize("cls", ["MaskedSharedDQN", "IndependentDQN"])
def test_learn_warns_when_it_ends_before_learning_starts(cls):
    """``learn(3000)`` with ``learning_starts=10_000`` takes no gradient step: say so, with both numbers."""
    from sb3_sdqn import IndependentDQN

    algo = {"MaskedSharedDQN": MaskedSharedDQN, "IndependentDQN": IndependentDQN}[cls]
    env = make_vec(n_agents=2) if algo is IndependentDQN else None
    model = make_model(algo, env=env, learning_starts=60)
    with pytest.warns(UserWarning, match=r"n_timesteps=60 <= learning_starts=60: this run takes no gradient"):
        model.learn(60)
    assert model._n_updates == 0
    # the total counts: 60 more turns on top of 60 reach step 120 > 60, so no warning
    with warnings.catch_warnings():
        warnings.simplefilter("error", UserWarning)
        model.learn(60, reset_num_timesteps=False)
    assert model._n_updates > 0


def test_training_mode_record_skips_repeats_and_policy_train_clears_it():
    """set_training_mode skips a repeated switch (speed), but a policy.train()/eval() in between is seen."""
    model = MaskedSharedDQN("MaskedDQNPolicy", make_toy_env(), policy_kwargs=SMALL, device="cpu")
    policy = model.policy
    policy.set_training_mode(False)
    assert not policy.q_net.training and not policy.training
    policy.train(True)  # every module back in training mode, behind set_training_mode's back
    assert policy.q_net.training
    policy.set_training_mode(False)  # must not be skipped as "already False"
    assert not any(m.training for m in policy.q_net.modules())
    policy.set_training_mode(True)
    assert all(m.training for m in policy.q_net.modules())  # (the target keeps train()'s mode, as in SB3)


def test_training_mode_switch_sets_the_flags_sb3s_walk_sets():
    """The direct flag setting leaves every module (policy, online, target) as SB3's walk does."""
    from stable_baselines3.dqn.policies import DQNPolicy

    ours = MaskedSharedDQN("MaskedDQNPolicy", make_toy_env(), policy_kwargs=SMALL, device="cpu").policy
    sb3 = MaskedSharedDQN("MaskedDQNPolicy", make_toy_env(), policy_kwargs=SMALL, device="cpu").policy
    for mode in (False, True, False):
        ours.set_training_mode(mode)
        DQNPolicy.set_training_mode(sb3, mode)
        assert [m.training for m in ours.modules()] == [m.training for m in sb3.modules()]
    assert not ours.q_net.training and ours.q_net_target.training is sb3.q_net_target.training


def test_training_mode_switch_calls_a_modules_own_train():
    """A module that overrides train() (e.g. to freeze a part) is switched through it, as by SB3."""
    calls = []

    class Tracked(th.nn.Identity):
        def train(self, mode: bool = True):
            calls.append(mode)
            return super().train(mode)

    policy = MaskedSharedDQN("MaskedDQNPolicy", make_toy_env(), policy_kwargs=SMALL, device="cpu").policy
    policy.q_net.q_net.append(Tracked())
    policy.set_training_mode(False)
    policy.set_training_mode(True)
    assert calls == [False, True]


def test_q_network_preprocesses_only_the_keys_its_extractor_reads():
    model = MaskedSharedDQN("MaskedDQNPolicy", make_toy_env(), policy_kwargs=SMALL, device="cpu")
    q_net = model.policy.q_net
    assert q_net.features_extractor.input_keys == ("obs",)
    obs = th.rand(2, OBS_DIM)
    # a mask that SB3's preprocessing would reject (not a tensor): never touched, the features are "obs"
    features = q_net.extract_features({"obs": obs, "action_mask": "unused"}, q_net.features_extractor)
    assert th.equal(features, obs)


def test_adam_is_fused_unless_the_caller_chose(tmp_path: Path) -> None:
    """The policy's default Adam is the fused kernel; a caller's fused/foreach or optimizer is kept,
    and a saved model loads with the same optimizer settings."""

    def optimizer(**policy_kwargs: object) -> th.optim.Optimizer:
        model = MaskedSharedDQN("MaskedDQNPolicy", ToyMaskedEnv(), policy_kwargs=policy_kwargs, seed=0)
        return model.policy.optimizer

    assert optimizer().defaults["fused"] is True
    assert optimizer(optimizer_kwargs={"fused": False}).defaults["fused"] is False
    assert optimizer(optimizer_kwargs={"foreach": True}).defaults["fused"] in (None, False)
    assert optimizer(optimizer_kwargs={"eps": 1e-5}).defaults["eps"] == 1e-5
    sgd = optimizer(optimizer_class=th.optim.SGD)
    assert isinstance(sgd, th.optim.SGD) and not sgd.defaults.get("fused")  # another optimizer: as given
    model = MaskedSharedDQN("MaskedDQNPolicy", ToyMaskedEnv(), seed=0, learning_starts=8, batch_size=4)
    model.learn(16)
    model.save(tmp_path / "m.zip")
    for safe in (False, True):
        loaded = MaskedSharedDQN.load(tmp_path / "m.zip", env=ToyMaskedEnv(), safe=safe)
        assert loaded.policy.optimizer.defaults["fused"] is True
        states = (m.policy.optimizer.state_dict()["state"] for m in (loaded, model))
        assert next(states).keys() == next(states).keys()  # Adam's moments came back

"""FrozenLake, CliffWalking and Blackjack: qjax's adapters against Gymnasium's tasks.

* FrozenLake (4x4, 8x8): for every (state, action), the empirical next-state
  frequencies of many jitted, vmapped steps match Gymnasium's transition table
  ``P`` within a few standard errors; rewards and termination match ``P``;
  the time limit truncates at 100 / 200 steps.
* CliffWalking: step for step against Gymnasium's ``CliffWalking-v1``.
* Blackjack: the adapter's step against the functional environment's own
  functions on the same keys, and the reward rules against Gymnasium's
  ``Blackjack-v1`` with forced hands.
"""

from __future__ import annotations

import gymnasium
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from agreement import assert_train_vmap_study_agree

import qjax
from qjax.envs import _toy_text

SAMPLES = 3000
NEW_IDS = (
    "FrozenLake-v1",
    "FrozenLake8x8-v1",
    "FrozenLake-misc",
    "CliffWalking-v1",
    "Blackjack-v1",
)
# (number of rows, number of actions, time limit)
SHAPES = {
    "FrozenLake-v1": (16, 4, 100),
    "FrozenLake8x8-v1": (64, 4, 200),
    "FrozenLake-misc": (16, 4, 100),
    "CliffWalking-v1": (48, 4, None),
    "Blackjack-v1": (380, 2, None),
}


def _gym_table(gym_id: str):
    """Gymnasium's P as arrays: probability, reward and done per (s, a, s')."""
    env = gymnasium.make(gym_id)
    P = env.unwrapped.P
    n = len(P)
    prob = np.zeros((n, 4, n))
    reward = np.zeros((n, 4, n))
    done = np.zeros((n, 4, n), bool)
    for s in range(n):
        for a in range(4):
            for p, s2, r, d in P[s][a]:
                prob[s, a, s2] += p
                reward[s, a, s2] = r
                done[s, a, s2] = d
    desc = env.unwrapped.desc.astype(str)
    terminal = np.isin(desc.reshape(-1), ["H", "G"])
    env.close()
    return prob, reward, done, terminal


@pytest.mark.parametrize(
    ("env_id", "gym_id"),
    [("FrozenLake-v1", "FrozenLake-v1"), ("FrozenLake8x8-v1", "FrozenLake8x8-v1")],
)
def test_frozen_lake_matches_gymnasium_P(env_id, gym_id):
    prob, reward, done, terminal = _gym_table(gym_id)
    n = prob.shape[0]
    adapter = qjax.envs.env_adapter(env_id)
    _, start = adapter.reset(jax.random.key(0))
    states = jnp.repeat(jnp.arange(n), 4)
    actions = jnp.tile(jnp.arange(4), n)

    @jax.jit
    def sample(key):
        def one(key, s, a):
            env_state = start.replace(position=s)
            obs, _, r, term, trunc = adapter.step(key, env_state, a, 4)
            return obs, r, term, trunc

        keys = jax.random.split(key, (states.size, SAMPLES))
        return jax.vmap(jax.vmap(one, in_axes=(0, None, None)), in_axes=(0, 0, 0))(
            keys, states, actions
        )

    obs, r, term, trunc = (np.asarray(x) for x in sample(jax.random.key(1)))
    assert not trunc.any()
    for i, (s, a) in enumerate(
        zip(np.asarray(states), np.asarray(actions), strict=True)
    ):
        if terminal[s]:  # Gymnasium's P loops there; an episode never steps on
            continue
        counts = np.bincount(obs[i], minlength=n) / SAMPLES
        p = prob[s, a]
        tol = 5 * np.sqrt(p * (1 - p) / SAMPLES)
        np.testing.assert_array_less(np.abs(counts - p), tol + 1e-12)
        np.testing.assert_array_equal(r[i], reward[s, a, obs[i]])
        np.testing.assert_array_equal(term[i], done[s, a, obs[i]])


@pytest.mark.parametrize(
    ("env_id", "limit"), [("FrozenLake-v1", 100), ("FrozenLake8x8-v1", 200)]
)
def test_frozen_lake_time_limit(env_id, limit):
    adapter = qjax.envs.env_adapter(env_id)
    assert adapter.time_limit == limit
    assert adapter.params.max_steps_in_episode == limit
    _, env_state = adapter.reset(jax.random.key(0))

    # Walk into the top-left corner (left, then up): never a hole, never ends.
    def body(env_state, key):
        _, env_state, _, term, trunc = adapter.step(key, env_state, jnp.int32(0), 4)
        # Slips may move the agent; put it back in the corner, keep the clock.
        return env_state.replace(position=jnp.int32(0)), (term, trunc)

    keys = jax.random.split(jax.random.key(2), limit)
    _, (term, trunc) = jax.jit(lambda s, k: jax.lax.scan(body, s, k))(env_state, keys)
    trunc = np.asarray(trunc)
    assert not trunc[: limit - 1].any() and trunc[limit - 1]


def test_frozen_lake_8x8_map_is_gymnasiums():
    env = gymnasium.make("FrozenLake8x8-v1")
    desc = tuple("".join(row) for row in env.unwrapped.desc.astype(str))
    assert desc == _toy_text.FROZEN_LAKE_MAPS["8x8"]
    env.close()


def test_cliff_walking_step_for_step():
    gym_env = gymnasium.make("CliffWalking-v1")
    gym_obs, _ = gym_env.reset(seed=0)
    adapter = qjax.envs.env_adapter("CliffWalking-v1")
    step = jax.jit(adapter.step, static_argnums=3)
    obs, env_state = adapter.reset(jax.random.key(0))
    assert int(obs) == gym_obs == 36
    rng = np.random.default_rng(0)
    # Mostly right and down near the cliff, so that falls and goals happen.
    actions = rng.choice(4, size=400, p=[0.2, 0.4, 0.25, 0.15])
    falls = goals = 0
    for t, action in enumerate(actions):
        key = jax.random.key(t)
        obs, env_state, reward, term, trunc = step(key, env_state, jnp.int32(action), 4)
        gym_obs, gym_reward, gym_term, gym_trunc, _ = gym_env.step(int(action))
        assert int(obs) == gym_obs, t
        assert float(reward) == gym_reward, t
        assert bool(term) == gym_term, t
        assert not bool(trunc) and not gym_trunc
        falls += gym_reward == -100
        if gym_term:
            goals += 1
            gym_obs, _ = gym_env.reset()
            obs, env_state = adapter.reset(key)
            assert int(obs) == gym_obs
    assert falls > 0
    gym_env.close()


def test_cliff_walking_goal_path():
    adapter = qjax.envs.env_adapter("CliffWalking-v1")
    _, env_state = adapter.reset(jax.random.key(0))
    total = 0.0
    for t, action in enumerate([0] + [1] * 11 + [2]):
        obs, env_state, reward, term, _ = adapter.step(
            jax.random.key(t), env_state, jnp.int32(action), 4
        )
        total += float(reward)
    assert bool(term) and int(obs) == 47 and total == -13.0


def _functional_step(func, params, state, action, key):
    next_state = func.transition(state, action, key, params)
    obs = func.observation(next_state, key, params)
    reward = func.reward(state, action, next_state, key, params)
    term = func.terminal(next_state, key, params)
    return next_state, obs, reward, term


def test_blackjack_matches_functional_env_on_the_same_keys():
    from gymnasium.envs.tabular.blackjack import BlackjackFunctional, BlackJackParams

    func = BlackjackFunctional()
    params = BlackJackParams(natural=False, sutton_and_barto=True)
    adapter = qjax.envs.env_adapter("Blackjack-v1")

    def both(key, action):
        k0, k1 = jax.random.split(key)
        obs, env_state = adapter.reset(k0)
        ref_state = func.initial(k0, params)
        ref_obs0 = func.observation(ref_state, k0, params)
        row, _, reward, term, trunc = adapter.step(k1, env_state, action, 2)
        _, ref_obs, ref_reward, ref_term = _functional_step(
            func, params, env_state.inner, action, k1
        )
        return (
            obs,
            _toy_text.blackjack_row(ref_obs0),
            row,
            _toy_text.blackjack_row(ref_obs),
            reward,
            ref_reward,
            term,
            ref_term,
            trunc,
            ref_obs,
        )

    keys = jax.random.split(jax.random.key(3), 2000)
    actions = jnp.arange(2000) % 2
    out = [np.asarray(x) for x in jax.jit(jax.vmap(both))(keys, actions)]
    row0, ref_row0, row, ref_row, reward, ref_reward, term, ref_term, trunc, ref_obs = (
        out
    )
    np.testing.assert_array_equal(row0, ref_row0)
    np.testing.assert_array_equal(row, ref_row)
    np.testing.assert_array_equal(reward, ref_reward)
    np.testing.assert_array_equal(term, ref_term.astype(bool))
    assert not trunc.any()
    assert ((row >= 0) & (row < 380)).all()
    # Rules: sticking always ends the hand; a hit ends it only with a bust,
    # which loses.
    actions = np.asarray(actions)
    assert term[actions == 0].all()
    bust = ref_obs[:, 0] > 21
    np.testing.assert_array_equal(term[actions == 1], bust[actions == 1])
    assert (reward[(actions == 1) & bust] == -1).all()
    assert (reward[actions == 1][~bust[actions == 1]] == 0).all()
    assert set(np.unique(reward)) <= {-1.0, 0.0, 1.0}


# (player cards, dealer cards): the dealer holds 17 or more, so it draws none.
FORCED_HANDS = [
    ([10, 9], [10, 7]),  # 19 vs 17: win
    ([10, 7], [10, 9]),  # 17 vs 19: lose
    ([10, 8], [9, 9]),  # 18 vs 18: draw
    ([1, 10], [10, 9]),  # natural vs 19: win (+1, no bonus in Blackjack-v1)
    ([1, 10], [1, 10]),  # natural vs natural: draw
    ([5, 6, 10], [1, 10]),  # 21 vs natural: Sutton & Barto's draw
    ([1, 6], [10, 7]),  # soft 17 vs 17: draw
    ([1, 9], [10, 8]),  # soft 20 vs 18: win
]


@pytest.mark.parametrize(("player", "dealer"), FORCED_HANDS)
def test_blackjack_stick_rewards_match_gymnasium(player, dealer):
    gym_env = gymnasium.make("Blackjack-v1")
    gym_env.reset(seed=0)
    gym_env.unwrapped.player = list(player)
    gym_env.unwrapped.dealer = list(dealer)
    gym_obs = gym_env.unwrapped._get_obs()
    _, gym_reward, gym_term, _, _ = gym_env.step(0)
    gym_env.close()

    adapter = qjax.envs.env_adapter("Blackjack-v1")
    _, env_state = adapter.reset(jax.random.key(0))
    inner = env_state.inner
    hand = np.zeros(21, np.float32)
    hand[: len(player)] = player
    dealer_hand = np.zeros(21, np.float32)
    dealer_hand[: len(dealer)] = dealer
    inner = inner._replace(
        player_hand=jnp.asarray(hand),
        dealer_hand=jnp.asarray(dealer_hand),
        player_cards=jnp.int32(len(player)),
        dealer_cards=jnp.int32(len(dealer)),
    )
    env_state = env_state.replace(inner=inner)
    obs = adapter.env.func_env.observation(inner, jax.random.key(0), None)
    assert tuple(int(v) for v in obs) == tuple(int(v) for v in gym_obs)
    _, _, reward, term, _ = adapter.step(jax.random.key(1), env_state, jnp.int32(0), 2)
    assert bool(term) and gym_term
    assert float(reward) == gym_reward


def test_blackjack_rows_are_distinct():
    sums, dealers, aces = np.meshgrid(
        np.arange(4, 23), np.arange(1, 11), np.arange(2), indexing="ij"
    )
    obs = np.stack([sums.ravel(), dealers.ravel(), aces.ravel()], axis=1)
    rows = np.asarray(jax.vmap(_toy_text.blackjack_row)(jnp.asarray(obs)))
    assert sorted(rows.tolist()) == list(range(380))
    # Every bust sum shares the bust row.
    bust = np.asarray(_toy_text.blackjack_row(jnp.array([30, 5, 0])))
    assert bust == np.asarray(_toy_text.blackjack_row(jnp.array([22, 5, 0])))


@pytest.mark.parametrize("env_id", NEW_IDS)
def test_adapter_facts(env_id):
    rows, actions, limit = SHAPES[env_id]
    adapter = qjax.envs.env_adapter(env_id)
    assert adapter.features.n == rows
    assert adapter.num_actions == actions
    assert adapter.time_limit == limit
    config = qjax.Config(env_id=env_id)
    assert config.num_states == rows and config.num_actions == actions
    assert adapter.env_id in qjax.registered_envs()


@pytest.mark.parametrize("env_id", NEW_IDS)
def test_train_jit_vmap_and_study_agree(env_id):
    config = qjax.Config(env_id=env_id, max_episodes=12)
    result = assert_train_vmap_study_agree(config, jax.random.key(5), 2, (1,))
    assert np.all(np.asarray(result.num_episodes) == 12)
    assert np.isfinite(np.asarray(result.q_table)).all()


@pytest.mark.parametrize(
    "env_id", ("FrozenLake-v1", "FrozenLake8x8-v1", "CliffWalking-v1")
)
def test_grid_frames(env_id, tmp_path):
    config = qjax.Config(env_id=env_id, max_episodes=5)
    q_table = jnp.zeros((config.num_states, config.num_actions))
    trajectory = qjax.rollout(jax.random.key(0), q_table, config)
    obs = np.asarray(trajectory.obs[: int(trajectory.length) + 1])[:6]
    images = qjax.rendering.frames(obs, env=env_id, size=(240, 160))
    assert images.shape == (len(obs), 160, 240, 3)
    assert images.std() > 0
    path = qjax.save_animation(tmp_path / "episode.gif", obs, env=env_id)
    assert path.stat().st_size > 0

"""gymnax's misc and bsuite tasks: rows, limits, training, and the refused ids."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from agreement import assert_train_vmap_study_agree

import qjax

# (number of rows, number of actions, time limit)
SHAPES = {
    "FourRooms-misc": (169, 4, 500),
    "DeepSea-bsuite": (72, 2, 8),
    "Catch-bsuite": (250, 3, 1000),
    "UmbrellaChain-bsuite": (44, 2, 100),
    "DiscountingChain-bsuite": (606, 5, 100),
    "BernoulliBandit-misc": (5, 2, 100),
    "GaussianBandit-misc": (4, 2, 100),
}
REFUSED = {
    "MemoryChain-bsuite": "memory",
    "SimpleBandit-bsuite": "reshuffles",
    "Breakout-MinAtar": "image",
    "MNISTBandit-bsuite": "MNIST",
    "Pong-misc": "image",
}


@pytest.mark.parametrize("env_id", sorted(SHAPES))
def test_adapter_facts(env_id):
    rows, actions, limit = SHAPES[env_id]
    adapter = qjax.envs.env_adapter(env_id)
    assert adapter.features.n == rows
    assert adapter.num_actions == actions
    assert adapter.time_limit == limit
    config = qjax.Config(env_id=env_id)
    assert config.num_states == rows and config.num_actions == actions


@pytest.mark.parametrize("env_id", sorted(SHAPES))
def test_rows_stay_in_range(env_id):
    """A random policy's rows stay in [0, n) over a few hundred steps."""
    adapter = qjax.envs.env_adapter(env_id)
    n, count = adapter.features.n, adapter.num_actions

    def body(carry, key):
        row, env_state = carry
        k_action, k_step, k_reset = jax.random.split(key, 3)
        action = jax.random.randint(k_action, (), 0, count)
        row, env_state, reward, term, trunc = adapter.step(
            k_step, env_state, action, count
        )
        new_row, new_state = adapter.reset(k_reset)
        done = term | trunc
        env_state = jax.tree.map(
            lambda a, b: jnp.where(done, a, b), new_state, env_state
        )
        return (jnp.where(done, new_row, row), env_state), (row, reward, done)

    first = adapter.reset(jax.random.key(0))
    keys = jax.random.split(jax.random.key(1), 300)
    _, (rows, rewards, dones) = jax.jit(lambda c, k: jax.lax.scan(body, c, k))(
        first, keys
    )
    rows = np.asarray(rows)
    assert ((rows >= 0) & (rows < n)).all()
    assert np.isfinite(np.asarray(rewards)).all()
    if env_id != "FourRooms-misc":  # a random walk rarely finds its goal
        assert np.asarray(dones).any()


def test_catch_rows_decode_the_state():
    adapter = qjax.envs.env_adapter("Catch-bsuite")
    row, env_state = adapter.reset(jax.random.key(3))
    assert int(row) == int(env_state.ball_x) * 5 + 2  # ball on row 0, paddle mid
    row, env_state, *_ = adapter.step(jax.random.key(4), env_state, jnp.int32(2), 3)
    expected = (1 * 5 + int(env_state.ball_x)) * 5 + 3
    assert int(row) == expected


def test_deep_sea_follows_gymnax_step_for_step():
    """qjax's DeepSea (stepped from its model) and gymnax's own, side by
    side: the same rows, rewards and ends along random paths and along the
    treasure's path (gymnax's "right" action in every cell)."""
    import gymnax

    env, params = gymnax.make("DeepSea-bsuite")
    adapter = qjax.envs.env_adapter("DeepSea-bsuite")
    rng = np.random.default_rng(0)
    for episode in range(6):
        _, theirs = env.reset_env(jax.random.key(0), params)
        row, ours = adapter.reset(jax.random.key(episode))
        mapping = np.asarray(theirs.action_mapping)
        total = 0.0
        for t in range(8):
            assert int(row) == int(theirs.row) * 8 + int(theirs.column)
            if episode == 0:  # the treasure's path
                action = int(mapping[int(theirs.row), int(theirs.column)])
            else:
                action = int(rng.integers(2))
            _, theirs, reward, done, _ = env.step_env(
                jax.random.key(t), theirs, jnp.int32(action), params
            )
            row, ours, our_reward, term, trunc = adapter.step(
                jax.random.key(t), ours, jnp.int32(action), 2
            )
            assert float(our_reward) == float(reward) and bool(term) == bool(done)
            total += float(reward)
        assert bool(term) and int(row) == int(theirs.row) * 8 + int(theirs.column)
        if episode == 0:
            assert int(row) == 8 * 8 + 7
            np.testing.assert_allclose(total, 0.99, rtol=1e-5)


def test_deep_sea_stepped_from_its_model_keeps_gymnaxs_bits():
    """DeepSea draws nothing (one start, one outcome a step), so the task
    stepped from its model learns bit for bit as the one stepped through
    gymnax's own step (its episodes started from a pool, not in the body)."""
    from qjax.envs._misc import deep_sea_on_gymnax

    ours = qjax.Config(env_id="DeepSea-bsuite", max_episodes=60)
    theirs = qjax.Config(env=deep_sea_on_gymnax(), max_episodes=60)
    assert type(ours.env.env).__name__ == "FiniteEnv"
    assert type(theirs.env.env).__name__ == "DeepSea"
    key = jax.random.key(11)
    for a, b in (
        (jax.jit(qjax.train)(key, ours), jax.jit(qjax.train)(key, theirs)),
        (qjax.study(key, ours, 3), qjax.study(key, theirs, 3)),
    ):
        np.testing.assert_array_equal(np.asarray(a.q_table), np.asarray(b.q_table))
        np.testing.assert_array_equal(
            np.asarray(a.episode_return), np.asarray(b.episode_return)
        )
        assert float(np.asarray(a.q_table).std()) > 0  # it learned something


def test_bandit_rows():
    adapter = qjax.envs.env_adapter("BernoulliBandit-misc")
    row, env_state = adapter.reset(jax.random.key(0))
    assert int(row) == 0
    row, env_state, reward, *_ = adapter.step(
        jax.random.key(1), env_state, jnp.int32(1), 2
    )
    assert int(row) == 1 + 2 + int(reward)
    adapter = qjax.envs.env_adapter("GaussianBandit-misc")
    row, env_state = adapter.reset(jax.random.key(0))
    assert int(row) == 0
    row, env_state, *_ = adapter.step(jax.random.key(1), env_state, jnp.int32(0), 2)
    assert int(row) == 1


@pytest.mark.parametrize("env_id", sorted(SHAPES))
def test_train_jit_vmap_and_study_agree(env_id):
    config = qjax.Config(env_id=env_id, max_episodes=6, max_time_steps=50)
    result = assert_train_vmap_study_agree(config, jax.random.key(7), 2, (0,))
    assert np.all(np.asarray(result.num_episodes) == 6)
    assert np.isfinite(np.asarray(result.q_table)).all()


@pytest.mark.parametrize(("env_id", "why"), sorted(REFUSED.items()))
def test_refused_ids_say_why(env_id, why):
    with pytest.raises(ValueError, match=why):
        qjax.envs.env_adapter(env_id)
    with pytest.raises(ValueError, match="cannot be tabulated"):
        qjax.Config(env_id=env_id)


def test_four_rooms_frame():
    config = qjax.Config(env_id="FourRooms-misc", max_episodes=5)
    q_table = jnp.zeros((config.num_states, config.num_actions))
    trajectory = qjax.rollout(jax.random.key(0), q_table, config)
    obs = np.asarray(trajectory.obs[:4])
    images = qjax.rendering.frames(obs, env="FourRooms-misc", size=(200, 200))
    assert images.shape == (4, 200, 200, 3) and images.std() > 0

"""qjax.rollout and qjax.evaluate: greedy episodes of a Q-table, against Gymnasium."""

from __future__ import annotations

import functools

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from article_reference import article_bounds, bucketize, make_env

import qjax

CONFIG = qjax.Config()
TABLE_SHAPE = CONFIG.buckets + (CONFIG.num_actions,)
# Steps over which float32 (gymnax) and float64 (Gymnasium) physics agree to ATOL.
EXACT_STEPS = 50
ATOL = 1e-5

rollout_jit = jax.jit(qjax.rollout)
evaluate_jit = jax.jit(qjax.evaluate, static_argnums=3)


def _np(tree):
    return jax.tree.map(np.asarray, jax.device_get(tree))


def _random_table(seed: int) -> jax.Array:
    return jax.random.normal(jax.random.key(seed), TABLE_SHAPE, jnp.float32)


@pytest.fixture(scope="module")
def trained_table():
    """The Q-table of a default-config seed that solved CartPole-v0."""
    result = jax.jit(qjax.train)(jax.random.key(0), CONFIG)
    assert int(result.solved_episode) >= 0
    return result.q_table


@pytest.fixture(scope="module")
def bounds():
    return article_bounds(make_env("CartPole-v0"))


@pytest.mark.parametrize("seed", range(4))
def test_trajectory_shapes_and_padding(seed):
    traj = _np(rollout_jit(jax.random.key(seed), _random_table(seed), CONFIG))
    horizon = CONFIG.horizon
    assert horizon == 200
    assert traj.obs.shape == (horizon + 1, 4) and traj.obs.dtype == np.float32
    assert traj.action.shape == (horizon,) and traj.action.dtype == np.int32
    assert traj.reward.shape == (horizon,) and traj.reward.dtype == np.float32
    assert traj.done.shape == (horizon,) and traj.done.dtype == np.bool_
    assert traj.length.shape == () and traj.length.dtype == np.int32

    length = int(traj.length)
    assert 1 <= length <= horizon
    steps = np.arange(horizon)
    np.testing.assert_array_equal(traj.reward, np.where(steps < length, 1.0, 0.0))
    np.testing.assert_array_equal(traj.done, steps >= length - 1)
    # After the end, every row repeats the last observation.
    np.testing.assert_array_equal(
        traj.obs[length:], np.broadcast_to(traj.obs[length], (horizon + 1 - length, 4))
    )


@pytest.mark.parametrize("seed", range(4))
def test_actions_are_greedy(seed, bounds, trained_table):
    for table in (_random_table(seed), trained_table):
        traj = _np(rollout_jit(jax.random.key(seed), table, CONFIG))
        q = np.asarray(table)
        for t in range(int(traj.length)):
            state = bucketize(traj.obs[t], bounds, CONFIG.buckets)
            assert traj.action[t] == np.argmax(q[state]), t


def _gym_replay(obs0: np.ndarray, actions: np.ndarray, env_id: str = "CartPole-v0"):
    """Gymnasium's observations and the first terminating step of an action list."""
    env = make_env(env_id).unwrapped
    env.reset(seed=0)
    env.state = np.asarray(obs0, np.float64)
    env.steps_beyond_terminated = None
    observations, end = [np.asarray(obs0)], None
    for t, action in enumerate(actions):
        obs, _, terminated, _, _ = env.step(int(action))
        observations.append(obs)
        if terminated:
            end = t
            break
    return np.stack(observations), end


@pytest.mark.parametrize("seed", range(6))
def test_replay_on_gymnasium_gives_the_same_episode(seed):
    traj = _np(rollout_jit(jax.random.key(seed), _random_table(seed), CONFIG))
    length = int(traj.length)
    gym_obs, gym_end = _gym_replay(traj.obs[0], traj.action[:length])
    exact = min(length, EXACT_STEPS)
    np.testing.assert_allclose(
        traj.obs[: exact + 1], gym_obs[: exact + 1], rtol=0, atol=ATOL
    )
    if length < CONFIG.horizon:  # terminated at the same step
        assert gym_end == length - 1
    else:  # truncated at the time limit, never terminated before
        assert gym_end is None


def test_replay_terminates_early_for_some_tables():
    """The random tables above do produce terminations (the check has teeth)."""
    lengths = [
        int(rollout_jit(jax.random.key(s), _random_table(s), CONFIG).length)
        for s in range(6)
    ]
    assert min(lengths) < CONFIG.horizon


def test_trained_table_balances_the_pole(trained_table):
    returns = np.asarray(evaluate_jit(jax.random.key(1), trained_table, CONFIG, 100))
    assert np.mean(returns == 200.0) >= 0.9
    assert np.mean(returns) >= 195.0
    traj = _np(rollout_jit(jax.random.key(1), trained_table, CONFIG))
    assert int(traj.length) == 200 and not traj.done[:-1].any()
    # Gymnasium agrees that the pole stays up for all 200 steps.
    _, gym_end = _gym_replay(traj.obs[0], traj.action)
    assert gym_end is None
    # A table of zeros always pushes left and fails within a few dozen steps.
    zero = evaluate_jit(jax.random.key(1), jnp.zeros(TABLE_SHAPE), CONFIG, 100)
    assert np.max(np.asarray(zero)) < 50


@pytest.mark.parametrize("num_episodes", [1, 7])
def test_evaluate_sums_the_rollouts(num_episodes):
    key, table = jax.random.key(3), _random_table(3)
    returns = qjax.evaluate(key, table, CONFIG, num_episodes)
    assert returns.shape == (num_episodes,) and returns.dtype == jnp.float32
    keys = jax.random.split(key, num_episodes)
    for i in range(num_episodes):
        traj = rollout_jit(keys[i], table, CONFIG)
        assert float(returns[i]) == float(jnp.sum(traj.reward))
        assert float(returns[i]) == float(traj.length)
    # jit with num_episodes static, as functools.partial or static_argnums.
    partial = jax.jit(functools.partial(qjax.evaluate, num_episodes=num_episodes))
    np.testing.assert_array_equal(partial(key, table, CONFIG), returns)
    np.testing.assert_array_equal(
        evaluate_jit(key, table, CONFIG, num_episodes), returns
    )


def test_evaluate_vmaps_over_q_tables(trained_table):
    tables = jnp.stack([_random_table(0), trained_table, _random_table(1)])
    key = jax.random.key(5)
    run = jax.jit(jax.vmap(lambda q: qjax.evaluate(key, q, CONFIG, 8)))
    batched = np.asarray(run(tables))
    assert batched.shape == (3, 8)
    for j in range(3):
        np.testing.assert_array_equal(
            batched[j], evaluate_jit(key, tables[j], CONFIG, 8)
        )
    assert not np.array_equal(batched[0], batched[1])


def test_legacy_key_equals_typed_key():
    table = _random_table(2)
    legacy = qjax.rollout(jax.random.PRNGKey(4), table, CONFIG)
    typed = qjax.rollout(jax.random.key(4), table, CONFIG)
    for a, b in zip(legacy, typed, strict=True):
        np.testing.assert_array_equal(a, b)


def test_rollout_follows_max_time_steps(trained_table):
    config = CONFIG.replace(max_time_steps=50)
    traj = _np(rollout_jit(jax.random.key(1), trained_table, config))
    assert config.horizon == 50
    assert traj.obs.shape == (51, 4) and traj.action.shape == (50,)
    assert int(traj.length) == 50 and traj.done[-1]


@pytest.mark.parametrize(
    "shape", [(18, 2), (1, 1, 6, 3), (1, 1, 6, 3, 3), (2, 1, 6, 3, 2)], ids=str
)
def test_bad_q_table_shape_raises(shape):
    table = jnp.zeros(shape)
    with pytest.raises(ValueError, match=r"\(1, 1, 6, 3, 2\)"):
        qjax.rollout(jax.random.key(0), table, CONFIG)
    with pytest.raises(ValueError, match=r"\(1, 1, 6, 3, 2\)"):
        qjax.evaluate(jax.random.key(0), table, CONFIG, 4)


@pytest.mark.parametrize("num_episodes", [0, -3, 2.5])
def test_bad_num_episodes_raises(num_episodes):
    with pytest.raises(ValueError, match="num_episodes"):
        qjax.evaluate(jax.random.key(0), jnp.zeros(TABLE_SHAPE), CONFIG, num_episodes)


@pytest.mark.parametrize("epsilon", [-0.1, 1.5, "0.5", True])
def test_rollout_refuses_a_bad_epsilon(epsilon):
    with pytest.raises(ValueError, match="rollout: epsilon=.* must be a float in"):
        qjax.rollout(jax.random.key(0), None, CONFIG, epsilon=epsilon)
    with pytest.raises(ValueError, match="q_table=None needs epsilon=1"):
        qjax.rollout(jax.random.key(0), None, CONFIG)


# --- batches, scalar arguments, non-finite tables -----------------------------------


@pytest.mark.parametrize("num_episodes", [1, 5, 37])
@pytest.mark.parametrize("batch_size", [2, 7, 64])
def test_evaluate_in_batches_equals_one_batch(num_episodes, batch_size):
    table, key = _random_table(1), jax.random.key(3)
    whole = qjax.evaluate(key, table, CONFIG, num_episodes, return_lengths=True)
    batched = qjax.evaluate(
        key, table, CONFIG, num_episodes, return_lengths=True, batch_size=batch_size
    )
    for a, b in zip(whole, batched, strict=True):
        np.testing.assert_array_equal(np.asarray(a), np.asarray(b))
    summary = qjax.training.evaluate_summary(
        key, table, CONFIG, num_episodes, batch_size=batch_size
    )
    returns, lengths = map(np.asarray, whole)
    assert float(summary.mean_return) == pytest.approx(returns.mean(), rel=1e-6)
    assert float(summary.min_return) == returns.min()
    assert float(summary.mean_length) == pytest.approx(lengths.mean(), rel=1e-6)
    assert int(summary.min_length) == lengths.min()
    assert float(summary.success_rate) == np.mean(returns > 0)


def test_evaluate_batches_keep_other_prngs_whole():
    key = jax.random.key(3, impl="rbg")
    whole = qjax.evaluate(key, _random_table(1), CONFIG, 9)
    batched = qjax.evaluate(key, _random_table(1), CONFIG, 9, batch_size=2)
    np.testing.assert_array_equal(np.asarray(whole), np.asarray(batched))


def test_evaluate_many_episodes_in_bounded_batches():
    lake = qjax.Config(env_id="FrozenLake-v1")
    table = jax.random.normal(jax.random.key(0), lake.buckets + (lake.num_actions,))
    n = 200_000
    batch = qjax.training._rollout.evaluation_batch(lake, n)
    assert batch < n
    assert batch * qjax.training._rollout.episode_bytes(lake) <= 32 * 2**20
    summary = jax.jit(
        lambda k: qjax.training.evaluate_summary(k, table, lake, n, batch_size=batch)
    )(jax.random.key(1))
    assert all(np.shape(x) == () for x in summary)
    assert 0.0 <= float(summary.success_rate) <= 1.0
    assert 1 <= int(summary.min_length) <= float(summary.mean_length) <= lake.horizon
    returns = qjax.evaluate(jax.random.key(1), table, lake, n, batch_size=batch)
    assert returns.shape == (n,)
    assert float(returns.mean()) == pytest.approx(float(summary.mean_return))


@pytest.mark.parametrize(
    "epsilon", [np.float32(0.5), np.float64(0.5), jnp.float32(0.5), jnp.asarray(0.5)]
)
def test_rollout_takes_numpy_and_jax_scalars(epsilon):
    table, key = _random_table(0), jax.random.key(2)
    expected = qjax.rollout(key, table, CONFIG, epsilon=0.5)
    got = qjax.rollout(key, table, CONFIG, epsilon=epsilon)
    np.testing.assert_array_equal(np.asarray(got.action), np.asarray(expected.action))
    traced = jax.jit(lambda e: qjax.rollout(key, table, CONFIG, epsilon=e))(epsilon)
    np.testing.assert_array_equal(
        np.asarray(traced.action), np.asarray(expected.action)
    )


@pytest.mark.parametrize("epsilon", [np.float32(1.5), np.ones(2) / 2, np.bool_(1)])
def test_rollout_refuses_a_bad_array_epsilon(epsilon):
    with pytest.raises(ValueError, match="epsilon"):
        qjax.rollout(jax.random.key(0), _random_table(0), CONFIG, epsilon=epsilon)


@pytest.mark.parametrize("n", [np.int64(3), np.int32(3), jnp.int32(3)])
def test_evaluate_takes_numpy_and_jax_ints(n):
    expected = qjax.evaluate(jax.random.key(0), _random_table(0), CONFIG, 3)
    got = qjax.evaluate(jax.random.key(0), _random_table(0), CONFIG, n)
    np.testing.assert_array_equal(np.asarray(got), np.asarray(expected))


def test_evaluate_refuses_a_traced_episode_count():
    table = _random_table(0)
    with pytest.raises(ValueError, match="num_episodes is traced.*static"):
        jax.jit(lambda n: qjax.evaluate(jax.random.key(0), table, CONFIG, n))(3)
    for bad in (0, True, 2.0, np.float32(3)):
        with pytest.raises(ValueError, match="num_episodes"):
            qjax.evaluate(jax.random.key(0), table, CONFIG, bad)


def test_evaluate_refuses_a_non_finite_table():
    table = np.zeros(TABLE_SHAPE, np.float32)
    table[0, 0, 3, 1, 1] = np.nan
    with pytest.raises(ValueError, match=r"q_table\[0, 0, 3, 1, 1\]=nan"):
        qjax.evaluate(jax.random.key(0), table, CONFIG, 3)
    with pytest.raises(ValueError, match=r"q_table\[0, 0, 3, 1, 1\]=nan"):
        qjax.training.evaluate_summary(jax.random.key(0), table, CONFIG, 3)
    # Under jit the table cannot be checked: the returns are NaN, never 0.
    returns = jax.jit(lambda q: qjax.evaluate(jax.random.key(0), q, CONFIG, 3))(table)
    assert np.isnan(np.asarray(returns)).all()


def test_evaluate_refuses_a_result_too_big(monkeypatch):
    monkeypatch.setenv("QJAX_MEMORY_LIMIT", "1000")
    with pytest.raises(
        ValueError, match="num_episodes=1000 needs about 4 kB.*allows 1 kB"
    ):
        qjax.evaluate(jax.random.key(0), _random_table(0), CONFIG, 1000)


# --- the config's tie-break, and fixed start seeds ---------------------------------

LAKE = qjax.Config(env_id="FrozenLake-v1")
LAKE_ZEROS = jnp.zeros(LAKE.buckets + (LAKE.num_actions,), jnp.float32)


def test_evaluate_breaks_ties_as_the_config_says():
    """On an all-zero table every action ties: "first" always goes left and
    never reaches FrozenLake's goal, "random" is the uniform policy, whose
    exact success probability within the time limit value iteration gives."""
    n = 4096
    assert LAKE.tie_break == "random"  # FrozenLake's default, as it learns
    lowest = qjax.evaluate(
        jax.random.key(0), LAKE_ZEROS, LAKE.replace(tie_break="first"), n
    )
    assert float(jnp.max(lowest)) == 0.0
    uniform = LAKE
    returns = np.asarray(qjax.evaluate(jax.random.key(0), LAKE_ZEROS, uniform, n))
    exact = float(qjax.greedy_value(LAKE_ZEROS, uniform))
    assert 0.005 < exact < 0.05
    # Four standard errors of a Bernoulli mean.
    assert abs(returns.mean() - exact) < 4 * np.sqrt(exact * (1 - exact) / n)
    # The rollout itself follows it (the CLI's render and evaluate use it).
    actions = jax.jit(qjax.rollout)(jax.random.key(3), LAKE_ZEROS, uniform).action
    assert len(set(np.asarray(actions).tolist())) > 1


def test_evaluate_on_fixed_start_seeds():
    """Episode i of ``seeds=`` is the rollout of ``jax.random.key(seeds[i])``,
    whatever the batching, in evaluate and evaluate_summary alike."""
    table = jax.random.normal(jax.random.key(5), LAKE_ZEROS.shape)
    seeds = [7, 0, 42, 2**32 - 1, 7, 123, 9]
    keys = jax.vmap(jax.random.key)(jnp.asarray(seeds, jnp.uint32))
    expected = jax.jit(jax.vmap(lambda k: qjax.rollout(k, table, LAKE)))(keys)
    returns, lengths = jax.jit(
        lambda s: qjax.evaluate(None, table, LAKE, seeds=s, return_lengths=True)
    )(jnp.asarray(seeds, jnp.uint32))
    np.testing.assert_array_equal(returns, expected.reward.sum(axis=-1))
    np.testing.assert_array_equal(lengths, expected.length)
    batched = qjax.evaluate(None, table, LAKE, seeds=np.asarray(seeds), batch_size=3)
    np.testing.assert_array_equal(np.asarray(batched), np.asarray(returns))
    summary = qjax.training.evaluate_summary(
        None, table, LAKE, seeds=seeds, batch_size=2
    )
    assert float(summary.mean_return) == pytest.approx(float(np.mean(returns)))
    assert int(summary.min_length) == int(np.min(lengths))


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"seeds": []}, "seeds=\\[\\]; allowed: a non-empty sequence of ints"),
        ({"seeds": [1, -1]}, "seeds=\\[1, -1\\]"),
        ({"seeds": [0.5]}, "seeds=\\[0.5\\]"),
        ({"seeds": [2**32]}, "4,294,967,295"),
        ({"seeds": [1, 2], "num_episodes": 3}, "num_episodes=3 but 2 seeds"),
        ({"seeds": [1], "key": 0}, "give key or seeds, not both"),
        ({"key": None}, "key=None needs seeds="),
    ],
)
def test_bad_start_seeds_name_the_argument(kwargs, message):
    kwargs = {"key": None, **kwargs}
    with pytest.raises(ValueError, match=message):
        qjax.evaluate(q_table=LAKE_ZEROS, config=LAKE, **kwargs)

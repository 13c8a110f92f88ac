"""qjax.train: shapes, the article's bookkeeping, determinism, chunking, variants."""

from __future__ import annotations

import math

import jax
import jax.numpy as jnp
import numpy as np
import optax
import pytest
from article_reference import article_bounds, bucketize, make_env, rate
from article_reference import solved_episode as reference_solved_episode

import qjax
import qjax.internal
import qjax.training._train

DEFAULT = qjax.Config()
SMALL = qjax.Config(max_episodes=60)
NUM_SEEDS = 32
FLOAT_ATOL = 1e-4
# Q-values approach 1 / (1 - discount) = 100, where float32 rounding differs
# between a vmapped and a single-seed compilation by a few parts in 1e6.
Q_RTOL = 1e-5
PER_EPISODE = ("episode_length", "episode_return", "explore_rate", "learning_rate")
PER_EPISODE += ("streak",)
SCALARS = ("num_episodes", "num_steps", "solved_episode")

train_jit = jax.jit(qjax.train)


def _np(tree):
    return jax.tree.map(np.asarray, jax.device_get(tree))


def _row(result: qjax.TrainResult, i: int) -> qjax.TrainResult:
    return jax.tree.map(lambda x: x[i], result)


def assert_same_run(actual: qjax.TrainResult, expected: qjax.TrainResult) -> None:
    """Identical integers and episode lengths; floats within FLOAT_ATOL."""
    actual, expected = _np(actual), _np(expected)
    for name in ("episode_length", "streak", *SCALARS):
        np.testing.assert_array_equal(
            getattr(actual, name), getattr(expected, name), err_msg=name
        )
    for name in ("q_table", "episode_return", "explore_rate", "learning_rate"):
        np.testing.assert_allclose(
            getattr(actual, name),
            getattr(expected, name),
            rtol=Q_RTOL if name == "q_table" else 0,
            atol=FLOAT_ATOL,
            err_msg=name,
        )


def _raw(x):
    if isinstance(x, jax.Array) and jax.dtypes.issubdtype(x.dtype, jax.dtypes.prng_key):
        return np.asarray(jax.random.key_data(x))
    return np.asarray(x)


def assert_trees_equal(a, b) -> None:
    """Every leaf bitwise equal (typed keys compared by their data)."""
    leaves_a, tree_a = jax.tree.flatten(a)
    leaves_b, tree_b = jax.tree.flatten(b)
    assert tree_a == tree_b
    for x, y in zip(leaves_a, leaves_b, strict=True):
        np.testing.assert_array_equal(_raw(x), _raw(y))


@pytest.fixture(scope="module")
def keys():
    return jax.random.split(jax.random.key(0), NUM_SEEDS)


@pytest.fixture(scope="module")
def batch(keys):
    """The default config over NUM_SEEDS seeds, with one jitted vmap."""
    run = jax.jit(jax.vmap(qjax.train, in_axes=(0, None)))
    return _np(run(keys, DEFAULT))


@pytest.fixture(scope="module")
def small_batch(keys):
    """A config that stops at max_episodes before any seed solves."""
    results = [train_jit(k, SMALL) for k in keys[:6]]
    return _np(jax.tree.map(lambda *xs: jnp.stack(xs), *results))


# --- shapes, dtypes and the article's bookkeeping -------------------------------


def test_shapes_and_dtypes():
    result = train_jit(jax.random.key(0), DEFAULT)
    n = DEFAULT.max_episodes
    expected = {
        "q_table": ((1, 1, 6, 3, 2), jnp.float32),
        "episode_length": ((n,), jnp.int32),
        "episode_return": ((n,), jnp.float32),
        "explore_rate": ((n,), jnp.float32),
        "learning_rate": ((n,), jnp.float32),
        "streak": ((n,), jnp.int32),
        "num_episodes": ((), jnp.int32),
        "num_steps": ((), jnp.int32),
        "solved_episode": ((), jnp.int32),
    }
    assert set(result._fields) == set(expected) | {
        "q_tables",
        "td_error",
        "td_error_abs",
        "algorithm_state",
        "step_reward",
        "step_optimal",
        "value_error",
    }
    # What Q-learning learned is its table, flat over the buckets.
    assert result.algorithm_state.shape == (DEFAULT.num_states, DEFAULT.num_actions)
    np.testing.assert_array_equal(
        result.algorithm_state.reshape(result.q_table.shape), result.q_table
    )
    assert result.q_tables is None  # one table: Q-learning
    assert result.td_error is None and result.td_error_abs is None  # not recorded
    # Nor are per-step records or a prediction's RMS error.
    assert result.step_reward is None and result.step_optimal is None
    assert result.value_error is None
    for name, (shape, dtype) in expected.items():
        value = getattr(result, name)
        assert value.shape == shape, name
        assert value.dtype == dtype, name


def _check_bookkeeping(result: qjax.TrainResult, config: qjax.Config) -> None:
    num = int(result.num_episodes)
    assert 1 <= num <= config.max_episodes
    ran = slice(0, num)
    rest = slice(num, None)
    # Episodes that did not run are zero in every record.
    for name in PER_EPISODE:
        assert np.all(getattr(result, name)[rest] == 0), name
    length = result.episode_length[ran]
    assert np.all(length >= 1) and np.all(length <= config.horizon)
    assert int(result.num_steps) == int(result.episode_length.sum())
    # CartPole pays 1 per step, so an episode's return is its length.
    np.testing.assert_array_equal(result.episode_return, length_as_return(result))

    # The article's schedules, episode by episode.
    episodes = range(num)
    explore = [
        rate(e, config.min_explore_rate, config.max_explore_rate, 25.0)
        for e in episodes
    ]
    learn = [
        rate(e, config.min_learning_rate, config.max_learning_rate, 25.0)
        for e in episodes
    ]
    np.testing.assert_allclose(result.explore_rate[ran], explore, rtol=0, atol=1e-6)
    np.testing.assert_allclose(result.learning_rate[ran], learn, rtol=0, atol=1e-6)

    # The article's streak rule; on CartPole-v0 every episode ends by the env's
    # done (its 200-step limit comes before max_time_steps=250).
    streak, expected = 0, []
    for steps in length:
        streak = streak + 1 if steps - 1 >= config.solved_time else 0
        expected.append(streak)
    np.testing.assert_array_equal(result.streak[ran], expected)

    # The loop stops right after the streak first exceeds streak_to_end, or at
    # max_episodes.
    over = np.flatnonzero(result.streak[ran] > config.streak_to_end)
    if num < config.max_episodes:
        assert result.streak[num - 1] == config.streak_to_end + 1
        np.testing.assert_array_equal(over, [num - 1])
    else:
        assert len(over) == 0 or list(over) == [num - 1]


def length_as_return(result: qjax.TrainResult) -> np.ndarray:
    return result.episode_length.astype(np.float32)


def test_bookkeeping_follows_the_article(batch):
    stopped_early = 0
    for i in range(NUM_SEEDS):
        result = _row(batch, i)
        _check_bookkeeping(result, DEFAULT)
        stopped_early += int(result.num_episodes) < DEFAULT.max_episodes
    # The default config solves: seeds stop by the streak, long before 1,000.
    assert stopped_early >= NUM_SEEDS - 1
    assert np.median(batch.num_episodes) < 400
    # ... and the work is the steps actually taken, not max_episodes * 250.
    assert np.all(batch.num_steps < 0.2 * DEFAULT.max_episodes * 250)


def test_bookkeeping_when_max_episodes_stops_the_run(small_batch):
    np.testing.assert_array_equal(small_batch.num_episodes, SMALL.max_episodes)
    for i in range(len(small_batch.num_episodes)):
        _check_bookkeeping(_row(small_batch, i), SMALL)


def test_solved_episode_matches_gyms_rule(batch):
    solved = 0
    for i in range(NUM_SEEDS):
        result = _row(batch, i)
        ours = int(result.solved_episode)
        rule = int(
            qjax.training.solved_episode(
                result.episode_return, result.num_episodes, 195.0
            )
        )
        reference = reference_solved_episode(
            result.episode_return, int(result.num_episodes), 195.0
        )
        assert ours == rule == reference, i
        solved += ours >= 0
    assert solved >= NUM_SEEDS - 1


def test_solved_episode_is_minus_one_without_a_full_window(small_batch):
    np.testing.assert_array_equal(small_batch.solved_episode, -1)


def test_a_task_without_a_threshold_learns_the_same_and_is_never_solved(batch, keys):
    # The solve rule reads the returns and writes nothing else: leaving it out
    # of a task without a threshold changes no other bit of the run.
    config = DEFAULT.replace(env=DEFAULT.env._replace(threshold=None))
    result = _np(jax.jit(jax.vmap(qjax.train, in_axes=(0, None)))(keys, config))
    assert np.sum(batch.solved_episode >= 0) >= NUM_SEEDS - 1  # with the threshold
    np.testing.assert_array_equal(result.solved_episode, -1)
    for name in result._fields:
        if name != "solved_episode" and getattr(result, name) is not None:
            np.testing.assert_array_equal(
                getattr(result, name), getattr(batch, name), err_msg=name
            )


# --- determinism, jit and vmap ---------------------------------------------------


def test_jit_and_no_jit_agree_and_legacy_keys_work():
    typed = jax.random.key(3)
    legacy = jax.random.PRNGKey(3)
    np.testing.assert_array_equal(jax.random.key_data(typed), legacy)
    # One eager run, with a legacy uint32[2] key: equal to the jitted run with
    # the typed key of the same data.
    eager = qjax.train(legacy, SMALL)
    assert_same_run(train_jit(typed, SMALL), eager)
    assert_trees_equal(train_jit(typed, SMALL), train_jit(typed, SMALL))
    wrapped = jax.random.wrap_key_data(legacy)
    assert_trees_equal(train_jit(wrapped, SMALL), train_jit(typed, SMALL))


def test_legacy_keys_start_like_typed_keys():
    typed = qjax.internal.init_state(jax.random.key(0), SMALL)
    for legacy in (jax.random.PRNGKey(0), np.array([0, 0], np.uint32)):
        assert_trees_equal(qjax.internal.init_state(legacy, SMALL), typed)


def test_vmap_over_keys_reproduces_single_seeds(batch, keys):
    for i in range(NUM_SEEDS):
        assert_same_run(_row(batch, i), train_jit(keys[i], DEFAULT))


def test_different_keys_give_different_runs(batch):
    lengths = {tuple(batch.episode_length[i]) for i in range(NUM_SEEDS)}
    assert len(lengths) == NUM_SEEDS
    assert len(set(batch.num_steps.tolist())) > NUM_SEEDS // 2


@pytest.mark.parametrize(
    "key",
    [
        pytest.param(jnp.zeros((3,), jnp.uint32), id="shape-3"),
        pytest.param(jnp.zeros((2,), jnp.float32), id="float"),
        pytest.param(jnp.zeros((2,), jnp.int32), id="signed-int"),
        pytest.param(jax.random.split(jax.random.key(0), 2), id="batched-typed"),
        pytest.param(jax.random.split(jax.random.PRNGKey(0), 2), id="batched-legacy"),
        pytest.param(0, id="python-int"),
    ],
)
def test_bad_keys_raise(key):
    with pytest.raises(ValueError, match="key"):
        qjax.train(key, SMALL)
    with pytest.raises(ValueError, match="key"):
        jax.jit(qjax.train)(key, SMALL)


@pytest.mark.parametrize("config", [None, {"discount": 0.9}, "CartPole-v0"])
def test_non_config_raises_type_error(config):
    with pytest.raises(TypeError, match="qjax.Config"):
        qjax.train(jax.random.key(0), config)


# --- the loop's pieces: chunks, stopped seeds, summary-only -----------------------

run_chunk_jit = jax.jit(qjax.internal.run_chunk)
finalize_jit = jax.jit(qjax.internal.finalize)
init_jit = jax.jit(qjax.internal.init_state)


@jax.jit
def _train_from(key, q_table, config):
    """qjax.train, but starting from a given Q-table (flat rows)."""
    ts = qjax.internal.init_state(key, config)
    ts = ts._replace(running=ts.running._replace(algorithm_state=q_table))
    return qjax.internal.finalize(qjax.internal.run_until_stopped(ts, config), config)


@jax.jit
def _train_summary_only(key, config):
    ts = qjax.internal.init_state(key, config, record_episodes=False)
    ts = qjax.internal.run_until_stopped(ts, config)
    return ts, qjax.internal.finalize(ts, config)


def _drive(key, config):
    """init_state + run_chunk until stopped; returns (state, chunks run)."""
    ts = init_jit(key, config)
    chunks = 0
    while not bool(ts.running.stopped):
        ts = run_chunk_jit(ts, config)
        chunks += 1
        assert chunks < 10_000
    return ts, chunks


def test_driving_chunks_equals_train_and_stopped_seeds_are_frozen():
    key = jax.random.key(7)
    ts, chunks = _drive(key, DEFAULT)
    expected = train_jit(key, DEFAULT)
    assert_trees_equal(finalize_jit(ts, DEFAULT), expected)
    assert int(qjax.internal.num_episodes_done(ts)) == int(expected.num_episodes)

    # Once stopped, a seed is frozen: more chunks change nothing at all.
    later = ts
    for _ in range(3):
        later = run_chunk_jit(later, DEFAULT)
    assert_trees_equal(later, ts)

    # Work grows with the steps taken: every chunk but the last runs
    # CHUNK_STEPS transitions, unless the seed used up its RESET_POOL episode
    # starts and waited for the next chunk.
    num_steps = int(expected.num_steps)
    num_episodes = int(expected.num_episodes)
    chunk, pool = qjax.training._chunk.CHUNK_STEPS, qjax.training._transition.RESET_POOL
    assert math.ceil(num_steps / chunk) <= chunks
    assert chunks <= math.ceil(num_steps / chunk) + num_episodes // pool + 2
    assert chunks <= math.ceil(num_steps / chunk) + DEFAULT.max_episodes // pool + 2


def test_summary_only_state_gives_the_same_scalars():
    key = jax.random.key(7)
    ts, summary = _train_summary_only(key, DEFAULT)
    assert ts.episode_length is None and ts.episode_returns is None
    full = train_jit(key, DEFAULT)
    for name in ("episode_length", "episode_return", "explore_rate"):
        assert getattr(summary, name) is None, name
    assert summary.learning_rate is None and summary.streak is None
    for name in SCALARS:
        assert int(getattr(summary, name)) == int(getattr(full, name)), name
    np.testing.assert_array_equal(summary.q_table, full.q_table)


@pytest.mark.parametrize(
    ("chunk_steps", "reset_pool"), [(1, 1), (3, 2), (300, 7)], ids=str
)
def test_result_does_not_depend_on_chunk_sizes(monkeypatch, chunk_steps, reset_pool):
    key = jax.random.key(11)
    config = DEFAULT
    expected = train_jit(key, config)
    monkeypatch.setattr(qjax.training._chunk, "CHUNK_STEPS", chunk_steps)
    monkeypatch.setattr(qjax.training._transition, "RESET_POOL", reset_pool)
    # A fresh function, so that jit traces it again under the patched sizes.
    actual = jax.jit(lambda k, c: qjax.train(k, c))(key, config)
    assert_trees_equal(actual, expected)


def test_short_episodes_take_more_starts_per_chunk_with_the_same_result(monkeypatch):
    from qjax.training import _transition

    # Catch's episodes last 9 steps: 8 starts per chunk (more than a tuple
    # pool holds, so the array pool and logs), where long episodes take 3.
    # (Catch is a gymnax task, so its starts come from a pool, not the body.)
    config = qjax.Config(env_id="Catch-bsuite", max_episodes=40)
    assert not _transition.starts_in_body(config, jax.random.key(0))
    chunk = qjax.training._chunk.CHUNK_STEPS
    assert _transition.reset_pool(config, chunk) == 8 > _transition.TUPLE_POOL_MAX
    assert _transition.reset_pool(DEFAULT, chunk) == _transition.RESET_POOL
    assert _transition.reset_pool(DEFAULT.replace(max_time_steps=4), chunk) == 16
    key = jax.random.key(5)
    expected = train_jit(key, config)
    ts, chunks = _drive(key, config)
    assert_trees_equal(finalize_jit(ts, config), expected)
    # No chunk waits: 40 episodes of 9 steps are 6 chunks (and one to stop).
    assert chunks <= math.ceil(int(expected.num_steps) / chunk) + 1
    keys = jax.random.split(key, 3)
    batched = jax.jit(jax.vmap(qjax.train, in_axes=(0, None)))(keys, config)
    assert_trees_equal(qjax.study(key, config, 3), batched)
    # The same bits as with 3 starts per chunk.
    monkeypatch.setattr(_transition, "reset_pool", lambda config, n: 3)
    assert_trees_equal(jax.jit(lambda k, c: qjax.train(k, c))(key, config), expected)


# --- the two bootstrap rules -----------------------------------------------------


def test_textbook_td_target_cuts_the_bootstrap_on_termination():
    q_tm1 = jnp.array([0.5, 2.0], jnp.float32)
    q_t = jnp.array([5.0, 7.0], jnp.float32)
    # Article: r + gamma * max q_t - q_tm1[a] = 1 + 0.99 * 7 - 2.
    article = qjax.algorithms.td_error(q_tm1, 1, 1.0, 0.99, q_t)
    np.testing.assert_allclose(article, 1 + 0.99 * 7 - 2, rtol=1e-6)
    # Textbook after termination: discount 0, target r = 1, error 1 - 2.
    textbook = qjax.algorithms.td_error(q_tm1, 1, 1.0, 0.0, q_t)
    np.testing.assert_allclose(textbook, -1.0, rtol=1e-6)


def test_textbook_bootstrap_trains_and_differs(keys):
    textbook = DEFAULT.replace(bootstrap="textbook")
    result = _np(train_jit(keys[0], textbook))
    article = _np(train_jit(keys[0], DEFAULT))
    _check_bookkeeping(result, textbook)
    assert not np.array_equal(result.q_table, article.q_table)
    assert not np.array_equal(result.episode_length, article.episode_length)


def test_bootstrap_rules_agree_without_discount(keys):
    article = DEFAULT.replace(discount=0.0)
    textbook = article.replace(bootstrap="textbook")
    result = train_jit(keys[1], textbook)
    assert_trees_equal(result, train_jit(keys[1], article))
    # Without a discount the learner only sees the next reward: it never solves.
    assert int(result.num_episodes) == DEFAULT.max_episodes


def _greedy_reference(key, config, q_table, num_episodes):
    """The article's loop with epsilon = 0 in NumPy on Gymnasium's CartPole.

    Episode ``e`` starts where qjax's does: gymnax's reset with the seed's
    ``reset_key`` folded with ``e`` (see ``qjax.internal.TrainState``).
    """
    spec = config.env
    reset_key = qjax.internal.init_state(key, config).reset_key
    env = make_env(config.env_id).unwrapped
    env.reset(seed=0)
    bounds = article_bounds(env)
    q_table = np.array(q_table, np.float64).reshape(config.buckets + (2,))
    lengths = []
    for episode in range(num_episodes):
        lr = rate(episode, config.min_learning_rate, config.max_learning_rate, 25.0)
        obs, state = spec.env.reset_env(
            jax.random.fold_in(reset_key, episode), spec.params
        )
        env.state = np.asarray(
            [state.x, state.x_dot, state.theta, state.theta_dot], np.float64
        )
        env.steps_beyond_terminated = None
        previous = bucketize(np.asarray(obs), bounds, config.buckets)
        for time_step in range(config.max_time_steps):
            action = int(np.argmax(q_table[previous]))
            obs, reward, terminated, _, _ = env.step(action)
            truncated = time_step + 1 >= spec.max_steps
            current = bucketize(obs, bounds, config.buckets)
            discount = config.discount
            if config.bootstrap == "textbook" and terminated:
                discount = 0.0
            target = reward + discount * np.amax(q_table[current])
            index = previous + (action,)
            q_table[index] += lr * (target - q_table[index])
            if terminated or truncated:
                break
            previous = current
        lengths.append(time_step + 1)
    return q_table, np.array(lengths)


@pytest.mark.parametrize("bootstrap", qjax.internal.BOOTSTRAP_MODES)
def test_greedy_updates_match_a_numpy_replica(bootstrap):
    """A hand-written Q-learning loop gives the same table, episode by episode."""
    num_episodes = 6
    config = qjax.Config(
        max_episodes=num_episodes,
        streak_to_end=None,
        bootstrap=bootstrap,
        explore_schedule=optax.constant_schedule(0.0),
    )
    key = jax.random.key(2)
    # A random start table, so that the greedy policy is not trivial.
    q0 = jax.random.uniform(jax.random.key(9), (config.num_states, 2), jnp.float32)
    result = _np(_train_from(key, q0, config))
    q_ref, lengths = _greedy_reference(key, config, q0, num_episodes)
    np.testing.assert_array_equal(result.episode_length, lengths)
    np.testing.assert_allclose(result.q_table, q_ref, rtol=0, atol=1e-5)
    # Each episode ends in a real termination, where the two rules part.
    assert np.all(lengths < 200)


def test_textbook_replica_differs_from_article_replica():
    config = qjax.Config(max_episodes=4, streak_to_end=None)
    q0 = np.random.default_rng(0).uniform(size=(config.num_states, 2))
    key = jax.random.key(2)
    q_article, _ = _greedy_reference(key, config, q0, 4)
    q_textbook, _ = _greedy_reference(key, config.replace(bootstrap="textbook"), q0, 4)
    assert np.abs(q_article - q_textbook).max() > 1e-3


# --- CartPole-v1 and max_time_steps ----------------------------------------------


def test_cartpole_v1_episodes_run_past_200_steps(keys):
    config = qjax.Config(
        env_id="CartPole-v1", max_time_steps=500, solved_time=499, max_episodes=400
    )
    result = _np(train_jit(keys[0], config))
    num = int(result.num_episodes)
    length = result.episode_length[:num]
    assert length.max() > 200
    assert length.max() <= 500
    assert int(result.num_steps) == int(length.sum())
    streak, expected = 0, []
    for steps in length:
        streak = streak + 1 if steps >= 500 else 0
        expected.append(streak)
    np.testing.assert_array_equal(result.streak[:num], expected)


def test_max_time_steps_caps_episodes_and_keeps_the_streak(keys):
    """Episodes cut by max_time_steps (not by the env) leave the streak as it was."""
    # solved_time=9, so that terminations after 10 to 249 steps build a
    # streak that the capped episodes must then leave alone.
    config = qjax.Config(
        env_id="CartPole-v1",
        max_time_steps=250,
        solved_time=9,
        max_episodes=300,
        streak_to_end=None,
    )
    result = _np(train_jit(keys[0], config))
    length = result.episode_length
    assert int(result.num_episodes) == 300
    assert length.max() == 250
    capped = length == 250
    assert capped.sum() >= 10
    streak, expected = 0, []
    for steps in length:
        if steps < 250:  # ended by termination
            streak = streak + 1 if steps - 1 >= config.solved_time else 0
        expected.append(streak)
    np.testing.assert_array_equal(result.streak, expected)
    # The check has teeth: some capped episodes carry a streak > 0 that an
    # increment or a reset would have changed.
    previous = np.concatenate([[0], result.streak[:-1]])
    assert np.any(capped & (previous > 0))


# --- vmap over hyperparameters ---------------------------------------------------


def test_vmap_over_stacked_configs():
    discounts = (0.9, 0.99, 1.0)
    configs = [DEFAULT.replace(discount=d) for d in discounts]
    stacked = qjax.stack_configs(configs)
    key = jax.random.key(4)
    results = jax.jit(jax.vmap(qjax.train, in_axes=(None, 0)))(key, stacked)
    assert results.num_episodes.shape == (3,)
    for j, config in enumerate(configs):
        assert_same_run(_row(results, j), train_jit(key, config))
    assert len({tuple(np.asarray(results.episode_length[j])) for j in range(3)}) == 3

"""Tile coding through the loop (``Config.tilings > 1``).

The loop's accessor turns the tabular updates into linear semi-gradient ones
(Sutton & Barto, 2nd ed., section 10.1): checked against a NumPy
transcription of the book's episodic semi-gradient Sarsa on the same
MountainCar episodes, and for bitwise agreement however the seeds are run.
"""

from __future__ import annotations

import functools

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import qjax
from qjax.algorithms import ArrayTables, Transition, q_learning, sarsa
from qjax.features import tile_rows
from qjax.training import QCells, episode_start, init_state, table_row

# The book's section 10.1 on a small scale: 4 tilings of 4 x 4 tiles,
# semi-gradient Sarsa, alpha 0.5 (0.5 / 4 per weight), epsilon 0, gamma 1;
# short episodes, so that the few compiled programs run in moments.
BOOK = dict(
    env_id="MountainCar-v0",
    buckets=(4, 4),
    tilings=4,
    algorithm="sarsa",
    max_episodes=8,
    max_time_steps=30,
    streak_to_end=None,
    bootstrap="textbook",
    discount=1.0,
    min_explore_rate=0.0,
    max_explore_rate=0.0,
    min_learning_rate=0.5,
    max_learning_rate=0.5,
)


@functools.cache
def _config(**changes) -> qjax.Config:
    return qjax.Config(**{**BOOK, **changes})


TRAIN = jax.jit(qjax.train)


# --- the config and the rows ---------------------------------------------------------


def test_a_tile_coded_table_has_one_block_of_rows_per_tiling():
    config = _config()
    assert config.tiled and not qjax.Config(env_id="MountainCar-v0").tiled
    assert config.num_states == 4 * 5 * 5
    assert config.table_shape == (4, 5, 5, 3)
    assert qjax.Config().table_shape == (1, 1, 6, 3, 2)  # the article's
    obs = jnp.array([-0.5, 0.01], jnp.float32)
    rows = table_row(obs, config)
    assert rows.shape == (4,) and rows.dtype == jnp.int32
    low, high = (
        jnp.asarray(v, jnp.float32)
        for v in (config.env.features.low, config.env.features.high)
    )
    np.testing.assert_array_equal(rows, tile_rows(obs, (4, 4), low, high, 4))
    assert np.all(rows // 25 == np.arange(4))  # tiling j's rows: [25 j, 25 j + 25)
    plain = table_row(obs, qjax.Config(env_id="MountainCar-v0"))
    assert plain.shape == () and plain.dtype == jnp.int32


@pytest.mark.parametrize("tilings", [0, -2, 1.5, "8", None])
def test_tilings_must_be_an_integer_of_at_least_one(tilings):
    with pytest.raises(ValueError, match=r"Config\.tilings=.* must be an integer >= 1"):
        qjax.Config(env_id="MountainCar-v0", tilings=tilings)


def test_a_discrete_task_is_not_tile_coded():
    with pytest.raises(
        ValueError, match=r"Config\.tilings=2: FrozenLake-v1 is Discrete"
    ):
        qjax.Config(env_id="FrozenLake-v1", tilings=2)
    assert qjax.Config(env_id="FrozenLake-v1", tilings=1).table_shape == (16, 4)


# --- the accessor --------------------------------------------------------------------


@pytest.mark.parametrize("tables", [QCells(12, 2, tilings=3), ArrayTables()])
def test_the_accessor_reads_and_writes_a_linear_value(tables):
    q = jnp.arange(24, dtype=jnp.float32).reshape(12, 2) / 8
    s = jnp.array([1, 5, 10], jnp.int32)
    np.testing.assert_array_equal(tables.row(q, s), q[1] + q[5] + q[10])
    # A set moves each active weight by a third of the change.
    new = tables.set(q, s, jnp.int32(1), tables.row(q, s)[1] + 3.0)
    np.testing.assert_array_equal(new - q, jnp.zeros_like(q).at[s, 1].set(1.0))
    unchanged = tables.set_where(q, s, jnp.int32(1), 99.0, jnp.bool_(False))
    np.testing.assert_array_equal(unchanged, q)
    changed = tables.set_where(q, s, jnp.int32(0), 0.0, jnp.bool_(True))
    np.testing.assert_allclose(tables.row(changed, s)[0], 0.0, atol=1e-6)
    # A replacing trace: each active cell 1 / 3, the linear value 1.
    e = tables.set_each(jnp.zeros_like(q), s, jnp.int32(0), 1.0)
    np.testing.assert_array_equal(e, jnp.zeros_like(q).at[s, 0].set(1 / 3))
    np.testing.assert_allclose(tables.row(e, s), [1.0, 0.0], rtol=1e-6)


@pytest.mark.parametrize("one_kernel", [True, False])
def test_set_each_of_a_plain_table_is_set(one_kernel):
    tables = QCells(4, 2, one_kernel=one_kernel)
    q = tables.unpack(jnp.arange(8, dtype=jnp.float32).reshape(4, 2))
    a = tables.pack(tables.set_each(q, jnp.int32(2), jnp.int32(1), 7.0))
    b = tables.pack(tables.set(q, jnp.int32(2), jnp.int32(1), 7.0))
    np.testing.assert_array_equal(a, b)
    assert float(a[2, 1]) == 7.0
    plain = ArrayTables().set_each(jnp.zeros((4, 2)), jnp.int32(3), jnp.int32(0), 2.0)
    assert float(plain[3, 0]) == 2.0 and float(plain.sum()) == 2.0


def _book_update(w, x, rows_t, a_t, alpha, gamma, rule):
    """w += alpha / k * delta * grad q(S, A, w), binary features (section 10.1)."""
    k = len(x["rows"])
    q_t = w[rows_t].sum(axis=0)
    value_t = q_t.max() if rule == "q_learning" else q_t[a_t]
    target = x["r"] + (0.0 if x["terminal"] else gamma) * value_t
    delta = target - w[x["rows"], x["a"]].sum()
    w = w.copy()
    w[x["rows"], x["a"]] += alpha / k * delta
    return w


@pytest.mark.parametrize("rule", ["sarsa", "q_learning"])
def test_the_updates_are_semi_gradient_steps_of_alpha_over_k(rule):
    # 40 random transitions between random tile-coded states of 4 tilings.
    rng = np.random.default_rng(0)
    n, k, per_tiling, actions = 40, 4, 6, 3
    rows = rng.integers(0, per_tiling, (n + 1, k)) + per_tiling * np.arange(k)
    a = rng.integers(0, actions, n + 1)
    r = rng.normal(size=n).astype(np.float32)
    terminal = rng.random(n) < 0.2
    algorithm = sarsa() if rule == "sarsa" else q_learning()

    def step(q, t):
        x = Transition.of(
            s_tm1=jnp.asarray(rows)[t], a_tm1=jnp.asarray(a)[t], r_t=jnp.asarray(r)[t],
            discount_t=jnp.where(jnp.asarray(terminal)[t], 0.0, 0.9),
            s_t=jnp.asarray(rows)[t + 1], a_t=jnp.asarray(a)[t + 1],
            learning_rate=0.3,
        )  # fmt: skip
        return algorithm.update(QCells(k * per_tiling, actions, tilings=k), q, x), None

    w0 = rng.normal(size=(k * per_tiling, actions)).astype(np.float32)
    learned, _ = jax.jit(lambda q: jax.lax.scan(step, q, jnp.arange(n)))(w0)
    w = w0.astype(np.float64)
    for t in range(n):
        x = dict(rows=rows[t], a=a[t], r=float(r[t]), terminal=terminal[t])
        w = _book_update(w, x, rows[t + 1], a[t + 1], 0.3, 0.9, rule)
    np.testing.assert_allclose(learned, w, rtol=1e-5, atol=1e-5)


# --- the loop ------------------------------------------------------------------------


def _book_sarsa(config, key, traces=None, lam=0.8):
    """Section 10.1's pseudocode in NumPy (and section 12.7's Sarsa(lambda)
    with binary features, ``z_i = 1`` or ``z_i += 1`` for each active tile),
    on the loop's own episodes: ``(weights, episode lengths)``.

    The episodes start where the loop's start (``episode_start``) and step
    with the task's step function; the NumPy learner picks its greedy actions
    (ties to the first, epsilon 0) from its own weights, so the two only see
    the same transitions if they learn the same values.
    """
    _, reset_key = jax.random.split(key)
    step = jax.jit(lambda s, a: config.env.step(jax.random.key(0), s, a, 3))
    rows_of = jax.jit(lambda f: table_row(f, config))
    alpha, k = float(config.max_learning_rate), config.tilings
    w = np.zeros((config.num_states, 3), np.float32)
    lengths = []
    for episode in range(config.max_episodes):
        start = episode_start(config, reset_key, jnp.int32(episode))
        env_state, rows = start.env_state, np.asarray(start.state)
        action = int(np.argmax(w[rows].sum(axis=0)))
        z = np.zeros_like(w)
        for t in range(config.max_time_steps):  # noqa: B007 - t is the length
            features, env_state, reward, terminated, truncated = step(
                env_state, jnp.int32(action)
            )
            rows_t = np.asarray(rows_of(features))
            next_action = int(np.argmax(w[rows_t].sum(axis=0)))
            target = float(reward)
            if not bool(terminated):
                target += w[rows_t, next_action].sum()
            delta = target - w[rows, action].sum()
            if traces is None:
                w[rows, action] += np.float32(alpha / k * delta)
            else:
                if traces == "replacing":
                    z[rows, action] = 1.0
                else:
                    z[rows, action] += 1.0
                w += np.float32(alpha / k * delta) * z
                z *= lam  # gamma = 1
            rows, action = rows_t, next_action
            if bool(terminated) or bool(truncated) or t + 1 == config.max_time_steps:
                break
        lengths.append(t + 1)
    return w, lengths


@pytest.mark.parametrize("traces", [None, "replacing", "accumulating"])
def test_the_loop_learns_as_the_books_semi_gradient_sarsa(traces):
    """The loop's weights and episodes are :func:`_book_sarsa`'s."""
    lam = 0.8
    if traces is None:
        config = _config()
    else:
        rule = qjax.algorithms.sarsa_lambda(trace_decay=lam, traces=traces)
        config = _config(algorithm=rule)
    result = TRAIN(jax.random.key(4), config)
    w, lengths = _book_sarsa(config, jax.random.key(4), traces, lam)
    np.testing.assert_array_equal(result.episode_length, lengths)
    assert result.q_table.shape == config.table_shape
    np.testing.assert_allclose(
        np.asarray(result.q_table).reshape(-1, 3), w, rtol=1e-5, atol=1e-5
    )


def test_a_tile_coded_rate_above_one_trains_as_the_book():
    """alpha x tilings = 1.5, within Figure 10.4's sweep and above a plain
    table's limit of 1 (a leaf: the same compiled program as 0.5's).

    Each update then overshoots its target (the value moves 1.5 times the way)
    and rounding grows from step to step: float32 and float64 transcriptions
    part by whole units within these 240 steps. So the loop's episodes are
    compared with the book's, and its weights only for being finite and learned.
    """
    config = _config(min_learning_rate=1.5, max_learning_rate=1.5)
    np.testing.assert_array_equal(config.learning_rates, 1.5)
    result = TRAIN(jax.random.key(4), config)
    w, lengths = _book_sarsa(config, jax.random.key(4))
    np.testing.assert_array_equal(result.episode_length, lengths)
    np.testing.assert_array_equal(result.learning_rate, 1.5)
    q = np.asarray(result.q_table)
    assert np.all(np.isfinite(q)) and np.any(q != 0)


def test_train_jit_and_study_give_the_same_bits():
    # A study runs its seeds as the lanes of one vmap; seed i is train's.
    config = _config()
    key = jax.random.key(1)
    studied = qjax.study(key, config, 3)
    single = TRAIN(jax.random.split(key, 3)[1], config)
    for a, b in zip(jax.tree.leaves(studied), jax.tree.leaves(single), strict=True):
        np.testing.assert_array_equal(a[1], b)
    assert studied.q_table.shape == (3, *config.table_shape)
    assert np.any(np.asarray(studied.q_table) != 0)


def test_a_rollout_acts_greedily_on_the_linear_value():
    config = _config()
    state = init_state(jax.random.key(2), config)
    # Weights with no ties: the greedy policy follows their sums.
    q_table = jax.random.normal(jax.random.key(3), config.table_shape)
    trajectory = jax.jit(qjax.rollout)(jax.random.key(5), q_table, config)
    assert trajectory.state.shape == (config.horizon + 1, config.tilings)
    flat = np.asarray(q_table).reshape(config.num_states, -1)
    length = int(trajectory.length)
    greedy = flat[np.asarray(trajectory.state[:length])].sum(axis=1).argmax(axis=1)
    np.testing.assert_array_equal(trajectory.action[:length], greedy)
    assert state.running.state.shape == (config.tilings,)


def test_a_tile_coded_table_is_drawn_over_a_grid_of_its_features():
    from qjax.rendering._q_table import GREEDY_GID, Q_VALUES_GID, TILED_GRID

    config = _config()
    q_table = jax.random.normal(jax.random.key(3), config.table_shape)
    figure = qjax.plot_q_table(q_table, config)
    images = [im for a in figure.axes for im in a.images]
    panels = [im for im in images if im.get_gid() == Q_VALUES_GID]
    assert len(panels) == 3 and any(im.get_gid() == GREEDY_GID for im in images)
    assert panels[0].get_array().shape == (TILED_GRID, TILED_GRID)


@pytest.mark.slow
def test_mountaincar_tiles_reaches_gyms_threshold():
    """The preset's greedy policies reach -110 on (nearly) every seed; the
    README records 32 seeds, this reduced check (8, other keys) allows one miss."""
    config = qjax.preset("mountaincar-tiles")
    result = qjax.study(jax.random.key(2024), config, 8, summary_only=True)
    evaluate = jax.jit(
        jax.vmap(qjax.evaluate, in_axes=(0, 0, None, None)), static_argnums=3
    )
    keys = jax.random.split(jax.random.key(7), 8)
    means = np.asarray(evaluate(keys, result.q_table, config, 100)).mean(axis=1)
    assert (means >= -110.0).sum() >= 7, np.round(means, 1)


@pytest.mark.parametrize("name", ["min_learning_rate", "max_learning_rate"])
def test_a_learning_rate_above_one_needs_tiles(name):
    """A tile-coded rate may reach 2 (Figures 10.4, 12.10 and 12.11 sweep
    alpha x tilings that far); a plain table's stays in [0, 1]."""
    rates = dict(min_learning_rate=0.5, max_learning_rate=1.5)
    if name == "min_learning_rate":
        rates = dict(min_learning_rate=1.5, max_learning_rate=1.5)
    plain = {**BOOK, "tilings": 1, **rates}
    with pytest.raises(
        ValueError,
        match=rf"^Config\.{name}=1\.5 must be in \[0, 1\] \(a rate up to 2 is"
        r" allowed only with tile coding, tilings > 1\)$",
    ):
        qjax.Config(**plain)
    np.testing.assert_array_equal(_config(**rates).learning_rates[-1], 1.5)
    assert _config(max_learning_rate=2.0).max_learning_rate == 2.0
    with pytest.raises(
        ValueError,
        match=r"^Config\.max_learning_rate=2\.5 must be in \[0, 2\] with tile"
        r" coding \(tilings=4: the rate is tilings x the step of each weight",
    ):
        _config(max_learning_rate=2.5)


@pytest.mark.parametrize("tiled", [False, True])
def test_a_learning_schedule_is_checked_against_the_same_range(tiled):
    config = _config(learning_schedule=lambda episode: 1.5 + 0.0 * episode)
    assert config.learning_schedule is not None
    what = r"in \[0, 2\] with tile coding" if tiled else r"in \[0, 1\]"
    with pytest.raises(
        ValueError,
        match=r"^Config\.learning_schedule returned 2\.5 at episode 0; the rate"
        rf" must be finite and {what}",
    ):
        qjax.Config(
            **{**BOOK, "tilings": 4 if tiled else 1},
            learning_schedule=lambda episode: 2.5 + 0.0 * episode,
        )


@pytest.mark.parametrize("algorithm", ["n_step_sarsa", "dyna_q", "dyna_q_plus"])
def test_algorithms_with_rows_of_their_own_refuse_tiles(algorithm):
    with pytest.raises(ValueError, match=f"Config.tilings=4: {algorithm} keeps table"):
        _config(algorithm=algorithm)

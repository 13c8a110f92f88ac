"""qjax.Config: the article's defaults, immutability, pytree layout, validation."""

from __future__ import annotations

import dataclasses
import functools
import inspect
import math

import jax
import jax.numpy as jnp
import numpy as np
import optax
import pytest
from article_reference import article_bounds, make_env, run_article

import qjax

FLOAT_FIELDS = (
    "discount",
    "min_explore_rate",
    "max_explore_rate",
    "min_learning_rate",
    "max_learning_rate",
    "decay_constant",
)


def test_defaults_are_the_articles_setup():
    config = qjax.Config()
    # The plain reference loop's defaults are the article's constants.
    reference = {
        name: p.default
        for name, p in inspect.signature(run_article).parameters.items()
        if p.default is not inspect.Parameter.empty
    }
    assert reference  # the signature has the constants as keyword defaults
    for name, value in reference.items():
        assert getattr(config, name) == value, name
    # ... and spelled out.
    assert config.env_id == "CartPole-v0"
    assert config.buckets == (1, 1, 6, 3)
    assert (config.max_episodes, config.max_time_steps) == (1000, 250)
    assert (config.streak_to_end, config.solved_time) == (120, 199)
    assert config.discount == 0.99
    assert (config.min_explore_rate, config.max_explore_rate) == (0.01, 1.0)
    assert (config.min_learning_rate, config.max_learning_rate) == (0.1, 0.5)
    assert config.decay_constant == 25.0
    assert config.bootstrap == "article"
    assert config.explore_schedule is None and config.learning_schedule is None
    assert (config.num_states, config.num_actions, config.horizon) == (18, 2, 200)


@pytest.mark.parametrize("env_id", ["CartPole-v0", "CartPole-v1"])
def test_default_bounds_are_the_articles(env_id):
    config = qjax.Config(env_id=env_id)
    bounds = article_bounds(make_env(env_id).unwrapped)
    # Gymnasium's observation space is float32: agree to float32 precision.
    np.testing.assert_allclose(config.obs_low, [lo for lo, _ in bounds], rtol=1e-7)
    np.testing.assert_allclose(config.obs_high, [hi for _, hi in bounds], rtol=1e-7)
    np.testing.assert_array_equal(
        np.float32(config.obs_low), np.float32([lo for lo, _ in bounds])
    )
    # x: twice the 2.4 threshold; theta: twice 12 degrees; the velocities are
    # the article's own +-0.5 and +-50 degrees/s.
    np.testing.assert_allclose(
        config.obs_high, [4.8, 0.5, math.radians(24), math.radians(50)], rtol=1e-7
    )
    assert isinstance(config.obs_low, tuple) and len(config.obs_low) == 4


def test_frozen():
    config = qjax.Config()
    with pytest.raises(dataclasses.FrozenInstanceError):
        config.discount = 0.5
    with pytest.raises(dataclasses.FrozenInstanceError):
        config.buckets = (1, 1, 1, 1)
    assert config.discount == 0.99 and config.buckets == (1, 1, 6, 3)


def test_replace_returns_a_validated_copy():
    config = qjax.Config()
    changed = config.replace(discount=0.5, buckets=(3, 3, 6, 5))
    assert (changed.discount, changed.buckets) == (0.5, (3, 3, 6, 5))
    assert (config.discount, config.buckets) == (0.99, (1, 1, 6, 3))
    assert changed.obs_low == config.obs_low
    assert changed == qjax.Config(discount=0.5, buckets=(3, 3, 6, 5))
    with pytest.raises(ValueError, match="discount"):
        config.replace(discount=1.5)
    with pytest.raises(ValueError, match="buckets"):
        config.replace(buckets=(1, 1, 6))


def test_lists_and_numpy_values_are_accepted():
    config = qjax.Config(
        buckets=[np.int64(1), 1, 6, 3], obs_low=np.array([-1.0, -1, -1, -1])
    )
    assert config.buckets == (1, 1, 6, 3)
    assert all(type(b) is int for b in config.buckets)
    assert len(config.obs_low) == 4
    np.testing.assert_array_equal(config.obs_low, -1.0)


# --- pytree ----------------------------------------------------------------------


def test_leaves_are_the_float_fields():
    config = qjax.Config()
    leaves = jax.tree.leaves(config)
    want = [getattr(config, n) for n in FLOAT_FIELDS]
    want += list(config.obs_low) + list(config.obs_high)
    # ... and the bucket edges derived from the bounds (5 for theta, 2 for omega).
    want += [edge for dim in config.bucket_edges for edge in dim]
    assert len(leaves) == len(want) + 2 == 6 + 8 + 7 + 2
    assert leaves[:-2] == want
    # ... and the per-episode rate tables, as the article's Python floats give
    # them (rounded to float32).
    episodes = np.arange(config.max_episodes)
    explore = np.maximum(0.01, np.minimum(1.0, 1 - np.log10((episodes + 1) / 25)))
    learn = np.maximum(0.1, np.minimum(0.5, 1 - np.log10((episodes + 1) / 25)))
    np.testing.assert_array_equal(leaves[-2], explore.astype(np.float32))
    np.testing.assert_array_equal(leaves[-1], learn.astype(np.float32))
    leaves = leaves[:-2]
    assert all(isinstance(leaf, float) for leaf in leaves)

    # Round trip through flatten / unflatten.
    values, treedef = jax.tree.flatten(config)
    assert jax.tree.unflatten(treedef, values) == config


def test_static_fields_live_in_the_treedef():
    base = jax.tree.structure(qjax.Config())
    # Changing a float leaves the treedef alone ...
    for name in FLOAT_FIELDS:
        other = qjax.Config(**{name: 0.3})
        assert getattr(other, name) == 0.3
        assert jax.tree.structure(other) == base, name
    narrow = qjax.Config(obs_low=(-1.0,) * 4, obs_high=(1.0,) * 4)
    assert jax.tree.structure(narrow) == base
    # ... changing a static field changes it.
    for changes in (
        {"env_id": "CartPole-v1"},
        {"buckets": (1, 1, 6, 4)},
        {"max_episodes": 10},
        {"max_time_steps": 100},
        {"streak_to_end": None},
        {"solved_time": 150},
        {"bootstrap": "textbook"},
        {"explore_schedule": optax.constant_schedule(0.1)},
        {"learning_schedule": optax.constant_schedule(0.1)},
    ):
        assert jax.tree.structure(qjax.Config(**changes)) != base, changes


def test_jit_traces_floats_and_specializes_on_static_fields():
    traces = []

    @jax.jit
    def f(config):
        traces.append(config.buckets)
        assert isinstance(config.discount, jax.core.Tracer)
        return config.discount * config.num_states + config.obs_high[1]

    assert float(f(qjax.Config())) == pytest.approx(0.99 * 18 + 0.5, rel=1e-6)
    assert float(f(qjax.Config(discount=0.5))) == pytest.approx(9.5, rel=1e-6)
    assert len(traces) == 1  # a new float does not retrace
    assert float(f(qjax.Config(buckets=(1, 1, 6, 4)))) == pytest.approx(24.26)
    assert traces == [(1, 1, 6, 3), (1, 1, 6, 4)]


def test_a_config_can_be_built_under_jit_from_traced_floats():
    @jax.jit
    def f(discount, low):
        config = qjax.Config(discount=discount, obs_low=(low, -0.5, -0.4, -0.8))
        return config.discount + config.obs_low[0]

    assert float(f(0.5, -1.0)) == pytest.approx(-0.5)


# --- stacking configs for vmap ---------------------------------------------------


@functools.cache
def _sweep():
    configs = [
        qjax.Config(max_episodes=20, discount=0.9),
        qjax.Config(max_episodes=20, discount=0.99, max_learning_rate=0.3),
    ]
    stacked = qjax.stack_configs(configs)
    key = jax.random.key(3)
    batched = jax.jit(jax.vmap(qjax.train, in_axes=(None, 0)))(key, stacked)
    train = jax.jit(qjax.train)
    singles = [train(key, c) for c in configs]
    return configs, stacked, jax.device_get(batched), jax.device_get(singles)


def test_stack_configs_stacks_the_leaves():
    configs, stacked, _, _ = _sweep()
    assert isinstance(stacked, qjax.Config)
    assert jax.tree.structure(stacked) == jax.tree.structure(configs[0])
    np.testing.assert_allclose(stacked.discount, [0.9, 0.99])
    np.testing.assert_allclose(stacked.max_learning_rate, [0.5, 0.3])
    tables = {id(stacked.explore_rates), id(stacked.learning_rates)}
    for leaf in jax.tree.leaves(stacked):
        if id(leaf) in tables:  # one rate per config and episode
            assert np.shape(leaf) == (2, configs[0].max_episodes)
        else:
            assert np.shape(leaf) == (2,)


def test_vmap_over_stacked_configs_equals_separate_runs():
    _, _, batched, singles = _sweep()
    for i, single in enumerate(singles):
        for name, value in single._asdict().items():
            if value is None:  # q_tables, for one-table algorithms
                assert getattr(batched, name) is None
                continue
            np.testing.assert_allclose(
                getattr(batched, name)[i], value, rtol=1e-6, atol=1e-7, err_msg=name
            )
        assert int(single.num_episodes) == 20
    # The sweep changed something: different Q-tables and learning rates.
    assert not np.allclose(singles[0].q_table, singles[1].q_table)
    np.testing.assert_allclose(batched.learning_rate[:, 0], [0.5, 0.3])


@pytest.mark.parametrize(
    ("changes", "field"),
    [
        ({"buckets": (1, 1, 6, 4)}, "buckets"),
        ({"max_episodes": 10}, "max_episodes"),
        ({"env_id": "CartPole-v1"}, "env_id"),
        ({"bootstrap": "textbook"}, "bootstrap"),
        ({"streak_to_end": None}, "streak_to_end"),
        ({"explore_schedule": optax.constant_schedule(0.1)}, "explore_schedule"),
    ],
)
def test_stack_configs_rejects_differing_static_fields(changes, field):
    with pytest.raises(ValueError, match=field):
        qjax.stack_configs([qjax.Config(), qjax.Config(**changes)])


def test_stack_configs_rejects_empty_and_non_configs():
    with pytest.raises(ValueError):
        qjax.stack_configs([])
    with pytest.raises(ValueError):
        qjax.stack_configs([qjax.Config(), {"discount": 0.5}])


# --- validation ------------------------------------------------------------------

NAN = float("nan")


@pytest.mark.parametrize(
    ("field", "value", "extra"),
    [
        ("buckets", (1, 0, 6, 3), {}),
        ("buckets", (0, 0, 0, 0), {}),
        ("buckets", (1, 1, 6), {}),
        ("buckets", (1, 1, 6, 3, 1), {}),
        ("buckets", (1, 1, 6.0, 3), {}),
        ("buckets", (1, 1, "6", 3), {}),
        ("buckets", (1, 1, True, 3), {}),
        ("buckets", 6, {}),
        ("max_episodes", 0, {}),
        ("max_episodes", -1, {}),
        ("max_episodes", 1.5, {}),
        ("max_episodes", True, {}),
        ("max_time_steps", 0, {}),
        ("max_time_steps", 2.0, {}),
        ("streak_to_end", -1, {}),
        ("streak_to_end", 1.5, {}),
        ("solved_time", -1, {}),
        ("solved_time", 1.5, {}),
        ("discount", -0.1, {}),
        ("discount", 1.5, {}),
        ("discount", NAN, {}),
        ("discount", "0.9", {}),
        ("discount", None, {}),
        ("min_explore_rate", 0.5, {"max_explore_rate": 0.2}),
        ("min_learning_rate", 0.4, {"max_learning_rate": 0.3}),
        ("min_explore_rate", -0.01, {}),
        ("max_explore_rate", 1.5, {}),
        ("min_learning_rate", -0.1, {}),
        ("max_learning_rate", 2.0, {}),
        ("max_learning_rate", NAN, {}),
        ("decay_constant", 0.0, {}),
        ("decay_constant", -25.0, {}),
        ("obs_low", (1.0, 2.0, 3.0), {}),
        ("obs_high", (1.0, 2.0, 3.0, 4.0, 5.0), {}),
        ("obs_low", (0.0, -0.5, -0.4, -0.8), {"obs_high": (0.0, 0.5, 0.4, 0.8)}),
        ("obs_low", (1.0, -0.5, -0.4, -0.8), {"obs_high": (0.0, 0.5, 0.4, 0.8)}),
        ("obs_low", (NAN, -0.5, -0.4, -0.8), {}),
        ("obs_high", (4.8, float("inf"), 0.4, 0.8), {}),
        ("env_id", "CartPole-v9", {}),
        ("env_id", "LunarLander-v3", {}),
        ("env_id", None, {}),
        ("bootstrap", "foo", {}),
        ("explore_schedule", 0.5, {}),
        ("learning_schedule", "fast", {}),
    ],
)
def test_invalid_values_raise_naming_field_and_value(field, value, extra):
    with pytest.raises(ValueError) as excinfo:
        qjax.Config(**{field: value}, **extra)
    message = str(excinfo.value)
    assert field in message
    # The bad value: for a bound, the offending entry is enough.
    shown = [repr(value), str(value)]
    if field.startswith("obs_") and len(value) == 4:
        shown += [repr(v) for v in value]
    assert any(s in message for s in shown), message


@pytest.mark.parametrize(
    "changes",
    [
        {"buckets": (1, 1, 1, 1)},
        {"max_episodes": 1, "max_time_steps": 1},
        {"streak_to_end": 0, "solved_time": 0},
        {"streak_to_end": None},
        {"discount": 0.0},
        {"discount": 1.0},
        {"min_explore_rate": 0.3, "max_explore_rate": 0.3},
        {"min_learning_rate": 0.0, "max_learning_rate": 1.0},
        {"decay_constant": 1e-3},
        {"bootstrap": "textbook"},
        {"explore_schedule": optax.linear_schedule(1.0, 0.0, 10)},
        {"learning_schedule": lambda episode: 0.1 * jnp.ones_like(episode)},
    ],
)
def test_edge_values_are_accepted(changes):
    config = qjax.Config(**changes)
    for name, value in changes.items():
        assert getattr(config, name) == value


def test_every_built_in_task_has_its_learners_settings_in_one_table():
    from qjax._defaults import TASK_DEFAULTS

    usable = []
    for env_id in qjax.registered_envs():
        try:
            adapter = qjax.envs.env_adapter(env_id)
        except ValueError:  # refused: a table cannot hold it
            continue
        usable.append(env_id)
        # The adapter holds facts about the task, not the learner's choices.
        assert adapter.defaults == {}, env_id
        config = qjax.Config(env_id=env_id)
        for name, value in TASK_DEFAULTS[env_id].items():
            assert getattr(config, name) == value, (env_id, name)
    assert set(TASK_DEFAULTS) == set(usable)


@pytest.mark.parametrize(
    ("changes", "match"),
    [
        (
            {"explore_schedule": lambda e: jnp.full((3,), 0.1)},
            r"explore_schedule.*\(3,\)",
        ),
        ({"learning_schedule": lambda e: jnp.ones(2)}, r"learning_schedule.*\(2,\)"),
        (
            {"explore_schedule": lambda e: 5.0},
            r"explore_schedule returned 5.0.*\[0, 1\]",
        ),
        ({"learning_schedule": lambda e: -1.0}, r"learning_schedule returned -1.0"),
        ({"learning_schedule": lambda e: jnp.nan}, r"learning_schedule returned nan"),
        ({"learning_schedule": lambda e: 1.5}, r"learning_schedule.*\[0, 1\]"),
        ({"explore_schedule": lambda e: e > 3}, r"explore_schedule.*dtype bool"),
        ({"learning_schedule": lambda e: 1 / 0}, r"learning_schedule failed.*Zero"),
        # Every episode is checked, and the first bad one named: a schedule
        # that goes wrong late, or at one episode only.
        (
            {"learning_schedule": lambda e: 0.5 - e / 1500.0},
            r"returned -0\.000666.* at episode 751;",
        ),
        (
            {"learning_schedule": lambda e: jnp.where(e == 137, jnp.nan, 0.1)},
            r"learning_schedule returned nan at episode 137;",
        ),
        # One vmap cannot batch (Python control flow) is called episode by episode.
        (
            {"explore_schedule": lambda e: 0.1 if e < 50 else 2.0},
            r"explore_schedule returned 2\.0 at episode 50;",
        ),
    ],
)
def test_schedules_are_checked_at_construction(changes, match):
    with pytest.raises(ValueError, match=match):
        qjax.Config(**changes)


@pytest.mark.parametrize("field", ["discount", "min_learning_rate", "decay_constant"])
def test_an_array_float_field_is_refused_unless_the_config_is_stacked(field):
    with pytest.raises(ValueError, match=rf"Config.{field} has shape \(2,\)"):
        qjax.Config(**{field: np.full(2, 0.3)})
    stacked = qjax.stack_configs([qjax.Config(discount=d) for d in (0.9, 0.99)])
    again = stacked.replace(discount=np.asarray([0.5, 0.6], np.float32))
    np.testing.assert_allclose(again.discount, [0.5, 0.6])


# --- sizes up front ----------------------------------------------------------------


def test_config_refuses_a_table_memory_cannot_hold():
    with pytest.raises(
        ValueError,
        match=r"Config\.buckets=\(1000, 1000, 1000, 1000\).*1,000,000,000,000 rows"
        r".*must fit",
    ):
        qjax.Config(buckets=(1000,) * 4)


def test_config_refuses_counters_beyond_int32():
    with pytest.raises(
        ValueError, match=r"Config\.max_episodes=10000000000.*2,147,483,647"
    ):
        qjax.Config(max_episodes=10**10)
    with pytest.raises(ValueError, match=r"Config\.max_time_steps"):
        qjax.Config(max_time_steps=2**31)


def test_config_sizes_follow_the_memory_limit(monkeypatch):
    monkeypatch.setenv("QJAX_MEMORY_LIMIT", "100000")
    with pytest.raises(
        ValueError,
        match=r"Config\.max_episodes=20000 needs about 160 kB"
        r".*QJAX_MEMORY_LIMIT allows 100 kB",
    ):
        qjax.Config(max_episodes=20_000)
    with pytest.raises(
        ValueError, match=r"Config\.buckets=\(1, 1, 100, 200\).*20,000 rows x 2 actions"
    ):
        qjax.Config(buckets=(1, 1, 100, 200))
    # Tile coded, the tilings multiply the rows: the error names them.
    with pytest.raises(
        ValueError,
        match=r"Config\.tilings=1000 with Config\.buckets=\(1, 1, 6, 3\) makes"
        r" a table of 112,000 rows.*use fewer tilings or buckets",
    ):
        qjax.Config(tilings=1000)
    qjax.Config(max_episodes=3000)
    for value in ("lots", "inf", "1e400", "nan", "-1"):
        monkeypatch.setenv("QJAX_MEMORY_LIMIT", value)
        with pytest.raises(ValueError, match=f"QJAX_MEMORY_LIMIT={value!r} must be"):
            qjax.Config()


def test_numpy_and_jax_scalars_are_accepted_where_a_number_is():
    for value in (np.float32(-150.0), jnp.float32(-150.0), np.int64(-150)):
        config = qjax.Config(env_id="Acrobot-v1", streak_return=value)
        assert config.streak_return == -150.0 and type(config.streak_return) is float
    with pytest.raises(ValueError, match="Config.streak_return=True must be"):
        qjax.Config(streak_return=True)
    with pytest.raises(ValueError, match="Config.streak_return=array"):
        qjax.Config(streak_return=np.ones(2))


@pytest.mark.parametrize("integer", [jnp.int32, np.int64])
def test_numpy_and_jax_integers_are_accepted_where_an_int_is(integer):
    config = qjax.Config(
        env_id="CartPole-v1",
        max_episodes=integer(30),
        max_time_steps=integer(50),
        max_total_steps=integer(900),
        streak_to_end=integer(5),
        solved_time=integer(40),
        buckets=(integer(1), 1, integer(6), 3),
        tilings=integer(1),
        time_limit=integer(100),
    )
    held = {
        name: getattr(config, name)
        for name in (
            "max_episodes",
            "max_time_steps",
            "max_total_steps",
            "streak_to_end",
            "solved_time",
            "tilings",
            "time_limit",
        )
    }
    assert held == dict(
        max_episodes=30,
        max_time_steps=50,
        max_total_steps=900,
        streak_to_end=5,
        solved_time=40,
        tilings=1,
        time_limit=100,
    )
    # Held as Python ints: a JAX scalar would not hash in the tree definition.
    assert all(type(v) is int for v in (*held.values(), *config.buckets))
    assert config.buckets == (1, 1, 6, 3)
    assert qjax.algorithms.n_step_sarsa(n=integer(3)).name == "n_step_sarsa(n=3)"
    planning = qjax.algorithms.dyna_q(planning_steps=integer(3))
    assert planning.name == "dyna_q(planning_steps=3)"


@pytest.mark.parametrize(
    "value", [True, jnp.bool_(True), 3.0, jnp.float32(3.0), jnp.ones(2, jnp.int32)]
)
def test_integer_fields_refuse_bools_floats_and_arrays(value):
    with pytest.raises(ValueError, match=r"Config\.max_episodes=.* must be an integer"):
        qjax.Config(max_episodes=value)
    with pytest.raises(ValueError, match=r"Config\.tilings=.* must be an integer"):
        qjax.Config(env_id="CartPole-v1", tilings=value)
    with pytest.raises(ValueError, match=r"n_step_sarsa: n=.* must be an integer"):
        qjax.algorithms.n_step_sarsa(n=value)


# --- the parts --------------------------------------------------------------------


def test_a_config_is_composed_of_its_parts_and_gives_them_back():
    """Config.of(task, algorithm, features, schedules, budget) is the same
    value as the flat keywords, and each part comes back as a value."""
    steady = optax.constant_schedule(0.2)
    parts = dict(
        features=qjax.Features(buckets=(1, 1, 6, 5)),
        schedules=qjax.Schedules(learning_schedule=steady),
        budget=qjax.Budget(max_episodes=40, streak_to_end=None),
    )
    composed = qjax.Config.of("CartPole-v0", "sarsa", discount=0.95, **parts)
    flat = qjax.Config(
        env_id="CartPole-v0", algorithm="sarsa", buckets=(1, 1, 6, 5),
        learning_schedule=steady, max_episodes=40, streak_to_end=None,
        discount=0.95,
    )  # fmt: skip
    assert composed == flat
    assert jax.tree.structure(composed) == jax.tree.structure(flat)
    assert composed.features == qjax.Features(
        buckets=(1, 1, 6, 5), tilings=1, obs_low=flat.obs_low, obs_high=flat.obs_high
    )
    assert composed.budget.max_episodes == 40 and composed.budget.solved_time == 199
    assert composed.schedules.learning_schedule is steady
    # A part taken from one config builds another.
    again = qjax.Config.of("CartPole-v0", budget=composed.budget)
    assert (again.max_episodes, again.streak_to_end) == (40, None)
    # The article's config, composed of its own parts, keeps its bits.
    article = qjax.Config()
    rebuilt = qjax.Config.of(
        article.env, article.algorithm, features=article.features,
        schedules=article.schedules, budget=article.budget,
    )  # fmt: skip
    np.testing.assert_array_equal(rebuilt.explore_rates, article.explore_rates)
    assert rebuilt == article


def test_parts_given_badly_are_refused_naming_them():
    with pytest.raises(ValueError, match="max_episodes given twice"):
        qjax.Config.of(budget=qjax.Budget(max_episodes=5), max_episodes=6)
    with pytest.raises(ValueError, match="features=.* must be a qjax.Features"):
        qjax.Config.of(features=qjax.Budget())
    # Each field is still checked by the config, and named as its field.
    with pytest.raises(ValueError, match="Config.tilings=0"):
        qjax.Config.of(features=qjax.Features(tilings=0))

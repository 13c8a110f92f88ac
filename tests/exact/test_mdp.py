"""The built-in tasks' exact models, against Gymnasium's own tables and sampling."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import qjax
from qjax.exact import make_mdp, tabulate

MODELLED = (
    "FrozenLake-v1",
    "FrozenLake8x8-v1",
    "FrozenLake-misc",
    "CliffWalking-v1",
    "FourRooms-misc",
    "DeepSea-bsuite",
)


def _gymnasium_tables(env):
    """Gymnasium's ``P[s][a]`` as dense (S, A, S) probabilities and rewards."""
    n_s, n_a = env.observation_space.n, env.action_space.n
    p = np.zeros((n_s, n_a, n_s))
    r = np.zeros((n_s, n_a, n_s))
    terminal = np.zeros(n_s, bool)
    for s in range(n_s):
        for a in range(n_a):
            for prob, nxt, reward, done in env.unwrapped.P[s][a]:
                p[s, a, nxt] += prob
                r[s, a, nxt] += prob * reward
                if done and nxt != s:
                    terminal[nxt] = True
    r = np.divide(r, p, out=np.zeros_like(r), where=p > 0)
    return p, r, terminal


@pytest.mark.parametrize(
    "env_id, map_name",
    [("FrozenLake-v1", "4x4"), ("FrozenLake8x8-v1", "8x8"), ("FrozenLake-misc", "4x4")],
)
def test_frozen_lake_equals_gymnasium_P(env_id, map_name):
    import gymnasium

    env = gymnasium.make("FrozenLake-v1", map_name=map_name, is_slippery=True)
    p, r, terminal = _gymnasium_tables(env)
    model = qjax.mdp(env_id)
    assert model.transitions.shape == p.shape
    # Float64, the 1/3 slips to the last bits (Gymnasium adds up to 2/3).
    assert model.transitions.dtype == model.rewards.dtype == np.float64
    assert model.initial.dtype == np.float64
    live = ~terminal
    np.testing.assert_allclose(model.transitions[live], p[live], rtol=0, atol=1e-15)
    np.testing.assert_allclose(
        np.asarray(model.rewards)[live] * (p[live] > 0), r[live], rtol=0, atol=1e-15
    )
    np.testing.assert_array_equal(model.terminal, terminal)
    start = np.zeros(p.shape[0])
    start[0] = 1.0
    np.testing.assert_array_equal(model.initial, start)


def test_cliff_walking_equals_gymnasium_P():
    import gymnasium

    env = gymnasium.make("CliffWalking-v1")
    p, r, _ = _gymnasium_tables(env)
    model = qjax.mdp("CliffWalking-v1")
    # Gymnasium tabulates the cliff's cells too; they cannot be stood in.
    standable = np.r_[np.arange(37)]
    np.testing.assert_allclose(model.transitions[standable], p[standable], atol=0)
    np.testing.assert_allclose(
        np.asarray(model.rewards)[standable] * (p[standable] > 0), r[standable]
    )
    expected_terminal = np.zeros(48, bool)
    expected_terminal[37:] = True  # the cliff (never stood in) and the goal
    np.testing.assert_array_equal(model.terminal, expected_terminal)
    assert float(model.initial[36]) == 1.0
    # A step into the cliff: back to the start, -100.
    assert float(model.transitions[36, 1, 36]) == 1.0
    assert float(model.rewards[36, 1, 36]) == -100.0


@pytest.mark.parametrize(
    "env_id", ["FrozenLake-v1", "FrozenLake-misc", "FourRooms-misc", "DeepSea-bsuite"]
)
def test_slippery_models_match_sampled_steps(env_id):
    """qjax's sampled steps from the start have the model's frequencies."""
    adapter = qjax.envs.env_adapter(env_id)
    model = qjax.mdp(env_id)
    _, state = adapter.reset(jax.random.key(0))
    start = int(np.argmax(model.initial))
    n = 20_000

    def sample(key, action):
        row, _, _, _, _ = adapter.step(key, state, action, adapter.num_actions)
        return row

    keys = jax.random.split(jax.random.key(1), n)
    for action in range(adapter.num_actions):
        rows = np.asarray(jax.jit(jax.vmap(sample, (0, None)))(keys, action))
        freq = np.bincount(rows, minlength=model.num_states) / n
        expected = np.asarray(model.transitions[start, action])
        # 5 standard errors of a frequency of n draws.
        se = np.sqrt(expected * (1 - expected) / n)
        assert np.all(np.abs(freq - expected) <= 5 * se + 1e-9), (action, freq)


def _gymnax_states(env_id):
    """gymnax's own environment, a batch of its states (one per cell a step
    can start from) and each state's table row, written here from gymnax's
    state fields."""
    import gymnax

    env, params = gymnax.make(env_id)
    if env_id == "FrozenLake-misc":
        tiles = np.asarray(env.desc).reshape(-1)
        cells = np.flatnonzero((tiles != 2) & (tiles != 3))  # not a hole or goal
        states = env.reset_env(jax.random.key(0), params)[1].replace(
            position=jnp.asarray(cells, jnp.int32),
            time=jnp.zeros(cells.size, jnp.int32),
        )
        return env, params, states, lambda s: s.position
    if env_id == "FourRooms-misc":
        cells = np.argwhere(np.asarray(env.env_map))
        goal = np.asarray(env.goal_fixed)
        cells = cells[np.any(cells != goal, axis=1)]
        states = env.reset_env(jax.random.key(0), params)[1]
        states = states.replace(
            pos=jnp.asarray(cells, jnp.int32),
            goal=jnp.broadcast_to(states.goal, (len(cells), 2)),
            time=jnp.zeros(len(cells), jnp.int32),
        )
        return env, params, states, lambda s: s.pos[..., 0] * 13 + s.pos[..., 1]
    assert env_id == "DeepSea-bsuite"
    start = env.reset_env(jax.random.key(0), params)[1]
    cells = np.arange(64)
    states = jax.tree.map(
        lambda leaf: jnp.broadcast_to(leaf, (64, *jnp.shape(leaf))), start
    ).replace(row=jnp.asarray(cells // 8), column=jnp.asarray(cells % 8))
    return env, params, states, lambda s: s.row * 8 + s.column


@pytest.mark.parametrize(
    "env_id", ["FrozenLake-misc", "FourRooms-misc", "DeepSea-bsuite"]
)
def test_models_match_gymnax_own_sampled_steps(env_id):
    """From every cell a step starts from, under every action, gymnax's own
    environment (which qjax's task no longer steps) lands in each row with
    the model's probability and pays the model's reward."""
    env, params, states, row_of = _gymnax_states(env_id)
    model = qjax.mdp(env_id)
    n = 4_000

    def sample(key, state, action):
        _, after, reward, done, _ = env.step_env(key, state, action, params)
        return row_of(after), reward, done

    by_action = jax.vmap(
        jax.vmap(jax.vmap(sample, (0, None, None)), (None, 0, None)), (None, None, 0)
    )
    keys = jax.random.split(jax.random.key(5), n)
    actions = jnp.arange(model.num_actions)
    rows, rewards, dones = (
        np.asarray(x) for x in jax.jit(by_action)(keys, states, actions)
    )  # (A, cells, n)
    starts = np.asarray(row_of(states))
    for a in range(model.num_actions):
        for c, s in enumerate(starts):
            freq = np.bincount(rows[a, c], minlength=model.num_states) / n
            expected = np.asarray(model.transitions[s, a])
            se = np.sqrt(expected * (1 - expected) / n)
            assert np.all(np.abs(freq - expected) <= 5 * se + 1e-9), (s, a, freq)
            paid = np.asarray(model.rewards)[s, a, rows[a, c]]
            np.testing.assert_allclose(rewards[a, c], paid, rtol=1e-6, atol=1e-7)
            np.testing.assert_array_equal(
                dones[a, c], np.asarray(model.terminal)[rows[a, c]]
            )


def test_four_rooms_and_deep_sea_structure():
    import gymnax

    rooms = qjax.mdp("FourRooms-misc")
    open_cells = np.asarray(gymnax.make("FourRooms-misc")[0].env_map).reshape(-1)
    goal = 8 * 13 + 9
    assert bool(rooms.terminal[goal])
    np.testing.assert_array_equal(
        np.asarray(rooms.terminal), ~open_cells | (np.arange(169) == goal)
    )
    # From the start (4, 1), "up" succeeds with 1 - 4/9 + 1/9 = 2/3.
    start = 4 * 13 + 1
    assert float(rooms.initial[start]) == 1.0
    np.testing.assert_allclose(
        float(rooms.transitions[start, 0, 3 * 13 + 1]), 2 / 3, rtol=1e-15
    )

    sea = qjax.mdp("DeepSea-bsuite")
    assert sea.transitions.shape == (72, 2, 72)
    assert set(np.unique(np.asarray(sea.transitions))) <= {0.0, 1.0}
    np.testing.assert_array_equal(np.asarray(sea.terminal), np.arange(72) >= 64)
    # Always taking the env's "right" action reaches the treasure: 1 - 0.01.
    env, params = gymnax.make("DeepSea-bsuite")
    mapping = np.asarray(env.reset_env(jax.random.key(0), params)[1].action_mapping)
    right = np.zeros(72, np.int32)
    right[:64] = mapping.reshape(-1)
    value = qjax.policy_value(sea, jnp.asarray(right), 1.0, 8)
    # gymnax pays its move cost, 0.01 / 8, in float32; the model holds what
    # the environment pays.
    np.testing.assert_allclose(float(sea.initial @ value), 0.99, rtol=1e-7)


def test_mdp_refuses_tasks_without_a_model():
    with pytest.raises(
        ValueError, match="CartPole-v0 has no known finite model.*FrozenLake-v1"
    ):
        qjax.mdp("CartPole-v0")
    with pytest.raises(ValueError, match="Nope-v0"):
        qjax.mdp("Nope-v0")


def test_make_mdp_checks_its_arrays():
    p = np.zeros((2, 1, 2))
    p[0, 0, 1] = 1.0
    good = make_mdp(p, np.zeros((2, 1)), np.array([False, True]), [1.0, 0.0])
    # The terminal state loops on itself with no reward.
    assert float(good.transitions[1, 0, 1]) == 1.0
    with pytest.raises(ValueError, match=r"transitions has shape \(2, 2\)"):
        make_mdp(np.zeros((2, 2)), 0, [False, False], [1, 0])
    bad = p.copy()
    bad[0, 0, 1] = 0.5
    with pytest.raises(ValueError, match=r"transitions\[0, 0\] sums to 0.5"):
        make_mdp(bad, np.zeros((2, 1)), np.array([False, True]), [1.0, 0.0])
    with pytest.raises(ValueError, match="initial must be non-negative and sum to 1"):
        make_mdp(p, np.zeros((2, 1)), np.array([False, True]), [0.5, 0.0])
    with pytest.raises(ValueError, match="terminal has shape"):
        make_mdp(p, np.zeros((2, 1)), np.array([0, 1]), [1.0, 0.0])
    with pytest.raises(ValueError, match="rewards has shape"):
        make_mdp(p, np.zeros((3,)), np.array([False, True]), [1.0, 0.0])


def test_tabulate_refuses_a_random_step_and_unlisted_rows():
    def noisy(key, state, action):
        return state, jax.random.normal(key), False

    with pytest.raises(ValueError, match="depends on its key"):
        tabulate(
            noisy, jnp.arange(2), [0, 1], num_states=2, num_actions=1, initial=[1, 0]
        )

    def walk(key, state, action):
        return state + 1, 0.0, False

    with pytest.raises(ValueError, match="row 2 is reached without ending"):
        tabulate(
            walk, jnp.arange(2), [0, 1], num_states=3, num_actions=1, initial=[1, 0, 0]
        )


def test_a_user_env_registers_its_model():
    import gymnax

    adapter = qjax.envs.env_adapter("FrozenLake-misc")
    try:
        qjax.register_env(
            "ModelledLake-v0",
            lambda: gymnax.make("FrozenLake-misc"),
            model=adapter.model,
        )
        np.testing.assert_array_equal(
            qjax.mdp("ModelledLake-v0").transitions,
            qjax.mdp("FrozenLake-misc").transitions,
        )
    finally:
        qjax.envs.unregister_env("ModelledLake-v0")
    with pytest.raises(ValueError, match="model=3 must be a function"):
        qjax.register_env(
            "BadModel-v0", lambda: gymnax.make("FrozenLake-misc"), model=3
        )


@pytest.mark.parametrize("env_id", MODELLED)
def test_every_model_has_one_state_per_table_row(env_id):
    adapter = qjax.envs.env_adapter(env_id)
    model = qjax.mdp(env_id)
    assert model.num_states == adapter.features.n
    assert model.num_actions == adapter.num_actions
    assert model.transitions.dtype == np.float64
    np.testing.assert_allclose(np.asarray(model.transitions).sum(-1), 1.0, atol=1e-14)

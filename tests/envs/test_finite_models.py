"""Finite models as tasks: from_mdp, Gymnasium's toy text read from P (Taxi,
FrozenLake on any map), Sutton & Barto's grid worlds.

* from_mdp samples its MDP: next-state frequencies of many vmapped steps
  within a few standard errors of ``P``, rewards ``rewards[s, a, s']``, the
  episode ending in terminal states and truncated at the time limit; bad MDPs
  are refused with a ValueError naming the field.
* Taxi, step for step against Gymnasium's own ``step`` from every (state,
  action); its action mask against Gymnasium's; its start distribution.
* A slippery random FrozenLake map: next-state frequencies of the adapter's
  steps and of Gymnasium's ``step`` both within a few standard errors of
  Gymnasium's ``P``.
* The exact optimum against value iteration written here in NumPy on
  Gymnasium's ``P``; FrozenLake's standard threshold only where the map's
  optimum within its time limit reaches it; the windy gridworld's 15 steps,
  the Dyna maze's 14.
* Blackjack's exact model: policy values against Gymnasium's own Blackjack
  played many hands (sab and natural rules), a policy that hits on a natural
  included (Gymnasium draws a card), the optimum (-0.0431 under sab) against
  a plain recursion written here.
* Short trainings on Taxi and the windy gridworld under jit(vmap(train));
  Taxi's seed as jit(train) gives it.
"""

from __future__ import annotations

import copy
import functools

import gymnasium
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from gymnasium.envs.toy_text.frozen_lake import generate_random_map

import qjax
from qjax.envs import _blackjack_model as bj
from qjax.envs import _gymnasium, _sutton_barto
from qjax.envs._gymnasium import variant_id
from qjax.rundir._rundir import config_to_json

NEW_IDS = (
    "Taxi-v3",
    "Taxi-v4",
    "WindyGridworld-sutton-barto",
    "DynaMaze-sutton-barto",
    "BlockingMaze-sutton-barto",
    "ShortcutMaze-sutton-barto",
)


def _states(adapter, rows):
    """The adapter's environment states at ``rows`` (a batch), clock at 0."""
    _, template = adapter.reset(jax.random.key(0))
    rows = jnp.asarray(rows, jnp.int32)
    state = jax.tree.map(lambda x: jnp.broadcast_to(x, rows.shape + x.shape), template)
    state = state.replace(row=rows)
    if hasattr(state, "legal_action_mask"):
        state = state.replace(legal_action_mask=adapter.params.legal[rows])
    return state


def _step_many(adapter, rows, actions, key):
    """One step from each ``(rows[i], actions[i])``, each with its own key."""
    keys = jax.random.split(key, len(rows))
    step = jax.vmap(lambda k, s, a: adapter.step(k, s, a, adapter.num_actions))
    row, _, reward, terminated, truncated = jax.jit(step)(
        keys, _states(adapter, rows), jnp.asarray(actions, jnp.int32)
    )
    return np.asarray(row), np.asarray(reward), np.asarray(terminated)


def _random_mdp(seed=0, num_states=5, num_actions=3):
    rng = np.random.default_rng(seed)
    p = rng.dirichlet(np.ones(num_states), size=(num_states, num_actions))
    p[p < 0.1] = 0.0  # some impossible transitions
    p /= p.sum(-1, keepdims=True)
    rewards = rng.normal(size=(num_states, num_actions, num_states))
    terminal = np.zeros(num_states, bool)
    terminal[-1] = True
    initial = np.r_[0.5, 0.5, np.zeros(num_states - 2)]
    return qjax.envs.make_mdp(p, rewards, terminal, initial)


def _within(freq, prob, count, sigmas=5.0):
    """Frequencies from ``count`` draws within ``sigmas`` standard errors."""
    err = np.sqrt(prob * (1 - prob) / count) + 1.0 / count
    assert np.all(np.abs(freq - prob) <= sigmas * err), np.max(np.abs(freq - prob))


# --- from_mdp -----------------------------------------------------------------------


def test_from_mdp_samples_its_transitions_and_rewards():
    model = _random_mdp()
    task = qjax.envs.from_mdp(model, env_id="test/random-mdp", time_limit=7)
    assert task.features == qjax.envs.Discrete(5) and task.num_actions == 3
    assert task.model(task) is not None and qjax.mdp(task).num_states == 5
    samples = 2000
    rows, actions = np.divmod(np.arange(4 * 3), 3)  # the non-terminal states
    rows, actions = np.repeat(rows, samples), np.repeat(actions, samples)
    next_row, reward, terminated = _step_many(task, rows, actions, jax.random.key(1))
    np.testing.assert_allclose(
        reward, model.rewards[rows, actions, next_row], rtol=1e-6, atol=1e-6
    )
    np.testing.assert_array_equal(terminated, model.terminal[next_row])
    counts = np.zeros((5, 3, 5))
    np.add.at(counts, (rows, actions, next_row), 1)
    _within(counts[:4] / samples, model.transitions[:4], samples)
    # The start: states 0 and 1, half and half.
    starts = jax.vmap(task.reset)(jax.random.split(jax.random.key(2), 4000))[0]
    _within(np.bincount(np.asarray(starts), minlength=5) / 4000, model.initial, 4000)


def test_from_mdp_truncates_at_the_time_limit():
    p = np.zeros((2, 1, 2))
    p[:, 0, 0] = 1.0  # stays in 0 forever
    model = qjax.envs.make_mdp(p, np.zeros((2, 1)), [False, True], [1.0, 0.0])
    task = qjax.envs.from_mdp(model, env_id="test/forever", time_limit=3)
    _, state = task.reset(jax.random.key(0))
    for t in range(3):
        _, state, _, terminated, truncated = task.step(
            jax.random.key(t), state, jnp.int32(0), 1
        )
        assert not bool(terminated) and bool(truncated) == (t == 2)


def test_from_mdp_steps_are_pure_functions_of_the_key():
    task = qjax.envs.from_mdp(_random_mdp(), env_id="test/random-mdp")
    _, state = task.reset(jax.random.key(0))
    keys = jax.random.split(jax.random.key(3), 64)
    step = jax.vmap(lambda k: task.step(k, state, jnp.int32(1), 3)[0])
    first, again = np.asarray(jax.jit(step)(keys)), np.asarray(step(keys))
    np.testing.assert_array_equal(first, again)
    assert len(set(first.tolist())) > 1  # the keys do matter


def _with(array, index, value):
    array = np.array(array)
    array[index] = value
    return array


def _bad(**changes):
    model = _random_mdp()._asdict()
    model.update(changes)
    return qjax.envs.MDP(**model)


@pytest.mark.parametrize(
    ("mdp", "options", "match"),
    [
        (_bad(transitions=np.ones((5, 3))), {}, r"transitions has shape \(5, 3\)"),
        (_bad(rewards=np.zeros((5, 2))), {}, r"rewards has shape \(5, 2\)"),
        (
            _bad(transitions=np.full((5, 3, 5), 0.3)),
            {},
            r"transitions\[0, 0\] sums to 1.5",
        ),
        (_bad(terminal=np.zeros(5)), {}, "terminal has shape .* dtype float64"),
        (_bad(initial=np.full(5, 0.5)), {}, "initial must be non-negative and sum"),
        (_bad(initial=np.eye(5)[4]), {}, "initial puts probability on terminal"),
        (_random_mdp(), {"legal_actions": np.ones((5, 2), bool)}, "legal_actions has"),
        (
            _random_mdp(),
            {"legal_actions": np.eye(5, 3, dtype=bool)},
            "legal_actions allows no action in row 3",
        ),
        ("not an MDP", {}, "mdp is str; expected a qjax.envs.MDP"),
        # NaN passes a sum's tolerance and a sign test: refused by name and index.
        (_bad(initial=[np.nan, 0, 1, 0, 0]), {}, r"initial\[0\]=nan"),
        (
            _bad(transitions=_with(_random_mdp().transitions, (2, 1, 3), np.nan)),
            {},
            r"transitions has 1 non-finite value .*transitions\[2, 1, 3\]=nan",
        ),
        (
            _bad(rewards=_with(_random_mdp().rewards, (1, 0, 4), np.inf)),
            {},
            r"rewards\[1, 0, 4\]=inf",
        ),
        (_random_mdp(), {"window": 0}, r"window=0 must be an integer >= 1"),
        (_random_mdp(), {"window": -3}, r"window=-3 must be an integer >= 1"),
        (_random_mdp(), {"window": 2.5}, r"window=2.5 must be an integer >= 1"),
        (
            _random_mdp(),
            {"time_limit": 2**40},
            r"time_limit=1099511627776 must be"
            r" an integer in \[1, 2,147,483,647\]",
        ),
        (_random_mdp(), {"time_limit": 0}, r"time_limit=0 must be an integer in"),
        (_random_mdp(), {"threshold": np.nan}, r"threshold=nan must be a finite"),
        (_random_mdp(), {"threshold": "high"}, r"threshold='high' must be a finite"),
    ],
)
def test_bad_mdps_are_refused_naming_the_field(mdp, options, match):
    with pytest.raises(ValueError, match=match):
        qjax.envs.from_mdp(mdp, env_id="test/bad", **options)


def test_from_mdp_takes_numpy_and_jax_scalars_for_its_numbers():
    task = qjax.envs.from_mdp(
        _random_mdp(),
        env_id="test/scalars",
        time_limit=jnp.int32(7),
        window=np.int64(5),
        threshold=jnp.float32(0.5),
    )
    assert (task.time_limit, task.window, task.threshold) == (7, 5, 0.5)
    assert type(task.time_limit) is int and type(task.window) is int


def _lake_with(change):
    """Gymnasium's FrozenLake with ``change(unwrapped)`` applied to a copy of P."""
    env = gymnasium.make("FrozenLake-v1")
    env.unwrapped.P = copy.deepcopy(env.unwrapped.P)
    change(env.unwrapped)
    return env


def _set(s, a, k, entry):
    def change(inner):
        inner.P[s][a][k] = entry

    return change


def test_a_gymnax_task_stepped_from_its_model_keeps_the_task():
    """stepped_from_model keeps the id, limits, solve rule and drawing, takes
    the model's rows, and refuses a task without a model (or with hidden
    states) naming it."""
    import gymnax

    from qjax.envs._finite import stepped_from_model

    env, params = gymnax.make("FrozenLake-misc")
    blind = qjax.envs.from_gymnax(
        "test/Blind-v0", env, params, threshold=0.7, score="success",
        terminated="a hole or the goal", description="a lake",
    )  # fmt: skip
    where = r"stepped_from_model\('test/Blind-v0'\)"
    with pytest.raises(ValueError, match=f"{where}: the task has no finite model"):
        stepped_from_model(blind)
    lake = qjax.mdp("FrozenLake-misc")
    with pytest.raises(ValueError, match=f"{where}: its model hides states"):
        stepped_from_model(
            blind._replace(model=lambda _: lake._replace(observed=np.arange(16)))
        )
    sighted = blind._replace(model=lambda _: lake)
    for field, value in (
        ("restarts", True),
        ("optimal_actions", lambda state: np.ones(4, bool)),
        ("legal_actions", lambda state: np.ones(4, bool)),
        ("continuous_action", (-1.0, 1.0)),
    ):
        with pytest.raises(ValueError, match=f"{where}: the task sets {field}"):
            stepped_from_model(sighted._replace(**{field: value}))
    drawing = qjax.envs.env_adapter("FrozenLake-misc").drawing
    sighted = sighted._replace(drawing=drawing, episode_steps=7.8)
    sighted = sighted._replace(defaults={"discount": 0.9})
    task = stepped_from_model(sighted, state_name="cell")
    assert type(task.env).__name__ == "FiniteEnv"
    assert task.features == qjax.envs.Discrete(16, "cell")
    kept = (
        "env_id", "time_limit", "threshold", "window", "score", "terminated",
        "description", "drawing", "episode_steps", "defaults",
    )  # fmt: skip
    assert [getattr(task, f) for f in kept] == [getattr(sighted, f) for f in kept]
    np.testing.assert_array_equal(qjax.mdp(task).transitions, lake.transitions)
    # The built-in FrozenLake-misc is that task, under gymnax's own limits.
    builtin = qjax.envs.env_adapter("FrozenLake-misc")
    assert builtin.time_limit == int(params.max_steps_in_episode) == 100
    assert type(builtin.env).__name__ == "FiniteEnv"


@pytest.mark.parametrize(
    ("change", "match"),
    [
        # Read as an int64 table, 1.7 used to become state 1.
        (
            _set(3, 1, 0, (1 / 3, 1.7, 0.0, False)),
            r"P\[3\]\[1\]\[0\]=\(.*, 1\.7, "
            r".*\): next_state=1\.7 must be an integer in \[0, 16\)",
        ),
        (_set(3, 1, 0, (np.nan, 2, 0.0, False)), r"P\[3\]\[1\]\[0\]=.*prob=nan"),
        (_set(3, 1, 1, (1 / 3, 7, np.nan, False)), r"P\[3\]\[1\]\[1\]=.*reward=nan"),
        (
            _set(3, 1, 2, (1 / 3, 7, 0.0)),
            r"P\[3\]\[1\]\[2\]=.* is a tuple of 3;"
            r" expected a 4-tuple \(prob, next_state, reward, terminated\)",
        ),
        (_set(0, 2, 0, (1 / 3, 1, 0.0, "no")), r"P\[0\]\[2\]\[0\]=.*terminated="),
        (
            lambda inner: setattr(
                inner, "initial_state_distrib", np.r_[np.nan, np.zeros(15)]
            ),
            r"from_gymnasium_toy_text\('FrozenLake-v1'\): initial_state_distrib has"
            r" 1 non-finite value .*initial_state_distrib\[0\]=nan",
        ),
    ],
)
def test_a_bad_gymnasium_table_is_refused_naming_the_entry(change, match):
    env = _lake_with(change)
    with pytest.raises(ValueError, match=match) as error:
        qjax.envs.from_gymnasium_toy_text(env)
    assert "\n" not in str(error.value)


def test_cliff_walking_read_from_p_is_the_built_in_model():
    ours = qjax.envs.mdp_of_gymnasium(gymnasium.make("CliffWalking-v1"))
    for name, x, y in zip(ours._fields, ours, qjax.mdp("CliffWalking-v1"), strict=True):
        np.testing.assert_array_equal(x, y, name)


def test_toy_text_without_p_is_refused():
    with pytest.raises(ValueError, match="has no unwrapped.P"):
        qjax.envs.mdp_of_gymnasium(gymnasium.make("Blackjack-v1"))
    with pytest.raises(ValueError, match="fickle_passenger=True"):
        qjax.envs.from_gymnasium_toy_text(
            gymnasium.make("Taxi-v4", fickle_passenger=True)
        )


def test_a_variant_names_its_options_and_the_default_keeps_its_id():
    def task(gym_id, **options):
        return qjax.envs.from_gymnasium_toy_text(gymnasium.make(gym_id, **options))

    slippery = task("CliffWalking-v1", is_slippery=True)
    assert slippery.env_id == "CliffWalking-v1[is_slippery=True]"
    assert task("CliffWalking-v1").env_id == "CliffWalking-v1"
    # Naming an option at its default value makes the default task.
    assert task("CliffWalking-v1", is_slippery=False).env_id == "CliffWalking-v1"
    rainy = task("Taxi-v4", is_rainy=True, rainy_probability=0.5)
    assert rainy.env_id == "Taxi-v4[is_rainy=True,rainy_probability=0.5]"
    assert variant_id(gymnasium.make("Taxi-v4", render_mode="ansi")) == "Taxi-v4"
    # What a run directory records of a variant is its own id.
    assert config_to_json(qjax.Config(env=slippery))["env_id"] == slippery.env_id
    assert slippery.model(slippery).transitions[36, 1].max() < 1.0  # it slips


# --- Taxi ---------------------------------------------------------------------------


@pytest.fixture(scope="module")
def taxi():
    env = gymnasium.make("Taxi-v4")
    env.reset(seed=0)
    yield qjax.envs.env_adapter("Taxi-v4"), env.unwrapped
    env.close()


def test_taxi_is_gymnasiums(taxi):
    adapter, gym_taxi = taxi
    assert (adapter.features.n, adapter.num_actions) == (500, 6)
    assert adapter.time_limit == 200 and adapter.threshold == 8.0
    assert qjax.envs.env_adapter("Taxi-v3").time_limit == 200
    model = qjax.mdp("Taxi-v4")
    np.testing.assert_array_equal(model.initial, gym_taxi.initial_state_distrib)
    assert np.count_nonzero(model.initial) == 300


def test_taxi_steps_as_gymnasium_steps_from_every_state_and_action(taxi):
    adapter, gym_taxi = taxi
    model = qjax.mdp("Taxi-v4")
    rows, actions = np.divmod(np.arange(500 * 6), 6)
    keep = ~model.terminal[rows]
    rows, actions = rows[keep], actions[keep]
    expected = []
    for s, a in zip(rows.tolist(), actions.tolist(), strict=True):
        gym_taxi.s = s
        s_next, r, terminated, _, info = gym_taxi.step(a)
        expected.append((s_next, r, terminated))
    next_row, reward, terminated = _step_many(adapter, rows, actions, jax.random.key(0))
    want = np.array(expected, dtype=np.float64)
    np.testing.assert_array_equal(next_row, want[:, 0])
    np.testing.assert_array_equal(reward, want[:, 1])
    np.testing.assert_array_equal(terminated, want[:, 2].astype(bool))
    # The mask the next state carries is Gymnasium's info["action_mask"].
    states = _states(adapter, next_row)
    masks = np.asarray(jax.vmap(adapter.legal_actions)(states))
    gym_masks = np.stack([gym_taxi.action_mask(s) for s in next_row.tolist()])
    np.testing.assert_array_equal(masks, gym_masks.astype(bool))


def test_taxi_action_mask_is_gymnasiums(taxi):
    adapter, gym_taxi = taxi
    table = qjax.envs.legal_action_table(adapter)
    assert table.shape == (500, 6) and table.dtype == np.bool_
    gym_table = np.stack([gym_taxi.action_mask(s) for s in range(500)])
    np.testing.assert_array_equal(table, gym_table.astype(bool))
    _, info = gymnasium.make("Taxi-v4").reset(seed=5)
    starts, states = jax.vmap(adapter.reset)(jax.random.split(jax.random.key(0), 50))
    masks = np.asarray(jax.vmap(adapter.legal_actions)(states))
    np.testing.assert_array_equal(masks, gym_table[np.asarray(starts)].astype(bool))
    assert info["action_mask"].shape == (6,)


def test_taxi_starts_uniformly_over_gymnasiums_starts(taxi):
    adapter, gym_taxi = taxi
    count = 30_000
    starts = jax.jit(jax.vmap(adapter.reset))(
        jax.random.split(jax.random.key(1), count)
    )
    freq = np.bincount(np.asarray(starts[0]), minlength=500) / count
    assert set(np.flatnonzero(freq)) <= set(
        np.flatnonzero(gym_taxi.initial_state_distrib)
    )
    _within(freq, gym_taxi.initial_state_distrib, count)


def _numpy_value_iteration(P, num_states, num_actions, initial, horizon):
    """Finite-horizon undiscounted value iteration on Gymnasium's P itself."""
    v = np.zeros(num_states)
    for _ in range(horizon):
        q = np.zeros((num_states, num_actions))
        for s in range(num_states):
            for a in range(num_actions):
                q[s, a] = sum(
                    p * (r + (0.0 if done else v[s2])) for p, s2, r, done in P[s][a]
                )
        v = q.max(axis=1)
    return float(initial @ v)


def test_taxi_optimum_is_numpy_value_iteration_on_gymnasiums_table(taxi):
    _, gym_taxi = taxi
    best = qjax.optimum("Taxi-v4")
    # An exact 200 steps is more than an optimal episode ever needs (at most
    # about 20), so 40 iterations already give the optimum.
    numpy = _numpy_value_iteration(
        gym_taxi.P, 500, 6, gym_taxi.initial_state_distrib, 40
    )
    assert best.value == pytest.approx(numpy, abs=1e-9)
    assert best.value == pytest.approx(7.93, abs=0.005)


def test_greedy_policy_acts_over_taxis_legal_actions(taxi):
    adapter, _ = taxi
    config = qjax.Config(env_id="Taxi-v4")
    # Illegal actions keep the zeros they start with; legal ones are negative.
    q = np.where(qjax.envs.legal_action_table(adapter), -1.0, 0.0)
    probs = np.asarray(qjax.exact.greedy_policy(q.astype(np.float32), config))
    assert np.all(probs[~qjax.envs.legal_action_table(adapter)] == 0.0)


# --- FrozenLake on any map ------------------------------------------------------------


def test_frozen_lake_on_the_4x4_map_is_frozen_lake_v1():
    lake = qjax.envs.frozen_lake()
    ours, builtin = qjax.mdp(lake), qjax.mdp("FrozenLake-v1")
    for name, x, y in zip(ours._fields, ours, builtin, strict=True):
        np.testing.assert_array_equal(x, y, name)
    assert lake.time_limit == 100 and lake.threshold == 0.70
    assert lake.drawing == qjax.envs.env_adapter("FrozenLake-v1").drawing
    eight = qjax.envs.frozen_lake(map_name="8x8")
    assert eight.time_limit == 200 and eight.threshold == 0.85


def test_frozen_lake_sets_gymnasiums_threshold_only_where_it_is_reachable():
    from gymnasium.envs.toy_text.frozen_lake import MAPS

    # The 8x8 map given as desc gets FrozenLake-v1's 100 steps, as
    # gymnasium.make("FrozenLake-v1", desc=...) does: at best 0.64 < 0.85.
    short = qjax.envs.frozen_lake(desc=MAPS["8x8"])
    assert short.time_limit == 100 and short.threshold is None
    assert qjax.optimum(short).value == pytest.approx(0.6407, abs=5e-5)
    long = qjax.envs.frozen_lake(desc=MAPS["8x8"], time_limit=200)
    assert long.threshold == 0.85 and qjax.optimum(long).value > 0.85
    assert qjax.envs.frozen_lake(time_limit=10).threshold is None
    assert qjax.envs.frozen_lake(desc=MAPS["8x8"], threshold=0.85).threshold == 0.85
    # The envs' own backward induction is qjax.optimum's value.
    for task in (short, qjax.envs.frozen_lake(map_name=None, size=5, seed=3)):
        assert _gymnasium.best_return_within(
            qjax.mdp(task), task.time_limit
        ) == pytest.approx(qjax.optimum(task).value, abs=1e-12)


def test_frozen_lake_takes_gymnasiums_arguments():
    desc = ["SFF", "FHF", "FFG"]
    lake = qjax.envs.frozen_lake(desc=desc, is_slippery=False)
    assert lake.env_id == "FrozenLake-v1[SFF/FHF/FFG],not-slippery"
    assert qjax.optimum(lake).value == 1.0  # deterministic: always reachable
    assert lake.drawing.tiles == tuple(desc) and lake.threshold is None
    config = qjax.Config(env=lake)
    assert config.bootstrap == "textbook" and config.max_time_steps == 100
    with pytest.raises(ValueError, match="map_name='5x5'"):
        qjax.envs.frozen_lake(map_name="5x5")
    with pytest.raises(ValueError, match="rows of S, F, H and G"):
        qjax.envs.frozen_lake(desc=["SXG"])


def test_random_slippery_lake_samples_as_gymnasium_steps():
    desc = generate_random_map(size=5, p=0.8, seed=4)
    lake = qjax.envs.frozen_lake(map_name=None, size=5, p=0.8, seed=4)
    assert lake.drawing.tiles == tuple(desc)
    env = gymnasium.make("FrozenLake-v1", desc=desc, is_slippery=True)
    env.reset(seed=0)
    gym_lake = env.unwrapped
    model = qjax.envs.mdp_of_gymnasium(env)
    np.testing.assert_array_equal(qjax.mdp(lake).transitions, model.transitions)
    open_rows = np.flatnonzero(~model.terminal)
    pairs = [(s, a) for s in open_rows.tolist() for a in range(4)]
    samples = 300
    rows = np.repeat([s for s, _ in pairs], samples)
    actions = np.repeat([a for _, a in pairs], samples)
    gym_next, gym_reward = [], []
    for s, a in zip(rows.tolist(), actions.tolist(), strict=True):
        gym_lake.s = s
        s_next, r, *_ = gym_lake.step(a)
        gym_next.append(s_next)
        gym_reward.append(r)
    next_row, reward, terminated = _step_many(lake, rows, actions, jax.random.key(2))
    n = model.num_states
    for sampled in (next_row, np.asarray(gym_next)):
        counts = np.zeros((n, 4, n))
        np.add.at(counts, (rows, actions, sampled), 1)
        _within(counts[open_rows] / samples, model.transitions[open_rows], samples)
    np.testing.assert_array_equal(reward, model.rewards[rows, actions, next_row])
    np.testing.assert_array_equal(terminated, model.terminal[next_row])
    best = qjax.optimum(lake).value
    numpy = _numpy_value_iteration(
        gym_lake.P, n, 4, gym_lake.initial_state_distrib, 100
    )
    assert best == pytest.approx(numpy, abs=1e-9)
    env.close()


# --- Sutton & Barto -------------------------------------------------------------------


def test_new_ids_are_registered_with_their_drawings():
    assert set(NEW_IDS) <= set(qjax.registered_envs())
    for env_id in NEW_IDS[2:]:
        drawing = qjax.rendering.drawing_of(qjax.envs.env_adapter(env_id))
        assert drawing.grid is not None, env_id


def test_windy_gridworld_takes_15_steps():
    best = qjax.optimum("WindyGridworld-sutton-barto")
    assert best.value == -15.0 and best.horizon is None
    # Follow the optimal policy from the start: 15 steps to the goal.
    moves = _sutton_barto.grid_moves(
        _sutton_barto.WINDY_TILES, _sutton_barto.WINDY_WIND
    )
    policy = np.asarray(best.solution.policy)
    cell, steps = 30, 0
    while cell != 37:
        cell, steps = moves[cell, policy[cell]], steps + 1
    assert steps == 15


def test_windy_gridworld_wind_pushes_up():
    moves = _sutton_barto.grid_moves(
        _sutton_barto.WINDY_TILES, _sutton_barto.WINDY_WIND
    )
    right = 1
    assert moves[3 * 10 + 2, right] == 3 * 10 + 3  # no wind in column 2
    assert moves[3 * 10 + 3, right] == 2 * 10 + 4  # wind 1 in column 3
    assert moves[3 * 10 + 6, right] == 1 * 10 + 7  # wind 2 in column 6
    assert moves[0 * 10 + 6, right] == 0 * 10 + 7  # the top edge stops it


def test_dyna_maze_shortest_path_is_14_steps():
    best = qjax.optimum("DynaMaze-sutton-barto", discount=0.95)
    assert best.value == pytest.approx(0.95**13)
    assert qjax.optimum("DynaMaze-sutton-barto").value == 1.0


@pytest.mark.parametrize(
    ("env_id", "switch", "cell", "before", "after"),
    [
        # Blocking: (4, 8) up is open first, then walled; (4, 0) the reverse.
        ("BlockingMaze-sutton-barto", 1000, 4 * 9 + 8, 3 * 9 + 8, 4 * 9 + 8),
        ("BlockingMaze-sutton-barto", 1000, 4 * 9 + 0, 4 * 9 + 0, 3 * 9 + 0),
        # Shortcut: (4, 8) up opens at step 3000.
        ("ShortcutMaze-sutton-barto", 3000, 4 * 9 + 8, 4 * 9 + 8, 3 * 9 + 8),
    ],
)
def test_changing_mazes_move_their_wall_on_the_clock(
    env_id, switch, cell, before, after
):
    adapter = qjax.envs.env_adapter(env_id)
    up = jnp.int32(0)
    state = _states(adapter, np.int32(cell))
    for time, expected in ((switch - 1, before), (switch, after)):
        row, _, reward, terminated, _ = adapter.step(
            jax.random.key(0), state.replace(time=jnp.int32(time)), up, 4
        )
        assert int(row) == expected and float(reward) == 0.0 and not bool(terminated)


def test_changing_mazes_send_the_agent_back_to_the_start():
    adapter = qjax.envs.env_adapter("BlockingMaze-sutton-barto")
    assert adapter.model is None and adapter.time_limit == 3000
    state = _states(adapter, np.int32(1 * 9 + 8))  # below the goal
    row, state, reward, terminated, truncated = adapter.step(
        jax.random.key(0), state, jnp.int32(0), 4
    )
    assert int(row) == 5 * 9 + 3 and float(reward) == 1.0
    # The goal terminates the book's episode; the task restarts itself.
    assert bool(terminated) and adapter.restarts and int(state.time) == 1
    assert not bool(truncated)
    state = state.replace(time=jnp.int32(2999))
    truncated = adapter.step(jax.random.key(0), state, jnp.int32(1), 4)[-1]
    assert bool(truncated)


# --- training -----------------------------------------------------------------------


@pytest.mark.parametrize(
    ("env_id", "rows", "actions", "check_single"),
    [("Taxi-v4", 500, 6, True), ("WindyGridworld-sutton-barto", 70, 4, False)],
)
def test_short_training_works_under_jit_and_vmap(env_id, rows, actions, check_single):
    config = qjax.Config(env_id=env_id, max_episodes=4, max_time_steps=40)
    keys = jax.random.split(jax.random.key(0), 2)
    batched = jax.jit(jax.vmap(qjax.train, in_axes=(0, None)))(keys, config)
    assert batched.q_table.shape == (2, rows, actions)
    assert np.all(np.asarray(batched.num_episodes) == 4)
    assert np.any(np.asarray(batched.q_table) != 0.0)
    if check_single:  # one compile more: Taxi's, the masked path
        single = jax.jit(qjax.train)(keys[1], config)
        for name, x, y in zip(single._fields, single, batched, strict=True):
            if x is not None:
                np.testing.assert_array_equal(np.asarray(x), np.asarray(y)[1], name)


# --- Blackjack's exact model --------------------------------------------------------


def _stick_on(threshold: int) -> np.ndarray:
    """The policy that hits below ``threshold`` and sticks from it, per row."""
    totals = np.arange(bj.NUM_ROWS) // 20 + bj.MIN_SUM
    return np.where(totals < threshold, bj.HIT, bj.STICK).astype(np.int32)


def _gymnasium_returns(policy, hands, *, sab, natural, seed=0):
    """Returns of ``hands`` hands of Gymnasium's own Blackjack under ``policy``."""
    env = gymnasium.make("Blackjack-v1", sab=sab, natural=natural).unwrapped
    obs, _ = env.reset(seed=seed)
    returns = np.zeros(hands)
    for hand in range(hands):
        obs, _ = env.reset()
        done = False
        while not done:
            row = bj.row_of(obs[0], obs[1], obs[2])
            obs, reward, done, _, _ = env.step(int(policy[row]))
            returns[hand] += reward
    return returns


@pytest.mark.parametrize(("sab", "natural"), [(True, False), (False, True)])
def test_blackjack_model_values_policies_as_gymnasium_plays_them(sab, natural):
    model = bj.blackjack_mdp(sab=sab, natural=natural)
    policy = _stick_on(20)  # Sutton & Barto's Example 5.1 policy
    exact = float(model.start_value(qjax.exact.policy_value(model, policy, 1.0)))
    hands = 8000
    returns = _gymnasium_returns(policy, hands, sab=sab, natural=natural)
    error = returns.std() / np.sqrt(hands)
    assert abs(returns.mean() - exact) < 4 * error, (returns.mean(), exact)


def _hits_on_soft_21(model) -> np.ndarray:
    """The model's optimal policy, except that it hits on every soft 21 (a
    natural shows as one)."""
    policy = np.asarray(qjax.exact.value_iteration(model, 1.0).policy).copy()
    policy[[bj.row_of(21, d, 1) for d in range(1, 11)]] = bj.HIT
    return policy


def test_blackjack_hit_on_a_natural_draws_a_card_as_gymnasium_does():
    """Blackjack-v1's rules (sab): hitting on a natural draws a card in
    Gymnasium, so the policy forfeits the natural's +1. Gymnasium's own game
    is dealt naturals (its player hand set to an ace and a ten after the
    deal, the dealer's cards left as dealt) and played to the end; the
    model's value of a natural under the policy is within a few standard
    errors of it (scoring the hit as a stick gave 0.95, 36 errors off)."""
    model = bj.blackjack_mdp(sab=True)
    policy = _hits_on_soft_21(model)
    v = qjax.exact.policy_value(model, policy, 1.0)
    naturals = [bj.row_of(bj.NATURAL_SUM, d, 1) for d in range(1, 11)]
    exact = float(bj.CARD_PROBS @ v[naturals])  # the dealer's showing card
    env = gymnasium.make("Blackjack-v1").unwrapped
    env.reset(seed=0)
    hands = 2000
    returns = np.zeros(hands)
    for hand in range(hands):
        env.reset()
        env.player = [1, 10]
        obs, done = env._get_obs(), False
        while not done:
            obs, reward, done, _, _ = env.step(int(policy[bj.row_of(*obs)]))
            returns[hand] += reward
    error = returns.std() / np.sqrt(hands)
    assert abs(returns.mean() - exact) < 4 * error, (returns.mean(), exact)
    # A hit on a natural goes on as one on a soft 21 reached by hitting.
    np.testing.assert_allclose(
        v[naturals], v[[bj.row_of(21, d, 1) for d in range(1, 11)]]
    )


def test_blackjack_policy_that_hits_on_soft_21_scores_as_in_gymnasium():
    """The whole game: -0.0877 per hand (Gymnasium's, 20,000 hands, standard
    error 0.0067), where scoring a natural's hit as a stick gave -0.0507."""
    model = bj.blackjack_mdp(sab=True)
    policy = _hits_on_soft_21(model)
    exact = float(model.start_value(qjax.exact.policy_value(model, policy, 1.0)))
    assert exact == pytest.approx(-0.08766, abs=5e-5)
    hands = 20_000
    returns = _gymnasium_returns(policy, hands, sab=True, natural=False)
    error = returns.std() / np.sqrt(hands)
    assert abs(returns.mean() - exact) < 4 * error, (returns.mean(), exact)


def test_blackjack_optimum_is_an_independent_recursion():
    """The optimum by a plain recursion over hands, written here."""
    probs = {c: (4 if c == 10 else 1) / 13 for c in range(1, 11)}

    def soft(hard, ace):
        return hard + 10 if ace and hard + 10 <= 21 else hard

    @functools.cache
    def dealer(hard, ace):  # final sums 17..21 and bust (22)
        total = soft(hard, ace)
        if total > 21:
            return {22: 1.0}
        if total >= 17:
            return {total: 1.0}
        out = {}
        for c, p in probs.items():
            for k, q in dealer(hard + c, ace or c == 1).items():
                out[k] = out.get(k, 0.0) + p * q
        return out

    @functools.cache
    def value(hard, ace, d):
        total = soft(hard, ace)
        if total > 21:
            return -1.0
        final = {}
        for c, p in probs.items():
            for k, q in dealer(d + c, d == 1 or c == 1).items():
                final[k] = final.get(k, 0.0) + p * q
        stick = sum(
            q * ((k == 22 or k < total) - (k != 22 and k > total))
            for k, q in final.items()
        )
        hit = sum(p * value(hard + c, ace or c == 1, d) for c, p in probs.items())
        return max(stick, hit)

    start = 0.0
    for d, p_d in probs.items():
        dealer_natural = probs[10] if d == 1 else probs[1] if d == 10 else 0.0
        for c1, p1 in probs.items():
            for c2, p2 in probs.items():
                v = value(c1 + c2, 1 in (c1, c2), d)
                if {c1, c2} == {1, 10}:  # sab: a natural wins unless the dealer's is
                    v = max(v, 1.0 - dealer_natural)
                start += p_d * p1 * p2 * v
    best = qjax.optimum("Blackjack-v1").value
    assert best == pytest.approx(start, abs=1e-12)
    assert best == pytest.approx(-0.0431, abs=5e-5)


def _hand(total: int, ace: int) -> list[int]:
    """Cards whose Gymnasium sum is ``total`` with (1) or without (0) a usable ace."""
    cards, rest = ([1], total - 11) if ace else ([], total)
    if rest == 1:
        return cards + [1]
    while rest > 0:
        card = min(10, rest) - (rest - min(10, rest) == 1)
        cards, rest = cards + [card], rest - card
    return cards


def test_blackjack_model_hits_as_gymnasiums_hands_add_up():
    from gymnasium.envs.toy_text import blackjack as gym_blackjack

    model = bj.blackjack_mdp()
    hands = [(t, 0) for t in range(4, 22)] + [(t, 1) for t in range(12, 22)]
    for total, ace in hands:
        cards = _hand(total, ace)
        assert (gym_blackjack.sum_hand(cards), gym_blackjack.usable_ace(cards)) == (
            total,
            ace,
        )
        for showing in (1, 7):
            expected = np.zeros(bj.NUM_ROWS)
            for card in range(1, 11):
                new = cards + [card]
                row = bj.row_of(
                    min(gym_blackjack.sum_hand(new), 22),
                    showing,
                    0 if gym_blackjack.is_bust(new) else gym_blackjack.usable_ace(new),
                )
                expected[row] += 4 / 13 if card == 10 else 1 / 13
            s = bj.row_of(total, showing, ace)
            np.testing.assert_allclose(model.transitions[s, bj.HIT], expected)


# --- hidden states ------------------------------------------------------------------


def test_a_hidden_state_is_shown_as_its_observed_row():
    """``observed`` shows state 2 as row 1: it pays what state 2 pays, and
    the learner sees row 1, at the start and after a step."""
    from qjax.envs._finite import finite_adapter, outcomes_of_mdp

    p = np.zeros((3, 1, 3))
    p[:, 0, 1] = 1.0  # every state goes to 1, which ends the episode
    rewards = np.zeros((3, 1, 3))
    rewards[2, 0, 1] = 5.0
    model = qjax.envs.make_mdp(p, rewards, [False, True, False], [0.0, 0.0, 1.0])
    task = finite_adapter(
        [outcomes_of_mdp(model)],
        model.initial,
        env_id="test/hidden",
        observed=np.array([0, 1, 1]),
    )
    obs, state = task.reset(jax.random.key(0))
    assert int(obs) == 1 and int(state.row) == 2
    obs, state, reward, terminated, _ = task.step(jax.random.key(1), state, 0, 1)
    assert (int(obs), int(state.row), float(reward), bool(terminated)) == (1, 1, 5, 1)


@pytest.mark.parametrize(
    ("observed", "match"),
    [
        (np.array([0, 1]), r"observed has shape \(2,\) and dtype int64; expected"),
        (np.array([0.0, 1.0, 1.0]), r"observed has shape \(3,\) and dtype float64"),
        (np.array([0, 1, 3]), r"observed\[2\]=3 must be a row in \[0, 3\)"),
    ],
)
def test_a_bad_observed_table_is_refused_naming_the_field(observed, match):
    from qjax.envs._finite import finite_adapter, outcomes_of_mdp

    model = _random_mdp(num_states=3)
    with pytest.raises(ValueError, match=match):
        finite_adapter(
            [outcomes_of_mdp(model)], model.initial, env_id="t", observed=observed
        )

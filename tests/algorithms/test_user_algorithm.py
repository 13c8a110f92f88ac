"""The algorithm protocol, used from outside qjax: algorithms qjax does not ship.

Q-learning that acts by upper confidence bounds from visit counts (Sutton &
Barto, 2nd ed., section 2.7, eq. 2.10, applied per state):
``a = argmax_a Q(s, a) + c sqrt(ln t(s) / N(s, a))`` with ``t(s)`` the visits
of ``s`` so far plus one and an unvisited action maximal. Its state is two
tables, the values and the counts (int32), so the loop must carry a table of
another dtype, update it only on active transitions, and keep it through
batching, the study's compaction and a checkpoint. It runs on a corridor
written here and passed to ``Config(env=...)`` without registering it, and
is checked against a NumPy transcription of the same learner. Its
exploration constant ``c`` is a hyperparameter it declares (a pytree leaf):
``vmap`` over stacked configs and ``qjax.study`` sweep it as they sweep the
discount.

A second one carries an eligibility trace, a table the whole of which every
transition changes (``tables.map``): Sarsa(lambda) with accumulating traces
(Sutton & Barto, 2nd ed., section 12.7), greedy here so that a NumPy
transcription follows it step for step.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from flax import struct
from gymnax.environments import environment, spaces

import qjax
from qjax import internal
from qjax.algorithms import Algorithm, ArrayTables, Transition

# --- the algorithm, as a user writes it ---------------------------------------------


class UCBState(NamedTuple):
    q: jax.Array  # float32 (num_states, num_actions)
    counts: jax.Array  # int32 (num_states, num_actions): N(s, a)


def ucb_q_learning(c: float = 0.5) -> Algorithm:
    def init(num_states, num_actions):
        shape = (num_states, num_actions)
        return UCBState(jnp.zeros(shape, jnp.float32), jnp.zeros(shape, jnp.int32))

    def act(tables, state, d):
        q = tables.row(state.q, d.s)
        n = tables.row(state.counts, d.s).astype(jnp.float32)
        t = 1.0 + jnp.sum(n)
        bonus = d.hyperparameters["c"] * jnp.sqrt(jnp.log(t) / jnp.maximum(n, 1.0))
        score = jnp.where(n == 0, jnp.inf, q + bonus)
        return jnp.argmax(score).astype(jnp.int32)

    def update(tables, state, x):
        q_tm1, q_t = tables.row(state.q, x.s_tm1), tables.row(state.q, x.s_t)
        td = x.r_t + x.discount_t * jnp.max(q_t) - q_tm1[x.a_tm1]
        q = tables.set(state.q, x.s_tm1, x.a_tm1, q_tm1[x.a_tm1] + x.learning_rate * td)
        n_tm1 = tables.row(state.counts, x.s_tm1)[x.a_tm1]
        counts = tables.set(
            state.counts, x.s_tm1, x.a_tm1, n_tm1 + x.active.astype(jnp.int32)
        )
        return UCBState(q, counts)

    return Algorithm(
        name="ucb_q_learning",
        init=init,
        act=act,
        update=update,
        greedy_table=lambda state: state.q,
        hyperparameters={"c": c},
    )


# --- a task, as a user writes it ------------------------------------------------------


@struct.dataclass
class CorridorState(environment.EnvState):
    position: jax.Array
    time: int


@struct.dataclass
class CorridorParams(environment.EnvParams):
    max_steps_in_episode: int = 30


class Corridor(environment.Environment):
    """Cells 0 .. n-1; action 1 moves right, 0 left (walls hold); the last
    cell ends the episode with reward 1, every other step costs 0.01."""

    def __init__(self, n: int):
        super().__init__()
        self.n = n

    @property
    def default_params(self) -> CorridorParams:
        return CorridorParams()

    def step_env(self, key, state, action, params):
        position = jnp.clip(state.position + 2 * action - 1, 0, self.n - 1)
        done = position == self.n - 1
        reward = jnp.where(done, 1.0, -0.01)
        new = CorridorState(position=position, time=state.time + 1)
        return position, new, reward, done, {}

    def reset_env(self, key, params):
        return jnp.int32(0), CorridorState(position=jnp.int32(0), time=0)

    def observation_space(self, params):
        return spaces.Discrete(self.n)

    def action_space(self, params):
        return spaces.Discrete(2)


def corridor(n: int) -> qjax.envs.EnvAdapter:
    env = Corridor(n)
    return qjax.envs.from_gymnax(f"Corridor{n}-test", env, env.default_params)


TASKS = {n: corridor(n) for n in (5, 40)}
# One value each, shared by the configs (configs stack when their static
# fields, the task and the algorithm included, are the same values).
UCB = ucb_q_learning()


def corridor_config(n: int, **fields) -> qjax.Config:
    fields = dict(
        algorithm=UCB, max_episodes=12, max_time_steps=30, streak_to_end=None
    ) | fields  # fmt: skip
    return qjax.Config(env=TASKS[n], **fields)


# --- the NumPy transcription -------------------------------------------------------


def numpy_ucb(n: int, config: qjax.Config, c: float = 0.5):
    """The same learner, written plainly over the corridor's rules, in float32.

    The article's target (it bootstraps from the terminal state's row too);
    each episode's step size is the config's schedule.
    """
    f32 = np.float32
    q = np.zeros((n, 2), f32)
    counts = np.zeros((n, 2), np.int32)
    gamma = f32(config.discount)
    lengths = []
    for episode in range(config.max_episodes):
        alpha = f32(config.learning_rates[episode])
        s, steps = 0, 0
        while True:
            visits = counts[s].astype(np.float32)
            t = f32(1.0) + visits.sum(dtype=f32)
            bonus = f32(c) * np.sqrt(np.log(t) / np.maximum(visits, f32(1.0)))
            score = np.where(visits == 0, np.inf, q[s] + bonus)
            a = int(np.argmax(score))
            s_next = min(max(s + 2 * a - 1, 0), n - 1)
            done = s_next == n - 1
            r = f32(1.0) if done else f32(-0.01)
            td = r + gamma * q[s_next].max() - q[s, a]
            q[s, a] = q[s, a] + alpha * td
            counts[s, a] += 1
            s, steps = s_next, steps + 1
            if done or steps >= config.max_time_steps:
                break
        lengths.append(steps)
    return q, counts, np.asarray(lengths)


# Two sizes of table: 5 x 2 cells, within qjax.training._tables.CELLWISE_MAX,
# and 40 x 2, beyond it.
SIZES = tuple(TASKS)


def _final_state(key, config):
    ts = internal.run_until_stopped(internal.init_state(key, config), config)
    return ts, internal.finalize(ts, config)


@pytest.mark.parametrize("n", SIZES)
def test_user_algorithm_matches_its_numpy_transcription(n):
    config = corridor_config(n)
    ts, result = jax.jit(_final_state)(jax.random.key(0), config)
    q, counts, lengths = numpy_ucb(n, config)
    np.testing.assert_array_equal(result.episode_length, lengths)
    np.testing.assert_array_equal(ts.running.algorithm_state.counts, counts)
    np.testing.assert_allclose(result.q_table, q, rtol=1e-6, atol=1e-7)
    # Counted only while the seed ran: the visits are the transitions.
    assert int(ts.running.algorithm_state.counts.sum()) == int(result.num_steps)
    # jit and no jit agree.
    eager = qjax.train(jax.random.key(0), config)
    np.testing.assert_array_equal(eager.q_table, result.q_table)


def test_user_algorithm_through_vmap_stacked_configs_and_study():
    """Its own hyperparameter, c, swept with the discount in one program."""
    n = SIZES[0]
    points = ((0.5, 0.5), (0.9, 0.05), (0.99, 2.0))
    configs = [
        corridor_config(n, discount=d, algorithm=UCB.with_hyperparameters(c=c))
        for d, c in points
    ]
    stacked = qjax.stack_configs(configs)
    assert stacked.algorithm.hyperparameters["c"].shape == (3,)
    swept = jax.jit(jax.vmap(qjax.train, in_axes=(None, 0)))(jax.random.key(0), stacked)
    for i, (config, (_, c)) in enumerate(zip(configs, points, strict=True)):
        q, _, lengths = numpy_ucb(n, config, c)
        np.testing.assert_array_equal(swept.episode_length[i], lengths)
        np.testing.assert_allclose(swept.q_table[i], q, rtol=1e-6, atol=1e-7)
    # c changes what it learns (the sweep is not of one learner three times).
    assert not np.array_equal(swept.episode_length[1], swept.episode_length[2])
    # A study of seeds that stop at different episodes (compaction), padded,
    # with c = 2 carried through the study's batches.
    config = corridor_config(
        n, streak_return=0.9, streak_to_end=1, max_episodes=40,
        algorithm=UCB.with_hyperparameters(c=2.0),
    )  # fmt: skip
    keys = jax.random.split(jax.random.key(3), 5)
    study = qjax.study(jax.random.key(3), config, 5)
    for i in range(5):
        single = qjax.train(keys[i], config)
        np.testing.assert_array_equal(study.q_table[i], single.q_table)
        assert int(study.num_episodes[i]) == int(single.num_episodes)


def test_user_hyperparameter_swept_by_qjax_sweep_in_one_program():
    """``qjax.sweep`` takes the algorithm's own hyperparameter as a grid key,
    as it takes the discount: one static group, each row the single run."""
    base = corridor_config(SIZES[0])
    keys = jax.random.split(jax.random.key(2), 2)
    result = qjax.sweep(jax.random.key(2), base, {"c": [0.05, 2.0]}, 2)
    assert result.fields == ("c",)
    for row, c in enumerate((0.05, 2.0)):
        config = result.configs[row]
        assert float(config.algorithm.hyperparameters["c"]) == c
        _, _, lengths = numpy_ucb(SIZES[0], config, c)
        single = qjax.train(keys[0], config)
        assert int(result.num_steps[row, 0]) == int(single.num_steps)
        assert int(single.num_steps) == int(lengths.sum())


def test_a_factory_called_twice_does_not_stack_and_says_why():
    """Two calls of a factory make two sets of functions (two programs):
    stacking them is refused with the way to one program."""
    configs = [corridor_config(SIZES[0], algorithm=ucb_q_learning(c)) for c in (1, 2)]
    with pytest.raises(ValueError, match="with_hyperparameters") as error:
        qjax.stack_configs(configs)
    assert "configs[1].algorithm" in str(error.value)
    with pytest.raises(
        ValueError,
        match="temperature is not a hyperparameter of ucb_q_learning; it declares: c",
    ):
        UCB.with_hyperparameters(temperature=1.0)
    # A tuple of names (an earlier form of the field) is refused, not ignored.
    names_only = UCB._replace(hyperparameters=("c",))
    with pytest.raises(ValueError, match="must be a mapping of names to floats"):
        corridor_config(SIZES[0], algorithm=names_only)


def test_user_algorithm_resumes_from_a_checkpoint(tmp_path):
    config = corridor_config(SIZES[0], max_episodes=30)
    key = jax.random.key(5)
    whole = qjax.Study(key, config, 3)
    whole.run()
    first = qjax.Study(key, config, 3)
    first.advance(1)
    assert not first.done
    path = tmp_path / "checkpoint.npz"
    np.savez(path, **first.state_arrays())
    assert any("counts" in name for name in first.state_arrays())
    second = qjax.Study(key, config, 3)
    with np.load(path) as saved:
        second.load_state_arrays(dict(saved))
    second.run()
    want, got = whole.state_arrays(), second.state_arrays()
    for name in want:
        if not name.startswith("__"):  # not the timing
            np.testing.assert_array_equal(got[name], want[name], err_msg=name)
    np.testing.assert_array_equal(whole.result().q_table, second.result().q_table)


def test_user_algorithm_called_directly_on_arrays():
    rule = ucb_q_learning()
    state = rule.init(3, 2)
    x = Transition.of(s_tm1=0, a_tm1=1, r_t=1.0, discount_t=0.9, s_t=2)
    new = rule.update(ArrayTables(), state, x)
    assert float(new.q[0, 1]) == 1.0 and int(new.counts[0, 1]) == 1
    frozen = rule.update(ArrayTables(), state, x._replace(active=jnp.bool_(False)))
    assert int(frozen.counts.sum()) == 0


# --- a trace, changed whole every transition ------------------------------------------


class TraceState(NamedTuple):
    q: jax.Array  # float32 (num_states, num_actions)
    e: jax.Array  # float32 (num_states, num_actions): the eligibility trace


def sarsa_lambda(trace_decay: float) -> Algorithm:
    """lambda is declared (``hyperparameters``) and read from the transition."""

    def init(num_states, num_actions):
        shape = (num_states, num_actions)
        return TraceState(jnp.zeros(shape, jnp.float32), jnp.zeros(shape, jnp.float32))

    def update(tables, state, x):
        q_tm1, q_t = tables.row(state.q, x.s_tm1), tables.row(state.q, x.s_t)
        delta = x.r_t + x.discount_t * q_t[x.a_t] - q_tm1[x.a_tm1]
        e_sa = tables.row(state.e, x.s_tm1)[x.a_tm1]
        e = tables.set(state.e, x.s_tm1, x.a_tm1, e_sa + 1.0)
        q = tables.map(lambda q, e: q + x.learning_rate * delta * e, state.q, e)
        lam = x.hyperparameters["trace_decay"]
        keep = x.discount_t * lam * (1.0 - x.done.astype(jnp.float32))

        def decayed(old, new):  # a stopped seed's trace stays as it was
            return jnp.where(x.active, new * keep, old)

        e = tables.map(decayed, state.e, e)
        return TraceState(q, e)

    return Algorithm(
        name="sarsa_lambda",
        init=init,
        act=qjax.algorithms.epsilon_greedy_act(lambda t, s, row: t.row(s.q, row)),
        update=update,
        greedy_table=lambda state: state.q,
        needs_next_action=True,
        hyperparameters={"trace_decay": trace_decay},
    )


SARSA_LAMBDA = sarsa_lambda(0.8)


def numpy_sarsa_lambda(n: int, config: qjax.Config, trace_decay: float = 0.8):
    """Sarsa(lambda) with accumulating traces, greedy (ties to the first
    action), over the corridor's rules, in float32 (the textbook's target)."""
    f32 = np.float32
    q = np.zeros((n, 2), f32)
    gamma, lam = f32(config.discount), f32(trace_decay)
    lengths = []
    for episode in range(config.max_episodes):
        alpha = f32(config.learning_rates[episode])
        e = np.zeros((n, 2), f32)
        s, steps = 0, 0
        a = int(np.argmax(q[s]))
        while True:
            s_next = min(max(s + 2 * a - 1, 0), n - 1)
            terminated = s_next == n - 1
            r = f32(1.0) if terminated else f32(-0.01)
            a_next = int(np.argmax(q[s_next]))
            discount = f32(0.0) if terminated else gamma
            delta = r + discount * q[s_next, a_next] - q[s, a]
            e[s, a] += f32(1.0)
            q = q + alpha * delta * e
            steps += 1
            done = terminated or steps >= config.max_time_steps
            e = e * (discount * lam * f32(0.0 if done else 1.0))
            s, a = s_next, a_next
            if done:
                break
        lengths.append(steps)
    return q, np.asarray(lengths)


@pytest.mark.parametrize("n", SIZES)
def test_a_trace_algorithm_matches_its_numpy_transcription(n):
    fields = dict(
        max_episodes=12, max_time_steps=30, streak_to_end=None, bootstrap="textbook",
        discount=0.95, min_explore_rate=0.0, max_explore_rate=0.0,
    )  # fmt: skip
    config = qjax.Config(env=TASKS[n], algorithm=SARSA_LAMBDA, **fields)
    result = jax.jit(qjax.train)(jax.random.key(0), config)
    q, lengths = numpy_sarsa_lambda(n, config)
    np.testing.assert_array_equal(result.episode_length, lengths)
    np.testing.assert_allclose(result.q_table, q, rtol=1e-5, atol=1e-6)
    if n == 5:  # learned: the greedy policy walks straight to the end
        assert lengths[-1] == n - 1

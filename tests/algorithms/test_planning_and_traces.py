"""n-step Sarsa, Sarsa(lambda), Watkins's Q(lambda), Dyna-Q and Dyna-Q+.

Each is checked against a NumPy transcription of Sutton & Barto's pseudocode
(2nd ed., sections 7.2, 12.7, 12.10, 8.2 and 8.3), written here with plain
Python loops over one seed:

* driven directly, through both table layouts (``ArrayTables`` and the loop's
  cell-by-cell ``QCells``), over one sequence of random transitions on a
  5-state chain (noisy rewards, terminations, time-limit ends and inactive
  transitions among them);
* through the training loop (``qjax.train``, greedy on a deterministic
  corridor so that the transcription follows it step for step), jitted and
  batched over a sweep of ``trace_decay`` (the algorithm's hyperparameter).

All loop runs share one config shape, so each algorithm compiles its loop
once or twice; the suite's budget is tight.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import optax
import pytest
from flax import struct
from gymnax.environments import environment, spaces

import qjax
from qjax import internal
from qjax.algorithms import (
    ArrayTables,
    Transition,
    dyna_q,
    dyna_q_plus,
    n_step_sarsa,
    q_learning,
    sarsa,
    sarsa_lambda,
    watkins_q_lambda,
)
from qjax.training import _tables

F32 = np.float32
S, A = 5, 2  # the chain's states and actions
GAMMA, ALPHA = F32(0.9), F32(0.5)


# --- the NumPy transcriptions (one seed, plain loops) --------------------------------


class NStepSarsa:
    """Section 7.2's n-step Sarsa, its t and tau loop kept per episode."""

    def __init__(self, n):
        self.n, self.q = n, np.zeros((S, A), F32)
        self.begin()

    def begin(self):
        self.states, self.actions, self.rewards, self.discounts = [], [], [], []

    def _update(self, tau, boot_s, boot_a, end):
        # G = r_{tau+1} + d_{tau+1} (r_{tau+2} + ... + d Q(S_{tau+n}, A_{tau+n}))
        g, scale = F32(0.0), F32(1.0)
        for i in range(tau, min(tau + self.n, end)):
            g = g + scale * self.rewards[i]
            scale = scale * self.discounts[i]
        g = g + scale * self.q[boot_s, boot_a]
        s, a = self.states[tau], self.actions[tau]
        self.q[s, a] = self.q[s, a] + ALPHA * (g - self.q[s, a])

    def step(self, s, a, r, d, s2, a2, last):
        self.states.append(s)
        self.actions.append(a)
        self.rewards.append(F32(r))
        self.discounts.append(F32(d))
        t = len(self.states) - 1
        tau = t - self.n + 1
        if not last:
            if tau >= 0:
                self._update(tau, s2, a2, t + 1)
            return
        # T = t + 1: the updates still owed, tau = T - n + 1 .. T - 1.
        for owed in range(max(tau, 0), t + 1):
            self._update(owed, s2, a2, t + 1)
        self.begin()


class SarsaLambda:
    """Section 12.7's Sarsa(lambda), tabular."""

    def __init__(self, lam, replacing=False):
        self.lam, self.replacing = F32(lam), replacing
        self.q, self.e = np.zeros((S, A), F32), np.zeros((S, A), F32)

    def step(self, s, a, r, d, s2, a2, last):
        delta = (F32(r) + F32(d) * self.q[s2, a2]) - self.q[s, a]
        self.e[s, a] = 1.0 if self.replacing else self.e[s, a] + 1.0
        self.q = self.q + (ALPHA * delta) * self.e
        self.e = self.e * (F32(d) * self.lam)
        if last:
            self.e[:] = 0.0


class WatkinsQLambda:
    """Watkins's Q(lambda) (section 12.10; the 1st edition's box, 7.6)."""

    def __init__(self, lam):
        self.lam = F32(lam)
        self.q, self.e = np.zeros((S, A), F32), np.zeros((S, A), F32)

    def step(self, s, a, r, d, s2, a2, last):
        a_star = int(np.argmax(self.q[s2]))
        if self.q[s2, a2] == self.q[s2, a_star]:  # a2 ties for the max
            a_star = a2
        delta = (F32(r) + F32(d) * self.q[s2, a_star]) - self.q[s, a]
        self.e[s, a] += 1.0
        self.q = self.q + (ALPHA * delta) * self.e
        if a2 == a_star:
            self.e = self.e * (F32(d) * self.lam)
        else:
            self.e[:] = 0.0
        if last:
            self.e[:] = 0.0


class DynaQ:
    """Section 8.2's tabular Dyna-Q; with ``plus``, section 8.3's Dyna-Q+."""

    def __init__(self, planning_steps, plus=False, kappa=0.0):
        self.steps, self.plus, self.kappa = planning_steps, plus, F32(kappa)
        self.q = np.zeros((S, A), F32)
        self.model = {}  # (s, a) -> (r, d, s')
        self.pairs, self.states = [], []  # in the order first tried / visited
        self.time, self.last_tried = 0, np.zeros((S, A), np.int64)
        self.gamma = F32(0.0)

    def _learn(self, s, a, r, d, s2):
        target = F32(r) + F32(d) * self.q[s2].max()
        self.q[s, a] = self.q[s, a] + ALPHA * (target - self.q[s, a])

    def step(self, s, a, r, d, s2, words):
        self._learn(s, a, r, d, s2)
        if s not in self.states:
            self.states.append(s)
        if (s, a) not in self.model:
            self.pairs.append((s, a))
        self.model[s, a] = (F32(r), F32(d), s2)
        self.time += 1
        self.last_tried[s, a] = self.time
        self.gamma = max(self.gamma, F32(d))
        for w0, w1 in words:
            if not self.plus:
                ps, pa = self.pairs[int(w0) % len(self.pairs)]
                self._learn(ps, pa, *self.model[ps, pa])
                continue
            ps = self.states[int(w0) % len(self.states)]
            pa = int(w1) % A
            pr, pd, ps2 = self.model.get((ps, pa), (F32(0.0), self.gamma, ps))
            tau = F32(self.time - self.last_tried[ps, pa])
            self._learn(ps, pa, pr + self.kappa * np.sqrt(tau), pd, ps2)


def planning_words(coin, tie_bits, steps):
    """The draws the Dyna algorithms document: threefry bits keyed by the
    transition's (coin, tie_bits)."""
    key = jax.random.wrap_key_data(
        jnp.asarray([coin, tie_bits], jnp.uint32), impl="threefry2x32"
    )
    return np.asarray(jax.random.bits(key, (steps, 2), jnp.uint32))


# --- one random sequence of transitions on the chain ---------------------------------


def chain_transitions(count=160, seed=0):
    """Random walks on a 5-state chain (right: action 1), reward N(-0.1, 1),
    the last state terminal (discount 0), episodes cut after 7 steps, and a
    few inactive transitions (garbage fields) in between."""
    rng = np.random.default_rng(seed)
    rows = []
    s, t = 0, 0
    a = int(rng.integers(A))
    while len(rows) < count:
        if rng.random() < 0.08:
            rows.append(
                dict(
                    s_tm1=int(rng.integers(S)), a_tm1=int(rng.integers(A)),
                    r_t=float(rng.normal()), discount_t=0.5,
                    s_t=int(rng.integers(S)), a_t=int(rng.integers(A)),
                    active=False, last=bool(rng.integers(2)),
                    coin=int(rng.integers(2**32)), tie_bits=int(rng.integers(2**32)),
                )
            )  # fmt: skip
            continue
        s2 = min(max(s + 2 * a - 1, 0), S - 1)
        terminated = s2 == S - 1
        t += 1
        last = terminated or t >= 7
        a2 = int(rng.integers(A))
        rows.append(
            dict(
                s_tm1=s, a_tm1=a, r_t=float(F32(rng.normal() - 0.1)),
                discount_t=0.0 if terminated else float(GAMMA), s_t=s2, a_t=a2,
                active=True, last=last,
                coin=int(rng.integers(2**32)), tie_bits=int(rng.integers(2**32)),
            )
        )  # fmt: skip
        if last:
            s, t, a = 0, 0, int(rng.integers(A))
        else:
            s, a = s2, a2
    return rows


ROWS = chain_transitions()
LAMBDA, KAPPA = 0.8, 0.05


def stacked(rows, trace_decay=LAMBDA, exploration_bonus=KAPPA):
    """The rows as one Transition of stacked arrays (for a scan)."""
    columns = {name: np.asarray([row[name] for row in rows]) for name in rows[0]}
    for name in ("coin", "tie_bits"):
        columns[name] = columns[name].astype(np.uint32)
    hyperparameters = dict(trace_decay=trace_decay, exploration_bonus=exploration_bonus)
    x = Transition.of(
        **columns, learning_rate=ALPHA, done=columns["last"],
        hyperparameters=hyperparameters,
    )  # fmt: skip

    # Every field gets the scan's axis.
    def along(value):
        if isinstance(value, jax.Array) and value.ndim == 0:
            return jnp.broadcast_to(value, (len(rows),))
        return value

    return jax.tree.map(along, x)


def drive(rule, xs, *, cellwise):
    """The rule's state after ``xs``, updated through one of the two layouts."""
    if cellwise:  # the layout benchmarks/layouts.py forces
        with pytest.MonkeyPatch.context() as patch:
            patch.setattr(_tables, "CELLWISE_MAX", _tables.FORCED)
            tables = internal.QCells(S, A, one_kernel=True)
        assert tables.cellwise
    else:
        tables = ArrayTables()

    def is_table(x):
        return jnp.shape(x) == (S, A)

    def run(xs):
        init = rule.init(S, A)
        body = init
        if cellwise:
            body = jax.tree.map(lambda x: tables.unpack(x) if is_table(x) else x, init)

        def step(state, x):
            x = x._replace(
                learning_rate=jnp.where(x.active, x.learning_rate, 0.0),
                tie_break="first",
            )
            return rule.update(tables, state, x), None

        body, _ = jax.lax.scan(step, body, xs)
        if not cellwise:
            return body
        return jax.tree.map(
            lambda x, b: tables.pack(b) if is_table(x) else b, init, body
        )

    return jax.jit(run)(xs._replace(tie_break=None))  # a str is no array


def numpy_run(reference, rows, planning_steps=None):
    for row in rows:
        if not row["active"]:
            continue
        args = [row[k] for k in ("s_tm1", "a_tm1", "r_t", "discount_t", "s_t")]
        if planning_steps is None:
            reference.step(*args, row["a_t"], row["last"])
        else:
            words = planning_words(row["coin"], row["tie_bits"], planning_steps)
            reference.step(*args, words)
    return reference


CASES = {
    "n_step_sarsa(n=1)": (n_step_sarsa(n=1), lambda: NStepSarsa(1), None),
    "n_step_sarsa(n=3)": (n_step_sarsa(n=3), lambda: NStepSarsa(3), None),
    "sarsa_lambda": (sarsa_lambda(), lambda: SarsaLambda(LAMBDA), None),
    "sarsa_lambda(traces=replacing)": (
        sarsa_lambda(traces="replacing"),
        lambda: SarsaLambda(LAMBDA, replacing=True),
        None,
    ),
    "watkins_q_lambda": (watkins_q_lambda(), lambda: WatkinsQLambda(LAMBDA), None),
    "dyna_q(planning_steps=4)": (dyna_q(planning_steps=4), lambda: DynaQ(4), 4),
    "dyna_q_plus(planning_steps=4)": (
        dyna_q_plus(planning_steps=4),
        lambda: DynaQ(4, plus=True, kappa=KAPPA),
        4,
    ),
}


@pytest.mark.parametrize("name", list(CASES))
def test_matches_the_books_pseudocode_in_both_layouts(name):
    rule, reference, planning_steps = CASES[name]
    assert rule.name == name
    xs = stacked(ROWS)
    want = numpy_run(reference(), ROWS, planning_steps).q
    arrays = drive(rule, xs, cellwise=False)
    cells = drive(rule, xs, cellwise=True)
    np.testing.assert_allclose(arrays.q, want, rtol=1e-5, atol=1e-6)
    for got, same in zip(jax.tree.leaves(cells), jax.tree.leaves(arrays), strict=True):
        np.testing.assert_array_equal(got, same)
    assert np.abs(want).max() > 0.1  # the sequence taught it something


@pytest.mark.parametrize("name", list(CASES))
def test_an_inactive_transition_changes_nothing(name):
    rule = CASES[name][0]
    xs = stacked(ROWS[:40])
    state = drive(rule, xs, cellwise=False)
    idle = Transition.of(
        s_tm1=1, a_tm1=1, r_t=3.0, discount_t=0.9, s_t=2, a_t=0, learning_rate=0.0,
        active=False, done=True, last=True, coin=7, tie_bits=9,
        hyperparameters=dict(trace_decay=0.5, exploration_bonus=1.0),
    )  # fmt: skip
    after = rule.update(ArrayTables(), state, idle)
    for got, want in zip(jax.tree.leaves(after), jax.tree.leaves(state), strict=True):
        assert np.asarray(got).tobytes() == np.asarray(want).tobytes()


def test_special_cases_are_the_one_step_rules():
    """n = 1 and lambda = 0 give Sarsa; Watkins's Q(0) and Dyna-Q without
    planning give Q-learning (up to rounding)."""
    live = [row for row in ROWS if row["active"]]
    xs = stacked(live, trace_decay=0.0)
    sarsa_q = drive(sarsa(), xs, cellwise=False)
    q_q = drive(q_learning(), xs, cellwise=False)
    close = dict(rtol=1e-5, atol=1e-6)
    np.testing.assert_allclose(drive(n_step_sarsa(n=1), xs, cellwise=False).q, sarsa_q)
    np.testing.assert_allclose(
        drive(sarsa_lambda(), xs, cellwise=False).q, sarsa_q, **close
    )
    np.testing.assert_allclose(
        drive(watkins_q_lambda(), xs, cellwise=False).q, q_q, **close
    )
    np.testing.assert_allclose(
        drive(dyna_q(planning_steps=0), xs, cellwise=False).q, q_q
    )


def test_dyna_q_plus_bonus_draws_planning_to_untried_actions():
    """With kappa > 0, planning raises the value of a visited state's action
    that was never tried; without the bonus it stays where the model puts it."""
    live = [row for row in ROWS[:60] if row["active"] and row["a_tm1"] == 1]
    xs = stacked(live, exploration_bonus=0.5)
    state = drive(dyna_q_plus(planning_steps=8), xs, cellwise=False)
    untried = np.asarray(state.model.next_state) < 0
    visited = ~np.all(untried, axis=1)
    assert (untried & visited[:, None]).any()
    assert np.all(np.asarray(state.q)[untried & visited[:, None]] > 0.5)


# --- through the loop: a deterministic corridor, greedy -------------------------------


@struct.dataclass
class CorridorState(environment.EnvState):
    position: jax.Array
    time: int


@struct.dataclass
class CorridorParams(environment.EnvParams):
    max_steps_in_episode: int = 100


class Corridor(environment.Environment):
    """Cells 0 .. 4; action 1 moves right, 0 left (walls hold); the last cell
    ends the episode with reward 1, every other step costs 0.1."""

    @property
    def default_params(self) -> CorridorParams:
        return CorridorParams()

    def step_env(self, key, state, action, params):
        position = jnp.clip(state.position + 2 * action - 1, 0, S - 1)
        done = position == S - 1
        reward = jnp.where(done, 1.0, -0.1)
        new = CorridorState(position=position, time=state.time + 1)
        return position, new, reward, done, {}

    def reset_env(self, key, params):
        return jnp.int32(0), CorridorState(position=jnp.int32(0), time=0)

    def observation_space(self, params):
        return spaces.Discrete(S)

    def action_space(self, params):
        return spaces.Discrete(A)


CORRIDOR = qjax.envs.from_gymnax("Corridor5-planning", Corridor(), CorridorParams())
GREEDY = optax.constant_schedule(0.0)
STEADY = optax.constant_schedule(float(ALPHA))


def corridor_config(rule, **fields):
    fields = dict(
        env=CORRIDOR, algorithm=rule, max_episodes=6, max_time_steps=12,
        streak_to_end=None, bootstrap="textbook", discount=float(GAMMA),
        explore_schedule=GREEDY, learning_schedule=STEADY,
    ) | fields  # fmt: skip
    return qjax.Config(**fields)


def numpy_corridor(reference, config):
    """The loop's episodes, greedy (ties to the first action), written out."""
    lengths = []
    for _ in range(config.max_episodes):
        s, t = 0, 0
        a = int(np.argmax(reference.q[s]))
        while True:
            s2 = min(max(s + 2 * a - 1, 0), S - 1)
            terminated = s2 == S - 1
            r = F32(1.0) if terminated else F32(-0.1)
            t += 1
            a2 = int(np.argmax(reference.q[s2]))
            last = terminated or t >= config.max_time_steps
            d = F32(0.0) if terminated else GAMMA
            reference.step(s, a, r, d, s2, a2, last)
            s, a = s2, a2
            if last:
                break
        lengths.append(t)
    return reference.q, np.asarray(lengths)


LOOP_CASES = {
    "n_step_sarsa": (n_step_sarsa(n=3), lambda lam: NStepSarsa(3)),
    "sarsa_lambda": (sarsa_lambda(), SarsaLambda),
    "watkins_q_lambda": (watkins_q_lambda(), WatkinsQLambda),
}
SWEEP = (0.5, 0.9)


@pytest.mark.parametrize("name", list(LOOP_CASES))
def test_the_loop_follows_the_pseudocode_jitted_batched_and_swept(name):
    rule, reference = LOOP_CASES[name]
    traced = "trace_decay" in rule.hyperparameters  # n-step Sarsa has none
    configs = [
        corridor_config(rule.with_hyperparameters(trace_decay=lam) if traced else rule)
        for lam in SWEEP
    ]
    sweep = qjax.stack_configs(configs)
    if traced:  # a leaf of the stacked config, one value per config
        assert sweep.algorithm.hyperparameters["trace_decay"].shape == (len(SWEEP),)
    swept = jax.jit(jax.vmap(qjax.train, in_axes=(None, 0)))(jax.random.key(0), sweep)
    for i, (lam, config) in enumerate(zip(SWEEP, configs, strict=True)):
        q, lengths = numpy_corridor(reference(lam), config)
        np.testing.assert_array_equal(swept.episode_length[i], lengths)
        np.testing.assert_allclose(swept.q_table[i], q, rtol=1e-5, atol=1e-6)
    # Not jitted, one config: the same bits.
    single = qjax.train(jax.random.key(0), configs[1])
    np.testing.assert_array_equal(single.q_table, swept.q_table[1])
    np.testing.assert_array_equal(single.episode_length, swept.episode_length[1])


EXPLORING = optax.constant_schedule(0.1)
KEYS = jax.random.split(jax.random.key(1), 3)


def batched_and_single(rule):
    """Three seeds batched by vmap and jitted; seed 1 alone, not jitted: it
    must give the batch's seed 1 bit for bit."""
    config = corridor_config(rule, explore_schedule=EXPLORING)
    batched = jax.jit(jax.vmap(qjax.train, in_axes=(0, None)))(KEYS, config)
    single = qjax.train(KEYS[1], config)
    np.testing.assert_array_equal(single.q_table, batched.q_table[1])
    np.testing.assert_array_equal(single.episode_length, batched.episode_length[1])
    return batched


def test_dyna_q_plus_through_the_loop_jitted_batched_and_studied():
    """Its state (int tables, a list of states, a clock) also goes through a
    study's batches as the loop's own state does."""
    batched = batched_and_single(dyna_q_plus())
    config = corridor_config(dyna_q_plus(), explore_schedule=EXPLORING)
    studied = qjax.study(jax.random.key(1), config, 3)
    np.testing.assert_array_equal(studied.q_table, batched.q_table)
    np.testing.assert_array_equal(studied.episode_length, batched.episode_length)


def test_dyna_q_reaches_the_goal_in_fewer_steps_than_q_learning():
    """Sutton & Barto's Figure 8.2 in small, on the same seeds: with 50
    planning steps per real one, the episodes after the first are shorter."""
    planned = batched_and_single(dyna_q(planning_steps=50)).episode_length
    config = corridor_config(q_learning(), explore_schedule=EXPLORING)
    plain = jax.jit(jax.vmap(qjax.train, in_axes=(0, None)))(KEYS, config)
    assert planned[:, 1:].sum() < plain.episode_length[:, 1:].sum()


def test_n_step_sarsas_program_does_not_grow_with_n():
    """The buffer is walked by loops, not unrolled: n=512 lowers to the program
    of n=2 (to within its (n,) constants), so its compile time is n=2's."""

    def program(n):
        config = qjax.Config(
            env_id="FrozenLake-v1", algorithm=n_step_sarsa(n=n), max_episodes=3
        )
        return jax.jit(qjax.train).lower(jax.random.key(0), config).as_text()

    assert len(program(512)) < 1.05 * len(program(2))


# --- values, names and refusals ----------------------------------------------------


def test_names_resolve_to_the_same_values():
    assert qjax.Config(algorithm="sarsa_lambda").algorithm is sarsa_lambda()
    assert qjax.algorithms.algorithm("n_step_sarsa(n=3)") is n_step_sarsa(n=3)
    assert qjax.algorithms.algorithm("dyna_q(planning_steps=50)") is dyna_q(
        planning_steps=50
    )
    assert n_step_sarsa() is qjax.algorithms.algorithm("n_step_sarsa")
    assert n_step_sarsa(n=4).name == "n_step_sarsa"  # the default
    for name in ("n_step_sarsa", "watkins_q_lambda", "dyna_q", "dyna_q_plus"):
        assert qjax.Config(env_id="FrozenLake-v1", algorithm=name).algorithm == name


@pytest.mark.parametrize(
    "build, needle",
    [
        (lambda: n_step_sarsa(n=0), "n=0"),
        (lambda: n_step_sarsa(n=2.5), "n=2.5"),
        (lambda: dyna_q(planning_steps=-1), "planning_steps=-1"),
        (lambda: dyna_q_plus(planning_steps=True), "planning_steps=True"),
        (lambda: sarsa_lambda(traces="dutch"), "traces='dutch'"),
        (lambda: sarsa_lambda(trace_decay=1.5), "trace_decay=1.5 must be in [0, 1]"),
        (lambda: watkins_q_lambda(-0.1), "trace_decay=-0.1 must be in [0, 1]"),
        (lambda: dyna_q_plus(exploration_bonus=-1.0), "exploration_bonus=-1.0"),
        (
            lambda: sarsa_lambda().with_hyperparameters(trace_decay=2.0),
            "trace_decay=2.0 must be in [0, 1]",
        ),
        (
            lambda: sarsa_lambda().with_hyperparameters(lam=0.5),
            "lam is not a hyperparameter of sarsa_lambda; it declares: trace_decay",
        ),
        (
            lambda: qjax.Config(algorithm=sarsa_lambda(trace_decay=float("nan"))),
            "trace_decay=nan must be in [0, 1]",
        ),
        # They left Config: the error says where they live now.
        (lambda: qjax.Config(trace_decay=0.5), "sarsa_lambda(trace_decay=...)"),
        (lambda: qjax.Config(exploration_bonus=1.0), "dyna_q_plus(exploration_bonus"),
        (lambda: qjax.Config(algorithm="n_step_sarsa(n=0)"), "n=0"),
        (lambda: qjax.Config(algorithm="q_learning(n=2)"), "takes no arguments"),
        (lambda: qjax.Config(algorithm="dyna_q(steps=2)"), "planning_steps"),
        # A negative argument reaches the factory, whose check names it.
        (
            lambda: qjax.Config(algorithm="dyna_q(planning_steps=-5)"),
            "planning_steps=-5 must be an integer >= 0",
        ),
        (lambda: qjax.Config(algorithm="n_step_sarsa(n=-3)"), "n=-3"),
        (lambda: n_step_sarsa(n=2**31), "n=2147483648 must be at most 2,147,483,647"),
        # An argument given twice is refused, not read as the last one.
        (
            lambda: qjax.Config(algorithm="n_step_sarsa(n=4, n=5)"),
            "n is given twice",
        ),
    ],
)
def test_bad_values_are_refused(build, needle):
    with pytest.raises(ValueError, match=None) as error:
        build()
    assert needle in str(error.value)

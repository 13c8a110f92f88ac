"""The bandit algorithms of Sutton & Barto's chapter 2 against NumPy
transcriptions of the book's pseudocode, fed the same rewards and random
words step by step, and through the loop (train, vmap, study)."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from agreement import assert_same

import qjax
from qjax.algorithms import ArrayTables, Decision, Transition

ARMS = 10
STEPS = 300
RUNS = 200
TESTBED = "TenArmedTestbed-sutton-barto"


# --- the book's pseudocode, in NumPy (float64) ----------------------------------------
#
# The random words are read as qjax's policies read them (documented in
# qjax.algorithms._policy): the top 24 bits of a word are a uniform in [0, 1),
# a random arm is word % k, a random tie is the (word % m)-th of m maximizers;
# epsilon-greedy draws its tie from the second word (a greedy pull leaves it
# unused), UCB and the others from their own tie word.


def _uniform(word) -> float:
    return float(int(word) >> 8) * 2.0**-24


def _argmax_random(values, tie_word) -> int:
    best = np.flatnonzero(values == values.max())
    return int(best[int(tie_word) % len(best)])


def _epsilon_greedy(q, epsilon, words) -> int:
    if _uniform(words[0]) < epsilon:
        return int(words[1]) % len(q)
    return _argmax_random(q, words[1])


class NumpySampleAverage:
    """Section 2.4, "A simple bandit algorithm"."""

    def __init__(self, epsilon):
        self.epsilon, self.q, self.n = epsilon, np.zeros(ARMS), np.zeros(ARMS)

    def act(self, words, tie_word):
        return _epsilon_greedy(self.q, self.epsilon, words)

    def learn(self, a, r):
        self.n[a] += 1
        self.q[a] += (r - self.q[a]) / self.n[a]


class NumpyConstantStep(NumpySampleAverage):
    """Eq. 2.5, from initial values q1 (section 2.6)."""

    def __init__(self, epsilon, alpha, q1):
        super().__init__(epsilon)
        self.alpha, self.q = alpha, np.full(ARMS, q1, float)

    def learn(self, a, r):
        self.q[a] += self.alpha * (r - self.q[a])


class NumpyUCB(NumpySampleAverage):
    """Eq. 2.10: an arm never pulled is a maximizing one."""

    def __init__(self, c):
        super().__init__(0.0)
        self.c, self.t = c, 0

    def act(self, words, tie_word):
        self.t += 1
        with np.errstate(divide="ignore", invalid="ignore"):
            bonus = self.c * np.sqrt(np.log(self.t) / self.n)
        values = np.where(self.n > 0, self.q + bonus, np.inf)
        return _argmax_random(values, tie_word)


class NumpyGradient:
    """Eqs. 2.11 and 2.12; the baseline averages the rewards before t (R_1
    at t = 1), as the book's 2018 text."""

    def __init__(self, alpha, baseline):
        self.alpha, self.baseline = alpha, baseline
        self.h, self.rewards = np.zeros(ARMS), []

    def probs(self):
        e = np.exp(self.h - self.h.max())
        return e / e.sum()

    def act(self, words, tie_word):
        cumulative = np.cumsum(self.probs())
        return min(int(np.sum(cumulative <= _uniform(words[0]))), ARMS - 1)

    def learn(self, a, r):
        pi = self.probs()
        if not self.baseline:
            reference = 0.0
        else:
            reference = np.mean(self.rewards) if self.rewards else r
        self.rewards.append(r)
        one_hot = np.eye(ARMS)[a]
        self.h += self.alpha * (r - reference) * (one_hot - pi)


# --- qjax's algorithm, called directly, one scan --------------------------------------


def _qjax_run(rule, epsilon, alpha, q_star, noise, words, tie_words):
    """Actions and final state of ``rule`` pulled STEPS times: reward
    ``q_star[a] + noise[t, a]``."""
    hyper = qjax.algorithms._algorithm.as_hyperparameters(rule.hyperparameters)
    tables = ArrayTables()
    q_star = jnp.asarray(q_star)

    def step(state, inputs):
        noise_t, words_t, tie_t, t = inputs
        decision = Decision(
            s=jnp.int32(0), epsilon=jnp.float32(epsilon), legal=None, bits=words_t,
            tie_bits=tie_t, tie_break="random", time_step=t, hyperparameters=hyper,
        )  # fmt: skip
        a = rule.act(tables, state, decision)
        r = q_star[a] + noise_t[a]
        x = Transition.of(
            s_tm1=0, a_tm1=a, r_t=r, discount_t=0.0, s_t=0, learning_rate=alpha,
            tie_break="random", tie_bits=tie_t, hyperparameters=hyper,
        )  # fmt: skip
        return rule.update(tables, state, x), (a, r)

    inputs = (noise, words, tie_words, jnp.arange(STEPS, dtype=jnp.int32))
    state, (actions, rewards) = jax.jit(lambda s, xs: jax.lax.scan(step, s, xs))(
        rule.initial_state(1, ARMS), inputs
    )
    return state, np.asarray(actions), np.asarray(rewards, np.float64)


CASES = {
    "sample_average": (
        qjax.algorithms.sample_average(), 0.1, 1.0, lambda: NumpySampleAverage(0.1)
    ),
    "optimistic": (
        qjax.algorithms.constant_step_size(5.0), 0.0, 0.1,
        lambda: NumpyConstantStep(0.0, 0.1, 5.0),
    ),
    "ucb": (qjax.algorithms.ucb(2.0), 0.0, 1.0, lambda: NumpyUCB(2.0)),
    "gradient_bandit": (
        qjax.algorithms.gradient_bandit(0.4), 0.0, 1.0,
        lambda: NumpyGradient(0.4, True),
    ),
    "gradient_bandit_no_baseline": (
        qjax.algorithms.gradient_bandit(0.1, baseline="none"), 0.0, 1.0,
        lambda: NumpyGradient(0.1, False),
    ),
}  # fmt: skip


@pytest.mark.parametrize("case", list(CASES))
def test_each_algorithm_pulls_and_learns_as_the_books_pseudocode(case):
    rule, epsilon, alpha, make_numpy = CASES[case]
    rng = np.random.default_rng(7)
    q_star = rng.normal(0.0, 1.0, ARMS).astype(np.float32)
    noise = rng.normal(0.0, 1.0, (STEPS, ARMS)).astype(np.float32)
    words = rng.integers(0, 2**32, (STEPS, 2), dtype=np.uint32)
    tie_words = rng.integers(0, 2**32, STEPS, dtype=np.uint32)
    state, actions, rewards = _qjax_run(
        rule, epsilon, alpha, q_star, noise, words, tie_words
    )
    book = make_numpy()
    for t in range(STEPS):
        a = book.act(words[t], tie_words[t])
        assert a == actions[t], f"{case}: step {t}"
        book.learn(a, float(q_star[a]) + float(noise[t, a]))
    paid = q_star[actions] + noise[np.arange(STEPS), actions]
    np.testing.assert_allclose(rewards, paid, rtol=1e-6)
    learned = rule.greedy_table(state)[0]
    expected = book.h if isinstance(book, NumpyGradient) else book.q
    np.testing.assert_allclose(learned, expected, rtol=1e-4, atol=1e-5)
    if hasattr(state, "n"):
        np.testing.assert_array_equal(state.n[0], book.n)
    assert len(set(actions.tolist())) > 1, case  # it explored


# --- through the loop -----------------------------------------------------------------


def test_ucb_trains_the_same_bits_through_train_vmap_study_and_resume(tmp_path):
    """200 runs of UCB (c = 1): the same bits through study, jit(train) and a
    study resumed from a checkpoint (vmap(train) is the study's own batch);
    the average reward of the last 500 pulls as the same runs in NumPy,
    within the runs' spread."""
    config = qjax.Config(env_id=TESTBED, algorithm=qjax.algorithms.ucb(1.0))
    result = qjax.study(jax.random.key(2), config, RUNS)
    keys = jax.random.split(jax.random.key(2), RUNS)
    train = jax.jit(qjax.train)
    for i in (0, RUNS - 1):
        row = jax.tree.map(lambda x, i=i: x[i], result)
        assert_same(train(keys[i], config), row, f"train vs study, seed {i}")
    assert result.step_reward.shape == result.step_optimal.shape == (RUNS, 1000)
    assert np.all(np.asarray(result.num_steps) == 1000)
    # The per-step rewards sum to the run's one episode's return.
    np.testing.assert_allclose(
        result.step_reward.sum(axis=1), result.episode_return[:, 0], rtol=1e-4
    )
    # Each arm is pulled once first (UCB's unpulled arms are maximizing).
    counts = np.asarray(result.algorithm_state.n)[:, 0]
    assert np.all(counts.sum(axis=1) == 1000) and counts.min() >= 1
    np.testing.assert_array_equal(result.step_optimal[:, :10].sum(axis=0) > 0, True)
    late = np.asarray(result.step_reward)[:, 500:].mean(axis=1)
    book = _numpy_ucb_runs(np.random.default_rng(1), 1.0, RUNS)
    spread = np.hypot(late.std(), book.std()) / np.sqrt(RUNS)
    assert abs(late.mean() - book.mean()) < 4 * spread
    # A study checkpointed part-way and resumed ends with the same bits.
    first = qjax.Study(jax.random.key(2), config, RUNS)
    first.advance(num_chunks=3)
    assert not first.done
    np.savez(tmp_path / "study.npz", **first.state_arrays())
    second = qjax.Study(jax.random.key(2), config, RUNS)
    with np.load(tmp_path / "study.npz") as saved:
        second.load_state_arrays(dict(saved))
    resumed = second.run()
    for name in ("step_reward", "step_optimal", "q_table"):
        np.testing.assert_array_equal(getattr(resumed, name), getattr(result, name))


def _numpy_ucb_runs(rng, c, runs):
    """The average reward over pulls 500..999 of ``runs`` NumPy UCB bandits
    (eq. 2.10, sample averages, random ties) on the testbed, vectorized over
    runs."""
    q_star = rng.normal(0.0, 1.0, (runs, ARMS))
    q, n = np.zeros((runs, ARMS)), np.zeros((runs, ARMS))
    late, rows = np.zeros(runs), np.arange(runs)
    for t in range(1, 1001):
        with np.errstate(divide="ignore", invalid="ignore"):
            values = np.where(n > 0, q + c * np.sqrt(np.log(t) / n), np.inf)
        values = values + 1e-9 * rng.random((runs, ARMS))  # random ties
        a = values.argmax(axis=1)
        r = q_star[rows, a] + rng.normal(size=runs)
        n[rows, a] += 1
        q[rows, a] += (r - q[rows, a]) / n[rows, a]
        if t > 500:
            late += r / 500
    return late


def test_configs_that_differ_in_a_hyperparameter_stack():
    """Figure 2.5's alphas, and 2.3's initial values with two epsilons: one
    program each (the hyperparameters and rates are leaves; Figure 2.5's
    testbed of mean 4 is tested in tests/envs/test_testbed.py)."""
    rule = qjax.algorithms.gradient_bandit(baseline="none")
    stacked = qjax.stack_configs(
        [
            qjax.Config(
                env_id=TESTBED, algorithm=rule.with_hyperparameters(step_size=a)
            )
            for a in (0.1, 0.4)
        ]
    )
    np.testing.assert_allclose(
        stacked.algorithm.hyperparameters["step_size"], [0.1, 0.4]
    )
    assert stacked.algorithm.name == "gradient_bandit(baseline=none)"
    optimistic = qjax.algorithms.constant_step_size(5.0)
    greedy = qjax.Schedules.constant(explore_rate=0.0)
    realistic = optimistic.with_hyperparameters(initial_value=0.0)
    both = qjax.stack_configs(
        [
            qjax.Config.of(TESTBED, optimistic, schedules=greedy),
            qjax.Config.of(TESTBED, realistic),
        ]
    )
    np.testing.assert_allclose(both.algorithm.hyperparameters["initial_value"], [5, 0])
    np.testing.assert_allclose(both.max_explore_rate, [0.0, 0.1])
    np.testing.assert_allclose(both.min_explore_rate, [0.0, 0.1])
    np.testing.assert_allclose(both.min_learning_rate, [0.1, 0.1])


# --- bad input ------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("make", "match"),
    [
        (lambda: qjax.algorithms.ucb(-1.0), "confidence=-1.0 must be >= 0"),
        (lambda: qjax.algorithms.gradient_bandit(-0.1), "step_size=-0.1 must be"),
        (
            lambda: qjax.algorithms.gradient_bandit(baseline="mean"),
            "baseline='mean' is not supported; allowed: 'average', 'none'",
        ),
        (
            lambda: qjax.algorithms.constant_step_size(float("nan")),
            "initial_value=nan must be finite",
        ),
        (
            lambda: qjax.algorithms.algorithm("gradient_bandit(baseline=zero)"),
            "baseline='zero' is not supported",
        ),
        (
            lambda: qjax.Config(env_id=TESTBED, algorithm="ucb", record_td_error=True),
            "ucb reports no TD error",
        ),
    ],
)
def test_bad_hyperparameters_are_refused_with_the_field(make, match):
    with pytest.raises(ValueError, match=match.replace("(", r"\(").replace(")", r"\)")):
        make()


def test_the_bandits_pass_the_protocol_check():
    from qjax.algorithms._checks import check_algorithm

    for name in ("sample_average", "constant_step_size", "ucb", "gradient_bandit"):
        check_algorithm(qjax.algorithms.algorithm(name), 1, ARMS, where=name)
    check_algorithm(qjax.algorithms.gradient_bandit(baseline="none"), 3, 4)


def test_names_resolve_to_the_values_and_back():
    rule = qjax.algorithms.algorithm("gradient_bandit(baseline=none)")
    assert rule.name == "gradient_bandit(baseline=none)"
    assert qjax.algorithms.algorithm(rule.name).static_key() == rule.static_key()
    config = qjax.Config(env_id=TESTBED)
    assert config.algorithm == "sample_average" and config.tie_break == "random"
    assert config.max_episodes == 1 and config.horizon == 1000
    assert config.record_steps and config.num_recorded_steps == 1000

"""The Monte Carlo methods of chapter 5 on their episode buffer.

Each is checked against a NumPy transcription of Sutton & Barto's pseudocode
(2nd ed., sections 5.1, 5.3, 5.4, 5.5-5.6 and 5.7), written here with plain
Python lists of returns, as the book's boxes keep them:

* fed the same episodes (random states that repeat, so that first visits
  matter; noisy rewards; terminations and time-limit cuts; inactive
  transitions among them), through both table layouts;
* through the training loop on Blackjack-v1: the learned values against the
  exact ones of ``qjax.policy_value`` and ``qjax.optimum`` within a
  statistical tolerance, jitted, batched by ``vmap``, in a study and by name
  on the command line.

Few compiled programs: the suite's budget is tight.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import qjax
from qjax import internal
from qjax.algorithms import (
    ArrayTables,
    Decision,
    Transition,
    mc_prediction,
    monte_carlo_es,
    off_policy_mc_control,
    off_policy_mc_prediction,
    on_policy_mc_control,
)
from qjax.envs._blackjack_model import row_of
from qjax.training import _tables

F32 = np.float32
S, A = 6, 2
GAMMA, EPS = F32(0.9), F32(0.3)
MAX_STEPS = 6


def random_episodes(seed=0, count=60):
    """Episodes of 1..MAX_STEPS steps over S states that repeat."""
    rng = np.random.default_rng(seed)
    episodes = []
    for _ in range(count):
        length = int(rng.integers(1, MAX_STEPS + 1))
        terminated = bool(rng.random() < 0.7)  # else cut by the time limit
        steps = []
        for t in range(length):
            end = t == length - 1
            steps.append(
                dict(
                    s=int(rng.integers(S)),
                    a=int(rng.integers(A)),
                    r=float(F32(rng.normal())),
                    d=0.0 if end and terminated else float(GAMMA),
                    last=end,
                )
            )
        episodes.append(steps)
    return episodes


EPISODES = random_episodes()


def transitions(episodes, seed=1):
    """The episodes' steps as one stacked Transition, inactive ones between."""
    rng = np.random.default_rng(seed)
    rows = []
    for steps in episodes:
        for step in steps:
            if rng.random() < 0.1:
                rows.append(
                    dict(s=int(rng.integers(S)), a=1, r=5.0, d=0.5, last=True, on=False)
                )
            rows.append({**step, "on": True})
    columns = {k: np.asarray([row[k] for row in rows]) for k in rows[0]}
    x = Transition.of(
        s_tm1=columns["s"], a_tm1=columns["a"], r_t=columns["r"],
        discount_t=columns["d"], s_t=columns["s"], active=columns["on"],
        done=columns["last"] & columns["on"], last=columns["last"] & columns["on"],
        learning_rate=0.1, epsilon_t=EPS,
    )  # fmt: skip
    return jax.tree.map(
        lambda v: jnp.broadcast_to(v, (len(rows),)) if jnp.ndim(v) == 0 else v,
        x._replace(tie_break=None),
    )


XS = transitions(EPISODES)


def drive(rule, xs, *, cellwise=False):
    """The rule's state after ``xs``, through one of the two table layouts."""
    tables = ArrayTables()
    if cellwise:  # the layout benchmarks/layouts.py forces
        with pytest.MonkeyPatch.context() as patch:
            patch.setattr(_tables, "CELLWISE_MAX", _tables.FORCED)
            tables = internal.QCells(S, A, one_kernel=True)
        assert tables.cellwise

    def is_table(x):
        return jnp.shape(x) == (S, A)

    def run(xs):
        init = rule.init(S, A)
        body = init
        if cellwise:
            body = jax.tree.map(lambda x: tables.unpack(x) if is_table(x) else x, init)
        body, _ = jax.lax.scan(
            lambda st, x: (
                rule.update(tables, st, x._replace(tie_break="first")),
                None,
            ),
            body,
            xs,
        )
        if not cellwise:
            return body
        return jax.tree.map(
            lambda x, b: tables.pack(b) if is_table(x) else b, init, body
        )

    return jax.jit(run)(xs)


# --- the NumPy transcriptions (the book's boxes, lists of returns) ----------------


def first_visit_prediction(episodes):
    """Section 5.1's box: V(s) = average(Returns(s)) over first visits."""
    returns = {s: [] for s in range(S)}
    for steps in episodes:
        g = 0.0
        for t in reversed(range(len(steps))):
            g = GAMMA * g + steps[t]["r"]
            if steps[t]["s"] not in [x["s"] for x in steps[:t]]:
                returns[steps[t]["s"]].append(g)
    return np.array([np.mean(r) if r else 0.0 for r in returns.values()])


def first_visit_control(episodes):
    """Sections 5.3 and 5.4's boxes: Q(s, a) = average(Returns(s, a)) over
    first visits of the pair (the policy improvement is the acting's)."""
    returns = {(s, a): [] for s in range(S) for a in range(A)}
    for steps in episodes:
        g = 0.0
        for t in reversed(range(len(steps))):
            g = GAMMA * g + steps[t]["r"]
            pair = (steps[t]["s"], steps[t]["a"])
            if pair not in [(x["s"], x["a"]) for x in steps[:t]]:
                returns[pair].append(g)
    return np.array(
        [[np.mean(returns[s, a] or [0.0]) for a in range(A)] for s in range(S)]
    )


def importance_sampling(episodes, pi, b, weighted):
    """Section 5.5: first-visit V(s) = sum rho G / |T(s)| (ordinary, 5.5) or
    sum rho G / sum rho (weighted, 5.6), rho = prod pi / b to the end (5.3)."""
    scaled = {s: [] for s in range(S)}
    rhos = {s: [] for s in range(S)}
    for steps in episodes:
        for t, step in enumerate(steps):
            if step["s"] in [x["s"] for x in steps[:t]]:
                continue
            g = sum(GAMMA ** (k - t) * steps[k]["r"] for k in range(t, len(steps)))
            rho = np.prod([pi[x["s"], x["a"]] / b[x["s"], x["a"]] for x in steps[t:]])
            scaled[step["s"]].append(rho * g)
            rhos[step["s"]].append(rho)
    v = np.zeros(S)
    for s in range(S):
        if weighted and sum(rhos[s]) > 0:
            v[s] = sum(scaled[s]) / sum(rhos[s])
        elif not weighted and scaled[s]:
            v[s] = np.mean(scaled[s])
    return v


def off_policy_control(episodes):
    """Section 5.7's box, b epsilon-greedy on Q as the episode starts."""
    q, c = np.zeros((S, A)), np.zeros((S, A))
    for steps in episodes:
        greedy = np.argmax(q, axis=1)
        b = np.full((S, A), EPS / A)
        b[np.arange(S), greedy] += 1 - EPS
        g, w = 0.0, 1.0
        for t in reversed(range(len(steps))):
            s, a = steps[t]["s"], steps[t]["a"]
            g = GAMMA * g + steps[t]["r"]
            c[s, a] += w
            q[s, a] += w / c[s, a] * (g - q[s, a])
            if a != np.argmax(q[s]):
                break
            w = w / b[s, a]
    return q


rng = np.random.default_rng(2)
PI = rng.dirichlet(np.ones(A), S).astype(F32)
PI[0] = (1.0, 0.0)  # a target that never takes an action: rho = 0 follows
B = rng.dirichlet(np.ones(A) * 3, S).astype(F32)


@pytest.mark.parametrize(
    "rule, want, read",
    [
        (
            mc_prediction(max_steps=MAX_STEPS),
            first_visit_prediction(EPISODES),
            lambda st: st.v,
        ),
        (
            monte_carlo_es(max_steps=MAX_STEPS),
            first_visit_control(EPISODES),
            lambda st: st.q,
        ),
        (
            off_policy_mc_prediction(
                weighting="ordinary", target=PI, behaviour=B, max_steps=MAX_STEPS
            ),
            importance_sampling(EPISODES, PI, B, weighted=False),
            lambda st: st.v,
        ),
        (
            off_policy_mc_prediction(target=PI, behaviour=B, max_steps=MAX_STEPS),
            importance_sampling(EPISODES, PI, B, weighted=True),
            lambda st: st.v,
        ),
        (
            off_policy_mc_control(max_steps=MAX_STEPS),
            off_policy_control(EPISODES),
            lambda st: st.q,
        ),
    ],
    ids=["prediction", "es", "ordinary_is", "weighted_is", "off_policy_control"],
)
def test_matches_the_books_pseudocode_on_the_same_episodes(rule, want, read):
    state = drive(rule, XS)
    np.testing.assert_allclose(read(state), want, rtol=2e-5, atol=2e-6)
    assert np.abs(want).max() > 0.1
    assert int(state.episode.length) == 0  # emptied at the last episode's end
    if jnp.shape(read(state)) == (S, A):  # a Q-table: the loop's other layout
        cells = drive(rule, XS, cellwise=True)
        for got, same in zip(
            jax.tree.leaves(cells), jax.tree.leaves(state), strict=True
        ):
            np.testing.assert_array_equal(got, same)


def test_an_inactive_transition_changes_nothing_mid_episode():
    rule = on_policy_mc_control(max_steps=MAX_STEPS)
    assert rule.update is monte_carlo_es(max_steps=MAX_STEPS).update
    state = drive(rule, XS)
    half = Transition.of(s_tm1=2, a_tm1=1, r_t=1.0, discount_t=0.9, s_t=3)
    state = rule.update(ArrayTables(), state, half)
    assert int(state.episode.length) == 1
    idle = Transition.of(
        s_tm1=1, a_tm1=1, r_t=3.0, discount_t=0.0, s_t=2, learning_rate=0.0,
        active=False, done=True, last=True,
    )  # fmt: skip
    after = rule.update(ArrayTables(), state, idle)
    for got, want in zip(jax.tree.leaves(after), jax.tree.leaves(state), strict=True):
        assert np.asarray(got).tobytes() == np.asarray(want).tobytes()


def decision(s, time_step, word, epsilon=0.0):
    return Decision(
        s=jnp.int32(s), epsilon=jnp.float32(epsilon), legal=None,
        bits=jnp.array([word, word], jnp.uint32), tie_bits=jnp.uint32(0),
        tie_break="first", time_step=jnp.int32(time_step),
    )  # fmt: skip


def test_acting_follows_the_fixed_policy_and_the_exploring_start():
    tables = ArrayTables()
    stick = mc_prediction(policy="blackjack_sticks_on_20")
    state = stick.init(380, 2)
    words = np.linspace(0, 2**32 - 1, 16).astype(np.uint32)
    for total, want in ((13, 1), (19, 1), (20, 0), (21, 0)):
        s = row_of(total, 2, 1)
        assert {int(stick.act(tables, state, decision(s, 0, w))) for w in words} == {
            want
        }
    uniform = mc_prediction(max_steps=MAX_STEPS)
    state = uniform.init(S, A)
    assert {int(uniform.act(tables, state, decision(0, 3, w))) for w in words} == {0, 1}
    # Monte Carlo ES: the first action of an episode at random, then greedy.
    es = monte_carlo_es(max_steps=MAX_STEPS)
    state = es.init(S, A)._replace(q=jnp.zeros((S, A)).at[0, 1].set(1.0))
    first = {int(es.act(tables, state, decision(0, 0, w))) for w in words}
    later = {int(es.act(tables, state, decision(0, 1, w))) for w in words}
    assert first == {0, 1} and later == {1}


# --- through the loop, on Blackjack-v1 ------------------------------------------------


def test_first_visit_prediction_learns_the_sticks_on_20_values():
    """Figure 5.1 in small: V after 4,000 hands of each of two seeds (batched
    by vmap, jitted) against the exact values of the policy that sticks on 20
    or 21, each within 4.5 standard errors (a return is in [-1, 1])."""
    config = qjax.Config(
        env_id="Blackjack-v1",
        algorithm="mc_prediction(policy=blackjack_sticks_on_20)",
        max_episodes=4000,
    )
    assert config.algorithm == mc_prediction(policy="blackjack_sticks_on_20")
    keys = jax.random.split(jax.random.key(0), 2)
    batched = jax.jit(jax.vmap(qjax.train, in_axes=(0, None)))(keys, config)
    policy = qjax.envs.blackjack_policy()
    exact = qjax.policy_value(qjax.mdp("Blackjack-v1"), policy, 1.0)
    state = batched.algorithm_state
    np.testing.assert_array_equal(state.policy[0], policy)
    np.testing.assert_array_equal(batched.q_table[:, :, 0], state.v)
    for v, visits in zip(np.asarray(state.v), np.asarray(state.visits), strict=True):
        seen = visits >= 30
        assert seen.sum() > 100
        assert np.all(np.abs(v - exact)[seen] <= 4.5 / np.sqrt(visits[seen]))


def test_monte_carlo_es_nears_the_exact_optimum_in_a_resumed_study():
    """Figure 5.2 in small: two seeds of 100,000 hands each; the greedy
    policy's exact value within 0.015 of qjax.optimum's -0.0431. The study
    is stopped after one device call and resumed from its state's arrays (a
    checkpoint's), mid-episode buffers included: the same bits."""
    config = qjax.Config(
        env_id="Blackjack-v1", algorithm="monte_carlo_es", max_episodes=100_000
    )
    first = qjax.Study(jax.random.key(0), config, 2)
    first.advance(num_chunks=3)
    assert not first.done
    saved = first.state_arrays()
    studied = first.run()
    resumed = qjax.Study(jax.random.key(0), config, 2)
    resumed.load_state_arrays(saved)
    again = resumed.run()
    for a, b in zip(jax.tree.leaves(studied), jax.tree.leaves(again), strict=True):
        np.testing.assert_array_equal(np.asarray(a), np.asarray(b))
    values = qjax.greedy_value(studied.q_table, config)
    best = qjax.optimum("Blackjack-v1").value
    assert np.all(values > best - 0.015) and np.all(values <= best + 1e-9)


def test_off_policy_control_learns_a_near_optimal_greedy_policy():
    """Section 5.7 on Blackjack-v1: epsilon-greedy behaviour at 0.3, the
    greedy target's exact value after 100,000 hands of each of two seeds
    within 0.025 of the optimum (it reaches about -0.052)."""
    config = qjax.Config(
        env_id="Blackjack-v1", algorithm="off_policy_mc_control",
        max_episodes=100_000, min_explore_rate=0.3, max_explore_rate=0.3,
    )  # fmt: skip
    studied = qjax.study(jax.random.key(0), config, 2)
    values = qjax.greedy_value(studied.q_table, config)
    assert np.all(values > qjax.optimum("Blackjack-v1").value - 0.025), values


def test_off_policy_prediction_of_example_5_4():
    """Example 5.4's state (dealer 2, sum 13, usable ace), a task variant
    that starts there: both estimates near its exact value -0.2772 after
    1,000 random hands, averaged over 8 seeds of one study."""
    env = qjax.envs.blackjack(start=(13, 2, 1))
    s0 = row_of(13, 2, 1)
    exact = qjax.policy_value(qjax.mdp(env), qjax.envs.blackjack_policy(), 1.0)[s0]
    assert abs(exact - -0.27726) < 1e-3  # the book's 100 million episodes
    rule = off_policy_mc_prediction(
        weighting="weighted", target="blackjack_sticks_on_20"
    )
    config = qjax.Config(env=env, algorithm=rule, max_episodes=1000)
    studied = qjax.study(jax.random.key(3), config, 8)
    v = np.asarray(studied.algorithm_state.v)[:, s0]
    assert abs(v.mean() - exact) < 0.05
    assert np.all(np.asarray(studied.algorithm_state.weight)[:, s0] > 0)


def test_the_config_refuses_a_horizon_longer_than_the_buffer():
    with pytest.raises(ValueError, match=r"max_time_steps=250: monte_carlo_es holds"):
        qjax.Config(algorithm="monte_carlo_es")
    config = qjax.Config(algorithm="monte_carlo_es(max_steps=250)")
    assert config.algorithm.max_episode_steps == 250


@pytest.mark.parametrize(
    "build, needle",
    [
        (lambda: mc_prediction(policy="greedy"), "policy='greedy' is not a fixed"),
        (lambda: mc_prediction(policy=np.ones((3, 2))), "action probabilities"),
        (lambda: monte_carlo_es(max_steps=0), "max_steps=0 must be an integer >= 1"),
        (
            lambda: off_policy_mc_prediction(weighting="per_decision"),
            "weighting='per_decision' is not supported",
        ),
        (
            lambda: off_policy_mc_prediction(target=PI, behaviour=np.eye(A)[[0] * S]),
            "behaviour must cover target",
        ),
        (
            lambda: qjax.Config(
                env_id="FrozenLake-v1",
                algorithm="mc_prediction(policy=blackjack_sticks_on_20, max_steps=100)",
            ),
            "has shape (380, 2); this task needs (16, 4)",
        ),
        (lambda: qjax.envs.blackjack(start=(22, 2, 0)), "start=(22, 2, 0) must be"),
        (lambda: qjax.envs.blackjack_policy(30), "stick_from=30 must be in 4..22"),
    ],
)
def test_bad_values_are_refused(build, needle):
    with pytest.raises(
        ValueError, match=needle.replace("(", r"\(").replace(")", r"\)")
    ):
        build()


def test_names_resolve_and_the_command_trains_by_name(tmp_path):
    names = [
        "mc_prediction(policy=blackjack_sticks_on_20)",
        "monte_carlo_es(max_steps=40)",
        "on_policy_mc_control",
        "off_policy_mc_prediction(weighting=ordinary, target=blackjack_sticks_on_20)",
        "off_policy_mc_control",
    ]
    for name in names:
        rule = qjax.algorithms.algorithm(name)
        assert rule.name == name and qjax.algorithms.algorithm(rule.name) is rule
    from qjax.cli import _train_flags
    from qjax.cli._main import main, parse

    flags = ["--algorithm", "off_policy_mc_prediction", "--weighting", "ordinary"]
    flags += ["--target", "blackjack_sticks_on_20", "--max-steps", "20"]
    _, parsed, given = parse(["train", "--env-id", "Blackjack-v1", *flags])
    config = _train_flags.config_from_flags(parsed, given)
    assert config.algorithm is qjax.algorithms.algorithm(names[3])

    # On-policy epsilon-soft control by name on the command line, epsilon 0.1
    # throughout: after 50,000 hands its greedy policy (about -0.087) is far
    # better than sticking always (-0.183) or on 20 and 21 only (-0.350), on
    # its way to the optimum (-0.043).
    out = tmp_path / "run"
    args = ["train", "--env-id", "Blackjack-v1", "--algorithm", "on_policy_mc_control"]
    args += ["--max-episodes", "50000", "--min-explore-rate", "0.1"]
    args += ["--max-explore-rate", "0.1", "--no-pictures", "--no-progress"]
    assert main([*args, "--out", str(out)]) == 0
    with np.load(out / "results.npz") as results:
        q_table = results["q_table"]
    config = qjax.Config(env_id="Blackjack-v1", algorithm="on_policy_mc_control")
    value = qjax.greedy_value(q_table, config)
    assert np.all(value > -0.1), value

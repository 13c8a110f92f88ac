"""Value iteration and policy evaluation: hand-computed MDPs, NumPy, Gymnasium's
own tables, sampling; float64 whatever the user's x64 flag."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import qjax
from qjax.exact import fraction_of_optimum, make_mdp


def _choice_mdp():
    """State 0: "end" pays 1 and ends; "stay" pays 0.5 and stays. State 1 ends."""
    p = np.zeros((2, 2, 2))
    p[0, 0, 1] = 1.0
    p[0, 1, 0] = 1.0
    r = np.array([[1.0, 0.5], [0.0, 0.0]])
    return make_mdp(p, r, np.array([False, True]), [1.0, 0.0])


def _numpy_value_iteration(p, r, terminal, discount, horizon=None, sweeps=20_000):
    """An independent float64 transcription of Sutton & Barto's section 4.4."""
    p = np.asarray(p, np.float64)
    r = np.asarray(r, np.float64)
    v = np.zeros(p.shape[0])
    steps = horizon if horizon is not None else sweeps
    for _ in range(steps):
        q = np.einsum("sat,sat->sa", p, r) + discount * p @ v
        q[terminal] = 0.0
        v = q.max(axis=1)
    return v, q


def _gymnasium_optimum(env_id, horizon):
    """Backward induction in float64 over Gymnasium's own ``P[s][a]`` lists,
    independent of qjax's model: a transition marked done pays its reward and
    ends the episode."""
    import gymnasium

    env = gymnasium.make(env_id).unwrapped
    n_s, n_a = env.observation_space.n, env.action_space.n
    start = int(env.reset(seed=0)[0])
    v = np.zeros(n_s)
    for _ in range(horizon):
        v = np.array(
            [
                max(
                    sum(p * (r + (0.0 if done else v[t])) for p, t, r, done in P[a])
                    for a in range(n_a)
                )
                for P in (env.P[s] for s in range(n_s))
            ]
        )
    return float(v[start])


@pytest.mark.parametrize("user_x64", [False, True])
@pytest.mark.parametrize(
    "env_id, horizon",
    [("FrozenLake8x8-v1", 200), ("FrozenLake-v1", 100), ("CliffWalking-v1", None)],
)
def test_optimum_is_float64_against_gymnasium(env_id, horizon, user_x64):
    """Exact means float64, and the user's jax_enable_x64 stays as it was."""
    with jax.enable_x64(user_x64):
        best = qjax.optimum(env_id)
        flag = jax.config.jax_enable_x64
    assert flag == user_x64
    assert best.horizon == horizon
    assert best.solution.v.dtype == best.mdp.transitions.dtype == np.float64
    if horizon is None:
        # CliffWalking: the 13-step path along the cliff, exactly; 100 steps of
        # backward induction find the same.
        assert best.value == -13.0 == _gymnasium_optimum(env_id, 100)
    else:
        # float32 ends 2e-6 (8x8) and 8e-7 (4x4) away.
        assert abs(best.value - _gymnasium_optimum(env_id, horizon)) < 1e-9


def _numpy_policy_value(p, r, terminal, probs, discount):
    """Exact (I - discount P_pi)^-1 r_pi on the non-terminal states."""
    p = np.asarray(p, np.float64)
    r_pi = np.einsum("sa,sat,sat->s", probs, p, r)
    p_pi = np.einsum("sa,sat->st", probs, p)
    live = ~np.asarray(terminal)
    v = np.zeros(p.shape[0])
    a = np.eye(live.sum()) - discount * p_pi[np.ix_(live, live)]
    v[live] = np.linalg.solve(a, r_pi[live])
    return v


def test_hand_computed_infinite_and_finite_horizon():
    mdp = _choice_mdp()
    solution = qjax.value_iteration(mdp, 0.9)
    # Staying forever: 0.5 / (1 - 0.9) = 5 > 1.
    np.testing.assert_allclose(solution.v, [5.0, 0.0], rtol=1e-5)
    np.testing.assert_allclose(solution.q[0], [1.0, 5.0], rtol=1e-5)
    assert solution.policy.tolist() == [1, 0] and bool(solution.converged)

    # Three steps: V1 = 1, V2 = 0.5 + 0.9 * 1 = 1.4, V3 = 0.5 + 0.9 * 1.4 = 1.76;
    # stay while there is time, end on the last step.
    finite = qjax.value_iteration(mdp, 0.9, horizon=3)
    np.testing.assert_allclose(finite.v, [1.76, 0.0], rtol=1e-6)
    np.testing.assert_allclose(finite.q[0], [1.0, 1.76], rtol=1e-6)
    assert finite.policy.shape == (3, 2)
    assert finite.policy[:, 0].tolist() == [1, 1, 0]

    # The values of the optimal policies are the optimal values.
    stay = jnp.array([1, 0])
    np.testing.assert_allclose(qjax.policy_value(mdp, stay, 0.9), [5.0, 0.0], rtol=1e-5)
    np.testing.assert_allclose(
        qjax.policy_value(mdp, finite.policy, 0.9, 3), finite.v, rtol=1e-6
    )
    # A stationary "stay" policy over 3 steps: 0.5 * (1 + 0.9 + 0.81).
    np.testing.assert_allclose(
        qjax.policy_value(mdp, stay, 0.9, 3)[0], 0.5 * 2.71, rtol=1e-6
    )


@pytest.mark.parametrize("env_id", ["FrozenLake8x8-v1", "CliffWalking-v1"])
@pytest.mark.parametrize("discount", [0.9, 0.99])
def test_value_iteration_matches_numpy(env_id, discount):
    mdp = qjax.mdp(env_id)
    p, r, t = (np.asarray(x) for x in (mdp.transitions, mdp.rewards, mdp.terminal))
    v_ref, q_ref = _numpy_value_iteration(p, r, t, discount)
    solution = qjax.value_iteration(mdp, discount)
    scale = max(1.0, np.abs(v_ref).max())
    assert solution.v.dtype == solution.q.dtype == np.float64
    np.testing.assert_allclose(solution.v, v_ref, rtol=0, atol=1e-9 * scale)
    # The returned policy is optimal: its exact value is the optimum.
    probs = np.eye(mdp.num_actions)[np.asarray(solution.policy)]
    np.testing.assert_allclose(
        _numpy_policy_value(p, r, t, probs, discount), v_ref, rtol=0, atol=1e-9 * scale
    )
    horizon = 50
    v_h, _ = _numpy_value_iteration(p, r, t, discount, horizon)
    finite = qjax.value_iteration(mdp, discount, horizon)
    np.testing.assert_allclose(finite.v, v_h, rtol=0, atol=1e-12 * scale)


def test_policy_value_matches_a_linear_solve():
    mdp = qjax.mdp("FrozenLake-v1")
    probs = jax.random.dirichlet(jax.random.key(0), jnp.ones(4), (16,))
    p, r, t = (np.asarray(x) for x in (mdp.transitions, mdp.rewards, mdp.terminal))
    expected = _numpy_policy_value(p, r, t, np.asarray(probs, np.float64), 0.95)
    np.testing.assert_allclose(
        qjax.policy_value(mdp, probs, 0.95), expected, rtol=0, atol=1e-10
    )


def test_jit_vmap_and_eager_agree():
    """Under the user's jit and vmap (x64 off) the values are float64 too."""
    mdp = qjax.mdp("FrozenLake-v1")
    discounts = jnp.array([0.5, 0.9, 0.99])
    batched = jax.jit(jax.vmap(lambda d: qjax.value_iteration(mdp, d, 100).v))(
        discounts
    )
    assert batched.dtype == jnp.float64 and not jax.config.jax_enable_x64
    for i, d in enumerate(discounts):
        eager = qjax.value_iteration(mdp, float(d), 100).v
        assert isinstance(eager, np.ndarray) and eager.dtype == np.float64
        np.testing.assert_allclose(np.asarray(batched[i]), eager, rtol=1e-14)
    policies = jax.random.randint(jax.random.key(1), (5, 16), 0, 4)
    values = jax.vmap(lambda pi: qjax.policy_value(mdp, pi, 1.0, 100))(policies)
    assert values.dtype == jnp.float64
    for i in range(5):
        np.testing.assert_allclose(
            np.asarray(values[i]),
            qjax.policy_value(mdp, policies[i], 1.0, 100),
            rtol=1e-14,
        )
    # Over MDPs: vmapped, or closed over by a jit, they stay float64; passed
    # to a jit with x64 off, JAX casts them to float32 (1/3 becomes 0.33333334).
    two = jax.tree.map(lambda *x: np.stack(x), mdp, mdp)
    eager = qjax.value_iteration(mdp, 0.9, 100).v
    by_mdp = jax.jit(
        lambda: jax.vmap(lambda m: qjax.value_iteration(m, 0.9, 100).v)(two)
    )
    np.testing.assert_array_equal(np.asarray(by_mdp()), np.stack([eager, eager]))


def test_a_policy_that_never_ends_is_worth_minus_infinity():
    mdp = qjax.mdp("CliffWalking-v1")
    up = jnp.zeros(48, jnp.int32)  # into the top wall forever, -1 a step
    v = qjax.policy_value(mdp, up, 1.0, max_iterations=500)
    assert float(v[36]) == -np.inf
    # Within a horizon it is just the steps: -1 each.
    assert float(qjax.policy_value(mdp, up, 1.0, horizon=100)[36]) == -100.0
    # The optimum is the 13-step path along the cliff.
    best = qjax.optimum("CliffWalking-v1")
    assert best.value == -13.0 and best.horizon is None


def test_greedy_value_equals_sampled_success():
    """The exact score of a greedy policy is what many sampled episodes estimate."""
    config = qjax.Config(env_id="FrozenLake-v1")
    optimal = qjax.optimum("FrozenLake-v1")
    # The infinite-horizon optimal policy's actions as a Q-table.
    q_table = jax.nn.one_hot(qjax.value_iteration(optimal.mdp, 0.999).policy, 4)
    value = qjax.greedy_value(q_table, config)
    assert isinstance(value, np.ndarray | np.float64) and value.dtype == np.float64
    # Its greedy policy evaluated plainly in NumPy, 100 steps.
    m = optimal.mdp
    probs = np.eye(4)[np.asarray(jnp.argmax(q_table, axis=1))]
    r_pi = np.einsum("sa,sat,sat->s", probs, m.transitions, m.rewards)
    p_pi = np.einsum("sa,sat->st", probs, m.transitions)
    v = np.zeros(16)
    for _ in range(100):
        v = np.where(m.terminal, 0.0, r_pi + p_pi @ v)
    assert abs(float(value) - v[0]) < 1e-12
    exact = float(value)
    returns = qjax.evaluate(jax.random.key(3), q_table, config, 4000)
    sampled = float(jnp.mean(returns > 0))
    assert abs(exact - sampled) < 4 * np.sqrt(exact * (1 - exact) / 4000)
    assert 0.95 * optimal.value < exact <= optimal.value + 1e-6
    # A batch of tables, one value each.
    batch = jnp.stack([q_table, jnp.zeros_like(q_table)])
    values = qjax.greedy_value(batch, config)
    assert values.shape == (2,)
    np.testing.assert_allclose(values[0], exact)


def test_greedy_policy_splits_ties_as_the_config_acts():
    q = jnp.array([[1.0, 3.0, 3.0, 0.0]] * 15 + [[2.0, 2.0, 2.0, 0.0]])
    first = qjax.exact.greedy_policy(
        q, qjax.Config(env_id="FrozenLake-v1", tie_break="first")
    )
    rand = qjax.exact.greedy_policy(
        q, qjax.Config(env_id="FrozenLake-v1", tie_break="random")
    )
    np.testing.assert_allclose(first[0], [0, 1, 0, 0])
    np.testing.assert_allclose(rand[0], [0, 0.5, 0.5, 0])
    # Float64: a three-way tie is exactly 1/3 (float32's is 0.33333334).
    assert rand.dtype == np.float64
    np.testing.assert_array_equal(rand[15], [1 / 3, 1 / 3, 1 / 3, 0])


def test_fraction_of_optimum():
    np.testing.assert_allclose(fraction_of_optimum([0.5, 0.75], 0.75), [2 / 3, 1.0])
    np.testing.assert_allclose(
        fraction_of_optimum([-13.0, -26.0, -np.inf], -13.0), [1.0, 0.5, 0.0]
    )
    np.testing.assert_allclose(fraction_of_optimum([0.0, -1.0], 0.0), [1.0, 0.0])


def test_exact_scores_puts_greedy_value_and_optimum_together():
    config = qjax.Config(env_id="CliffWalking-v1")
    path = jax.nn.one_hot(qjax.optimum("CliffWalking-v1").solution.policy, 4)
    # All zeros: the first action (up) from the start, which never ends.
    tables = jnp.stack([path, jnp.zeros_like(path)])
    scores = qjax.exact.exact_scores(tables, config)
    assert scores.optimum.value == -13.0 and scores.optimum.score == "return"
    np.testing.assert_array_equal(scores.values, [-13.0, -np.inf])
    np.testing.assert_array_equal(scores.fractions, [1.0, 0.0])
    assert scores.values.dtype == scores.fractions.dtype == np.float64
    one = qjax.exact.exact_scores(path, config)
    assert one.values.shape == () and float(one.fractions) == 1.0


def test_bad_arguments_name_the_field():
    mdp = _choice_mdp()
    with pytest.raises(ValueError, match=r"discount=1.5 must be in \[0, 1\]"):
        qjax.value_iteration(mdp, 1.5)
    with pytest.raises(ValueError, match="horizon=0 must be None or an int >= 1"):
        qjax.value_iteration(mdp, 0.9, horizon=0)
    with pytest.raises(ValueError, match="mdp is a dict"):
        qjax.value_iteration({}, 0.9)
    with pytest.raises(ValueError, match=r"policy has shape \(3,\)"):
        qjax.policy_value(mdp, jnp.zeros(3, jnp.int32), 0.9)
    with pytest.raises(ValueError, match="tol=0 must be > 0"):
        qjax.policy_value(mdp, jnp.zeros(2, jnp.int32), 0.9, tol=0)
    with pytest.raises(ValueError, match=r"q_table has shape \(3, 4\)"):
        qjax.greedy_value(jnp.zeros((3, 4)), qjax.Config(env_id="FrozenLake-v1"))

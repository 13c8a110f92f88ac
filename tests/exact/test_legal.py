"""Legal actions in the exact solvers: a masked 2x4 cliff against a hand count
and value iteration over legal actions written here in NumPy; illegal
policies refused (NaN under jit); a state with no legal action worth 0."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import qjax
from qjax.exact import make_mdp

UP, RIGHT, DOWN, LEFT, JUMP = range(5)
START, GOAL = 4, 7


def _cliff(legal_jump: bool = False):
    """A 2x4 cliff walk (rows 0 top, 1 bottom; state ``row * 4 + col``).

    Start (1, 0), goal (1, 3), cliff (1, 1) and (1, 2): stepping in costs
    -100 and sends the walker back to the start; every other step costs -1.
    A fifth action, ``JUMP``, lands on the goal for free; the mask allows it
    nowhere (unless ``legal_jump``), so the best legal walk is up, right three
    times, down: -5. Ignoring the mask, jumping scores 0.
    """
    p = np.zeros((8, 5, 8))
    r = np.zeros((8, 5, 8))
    for row in range(2):
        for col in range(4):
            s = row * 4 + col
            for a, (dr, dc) in enumerate([(-1, 0), (0, 1), (1, 0), (0, -1)]):
                nr, nc = min(max(row + dr, 0), 1), min(max(col + dc, 0), 3)
                if (nr, nc) in ((1, 1), (1, 2)):
                    p[s, a, START], r[s, a, START] = 1.0, -100.0
                else:
                    p[s, a, nr * 4 + nc], r[s, a, nr * 4 + nc] = 1.0, -1.0
            p[s, JUMP, GOAL] = 1.0
    terminal = np.zeros(8, bool)
    terminal[[5, 6, GOAL]] = True  # the cliff cells are never stood on
    initial = np.zeros(8)
    initial[START] = 1.0
    legal = np.ones((8, 5), bool)
    legal[:, JUMP] = legal_jump
    return make_mdp(p, r, terminal, initial), legal


def _numpy_legal_values(model, legal, discount, steps):
    """``steps`` sweeps of v(s) = max over legal a of r(s, a) + discount P v,
    0 in terminal states and in states with no legal action."""
    p = np.asarray(model.transitions)
    r = np.einsum("sat,sat->sa", p, np.asarray(model.rewards))
    ended = np.asarray(model.terminal) | ~legal.any(axis=1)
    v = np.zeros(p.shape[0])
    for _ in range(steps):
        q = r + discount * p @ v
        v = np.where(ended, 0.0, q.max(axis=1, initial=-np.inf, where=legal))
    return v


def test_optimum_of_a_masked_cliff_walks_around_it():
    model, legal = _cliff()
    task = qjax.envs.from_mdp(model, env_id="masked-cliff", legal_actions=legal)
    assert qjax.optimum(task).value == -5.0  # not the illegal jump's 0
    np.testing.assert_array_equal(qjax.mdp(task).legal, legal)
    timed = qjax.envs.from_mdp(
        model, env_id="masked-cliff-20", time_limit=20, legal_actions=legal
    )
    best = qjax.optimum(timed)
    assert best.value == -5.0
    assert np.all(best.solution.policy[:, START] != JUMP)
    # The same task with the jump allowed: 0, as before the mask counted.
    free, _ = _cliff(legal_jump=True)
    assert qjax.optimum(qjax.envs.from_mdp(free, env_id="free-cliff")).value == 0.0


@pytest.mark.parametrize(("discount", "horizon"), [(1.0, 20), (0.9, None)])
def test_value_iteration_maximizes_over_legal_actions_as_numpy_does(discount, horizon):
    model, legal = _cliff()
    masked = model._replace(legal=legal)
    solution = qjax.value_iteration(masked, discount, horizon)
    want = _numpy_legal_values(model, legal, discount, horizon or 2000)
    np.testing.assert_allclose(solution.v, want, rtol=0, atol=1e-10)
    assert np.all(np.isneginf(solution.q[~model.terminal][:, JUMP]))
    policy = solution.policy if horizon is None else solution.policy[0]
    assert np.all(legal[np.arange(8), policy] | model.terminal)


def test_policy_value_refuses_an_illegal_action_and_scores_a_legal_walk():
    model, legal = _cliff()
    masked = model._replace(legal=legal)
    walk = np.full(8, RIGHT, np.int32)
    walk[START], walk[3] = UP, DOWN  # up, right x3, down
    v = qjax.policy_value(masked, walk, 1.0, 20)
    assert float(masked.start_value(v)) == -5.0
    jump = walk.copy()
    jump[1] = JUMP
    with pytest.raises(
        ValueError, match=r"action 4 in state 1.*allowed: \[0, 1, 2, 3\]"
    ):
        qjax.policy_value(masked, jump, 1.0, 20)
    with pytest.raises(ValueError, match="at step 3"):
        per_step = np.broadcast_to(walk, (20, 8)).copy()
        per_step[3, 1] = JUMP
        qjax.policy_value(masked, per_step, 1.0, 20)
    # Under jit the policy is a tracer: an illegal one gets NaN, not a value.
    traced = jax.jit(lambda pi: qjax.policy_value(masked, pi, 1.0, 20))
    assert np.all(np.isnan(traced(jnp.asarray(jump))))
    assert float(masked.start_value(traced(jnp.asarray(walk)))) == -5.0


def test_a_state_with_no_legal_action_is_worth_zero():
    """State 0 pays -1 to reach state 1 or -3 to reach state 2; state 1 has
    no legal action (it is not marked terminal), state 2 pays +10 once to end.
    So state 1 is a dead end worth 0: from 0, -1 + 0 < -3 + 10."""
    p = np.zeros((4, 2, 4))
    p[0, 0, 1] = p[0, 1, 2] = 1.0
    p[1, :, 0] = 1.0  # would loop back, were any action allowed
    p[2, :, 3] = 1.0
    r = np.zeros((4, 2, 4))
    r[0, 0, 1], r[0, 1, 2], r[2, :, 3] = -1.0, -3.0, 10.0
    r[1, :, 0] = 100.0
    legal = np.array([[True, True], [False, False], [True, True], [False, False]])
    model = make_mdp(p, r, np.array([False, False, False, True]), [1, 0, 0, 0], legal)
    for horizon in (None, 5):
        solution = qjax.value_iteration(model, 1.0, horizon)
        np.testing.assert_array_equal(solution.v, [7.0, 0.0, 10.0, 0.0])
        assert not np.any(np.isnan(solution.q))
        # Any action in the dead end is fine: it is never taken.
        v = qjax.policy_value(model, np.array([0, 1, 0, 0], np.int32), 1.0, horizon)
        np.testing.assert_array_equal(v, [-1.0, 0.0, 10.0, 0.0])


def test_make_mdp_and_from_mdp_check_the_legal_actions():
    model, legal = _cliff()
    with pytest.raises(ValueError, match=r"legal has shape \(8, 4\)"):
        make_mdp(*model[:4], legal[:, :4])
    with pytest.raises(ValueError, match="observed has shape"):
        make_mdp(*model[:4], None, np.arange(9))
    # from_mdp takes the mask from the MDP, once.
    task = qjax.envs.from_mdp(model._replace(legal=legal), env_id="masked")
    np.testing.assert_array_equal(qjax.envs.legal_action_table(task), legal)
    with pytest.raises(ValueError, match="legal_actions given twice"):
        qjax.envs.from_mdp(
            model._replace(legal=legal), env_id="masked", legal_actions=legal
        )
    with pytest.raises(ValueError, match="mdp.observed must be None"):
        qjax.envs.from_mdp(model._replace(observed=np.arange(8)), env_id="seen")

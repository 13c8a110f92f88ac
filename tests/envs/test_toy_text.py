"""FrozenLake, CliffWalking and Blackjack: qjax's adapters against Gymnasium's tasks.

* FrozenLake (4x4, 8x8): for every (state, action), the empirical next-state
  frequencies of many jitted, vmapped steps match Gymnasium's transition table
  ``P`` within a few standard errors; rewards and termination match ``P``;
  the time limit truncates at 100 / 200 steps; the outcome tables are
  Gymnasium's ``P`` itself (and CliffWalking's).
* CliffWalking: step for step against Gymnasium's ``CliffWalking-v1``.
* Blackjack, under each of Gymnasium's three rule sets: the outcome table
  against Gymnasium's own sampled ``Blackjack-v1`` played many hands (a
  chi-square test per (state, action), which rejects a deck with one more
  ten), the table's own sampled steps against its probabilities, its
  expected rewards against ``blackjack_mdp``'s, the rows Gymnasium shows
  after a stick and a bust, and jit against eager steps.
"""

from __future__ import annotations

import gymnasium
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from agreement import assert_train_vmap_study_agree

import qjax
from qjax.envs import _blackjack_model as bj
from qjax.envs import _blackjack_table as bjt
from qjax.envs import _toy_text
from qjax.envs._gymnasium import gymnasium_outcomes

SAMPLES = 3000
NEW_IDS = (
    "FrozenLake-v1",
    "FrozenLake8x8-v1",
    "FrozenLake-misc",
    "CliffWalking-v1",
    "Blackjack-v1",
)
# (number of rows, number of actions, time limit)
SHAPES = {
    "FrozenLake-v1": (16, 4, 100),
    "FrozenLake8x8-v1": (64, 4, 200),
    "FrozenLake-misc": (16, 4, 100),
    "CliffWalking-v1": (48, 4, None),
    "Blackjack-v1": (380, 2, None),
}


def _gym_table(gym_id: str):
    """Gymnasium's P as arrays: probability, reward and done per (s, a, s')."""
    env = gymnasium.make(gym_id)
    P = env.unwrapped.P
    n = len(P)
    prob = np.zeros((n, 4, n))
    reward = np.zeros((n, 4, n))
    done = np.zeros((n, 4, n), bool)
    for s in range(n):
        for a in range(4):
            for p, s2, r, d in P[s][a]:
                prob[s, a, s2] += p
                reward[s, a, s2] = r
                done[s, a, s2] = d
    desc = env.unwrapped.desc.astype(str)
    terminal = np.isin(desc.reshape(-1), ["H", "G"])
    env.close()
    return prob, reward, done, terminal


@pytest.mark.parametrize(
    ("env_id", "gym_id"),
    [("FrozenLake-v1", "FrozenLake-v1"), ("FrozenLake8x8-v1", "FrozenLake8x8-v1")],
)
def test_frozen_lake_matches_gymnasium_P(env_id, gym_id):
    prob, reward, done, terminal = _gym_table(gym_id)
    n = prob.shape[0]
    adapter = qjax.envs.env_adapter(env_id)
    _, start = adapter.reset(jax.random.key(0))
    states = jnp.repeat(jnp.arange(n), 4)
    actions = jnp.tile(jnp.arange(4), n)

    @jax.jit
    def sample(key):
        def one(key, s, a):
            env_state = start.replace(row=s)
            obs, _, r, term, trunc = adapter.step(key, env_state, a, 4)
            return obs, r, term, trunc

        keys = jax.random.split(key, (states.size, SAMPLES))
        return jax.vmap(jax.vmap(one, in_axes=(0, None, None)), in_axes=(0, 0, 0))(
            keys, states, actions
        )

    obs, r, term, trunc = (np.asarray(x) for x in sample(jax.random.key(1)))
    assert not trunc.any()
    for i, (s, a) in enumerate(
        zip(np.asarray(states), np.asarray(actions), strict=True)
    ):
        if terminal[s]:  # Gymnasium's P loops there; an episode never steps on
            continue
        counts = np.bincount(obs[i], minlength=n) / SAMPLES
        p = prob[s, a]
        tol = 5 * np.sqrt(p * (1 - p) / SAMPLES)
        np.testing.assert_array_less(np.abs(counts - p), tol + 1e-12)
        np.testing.assert_array_equal(r[i], reward[s, a, obs[i]])
        np.testing.assert_array_equal(term[i], done[s, a, obs[i]])


@pytest.mark.parametrize(
    ("env_id", "limit"), [("FrozenLake-v1", 100), ("FrozenLake8x8-v1", 200)]
)
def test_frozen_lake_time_limit(env_id, limit):
    adapter = qjax.envs.env_adapter(env_id)
    assert adapter.time_limit == limit
    _, env_state = adapter.reset(jax.random.key(0))

    # Walk into the top-left corner (left, then up): never a hole, never ends.
    def body(env_state, key):
        _, env_state, _, term, trunc = adapter.step(key, env_state, jnp.int32(0), 4)
        # Slips may move the agent; put it back in the corner, keep the clock.
        return env_state.replace(row=jnp.int32(0)), (term, trunc)

    keys = jax.random.split(jax.random.key(2), limit)
    _, (term, trunc) = jax.jit(lambda s, k: jax.lax.scan(body, s, k))(env_state, keys)
    trunc = np.asarray(trunc)
    assert not trunc[: limit - 1].any() and trunc[limit - 1]


def test_frozen_lake_8x8_map_is_gymnasiums():
    env = gymnasium.make("FrozenLake8x8-v1")
    desc = tuple("".join(row) for row in env.unwrapped.desc.astype(str))
    assert desc == _toy_text.FROZEN_LAKE_MAPS["8x8"]
    env.close()


def test_cliff_walking_step_for_step():
    gym_env = gymnasium.make("CliffWalking-v1")
    gym_obs, _ = gym_env.reset(seed=0)
    adapter = qjax.envs.env_adapter("CliffWalking-v1")
    step = jax.jit(adapter.step, static_argnums=3)
    obs, env_state = adapter.reset(jax.random.key(0))
    assert int(obs) == gym_obs == 36
    rng = np.random.default_rng(0)
    # Mostly right and down near the cliff, so that falls and goals happen.
    actions = rng.choice(4, size=400, p=[0.2, 0.4, 0.25, 0.15])
    falls = goals = 0
    for t, action in enumerate(actions):
        key = jax.random.key(t)
        obs, env_state, reward, term, trunc = step(key, env_state, jnp.int32(action), 4)
        gym_obs, gym_reward, gym_term, gym_trunc, _ = gym_env.step(int(action))
        assert int(obs) == gym_obs, t
        assert float(reward) == gym_reward, t
        assert bool(term) == gym_term, t
        assert not bool(trunc) and not gym_trunc
        falls += gym_reward == -100
        if gym_term:
            goals += 1
            gym_obs, _ = gym_env.reset()
            obs, env_state = adapter.reset(key)
            assert int(obs) == gym_obs
    assert falls > 0
    gym_env.close()


def test_cliff_walking_goal_path():
    adapter = qjax.envs.env_adapter("CliffWalking-v1")
    _, env_state = adapter.reset(jax.random.key(0))
    total = 0.0
    for t, action in enumerate([0] + [1] * 11 + [2]):
        obs, env_state, reward, term, _ = adapter.step(
            jax.random.key(t), env_state, jnp.int32(action), 4
        )
        total += float(reward)
    assert bool(term) and int(obs) == 47 and total == -13.0


@pytest.mark.parametrize(
    "env_id", ("FrozenLake-v1", "FrozenLake8x8-v1", "CliffWalking-v1")
)
def test_outcome_tables_are_gymnasiums_P(env_id):
    """Each step draws from Gymnasium's own list ``P[s][a]``: the same
    outcomes, in order, with their rewards and ends."""
    env = gymnasium.make(env_id)
    want = gymnasium_outcomes(env)
    params = qjax.envs.env_adapter(env_id).params
    assert params.observed is None and params.legal is None
    cumulative = np.cumsum(want.prob, axis=-1).astype(np.float32)
    np.testing.assert_array_equal(np.asarray(params.cumulative[0]), cumulative)
    used = want.prob > 0
    for name, got, expected in (
        ("next_row", params.next_row, want.next_row),
        ("reward", params.reward, want.reward),
        ("done", params.done, want.done),
    ):
        np.testing.assert_array_equal(np.asarray(got[0])[used], expected[used], name)
    start = np.cumsum(env.unwrapped.initial_state_distrib).astype(np.float32)
    np.testing.assert_array_equal(np.asarray(params.initial), start)
    env.close()


# --- Blackjack ----------------------------------------------------------------------

# Gymnasium's three rule sets: (sab, natural).
RULES = [(True, False), (False, True), (False, False)]
GYM_HANDS = 60_000


def _natural_state(sab: bool, natural: bool, player, dealer_card: int) -> int | None:
    """The table's state of a natural, where the rules pay it apart."""
    from gymnasium.envs.toy_text.blackjack import is_natural

    if (sab or natural) and is_natural(player):
        return bj.row_of(bj.NATURAL_SUM, dealer_card, 1)
    return None


def _gymnasium_hands(sab: bool, natural: bool, hands: int = GYM_HANDS, seed: int = 0):
    """The starts and steps of ``hands`` hands of Gymnasium's own Blackjack.

    The policy is a fixed random action per row, taken as it is in even
    hands and flipped in odd ones, so both actions are tried from every row a
    hand reaches. Each step is ``(state, action, next row, reward,
    terminated)``: the state is the table's (a natural's own where the rules
    pay it apart, read off Gymnasium's hand), the next row what Gymnasium
    shows, through ``bj.row_of`` (``blackjack_row``'s mapping).
    """
    env = gymnasium.make("Blackjack-v1", sab=sab, natural=natural).unwrapped
    policy = np.random.default_rng(seed).integers(2, size=bj.NUM_ROWS)
    env.reset(seed=seed)
    starts, steps = [], []
    for hand in range(hands):
        obs, _ = env.reset()
        state = _natural_state(sab, natural, env.player, obs[1])
        state = bj.row_of(*obs) if state is None else state
        starts.append(state)
        done = False
        while not done:
            action = int(policy[bj.row_of(*obs)] ^ (hand % 2))
            obs, reward, done, _, _ = env.step(action)
            steps.append((state, action, bj.row_of(*obs), float(reward), bool(done)))
            state = bj.row_of(*obs)
    return np.asarray(starts), steps


def _table_outcomes(table, s: int, a: int) -> dict:
    """``(row shown, reward, terminated) -> probability`` of ``(s, a)``."""
    out = table.outcomes
    probs: dict = {}
    for k in np.flatnonzero(out.prob[s, a] > 0):
        key = (
            int(table.observed[out.next_row[s, a, k]]),
            float(out.reward[s, a, k]),
            bool(out.done[s, a, k]),
        )
        probs[key] = probs.get(key, 0.0) + float(out.prob[s, a, k])
    return probs


def _counts(values) -> dict:
    """``value -> how many times it occurs``."""
    unique, counts = np.unique(np.asarray(values), return_counts=True)
    return {int(v): int(c) for v, c in zip(unique, counts, strict=True)}


def _pearson(counts: dict, probs: dict) -> tuple[float, int]:
    """Pearson's statistic and degrees of freedom of ``counts`` against
    ``probs``; categories expected fewer than 5 times are pooled into one."""
    n = sum(counts.values())
    keys = sorted(set(counts) | set(probs), key=lambda k: probs.get(k, 0.0))
    expected = np.array([n * probs.get(k, 0.0) for k in keys])
    seen = np.array([counts.get(k, 0) for k in keys], float)
    small = expected < 5
    if small.any():
        expected = np.r_[expected[~small], expected[small].sum()]
        seen = np.r_[seen[~small], seen[small].sum()]
    if expected.size < 2:
        return 0.0, 0
    if (expected == 0).any():  # seen where the table cannot go
        return np.inf, expected.size - 1
    return float(((seen - expected) ** 2 / expected).sum()), expected.size - 1


def _table_p_value(table, starts, steps) -> tuple[float, set]:
    """The chi-square p-value of Gymnasium's starts and steps against the
    table (one test per (state, action), summed), and the outcomes seen that
    the table cannot produce."""
    from scipy.stats import chi2

    groups: dict = {}
    for s, a, *outcome in steps:
        counter = groups.setdefault((s, a), {})
        counter[tuple(outcome)] = counter.get(tuple(outcome), 0) + 1
    statistic, dof = _pearson(
        _counts(starts), {int(s): p for s, p in enumerate(table.initial) if p > 0}
    )
    impossible = set()
    for (s, a), counts in groups.items():
        probs = _table_outcomes(table, s, a)
        impossible |= {(s, a, k) for k in set(counts) - set(probs)}
        stat, df = _pearson(counts, probs)
        statistic, dof = statistic + stat, dof + df
    return float(chi2.sf(statistic, dof)), impossible


@pytest.mark.parametrize(("sab", "natural"), RULES)
def test_blackjack_table_is_gymnasiums_sampled_game(sab, natural, monkeypatch):
    """Gymnasium's own game, 60,000 hands under each rule set, against the
    table's exact probabilities: every start and every (state, action)'s
    outcomes (the row shown next, the reward, the end) by Pearson's
    chi-square; no outcome the table cannot produce. The same hands reject
    the table of a deck with one more ten (p < 1e-9), so the test has the
    power to see a small error in the dealer's odds."""
    starts, steps = _gymnasium_hands(sab, natural)
    table = bjt.blackjack_table(sab=sab, natural=natural)
    p_value, impossible = _table_p_value(table, starts, steps)
    assert not impossible, sorted(impossible)[:5]
    assert p_value > 1e-4, p_value
    # Enough pairs were tried: both actions from most rows a hand can be in.
    tried = {(s, a) for s, a, *_ in steps}
    assert len(tried) > 400, len(tried)
    rewards = {r for *_, r, _ in steps}
    assert rewards == ({-1.0, 0.0, 1.0, 1.5} if natural and not sab else {-1, 0, 1})
    if (sab, natural) == (True, False):  # the power check, once
        heavy = np.array([1.0] * 9 + [5.0]) / 14.0
        monkeypatch.setattr(bj, "CARD_PROBS", heavy)
        monkeypatch.setattr(bjt, "CARD_PROBS", heavy)
        bj._dealer_from.cache_clear()
        try:
            wrong = bjt.blackjack_table(sab=sab, natural=natural)
        finally:
            monkeypatch.undo()
            bj._dealer_from.cache_clear()
        assert _table_p_value(wrong, starts, steps)[0] < 1e-9


def _open_states(model) -> np.ndarray:
    return np.flatnonzero(~np.asarray(model.terminal))


@pytest.mark.parametrize(("sab", "natural"), RULES)
def test_blackjack_table_means_are_the_models(sab, natural):
    """The table's expected rewards are ``blackjack_mdp``'s (a stick's
    expected ``cmp``, a natural's bonus, a hit's bust), and its start the
    model's; a stick shows the player's own row, a bust the busted sum's row
    clipped to 22 with no usable ace, as Gymnasium's ``_get_obs`` does."""
    table = bjt.blackjack_table(sab=sab, natural=natural)
    model = bj.blackjack_mdp(sab=sab, natural=natural)
    out = table.outcomes
    open_states = _open_states(model)
    np.testing.assert_allclose(out.prob[open_states].sum(-1), 1.0, rtol=0, atol=1e-12)
    means = (out.prob * out.reward).sum(-1)
    model_means = np.einsum("sat,sat->sa", model.transitions, model.rewards)
    np.testing.assert_allclose(
        means[open_states], model_means[open_states], rtol=0, atol=1e-12
    )
    np.testing.assert_array_equal(table.initial, model.initial)
    assert (table.initial[np.asarray(model.terminal)] == 0).all()
    shown = table.observed
    for s in open_states:
        used = out.prob[s, bj.STICK] > 0
        assert out.done[s, bj.STICK][used].all()
        assert (shown[out.next_row[s, bj.STICK][used]] == shown[s]).all()
        showing = s // 2 % 10 + 1
        bust = out.done[s, bj.HIT]
        np.testing.assert_array_equal(out.reward[s, bj.HIT], np.where(bust, -1.0, 0.0))
        assert (out.next_row[s, bj.HIT][bust] == bj.row_of(22, showing, 0)).all()
        # A hit draws each card with its probability: 1/13, a ten 4/13.
        np.testing.assert_array_equal(out.prob[s, bj.HIT], bj.CARD_PROBS)
    # The hidden natural is shown as the soft 21 it looks like, only it.
    hidden = np.flatnonzero(shown != np.arange(bj.NUM_ROWS))
    if sab or natural:
        np.testing.assert_array_equal(
            hidden, [bj.row_of(bj.NATURAL_SUM, d, 1) for d in range(1, 11)]
        )
        np.testing.assert_array_equal(
            shown[hidden], [bj.row_of(21, d, 1) for d in range(1, 11)]
        )
    else:
        assert hidden.size == 0


@pytest.mark.parametrize(("sab", "natural"), RULES)
def test_blackjack_steps_sample_the_table_under_jit_and_vmap(sab, natural):
    """The adapter's sampled steps from every open (state, action), jitted
    and vmapped, against the table's probabilities (chi-square); the same
    keys stepped one at a time without jit give the same steps; a reset
    shows the soft 21 of a natural's state."""
    from scipy.stats import chi2

    task = qjax.envs.blackjack(sab=sab, natural=natural)
    table = bjt.blackjack_table(sab=sab, natural=natural)
    assert task.env_id == (
        "Blackjack-v1" if sab else f"Blackjack-v1[sab=False,natural={natural}]"
    )
    open_states = _open_states(table.model)
    samples = 400
    states = np.repeat(np.repeat(open_states, 2), samples)
    actions = np.tile(np.repeat([0, 1], samples), open_states.size)
    _, template = task.reset(jax.random.key(0))

    def step(key, s, a):
        return task.step(key, template.replace(row=s), a, 2)

    keys = jax.random.split(jax.random.key(7), states.size)
    obs, after, reward, term, trunc = jax.jit(jax.vmap(step))(
        keys, jnp.asarray(states, jnp.int32), jnp.asarray(actions, jnp.int32)
    )
    obs, reward, term = np.asarray(obs), np.asarray(reward), np.asarray(term)
    assert not np.asarray(trunc).any()
    np.testing.assert_array_equal(obs, table.observed[np.asarray(after.row)])
    statistic, dof = 0.0, 0
    for i in range(0, states.size, samples):
        s, a = int(states[i]), int(actions[i])
        counts: dict = {}
        for key in zip(
            obs[i : i + samples],
            reward[i : i + samples],
            term[i : i + samples],
            strict=True,
        ):
            key = (int(key[0]), float(key[1]), bool(key[2]))
            counts[key] = counts.get(key, 0) + 1
        stat, df = _pearson(counts, _table_outcomes(table, s, a))
        statistic, dof = statistic + stat, dof + df
    assert chi2.sf(statistic, dof) > 1e-4, (statistic, dof)
    eager = [
        step(keys[i], jnp.int32(states[i]), jnp.int32(actions[i]))
        for i in range(0, states.size, 997)
    ]
    for j, i in enumerate(range(0, states.size, 997)):
        assert int(eager[j][0]) == obs[i] and float(eager[j][2]) == reward[i]
        assert bool(eager[j][3]) == term[i]
    starts, start_states = jax.jit(jax.vmap(task.reset))(
        jax.random.split(jax.random.key(8), 20_000)
    )
    np.testing.assert_array_equal(
        np.asarray(starts), table.observed[np.asarray(start_states.row)]
    )
    stat, df = _pearson(
        _counts(np.asarray(start_states.row)),
        {int(s): p for s, p in enumerate(table.initial) if p > 0},
    )
    assert chi2.sf(stat, df) > 1e-4, (stat, df)


def test_blackjack_row_is_the_models_row():
    """The learner's row of a Gymnasium observation, ``blackjack_row``, is
    the table's (``row_of``), busted sums included."""
    obs = [(t, d, a) for t in range(4, 31) for d in range(1, 11) for a in (0, 1)]
    obs = [o for o in obs if not (o[2] and (o[0] < 12 or o[0] > 21))]
    rows = np.asarray(jax.vmap(_toy_text.blackjack_row)(jnp.asarray(obs)))
    np.testing.assert_array_equal(rows, [bj.row_of(*o) for o in obs])
    assert _toy_text.BLACKJACK_ROWS == bj.NUM_ROWS


def test_blackjack_rows_are_distinct():
    sums, dealers, aces = np.meshgrid(
        np.arange(4, 23), np.arange(1, 11), np.arange(2), indexing="ij"
    )
    obs = np.stack([sums.ravel(), dealers.ravel(), aces.ravel()], axis=1)
    rows = np.asarray(jax.vmap(_toy_text.blackjack_row)(jnp.asarray(obs)))
    assert sorted(rows.tolist()) == list(range(380))
    # Every bust sum shares the bust row.
    bust = np.asarray(_toy_text.blackjack_row(jnp.array([30, 5, 0])))
    assert bust == np.asarray(_toy_text.blackjack_row(jnp.array([22, 5, 0])))


@pytest.mark.parametrize("env_id", NEW_IDS)
def test_adapter_facts(env_id):
    rows, actions, limit = SHAPES[env_id]
    adapter = qjax.envs.env_adapter(env_id)
    assert adapter.features.n == rows
    assert adapter.num_actions == actions
    assert adapter.time_limit == limit
    config = qjax.Config(env_id=env_id)
    assert config.num_states == rows and config.num_actions == actions
    assert adapter.env_id in qjax.registered_envs()


@pytest.mark.parametrize("env_id", NEW_IDS)
def test_train_jit_vmap_and_study_agree(env_id):
    config = qjax.Config(env_id=env_id, max_episodes=12)
    result = assert_train_vmap_study_agree(config, jax.random.key(5), 2, (1,))
    assert np.all(np.asarray(result.num_episodes) == 12)
    assert np.isfinite(np.asarray(result.q_table)).all()


@pytest.mark.parametrize(
    "env_id", ("FrozenLake-v1", "FrozenLake8x8-v1", "CliffWalking-v1")
)
def test_grid_frames(env_id, tmp_path):
    config = qjax.Config(env_id=env_id, max_episodes=5)
    q_table = jnp.zeros((config.num_states, config.num_actions))
    trajectory = qjax.rollout(jax.random.key(0), q_table, config)
    obs = np.asarray(trajectory.obs[: int(trajectory.length) + 1])[:6]
    images = qjax.rendering.frames(obs, env=env_id, size=(240, 160))
    assert images.shape == (len(obs), 160, 240, 3)
    assert images.std() > 0
    path = qjax.save_animation(tmp_path / "episode.gif", obs, env=env_id)
    assert path.stat().st_size > 0

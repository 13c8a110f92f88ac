"""qjax's CartPole (gymnax physics + Gym time limits) against Gymnasium's."""

from __future__ import annotations

import functools

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from article_reference import make_env

import qjax

ENV_IDS = ("CartPole-v0", "CartPole-v1")
ALL_ENV_IDS = ENV_IDS + ("MountainCar-v0", "Acrobot-v1", "Pendulum-v1")
NUM_TRANSITIONS = 10_000
# A realistic range of CartPole states: every one is inside the termination
# thresholds (|x| <= 2.4, |theta| <= 12 degrees), so the step from it is a
# regular one in both implementations.
STATE_HIGH = np.array([2.4, 3.0, 0.2, 3.5])
ATOL = 1e-5


def _gym_unwrapped(env_id: str):
    env = make_env(env_id).unwrapped
    env.reset(seed=0)
    return env


def _gym_step(env, state: np.ndarray, action: int):
    """One Gymnasium step from ``state``; returns (next state, reward, terminated)."""
    env.state = np.asarray(state, np.float64).copy()
    # A fresh episode, so that a terminal step is the first one "beyond" nothing.
    env.steps_beyond_terminated = None
    _, reward, terminated, truncated, _ = env.step(int(action))
    assert truncated is False  # the unwrapped env never truncates
    return np.asarray(env.state, np.float64), float(reward), bool(terminated)


@functools.cache
def _qjax_step(env_id: str):
    """Jitted, vmapped qjax step: (states (n, 4), actions (n,)) -> obs, reward, done."""
    spec = qjax.envs.env_adapter(env_id)

    def step(key, state, action):
        _, env_state = spec.env.reset_env(key, spec.params)
        env_state = env_state.replace(
            x=state[0], x_dot=state[1], theta=state[2], theta_dot=state[3]
        )
        obs, _, reward, terminated, _ = spec.env.step_env(
            key, env_state, action, spec.params
        )
        return obs, reward, terminated

    batched = jax.vmap(step, in_axes=(None, 0, 0))
    return jax.jit(lambda states, actions: batched(jax.random.key(0), states, actions))


def _random_transitions(seed: int, n: int) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    # float32 states, so that both implementations start from the same numbers.
    states = rng.uniform(-STATE_HIGH, STATE_HIGH, size=(n, 4)).astype(np.float32)
    actions = rng.integers(0, 2, size=n).astype(np.int32)
    return states, actions


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_step_matches_gymnasium(env_id):
    states, actions = _random_transitions(seed=1, n=NUM_TRANSITIONS)
    obs, reward, terminated = jax.device_get(_qjax_step(env_id)(states, actions))

    env = _gym_unwrapped(env_id)
    gym = [_gym_step(env, s, a) for s, a in zip(states, actions, strict=True)]
    gym_next = np.stack([g[0] for g in gym])
    gym_reward = np.array([g[1] for g in gym])
    gym_terminated = np.array([g[2] for g in gym])

    assert obs.shape == (NUM_TRANSITIONS, 4)
    np.testing.assert_allclose(obs, gym_next, rtol=0, atol=ATOL)
    np.testing.assert_array_equal(terminated, gym_terminated)
    np.testing.assert_array_equal(reward, np.ones(NUM_TRANSITIONS))
    np.testing.assert_array_equal(gym_reward, np.ones(NUM_TRANSITIONS))
    # The sample must contain both kinds of step for the flags to mean anything.
    assert 0 < gym_terminated.sum() < NUM_TRANSITIONS


@pytest.mark.parametrize(
    ("state", "action", "expected_terminated"),
    [
        # Upright and at rest: pushing right moves nothing out of bounds.
        ((0.0, 0.0, 0.0, 0.0), 1, False),
        # The cart at x = 2.39 moving right at 1 m/s: x' = 2.41 > 2.4.
        ((2.39, 1.0, 0.0, 0.0), 1, True),
        # The pole at -0.2 rad falling at -1 rad/s: theta' = -0.22 < -0.2094.
        ((0.0, 0.0, -0.2, -1.0), 0, True),
    ],
)
def test_reward_is_one_on_every_step_including_the_terminal_one(
    state, action, expected_terminated
):
    states = np.array([state], np.float32)
    actions = np.array([action], np.int32)
    obs, reward, terminated = jax.device_get(_qjax_step("CartPole-v0")(states, actions))
    gym_next, gym_reward, gym_terminated = _gym_step(
        _gym_unwrapped("CartPole-v0"), states[0], action
    )

    assert bool(terminated[0]) is expected_terminated
    assert gym_terminated is expected_terminated
    assert float(reward[0]) == 1.0
    assert gym_reward == 1.0
    np.testing.assert_allclose(obs[0], gym_next, rtol=0, atol=ATOL)


def test_one_hand_computed_step():
    # From rest, pushing right with 10 N: temp = 10 / 1.1, theta_acc =
    # -temp / (0.5 * (4/3 - 0.1/1.1)), x_acc = temp - 0.05 * theta_acc / 1.1;
    # Euler with tau = 0.02 moves only the velocities.
    temp = 10.0 / 1.1
    theta_acc = -temp / (0.5 * (4.0 / 3.0 - 0.1 / 1.1))
    x_acc = temp - 0.05 * theta_acc / 1.1
    states = np.zeros((1, 4), np.float32)
    obs, _, _ = jax.device_get(_qjax_step("CartPole-v0")(states, np.ones(1, np.int32)))
    np.testing.assert_allclose(
        obs[0], [0.0, 0.02 * x_acc, 0.0, 0.02 * theta_acc], rtol=1e-6, atol=1e-7
    )
    assert obs[0, 1] == pytest.approx(0.1951219, abs=1e-6)
    assert obs[0, 3] == pytest.approx(-0.2926829, abs=1e-6)


@pytest.mark.parametrize(
    ("env_id", "max_steps", "threshold"),
    [("CartPole-v0", 200, 195.0), ("CartPole-v1", 500, 475.0)],
)
def test_time_limits_and_thresholds_match_gym(env_id, max_steps, threshold):
    spec = qjax.envs.env_adapter(env_id)
    gym_spec = make_env(env_id).spec

    assert spec.max_steps == max_steps == gym_spec.max_episode_steps
    assert spec.threshold == threshold == gym_spec.reward_threshold
    assert spec.window == 100
    assert spec.params.max_steps_in_episode == max_steps
    assert spec.num_actions == make_env(env_id).action_space.n == 2
    assert spec.obs_dim == make_env(env_id).observation_space.shape[0] == 4
    # CartPole-v0: the article's 250-step loop, cut at 200; v1 defaults to 500.
    assert qjax.Config(env_id=env_id).horizon == max_steps


def test_registered_envs():
    assert set(ALL_ENV_IDS) <= set(qjax.registered_envs())
    with pytest.raises(ValueError, match="CartPole-v9"):
        qjax.envs.env_adapter("CartPole-v9")


@functools.cache
def _rollouts(config: qjax.Config, num_keys: int):
    q_table = jnp.zeros(config.buckets + (config.num_actions,))
    keys = jax.random.split(jax.random.key(42), num_keys)
    run = jax.jit(jax.vmap(qjax.rollout, in_axes=(0, None, None)))
    return jax.device_get(run(keys, q_table, config))


def _check_against_gymnasium(trajectory, env_id: str, index: int):
    """Replays rollout ``index`` in Gymnasium; returns Gymnasium's termination flags."""
    obs = trajectory.obs[index]
    actions = trajectory.action[index]
    length = int(trajectory.length[index])
    env = _gym_unwrapped(env_id)
    env.state = obs[0].astype(np.float64)
    env.steps_beyond_terminated = None
    terminated = []
    for t in range(length):
        _, reward, term, _, _ = env.step(int(actions[t]))
        assert reward == 1.0
        np.testing.assert_allclose(obs[t + 1], env.state, rtol=0, atol=ATOL)
        terminated.append(term)
    return terminated


def test_rollout_ends_exactly_when_gymnasium_terminates():
    config = qjax.Config()
    num_keys = 8
    trajectory = _rollouts(config, num_keys)
    horizon = config.horizon

    assert trajectory.obs.shape == (num_keys, horizon + 1, 4)
    for i in range(num_keys):
        length = int(trajectory.length[i])
        # Ties in a zero Q-table go to action 0: the cart is pushed left until
        # the pole falls, long before any time limit.
        assert 5 <= length < 50
        np.testing.assert_array_equal(trajectory.action[i, :length], 0)
        np.testing.assert_allclose(np.abs(trajectory.obs[i, 0]), 0.025, atol=0.025)

        terminated = _check_against_gymnasium(trajectory, "CartPole-v0", i)
        assert terminated == [False] * (length - 1) + [True]

        np.testing.assert_array_equal(
            trajectory.done[i], np.arange(horizon) >= length - 1
        )
        np.testing.assert_array_equal(
            trajectory.reward[i], (np.arange(horizon) < length).astype(np.float32)
        )
        # After the end the last observation is repeated.
        np.testing.assert_array_equal(
            trajectory.obs[i, length:],
            np.broadcast_to(trajectory.obs[i, length], (horizon + 1 - length, 4)),
        )
    # Different keys start from different states.
    assert len({tuple(o) for o in trajectory.obs[:, 0]}) == num_keys


def test_rollout_stops_at_max_time_steps():
    config = qjax.Config(max_time_steps=5)
    trajectory = _rollouts(config, 4)

    assert config.horizon == 5
    np.testing.assert_array_equal(trajectory.length, 5)
    np.testing.assert_array_equal(trajectory.reward, np.ones((4, 5)))
    np.testing.assert_array_equal(trajectory.done, [[False] * 4 + [True]] * 4)
    for i in range(4):
        # Gymnasium agrees that the pole is still up: the cut is qjax's own.
        assert _check_against_gymnasium(trajectory, "CartPole-v0", i) == [False] * 5

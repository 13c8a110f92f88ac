"""MountainCar, Acrobot and Pendulum: qjax's tasks against Gymnasium's, and presets.

The transition checks follow ``tests/test_env.py``: from the same float32 state
and action, one step of qjax's environment (gymnax's dynamics behind
:class:`qjax.EnvSpec`) and one of Gymnasium's unwrapped environment must give
the same next state, reward and termination flag.
"""

from __future__ import annotations

import functools
import math

import gymnasium
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from agreement import assert_same

import qjax

ENV_IDS = ("MountainCar-v0", "Acrobot-v1", "Pendulum-v1")
NUM_TRANSITIONS = 10_000
ATOL = 1e-5
# Gym/Gymnasium's registrations: (max_episode_steps, reward_threshold).
GYM_LIMITS = {
    "MountainCar-v0": (200, -110.0),
    "Acrobot-v1": (500, -100.0),
    "Pendulum-v1": (200, None),
}
# The gymnax EnvState fields that hold Gymnasium's ``env.state``, in its order.
STATE_FIELDS = {
    "MountainCar-v0": ("position", "velocity"),
    "Acrobot-v1": ("joint_angle1", "joint_angle2", "velocity_1", "velocity_2"),
    "Pendulum-v1": ("theta", "theta_dot"),
}
# Random states are drawn uniformly from these boxes: the whole reachable state
# space (MountainCar's and Acrobot's bounds, Pendulum's speed limit), with
# Pendulum's unbounded angle over three turns, so that wrapping is exercised.
STATE_LOW = {
    "MountainCar-v0": (-1.2, -0.07),
    "Acrobot-v1": (-math.pi, -math.pi, -4 * math.pi, -9 * math.pi),
    "Pendulum-v1": (-3 * math.pi, -8.0),
}
STATE_HIGH = {env_id: tuple(-v for v in low) for env_id, low in STATE_LOW.items()}
STATE_HIGH["MountainCar-v0"] = (0.6, 0.07)
# Acrobot in float32. gymnax's Acrobot is Gymnasium's (the same "book"
# dynamics, one RK4 step of dt = 0.2, the same wrapping and clipping): run in
# float64 the two agree to 1e-13 (test_acrobot_in_float64_is_gymnasiums). In
# float32, as qjax runs it, rounding is amplified by the RK4 step at high joint
# velocities (the mass-matrix term m2 lc2^2 + I2 - d2^2 / d1 loses digits to
# cancellation). Measured against Gymnasium's float64 step over 60,000 uniform
# transitions: angles within 1.6e-5 rad; velocities 99.9% within 2.1e-4 rad/s
# but up to 4.6e-2 rad/s in the worst case (from a state at 12.3 and 27.8
# rad/s), where Gymnasium's own equations evaluated in float32 NumPy give
# qjax's value to 1e-6, not the float64 one. So: angles to 5e-5, velocities to
# 1e-3 for 99.9% of transitions and to 0.1 for all.
ACROBOT_ANGLE_ATOL = 5e-5
ACROBOT_VELOCITY_ATOL_999 = 1e-3
ACROBOT_VELOCITY_ATOL_MAX = 0.1

PRESETS = {
    "mountaincar-v0": "MountainCar-v0",
    "acrobot-v1": "Acrobot-v1",
    "pendulum-v1": "Pendulum-v1",
}
# The targets: the mean greedy return over 100 evaluation episodes.
TARGETS = {"mountaincar-v0": -130.0, "acrobot-v1": -150.0, "pendulum-v1": -400.0}


@functools.cache
def _gym_env(env_id: str):
    env = gymnasium.make(env_id)
    env.reset(seed=0)
    return env


def _random_transitions(env_id: str, seed: int, n: int, num_actions: int):
    rng = np.random.default_rng(seed)
    low, high = np.array(STATE_LOW[env_id]), np.array(STATE_HIGH[env_id])
    # float32 states, so that both implementations start from the same numbers.
    states = rng.uniform(low, high, size=(n, len(low))).astype(np.float32)
    if env_id == "MountainCar-v0":
        # Some states at the left wall moving left, where the car is stopped.
        wall = rng.random(n) < 0.05
        states[wall, 0] = np.float32(-1.2)
        states[wall, 1] = -np.abs(states[wall, 1])
    actions = rng.integers(0, num_actions, size=n).astype(np.int32)
    return states, actions


def _env_states(env_id: str, states: np.ndarray, time: int = 0):
    """A batch of gymnax EnvStates holding ``states`` (n, state_dim) at ``time``."""
    spec = qjax.envs.env_adapter(env_id)
    _, template = spec.env.reset_env(jax.random.key(0), spec.params)
    n = len(states)
    batch = jax.tree.map(lambda x: jnp.broadcast_to(jnp.asarray(x), (n,)), template)
    fields = {
        name: jnp.asarray(states[:, i]) for i, name in enumerate(STATE_FIELDS[env_id])
    }
    return batch.replace(**fields, time=jnp.full((n,), time, jnp.int32))


@functools.cache
def _qjax_step(env_id: str, num_actions: int):
    """Jitted, vmapped ``EnvSpec.step``: (env states, actions) -> its five outputs."""
    spec = qjax.envs.env_adapter(env_id)

    def step(env_state, action):
        return spec.step(jax.random.key(0), env_state, action, num_actions)

    return jax.jit(jax.vmap(step))


def _raw_state(env_id: str, env_state) -> np.ndarray:
    return np.stack(
        [np.asarray(getattr(env_state, f), np.float64) for f in STATE_FIELDS[env_id]],
        axis=-1,
    )


def _gym_action(env_id: str, action: int, num_actions: int):
    spec = qjax.envs.env_adapter(env_id)
    if spec.continuous_action is None:
        return int(action)
    torque = spec.env_action(jnp.int32(action), num_actions)
    return np.array([float(torque)], np.float32)


def _gym_steps(env_id: str, states: np.ndarray, actions: np.ndarray, num_actions: int):
    """Gymnasium's step from each state: (next states, obs, rewards, terminated)."""
    env = _gym_env(env_id).unwrapped
    next_states, observations, rewards, terminated = [], [], [], []
    for state, action in zip(states, actions, strict=True):
        env.state = np.asarray(state, np.float64).copy()
        obs, reward, term, trunc, _ = env.step(_gym_action(env_id, action, num_actions))
        assert trunc is False  # the unwrapped env never truncates
        next_states.append(np.asarray(env.state, np.float64).copy())
        observations.append(np.asarray(obs, np.float64))
        rewards.append(float(reward))
        terminated.append(bool(term))
    return (
        np.stack(next_states),
        np.stack(observations),
        np.array(rewards),
        np.array(terminated),
    )


def _check_acrobot_velocities(ours, gym64):
    """Acrobot's joint velocities: float32 rounding allowed (see the top)."""
    error = np.abs(ours[:, 2:] - gym64[:, 2:])
    assert np.quantile(error, 0.999) <= ACROBOT_VELOCITY_ATOL_999
    assert error.max() <= ACROBOT_VELOCITY_ATOL_MAX


def _wrapped(angle_difference: np.ndarray) -> np.ndarray:
    """An angle difference as the shortest turn, in [-pi, pi).

    Gymnasium's Acrobot keeps an angle of exactly pi, gymnax's maps it to -pi.
    """
    return (angle_difference + np.pi) % (2 * np.pi) - np.pi


# --- registrations ---------------------------------------------------------------


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_time_limits_and_thresholds_match_gymnasium(env_id):
    spec = qjax.envs.env_adapter(env_id)
    gym_env = _gym_env(env_id)
    max_steps, threshold = GYM_LIMITS[env_id]

    assert spec.max_steps == max_steps == gym_env.spec.max_episode_steps
    assert spec.threshold == threshold
    assert gym_env.spec.reward_threshold == threshold
    assert spec.window == 100
    assert spec.params.max_steps_in_episode == max_steps
    assert spec.env_id == env_id == gym_env.spec.id
    if spec.continuous_action is None:
        assert spec.num_actions == gym_env.action_space.n
    else:
        low, high = gym_env.action_space.low, gym_env.action_space.high
        assert spec.continuous_action == (float(low[0]), float(high[0])) == (-2, 2)
    features = spec.features
    assert spec.obs_dim == len(features.low) == len(features.high)
    assert len(features.names) == spec.obs_dim


def test_pendulum_torques_spread_over_the_action_space():
    spec = qjax.envs.env_adapter("Pendulum-v1")
    for num_actions in (2, 3, 5, 9):
        torques = jax.vmap(lambda a, n=num_actions: spec.env_action(a, n))(
            jnp.arange(num_actions)
        )
        np.testing.assert_allclose(
            torques, np.linspace(-2.0, 2.0, num_actions), rtol=0, atol=1e-6
        )
    # The discrete tasks pass the action through unchanged.
    for env_id in ("MountainCar-v0", "Acrobot-v1"):
        assert int(qjax.envs.env_adapter(env_id).env_action(jnp.int32(2), 3)) == 2


# --- transitions -------------------------------------------------------------------


def _num_actions_cases():
    return [
        ("MountainCar-v0", 3),
        ("Acrobot-v1", 3),
        ("Pendulum-v1", 5),
        ("Pendulum-v1", 9),
    ]


@pytest.mark.parametrize(("env_id", "num_actions"), _num_actions_cases())
def test_step_matches_gymnasium(env_id, num_actions):
    states, actions = _random_transitions(env_id, 1, NUM_TRANSITIONS, num_actions)
    features, next_env_state, reward, terminated, truncated = jax.device_get(
        _qjax_step(env_id, num_actions)(_env_states(env_id, states), actions)
    )
    gym_next, gym_obs, gym_reward, gym_terminated = _gym_steps(
        env_id, states, actions, num_actions
    )
    next_state = _raw_state(env_id, next_env_state)

    if env_id == "Acrobot-v1":
        angles = _wrapped(next_state[:, :2] - gym_next[:, :2])
        np.testing.assert_allclose(angles, 0.0, rtol=0, atol=ACROBOT_ANGLE_ATOL)
        _check_acrobot_velocities(next_state, gym_next)
        # Acrobot's goal test, on Gymnasium's next state: the free end above
        # the bar by one link length.
        height = -np.cos(gym_next[:, 0]) - np.cos(gym_next[:, 0] + gym_next[:, 1])
        decided = np.abs(height - 1.0) > 1e-3
    else:
        np.testing.assert_allclose(next_state, gym_next, rtol=0, atol=ATOL)
        decided = np.ones(NUM_TRANSITIONS, bool)
        if env_id == "MountainCar-v0":
            decided = np.abs(gym_next[:, 0] - 0.5) > 1e-6

    # Termination, reward and truncation.
    assert decided.mean() > 0.99
    np.testing.assert_array_equal(terminated[decided], gym_terminated[decided])
    np.testing.assert_allclose(reward, gym_reward, rtol=1e-6, atol=1e-5)
    assert not truncated.any()  # every state was at time 0
    assert np.all(np.asarray(next_env_state.time) == 1)
    if env_id == "Pendulum-v1":
        assert not gym_terminated.any()
        assert (gym_reward < 0).all()
    else:
        # The sample must hold both kinds of step for the flags to mean anything.
        assert 0 < gym_terminated.sum() < NUM_TRANSITIONS / 2
        expected = {"MountainCar-v0": -1.0, "Acrobot-v1": 0.0}[env_id]
        np.testing.assert_array_equal(
            gym_reward, np.where(gym_terminated, expected, -1.0)
        )

    # The features the learner sees, from Gymnasium's observation of the next state.
    if env_id == "MountainCar-v0":
        gym_features = gym_obs
    elif env_id == "Acrobot-v1":
        cos1, sin1, cos2, sin2, omega1, omega2 = gym_obs.T
        gym_features = np.stack(
            [np.arctan2(sin1, cos1), np.arctan2(sin2, cos2), omega1, omega2], 1
        )
    else:
        cos, sin, omega = gym_obs.T
        gym_features = np.stack([np.arctan2(sin, cos), omega], 1)
    assert features.dtype == np.float32
    assert features.shape == (NUM_TRANSITIONS, qjax.envs.env_adapter(env_id).obs_dim)
    if env_id == "Acrobot-v1":
        np.testing.assert_allclose(
            _wrapped(features[:, :2] - gym_features[:, :2]),
            0.0,
            atol=ACROBOT_ANGLE_ATOL,
        )
        _check_acrobot_velocities(features, gym_features)
    else:
        np.testing.assert_allclose(
            np.column_stack(
                [_wrapped(features[:, 0] - gym_features[:, 0]), features[:, 1:]]
            ),
            np.column_stack([np.zeros(NUM_TRANSITIONS), gym_features[:, 1:]]),
            rtol=0,
            atol=ATOL,
        )


def test_acrobot_in_float64_is_gymnasiums():
    """In float64, gymnax's Acrobot step is Gymnasium's to rounding (see above)."""
    env_id = "Acrobot-v1"
    spec = qjax.envs.env_adapter(env_id)
    states, actions = _random_transitions(env_id, 2, NUM_TRANSITIONS, 3)
    gym_next, _, gym_reward, gym_terminated = _gym_steps(env_id, states, actions, 3)
    with jax.enable_x64(True):
        env_states = _env_states(env_id, states.astype(np.float64))
        step = jax.vmap(spec.env.step_env, in_axes=(None, 0, 0, None))
        _, next_env_state, reward, terminated, _ = jax.device_get(
            step(jax.random.key(0), env_states, jnp.asarray(actions), spec.params)
        )
    next_state = _raw_state(env_id, next_env_state)
    assert next_env_state.velocity_1.dtype == np.float64
    np.testing.assert_allclose(
        _wrapped(next_state[:, :2] - gym_next[:, :2]), 0.0, rtol=0, atol=1e-10
    )
    np.testing.assert_allclose(next_state[:, 2:], gym_next[:, 2:], rtol=0, atol=1e-10)
    np.testing.assert_array_equal(terminated, gym_terminated)
    np.testing.assert_array_equal(reward, gym_reward)


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_time_limit_truncates(env_id):
    spec = qjax.envs.env_adapter(env_id)
    states, actions = _random_transitions(env_id, 3, 4, spec.num_actions)
    step = _qjax_step(env_id, spec.num_actions)
    last = step(_env_states(env_id, states, spec.max_steps - 1), actions)
    before = step(_env_states(env_id, states, spec.max_steps - 2), actions)
    assert np.asarray(last[4]).all()
    assert not np.asarray(before[4]).any()


def test_mountain_car_hand_computed_steps():
    # From the valley floor at rest (x = -pi/6, where cos 3x = 0) pushing right:
    # v' = 0.001, x' = x + v'.  At the left wall moving left: stopped there.
    # Past the goal moving right: terminated, still -1.
    states = np.array([[-math.pi / 6, 0.0], [-1.2, -0.05], [0.49, 0.02]], np.float32)
    actions = np.array([2, 0, 2], np.int32)
    features, _, reward, terminated, _ = jax.device_get(
        _qjax_step("MountainCar-v0", 3)(_env_states("MountainCar-v0", states), actions)
    )
    np.testing.assert_allclose(features[0], [-math.pi / 6 + 0.001, 0.001], atol=1e-6)
    np.testing.assert_array_equal(features[1], np.array([-1.2, 0.0], np.float32))
    np.testing.assert_array_equal(terminated, [False, False, True])
    np.testing.assert_array_equal(reward, [-1.0, -1.0, -1.0])


def test_pendulum_hand_computed_step():
    # Upright at rest with zero torque (the middle one of 5): reward 0, and
    # nothing moves; hanging at rest with +2: reward -(pi^2 + 0.004) and the
    # pendulum speeds up by 3 / (m l^2) * u * dt = 0.3.
    states = np.array([[0.0, 0.0], [math.pi, 0.0]], np.float32)
    features, _, reward, _, _ = jax.device_get(
        _qjax_step("Pendulum-v1", 5)(
            _env_states("Pendulum-v1", states), np.array([2, 4], np.int32)
        )
    )
    np.testing.assert_allclose(reward, [0.0, -(math.pi**2 + 0.004)], rtol=1e-6)
    np.testing.assert_allclose(features[0], [0.0, 0.0], atol=1e-7)
    # sin(pi) in float32 is -8.7e-8, so the gravity term is negligible here.
    np.testing.assert_allclose(features[1, 1], 0.3, atol=1e-5)
    np.testing.assert_allclose(
        _wrapped(features[1, 0] - (math.pi + 0.3 * 0.05)), 0.0, atol=1e-5
    )


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_reset_features_follow_gymnasiums_start_distribution(env_id):
    spec = qjax.envs.env_adapter(env_id)
    keys = jax.random.split(jax.random.key(0), 1000)
    features, env_state = jax.vmap(spec.reset)(keys)
    features = np.asarray(features)
    assert features.shape == (1000, spec.obs_dim)
    assert features.dtype == np.float32
    np.testing.assert_array_equal(np.asarray(env_state.time), 0)
    if env_id == "MountainCar-v0":  # position in [-0.6, -0.4], at rest
        assert (features[:, 0] >= -0.6).all() and (features[:, 0] <= -0.4).all()
        np.testing.assert_array_equal(features[:, 1], 0.0)
    elif env_id == "Acrobot-v1":  # all four in [-0.1, 0.1]
        assert (np.abs(features) <= 0.1).all()
        np.testing.assert_array_equal(features, _raw_state(env_id, env_state))
    else:  # angle in [-pi, pi], speed in [-1, 1]
        assert (np.abs(features[:, 0]) <= math.pi).all()
        assert (np.abs(features[:, 1]) <= 1.0).all()
    # The draws cover their ranges, and differ from key to key.
    assert (features.max(0) - features.min(0))[features.std(0) > 0].min() > 0.15


# --- presets -----------------------------------------------------------------------


@pytest.mark.parametrize("name", PRESETS)
def test_preset_is_registered_for_its_task(name):
    config = qjax.preset(name)
    spec = qjax.envs.env_adapter(PRESETS[name])
    assert name in qjax.preset_names()
    assert config.env_id == PRESETS[name]
    assert config.max_time_steps == spec.max_steps == config.horizon
    assert len(config.buckets) == spec.obs_dim


# The shape of the golden cases of these presets (tests/training/golden/cases.py:
# the first 150 episodes, 4 seeds), so that these programs are the golden
# tests' own and the shared compile cache holds them once; the keys differ.
SHORT_EPISODES = 150
SHORT_SEEDS = 4


@pytest.mark.parametrize("name", PRESETS)
def test_preset_trains_under_jit_vmap_and_study(name):
    config = qjax.preset(name).replace(max_episodes=SHORT_EPISODES)
    key = jax.random.key(0)
    keys = jax.random.split(key, SHORT_SEEDS)

    single = jax.jit(qjax.train)(keys[1], config)
    batched = jax.jit(jax.vmap(qjax.train, in_axes=(0, None)))(keys, config)
    studied = qjax.study(key, config, SHORT_SEEDS)

    # Bit for bit, Pendulum's sin and cos included: a single seed runs as two
    # lanes, as a batch does (qjax.training._lanes).
    assert_same(jax.tree.map(lambda x: x[1], batched), single, "train vs vmap")
    assert_same(studied, batched, "study vs vmap")
    spec = config.env
    assert single.q_table.shape == config.buckets + (config.num_actions,)
    episodes = int(single.num_episodes)
    # Acrobot's early stop may end a run sooner; the others run every episode.
    assert 1 <= episodes <= SHORT_EPISODES
    assert name == "acrobot-v1" or episodes == SHORT_EPISODES
    lengths = np.asarray(single.episode_length)
    assert int(single.num_steps) == lengths.sum()
    assert not lengths[episodes:].any()
    lengths = lengths[:episodes]
    assert ((lengths >= 1) & (lengths <= spec.max_steps)).all()
    returns = np.asarray(single.episode_return)[:episodes]
    if name == "pendulum-v1":
        np.testing.assert_array_equal(lengths, spec.max_steps)
        assert (returns < 0).all()
    else:  # -1 per step, the terminal step of Acrobot excepted
        assert (returns >= -lengths).all() and (returns <= 1 - lengths).all()
    # Some of the table was learned.
    assert np.count_nonzero(np.asarray(single.q_table)) > 0


def _pendulum_rewards(features: np.ndarray, torques: np.ndarray) -> np.ndarray:
    """Pendulum's reward from the features before each step and the torque."""
    return -(features[:, 0] ** 2 + 0.1 * features[:, 1] ** 2 + 0.001 * torques**2)


@pytest.mark.parametrize("name", PRESETS)
def test_rollout_and_evaluate(name):
    config = qjax.preset(name)
    spec = config.env
    rng = np.random.default_rng(0)
    shape = config.buckets + (config.num_actions,)
    q_table = jnp.asarray(rng.normal(size=shape), jnp.float32)
    keys = jax.random.split(jax.random.key(3), 4)
    trajectory = jax.device_get(
        jax.jit(jax.vmap(qjax.rollout, in_axes=(0, None, None)))(keys, q_table, config)
    )
    horizon = config.horizon
    assert trajectory.obs.shape == (4, horizon + 1, spec.obs_dim)
    assert trajectory.action.shape == trajectory.reward.shape == (4, horizon)
    returns = trajectory.reward.sum(axis=1)

    for i in range(4):
        length = int(trajectory.length[i])
        assert 1 <= length <= horizon
        np.testing.assert_array_equal(
            trajectory.done[i], np.arange(horizon) >= length - 1
        )
        np.testing.assert_array_equal(trajectory.reward[i, length:], 0.0)
        obs = trajectory.obs[i]
        # The greedy action of each row's bucket.
        index = jax.vmap(
            lambda o: qjax.training.state_index(
                qjax.training.discretize(o, config), config
            )
        )
        rows = np.asarray(index(obs[:length]))
        np.testing.assert_array_equal(
            trajectory.action[i, :length],
            np.asarray(q_table).reshape(-1, config.num_actions)[rows].argmax(axis=1),
        )
        if name == "pendulum-v1":
            assert length == horizon
            torques = np.asarray(
                jax.vmap(lambda a: spec.env_action(a, config.num_actions))(
                    trajectory.action[i]
                )
            )
            np.testing.assert_allclose(
                trajectory.reward[i], _pendulum_rewards(obs[:-1], torques), rtol=1e-5
            )
        elif name == "mountaincar-v0":
            np.testing.assert_array_equal(trajectory.reward[i, :length], -1.0)
        else:
            np.testing.assert_array_equal(trajectory.reward[i, : length - 1], -1.0)
            # A rollout that ends before the time limit reached the goal.
            if length < horizon:
                assert trajectory.reward[i, length - 1] == 0.0

    evaluate = jax.jit(qjax.evaluate, static_argnums=3)
    evaluated = np.asarray(evaluate(jax.random.key(3), q_table, config, 4))
    np.testing.assert_allclose(evaluated, returns, rtol=1e-6)


# --- the targets -------------------------------------------------------------

SLOW_SEEDS = 8


@pytest.mark.slow
@pytest.mark.parametrize("name", PRESETS)
def test_preset_reaches_its_target(name):
    """Each preset's greedy policy reaches its target on (nearly) every seed.

    The presets' comments record the full measurement on 32 seeds; this
    reduced check on 8 (with other keys) allows one seed to miss.
    """
    config = qjax.preset(name)
    result = qjax.study(jax.random.key(2024), config, SLOW_SEEDS, summary_only=True)
    evaluate = jax.jit(
        jax.vmap(qjax.evaluate, in_axes=(0, 0, None, None)), static_argnums=3
    )
    returns = evaluate(
        jax.random.split(jax.random.key(7), SLOW_SEEDS), result.q_table, config, 100
    )
    means = np.asarray(returns).mean(axis=1)
    reached = means >= TARGETS[name]
    assert reached.sum() >= SLOW_SEEDS - 1, (name, np.round(means, 1))

"""Classic control: CartPole, MountainCar (discrete and continuous), Acrobot, Pendulum.

gymnax's versions of Gym's tasks, with Gym's time limits and solve
thresholds. The features are the observation itself for CartPole and
MountainCar. For Acrobot they are the two joint angles and velocities, a
derived state (Gym observes each angle as its sine and cosine: six numbers
that tile poorly), and for Pendulum the angle, wrapped to [-pi, pi], and the
angular velocity. Pendulum's and MountainCarContinuous' actions are
continuous; qjax offers ``num_actions`` values evenly spaced over the range.

Each task's ``defaults`` are the settings that learn it (measured in the
README); CartPole-v0's are the article's, which are every field's default.
"""

from __future__ import annotations

import math

import jax
import jax.numpy as jnp
import numpy as np

from qjax.envs._adapter import Box, EnvAdapter
from qjax.envs._from_gymnax import from_gymnax


def cartpole(env_id: str, max_steps: int, threshold: float) -> EnvAdapter:
    import gymnax

    env, params = gymnax.make("CartPole-v1")
    params = params.replace(max_steps_in_episode=max_steps)
    # The article's bounds: Gym's (float32) observation space for position and
    # angle, and hand-picked ranges for the two unbounded velocities: +-0.5 for
    # the cart and +-50 degrees/s for the pole.
    x_high = float(np.float32(params.x_threshold * 2))
    theta_high = float(np.float32(params.theta_threshold_radians * 2))
    omega_high = math.radians(50)
    # CartPole-v0 is the article's task: every Config default is its setting.
    # CartPole-v1 keeps the article's learner with v1's 500-step episodes.
    defaults = {} if max_steps == 200 else {"max_time_steps": 500, "solved_time": 499}
    return from_gymnax(
        env_id,
        env,
        params,
        obs_low=(-x_high, -0.5, -theta_high, -omega_high),
        obs_high=(x_high, 0.5, theta_high, omega_high),
        feature_names=("cart position", "cart velocity", "pole angle", "pole velocity"),
        threshold=threshold,
        score="length",
        terminated="the pole fell or the cart left the track",
        defaults=defaults,
        drawing="cartpole",
        description=f"balance a pole on a cart ({max_steps} steps, solved at"
        f" {threshold:g})",
    )


# MountainCar-v0: a fine 80 x 80 grid (an even velocity count puts a bucket
# edge at v = 0), undiscounted, epsilon 0.1 -> 0 and alpha 0.5 -> 0.02 over
# 40,000 episodes (decay constant 4,000), no early stop; measured in
# notebooks/05_classic_control.ipynb and the README.
MOUNTAIN_CAR_DEFAULTS = dict(
    buckets=(80, 80),
    max_episodes=40_000,
    max_time_steps=200,
    streak_to_end=None,
    bootstrap="textbook",
    discount=1.0,
    max_explore_rate=0.1,
    min_explore_rate=0.0,
    min_learning_rate=0.02,
    decay_constant=4000.0,
)


def mountain_car() -> EnvAdapter:
    import gymnax

    env, params = gymnax.make("MountainCar-v0")
    return from_gymnax(
        "MountainCar-v0",
        env,
        params,
        # The observation space: position in [-1.2, 0.6], velocity in +-0.07.
        obs_low=(float(params.min_position), -float(params.max_speed)),
        obs_high=(float(params.max_position), float(params.max_speed)),
        feature_names=("position", "velocity"),
        threshold=-110.0,
        terminated="the car reached the flag",
        defaults=MOUNTAIN_CAR_DEFAULTS,
        drawing="mountain_car",
        description="drive an underpowered car up a hill (200 steps, solved at -110)",
    )


def mountain_car_continuous() -> EnvAdapter:
    import gymnax

    env, params = gymnax.make("MountainCarContinuous-v0")
    return from_gymnax(
        "MountainCarContinuous-v0",
        env,
        params,
        obs_low=(float(params.min_position), -float(params.max_speed)),
        obs_high=(float(params.max_position), float(params.max_speed)),
        feature_names=("position", "velocity"),
        num_actions=2,
        # Gym's registration: 999 steps, solved at 90.
        time_limit=999,
        threshold=90.0,
        terminated="the car reached the flag",
        # Two forces, -1 and +1: every step then costs 0.1 (the energy cost,
        # 0.1 force^2), so the all-zero table is optimistic and explores as
        # MountainCar-v0's does, until the flag (+100) is found; a zero force
        # would be a costless action that the zero table settles on. A 40 x 40
        # grid, discount 0.99, epsilon 0.1 -> 0, alpha 0.5 -> 0.02.
        defaults=dict(
            buckets=(40, 40),
            num_actions=2,
            max_episodes=1500,
            max_time_steps=999,
            streak_to_end=None,
            bootstrap="textbook",
            discount=0.99,
            max_explore_rate=0.1,
            min_explore_rate=0.0,
            min_learning_rate=0.02,
            decay_constant=300.0,
        ),
        drawing="mountain_car",
        description="MountainCar with a continuous force, spread over num_actions"
        " values (999 steps, solved at 90)",
    )


def _acrobot_features(obs, env_state) -> jax.Array:
    del obs
    return jnp.stack(
        [
            env_state.joint_angle1,
            env_state.joint_angle2,
            env_state.velocity_1,
            env_state.velocity_2,
        ]
    ).astype(jnp.float32)


def acrobot() -> EnvAdapter:
    import gymnax

    env, params = gymnax.make("Acrobot-v1")
    return from_gymnax(
        "Acrobot-v1",
        env,
        params,
        observe=_acrobot_features,
        # Derived state: both angles wrap to [-pi, pi]; velocities are clipped
        # to 4 pi and 9 pi (Gym's observation space).
        features=Box(
            (-math.pi, -math.pi, -4 * math.pi, -9 * math.pi),
            (math.pi, math.pi, 4 * math.pi, 9 * math.pi),
            ("angle 1", "angle 2", "angular velocity 1", "angular velocity 2"),
        ),
        threshold=-100.0,
        terminated="the tip swung above the line",
        # A coarse 3 x 3 x 6 x 6 grid, undiscounted, the article's rates with
        # decay constant 100, and an early stop once more than 50 consecutive
        # episodes return at least -150 (so a seed keeps the table that just
        # worked), else 3,000 episodes.
        defaults=dict(
            buckets=(3, 3, 6, 6),
            max_episodes=3000,
            max_time_steps=500,
            streak_return=-150.0,
            streak_to_end=50,
            bootstrap="textbook",
            discount=1.0,
            decay_constant=100.0,
        ),
        drawing="acrobot",
        description="swing a two-link arm's tip above a line (500 steps, solved at"
        " -100)",
    )


def _pendulum_features(obs, env_state) -> jax.Array:
    del obs
    theta = jnp.mod(env_state.theta + jnp.pi, 2 * jnp.pi) - jnp.pi
    return jnp.stack([theta, env_state.theta_dot]).astype(jnp.float32).reshape(2)


def pendulum() -> EnvAdapter:
    import gymnax

    env, params = gymnax.make("Pendulum-v1")
    return from_gymnax(
        "Pendulum-v1",
        env,
        params,
        observe=_pendulum_features,
        features=Box(
            (-math.pi, -float(params.max_speed)),
            (math.pi, float(params.max_speed)),
            ("angle", "angular velocity"),
        ),
        num_actions=5,
        continuous_action=(-float(params.max_torque), float(params.max_torque)),
        terminated="never (Pendulum only ends at its time limit)",
        # 21 x 21 buckets over (wrapped angle, angular velocity), 3 torques
        # (-2, 0, +2), discount 0.95, epsilon 0.1 -> 0 over 1,000 episodes
        # (decay constant 100), no early stop.
        defaults=dict(
            buckets=(21, 21),
            num_actions=3,
            max_episodes=1000,
            max_time_steps=200,
            streak_to_end=None,
            discount=0.95,
            max_explore_rate=0.1,
            min_explore_rate=0.0,
            decay_constant=100.0,
        ),
        drawing="pendulum",
        description="swing a pendulum up and hold it (200 steps, continuous torque)",
    )

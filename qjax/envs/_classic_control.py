"""Classic control: CartPole, MountainCar (discrete and continuous), Acrobot, Pendulum.

gymnax's versions of Gym's tasks, with Gym's time limits and solve
thresholds. The features are the observation itself for CartPole and
MountainCar. For Acrobot they are the two joint angles and velocities, a
derived state (Gym observes each angle as its sine and cosine: six numbers
that tile poorly), and for Pendulum the angle, wrapped to [-pi, pi], and the
angular velocity. Pendulum's and MountainCarContinuous' actions are
continuous; qjax offers ``num_actions`` values evenly spaced over the range.

The settings that learn each task (buckets, schedules, discount) are the
learner's, in one table: ``qjax/_defaults.py``.
"""

from __future__ import annotations

import math

import jax
import jax.numpy as jnp
import numpy as np

from qjax.envs._adapter import Box, EnvAdapter
from qjax.envs._from_gymnax import from_gymnax
from qjax.envs._gymnax import import_gymnax


def cartpole(env_id: str, max_steps: int, threshold: float) -> EnvAdapter:
    gymnax = import_gymnax()

    env, params = gymnax.make("CartPole-v1")
    params = params.replace(max_steps_in_episode=max_steps)
    # The article's bounds: Gym's (float32) observation space for position and
    # angle, and hand-picked ranges for the two unbounded velocities: +-0.5 for
    # the cart and +-50 degrees/s for the pole.
    x_high = float(np.float32(params.x_threshold * 2))
    theta_high = float(np.float32(params.theta_threshold_radians * 2))
    omega_high = math.radians(50)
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
        rounds_alike=True,
        drawing="cartpole",
        description=f"balance a pole on a cart ({max_steps} steps, solved at"
        f" {threshold:g})",
    )


def mountain_car() -> EnvAdapter:
    gymnax = import_gymnax()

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
        rounds_alike=True,
        drawing="mountain_car",
        description="drive an underpowered car up a hill (200 steps, solved at -110)",
    )


def mountain_car_continuous() -> EnvAdapter:
    gymnax = import_gymnax()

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
    gymnax = import_gymnax()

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
        rounds_alike=True,
        drawing="acrobot",
        description="swing a two-link arm's tip above a line (500 steps, solved at"
        " -100)",
    )


def _pendulum_features(obs, env_state) -> jax.Array:
    del obs
    theta = jnp.mod(env_state.theta + jnp.pi, 2 * jnp.pi) - jnp.pi
    return jnp.stack([theta, env_state.theta_dot]).astype(jnp.float32).reshape(2)


def pendulum() -> EnvAdapter:
    gymnax = import_gymnax()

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
        drawing="pendulum",
        description="swing a pendulum up and hold it (200 steps, continuous torque)",
    )

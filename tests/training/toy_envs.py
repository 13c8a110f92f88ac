"""Small gymnax environments written for the tests, as a user would write them."""

from __future__ import annotations

import jax
import jax.numpy as jnp
from flax import struct
from gymnax.environments import environment, spaces


@struct.dataclass
class CoinState(environment.EnvState):
    time: int


@struct.dataclass
class CoinParams(environment.EnvParams):
    max_steps_in_episode: int = 100


class CoinFlips(environment.Environment):
    """One state; every step pays a fair coin flip drawn from the step key."""

    @property
    def default_params(self) -> CoinParams:
        return CoinParams()

    def step_env(self, key, state, action, params):
        reward = jax.random.bernoulli(key).astype(jnp.float32)
        state = CoinState(time=state.time + 1)
        return jnp.int32(0), state, reward, jnp.bool_(False), {}

    def reset_env(self, key, params):
        return jnp.int32(0), CoinState(time=0)

    def observation_space(self, params):
        return spaces.Discrete(1)

    def action_space(self, params):
        return spaces.Discrete(2)


@struct.dataclass
class BiasState(environment.EnvState):
    position: jax.Array  # 0: A, 1: B, 2: the end
    legal_action_mask: jax.Array
    time: int


@struct.dataclass
class BiasParams(environment.EnvParams):
    max_steps_in_episode: int = 10


class MaximizationBias(environment.Environment):
    """Sutton & Barto's Example 6.7: from A, "right" (action 0) ends the episode
    with reward 0 and "left" (action 1) leads to B, where each of the ten
    actions ends it with a reward drawn from N(-0.1, 1). Only actions 0 and 1
    are legal in A (``legal_action_mask``)."""

    num_b_actions = 10

    @property
    def default_params(self) -> BiasParams:
        return BiasParams()

    def _mask(self, position):
        in_a = jnp.arange(self.num_b_actions) < 2
        return jnp.where(position == 0, in_a, jnp.ones_like(in_a))

    def step_env(self, key, state, action, params):
        in_a = state.position == 0
        position = jnp.where(in_a, jnp.where(action == 1, 1, 2), 2)
        reward = jnp.where(in_a, 0.0, -0.1 + jax.random.normal(key))
        new = BiasState(
            position=position,
            legal_action_mask=self._mask(position),
            time=state.time + 1,
        )
        return position, new, reward, position == 2, {}

    def reset_env(self, key, params):
        position = jnp.int32(0)
        return position, BiasState(
            position=position, legal_action_mask=self._mask(position), time=0
        )

    def observation_space(self, params):
        return spaces.Discrete(3)

    def action_space(self, params):
        return spaces.Discrete(self.num_b_actions)


@struct.dataclass
class ForbiddenState(environment.EnvState):
    legal_action_mask: jax.Array
    time: int


class Forbidden(environment.Environment):
    """Action 0 pays +100 but is never legal; action 1 pays -1. Ten steps."""

    @property
    def default_params(self) -> BiasParams:
        return BiasParams()

    def step_env(self, key, state, action, params):
        reward = jnp.where(action == 0, 100.0, -1.0)
        new = ForbiddenState(
            legal_action_mask=state.legal_action_mask, time=state.time + 1
        )
        return jnp.int32(0), new, reward, jnp.bool_(False), {}

    def reset_env(self, key, params):
        return jnp.int32(0), ForbiddenState(
            legal_action_mask=jnp.array([False, True]), time=0
        )

    def observation_space(self, params):
        return spaces.Discrete(1)

    def action_space(self, params):
        return spaces.Discrete(2)

"""A registered task walked at random before it is accepted.

``register_env`` builds the adapter (which checks the spaces), then steps the
task a few hundred random transitions from a fixed key, so that a task whose
states leave its declared space (a ``Discrete(5)`` that emits row 9) or whose
rewards are not finite is refused at registration, with the step and the
value, instead of training silently on rows of another state or on NaN.
The same walk measures how long the task's episodes are under random actions
(:func:`mean_episode_steps`), which sets how many episode starts the training
loop prepares per chunk (``EnvAdapter.episode_steps``).
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from qjax.envs._adapter import AdapterError, Box, Discrete, EnvAdapter

# Transitions of the walk (resetting whenever an episode ends).
PROBE_STEPS = 256


class Walk(NamedTuple):
    """What a random walk saw, one entry per step (the first is the reset)."""

    features: jax.Array
    rewards: jax.Array
    ends: jax.Array  # bool: the step ended an episode (False for the reset)


def random_walk(adapter: EnvAdapter, steps: int = PROBE_STEPS, seed: int = 0) -> Walk:
    """``steps`` random transitions of ``adapter``'s task from ``seed``.

    Actions are uniform over the legal ones (all, without a mask); an episode
    that ends (terminated or truncated) starts again from a reset.
    """

    def pick(key, env_state):
        if adapter.legal_actions is None:
            return jax.random.randint(key, (), 0, adapter.num_actions, jnp.int32)
        legal = adapter.legal_actions(env_state)
        logits = jnp.where(legal, 0.0, -jnp.inf)
        return jax.random.categorical(key, logits).astype(jnp.int32)

    def step(carry, key):
        env_state = carry
        act_key, step_key, reset_key = jax.random.split(key, 3)
        action = pick(act_key, env_state)
        features, env_state, reward, terminated, truncated = adapter.step(
            step_key, env_state, action, adapter.num_actions
        )
        fresh_features, fresh_state = adapter.reset(reset_key)
        done = terminated | truncated
        env_state = jax.tree.map(
            lambda new, old: jnp.where(done, new, old), fresh_state, env_state
        )
        return env_state, (features, reward, done)

    @jax.jit
    def walk(key):
        first_key, key = jax.random.split(key)
        features, env_state = adapter.reset(first_key)
        _, (seen, rewards, ends) = jax.lax.scan(
            step, env_state, jax.random.split(key, steps - 1)
        )
        seen = jnp.concatenate([jnp.asarray(features)[None], seen])
        return Walk(
            seen,
            jnp.concatenate([jnp.zeros((1,), rewards.dtype), rewards]),
            jnp.concatenate([jnp.zeros((1,), bool), ends]),
        )

    out = walk(jax.random.key(seed))
    return Walk(*(np.asarray(x) for x in out))


# A task whose random episodes are longer than this is long for the loop: 3
# episode starts cover a chunk (qjax.training._transition.reset_pool).
LONG_EPISODE_STEPS = 21.0


def mean_episode_steps(walk: Walk) -> float | None:
    """The mean length of the walk's episodes, or None if they are long.

    Steps over episodes ended (the last, unfinished one counts as ended), so
    a walk that never ends an episode reads as one episode of the whole walk.
    """
    steps = len(walk.ends) - 1
    mean = steps / max(int(np.sum(walk.ends)), 1)
    return None if mean > LONG_EPISODE_STEPS else max(1.0, mean)


def check_random_walk(adapter: EnvAdapter, steps: int = PROBE_STEPS) -> Walk:
    """Raises :class:`AdapterError` if a random walk leaves the declared space
    or pays a non-finite reward (the message names the step and the value);
    returns the walk otherwise."""
    walk = random_walk(adapter, steps)
    features = adapter.features
    if isinstance(features, Discrete):
        rows = walk.features.reshape(-1)
        bad = np.flatnonzero((rows < 0) | (rows >= features.n))
        if bad.size:
            i = int(bad[0])
            raise AdapterError(
                f"{adapter.env_id}: at step {i} of a random walk its state (a table"
                f" row) is {int(rows[i])}, outside its declared Discrete"
                f"({features.n}) (rows 0 to {features.n - 1})"
            )
    elif isinstance(features, Box):
        rows = walk.features.reshape(len(walk.features), -1)
        bad = np.flatnonzero(~np.all(np.isfinite(rows), axis=1))
        if bad.size:
            i = int(bad[0])
            raise AdapterError(
                f"{adapter.env_id}: at step {i} of a random walk its features are"
                f" {rows[i].tolist()}; a Box task's features must be finite"
            )
    bad = np.flatnonzero(~np.isfinite(walk.rewards))
    if bad.size:
        i = int(bad[0])
        raise AdapterError(
            f"{adapter.env_id}: at step {i} of a random walk its reward is"
            f" {float(walk.rewards[i])}; rewards must be finite"
        )
    return walk

"""A task walked at random before it is trained on.

Every path of a task into the loop walks it once: ``register_env`` and
``add_env`` before they store it, and ``Config(env=...)`` (and ``train``,
``evaluate``, ``study``, which take a config) for a task that has not been
walked yet, such as one ``from_gymnax`` built. The walk steps the task a few
hundred random transitions from a fixed key, so that a task whose states leave
its declared space (a ``Discrete(5)`` that emits row 9, a Box feature beyond
its declared bounds) or whose rewards are not finite is refused with the step
and the value, instead of training silently on rows of another state or on
NaN. :func:`walk_once` walks each adapter value once (it remembers the values
walked, by their step function), and never under a trace (``jax.jit``): a
config built inside one is walked at its first use outside. The built-in
tasks are not walked (the suite checks them), and a finite task
(``from_mdp``, ``from_gymnasium_toy_text``) is checked on its whole table
when built instead (:func:`check_outcomes`), which is exhaustive and costs no
compile. The same walk measures how long the task's episodes are under random
actions (:func:`mean_episode_steps`), which sets how many episode starts the
training loop prepares per chunk (``EnvAdapter.episode_steps``).
"""

from __future__ import annotations

import weakref
from typing import Any, NamedTuple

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


def check_random_walk(
    adapter: EnvAdapter, steps: int = PROBE_STEPS, seed: int = 0
) -> Walk:
    """Raises :class:`AdapterError` if a random walk leaves the declared space
    or pays a non-finite reward (the message names the step and the value);
    returns the walk otherwise."""
    walk = random_walk(adapter, steps, seed)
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
        _check_bounds(adapter, rows)
    bad = np.flatnonzero(~np.isfinite(walk.rewards))
    if bad.size:
        i = int(bad[0])
        raise AdapterError(
            f"{adapter.env_id}: at step {i} of a random walk its reward is"
            f" {float(walk.rewards[i])}; rewards must be finite"
        )
    return walk


def _check_bounds(adapter: EnvAdapter, rows: np.ndarray) -> None:
    """Refuses a Box feature outside the bounds the task declares
    (``EnvAdapter.observation_bounds``), compared in float32 as the features
    are."""
    if adapter.observation_bounds is None:
        return
    low, high = (np.asarray(b, np.float32) for b in adapter.observation_bounds)
    if low.shape != (rows.shape[1],) or high.shape != (rows.shape[1],):
        raise AdapterError(
            f"{adapter.env_id}: observation_bounds hold {low.size} and {high.size}"
            f" values for {rows.shape[1]} features"
        )
    outside = (rows < low) | (rows > high)
    if outside.any():
        step, feature = (int(v[0]) for v in np.nonzero(outside))
        names = adapter.features.names
        name = names[feature] if feature < len(names) else f"x{feature}"
        raise AdapterError(
            f"{adapter.env_id}: at step {step} of a random walk its feature"
            f" {feature} ({name}) is {float(rows[step, feature])}, outside its"
            f" declared bounds [{float(low[feature])}, {float(high[feature])}]"
        )


def check_outcomes(
    env_id: str, num_states: int, next_rows: list[Any], rewards: list[Any]
) -> None:
    """The walk's checks on a finite task's whole outcome table: every next
    state a row in ``[0, num_states)``, every reward finite.

    Raises:
      AdapterError: naming the first entry that is not.
    """
    for table in next_rows:
        table = np.asarray(table)
        bad = np.argwhere((table < 0) | (table >= num_states))
        if bad.size:
            at = tuple(int(v) for v in bad[0])
            raise AdapterError(
                f"{env_id}: {_outcome(at)} has next state {int(table[at])},"
                f" outside Discrete({num_states}) (rows 0 to {num_states - 1})"
            )
    for table in rewards:
        table = np.asarray(table, np.float64)
        with np.errstate(over="ignore"):
            single = table.astype(np.float32)  # as the loop holds rewards
        bad = np.argwhere(~np.isfinite(single))
        if bad.size:
            at = tuple(int(v) for v in bad[0])
            beyond = np.isfinite(table[at])
            raise AdapterError(
                f"{env_id}: {_outcome(at)} has reward {float(table[at])};"
                " rewards must be finite"
                + (" in float32 (at most about 3.4e38), as the loop holds them"
                   if beyond else "")
            )  # fmt: skip


def _outcome(at: tuple[int, ...]) -> str:
    """``(row, action, k)`` of an outcome table, in words."""
    return f"outcome {at[2]} of row {at[0]} under action {at[1]}"


# The tasks walked (or checked on their tables, or built in): each adapter
# value's step function, weakly (a task's entry goes with it), with what else
# the walk read of it, so that a copy with other features is walked anew.
_WALKED: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()
# The same for a step that cannot be referred to weakly, by the adapter's id
# (the value is held, so that an id is never reused while its entry lives).
_HELD: dict[int, EnvAdapter] = {}


def _facts(adapter: EnvAdapter) -> tuple:
    return (
        adapter.reset,
        adapter.features,
        adapter.num_actions,
        adapter.legal_actions,
        adapter.observation_bounds,
    )


def _same(a: tuple, b: tuple) -> bool:
    return all(
        x is y or (not callable(x) and x == y) for x, y in zip(a, b, strict=True)
    )


def is_walked(adapter: EnvAdapter) -> bool:
    """Whether ``adapter`` (as built, before any re-timing) passed the walk."""
    own = adapter if adapter.retimed_from is None else adapter.retimed_from
    if _HELD.get(id(own)) is own:
        return True
    try:
        seen = _WALKED.get(own.step, ())
    except TypeError:  # a step that weakref cannot refer to
        return False
    return any(_same(facts, _facts(own)) for facts in seen)


def mark_walked(adapter: EnvAdapter) -> None:
    """Records ``adapter`` as walked (a built-in task, a checked finite one)."""
    own = adapter if adapter.retimed_from is None else adapter.retimed_from
    try:
        _WALKED.setdefault(own.step, []).append(_facts(own))
    except TypeError:
        _HELD[id(own)] = own


def tracing() -> bool:
    """Whether a trace (``jax.jit``, ``jax.eval_shape``) is being built now,
    where a walk cannot run."""
    return isinstance(jnp.zeros((), jnp.int32), jax.core.Tracer)


def walk_once(adapter: EnvAdapter) -> bool:
    """Walks ``adapter`` (as built, before any re-timing) unless it was
    walked, or a trace is being built; returns whether it is walked now.

    Raises:
      AdapterError: if the walk leaves the declared space or pays a
        non-finite reward (:func:`check_random_walk`).
    """
    own = adapter if adapter.retimed_from is None else adapter.retimed_from
    if is_walked(own):
        return True
    if tracing():
        return False  # walked at its first use outside the trace
    check_random_walk(own)
    mark_walked(own)
    return True

"""Tabulating an environment's own step function into an :class:`~qjax.exact.MDP`.

A task's model is built by stepping its environment from every state with
every action, not by rewriting its rules: the step function is the
definition. :func:`tabulate` takes a *deterministic* step (for a slippery
task, the same environment with the slip turned off), checks that it is
deterministic by stepping twice with different keys, and mixes the moves by
``action_mix``, the probability that choosing action ``a`` executes action
``b`` (FrozenLake's slip, FourRooms' random action). That covers every
built-in model; a task whose randomness is not a mix of its actions needs a
model written for it.

The step itself runs as the environment does, in float32: a deterministic
step's next row is exact there, and its reward is what the environment pays
(FrozenLake's 0 or 1 and CliffWalking's -1 or -100 exactly; DeepSea's move
cost 0.01 / size as the nearest float32). The mix is computed in float64
NumPy, so a 1/3 slip stays 1/3 to the last bit.

Reference: Sutton & Barto (2018), section 3.1.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np
from jax.typing import ArrayLike

from qjax.envs._mdp import MDP, make_mdp


def tabulate(
    step: Callable[[jax.Array, Any, jax.Array], tuple[Any, Any, Any]],
    states: Any,
    rows: ArrayLike,
    *,
    num_states: int,
    num_actions: int,
    initial: ArrayLike,
    action_mix: ArrayLike | None = None,
    where: str = "tabulate",
) -> MDP:
    """The MDP of a deterministic step function, its actions mixed by ``action_mix``.

    Args:
      step: ``(key, state, action) -> (next_row, reward, terminated)`` for one
        environment state and an int32 action; deterministic (the key must
        not matter).
      states: a pytree of environment states with a leading axis of ``n``:
        one state for each row in ``rows``.
      rows: int ``(n,)``: the table row of each of ``states``; rows not listed
        cannot be stood in (walls, end states) and are marked terminal. A row
        that is reached but not listed must end the episode.
      num_states: the number of table rows ``S``.
      num_actions: ``A``.
      initial: ``(S,)`` start distribution.
      action_mix: ``(A, A)``: ``action_mix[a, b]`` is the probability that
        choosing ``a`` executes ``b`` (rows sum to 1); None for the identity.
      where: the caller's name, for error messages.

    Returns:
      The :class:`~qjax.exact.MDP`, float64.

    Raises:
      ValueError: if the step depends on its key, reaches a row out of range,
        ends the episode in a row on some transitions only, or reaches an
        unlisted row without ending the episode.

    Example:
      >>> import jax.numpy as jnp, qjax
      >>> def step(key, cell, action):  # left (0) or right (1); cell 2 ends it
      ...     next_cell = jnp.clip(cell + 2 * action - 1, 0, 2)
      ...     return next_cell, -1.0, next_cell == 2
      >>> model = qjax.envs.tabulate(
      ...     step, jnp.arange(2), [0, 1], num_states=3, num_actions=2,
      ...     initial=[1.0, 0.0, 0.0],
      ... )
      >>> model.transitions[1].tolist(), model.terminal.tolist()
      ([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0]], [False, False, True])
      >>> qjax.value_iteration(model, 1.0).v.tolist()
      [-2.0, -1.0, 0.0]
    """
    rows = np.asarray(rows, np.int64)
    actions = np.arange(num_actions, dtype=np.int32)

    def one(key, state, action):
        next_row, reward, done = step(key, state, action)
        return (
            jnp.asarray(next_row, jnp.int32).reshape(()),
            jnp.asarray(reward, jnp.float32).reshape(()),
            jnp.asarray(done, jnp.bool_).reshape(()),
        )

    by_action = jax.vmap(one, in_axes=(None, None, 0))
    by_state = jax.vmap(by_action, in_axes=(None, 0, None))

    # Two keys in one program: the same step, stepped twice. Everything runs
    # in the one compiled program (the keys too) and the outcomes are read as
    # NumPy: each operation run outside it would compile on its own.
    @jax.jit
    def both(states, actions):
        return jax.vmap(by_state, in_axes=(0, None, None))(
            jax.random.split(jax.random.key(0)), states, actions
        )

    outcomes = [np.asarray(x) for x in both(states, actions)]
    first = [x[0] for x in outcomes]
    second = [x[1] for x in outcomes]
    if not all(np.array_equal(a, b) for a, b in zip(first, second, strict=True)):
        raise ValueError(
            f"{where}: the step function depends on its key; tabulate needs a"
            " deterministic step (pass the randomness as action_mix)"
        )
    next_rows, rewards, done = first
    if next_rows.shape != (rows.size, num_actions):
        raise ValueError(
            f"{where}: {next_rows.shape[0]} outcomes for {rows.size} rows; give one"
            " state per row"
        )
    if np.any((next_rows < 0) | (next_rows >= num_states)):
        raise ValueError(f"{where}: a step reached a row outside [0, {num_states})")

    ends = np.zeros(num_states, bool)
    goes_on = np.zeros(num_states, bool)
    np.logical_or.at(ends, next_rows[done], True)
    np.logical_or.at(goes_on, next_rows[~done], True)
    both = np.flatnonzero(ends & goes_on)
    if both.size:
        raise ValueError(
            f"{where}: reaching row {int(both[0])} ends the episode on some steps"
            " only; the end of an episode must be a function of the row"
        )
    listed = np.zeros(num_states, bool)
    listed[rows] = True
    lost = np.flatnonzero(goes_on & ~listed)
    if lost.size:
        raise ValueError(
            f"{where}: row {int(lost[0])} is reached without ending the episode"
            " but has no state to step from; list it in rows"
        )
    terminal = ends | ~listed

    # The deterministic moves, then the chosen action's mix of them.
    moved = np.zeros((num_states, num_actions, num_states))
    moved[rows[:, None], np.arange(num_actions)[None, :], next_rows] = 1.0
    paid = np.zeros((num_states, num_actions))
    paid[rows] = rewards
    mix = (
        np.eye(num_actions)
        if action_mix is None
        else np.asarray(action_mix, np.float64)
    )
    if mix.shape != (num_actions, num_actions):
        raise ValueError(
            f"{where}: action_mix has shape {mix.shape}; expected"
            f" {(num_actions, num_actions)}"
        )
    transitions = np.einsum("ab,sbt->sat", mix, moved)
    earned = np.einsum("ab,sbt,sb->sat", mix, moved, paid)
    expected = np.divide(
        earned, transitions, out=np.zeros_like(earned), where=transitions > 0
    )
    return make_mdp(transitions, expected, terminal, initial, where=where)

"""The run-time checks of ``qjax.debug_checks()``, for one transition.

What ``jax.eval_shape`` cannot see at construction (``qjax.algorithms._checks``)
is checked here, on the values: the action ``act`` returned is in range and
legal, and an inactive transition leaves the algorithm's state unchanged. A
failure raises, from a host callback, a ``ValueError`` that names the
algorithm, the function and what was wrong; JAX reports it as the run's
error.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

_PREFIX = "debug_checks: "


def _same(new: jax.Array, old: jax.Array) -> jax.Array:
    """Bit for bit (NaN equals NaN)."""
    same = new == old
    if jnp.issubdtype(new.dtype, jnp.floating):
        same = same | (jnp.isnan(new) & jnp.isnan(old))
    return jnp.all(same)


def logical_state(table: Any, like: Any, state: Any) -> Any:
    """``state`` with each table as the flat array it stands for: the loop's
    cell-by-cell form holds a pending write that changes its bits whenever a
    write (of the same value, too) is made, while the table it stands for
    does not (``qjax.training._tables.QCells``). ``like`` is the state's
    shapes (``jax.eval_shape`` of the algorithm's ``init``)."""
    shape = (table.num_states, table.num_actions)
    return jax.tree.map(
        lambda x, b: table.pack(b) if tuple(x.shape) == shape else b, like, state
    )


def check_transition(
    name: str,
    num_actions: int,
    action: jax.Array,
    legal: jax.Array | None,
    active: jax.Array,
    old_state: Any,
    new_state: Any,
) -> None:
    """Adds the checks of one transition to the traced program (the states
    as :func:`logical_state` gives them)."""
    index = jnp.clip(action, 0, num_actions - 1)
    in_range = (action >= 0) & (action < num_actions)
    allowed = in_range if legal is None else in_range & legal[index]
    unchanged = jnp.bool_(True)
    for new, old in zip(
        jax.tree.leaves(new_state), jax.tree.leaves(old_state), strict=True
    ):
        unchanged = unchanged & _same(new, old)

    def report(action, allowed, in_range, active, unchanged):
        action, allowed, in_range = map(np.asarray, (action, allowed, in_range))
        active, unchanged = np.asarray(active), np.asarray(unchanged)
        bad = active & ~allowed
        if np.any(bad):
            a = int(np.ravel(action)[np.flatnonzero(np.ravel(bad))[0]])
            why = (
                f"is not in [0, {num_actions})"
                if not np.ravel(in_range)[np.flatnonzero(np.ravel(bad))[0]]
                else "is illegal in its state (Decision.legal is False there)"
            )
            raise ValueError(
                f"debug_checks: {name}.act returned action {a}, which {why}"
            )
        if np.any(~active & ~unchanged):
            raise ValueError(
                f"{_PREFIX}{name}.update changed the state on an inactive"
                " transition (Transition.active is False: a stopped or waiting"
                " seed, whose state must stay as it was; mask counts and"
                " writes with it, or use a zero step)"
            )

    jax.debug.callback(report, action, allowed, in_range, active, unchanged)


@contextlib.contextmanager
def reported_as_value_errors() -> Iterator[None]:
    """Turns a failed check, which JAX raises as a runtime error of the
    program around the callback's own traceback, into the check's one-line
    ``ValueError``."""
    try:
        yield
    except jax.errors.JaxRuntimeError as error:
        text = str(error)
        if _PREFIX not in text:
            raise
        line = text[text.index(_PREFIX) :].splitlines()[0]
        raise ValueError(line) from None

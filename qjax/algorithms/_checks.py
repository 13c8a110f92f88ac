"""Checking a user's algorithm against the protocol, before anything runs.

:func:`check_algorithm` traces the algorithm's functions once with
``jax.make_jaxpr`` (nothing is compiled or computed) on one seed's state and
abstract inputs shaped as the loop will hand them, and raises a
``ValueError`` naming the function and what was expected when

* ``init`` returns tables the wrong way round (``(num_actions,
  num_states)``) or no ``(num_states, num_actions)`` table at all;
* ``act`` returns anything but an int32 scalar;
* ``update`` returns another tree structure, shape or dtype than its state;
* ``greedy_table``, ``td_error`` or ``result_tables`` return other shapes;
* a function reads or writes a table other than through ``tables``
  (``state.q[s]``): the loop may carry a small table cell by cell, where
  such code breaks or silently reads the wrong cells, so the check hands
  every table in sealed;
* a function closes over a traced value (a factory called inside ``vmap``
  with the value to sweep): the value belongs in ``hyperparameters``.

``qjax.Config`` calls it for every algorithm that is not a built-in one (the
built-ins are checked by the test suite). What only a run can show, actions
out of range or illegal and inactive transitions that change the state, is
checked by ``qjax.debug_checks()`` (``qjax.training._debug``).
"""

from __future__ import annotations

from typing import Any

import jax
import jax.numpy as jnp

from qjax.algorithms._algorithm import (
    Algorithm,
    ArrayTables,
    Decision,
    Transition,
)


class DirectTableUse(TypeError):
    """A table of an algorithm's state used other than through ``tables``."""


class DirectTableAttribute(AttributeError):
    """An attribute of a table read directly (``table.shape``, ``table.at``);
    an AttributeError, so that ``getattr(state, "q", state)`` still works."""


_ADVICE = (
    "read a table with tables.row(table, s), write it with tables.set /"
    " tables.set_where / tables.set_each and change it whole with"
    " tables.map(fn, *tables): the loop may carry a small table cell by cell"
)


class _Sealed:
    """A table as the check hands it in: usable only through ``tables``."""

    __slots__ = ("array",)

    def __init__(self, array: Any):
        object.__setattr__(self, "array", array)

    def _refuse(self, *args: Any, **kwargs: Any) -> Any:
        raise DirectTableUse(f"a table was used directly; {_ADVICE}")

    __getitem__ = __array__ = __jax_array__ = __iter__ = __len__ = _refuse
    __add__ = __radd__ = __sub__ = __rsub__ = __mul__ = __rmul__ = _refuse
    __truediv__ = __rtruediv__ = __neg__ = __lt__ = __le__ = __gt__ = _refuse
    __ge__ = __matmul__ = __rmatmul__ = __pow__ = __bool__ = _refuse

    def __getattr__(self, name: str) -> Any:
        raise DirectTableAttribute(f"a table's .{name} was read directly; {_ADVICE}")


jax.tree_util.register_pytree_node(
    _Sealed, lambda t: ((t.array,), None), lambda _, children: _Sealed(children[0])
)


class _SealedTables:
    """:class:`~qjax.algorithms.ArrayTables` over sealed tables."""

    _plain = ArrayTables()

    def row(self, table, state):
        return self._plain.row(_open(table), state)

    def set(self, table, state, action, value):
        return _Sealed(self._plain.set(_open(table), state, action, value))

    def set_where(self, table, state, action, value, enabled):
        return _Sealed(
            self._plain.set_where(_open(table), state, action, value, enabled)
        )

    def set_each(self, table, state, action, value):
        return _Sealed(self._plain.set_each(_open(table), state, action, value))

    def map(self, fn, *tables):
        return _Sealed(fn(*(_open(t) for t in tables)))


def _open(table: Any) -> Any:
    if not isinstance(table, _Sealed):
        raise DirectTableUse(
            f"tables.row/set/map was given {type(table).__name__}, not a table of"
            " the state (a leaf of shape (num_states, num_actions))"
        )
    return table.array


def _shown(treedef: Any) -> str:
    """A tree structure, with the check's sealed tables shown as tables."""
    return str(treedef).replace("CustomNode(_Sealed[None], [*])", "table")


def check_algorithm(
    rule: Algorithm,
    num_states: int,
    num_actions: int,
    *,
    tilings: int = 1,
    legal: bool = False,
    where: str = "Config.algorithm",
) -> None:
    """Traces ``rule``'s functions once (``jax.make_jaxpr``: nothing is
    compiled or run) and checks what they return.

    Args:
      rule: the algorithm.
      num_states, num_actions: the table's shape.
      tilings: rows per state (tile coding: a state is int32 ``(tilings,)``).
      legal: whether the task hands a legal-action mask.
      where: how messages name the algorithm.

    Raises:
      ValueError: naming ``where``, the function and what was expected.
    """
    # Once per algorithm's functions and shapes: the values of its
    # hyperparameters change no shape.
    key = (rule.static_key(), num_states, num_actions, tilings, legal)
    if key in _CHECKED:
        return
    _check(rule, num_states, num_actions, tilings, legal, where)
    _CHECKED.add(key)


_CHECKED: set[tuple] = set()


def _check(
    rule: Algorithm, num_states: int, num_actions: int, tilings: int,
    legal: bool, where: str,
) -> None:  # fmt: skip
    hyperparameters = tuple(sorted(rule.hyperparameters))
    name = f"{where} ({rule.name})"
    shape = (num_states, num_actions)

    def fail(function: str, what: str) -> ValueError:
        return ValueError(f"{name}: {function} {what}")

    def traced(function: str, fn, *args):
        try:
            jaxpr, shape = jax.make_jaxpr(fn, return_shape=True)(*args)
        except (DirectTableUse, DirectTableAttribute) as error:
            raise fail(function, f"uses a table directly ({error})") from None
        except Exception as error:  # noqa: BLE001 - the user's code, reported
            raise fail(
                function, f"failed when traced: {type(error).__name__}: {error}"
            ) from None
        if any(isinstance(c, jax.core.Tracer) for c in jaxpr.consts):
            # A factory called under vmap or jit with a traced value: its
            # functions differ per value, so no one program can sweep them.
            raise fail(
                function,
                "closes over a traced value (a factory called inside jax.vmap"
                " or jax.jit with the value it is given); declare it in"
                " Algorithm.hyperparameters and read it from"
                " Decision/Transition.hyperparameters[name], then sweep it with"
                " with_hyperparameters and stack_configs",
            )
        return shape

    state = traced("init", lambda: rule.initial_state(num_states, num_actions))
    leaves = jax.tree.leaves(state)
    if any(getattr(x, "ndim", None) is None for x in leaves):
        raise fail("init", "must return a pytree of arrays")
    if not any(x.shape == shape for x in leaves):
        flipped = [x.shape for x in leaves if x.shape == shape[::-1]]
        detail = (
            f"; it returned {flipped[0]}: tables are (num_states, num_actions),"
            " one row per state"
            if flipped
            else ""
        )
        raise fail(
            "init",
            f"must return at least one table of shape {shape} (num_states,"
            f" num_actions){detail}",
        )
    flipped = [x.shape for x in leaves if x.shape == shape[::-1] != shape]
    if flipped:
        raise fail(
            "init",
            f"returned a leaf of shape {flipped[0]}: tables are {shape}"
            " (num_states, num_actions), one row per state",
        )
    sealed = jax.tree.map(lambda x: _Sealed(x) if x.shape == shape else x, state)
    f32 = jnp.float32
    params = {k: jax.ShapeDtypeStruct((), f32) for k in hyperparameters}
    row = jax.ShapeDtypeStruct((tilings,) if tilings > 1 else (), jnp.int32)
    mask = jax.ShapeDtypeStruct((num_actions,), jnp.bool_) if legal else None

    def act(state, s, legal_now, params):
        decision = Decision(
            s=s, epsilon=jnp.float32(0.1), legal=legal_now,
            bits=jnp.zeros((2,), jnp.uint32), tie_bits=jnp.uint32(0),
            tie_break="first", time_step=jnp.int32(0), hyperparameters=params,
        )  # fmt: skip
        return rule.act(_SealedTables(), state, decision)

    action = traced("act", act, sealed, row, mask, params)
    if (
        not isinstance(action, jax.ShapeDtypeStruct)
        or action.shape != ()
        or (action.dtype != jnp.int32)
    ):
        got = (
            f"shape {action.shape} {action.dtype}"
            if isinstance(action, jax.ShapeDtypeStruct)
            else type(action).__name__
        )
        raise fail(
            "act", f"must return an int32 scalar (the action); it returned {got}"
        )

    def transition(params, s_tm1, s_t, legal_t):
        return Transition(
            s_tm1=s_tm1, a_tm1=jnp.int32(0), r_t=f32(0.0), discount_t=f32(0.9),
            s_t=s_t, a_t=jnp.int32(0) if rule.needs_next_action else None,
            learning_rate=f32(0.1), epsilon_t=f32(0.1), legal_t=legal_t,
            active=jnp.bool_(True), terminated=jnp.bool_(False),
            done=jnp.bool_(False), tie_break="first", tie_bits=jnp.uint32(0),
            coin=jnp.uint32(0), last=jnp.bool_(False), hyperparameters=params,
        )  # fmt: skip

    def update(state, *inputs):
        return rule.update(_SealedTables(), state, transition(*inputs))

    inputs = (params, row, row, mask)
    new = traced("update", update, sealed, *inputs)
    before, after = jax.tree.structure(sealed), jax.tree.structure(new)
    if before != after:
        raise fail(
            "update",
            f"must return its state's tree structure; it returned {_shown(after)}"
            f" for {_shown(before)} (write tables through tables.set/map, which"
            " return them)",
        )
    for path, old, now in zip(
        jax.tree_util.tree_leaves_with_path(sealed),
        jax.tree.leaves(sealed),
        jax.tree.leaves(new),
        strict=True,
    ):
        if (old.shape, old.dtype) != (now.shape, now.dtype):
            raise fail(
                "update",
                f"changed state{jax.tree_util.keystr(path[0])} from"
                f" {old.shape} {old.dtype} to {now.shape} {now.dtype}; an"
                " update keeps every shape and dtype",
            )

    greedy = traced("greedy_table", lambda st: rule.greedy_table(st), state)
    if getattr(greedy, "shape", None) != shape:
        raise fail(
            "greedy_table",
            f"must return a {shape} table (num_states, num_actions); it returned"
            f" {getattr(greedy, 'shape', type(greedy).__name__)}",
        )
    if rule.td_error is not None:

        def td(state, *inputs):
            return rule.td_error(_SealedTables(), state, transition(*inputs))

        error = traced("td_error", td, sealed, *inputs)
        if getattr(error, "shape", None) != () or not jnp.issubdtype(
            error.dtype, jnp.floating
        ):
            raise fail("td_error", "must return a float scalar")
    if rule.result_tables is not None:
        tables = traced("result_tables", lambda st: rule.result_tables(st), state)
        if not isinstance(tables, tuple | list) or not all(
            getattr(t, "shape", None) == shape for t in tables
        ):
            raise fail("result_tables", f"must return a tuple of {shape} tables")

"""The algorithm protocol: a value that carries its own per-seed state.

An :class:`Algorithm` is a small NamedTuple of pure functions built by a
factory, in the spirit of optax's ``GradientTransformation``: ``init`` makes
one seed's state (a pytree: one Q-table, two for Double Q-learning, or tables
with visit counts, traces or a model), ``act`` chooses an action in a state,
``update`` learns from one transition and ``greedy_table`` gives the table a
greedy policy acts on. Everything is written for ONE seed and ONE transition;
the training loop ``vmap``-s it over seeds and composes it at trace time, so
the choice costs nothing at run time. A user's algorithm is a value like the
built-in ones: ``qjax.Config(algorithm=my_algorithm)``.

Tables go through a :class:`Tables` accessor that the loop hands in: every
``(num_states, num_actions)`` leaf of the state is a table, read with
``tables.row``, written with ``tables.set`` (or ``tables.set_each``) and
changed whole with ``tables.map`` (the loop may carry a small table cell by
cell, see ``qjax.training._tables``). :class:`ArrayTables`
is the same accessor over plain arrays, for calling an algorithm directly.

Hyperparameters live with the algorithm's value, as optax's live with its
transformation: ``Algorithm.hyperparameters`` maps a name to a float (a
pytree leaf), and the loop hands the same mapping to every call, as
``Decision.hyperparameters`` to ``act``, ``Transition.hyperparameters`` to
``update`` and ``td_error``, and as the keyword ``hyperparameters`` to an
``init`` that declares it (an optimistic initial value). The functions are
built once and read their hyperparameters from these inputs, never from a
closure, so one program serves every value: ``jax.vmap`` over a stacked
config (``qjax.stack_configs``), ``qjax.study`` and ``qjax.sweep`` sweep
``sarsa_lambda(trace_decay=0.8)`` against ``sarsa_lambda(trace_decay=0.9)``
as they sweep the discount, and :meth:`Algorithm.with_hyperparameters` gives
a user's algorithm other values. This reads as the book writes the rules
(``lambda`` and ``kappa`` are inputs of one update) and keeps the static
structure (n, the kind of trace, planning steps) in the factory's arguments,
where a change means another program. An explicit mapping handed to the
functions was chosen over an ``inject_hyperparams``-like wrapper: a wrapper
would have to rebuild the functions inside every trace, and would hide which
inputs an update reads.

With tile coding (``Config.tilings > 1``; Sutton & Barto, 2nd ed., sections
9.5.4 and 10.1) a state is int32 ``(tilings,)`` rows, one per tiling, and
the accessor makes the table a linear function of binary features: ``row``
sums the active rows, ``set`` moves each active weight by ``1 / tilings`` of
the change. So an update written for a table, ``Q[s, a] += alpha * delta``,
is the book's linear semi-gradient update ``w_i += (alpha / tilings) *
delta`` with no change to the algorithm.

>>> import jax, qjax
>>> from qjax.algorithms import ArrayTables, Transition, q_learning
>>> rule = q_learning()
>>> q = rule.init(3, 2)
>>> x = Transition.of(s_tm1=0, a_tm1=1, r_t=1.0, discount_t=0.9, s_t=2,
...                   learning_rate=0.5)
>>> float(rule.update(ArrayTables(), q, x)[0, 1])
0.5
"""

from __future__ import annotations

import functools
import inspect
from collections.abc import Callable, Mapping
from typing import Any, NamedTuple, Protocol

import jax
import jax.numpy as jnp
import numpy as np
from jax.typing import ArrayLike

from qjax._checks import is_int
from qjax._memory import INT32_MAX
from qjax._select import linear_row, linear_set, linear_set_each, take
from qjax.algorithms._policy import epsilon_greedy_from_bits


class Tables(Protocol):
    """How an algorithm reads and writes the ``(num_states, num_actions)``
    tables of its state (the loop's accessor, or :class:`ArrayTables`).

    ``state`` is an int32 row, or int32 ``(k,)`` rows of a tile-coded state
    (one per tiling, distinct); then ``table[state]`` below means the linear
    value ``sum_i table[state[i]]``.

    A ``typing.Protocol``: an algorithm only calls these methods, so the loop
    may hand in its own layout of the tables (cell by cell, see
    ``qjax.training._tables``) and a user calls the algorithm with
    :class:`ArrayTables`.

    Example:
      >>> import jax.numpy as jnp
      >>> from qjax.algorithms import ArrayTables
      >>> tables = ArrayTables()  # a Tables over plain arrays
      >>> q = jnp.arange(6.0).reshape(3, 2)
      >>> tables.row(q, jnp.int32(1)).tolist()
      [2.0, 3.0]
    """

    def row(self, table: Any, state: jax.Array) -> jax.Array:
        """``table[state]``, shape ``(num_actions,)``."""
        ...

    def set(self, table: Any, state: jax.Array, action: jax.Array, value) -> Any:
        """``table.at[state, action].set(value)``; tile coded, each of the
        ``k`` active cells moves by ``(value - row(table, state)[action]) / k``
        (Sutton & Barto, section 10.1: step size ``alpha / k`` per weight)."""
        ...

    def set_each(self, table: Any, state: jax.Array, action: jax.Array, value) -> Any:
        """Each active cell of ``(state, action)`` set to ``value / k``: a
        replacing trace's ``z_i = 1`` per active feature (Sutton & Barto,
        section 12.7) in the units of :meth:`set`. For one row (``k = 1``),
        :meth:`set`."""
        ...

    def set_where(
        self, table: Any, state: jax.Array, action: jax.Array, value, enabled
    ) -> Any:
        """:meth:`set` where ``enabled``, the table unchanged elsewhere."""
        ...

    def map(self, fn: Callable[..., jax.Array], *tables: Any) -> Any:
        """``fn(*tables)`` over whole tables of the same shape, cell by cell
        (``fn`` elementwise: a trace's decay, ``Q + alpha * delta * e``)."""
        ...


class ArrayTables:
    """:class:`Tables` over plain ``(num_states, num_actions)`` arrays.

    A state of ``(k,)`` rows reads and writes them tile coded (the linear sum
    of the rows; a write moves each of the ``k`` cells by ``1 / k`` of the
    change). It holds nothing: use it to call an algorithm's ``act``,
    ``update`` or ``td_error`` directly.

    Example:
      >>> import jax.numpy as jnp
      >>> from qjax.algorithms import ArrayTables
      >>> tables, q = ArrayTables(), jnp.arange(6.0).reshape(3, 2)
      >>> tables.set(q, 1, 0, 9.0)[1].tolist()
      [9.0, 3.0]
      >>> tables.row(q, jnp.array([0, 2])).tolist()  # tile coded: rows 0 + 2
      [4.0, 6.0]
    """

    def row(self, table: jax.Array, state: jax.Array) -> jax.Array:
        if jnp.ndim(state) == 1:
            return linear_row(table, state)
        return table[state]

    def set(self, table: jax.Array, state, action, value) -> jax.Array:
        if jnp.ndim(state) == 1:
            return linear_set(table, state, action, value)
        return table.at[state, action].set(value)

    def set_where(self, table: jax.Array, state, action, value, enabled):
        if jnp.ndim(state) == 1:
            return linear_set(table, state, action, value, enabled)
        return table.at[state, action].set(
            jnp.where(enabled, value, table[state, action])
        )

    def set_each(self, table: jax.Array, state, action, value) -> jax.Array:
        if jnp.ndim(state) == 1:
            return linear_set_each(table, state, action, value)
        return self.set(table, state, action, value)

    def map(self, fn: Callable[..., jax.Array], *tables: jax.Array) -> jax.Array:
        return fn(*tables)


class Decision(NamedTuple):
    """What the loop hands ``act`` for one state of one seed.

    Attributes:
      s: int32, the table row of the state (tile coded: int32 ``(tilings,)``).
      epsilon: float32, the episode's exploration rate.
      legal: bool ``(num_actions,)`` of the legal actions, or None (all).
      bits: uint32 ``(2,)``, random words for this choice (the first decides
        exploration, the second draws the random action).
      tie_bits: uint32, a random word for a random tie-break.
      tie_break: ``"first"`` or ``"random"`` (static).
      time_step: int32, steps taken so far in the episode.
      hyperparameters: the algorithm's ``Algorithm.hyperparameters``, name ->
        float32 (traced, so that one program serves every value).

    Example:
      >>> import jax.numpy as jnp
      >>> from qjax.algorithms import ArrayTables, Decision, q_learning
      >>> d = Decision(s=jnp.int32(2), epsilon=jnp.float32(0.0), legal=None,
      ...              bits=jnp.zeros(2, jnp.uint32), tie_bits=jnp.uint32(0),
      ...              tie_break="first", time_step=jnp.int32(0))
      >>> q = jnp.array([[0.0, 0.0], [0.0, 0.0], [0.0, 1.0]])
      >>> int(q_learning().act(ArrayTables(), q, d))
      1
    """

    s: jax.Array
    epsilon: jax.Array
    legal: jax.Array | None
    bits: jax.Array
    tie_bits: jax.Array
    tie_break: str
    time_step: jax.Array
    hyperparameters: Mapping[str, jax.Array] = {}


class Transition(NamedTuple):
    """One transition of one seed, as the loop hands it to ``update``.

    Names follow rlax (``_tm1``: the state the action was taken in, ``_t``:
    the next one).

    Attributes:
      s_tm1: int32, table row of the state the action was taken in (tile
        coded: int32 ``(tilings,)`` rows, as ``s_t``).
      a_tm1: int32, the action taken.
      r_t: float32, the reward.
      discount_t: float32, the discount on the next state's value (0 after a
        termination under the textbook rule).
      s_t: int32, table row of the next state.
      a_t: int32, the next action for algorithms with ``needs_next_action``
        (Sarsa); None otherwise.
      learning_rate: float32, the episode's step size; 0 where ``active`` is
        False.
      epsilon_t: float32, the exploration rate the policy uses at ``s_t``.
      legal_t: bool ``(num_actions,)`` of the next state's legal actions, or
        None.
      active: bool: False for a seed that has stopped or waits for the next
        chunk. The loop still calls ``update`` for it; an algorithm must then
        return its state unchanged (a zero step does that for a TD update;
        counts must be masked).
      terminated: bool, the step reached a terminal state (not the time
        limit): it ended the episode, or, for a task that restarts itself
        (``EnvAdapter.restarts``), the value target only.
      done: bool, the episode ended (terminated or truncated; for a task
        that restarts itself, truncated).
      tie_break: ``"first"`` or ``"random"`` (static).
      tie_bits: uint32, a random word for a random tie-break.
      coin: uint32, a random word of this transition (Double Q's table).
      last: bool, what the value targets follow is over after this
        transition: the episode (``done``, or the loop's ``max_time_steps``
        ran out), or a termination of a task that restarts itself; always
        False where ``active`` is False (traces and n-step buffers are
        cleared or flushed on it).
      hyperparameters: the algorithm's ``Algorithm.hyperparameters``, name ->
        float32: lambda of eligibility traces (``"trace_decay"``), kappa of
        Dyna-Q+'s bonus (``"exploration_bonus"``), a user's own.

    Example:
      >>> from qjax.algorithms import Transition
      >>> x = Transition.of(s_tm1=0, a_tm1=1, r_t=1.0, discount_t=0.9, s_t=2)
      >>> float(x.learning_rate), bool(x.active), x.a_t, bool(x.last)
      (1.0, True, None, False)
    """

    s_tm1: jax.Array
    a_tm1: jax.Array
    r_t: jax.Array
    discount_t: jax.Array
    s_t: jax.Array
    a_t: jax.Array | None
    learning_rate: jax.Array
    epsilon_t: jax.Array
    legal_t: jax.Array | None
    active: jax.Array
    terminated: jax.Array
    done: jax.Array
    tie_break: str
    tie_bits: jax.Array
    coin: jax.Array
    last: jax.Array
    hyperparameters: Mapping[str, jax.Array] = {}

    @classmethod
    def of(cls, **fields: Any) -> Transition:
        """A transition from the given fields; the rest take neutral values
        (active, no next action, no mask, exploration 0, ties to the first,
        ``last`` as ``done``, no hyperparameters).

        Args:
          **fields: any of the fields, as Python or array values; each is
            converted to its field's dtype (int32, bool, uint32 or float32).

        Returns:
          The :class:`Transition`.
        """
        defaults = dict(
            a_t=None,
            learning_rate=1.0,
            epsilon_t=0.0,
            legal_t=None,
            active=True,
            terminated=False,
            done=False,
            tie_break="first",
            tie_bits=0,
            coin=0,
            hyperparameters={},
        )
        defaults.update(fields)
        defaults.setdefault("last", defaults["done"])
        values = {}
        for name, value in defaults.items():
            if name == "tie_break" or value is None:
                values[name] = value
            elif name == "hyperparameters":
                values[name] = as_hyperparameters(value)
            elif name in ("s_tm1", "a_tm1", "s_t", "a_t"):
                values[name] = jnp.asarray(value, jnp.int32)
            elif name in ("active", "terminated", "done", "last"):
                values[name] = jnp.asarray(value, jnp.bool_)
            elif name in ("tie_bits", "coin"):
                values[name] = jnp.asarray(value, jnp.uint32)
            elif name == "legal_t":
                values[name] = jnp.asarray(value, jnp.bool_)
            else:
                values[name] = jnp.asarray(value, jnp.float32)
        return cls(**values)


class Algorithm(NamedTuple):
    """A tabular control algorithm, as the training loop composes it.

    A pytree: its :attr:`hyperparameters` are the leaves (``jax.vmap`` and
    ``qjax.stack_configs`` batch them), everything else is static structure.

    Attributes:
      name: a short name, for messages and run files.
      init: ``(num_states, num_actions) -> state``: one seed's initial state,
        a pytree of arrays; its ``(num_states, num_actions)`` leaves are
        tables. An ``init`` with a parameter named ``hyperparameters`` also
        gets :attr:`hyperparameters` (an optimistic initial value).
      act: ``(tables, state, Decision) -> action``: int32 scalar.
      update: ``(tables, state, Transition) -> state``, of the same structure,
        shapes and dtypes.
      greedy_table: ``state -> (num_states, num_actions)``: the values a
        greedy policy acts on (``TrainResult.q_table``).
      needs_next_action: the next action is chosen before the update and then
        taken (Sarsa): the loop passes it as ``Transition.a_t``.
      result_tables: ``state -> tuple of tables`` reported as
        ``TrainResult.q_tables`` (Double Q-learning's two), or None.
        ``TrainResult.algorithm_state`` holds the whole state in any case.
      hyperparameters: name -> float, the algorithm's own settings beyond the
        config's rates and discount (``{"trace_decay": 0.9}`` for
        Sarsa(lambda)); leaves that ``vmap`` sweeps. The loop hands them to
        ``act`` and ``update`` as ``Decision.hyperparameters`` and
        ``Transition.hyperparameters``.
      tiles: whether it learns on a tile-coded state (``Config.tilings >
        1``: int32 ``(k,)`` rows, read and written only through ``tables``).
        An algorithm that keeps states of its own (n-step Sarsa's buffer,
        Dyna's model) sets False, and the config refuses the pair.
      td_error: ``(tables, state, Transition) -> float32``: the TD error the
        update of that transition uses, computed from the state before it
        (``Config.record_td_error`` records its per-episode mean); None if
        the algorithm has none to report.
      check_hyperparameters: ``hyperparameters -> None``, raising
        ``ValueError`` for values out of range (lambda outside [0, 1]); the
        config calls it on concrete values. None: any finite float.
      max_episode_steps: the most steps of one episode its state can hold
        (the episode buffer, ``qjax.algorithms._episode``, of a Monte Carlo
        method or REINFORCE with baseline),
        or None for no bound; the config refuses a longer
        ``Config.horizon``.
      state_values: ``state -> float32 (num_states,)``: the state values a
        prediction method has learned (``V``), one per table row, which
        ``Config.true_values`` scores (the per-episode RMS error,
        ``TrainResult.value_error``); None for an algorithm without them.
        It reads the state as ``init`` made it (the loop hands it the
        tables flat).

    Example:
      A one-table rule written by hand (the built-in factories return the
      same kind of value); ``qjax.Config(algorithm=rule)`` takes it, after
      tracing its functions once against this protocol:

      >>> import qjax
      >>> from qjax.algorithms import (Algorithm, ArrayTables, Transition,
      ...     bootstrapped_td, epsilon_greedy_act, table_row, td_step, zeros_table)
      >>> def update(tables, q, x):  # a one-step update toward r alone
      ...     q_tm1 = tables.row(q, x.s_tm1)
      ...     td = bootstrapped_td(q_tm1, x.a_tm1, x.r_t, x.discount_t, 0.0)
      ...     return td_step(tables, q, x, q_tm1, td)
      >>> rule = Algorithm(name="reward_only", init=zeros_table,
      ...                  act=epsilon_greedy_act(table_row), update=update,
      ...                  greedy_table=lambda q: q)
      >>> x = Transition.of(s_tm1=0, a_tm1=1, r_t=2.0, discount_t=0.9, s_t=1,
      ...                   learning_rate=0.5)
      >>> rule.update(ArrayTables(), rule.init(3, 2), x)[0].tolist()
      [0.0, 1.0]
    """

    name: str
    init: Callable[..., Any]
    act: Callable[[Any, Any, Decision], jax.Array]
    update: Callable[[Any, Any, Transition], Any]
    greedy_table: Callable[[Any], jax.Array]
    needs_next_action: bool = False
    result_tables: Callable[[Any], tuple] | None = None
    hyperparameters: Mapping[str, Any] = {}
    tiles: bool = True
    td_error: Callable[[Any, Any, Transition], jax.Array] | None = None
    check_hyperparameters: Callable[[Mapping[str, Any]], None] | None = None
    max_episode_steps: int | None = None
    state_values: Callable[[Any], jax.Array] | None = None

    def with_hyperparameters(self, **values: Any) -> Algorithm:
        """The same algorithm (the same functions, so the same program) with
        other hyperparameter values.

        >>> import qjax
        >>> rule = qjax.algorithms.sarsa_lambda().with_hyperparameters(trace_decay=0.5)
        >>> float(rule.hyperparameters["trace_decay"])
        0.5

        Raises:
          ValueError: for a name the algorithm does not declare, or a value
            its ``check_hyperparameters`` refuses.
        """
        unknown = sorted(set(values) - set(self.hyperparameters))
        if unknown:
            declared = ", ".join(self.hyperparameters) or "none"
            raise ValueError(
                f"{self.name}.with_hyperparameters: {', '.join(unknown)} is not a"
                f" hyperparameter of {self.name}; it declares: {declared}"
            )
        new = self._replace(hyperparameters={**self.hyperparameters, **values})
        validate_hyperparameters(new, f"{self.name}.with_hyperparameters")
        return new

    def initial_state(self, num_states: int, num_actions: int) -> Any:
        """``init(num_states, num_actions)``, with ``hyperparameters=`` for an
        ``init`` that declares that parameter (float32 values).

        Args:
          num_states: rows of the tables (an int >= 1).
          num_actions: columns of the tables (an int >= 1).

        Returns:
          One seed's initial state, as ``init`` makes it.
        """
        if _takes_hyperparameters(self.init):
            values = as_hyperparameters(self.hyperparameters)
            return self.init(num_states, num_actions, hyperparameters=values)
        return self.init(num_states, num_actions)

    def static_key(self) -> tuple:
        """Everything but the hyperparameters' values: hashable, and equal for
        two values of one algorithm (one program) whatever their values."""
        fields = dict(zip(self._fields, self, strict=True))
        fields["hyperparameters"] = tuple(sorted(self.hyperparameters))
        return tuple(fields.values())

    def __repr__(self) -> str:
        if not self.hyperparameters:
            return f"Algorithm({self.name!r})"
        values = ", ".join(
            f"{k}={_brief_value(v)}" for k, v in sorted(self.hyperparameters.items())
        )
        return f"Algorithm({self.name!r}, {values})"

    def __str__(self) -> str:
        return self.name

    def __eq__(self, other: object) -> bool:
        # A name compares equal to its algorithm, so that code written when
        # Config.algorithm was a name (``config.algorithm == "sarsa"``) holds.
        if isinstance(other, str):
            return other == self.name
        if not isinstance(other, Algorithm):
            return False
        return self.static_key() == other.static_key() and all(
            _same_value(self.hyperparameters[k], other.hyperparameters[k])
            for k in self.hyperparameters
        )

    def __ne__(self, other: object) -> bool:
        return not self == other

    def __hash__(self) -> int:
        return hash(self.static_key())


@functools.lru_cache(maxsize=256)
def _takes_hyperparameters(init: Callable[..., Any]) -> bool:
    try:
        parameters = inspect.signature(init).parameters
    except (TypeError, ValueError):  # a builtin without a signature
        return False
    return "hyperparameters" in parameters


def _same_value(a: Any, b: Any) -> bool:
    if a is b:
        return True
    if isinstance(a, jax.core.Tracer) or isinstance(b, jax.core.Tracer):
        return False
    try:
        return bool(np.array_equal(np.asarray(a), np.asarray(b)))
    except Exception:  # noqa: BLE001 - values that do not compare are different
        return False


def _brief_value(value: Any) -> str:
    if isinstance(value, jax.core.Tracer) or np.ndim(value) != 0:
        return f"<{jnp.shape(value)}>"
    return repr(float(value))


def _flatten_algorithm(rule: Algorithm):
    key = jax.tree_util.GetAttrKey("hyperparameters")
    return [(key, dict(rule.hyperparameters))], rule.static_key()


def _unflatten_algorithm(static: tuple, children: Any) -> Algorithm:
    (hyperparameters,) = children
    fields = dict(zip(Algorithm._fields, static, strict=True))
    fields["hyperparameters"] = hyperparameters
    return Algorithm(**fields)


jax.tree_util.register_pytree_with_keys(
    Algorithm,
    _flatten_algorithm,
    _unflatten_algorithm,
    flatten_func=lambda rule: ([dict(rule.hyperparameters)], rule.static_key()),
)


def as_hyperparameters(values: Any) -> dict[str, jax.Array]:
    """``values`` (name -> float) as float32 arrays, as the loop hands them."""
    return {k: jnp.asarray(v, jnp.float32) for k, v in dict(values).items()}


def validate_hyperparameters(rule: Algorithm, where: str) -> None:
    """Checks ``rule.hyperparameters``: a mapping of names to real numbers
    (or arrays of them, for a stacked config), finite, and accepted by
    ``rule.check_hyperparameters``. Traced values are left to the trace.

    Raises:
      ValueError: naming ``where``, the hyperparameter and what is allowed.
    """
    values = rule.hyperparameters
    if not isinstance(values, Mapping):
        raise ValueError(
            f"{where}: {rule.name}'s hyperparameters={values!r} must be a mapping"
            " of names to floats ({'temperature': 1.0}), each value read by"
            " act and update as Decision/Transition.hyperparameters[name]"
        )
    for name, value in values.items():
        if not isinstance(name, str) or not name.isidentifier():
            raise ValueError(
                f"{where}: {rule.name}'s hyperparameter name {name!r} must be an"
                " identifier (a str)"
            )
        if isinstance(value, jax.core.Tracer):
            continue
        try:
            array = np.asarray(value)
        except Exception:  # noqa: BLE001 - reported below
            array = np.asarray(object())
        if (
            array.dtype == bool
            or not np.issubdtype(array.dtype, np.number)
            or np.issubdtype(array.dtype, np.complexfloating)
        ):
            raise ValueError(
                f"{where}: {rule.name}'s hyperparameter {name}={value!r} must be"
                " a float (or an array of floats, stacked)"
            )
        if not np.all(np.isfinite(array)):
            raise ValueError(
                f"{where}: {rule.name}'s hyperparameter {name}={_brief_value(value)}"
                " must be finite"
            )
    concrete = not any(isinstance(v, jax.core.Tracer) for v in values.values())
    if rule.check_hyperparameters is not None and concrete:
        rule.check_hyperparameters(values)


def check_range(
    where: str, name: str, value: Any, low: float, high: float | None = None
) -> None:
    """Raises ValueError unless ``low <= value (<= high)``, elementwise (a
    traced value is not checked)."""
    if isinstance(value, jax.core.Tracer):
        return
    array = np.asarray(value, np.float64)
    ok = np.all(array >= low) and (high is None or np.all(array <= high))
    if not ok or not np.all(np.isfinite(array)):
        allowed = f"in [{low:g}, {high:g}]" if high is not None else f">= {low:g}"
        raise ValueError(f"{where}: {name}={_brief_value(value)} must be {allowed}")


def zeros_table(num_states: int, num_actions: int) -> jax.Array:
    """A float32 ``(num_states, num_actions)`` table of zeros.

    The ``init`` of a one-table algorithm (``Algorithm.init``).

    Args:
      num_states: rows (an int >= 1).
      num_actions: columns (an int >= 1).

    Returns:
      float32 ``(num_states, num_actions)`` zeros.

    Example:
      >>> from qjax.algorithms import zeros_table
      >>> zeros_table(2, 3).tolist()
      [[0.0, 0.0, 0.0], [0.0, 0.0, 0.0]]
    """
    return jnp.zeros((num_states, num_actions), jnp.float32)


def table_row(tables: Any, table: Any, s: jax.Array) -> jax.Array:
    """``values(tables, state, s)`` of an algorithm whose state is one table.

    Args:
      tables: the :class:`Tables` accessor the loop hands in.
      table: the algorithm's state, one ``(num_states, num_actions)`` table.
      s: int32 row (tile coded: int32 ``(k,)`` rows).

    Returns:
      The row's values, ``(num_actions,)``.

    Example:
      >>> import jax.numpy as jnp
      >>> from qjax.algorithms import ArrayTables, table_row
      >>> table_row(ArrayTables(), jnp.arange(6.0).reshape(3, 2), jnp.int32(2)).tolist()
      [4.0, 5.0]
    """
    return tables.row(table, s)


def epsilon_greedy_act(
    values: Callable[[Any, Any, jax.Array], jax.Array],
) -> Callable[[Any, Any, Decision], jax.Array]:
    """An ``act`` that is epsilon-greedy over ``values(tables, state, s)``.

    Greedy ties as ``Decision.tie_break`` says, exploration over the legal
    actions only, the random draws from ``Decision.bits`` alone, a random
    tie-break included (see :func:`epsilon_greedy_from_bits`), so that an
    algorithm whose update needs no ``tie_bits`` draws no more words.

    Args:
      values: ``(tables, state, s) -> (num_actions,)``: the values the policy
        acts on in row ``s`` (:func:`table_row` for a one-table state).

    Returns:
      ``act(tables, state, decision) -> int32 action``, for ``Algorithm.act``.

    References:
      Sutton & Barto (2018), section 2.2.

    Example:
      >>> import jax.numpy as jnp
      >>> from qjax.algorithms import (ArrayTables, Decision, epsilon_greedy_act,
      ...     table_row)
      >>> act = epsilon_greedy_act(table_row)
      >>> d = Decision(s=jnp.int32(0), epsilon=jnp.float32(0.0), legal=None,
      ...              bits=jnp.zeros(2, jnp.uint32), tie_bits=jnp.uint32(0),
      ...              tie_break="first", time_step=jnp.int32(0))
      >>> int(act(ArrayTables(), jnp.array([[0.0, 1.0]]), d))
      1
    """

    def act(tables: Any, state: Any, d: Decision) -> jax.Array:
        return epsilon_greedy_from_bits(
            d.bits, values(tables, state, d.s), d.epsilon, d.legal,
            tie_break=d.tie_break,
        )  # fmt: skip

    return act


def bootstrapped_td(
    q_tm1: ArrayLike, a_tm1: ArrayLike, r_t: ArrayLike, discount_t, value_t
) -> jax.Array:
    """``(r_t + discount_t * value_t) - q_tm1[a_tm1]``, the common TD tail.

    The product goes through ``jax.lax.optimization_barrier``, which keeps it
    a value of its own in XLA's graph. That does not fix how it is rounded:
    XLA:CPU (LLVM) may still contract a multiply into the add that consumes
    it (one fused multiply-add, one rounding), barrier or not, so the result
    may differ in the last bit from the two roundings the formula shows (or
    from NumPy). What qjax does hold to is that every way of calling the loop
    (one seed, a batch, a study) gives the same bits (see
    ``qjax.training._lanes``), which the suite checks against stored values.

    Args:
      q_tm1: values at the state the action was taken in, ``(num_actions,)``.
      a_tm1: the action taken, int scalar.
      r_t: the reward, a float scalar.
      discount_t: the discount on ``value_t``, a float scalar.
      value_t: the value bootstrapped from (a max, an expectation, one
        action's value), a float scalar.

    Returns:
      float32 scalar TD error.

    Example:
      >>> import jax.numpy as jnp
      >>> from qjax.algorithms import bootstrapped_td
      >>> float(bootstrapped_td(jnp.array([1.0, 2.0]), 0, 1.0, 0.5, 4.0))
      2.0
    """
    bootstrap = jax.lax.optimization_barrier(discount_t * value_t)
    return (r_t + bootstrap) - take(jnp.asarray(q_tm1), a_tm1)


def td_step(
    tables: Any, table: Any, x: Transition, q_tm1: jax.Array, td: jax.Array
) -> Any:
    """``table[s, a] += learning_rate * td`` for the transition ``x``.

    The step ``learning_rate * td`` goes through an optimization barrier, as
    in :func:`bootstrapped_td`; XLA:CPU may still fuse ``q + alpha * td``
    into one multiply-add (one rounding), so do not expect the two roundings
    the formula shows. A zero ``learning_rate`` (an inactive transition)
    leaves the cell's value as it was (for a finite TD error).

    Args:
      tables: the :class:`Tables` accessor.
      table: the ``(num_states, num_actions)`` table to change.
      x: the :class:`Transition` (its ``s_tm1``, ``a_tm1``, ``learning_rate``).
      q_tm1: the row of ``x.s_tm1`` before the step, ``(num_actions,)``.
      td: the TD error, a float32 scalar.

    Returns:
      The table with ``(s_tm1, a_tm1)`` moved to ``q_tm1[a_tm1] +
      learning_rate * td`` (tile coded, through ``tables.set``).

    Example:
      >>> import jax.numpy as jnp
      >>> from qjax.algorithms import ArrayTables, Transition, td_step
      >>> x = Transition.of(s_tm1=0, a_tm1=1, r_t=1.0, discount_t=0.0, s_t=0,
      ...                   learning_rate=0.5)
      >>> q = jnp.zeros((3, 2))
      >>> td_step(ArrayTables(), q, x, q[0], jnp.float32(1.0))[0].tolist()
      [0.0, 0.5]
    """
    step = jax.lax.optimization_barrier(x.learning_rate * td)
    return tables.set(table, x.s_tm1, x.a_tm1, take(q_tm1, x.a_tm1) + step)


def one_table(
    name: str,
    update: Callable[[Any, Any, Transition], Any],
    *,
    needs_next_action: bool = False,
    td_error: Callable[[Any, Any, Transition], jax.Array] | None = None,
) -> Algorithm:
    """An algorithm whose state is one table of zeros, acting epsilon-greedy on
    it and greedy on the table itself: Q-learning, Sarsa, Expected Sarsa.

    Args:
      name: the algorithm's name (``Algorithm.name``).
      update: ``(tables, table, Transition) -> table``.
      needs_next_action: the update reads ``Transition.a_t`` (Sarsa).
      td_error: ``(tables, table, Transition) -> float32``, or None.

    Returns:
      The :class:`Algorithm`, with no hyperparameters.

    Example:
      >>> from qjax.algorithms import (ArrayTables, Transition, bootstrapped_td,
      ...     one_table, td_step)
      >>> def update(tables, q, x):
      ...     q_tm1 = tables.row(q, x.s_tm1)
      ...     td = bootstrapped_td(q_tm1, x.a_tm1, x.r_t, x.discount_t, 0.0)
      ...     return td_step(tables, q, x, q_tm1, td)
      >>> rule = one_table("reward_only", update)
      >>> x = Transition.of(s_tm1=0, a_tm1=1, r_t=2.0, discount_t=0.9, s_t=1,
      ...                   learning_rate=0.5)
      >>> rule, rule.update(ArrayTables(), rule.init(3, 2), x)[0].tolist()
      (Algorithm('reward_only'), [0.0, 1.0])
    """
    return Algorithm(
        name=name,
        init=zeros_table,
        act=epsilon_greedy_act(table_row),
        update=update,
        greedy_table=lambda table: table,
        needs_next_action=needs_next_action,
        td_error=td_error,
    )


def rows_td(
    td: Callable[[jax.Array, jax.Array, Transition], jax.Array],
) -> Callable[[Any, Any, Transition], jax.Array]:
    """An ``Algorithm.td_error`` from ``td(q_tm1, q_t, x)`` of the rows of one
    table (the state itself, or its ``q`` field)."""

    def td_error(tables: Any, state: Any, x: Transition) -> jax.Array:
        q = getattr(state, "q", state)
        return td(tables.row(q, x.s_tm1), tables.row(q, x.s_t), x)

    return td_error


def spec_name(base: str, options: dict[str, Any], defaults: dict[str, Any]) -> str:
    """The name of a built-in algorithm built with static ``options``:
    ``base`` at the factory's defaults, else ``base(key=value, ...)`` with
    the options that differ (``"n_step_sarsa(n=8)"``), which
    ``qjax.algorithms.algorithm`` resolves back to the same value."""
    changed = [f"{k}={v}" for k, v in options.items() if v != defaults[k]]
    return base if not changed else f"{base}({', '.join(changed)})"


def check_static_int(where: str, name: str, value: Any, low: int) -> int:
    """``value`` as an int, if it is an integer (not a bool) in ``[low,
    INT32_MAX]`` (a static count is a loop length or a buffer size, int32 in
    the loop).

    Raises:
      ValueError: naming ``where``, the argument and what is allowed.
    """
    if not is_int(value) or value < low:
        raise ValueError(f"{where}: {name}={value!r} must be an integer >= {low}")
    if value > INT32_MAX:
        raise ValueError(
            f"{where}: {name}={value!r} must be at most {INT32_MAX:,} (counts are"
            " int32 in the loop)"
        )
    return int(value)


def unless_inactive(active: jax.Array, new: Any, old: Any) -> Any:
    """``new`` where the transition is active, else ``old``, leaf by leaf.

    Any layout of the tables (plain arrays, or the loop's cell-by-cell form)
    is a pytree of the same structure on both sides, so a select per leaf
    keeps a stopped seed's state bit for bit.
    """
    return jax.tree.map(lambda n, o: jnp.where(active, n, o), new, old)


def with_values(rule: Algorithm, **values: Any) -> Algorithm:
    """``rule`` with the hyperparameter values its factory was given, as
    :meth:`Algorithm.with_hyperparameters` (checked); ``rule`` itself where
    every value is its default, so that a factory called with its defaults
    returns the one value it caches."""
    changed = {k: v for k, v in values.items() if v is not rule.hyperparameters[k]}
    return rule.with_hyperparameters(**changed) if changed else rule

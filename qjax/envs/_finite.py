"""Any finite model as a task: :func:`from_mdp`.

A finite task is a table of outcomes: from row ``s`` under action ``a``, the
``k``-th outcome happens with probability ``prob[s, a, k]`` and leads to row
``next_row[s, a, k]``, paying ``reward[s, a, k]`` and ending the episode where
``done[s, a, k]``. ``FiniteEnv`` is a gymnax ``Environment`` over such a
table (its arrays are the environment's explicit parameters,
:class:`FiniteParams`), so :func:`~qjax.envs.from_gymnax` builds its adapter
as it builds any other: the row is the observation, the time limit is a
truncation, a legal-action mask rides in the state (pgx's
``legal_action_mask``).

:func:`from_mdp` builds the table of an :class:`~qjax.envs.MDP`: the outcomes
of ``(s, a)`` are the next states ``s'`` with ``P(s' | s, a) > 0``, paying
``rewards[s, a, s']`` and ending the episode in a terminal ``s'``; the start
is drawn from ``initial``; the adapter's ``model`` is the MDP itself, so
:func:`qjax.mdp`, :func:`qjax.optimum` and ``qjax optimum`` work at once.
Gymnasium's toy text keeps its own list of outcomes (``unwrapped.P``), which
``_gymnasium`` turns into a table directly, so that a step pays exactly the
reward Gymnasium would.

The environment itself (``FiniteEnv``, its state and parameters) is in
``_finite_env``, imported on first use: gymnax and flax start JAX's backend,
which ``import qjax`` must not do.

A step draws one uniform number from its key and takes the first outcome
whose cumulative probability exceeds it (Gymnasium's ``categorical_sample``),
so sampling is a pure function of the key, and ``vmap`` batches it like any
gymnax step.

A state may be *hidden*: an ``observed`` table maps each state to the row
the learner is shown (``MDP.observed``'s meaning), so two states that differ
only in what they will pay can look alike. Blackjack keeps a natural in a
state of its own, shown as the soft 21 it looks like.

A table may hold several *phases*, each used from its step on
(``phase_starts``): Sutton & Barto's blocking and shortcut mazes change their
walls at a given step. The step counter is the environment state's ``time``,
which a reset sets back to 0.

Reference: Sutton & Barto (2018), section 3.1; gymnax (Lange, 2022).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from qjax._checks import one_line_errors
from qjax.envs._adapter import Discrete, EnvAdapter
from qjax.envs._from_gymnax import from_gymnax
from qjax.envs._mdp import MDP, make_mdp
from qjax.envs._probe import check_outcomes, mark_walked


class Outcomes(NamedTuple):
    """A finite task's outcomes, ``K`` per ``(row, action)`` (NumPy).

    Unused slots have probability 0 (and ``count`` says how many are used).
    """

    prob: np.ndarray  # float64 (S, A, K)
    next_row: np.ndarray  # int64 (S, A, K)
    reward: np.ndarray  # float64 (S, A, K)
    done: np.ndarray  # bool (S, A, K)


def outcomes_of_mdp(model: MDP) -> Outcomes:
    """The outcome table of an MDP: the next states of positive probability.

    Terminal states keep their self-loop (they are never stepped from: the
    step into them ended the episode).
    """
    p = np.asarray(model.transitions, np.float64)
    support = p > 0
    width = max(1, int(support.sum(-1).max()))
    # The next states of each (s, a), those of positive probability first.
    order = np.argsort(~support, axis=-1, kind="stable")[..., :width]
    prob = np.take_along_axis(p, order, -1)
    reward = np.take_along_axis(np.asarray(model.rewards, np.float64), order, -1)
    done = np.asarray(model.terminal, bool)[order]
    return Outcomes(prob, order, np.where(prob > 0, reward, 0.0), done | (prob == 0))


def check_legal(
    legal: Any, num_states: int, num_actions: int, terminal: np.ndarray, where: str
) -> np.ndarray:
    """A legal-action table as bool ``(S, A)``; every non-terminal row has one.

    Raises:
      ValueError: naming ``legal_actions``, for another shape or dtype, or a
        non-terminal row with no legal action.
    """
    try:
        array = np.asarray(legal)
    except (TypeError, ValueError):  # ragged: no shape
        array = np.asarray(None)
    if array.shape != (num_states, num_actions) or array.dtype != np.bool_:
        raise ValueError(
            f"{where}: legal_actions has shape {array.shape} and dtype {array.dtype};"
            f" expected bool {(num_states, num_actions)}, one flag per row and action"
        )
    empty = np.flatnonzero(~array.any(axis=1) & ~np.asarray(terminal, bool))
    if empty.size:
        raise ValueError(
            f"{where}: legal_actions allows no action in row {int(empty[0])}, which"
            " is not terminal"
        )
    return array.copy()


def check_observed(observed: Any, num_states: int, where: str) -> np.ndarray:
    """The rows hidden states are shown as, int64 ``(S,)`` in ``[0, S)``.

    Raises:
      ValueError: naming ``observed``, for another shape, a non-integer dtype
        or a row out of range.
    """
    array = np.asarray(observed)
    if array.shape != (num_states,) or not np.issubdtype(array.dtype, np.integer):
        raise ValueError(
            f"{where}: observed has shape {array.shape} and dtype {array.dtype};"
            f" expected integers ({num_states},), the row each state shows"
        )
    bad = np.flatnonzero((array < 0) | (array >= num_states))
    if bad.size:
        i = int(bad[0])
        raise ValueError(
            f"{where}: observed[{i}]={int(array[i])} must be a row in [0, {num_states})"
        )
    return array.astype(np.int64)


def _row(obs, env_state) -> jax.Array:
    del env_state
    return jnp.asarray(obs, jnp.int32).reshape(())


def finite_adapter(
    phases: Sequence[Outcomes],
    initial: np.ndarray,
    *,
    env_id: str,
    phase_starts: Sequence[int] = (0,),
    legal: np.ndarray | None = None,
    observed: np.ndarray | None = None,
    state_name: str = "state",
    time_limit: int | None = None,
    **options: Any,
) -> EnvAdapter:
    """The :class:`EnvAdapter` of checked outcome tables (see :func:`from_mdp`).

    ``observed``: the row each state is shown as (the module docstring), or
    None where every state is its own row. ``options`` are
    :func:`~qjax.envs.from_gymnax`'s (``threshold``, ``score``, ``model``,
    ``drawing``, ...).

    Raises:
      ValueError: naming ``observed``, for one of the wrong shape or rows.
    """
    from qjax.envs._finite_env import FiniteEnv, finite_params

    num_states, num_actions = phases[0].prob.shape[:2]
    if observed is not None:
        observed = check_observed(observed, num_states, f"finite_adapter({env_id!r})")
    # The random walk's checks, on the whole table (exhaustive, no compile).
    check_outcomes(
        env_id,
        int(num_states),
        [np.where(p.prob > 0, p.next_row, 0) for p in phases],
        [np.where(p.prob > 0, p.reward, 0.0) for p in phases],
    )
    # A start of one row is drawn with certainty: the reset reads no key.
    starts = np.flatnonzero(np.asarray(initial) > 0)
    start = int(starts[0]) if starts.size == 1 else None
    env = FiniteEnv(
        num_states, num_actions, masked=legal is not None, name=env_id, start=start
    )
    params = finite_params(
        phases, initial, phase_starts=phase_starts, legal=legal, observed=observed
    )
    adapter = from_gymnax(
        env_id,
        env,
        params,
        observe=_row,
        features=Discrete(int(num_states), state_name),
        time_limit=time_limit,
        **options,
    )
    mark_walked(adapter)
    return adapter


def stepped_from_model(
    adapter: EnvAdapter, *, state_name: str | None = None
) -> EnvAdapter:
    """The same task as ``adapter``, stepped from its exact model.

    ``adapter`` is a task with a ``model`` (a gymnax environment whose finite
    MDP is tabulated from its own step, as FourRooms', DeepSea's and gymnax's
    FrozenLake's are); the task returned is :func:`from_mdp` of that model
    under the same id, rows, time limit, solve rule, score, drawing and
    description. A step is then one uniform draw against a row of cumulative
    probabilities, instead of the environment's own step with its key splits
    and Threefry draws: the same distribution of outcomes from every row,
    drawn from another random stream (none at all where every step has one
    outcome and the start is one row, as DeepSea's).

    ``state_name``: what a row stands for; None: ``adapter``'s.

    Reference: Sutton & Barto (2018), section 3.1 (``p(s', r | s, a)``).

    Raises:
      ValueError: naming the task, if it has no model, a model with hidden
        states (``observed``), which a row per state cannot show, or a field
        a finite model's task cannot carry (a continuous action, restarts,
        optimal actions read from the environment's state, legal actions
        that the model's ``legal`` does not give).
    """
    where = f"stepped_from_model({adapter.env_id!r})"
    if adapter.model is None:
        raise ValueError(f"{where}: the task has no finite model to step from")
    model = adapter.model(adapter)
    if model.observed is not None:
        raise ValueError(
            f"{where}: its model hides states (observed); stepping it needs a"
            " row per state"
        )
    kept_out = {
        "continuous_action": adapter.continuous_action is not None,
        "restarts": adapter.restarts,
        "optimal_actions": adapter.optimal_actions is not None,
        "legal_actions": adapter.legal_actions is not None and model.legal is None,
    }
    for field, is_set in kept_out.items():
        if is_set:
            raise ValueError(
                f"{where}: the task sets {field}, which a task stepped from its"
                " model cannot carry"
            )
    return from_mdp(
        model,
        env_id=adapter.env_id,
        time_limit=adapter.time_limit,
        threshold=adapter.threshold,
        window=adapter.window,
        score=adapter.score,
        terminated=adapter.terminated,
        defaults=adapter.defaults,
        drawing=adapter.drawing,
        description=adapter.description,
        state_name=adapter.features.name if state_name is None else state_name,
        episode_steps=adapter.episode_steps,
    )


def legal_action_table(adapter: EnvAdapter) -> np.ndarray | None:
    """The bool ``(S, A)`` legal actions of a finite task's rows, or None.

    A finite task's mask is a function of its row, so it is a table (Taxi's
    ``action_mask``); what the exact tools use to act as the loop acts.

    Args:
      adapter: an :class:`~qjax.envs.EnvAdapter`.

    Returns:
      bool ``(S, A)`` for a task built by :func:`from_mdp` (or on a table of
      outcomes, as the toy-text tasks are) with legal actions; None for any
      other task (no mask, or one that is not a function of the row alone).

    Example:
      >>> import qjax
      >>> gambler = qjax.envs.env_adapter("Gambler-sutton-barto")
      >>> stakes = qjax.envs.legal_action_table(gambler)
      >>> stakes.shape, int(stakes[50].sum())  # capital 50: stakes 1 to 50
      ((101, 51), 50)
      >>> qjax.envs.legal_action_table(qjax.envs.env_adapter("FrozenLake-v1")) is None
      True
    """
    if type(adapter.env).__name__ != "FiniteEnv":
        return None
    from qjax.envs._finite_env import FiniteEnv

    if isinstance(adapter.env, FiniteEnv) and adapter.params.legal is not None:
        return np.asarray(adapter.params.legal, bool)
    return None


@one_line_errors
def from_mdp(
    mdp: MDP,
    *,
    env_id: str,
    time_limit: int | None = None,
    legal_actions: Any = None,
    threshold: float | None = None,
    window: int = 100,
    score: str = "return",
    terminated: str = "the episode reached a terminal state",
    defaults: dict[str, Any] | None = None,
    drawing: Any = None,
    description: str = "",
    state_name: str = "state",
    episode_steps: float | None = None,
) -> EnvAdapter:
    """Any finite MDP as a task: an :class:`EnvAdapter` with one row per state.

    A step from row ``s`` under ``a`` draws ``s' ~ transitions[s, a]`` and pays
    ``rewards[s, a, s']``; the episode ends (terminates) in a terminal ``s'``
    and is truncated after ``time_limit`` steps; it starts from ``s ~
    initial``. The adapter's ``model`` is the MDP itself (checked, as
    :func:`~qjax.envs.make_mdp` returns it).

    Reference: Sutton & Barto (2018), section 3.1 (``p(s', r | s, a)``; the
    reward here is its expectation given ``s'``).

    Args:
      mdp: an :class:`~qjax.envs.MDP` (or its four arrays).
      env_id: the task's id, for messages and run directories
        (``qjax.envs.add_env(env_id, adapter)`` registers it under that id).
      time_limit: steps after which an episode is truncated; None: never.
      legal_actions: bool ``(S, A)``: the actions allowed in each row (the
        loop explores and maximizes over those only, and so do the exact
        solvers); None: ``mdp.legal``, or all where that is None too.
      threshold, window: the solve rule (an average return over ``window``).
      score: ``"return"``, ``"success"`` or ``"length"``.
      terminated: why an episode ends before its time limit, for messages.
      defaults: :class:`~qjax.Config` values that learn the task.
      drawing: a :class:`~qjax.envs.GridMap` or None.
      description: one line for listings.
      state_name: what a row stands for.
      episode_steps: the mean episode length under random actions, if short.

    Returns:
      An :class:`EnvAdapter` usable as ``qjax.Config(env=adapter)``.

    Raises:
      ValueError: naming the field, for arrays of the wrong shapes, rows that
        do not sum to 1, an initial distribution on terminal states, or a bad
        ``legal_actions``.

    Example:
      >>> import numpy as np, qjax
      >>> p = np.zeros((2, 2, 2)); p[0, 0, 0] = 1; p[0, 1, 1] = 1
      >>> model = qjax.envs.make_mdp(p, [[0.0, 1.0], [0, 0]], [False, True], [1, 0])
      >>> task = qjax.envs.from_mdp(model, env_id="two-states", time_limit=10)
      >>> qjax.optimum(task).value
      1.0
    """
    where = f"from_mdp({env_id!r})"
    if not isinstance(env_id, str) or not env_id:
        raise ValueError(f"from_mdp: env_id={env_id!r} must be a non-empty string")
    if not (isinstance(mdp, tuple) and len(mdp) in (4, len(MDP._fields))):
        raise ValueError(
            f"{where}: mdp is {type(mdp).__name__}; expected a qjax.envs.MDP"
            " (transitions, rewards, terminal, initial)"
        )
    model = make_mdp(*mdp, where=where)
    if model.observed is not None:
        # The task's row is the state: a model whose states are seen as other
        # rows describes a different task than the one this builds.
        raise ValueError(
            f"{where}: mdp.observed must be None; each state of a from_mdp task"
            " is its own row"
        )
    if model.legal is not None:
        if legal_actions is not None:
            raise ValueError(
                f"{where}: legal_actions given twice (mdp.legal and"
                " legal_actions); give one"
            )
        legal_actions = model.legal
    on_terminal = np.flatnonzero((model.initial > 0) & model.terminal)
    if on_terminal.size:
        raise ValueError(
            f"{where}: initial puts probability on terminal state"
            f" {int(on_terminal[0])}; an episode must start where it can go on"
        )
    legal = None
    if legal_actions is not None:
        legal = check_legal(
            legal_actions, model.num_states, model.num_actions, model.terminal, where
        )
        model = model._replace(legal=legal)
    return finite_adapter(
        [outcomes_of_mdp(model)],
        model.initial,
        env_id=env_id,
        legal=legal,
        state_name=state_name,
        time_limit=time_limit,
        threshold=threshold,
        window=window,
        score=score,
        terminated=terminated,
        defaults=defaults,
        drawing=drawing,
        description=description,
        model=lambda adapter: model,
        episode_steps=episode_steps,
    )

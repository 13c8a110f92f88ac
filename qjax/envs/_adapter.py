"""The environment adapter: everything qjax knows about one task, in one place.

An :class:`EnvAdapter` is a small NamedTuple of pure functions and static
facts, in the spirit of optax's ``GradientTransformation`` and gymnax's
``Environment``: ``reset`` and ``step`` (termination and truncation kept
apart), the table's rows and actions, the time limit, the solve rule, the
optional legal-action mask, how an observation becomes a table row, the
defaults that learn it, its exact model where one is known, and plain data on
how it is drawn (the renderer holds the drawings). The training loop, the
rollouts, the command line, the plots and the renderer all read the task
from here.

How an observation becomes a table row is the adapter's ``features``:

* :class:`Box`: ``observe(obs, env_state)`` gives a float vector of a few
  features, cut into buckets by the article's discretizer
  (``Config.buckets``, ``Config.obs_low``/``obs_high``, default bounds from
  the Box);
* :class:`Discrete`: ``observe(obs, env_state)`` gives the row itself, an
  integer in ``[0, n)`` (the observation of a ``spaces.Discrete`` task, or a
  documented derived state).

:func:`~qjax.envs.from_gymnax` (``_from_gymnax.py``) builds one from any
gymnax ``Environment`` and its parameters; the built-in tasks and
:func:`qjax.register_env` both use it.

Reference: gymnax (Lange, 2022), ``gymnax/environments/environment.py``.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any, NamedTuple

import jax
import jax.numpy as jnp

from qjax._checks import as_int

# A Box observation with more features than this is too many to tile.
MAX_BOX_FEATURES = 6
# A Discrete observation (or derived state) with more rows than this is refused.
MAX_ROWS = 1 << 20
# What a learning curve may plot (EnvAdapter.score).
SCORES = ("length", "return", "success")


class Box(NamedTuple):
    """Continuous features, cut into buckets by the article's discretizer.

    Attributes:
      low: default lower bound of each feature (finite).
      high: default upper bound of each feature (finite, above ``low``).
      names: what each feature is.

    ``dim`` is the number of features.

    Example:
      >>> import qjax
      >>> box = qjax.envs.env_adapter("CartPole-v0").features
      >>> box.dim, box.names[2], round(box.high[2], 4)
      (4, 'pole angle', 0.4189)
    """

    low: tuple[float, ...]
    high: tuple[float, ...]
    names: tuple[str, ...]

    @property
    def dim(self) -> int:
        """Number of features."""
        return len(self.low)


class Discrete(NamedTuple):
    """A finite set of states: the feature *is* the table row, in ``[0, n)``.

    Attributes:
      n: number of rows.
      name: what a row stands for (e.g. ``"cell of the 4x4 map"``).

    Example:
      >>> import qjax
      >>> qjax.envs.env_adapter("FrozenLake-v1").features
      Discrete(n=16, name='cell of the 4x4 map (row * 4 + col)')
    """

    n: int
    name: str = "state"


class EnvAdapter(NamedTuple):
    """One task as qjax sees it (static; the functions are pure and jittable).

    Attributes:
      env_id: the registered id, e.g. ``"CartPole-v0"``.
      env: the gymnax ``Environment`` behind it.
      params: its ``EnvParams`` pytree (with the time limit where it has one).
      reset: ``key -> (features, env_state)``: a new episode.
      step: ``(key, env_state, action, num_actions) -> (features, env_state,
        reward, terminated, truncated)``: one step for a discrete action in
        ``[0, num_actions)``; ``terminated`` is the task's own end,
        ``truncated`` its time limit.
      env_action: ``(action, num_actions) -> the environment's action``: the
        identity for discrete actions, an evenly spaced value for a
        continuous one.
      features: :class:`Box` or :class:`Discrete`: how ``features`` become a
        table row.
      num_actions: the task's number of discrete actions (for a continuous
        action, the default number of evenly spaced values).
      continuous_action: ``(low, high)`` of a one-dimensional continuous
        action that the discrete actions are spread over; None otherwise.
      time_limit: steps after which an episode is truncated; None if never.
      threshold: the solve rule's average return over ``window`` consecutive
        episodes (Gym's ``reward_threshold``); None where there is none.
      window: episodes averaged by the solve rule.
      legal_actions: ``env_state -> bool (num_actions,)`` or None: the actions
        allowed now (pgx's ``legal_action_mask``); exploration draws only
        legal actions, and max/argmax range over legal ones only.
      score: what a learning curve plots: ``"length"`` (CartPole: longer is
        better), ``"return"``, or ``"success"`` (the share of episodes that
        reach the goal, a positive return).
      terminated: why an episode that ended before its time limit ended (for
        messages, e.g. ``"the pole fell or the cart left the track"``).
      defaults: :class:`~qjax.Config` values that learn this task, for the
        fields a config leaves at their defaults (the rest are the article's).
      drawing: plain data on how the task is drawn, which
        :func:`qjax.rendering.drawing_of` turns into a picture: the key of
        one of the renderer's drawings (``"cartpole"``, ``"mountain_car"``,
        ``"acrobot"``, ``"pendulum"``), a :class:`~qjax.envs.GridMap` (a grid
        task's tiles and moves), a ``qjax.rendering.Drawing`` of the user's
        own, or None for a task qjax cannot draw. The adapter never holds the
        renderer's code.
      description: one line for listings.
      model: ``adapter -> qjax.exact.MDP``: the task's exact finite model, built
        from the environment's definition (see :func:`qjax.mdp`), or None
        where none is known.
      episode_steps: the mean length of an episode under uniformly random
        actions, if it is short (Blackjack's 1.4, FrozenLake's 7.8), or None
        for long ones. The loop prepares the starts of about ``64 /
        episode_steps`` episodes per chunk of 64 transitions (rather than 3), so
        that a seed whose episodes end every step or two does not sit idle
        (``qjax.training._transition.reset_pool``). It changes the speed
        only, never a result. ``register_env`` measures it on its random walk.
      restarts: whether a termination ends the value target but not the
        episode: the environment has itself gone back to its start, and its
        clock (``env_state.time``) runs on. Sutton & Barto's changing mazes
        (Examples 8.2 and 8.3) count their steps across the book's episodes:
        the goal is terminal for learning (under ``bootstrap="textbook"`` its
        target is the reward alone; traces and n-step buffers end there),
        while one episode of qjax's loop, and of a rollout, is the book's
        whole run, ended by the time limit only. False: a termination ends
        the episode, as in every other task.
      retimed_from: the adapter this one gives another time limit
        (:meth:`with_time_limit`); None for a task as it was built.
      observation_bounds: ``(low, high)``, the bounds a Box task declares for
        its features (infinite where a dimension is unbounded): a gymnax
        ``spaces.Box``'s own, or those of the ``features=Box(...)`` that an
        ``observe`` function produces. The random walk that checks a task
        (``qjax.envs._probe``) refuses features outside them. They are not
        the discretizer's bounds (``Box.low``/``high``, ``obs_low``/
        ``obs_high``), which may be narrower: the edge buckets take what lies
        beyond those. None: none declared (a Discrete task's ``n`` is its).
      optimal_actions: ``env_state -> bool (num_actions,)``: the actions
        that are optimal in that state, where the task knows (the arms of
        largest ``q*`` of a bandit, Sutton & Barto's section 2.3); the loop
        records whether each action taken was one
        (``TrainResult.step_optimal``, with ``Config.record_steps``). None:
        not known.
      rounds_alike: whether the task's step gives the same bits in a loop
        that XLA compiles as one kernel as in one run kernel by kernel (see
        ``qjax.runners._xla``): its float arithmetic leaves LLVM no choice of
        which multiply to contract into an add. CartPole's, MountainCar-v0's
        and Acrobot's dynamics do (``tests/training/test_tables.py`` and the
        golden Acrobot preset check it); an update of the shape ``y + (a *
        sin(x) + b * y) * dt`` does not (Pendulum's). The loop then writes
        such a task's tables of up to 8,192 cells
        (``qjax.training._tables.ROUNDS_ALIKE_LANE_MAX``: a tile coding's
        weights, not MountainCar's 80 x 80 grid) lane by lane, up to about
        twice as fast as a scatter; rounding alike is what keeps its results
        the same for any batch of seeds. Discrete tasks round alike
        regardless. False (the default): a continuous task's tables of more
        than 64 cells are written by a scatter.

    Build one with :func:`~qjax.envs.from_gymnax` (or
    :func:`qjax.register_env`, :func:`~qjax.envs.from_mdp`); get a
    registered one with :func:`~qjax.envs.env_adapter`.

    Example:
      >>> import jax, qjax
      >>> lake = qjax.envs.env_adapter("FrozenLake-v1")
      >>> lake.num_actions, lake.time_limit, lake.threshold, lake.score
      (4, 100, 0.7, 'success')
      >>> features, env_state = lake.reset(jax.random.key(0))
      >>> features, env_state = lake.step(jax.random.key(1), env_state, 2, 4)[:2]
      >>> int(features)  # the slippery lake moved the agent right, to cell 1
      1
    """

    env_id: str
    env: Any
    params: Any
    reset: Callable[[jax.Array], tuple[jax.Array, Any]]
    step: Callable[..., tuple[jax.Array, Any, jax.Array, jax.Array, jax.Array]]
    env_action: Callable[[jax.Array, int], jax.Array]
    features: Box | Discrete
    num_actions: int
    continuous_action: tuple[float, float] | None
    time_limit: int | None
    threshold: float | None
    window: int
    legal_actions: Callable[[Any], jax.Array] | None
    score: str
    terminated: str
    defaults: Mapping[str, Any]
    drawing: Any
    description: str
    model: Callable[[Any], Any] | None = None
    episode_steps: float | None = None
    restarts: bool = False
    retimed_from: EnvAdapter | None = None
    observation_bounds: tuple[tuple[float, ...], tuple[float, ...]] | None = None
    optimal_actions: Callable[[Any], jax.Array] | None = None
    rounds_alike: bool = False

    @property
    def obs_dim(self) -> int:
        """Features the discretizer sees (1 for a Discrete task: the row)."""
        return self.features.dim if isinstance(self.features, Box) else 1

    @property
    def max_steps(self) -> int | None:
        """An alias of ``time_limit`` (as Gymnasium's ``max_episode_steps``)."""
        return self.time_limit

    def with_time_limit(self, time_limit: int | None) -> EnvAdapter:
        """The task with another time limit: ``step`` truncates after
        ``time_limit`` steps of the environment state's clock (``time``), or
        never for None; everything else (the dynamics, the model, the solve
        rule) is the task's. Sutton & Barto lift Mountain Car's 200 steps
        (Figure 10.2 and after): ``adapter.with_time_limit(None)``.

        The task's own limit gives the task itself back, and each other limit
        one adapter per task (kept for the life of the process), so that
        configs of one limit share their compiled programs and stack.
        ``horizon``, ``qjax.optimum`` and the loop read the new limit from
        ``time_limit``.

        Args:
          time_limit: an integer >= 1, or None for no limit.

        Returns:
          An :class:`EnvAdapter` whose ``retimed_from`` is the task as built.

        Raises:
          AdapterError: for a limit that is not an integer >= 1 or None, or a
            limit for an environment state without a ``time`` step counter.

        Example:
          >>> import qjax
          >>> car = qjax.envs.env_adapter("MountainCar-v0")
          >>> car.time_limit, car.with_time_limit(None).time_limit
          (200, None)
          >>> car.with_time_limit(200) is car
          True
        """
        own = self if self.retimed_from is None else self.retimed_from
        if time_limit is not None:
            limit = as_int(time_limit)
            if limit is None or limit < 1:
                raise AdapterError(
                    f"{own.env_id}: time_limit={time_limit!r} must be an integer"
                    " >= 1 or None (no limit)"
                )
            time_limit = limit
        if time_limit == own.time_limit:
            return own
        key = (id(own), time_limit)
        if key not in _RETIMED:
            if time_limit is not None:
                probe = jax.eval_shape(own.reset, jax.random.key(0))[1]
                if not hasattr(probe, "time"):
                    raise AdapterError(
                        f"{own.env_id}: the environment state has no time field,"
                        f" so a time limit of {time_limit} cannot be kept;"
                        " allowed: None (its own)"
                    )
            _RETIMED[key] = own._replace(
                step=_retimed_step(own.step, time_limit),
                time_limit=time_limit,
                retimed_from=own,
            )
        return _RETIMED[key]


# (id of a task as built, time limit) -> the re-timed task. The value holds
# the task itself (retimed_from), so that an id is never reused while its
# entry lives.
_RETIMED: dict[tuple[int, int | None], EnvAdapter] = {}


def _retimed_step(step: Callable[..., Any], time_limit: int | None):
    """``step`` truncated at ``time_limit`` instead of the task's own limit."""

    def retimed(key: jax.Array, env_state: Any, action: jax.Array, count: int):
        # The task's own truncation is dropped (and compiled away): the
        # dynamics never read it, so only this flag changes.
        features, env_state, reward, terminated, _ = step(key, env_state, action, count)
        if time_limit is None:
            truncated = jnp.bool_(False)
        else:
            truncated = env_state.time >= time_limit
        return features, env_state, reward, terminated, truncated

    return retimed


class AdapterError(ValueError):
    """The environment cannot be used by qjax; the message says why.

    A ``ValueError``, raised by :func:`~qjax.envs.from_gymnax` and
    :meth:`EnvAdapter.with_time_limit` (:func:`qjax.register_env` re-raises
    it as a plain ``ValueError`` that names the id).

    Example:
      >>> import gymnax, qjax
      >>> try:
      ...     qjax.envs.from_gymnax("MyCatch-v0", *gymnax.make("Catch-bsuite"))
      ... except qjax.envs.AdapterError as error:
      ...     print(isinstance(error, ValueError), str(error)[:30])
      True MyCatch-v0 cannot be tabulated
    """

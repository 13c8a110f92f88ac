"""Building an :class:`~qjax.envs.EnvAdapter` from a gymnax ``Environment``.

:func:`from_gymnax` reads as its recipe, one small function a step: check the
environment; read its actions, its observations (how one becomes a table row)
and its time limit; check the model and the score; build ``env_action``,
``reset`` and ``step``; and read the legal-action mask and the clock off the
shape of the environment's state. The checks run in that order, so the first
thing wrong is the one reported.

Reference: gymnax (Lange, 2022), ``gymnax/environments/environment.py``.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable, Mapping
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from qjax._checks import as_int, as_real, one_line_errors
from qjax._memory import INT32_MAX
from qjax.envs._adapter import (
    MAX_BOX_FEATURES,
    MAX_ROWS,
    SCORES,
    AdapterError,
    Box,
    Discrete,
    EnvAdapter,
)
from qjax.envs._eager import eager
from qjax.envs._gymnax import import_gymnax

# A Box bound this large (or infinite) means the dimension is unbounded.
_UNBOUNDED = 1e30
# Evenly spaced values of a continuous action when num_actions is not given.
_CONTINUOUS_ACTIONS = 5


@one_line_errors
def from_gymnax(
    env_id: str,
    env: Any,
    params: Any,
    *,
    observe: Callable[[Any, Any], jax.Array] | None = None,
    features: Box | Discrete | None = None,
    obs_low: tuple[float, ...] | None = None,
    obs_high: tuple[float, ...] | None = None,
    feature_names: tuple[str, ...] | None = None,
    num_actions: int | None = None,
    continuous_action: tuple[float, float] | None = None,
    time_limit: int | None | str = "params",
    threshold: float | None = None,
    window: int = 100,
    score: str = "return",
    terminated: str = "the environment ended it",
    defaults: Mapping[str, Any] | None = None,
    drawing: Any = None,
    description: str = "",
    action_shape: tuple[int, ...] = (),
    model: Callable[[EnvAdapter], Any] | None = None,
    episode_steps: float | None = None,
    restarts: bool = False,
    optimal_actions: Callable[[Any], jax.Array] | None = None,
    rounds_alike: bool = False,
) -> EnvAdapter:
    """Builds the :class:`EnvAdapter` of a gymnax ``Environment``.

    With no options, everything is read from the environment: a
    ``spaces.Discrete`` observation becomes the table row, a ``spaces.Box`` of
    at most ``MAX_BOX_FEATURES`` finite dimensions becomes bucketized
    features; the actions come from ``action_space`` (Discrete, or a Box of
    one dimension spread over ``num_actions`` values); the time limit is
    ``params.max_steps_in_episode``; a ``legal_action_mask`` field of the
    environment state (pgx's convention) restricts the actions.

    Args:
      env_id: the id to report in messages.
      env: a gymnax ``Environment`` (``reset_env``/``step_env`` and spaces).
      params: its ``EnvParams``.
      observe: ``(obs, env_state) -> features`` (a derived state); default: the
        observation itself.
      features: the :class:`Box` or :class:`Discrete` that ``observe``
        produces; required with ``observe``.
      obs_low, obs_high, feature_names: bounds and names for a Box
        observation whose space is unbounded or unnamed.
      num_actions: for a continuous action, the default number of values.
      continuous_action: ``(low, high)`` of a continuous action (default:
        the Box action space's bounds).
      time_limit: ``"params"`` (``params.max_steps_in_episode``), an int, or
        None for no limit.
      threshold, window: the solve rule (average return over ``window``).
      score: ``"length"``, ``"return"`` or ``"success"``.
      terminated: why an episode ends before its time limit, for messages.
      defaults: :class:`~qjax.Config` values that learn the task.
      drawing: a drawing key, a :class:`~qjax.envs.GridMap`, a
        ``qjax.rendering.Drawing``, or None (see :class:`EnvAdapter`).
      description: one line for listings.
      action_shape: the shape the environment wants each action in (e.g.
        ``(1,)`` for one that reads ``action[0]``).
      model: ``adapter -> qjax.exact.MDP``, the exact finite model (for
        :func:`qjax.mdp`, :func:`qjax.optimum` and exact scores), e.g. built
        with :func:`qjax.envs.tabulate`; called when first asked for, outside
        any trace (so ``qjax.mdp`` works inside a jitted function).
      episode_steps: the mean episode length under random actions, for a
        task whose episodes are short (see :class:`EnvAdapter`); None: long.
      restarts: True for an environment that goes back to its start by
        itself when it terminates, its clock running on: the termination
        then ends the value target, not the episode (see :class:`EnvAdapter`).
      optimal_actions: ``env_state -> bool (num_actions,)``, the optimal
        actions in a state where the task knows them (a bandit's best arms),
        for the per-step record of optimal actions; None: not known.
      rounds_alike: True for dynamics whose float arithmetic gives the same
        bits in a loop compiled as one kernel as kernel by kernel, so that
        their tables of up to 8,192 cells are written lane by lane (see
        :class:`EnvAdapter`). Check it before declaring it: a study of the
        task built with and without it must give the same bits.

    Returns:
      An :class:`EnvAdapter`.

    Raises:
      AdapterError: (a ``ValueError``) naming what qjax cannot use: an image
        or many-dimensional observation, an unbounded Box without bounds, an
        action space that is neither Discrete nor a one-dimensional Box.

    Example:
      >>> import gymnax, qjax
      >>> from qjax.envs import Discrete, from_gymnax
      >>> lake = from_gymnax("MyLake-v0", *gymnax.make("FrozenLake-misc"))
      >>> lake.features, lake.num_actions, lake.time_limit
      (Discrete(n=16, name='observation'), 4, 100)

      Catch's observation is an image; a derived state makes it a table row:

      >>> def observe(obs, state):  # ball row and column, paddle column
      ...     return (state.ball_y * 5 + state.ball_x) * 5 + state.paddle_x
      >>> catch = from_gymnax(
      ...     "MyCatch-v0", *gymnax.make("Catch-bsuite"),
      ...     observe=observe, features=Discrete(250, "ball and paddle"),
      ... )
      >>> catch.features.n, catch.num_actions
      (250, 3)
    """
    _check_environment(env_id, env)
    num_actions, continuous_action = _actions(
        env_id, env, params, num_actions, continuous_action
    )
    features, observe, bounds = _observations(
        env_id,
        env,
        params,
        observe=observe,
        features=features,
        obs_low=obs_low,
        obs_high=obs_high,
        names=feature_names,
    )
    time_limit = _time_limit(env_id, params, time_limit)
    threshold, window = _solve_rule(env_id, threshold, window)
    _check_model(env_id, model, features)
    _check_score(env_id, score)
    _check_episode_steps(env_id, episode_steps)
    _check_defaults(env_id, defaults)
    if not isinstance(restarts, bool):
        raise AdapterError(f"{env_id}: restarts={restarts!r} must be True or False")
    if not isinstance(rounds_alike, bool):
        raise AdapterError(
            f"{env_id}: rounds_alike={rounds_alike!r} must be True or False"
        )
    if optimal_actions is not None and not callable(optimal_actions):
        raise AdapterError(
            f"{env_id}: optimal_actions={optimal_actions!r} must be a function"
            " env_state -> bool (num_actions,), or None"
        )
    to_env_action = _env_action_fn(continuous_action, action_shape)
    reset = _reset_fn(env, params, observe)
    step = _step_fn(env, params, observe, to_env_action, time_limit)
    probe = _state_shapes(env, params)
    legal_actions = _legal_actions(env_id, probe, num_actions)
    _check_clock(env_id, probe, time_limit)
    return EnvAdapter(
        env_id=env_id,
        env=env,
        params=params,
        reset=reset,
        step=step,
        env_action=to_env_action,
        features=features,
        num_actions=int(num_actions),
        continuous_action=continuous_action,
        time_limit=time_limit,
        threshold=threshold,
        window=window,
        legal_actions=legal_actions,
        score=score,
        terminated=terminated,
        defaults=dict(defaults or {}),
        drawing=drawing,
        description=description,
        model=None if model is None else _eager_model(model),
        episode_steps=None if episode_steps is None else float(episode_steps),
        restarts=restarts,
        observation_bounds=bounds,
        optimal_actions=optimal_actions,
        rounds_alike=rounds_alike,
    )


def _eager_model(model: Callable[[EnvAdapter], Any]) -> Callable[[EnvAdapter], Any]:
    """``model``, built outside any trace even when first asked for inside
    one (``qjax.mdp`` in a jitted function): a model is NumPy tables read from
    the environment's steps, which a trace would turn into tracers (see
    ``qjax.envs._eager``)."""

    @functools.wraps(model)
    def built(adapter: EnvAdapter) -> Any:
        with eager():
            return model(adapter)

    return built


def _check_environment(env_id: str, env: Any) -> None:
    """Refuses an empty id, or an object without a gymnax Environment's methods.

    Raises:
      AdapterError: for an id that is not a non-empty string, or the first of
        ``reset_env``, ``step_env``, ``observation_space``, ``action_space``
        that ``env`` lacks.
    """
    if not isinstance(env_id, str) or not env_id:
        raise AdapterError(f"env_id={env_id!r} must be a non-empty string")
    for name in ("reset_env", "step_env", "observation_space", "action_space"):
        if not callable(getattr(env, name, None)):
            raise AdapterError(
                f"{env_id}: the environment has no {name}(); qjax needs a gymnax"
                " Environment (reset_env, step_env, observation_space,"
                " action_space)"
            )


def _actions(
    env_id: str,
    env: Any,
    params: Any,
    num_actions: int | None,
    continuous_action: tuple[float, float] | None,
) -> tuple[int, tuple[float, float] | None]:
    """The task's discrete actions, read from ``env.action_space(params)``.

    Args:
      env_id: the id to report in messages.
      env, params: the gymnax environment and its parameters.
      num_actions: the user's count (must match a Discrete space; the default
        number of values of a continuous one).
      continuous_action: the user's ``(low, high)`` of a continuous action.

    Returns:
      ``(num_actions, continuous_action)``: for Discrete actions, the space's
      ``n`` and None; for a one-dimensional Box, the count of evenly spaced
      values and their ``(low, high)`` (default: the Box's bounds).

    Raises:
      AdapterError: for any other action space, or options that contradict it.
    """
    import_gymnax()
    from gymnax.environments import spaces

    space = env.action_space(params)
    if isinstance(space, spaces.Discrete):
        return _discrete_actions(env_id, space, num_actions, continuous_action)
    if isinstance(space, spaces.Box):
        return _box_actions(env_id, space, num_actions, continuous_action)
    raise AdapterError(
        f"{env_id} cannot be tabulated: its action space is"
        f" {type(space).__name__}; qjax needs Discrete actions or a"
        " one-dimensional Box"
    )


def _discrete_actions(env_id, space, num_actions, continuous_action):
    """``(space.n, None)``, refusing a continuous range or a different count."""
    if continuous_action is not None:
        raise AdapterError(f"{env_id}: continuous_action given for Discrete actions")
    if num_actions is not None and num_actions != int(space.n):
        raise AdapterError(
            f"{env_id}: num_actions={num_actions} differs from the action space's"
            f" {int(space.n)}"
        )
    return int(space.n), None


def _box_actions(env_id, space, num_actions, continuous_action):
    """``(num_actions, (low, high))`` spread over a one-dimensional Box action."""
    shape = tuple(space.shape)
    if math.prod(shape) != 1:
        raise AdapterError(
            f"{env_id} cannot be tabulated: its action is a Box of shape {shape};"
            " qjax spreads discrete actions over a one-dimensional continuous"
            " action only"
        )
    if continuous_action is None:
        low = float(np.asarray(space.low).reshape(-1)[0])
        high = float(np.asarray(space.high).reshape(-1)[0])
        if not (math.isfinite(low) and math.isfinite(high)):
            raise AdapterError(
                f"{env_id}: the continuous action is unbounded; pass"
                " continuous_action=(low, high)"
            )
        continuous_action = (low, high)
    num_actions = _CONTINUOUS_ACTIONS if num_actions is None else num_actions
    return num_actions, continuous_action


def _observations(
    env_id: str,
    env: Any,
    params: Any,
    *,
    observe: Callable[[Any, Any], jax.Array] | None,
    features: Box | Discrete | None,
    obs_low: tuple[float, ...] | None,
    obs_high: tuple[float, ...] | None,
    names: tuple[str, ...] | None,
) -> tuple[Box | Discrete, Callable[[Any, Any], jax.Array], Any]:
    """How an observation becomes a table row: ``(features, observe,
    bounds)``.

    Without ``observe``, both are read from ``env.observation_space(params)``
    (:func:`_features_of_space`); with it, ``features`` must say what it
    produces. Either way the features are checked (:func:`_check_features`).
    ``bounds`` are the ``(low, high)`` the features are declared to stay
    within (``EnvAdapter.observation_bounds``): the Box space's own (not
    ``obs_low``/``obs_high``, which set the discretizer's), or a
    ``features=Box(...)``'s; None for Discrete features.

    Raises:
      AdapterError: for ``features`` without ``observe`` or ``observe``
        without ``features``, or features qjax cannot tabulate.
    """
    if observe is None:
        if features is not None:
            raise AdapterError(f"{env_id}: features given without observe")
        space = env.observation_space(params)
        features, observe = _features_of_space(env_id, space, obs_low, obs_high, names)
        bounds = _space_bounds(space) if isinstance(features, Box) else None
    elif not isinstance(features, Box | Discrete):
        raise AdapterError(
            f"{env_id}: observe needs features=qjax.envs.Box(...) or Discrete(n)"
        )
    else:
        bounds = (features.low, features.high) if isinstance(features, Box) else None
    _check_features(env_id, features)
    return features, observe, bounds


def _space_bounds(space: Any) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """A Box space's bounds, flat, infinite where a dimension is unbounded
    (gymnax marks one with float32's largest value)."""
    shape = tuple(space.shape)
    low, high = (
        np.broadcast_to(np.asarray(b, np.float64), shape).reshape(-1)
        for b in (space.low, space.high)
    )
    low = np.where(np.abs(low) < _UNBOUNDED, low, -np.inf)
    high = np.where(np.abs(high) < _UNBOUNDED, high, np.inf)
    return tuple(float(v) for v in low), tuple(float(v) for v in high)


def _time_limit(env_id: str, params: Any, time_limit: int | None | str) -> int | None:
    """The steps after which an episode is truncated, or None for no limit.

    ``"params"`` reads ``params.max_steps_in_episode`` (None where there is
    none).

    Raises:
      AdapterError: for a limit that is not an int in ``[1, 2**31 - 1]`` (the
        loop counts steps in int32).
    """
    if isinstance(time_limit, str) and time_limit == "params":
        limit = getattr(params, "max_steps_in_episode", None)
        time_limit = None if limit is None else int(limit)
    if time_limit is None:
        return None
    limit = as_int(time_limit)
    if limit is None or not 1 <= limit <= INT32_MAX:
        raise AdapterError(
            f"{env_id}: time_limit={time_limit!r} must be an integer in"
            f" [1, {INT32_MAX:,}] (the loop counts steps in int32), or None"
            " (no limit)"
        )
    return limit


def _solve_rule(env_id: str, threshold: Any, window: Any) -> tuple[float | None, int]:
    """The solve rule's threshold (a finite float or None) and window (an
    int >= 1: the episodes its average return spans).

    Raises:
      AdapterError: naming the argument, for any other value.
    """
    if threshold is not None:
        value = as_real(threshold)
        if value is None or not math.isfinite(value):
            raise AdapterError(
                f"{env_id}: threshold={threshold!r} must be a finite float, or None"
                " (no solve rule)"
            )
        threshold = value
    size = as_int(window)
    if size is None or size < 1:
        raise AdapterError(
            f"{env_id}: window={window!r} must be an integer >= 1 (the episodes"
            " whose average return the solve rule compares with threshold)"
        )
    return threshold, size


def _check_episode_steps(env_id: str, episode_steps: Any) -> None:
    """Refuses an ``episode_steps`` that is not a finite number >= 1."""
    if episode_steps is None:
        return
    if (
        isinstance(episode_steps, bool)
        or not isinstance(episode_steps, int | float | np.integer | np.floating)
        or not (np.isfinite(episode_steps) and episode_steps >= 1)
    ):
        raise AdapterError(
            f"{env_id}: episode_steps={episode_steps!r} must be a finite number >= 1"
            " (the mean episode length under random actions) or None"
        )


def _check_defaults(env_id: str, defaults: Any) -> None:
    """Refuses ``defaults`` that are not a mapping of field names (strings)."""
    if defaults is None:
        return
    if not isinstance(defaults, Mapping):
        raise AdapterError(
            f"{env_id}: defaults is a {type(defaults).__name__}; it must be a"
            " mapping of qjax.Config field names to values, or None"
        )
    odd = [k for k in defaults if not isinstance(k, str)]
    if odd:
        raise AdapterError(
            f"{env_id}: defaults has the key {odd[0]!r}; its keys must be"
            " qjax.Config field names"
        )


def _check_model(env_id: str, model: Any, features: Box | Discrete) -> None:
    """Refuses a model that is not a function, or one over Box features.

    An exact model has one MDP state per table row, so it needs Discrete rows.
    """
    if model is not None and not callable(model):
        raise AdapterError(
            f"{env_id}: model={model!r} must be a function adapter -> qjax.exact.MDP"
        )
    if model is not None and not isinstance(features, Discrete):
        raise AdapterError(
            f"{env_id}: a model needs Discrete features (one MDP state per table row)"
        )


def _check_score(env_id: str, score: str) -> None:
    """Refuses a score that is not one of ``SCORES``."""
    if score not in SCORES:
        raise AdapterError(f"{env_id}: score={score!r}; allowed: {', '.join(SCORES)}")


def _env_action_fn(
    continuous_action: tuple[float, float] | None, action_shape: tuple[int, ...]
) -> Callable[[jax.Array, int], jax.Array]:
    """``(action, count) -> the environment's action``, the adapter's ``env_action``.

    A discrete action in ``[0, count)`` is passed as it is, or for a
    continuous action becomes the ``action``-th of ``count`` evenly spaced
    values from ``low`` to ``high``; either is reshaped to ``action_shape``
    where one is given.
    """

    def to_env_action(action: jax.Array, count: int) -> jax.Array:
        if continuous_action is not None:
            low, high = continuous_action
            value = low + (high - low) * action.astype(jnp.float32) / (count - 1)
            return value.reshape(action_shape) if action_shape else value
        return action.reshape(action_shape) if action_shape else action

    return to_env_action


def _reset_fn(
    env: Any, params: Any, observe: Callable[[Any, Any], jax.Array]
) -> Callable[[jax.Array], tuple[jax.Array, Any]]:
    """``key -> (features, env_state)``, the adapter's ``reset``."""

    def reset(key: jax.Array) -> tuple[jax.Array, Any]:
        obs, env_state = env.reset_env(key, params)
        # gymnax starts the clock at a Python 0 (a weakly typed number): make
        # it a plain int32 (float32 for a float clock, as gymnax's bandits
        # keep), so loop states saved to NumPy and loaded back have the same
        # types and reuse the compiled functions.
        if hasattr(env_state, "time"):
            env_state = env_state.replace(time=_strong(env_state.time))
        return observe(obs, env_state), env_state

    return reset


def _step_fn(
    env: Any,
    params: Any,
    observe: Callable[[Any, Any], jax.Array],
    to_env_action: Callable[[jax.Array, int], jax.Array],
    time_limit: int | None,
) -> Callable[..., tuple[jax.Array, Any, jax.Array, jax.Array, jax.Array]]:
    """The adapter's ``step``: ``(key, env_state, action, count) -> (features,
    env_state, reward, terminated, truncated)``, truncated at ``time_limit``."""

    def step(key: jax.Array, env_state: Any, action: jax.Array, count: int):
        # gymnax's step_env is the bare dynamics; the time limit is checked
        # here so that termination and truncation stay apart (gymnax's step
        # would also reset the environment).
        obs, env_state, reward, terminated, _ = env.step_env(
            key, env_state, to_env_action(action, count), params
        )
        if time_limit is None:
            truncated = jnp.bool_(False)
        else:
            truncated = env_state.time >= time_limit
        reward = jnp.asarray(reward, jnp.float32).reshape(())
        terminated = jnp.asarray(terminated).reshape(())
        return observe(obs, env_state), env_state, reward, terminated, truncated

    return step


def _state_shapes(env: Any, params: Any) -> Any:
    """The environment state's shapes and dtypes, traced from ``reset_env``."""
    return jax.eval_shape(lambda k: env.reset_env(k, params), jax.random.key(0))[1]


def _legal_actions(
    env_id: str, probe: Any, num_actions: int
) -> Callable[[Any], jax.Array] | None:
    """The adapter's ``legal_actions``: the state's ``legal_action_mask``, if any.

    Args:
      env_id: the id to report in messages.
      probe: the environment state's shapes (:func:`_state_shapes`).
      num_actions: the task's number of discrete actions.

    Returns:
      ``env_state -> env_state.legal_action_mask`` (pgx's convention) where
      the state has that field, else None.

    Raises:
      AdapterError: for a mask that is not bool ``(num_actions,)``.
    """
    if not hasattr(probe, "legal_action_mask"):
        return None
    mask = probe.legal_action_mask
    if tuple(mask.shape) != (num_actions,) or mask.dtype != jnp.bool_:
        raise AdapterError(
            f"{env_id}: legal_action_mask has shape {tuple(mask.shape)} and dtype"
            f" {mask.dtype}; expected bool ({num_actions},), one flag per action"
        )
    return _legal_action_mask


def _legal_action_mask(env_state: Any) -> jax.Array:
    """The actions allowed now, as the environment state carries them."""
    return env_state.legal_action_mask


def _check_clock(env_id: str, probe: Any, time_limit: int | None) -> None:
    """Refuses a time limit for a state without a ``time`` step counter."""
    if not hasattr(probe, "time") and time_limit is not None:
        raise AdapterError(
            f"{env_id}: the environment state has no time field, so the time limit"
            f" {time_limit} cannot be checked; give the state a step counter"
        )


def _strong(time: Any) -> jax.Array:
    """A clock as a strongly typed scalar of its own kind (int32 or float32)."""
    array = jnp.asarray(time)
    if jnp.issubdtype(array.dtype, jnp.floating):
        return array.astype(jnp.float32)
    return array.astype(jnp.int32)


def _observation(obs, env_state) -> jax.Array:
    """A Box observation as the float32 feature vector."""
    del env_state
    return jnp.asarray(obs, jnp.float32)


def _discrete_observation(obs, env_state) -> jax.Array:
    """A Discrete observation as the int32 table row."""
    del env_state
    return jnp.asarray(obs, jnp.int32).reshape(())


def _features_of_space(env_id, space, obs_low, obs_high, names):
    """``(features, observe)`` read from an observation space.

    A ``spaces.Discrete`` observation is the table row itself; a
    ``spaces.Box`` of at most ``MAX_BOX_FEATURES`` numbers is a feature
    vector, with the Box's bounds unless ``obs_low``/``obs_high`` are given,
    and ``names`` (default ``x0, x1, ...``).

    Raises:
      AdapterError: for any other space, an image or a longer vector, bounds
        of the wrong length, or an unbounded dimension.
    """
    import_gymnax()
    from gymnax.environments import spaces

    if isinstance(space, spaces.Discrete):
        return Discrete(int(space.n), "observation"), _discrete_observation
    if not isinstance(space, spaces.Box):
        raise AdapterError(
            f"{env_id} cannot be tabulated: its observation space is"
            f" {type(space).__name__}; qjax needs Discrete or a low-dimensional Box"
        )
    shape = tuple(space.shape)
    size = math.prod(shape)
    if len(shape) > 1 or size > MAX_BOX_FEATURES:
        what = "an image" if len(shape) >= 2 else "a vector"
        raise AdapterError(
            f"{env_id} cannot be tabulated: its observation is {what} of shape"
            f" {shape} ({size} numbers); a table needs at most {MAX_BOX_FEATURES}"
            " features (give observe= and features= for a derived state)"
        )
    low = np.broadcast_to(np.asarray(space.low, np.float64), shape).reshape(-1)
    high = np.broadcast_to(np.asarray(space.high, np.float64), shape).reshape(-1)
    low = _bounds(env_id, "obs_low", obs_low, low)
    high = _bounds(env_id, "obs_high", obs_high, high)
    if len(low) != size or len(high) != size:
        raise AdapterError(f"{env_id}: obs_low and obs_high need {size} values each")
    # gymnax marks an unbounded dimension with float32's largest value.
    unbounded = [
        i for i in range(size) if not max(abs(low[i]), abs(high[i])) < _UNBOUNDED
    ]
    if unbounded:
        raise AdapterError(
            f"{env_id}: observation dimension(s) {unbounded} are unbounded; pass"
            " obs_low and obs_high to discretize them"
        )
    names = tuple(names) if names is not None else tuple(f"x{i}" for i in range(size))
    return Box(low, high, names), _observation


def _bounds(env_id: str, name: str, given: Any, space: np.ndarray) -> tuple:
    """``given`` bounds (or the space's) as a tuple of floats.

    Raises:
      AdapterError: naming ``name``, for a value that is not a sequence of
        numbers.
    """
    if given is None:
        return tuple(float(v) for v in space)
    if isinstance(given, np.ndarray | jax.Array) and np.ndim(given) == 1:
        given = list(np.asarray(given))
    values = [as_real(v) for v in given] if isinstance(given, list | tuple) else None
    if values is None or None in values:
        raise AdapterError(
            f"{env_id}: {name}={given!r} must be a sequence of numbers, one per"
            " observation dimension"
        )
    return tuple(values)


def _check_features(env_id: str, features: Box | Discrete) -> None:
    """Refuses features a table cannot hold.

    Raises:
      AdapterError: for a Discrete of other than 1 to ``MAX_ROWS`` rows, or a
        Box of other than 1 to ``MAX_BOX_FEATURES`` features, of mismatched
        lengths, or with bounds not finite with ``low < high``.
    """
    if isinstance(features, Discrete):
        if not isinstance(features.n, int) or not 1 <= features.n <= MAX_ROWS:
            raise AdapterError(
                f"{env_id}: Discrete(n={features.n!r}) needs 1 <= n <= {MAX_ROWS}"
            )
        return
    if not 1 <= features.dim <= MAX_BOX_FEATURES:
        raise AdapterError(
            f"{env_id}: a Box of {features.dim} features; allowed 1 to"
            f" {MAX_BOX_FEATURES}"
        )
    if len(features.high) != features.dim or len(features.names) != features.dim:
        raise AdapterError(f"{env_id}: Box low, high and names differ in length")
    for i, (lo, hi) in enumerate(zip(features.low, features.high, strict=True)):
        if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
            raise AdapterError(
                f"{env_id}: feature {i} has bounds [{lo}, {hi}]; they must be finite"
                " with low < high"
            )

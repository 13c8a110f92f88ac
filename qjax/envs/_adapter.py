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

:func:`from_gymnax` builds an adapter from any gymnax ``Environment`` and its
parameters; the built-in tasks and :func:`qjax.register_env` both use it.

Reference: gymnax (Lange, 2022), ``gymnax/environments/environment.py``.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

# A Box observation with more features than this is too many to tile.
MAX_BOX_FEATURES = 6
# A Discrete observation (or derived state) with more rows than this is refused.
MAX_ROWS = 1 << 20
SCORES = ("length", "return", "success")
# A Box bound this large (or infinite) means the dimension is unbounded.
_UNBOUNDED = 1e30


class Box(NamedTuple):
    """Continuous features, cut into buckets by the article's discretizer.

    Attributes:
      low: default lower bound of each feature (finite).
      high: default upper bound of each feature (finite, above ``low``).
      names: what each feature is.
    """

    low: tuple[float, ...]
    high: tuple[float, ...]
    names: tuple[str, ...]

    @property
    def dim(self) -> int:
        return len(self.low)


class Discrete(NamedTuple):
    """A finite set of states: the feature *is* the table row, in ``[0, n)``.

    Attributes:
      n: number of rows.
      name: what a row stands for (e.g. ``"cell of the 4x4 map"``).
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

    @property
    def obs_dim(self) -> int:
        """Features the discretizer sees (1 for a Discrete task: the row)."""
        return self.features.dim if isinstance(self.features, Box) else 1

    @property
    def max_steps(self) -> int | None:
        """The time limit (an alias kept for the classic-control code)."""
        return self.time_limit


def _strong(time: Any) -> jax.Array:
    """A clock as a strongly typed scalar of its own kind (int32 or float32)."""
    array = jnp.asarray(time)
    if jnp.issubdtype(array.dtype, jnp.floating):
        return array.astype(jnp.float32)
    return array.astype(jnp.int32)


def _observation(obs, env_state) -> jax.Array:
    del env_state
    return jnp.asarray(obs, jnp.float32)


def _discrete_observation(obs, env_state) -> jax.Array:
    del env_state
    return jnp.asarray(obs, jnp.int32).reshape(())


class AdapterError(ValueError):
    """The environment cannot be used by qjax; the message says why."""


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
      action_shape: the shape the environment wants each action in (``(1,)``
        for Gymnasium's functional CliffWalking).
      model: ``adapter -> qjax.exact.MDP``, the exact finite model (for
        :func:`qjax.mdp`, :func:`qjax.optimum` and exact scores), e.g. built
        with :func:`qjax.envs.tabulate`; called when first asked for.

    Returns:
      An :class:`EnvAdapter`.

    Raises:
      AdapterError: (a ``ValueError``) naming what qjax cannot use: an image
        or many-dimensional observation, an unbounded Box without bounds, an
        action space that is neither Discrete nor a one-dimensional Box.
    """
    from gymnax.environments import spaces

    if not isinstance(env_id, str) or not env_id:
        raise AdapterError(f"env_id={env_id!r} must be a non-empty string")
    for name in ("reset_env", "step_env", "observation_space", "action_space"):
        if not callable(getattr(env, name, None)):
            raise AdapterError(
                f"{env_id}: the environment has no {name}(); qjax needs a gymnax"
                " Environment (reset_env, step_env, observation_space,"
                " action_space)"
            )

    # --- actions
    action_space = env.action_space(params)
    if isinstance(action_space, spaces.Discrete):
        if continuous_action is not None:
            raise AdapterError(
                f"{env_id}: continuous_action given for Discrete actions"
            )
        if num_actions is not None and num_actions != int(action_space.n):
            raise AdapterError(
                f"{env_id}: num_actions={num_actions} differs from the action space's"
                f" {int(action_space.n)}"
            )
        num_actions = int(action_space.n)
    elif isinstance(action_space, spaces.Box):
        shape = tuple(action_space.shape)
        if math.prod(shape) != 1:
            raise AdapterError(
                f"{env_id} cannot be tabulated: its action is a Box of shape {shape};"
                " qjax spreads discrete actions over a one-dimensional continuous"
                " action only"
            )
        if continuous_action is None:
            low = float(np.asarray(action_space.low).reshape(-1)[0])
            high = float(np.asarray(action_space.high).reshape(-1)[0])
            if not (math.isfinite(low) and math.isfinite(high)):
                raise AdapterError(
                    f"{env_id}: the continuous action is unbounded; pass"
                    " continuous_action=(low, high)"
                )
            continuous_action = (low, high)
        num_actions = 5 if num_actions is None else num_actions
    else:
        raise AdapterError(
            f"{env_id} cannot be tabulated: its action space is"
            f" {type(action_space).__name__}; qjax needs Discrete actions or a"
            " one-dimensional Box"
        )

    # --- observations -> table rows
    if observe is None:
        if features is not None:
            raise AdapterError(f"{env_id}: features given without observe")
        features, observe = _features_of_space(
            env_id, env.observation_space(params), obs_low, obs_high, feature_names
        )
    elif not isinstance(features, Box | Discrete):
        raise AdapterError(
            f"{env_id}: observe needs features=qjax.envs.Box(...) or Discrete(n)"
        )
    _check_features(env_id, features)

    # --- time limit
    if time_limit == "params":
        limit = getattr(params, "max_steps_in_episode", None)
        time_limit = None if limit is None else int(limit)
    if time_limit is not None and (not isinstance(time_limit, int) or time_limit < 1):
        raise AdapterError(f"{env_id}: time_limit={time_limit!r} must be an int >= 1")
    if model is not None and not callable(model):
        raise AdapterError(
            f"{env_id}: model={model!r} must be a function adapter -> qjax.exact.MDP"
        )
    if model is not None and not isinstance(features, Discrete):
        raise AdapterError(
            f"{env_id}: a model needs Discrete features (one MDP state per table row)"
        )
    if score not in SCORES:
        raise AdapterError(f"{env_id}: score={score!r}; allowed: {', '.join(SCORES)}")

    def to_env_action(action: jax.Array, count: int) -> jax.Array:
        if continuous_action is not None:
            low, high = continuous_action
            value = low + (high - low) * action.astype(jnp.float32) / (count - 1)
            return value.reshape(action_shape) if action_shape else value
        return action.reshape(action_shape) if action_shape else action

    def reset(key: jax.Array) -> tuple[jax.Array, Any]:
        obs, env_state = env.reset_env(key, params)
        # gymnax starts the clock at a Python 0 (a weakly typed number): make
        # it a plain int32 (float32 for a float clock, as gymnax's bandits
        # keep), so loop states saved to NumPy and loaded back have the same
        # types and reuse the compiled functions.
        if hasattr(env_state, "time"):
            env_state = env_state.replace(time=_strong(env_state.time))
        return observe(obs, env_state), env_state

    def step(key: jax.Array, env_state: Any, action: jax.Array, count: int):
        # gymnax's step_env is the bare dynamics; the time limit is checked
        # here so that termination and truncation stay apart (gymnax's step
        # would also reset the environment).
        obs, env_state, reward, terminated_, _ = env.step_env(
            key, env_state, to_env_action(action, count), params
        )
        if time_limit is None:
            truncated = jnp.bool_(False)
        else:
            truncated = env_state.time >= time_limit
        reward = jnp.asarray(reward, jnp.float32).reshape(())
        terminated_ = jnp.asarray(terminated_).reshape(())
        return observe(obs, env_state), env_state, reward, terminated_, truncated

    legal_actions = None
    probe = jax.eval_shape(lambda k: env.reset_env(k, params), jax.random.key(0))[1]
    if hasattr(probe, "legal_action_mask"):
        mask = probe.legal_action_mask
        if tuple(mask.shape) != (num_actions,) or mask.dtype != jnp.bool_:
            raise AdapterError(
                f"{env_id}: legal_action_mask has shape {tuple(mask.shape)} and dtype"
                f" {mask.dtype}; expected bool ({num_actions},), one flag per action"
            )

        def legal_actions(env_state):
            return env_state.legal_action_mask

    if not hasattr(probe, "time") and time_limit is not None:
        raise AdapterError(
            f"{env_id}: the environment state has no time field, so the time limit"
            f" {time_limit} cannot be checked; give the state a step counter"
        )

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
        threshold=None if threshold is None else float(threshold),
        window=int(window),
        legal_actions=legal_actions,
        score=score,
        terminated=terminated,
        defaults=dict(defaults or {}),
        drawing=drawing,
        description=description,
        model=model,
    )


def _features_of_space(env_id, space, obs_low, obs_high, names):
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
    low = tuple(float(v) for v in (obs_low if obs_low is not None else low))
    high = tuple(float(v) for v in (obs_high if obs_high is not None else high))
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


def _check_features(env_id: str, features: Box | Discrete) -> None:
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

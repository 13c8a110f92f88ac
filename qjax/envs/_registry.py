"""The registry of environments: ``env_id -> EnvAdapter``, gymnax-style.

Built-in tasks are registered by name with a factory that runs on first use
(importing gymnax or Gymnasium starts JAX's backend, which ``import qjax``
must not do; see :func:`qjax.use_cpu_cores`). :func:`qjax.register_env`
adds a user's gymnax environment and checks it at once (:func:`prepare_env`
here, then its defaults against the Config, then :func:`add_env`): an
environment qjax cannot use is refused at registration, with the reason.
Ids that are known but cannot be tabulated (MinAtar's images) are refused
with the reason too.

Reference: gymnax ``registration.py`` (``make`` and ``registered_envs``).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from qjax.envs._adapter import AdapterError, EnvAdapter
from qjax.envs._eager import eager
from qjax.envs._from_gymnax import from_gymnax
from qjax.envs._probe import (
    check_random_walk,
    mark_walked,
    mean_episode_steps,
    walk_once,
)

_FACTORIES: dict[str, Callable[[], EnvAdapter]] = {}
# Known ids that a table cannot hold, with the reason.
_REFUSED: dict[str, str] = {}


def prepare_env(
    env_id: str, make: Callable[[], tuple[Any, Any]], **options: Any
) -> EnvAdapter:
    """The checked adapter of a new task, not yet stored (see
    :func:`qjax.register_env`, which also checks its ``defaults`` against
    :class:`~qjax.Config` and then calls :func:`add_env`).

    The environment is built once (``make()``), adapted with
    :func:`from_gymnax` and walked at random to check it; for a task whose
    random episodes are short, the walk also sets ``episode_steps``.

    Args:
      env_id: the new id, a non-empty string not yet registered.
      make: a function of no arguments returning ``(env, env_params)`` of a
        gymnax ``Environment`` (as ``gymnax.make`` does).
      **options: keyword arguments of :func:`from_gymnax` (``observe``,
        ``features``, ``threshold``, ``time_limit``, ...).

    Returns:
      The checked :class:`EnvAdapter` (not registered: see :func:`add_env`).

    Raises:
      ValueError: for a duplicate id, a ``make`` that is not callable or does
        not return ``(env, env_params)``, or an environment qjax cannot use
        (the message says why), including one whose random walk leaves its
        declared space or pays a non-finite reward.

    Example:
      >>> import gymnax, qjax
      >>> make = lambda: gymnax.make("FrozenLake-misc")
      >>> adapter = qjax.envs.prepare_env("DocLake-v0", make)
      >>> adapter.features.n, qjax.envs.is_registered("DocLake-v0")
      (16, False)
    """
    if not isinstance(env_id, str) or not env_id:
        raise ValueError(f"register_env: env_id={env_id!r} must be a non-empty string")
    _check_new(env_id)
    if not callable(make):
        raise ValueError(f"register_env: make={make!r} must be a callable")
    with eager():
        made = make()
    if not (isinstance(made, tuple) and len(made) == 2):
        raise ValueError(
            f"register_env({env_id!r}): make() returned {type(made).__name__}; it must"
            " return (env, env_params) of a gymnax Environment"
        )
    try:
        with eager():  # the random walk too: it reads its steps as NumPy
            adapter = from_gymnax(env_id, *made, **options)
            walk = check_random_walk(adapter)
        if adapter.episode_steps is None:  # short episodes: more starts per chunk
            adapter = adapter._replace(episode_steps=mean_episode_steps(walk))
    except TypeError as error:  # an unknown option
        raise ValueError(f"register_env({env_id!r}): {error}") from None
    except AdapterError as error:
        raise ValueError(f"register_env refused {env_id!r}: {error}") from None
    mark_walked(adapter)  # add_env and every Config of it need not walk again
    return adapter


def _check_new(env_id: str) -> None:
    registered_envs()  # the built-in ids first, so that none is taken
    if env_id in _FACTORIES or env_id in _REFUSED:
        raise ValueError(
            f"register_env: env_id={env_id!r} is already registered; pick another id"
        )


def add_env(env_id: str, adapter: EnvAdapter) -> EnvAdapter:
    """Stores a prepared adapter under ``env_id`` (a new id).

    The task is walked at random first, unless it was (``register_env``'s,
    or a finite task checked on its table): see :func:`prepare_env`.

    Args:
      env_id: the new id, a string not yet registered.
      adapter: the task's :class:`EnvAdapter` (from :func:`prepare_env`,
        :func:`from_gymnax` or :func:`from_mdp`).

    Returns:
      ``adapter``, which :func:`env_adapter` now returns for ``env_id``.

    Raises:
      ValueError: for an id that is taken, a value that is not an
        :class:`EnvAdapter`, or a task whose random walk leaves its declared
        space or pays a non-finite reward (the message names the step and the
        value).

    Example:
      >>> import gymnax, qjax
      >>> make = lambda: gymnax.make("FrozenLake-misc")
      >>> adapter = qjax.envs.prepare_env("DocLake-v0", make)
      >>> qjax.envs.add_env("DocLake-v0", adapter) is adapter
      True
      >>> qjax.envs.env_adapter("DocLake-v0") is adapter
      True
      >>> qjax.envs.unregister_env("DocLake-v0")
    """
    _check_new(env_id)
    if not isinstance(adapter, EnvAdapter):
        raise ValueError(
            f"add_env({env_id!r}): adapter={type(adapter).__name__} must be a"
            " qjax.envs.EnvAdapter (qjax.envs.from_gymnax builds one)"
        )
    try:
        walk_once(adapter)
    except AdapterError as error:
        raise ValueError(f"add_env refused {env_id!r}: {error}") from None
    _FACTORIES[env_id] = lambda: adapter
    _ADAPTERS[env_id] = adapter
    return adapter


def unregister_env(env_id: str) -> None:
    """Removes an id added with :func:`qjax.register_env` (built-ins stay).

    Args:
      env_id: an id added with :func:`qjax.register_env` or :func:`add_env`.

    Raises:
      ValueError: for an id that is not registered, or a built-in one.

    Example:
      >>> import gymnax, qjax
      >>> _ = qjax.register_env("DocLake-v0", lambda: gymnax.make("FrozenLake-misc"))
      >>> qjax.envs.unregister_env("DocLake-v0")
      >>> qjax.envs.is_registered("DocLake-v0")
      False
    """
    registered_envs()
    if env_id not in _FACTORIES:
        raise ValueError(f"unregister_env: env_id={env_id!r} is not registered")
    if env_id in _BUILTIN:
        raise ValueError(f"unregister_env: {env_id!r} is built in")
    del _FACTORIES[env_id]
    _ADAPTERS.pop(env_id, None)


def registered_envs() -> tuple[str, ...]:
    """The ids :func:`env_adapter` accepts (built-in first, then the user's).

    Returns:
      A tuple of str, in registration order.

    Example:
      >>> import qjax
      >>> qjax.registered_envs()[:3]
      ('CartPole-v0', 'CartPole-v1', 'MountainCar-v0')
      >>> "FrozenLake-v1" in qjax.registered_envs()
      True
    """
    _load_builtins()
    return tuple(_FACTORIES)


# Adapters built so far: each is built once, so that every Config of a task
# shares its functions (and so its compiled programs).
_ADAPTERS: dict[str, EnvAdapter] = {}


def env_adapter(env_id: str) -> EnvAdapter:
    """The :class:`~qjax.envs.EnvAdapter` of a registered ``env_id``.

    Built on first use and kept, so every call (and every
    :class:`~qjax.Config` of the id) gets the same adapter, and shares its
    compiled programs.

    Args:
      env_id: one of :func:`registered_envs`.

    Returns:
      The task's :class:`~qjax.envs.EnvAdapter`.

    Raises:
      ValueError: for an unknown id, or one that cannot be tabulated (why).

    Example:
      >>> import qjax
      >>> lake = qjax.envs.env_adapter("FrozenLake-v1")
      >>> lake.env_id, lake.features.n, lake is qjax.envs.env_adapter("FrozenLake-v1")
      ('FrozenLake-v1', 16, True)
    """
    ids = registered_envs()
    if env_id in _REFUSED:
        raise ValueError(f"env_id={env_id!r} cannot be tabulated: {_REFUSED[env_id]}")
    if not isinstance(env_id, str) or env_id not in _FACTORIES:
        raise ValueError(
            f"env_id={env_id!r} is not registered; registered: {', '.join(ids)}"
            " (qjax.register_env adds one)"
        )
    if env_id not in _ADAPTERS:
        # Built outside any trace, even when first asked for inside one.
        with eager():
            adapter = _FACTORIES[env_id]()
        if env_id in _BUILTIN:
            mark_walked(adapter)  # the suite checks every built-in task
        _ADAPTERS[env_id] = adapter
    return _ADAPTERS[env_id]


def as_adapter(env: Any, where: str | None = None) -> EnvAdapter:
    """A task as a value: ``env`` itself if it is an :class:`EnvAdapter`, a
    :class:`~qjax.Config`'s task (its ``env``, already resolved), else the
    adapter of the registered id ``env``.

    What the public functions that take a task call, once, at the edge; the
    code below them passes the adapter on.

    Args:
      env: an :class:`EnvAdapter`, a :class:`~qjax.Config`, or a registered id.
      where: the caller's name, which starts the messages.

    Returns:
      The :class:`EnvAdapter`.

    Raises:
      ValueError: for an unknown id, one that cannot be tabulated (why), or
        a value that is none of the three.

    Example:
      >>> import qjax
      >>> lake = qjax.envs.as_adapter("FrozenLake-v1")
      >>> qjax.envs.as_adapter(qjax.Config(env_id="FrozenLake-v1")) is lake
      True
      >>> qjax.envs.as_adapter(lake) is lake
      True
    """
    if isinstance(env, EnvAdapter):
        return env
    # A Config (qjax._config, a layer above this one) holds its resolved task.
    held = getattr(env, "env", None)
    if isinstance(held, EnvAdapter):
        return held
    prefix = "" if where is None else f"{where}: "
    if not isinstance(env, str):
        raise ValueError(
            f"{prefix}env={env!r} must be a qjax.Config, a qjax.envs.EnvAdapter"
            " or a registered id (a str)"
        )
    try:
        return env_adapter(env)
    except ValueError as error:
        raise ValueError(f"{prefix}{error}") from None


def is_registered(env_id: Any) -> bool:
    """Whether ``env_id`` is a registered id (built-in or the user's).

    Args:
      env_id: any value; only a str can be registered.

    Returns:
      bool: True if :func:`env_adapter` knows ``env_id`` (an id known but
      refused, such as MinAtar's, is not registered).

    Example:
      >>> import qjax
      >>> qjax.envs.is_registered("CartPole-v0"), qjax.envs.is_registered(0)
      (True, False)
    """
    registered_envs()
    return isinstance(env_id, str) and env_id in _FACTORIES


def is_builtin_adapter(adapter: Any) -> bool:
    """Whether ``adapter`` is the adapter of a built-in id, as
    :func:`env_adapter` built it (not a user's, nor one built by hand)."""
    env_id = getattr(adapter, "env_id", None)
    return env_id in _BUILTIN and _ADAPTERS.get(env_id) is adapter


# The built-in ids, once loaded: they cannot be removed.
_BUILTIN: set[str] = set()


def _load_builtins() -> None:
    """Registers the built-in tasks (``_builtin``'s lists), once, on first use.

    Imported here, not at the top: the families import gymnax, which starts
    JAX's backend (see :func:`qjax.use_cpu_cores`).
    """
    if _BUILTIN:
        return
    # Eager even under a trace: importing the families imports gymnax and
    # Gymnasium, whose modules build jnp constants (gymnax's FrozenLake
    # directions) that a trace would turn into tracers for good.
    with eager():
        from qjax.envs import _builtin

    _FACTORIES.update(_builtin.BUILTINS)
    _REFUSED.update(_builtin.REFUSED)
    _BUILTIN.update(_builtin.BUILTINS)

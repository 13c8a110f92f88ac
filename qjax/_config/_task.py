"""The task: the environment a config trains on, and how it sets the rest.

The task is a value, an :class:`~qjax.envs.EnvAdapter`: ``Config(env=...)``,
or looked up once, here, from a registered ``env_id``. Its defaults (the
table of ``qjax/_defaults.py`` for a built-in task, the ``defaults`` given to
``register_env`` for a user's) fill every field left at
:data:`~qjax.TASK_DEFAULT`; the article's values fill the rest. The task also
fixes the time limit (``time_limit`` re-times it), the actions, what a
terminal state bootstraps (``bootstrap``) and the discount.
"""

from __future__ import annotations

import dataclasses
from typing import Any

from qjax._checks import is_int
from qjax._config._fields import TASK_DEFAULT, check_leaf, same
from qjax._defaults import task_defaults
from qjax._memory import INT32_MAX
from qjax.envs import AdapterError, Discrete, EnvAdapter, env_adapter
from qjax.envs._probe import walk_once

BOOTSTRAP_MODES = ("article", "textbook")

DOCS = {
    "env_id": "task: a registered id (qjax.registered_envs()); CartPole-v0 is the"
    " article's (200 steps, solved at 195)",
    "env": "the task itself, a qjax.envs.EnvAdapter (registered or not); None:"
    " the registered task env_id names",
    "time_limit": "the task's time limit: steps after which its environment"
    " truncates an episode (MountainCar-v0's 200; Sutton & Barto lift it);"
    " default: the task's own; an int replaces it; None lifts it (then"
    " max_time_steps or max_total_steps must bound an episode). A"
    " max_time_steps the task's defaults set to its own limit follows the one"
    " given",
    "bootstrap": "'article': bootstrap from every next state, terminal ones"
    " included; 'textbook': no bootstrap after termination, bootstrap after"
    " truncation",
    "num_actions": "number of discrete actions; None: the task's own (a"
    " continuous action, as Pendulum-v1's torque, accepts any count >= 2, evenly"
    " spaced)",
    "discount": "discount factor gamma, in [0, 1]",
}


def resolve_task(config: Any, article_env_id: str) -> EnvAdapter:
    """The task's adapter: ``env`` itself, or the registered ``env_id``'s."""
    env_id, adapter = config.env_id, config.env
    if adapter is not None:
        if not isinstance(adapter, EnvAdapter):
            raise ValueError(
                f"Config.env={type(adapter).__name__} must be a qjax.envs.EnvAdapter"
                " (qjax.envs.from_gymnax builds one) or None"
            )
        if env_id is not TASK_DEFAULT and env_id != adapter.env_id:
            raise ValueError(
                f"Config.env_id={env_id!r} differs from Config.env's task"
                f" {adapter.env_id!r}; give one of them"
            )
        check_walked(adapter, "Config.env")
    else:
        env_id = article_env_id if env_id is TASK_DEFAULT else env_id
        if not isinstance(env_id, str):
            raise ValueError(
                f"Config.env_id={env_id!r} must be a registered id (a str)"
            )
        try:
            adapter = env_adapter(env_id)
        except ValueError as error:
            raise ValueError(f"Config.{error}") from None
    object.__setattr__(config, "env_id", adapter.env_id)
    object.__setattr__(config, "env", adapter)
    return adapter


def check_walked(adapter: EnvAdapter, where: str) -> None:
    """Walks a task that has not been walked at random yet, once (not under a
    trace: then at its first use outside one; see ``qjax.envs._probe``).

    Raises:
      ValueError: starting with ``where``, naming the step and the value, if
        the walk leaves the task's declared space or pays a non-finite reward.
    """
    try:
        walk_once(adapter)
    except AdapterError as error:
        raise ValueError(f"{where}: {error}") from None


def resolve_defaults(config: Any) -> EnvAdapter:
    """Resolves the task once and fills the fields left at TASK_DEFAULT with
    the task's defaults, else the article's (each field's ``article``
    metadata); returns the task's adapter."""
    fields = [f for f in dataclasses.fields(config) if f.init]
    article = {f.name: f.metadata["article"] for f in fields}
    adapter = resolve_task(config, article["env_id"])
    env_id = adapter.env_id
    defaults = task_defaults(env_id, adapter.defaults)
    unknown = set(defaults) - set(article)
    if unknown:
        raise ValueError(
            f"Config.env_id={env_id!r}: the task's defaults name unknown fields"
            f" {sorted(unknown)}"
        )
    own = adapter if adapter.retimed_from is None else adapter.retimed_from
    given_limit = config.time_limit is not TASK_DEFAULT and not same(
        config.time_limit, own.time_limit
    )
    for name in article:
        if getattr(config, name) is TASK_DEFAULT:
            value = defaults.get(name, article[name])
            discrete = isinstance(adapter.features, Discrete)
            if name == "buckets" and discrete and name not in defaults:
                value = (adapter.features.n,)
            if name == "time_limit" and name not in defaults:
                value = adapter.time_limit  # the task's, re-timed or not
            if (
                name == "max_time_steps"
                and given_limit
                and "max_time_steps" in defaults
            ):
                # A task default that restates the task's own limit
                # (MountainCar's 200) is the limit: it gives way to the one
                # given, which then bounds the episode.
                if value == own.time_limit:
                    value = None
            object.__setattr__(config, name, value)
    return adapter


def resolve_time_limit(config: Any, adapter: EnvAdapter) -> EnvAdapter:
    """The task with ``config.time_limit`` (the task itself for its own limit),
    held as ``config.env``."""
    limit = config.time_limit
    if limit is not None and (not is_int(limit) or limit < 1 or limit > INT32_MAX):
        raise ValueError(
            f"Config.time_limit={limit!r} must be an integer in [1, {INT32_MAX:,}],"
            f" or None (no time limit); the task's own is {adapter.time_limit!r}"
        )
    limit = None if limit is None else int(limit)
    try:
        adapter = adapter.with_time_limit(limit)
    except ValueError as error:
        raise ValueError(f"Config.time_limit={limit!r}: {error}") from None
    object.__setattr__(config, "time_limit", limit)
    object.__setattr__(config, "env", adapter)
    return adapter


def validate(config: Any, spec: EnvAdapter) -> None:
    """The bootstrap rule, and the number of actions for the task."""
    if not (isinstance(config.bootstrap, str) and config.bootstrap in BOOTSTRAP_MODES):
        raise ValueError(
            f"Config.bootstrap={config.bootstrap!r} is not supported; allowed:"
            f" {', '.join(repr(m) for m in BOOTSTRAP_MODES)}"
        )
    if config.num_actions is None:
        object.__setattr__(config, "num_actions", spec.num_actions)
    elif not is_int(config.num_actions) or (
        config.num_actions < 2
        if spec.continuous_action
        else config.num_actions != spec.num_actions
    ):
        allowed = (
            "an integer >= 2 (torques evenly spaced over the torque range)"
            if spec.continuous_action
            else f"{spec.num_actions} (the task's discrete actions) or None"
        )
        raise ValueError(
            f"Config.num_actions={config.num_actions!r} is not allowed for"
            f" {config.env_id}; allowed: {allowed}"
        )
    object.__setattr__(config, "num_actions", int(config.num_actions))


def validate_discount(config: Any) -> None:
    check_leaf("discount", config.discount, lambda v: (v >= 0) & (v <= 1), "in [0, 1]")

"""The training configuration: an immutable, validated pytree.

Fields that fix array shapes or loop lengths are *static*: they live in the
pytree's tree definition, so changing one recompiles. Float hyperparameters are
*leaves*: ``jax.vmap`` can sweep them, e.g. over a stacked batch of configs
built with :func:`stack_configs`.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Sequence
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from qjax._checks import as_real
from qjax._checks import is_int as _is_int
from qjax._debug import debug_checks_enabled
from qjax._defaults import task_defaults
from qjax._memory import INT32_MAX, format_bytes, memory_limit
from qjax.algorithms import TIE_BREAKS, Algorithm
from qjax.algorithms import algorithm as _algorithm
from qjax.algorithms._algorithm import validate_hyperparameters
from qjax.algorithms._checks import check_algorithm
from qjax.algorithms._names import is_builtin_algorithm
from qjax.envs import Discrete, EnvAdapter, env_adapter
from qjax.features import edges_for, tiles_per_tiling

BOOTSTRAP_MODES = ("article", "textbook")
# The largest learning rate of a tile-coded table (tilings > 1): there the rate
# is tilings x the step of each weight, the "alpha x number of tilings" that
# Sutton & Barto's Figures 10.4, 12.10 and 12.11 sweep up to 2.0 (each weight's
# own step, rate / tilings, stays small). A plain table's rate is the share of
# the way to the target a step goes, so more than 1 would overshoot it.
MAX_TILED_LEARNING_RATE = 2.0


class _TaskDefault:
    """The default of a field: the task's value (``qjax/_defaults.py``, or the
    ``defaults`` a registered task brings), else the article's."""

    _instance = None

    def __new__(cls):
        if cls._instance is None:
            cls._instance = super().__new__(cls)
        return cls._instance

    def __repr__(self) -> str:
        return "TASK_DEFAULT"

    def __reduce__(self):
        return (_TaskDefault, ())


TASK_DEFAULT: Any = _TaskDefault()
# The article's setting of every field: the default where a task sets none.
ARTICLE: dict[str, Any] = {}


def _static(default: Any, doc: str) -> Any:
    return dataclasses.field(
        default=TASK_DEFAULT, metadata={"static": True, "doc": doc, "article": default}
    )


def _leaf(default: Any, doc: str) -> Any:
    return dataclasses.field(
        default=TASK_DEFAULT,
        metadata={"static": False, "doc": doc, "article": default},
    )


def _derived(doc: str) -> Any:
    """A leaf that ``__post_init__`` computes; not an ``__init__`` argument."""
    return dataclasses.field(
        default=None,
        init=False,
        repr=False,
        compare=False,
        metadata={"static": False, "doc": f"derived: {doc}; not an argument"},
    )


@dataclasses.dataclass(frozen=True)
class Config:
    """Hyperparameters of a tabular TD learner on one task.

    ``Config()`` is the setup of "Balancing CartPole with Machine Learning"
    (Sean Saito): CartPole-v0, Q-learning, buckets (1, 1, 6, 3), per-episode
    rates ``1 - log10((episode + 1) / 25)`` clipped to [0.01, 1] (exploration)
    and [0.1, 0.5] (learning), discount 0.99, at most 1,000 episodes of at most
    250 steps, stopping once more than 120 consecutive episodes last 200 steps.

    The task and the algorithm are values the config holds: ``env`` is the
    task's :class:`~qjax.envs.EnvAdapter`, looked up once from ``env_id`` at
    construction or passed in directly (``Config(env=adapter)``, registered or
    not); ``algorithm`` is a :class:`~qjax.algorithms.Algorithm`, given as a
    value (``Config(algorithm=qjax.algorithms.sarsa())``, or one of your own)
    or as a built-in name. Nothing past construction looks either up again.

    Every other field defaults to :data:`~qjax.TASK_DEFAULT`: the setting
    that learns the task (the table of ``qjax/_defaults.py`` for a built-in
    task, the ``defaults`` given to ``register_env`` for a user's) where it has
    one, else the article's, applied once, here. So
    ``Config(env_id="FrozenLake-v1")`` learns FrozenLake with no other field.

    Static fields (shapes, loop lengths, switches) are pytree metadata; float
    fields are pytree leaves and may be arrays of equal shape for ``vmap``.
    Every field is checked at construction; a bad value raises ``ValueError``
    naming the field, the value and what is allowed.

    Example:
      >>> import qjax
      >>> config = qjax.Config(discount=0.95)
      >>> config.num_states, config.num_actions
      (18, 2)
      >>> qjax.Config(env_id="MountainCar-v0").buckets
      (80, 80)
    """

    # --- static: shapes, loop lengths and switches -------------------------------
    env_id: str = dataclasses.field(
        default=TASK_DEFAULT,
        metadata={
            "static": True,
            "doc": "task: a registered id (qjax.registered_envs()); CartPole-v0 is"
            " the article's (200 steps, solved at 195)",
            "article": "CartPole-v0",
        },
    )
    algorithm: Algorithm = _static(
        "q_learning",
        "the algorithm: a qjax.algorithms.Algorithm, or the name of a built-in"
        " one: q_learning (the article's), sarsa, expected_sarsa,"
        " double_q_learning, n_step_sarsa, sarsa_lambda, watkins_q_lambda, dyna_q"
        " or dyna_q_plus (a name may give the factory's static arguments:"
        " 'n_step_sarsa(n=4)')",
    )
    tie_break: str = _static(
        "first",
        "greedy ties: 'first' (the lowest action, like the article's np.argmax) or"
        " 'random' (uniform among the maximizers, as Sutton & Barto assume)",
    )
    buckets: tuple[int, ...] = _static(
        (1, 1, 6, 3),
        "number of buckets per feature of a Box task; a Discrete task's is (n,)",
    )
    tilings: int = _static(
        1,
        "number of tilings of a Box task (Sutton & Barto, section 9.5.4): 1 is"
        " the article's one grid of buckets; n > 1 lays n offset grids of"
        " buckets tiles (per dimension) over [obs_low, obs_high] and learns a"
        " linear value, the sum of one row per tiling (section 10.1, step size"
        " learning_rate / n per weight)",
    )
    max_episodes: int = _static(1000, "episodes to train at most")
    max_time_steps: int | None = _static(
        250,
        "steps per episode at most; None: no limit of its own (the task's time"
        " limit, or max_total_steps, bounds an episode)",
    )
    time_limit: int | None = _static(
        200,
        "the task's time limit: steps after which its environment truncates an"
        " episode (MountainCar-v0's 200; Sutton & Barto lift it); default: the"
        " task's own; an int replaces it; None lifts it (then max_time_steps or"
        " max_total_steps must bound an episode). A max_time_steps the task's"
        " defaults set to its own limit follows the one given",
    )
    max_total_steps: int | None = _static(
        None,
        "stop after this many transitions in all, as the book's runs of N time"
        " steps (Example 6.5: episodes completed after 8,000 steps); an episode"
        " the bound cuts is not counted; None: no bound",
    )
    streak_to_end: int | None = _static(
        120,
        "stop once more than this many consecutive episodes reach solved_time"
        " steps (None: never stop early)",
    )
    solved_time: int = _static(
        199, "an episode counts towards the streak if it ends at step index >= this"
    )
    bootstrap: str = _static(
        "article",
        "'article': bootstrap from every next state, terminal ones included;"
        " 'textbook': no bootstrap after termination, bootstrap after truncation",
    )
    num_actions: int | None = _static(
        None,
        "number of discrete actions; None: the task's own (a continuous action,"
        " as Pendulum-v1's torque, accepts any count >= 2, evenly spaced)",
    )
    record_td_error: bool = _static(
        False,
        "also record each episode's mean TD error and mean absolute TD error"
        " (TrainResult.td_error, td_error_abs): the training error of"
        " Gymnasium's tutorials",
    )
    streak_return: float | None = _static(
        None,
        "if set, an episode extends the streak when its return reaches this"
        " value, instead of the article's solved_time rule (for tasks where"
        " shorter episodes are better)",
    )
    explore_schedule: Callable[[Any], Any] | None = _static(
        None,
        "optax-style schedule episode -> exploration rate; None: the article's"
        " log decay with min/max_explore_rate and decay_constant",
    )
    learning_schedule: Callable[[Any], Any] | None = _static(
        None,
        "optax-style schedule episode -> learning rate (in [0, 1]; tile coded,"
        " in [0, 2]); None: the article's log decay with min/max_learning_rate"
        " and decay_constant",
    )

    # --- leaves: float hyperparameters that vmap can sweep -----------------------
    discount: float = _leaf(0.99, "discount factor gamma, in [0, 1]")
    min_explore_rate: float = _leaf(0.01, "lower clip of the exploration rate")
    max_explore_rate: float = _leaf(1.0, "upper clip of the exploration rate")
    min_learning_rate: float = _leaf(
        0.1,
        "lower clip of the learning rate, in [0, 1]; tile coded (tilings > 1), in"
        " [0, 2]: the rate is then tilings x the step of each weight, the book's"
        " 'alpha x number of tilings' that Figures 10.4, 12.10 and 12.11 sweep"
        " up to 2",
    )
    max_learning_rate: float = _leaf(
        0.5, "upper clip of the learning rate; allowed as min_learning_rate"
    )
    decay_constant: float = _leaf(
        25.0, "the 25 in 1 - log10((episode + 1) / 25); must be > 0"
    )
    obs_low: tuple[float, ...] | None = _leaf(
        None,
        "lower discretization bound per observation dimension; None: the"
        " article's (observation space, cart velocity -0.5, pole velocity -50 deg/s)",
    )
    obs_high: tuple[float, ...] | None = _leaf(
        None,
        "upper discretization bound per observation dimension; None: the article's",
    )

    env: EnvAdapter = dataclasses.field(
        default=None,
        compare=False,
        repr=False,
        metadata={
            "static": True,
            "doc": "the task itself, a qjax.envs.EnvAdapter (registered or not);"
            " None: the registered task env_id names",
            "article": None,
            "value": True,
        },
    )

    # Moved to the algorithm (its hyperparameters): refused with the new form.
    trace_decay: dataclasses.InitVar[Any] = None
    exploration_bonus: dataclasses.InitVar[Any] = None

    # --- derived leaves: computed from the fields above, not arguments ------------
    bucket_edges: tuple | None = _derived(
        "per dimension, the float32 values where the article's bucket index"
        " steps up (see qjax.envs._buckets)"
    )
    explore_rates: Any = _derived(
        "the article's exploration rate of every episode, float32"
        " (max_episodes,), computed on the host in double precision; None with a"
        " custom explore_schedule"
    )
    learning_rates: Any = _derived(
        "the learning rate of every episode, like explore_rates"
    )

    def __post_init__(self, trace_decay: Any, exploration_bonus: Any) -> None:
        _refuse_moved(trace_decay=trace_decay, exploration_bonus=exploration_bonus)
        adapter = _resolve_defaults(self)
        adapter = _resolve_time_limit(self, adapter)
        _validate_static(self, adapter)
        _check_sizes(self)
        if not is_builtin_algorithm(self.algorithm):  # a user's: checked once
            check_algorithm(
                self.algorithm, self.num_states, self.num_actions,
                tilings=self.tilings, legal=adapter.legal_actions is not None,
            )  # fmt: skip
        features = adapter.features
        if isinstance(features, Discrete):
            for name in ("obs_low", "obs_high"):
                value = getattr(self, name)
                if value is not None and tuple(np.shape(value)) not in ((0,), ()):
                    raise ValueError(
                        f"Config.{name}={value!r}: {self.env_id} is Discrete (its"
                        " states are the table rows); leave the bounds at None"
                    )
                object.__setattr__(self, name, ())
        else:
            # Resolve the default bounds so that they are leaves vmap can sweep.
            if self.obs_low is None:
                object.__setattr__(self, "obs_low", features.low)
            if self.obs_high is None:
                object.__setattr__(self, "obs_high", features.high)
            for name in ("obs_low", "obs_high"):
                bounds = _as_bounds(name, getattr(self, name), adapter)
                object.__setattr__(self, name, bounds)
        _validate_leaves(self)
        _validate_schedules(self)
        object.__setattr__(self, "bucket_edges", _edges(self))
        if self.explore_schedule is None:
            rates = _rates(self, self.min_explore_rate, self.max_explore_rate)
            object.__setattr__(self, "explore_rates", rates)
        if self.learning_schedule is None:
            rates = _rates(self, self.min_learning_rate, self.max_learning_rate)
            object.__setattr__(self, "learning_rates", rates)

    # --- derived, static ---------------------------------------------------------
    @property
    def discrete(self) -> bool:
        """Whether the task's features are the table rows (a Discrete task)."""
        return isinstance(self.env.features, Discrete)

    @property
    def tiled(self) -> bool:
        """Whether the table is tile coded (``tilings > 1``): a state is then
        ``tilings`` rows, one per tiling, and its value the sum of theirs."""
        return self.tilings > 1

    @property
    def num_states(self) -> int:
        """Number of table rows: the product of ``buckets``; tile coded,
        ``tilings * prod(b + 1 for b in buckets)`` (a displaced tiling needs
        one tile more per dimension)."""
        if self.tiled:
            return self.tilings * tiles_per_tiling(self.buckets)
        return math.prod(self.buckets)

    @property
    def table_shape(self) -> tuple[int, ...]:
        """The shape of ``TrainResult.q_table``: ``buckets + (num_actions,)``;
        tile coded, ``(tilings,) + tuple(b + 1 for b in buckets) +
        (num_actions,)`` (tiling, tile per dimension, action)."""
        if self.tiled:
            tiles = tuple(b + 1 for b in self.buckets)
            return (self.tilings, *tiles, self.num_actions)
        return (*self.buckets, self.num_actions)

    @property
    def horizon(self) -> int:
        """The longest possible episode: the least of ``max_time_steps``, the
        task's time limit and ``max_total_steps`` (those that are set)."""
        bounds = (self.max_time_steps, self.env.time_limit, self.max_total_steps)
        return min(b for b in bounds if b is not None)

    def replace(self, **changes: Any) -> Config:
        """Returns a copy with ``changes`` applied (and validated).

        A change of ``env_id`` also resets every field that held the old
        task's default to the new task's default, unless ``changes`` sets it.
        """
        if "env" in changes and "env_id" not in changes:
            changes["env_id"] = TASK_DEFAULT
        elif "env_id" in changes and "env" not in changes:
            changes["env"] = None
        new_task = changes.get("env", self.env) is not self.env or (
            changes.get("env_id", self.env_id) not in (TASK_DEFAULT, self.env_id)
        )
        if new_task:
            old = Config(env=self.env)
            for name in INIT_FIELDS:
                if name in changes or name in ("env_id", "env"):
                    continue
                if _same(getattr(self, name), getattr(old, name)):
                    changes[name] = TASK_DEFAULT
        return dataclasses.replace(self, **changes)


# The factory that takes each hyperparameter that has left Config.
_MOVED = {
    "trace_decay": "sarsa_lambda(trace_decay=...) or watkins_q_lambda(trace_decay=...)",
    "exploration_bonus": "dyna_q_plus(exploration_bonus=...)",
}


def _refuse_moved(**given: Any) -> None:
    for name, value in given.items():
        if value is None:
            continue
        raise ValueError(
            f"Config.{name}={value!r}: {name} is a hyperparameter of the algorithm"
            f" now, not a Config field; pass it to the algorithm:"
            f" Config(algorithm=qjax.algorithms.{_MOVED[name]})"
        )


def _same(a: Any, b: Any) -> bool:
    if a is b:
        return True
    if isinstance(a, Algorithm) or isinstance(b, Algorithm):
        return a == b
    try:
        return bool(np.all(np.asarray(a, dtype=object) == np.asarray(b, dtype=object)))
    except Exception:  # noqa: BLE001 - values that do not compare are different
        return False


STATIC_FIELDS = tuple(
    f.name for f in dataclasses.fields(Config) if f.metadata.get("static")
)
LEAF_FIELDS = tuple(
    f.name for f in dataclasses.fields(Config) if not f.metadata.get("static")
)
INIT_FIELDS = tuple(f.name for f in dataclasses.fields(Config) if f.init)
ARTICLE.update(
    {f.name: f.metadata["article"] for f in dataclasses.fields(Config) if f.init}
)


def _resolve_task(config: Config) -> EnvAdapter:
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
    else:
        env_id = ARTICLE["env_id"] if env_id is TASK_DEFAULT else env_id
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


def _resolve_defaults(config: Config) -> EnvAdapter:
    """Resolves the task once and fills the fields left at TASK_DEFAULT;
    returns the task's adapter."""
    adapter = _resolve_task(config)
    env_id = adapter.env_id
    defaults = task_defaults(env_id, adapter.defaults)
    unknown = set(defaults) - set(INIT_FIELDS)
    if unknown:
        raise ValueError(
            f"Config.env_id={env_id!r}: the task's defaults name unknown fields"
            f" {sorted(unknown)}"
        )
    own = adapter if adapter.retimed_from is None else adapter.retimed_from
    given_limit = config.time_limit not in (TASK_DEFAULT, own.time_limit)
    for name in INIT_FIELDS:
        if getattr(config, name) is TASK_DEFAULT:
            value = defaults.get(name, ARTICLE[name])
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
    try:
        rule = _algorithm(config.algorithm, "Config.algorithm")
    except ValueError as error:
        raise ValueError(str(error)) from None
    object.__setattr__(config, "algorithm", rule)
    return adapter


def _resolve_time_limit(config: Config, adapter: EnvAdapter) -> EnvAdapter:
    """The task with ``config.time_limit`` (the task itself for its own limit),
    held as ``config.env``."""
    limit = config.time_limit
    if limit is not None and (not _is_int(limit) or limit < 1 or limit > INT32_MAX):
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


class _Same:
    """A static value compared by identity (an adapter holds arrays and dicts,
    which neither hash nor compare as a tree definition needs)."""

    __slots__ = ("value",)

    def __init__(self, value: Any):
        self.value = value

    def __eq__(self, other: Any) -> bool:
        return isinstance(other, _Same) and other.value is self.value

    def __hash__(self) -> int:
        return id(self.value)


def static_values(config: Config) -> tuple:
    """The static fields of ``config``, hashable and compared as a tree
    definition compares them: the task by identity, the algorithm by its
    functions and the names of its hyperparameters (their values are
    leaves)."""
    return tuple(_static_value(config, n) for n in STATIC_FIELDS)


def _static_value(config: Config, name: str) -> Any:
    if name == "env":
        return _Same(config.env)
    if name == "algorithm":
        return config.algorithm.static_key()
    return getattr(config, name)


# The algorithm is a pytree node of its own (qjax.algorithms.Algorithm): its
# hyperparameters are leaves beside the config's, its functions static.
_TREE_STATIC = tuple(n for n in STATIC_FIELDS if n != "algorithm")
_CHILDREN = (*LEAF_FIELDS, "algorithm")


def _tree_static(config: Config) -> tuple:
    # The debug switch is part of the tree definition, so that jit traces
    # anew when qjax.debug_checks() turns it on or off (qjax/_debug.py).
    values = tuple(_static_value(config, n) for n in _TREE_STATIC)
    return (*values, debug_checks_enabled())


def _flatten_with_keys(config: Config):
    children = [(jax.tree_util.GetAttrKey(n), getattr(config, n)) for n in _CHILDREN]
    return children, _tree_static(config)


def _unflatten(static: tuple, children: Sequence[Any]) -> Config:
    # JAX rebuilds configs with tracers, batched arrays or placeholders as
    # leaves; those were validated when the user built the config, so skip
    # __init__ (and its checks) here.
    static = static[:-1]  # without the debug switch
    config = object.__new__(Config)
    for name, value in zip(_TREE_STATIC, static, strict=True):
        object.__setattr__(config, name, value.value if name == "env" else value)
    for name, value in zip(_CHILDREN, children, strict=True):
        object.__setattr__(config, name, value)
    return config


jax.tree_util.register_pytree_with_keys(
    Config,
    _flatten_with_keys,
    _unflatten,
    flatten_func=lambda c: ([getattr(c, n) for n in _CHILDREN], _tree_static(c)),
)


# --- validation ------------------------------------------------------------------


def _validate_static(config: Config, spec: EnvAdapter) -> None:
    if config.tie_break not in TIE_BREAKS:
        raise ValueError(
            f"Config.tie_break={config.tie_break!r} is not supported; allowed:"
            f" {', '.join(repr(t) for t in TIE_BREAKS)}"
        )
    buckets = config.buckets
    if isinstance(spec.features, Discrete):
        n = spec.features.n
        if not isinstance(buckets, list | tuple) or tuple(buckets) != (n,):
            raise ValueError(
                f"Config.buckets={buckets!r}: {config.env_id} is Discrete with {n}"
                f" states, one table row each; buckets must be ({n},) (the default)"
            )
    buckets = config.buckets
    if isinstance(buckets, list):
        buckets = tuple(buckets)
        object.__setattr__(config, "buckets", buckets)
    if (
        not isinstance(buckets, tuple)
        or len(buckets) != spec.obs_dim
        or not all(_is_int(b) for b in buckets)
    ):
        raise ValueError(
            f"Config.buckets={config.buckets!r} must be a tuple of {spec.obs_dim}"
            f" integers, one per feature of {config.env_id}"
            f" ({', '.join(spec.features.names)})"
        )
    if any(b < 1 for b in buckets):
        raise ValueError(f"Config.buckets={buckets!r}: every bucket count must be >= 1")
    object.__setattr__(config, "buckets", tuple(int(b) for b in buckets))
    tilings = config.tilings
    if not _is_int(tilings) or tilings < 1:
        raise ValueError(
            f"Config.tilings={tilings!r} must be an integer >= 1 (1: the"
            " article's one grid of buckets)"
        )
    object.__setattr__(config, "tilings", int(tilings))
    if tilings > 1 and isinstance(spec.features, Discrete):
        raise ValueError(
            f"Config.tilings={tilings!r}: {config.env_id} is Discrete (its states"
            " are the table rows); tile coding needs a Box task; leave tilings at 1"
        )
    if tilings > 1 and not config.algorithm.tiles:
        raise ValueError(
            f"Config.tilings={tilings!r}: {config.algorithm.name} keeps table rows"
            " of its own and cannot learn on tile-coded states; allowed: tilings=1,"
            " or an algorithm for tiles (q_learning, sarsa, expected_sarsa,"
            " double_q_learning, sarsa_lambda, watkins_q_lambda)"
        )

    for name in ("max_episodes", "max_time_steps", "max_total_steps"):
        value = getattr(config, name)
        if value is None and name != "max_episodes":
            continue
        if not _is_int(value) or value < 1:
            optional = "" if name == "max_episodes" else " or None"
            raise ValueError(
                f"Config.{name}={value!r} must be an integer >= 1{optional}"
            )
        if value > INT32_MAX:
            raise ValueError(
                f"Config.{name}={value!r} must be at most {INT32_MAX:,} (the loop"
                " counts episodes and steps in int32)"
            )
    if config.max_time_steps is None and (
        config.max_total_steps is None and spec.time_limit is None
    ):
        lifted = spec.retimed_from is not None
        raise ValueError(
            f"Config.max_time_steps=None: {config.env_id} has no time limit"
            + (" (time_limit=None lifts it)" if lifted else "")
            + ", so an episode could run forever; set max_time_steps, or bound the"
            " run with max_total_steps"
        )
    if config.streak_to_end is not None and (
        not _is_int(config.streak_to_end) or config.streak_to_end < 0
    ):
        raise ValueError(
            f"Config.streak_to_end={config.streak_to_end!r} must be an integer >= 0"
            " or None (never stop early)"
        )
    if not _is_int(config.solved_time) or config.solved_time < 0:
        raise ValueError(
            f"Config.solved_time={config.solved_time!r} must be an integer >= 0"
        )
    if config.bootstrap not in BOOTSTRAP_MODES:
        raise ValueError(
            f"Config.bootstrap={config.bootstrap!r} is not supported; allowed:"
            f" {', '.join(repr(m) for m in BOOTSTRAP_MODES)}"
        )
    if config.num_actions is None:
        object.__setattr__(config, "num_actions", spec.num_actions)
    elif not _is_int(config.num_actions) or (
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
    if not isinstance(config.record_td_error, bool | np.bool_):
        raise ValueError(
            f"Config.record_td_error={config.record_td_error!r} must be True or False"
        )
    object.__setattr__(config, "record_td_error", bool(config.record_td_error))
    if config.record_td_error and config.algorithm.td_error is None:
        raise ValueError(
            f"Config.record_td_error=True: {config.algorithm.name} reports no TD"
            " error (Algorithm.td_error is None); allowed: False"
        )
    if config.streak_return is not None:
        value = as_real(config.streak_return)
        if value is None or not math.isfinite(value):
            raise ValueError(
                f"Config.streak_return={config.streak_return!r} must be a finite"
                " float or None"
            )
        object.__setattr__(config, "streak_return", value)
    for name in ("explore_schedule", "learning_schedule"):
        value = getattr(config, name)
        if value is not None and not callable(value):
            raise ValueError(
                f"Config.{name}={value!r} must be a callable episode -> rate"
                " (an optax schedule) or None"
            )


# Bytes per episode of the rate tables _rates builds on the host: float64
# episodes, values and rates while computing, float32 explore and learning
# rates kept.
RATE_BYTES_PER_EPISODE = 3 * 8 + 2 * 4


def _check_sizes(config: Config) -> None:
    """Refuses a table, or per-episode rate tables, that memory cannot hold.

    Only what the config alone decides: the Q-table (float32 rows x actions)
    must fit by itself, its rows must be int32 indices, and so must the
    rate tables (:data:`RATE_BYTES_PER_EPISODE` per episode). What depends on
    the seeds too is checked by ``qjax.study`` (``qjax.training._sizes``).
    """
    limit = memory_limit()
    rows, actions = config.num_states, config.num_actions
    table = rows * actions * 4
    if table > limit.bytes:
        raise ValueError(
            f"Config.buckets={config.buckets!r} makes a table of {rows:,} rows x"
            f" {actions} actions, about {format_bytes(table)} of float32; the table"
            f" alone must fit in memory and {limit.text}; use fewer buckets"
        )
    if rows > INT32_MAX:
        raise ValueError(
            f"Config.buckets={config.buckets!r} makes {rows:,} table rows; at most"
            f" {INT32_MAX:,} are allowed (rows are int32 indices)"
        )
    rates = config.max_episodes * RATE_BYTES_PER_EPISODE
    custom = (
        config.explore_schedule is not None and config.learning_schedule is not None
    )
    if rates > limit.bytes and not custom:
        raise ValueError(
            f"Config.max_episodes={config.max_episodes!r} needs about"
            f" {format_bytes(rates)} for the per-episode rate tables (explore_rates,"
            f" learning_rates); {limit.text}; use fewer episodes"
        )


def _concrete(value: Any) -> np.ndarray | None:
    """``value`` as a NumPy array, or None while it is abstract (under a trace)."""
    if isinstance(value, jax.core.Tracer):
        return None
    try:
        array = np.asarray(value)
    except Exception:  # noqa: BLE001 - anything not array-like is reported below
        return np.asarray(np.nan)
    if array.dtype == object or not np.issubdtype(array.dtype, np.number):
        return np.asarray(np.nan)
    return array.astype(np.float64)


def _as_bounds(name: str, value: Any, spec: EnvAdapter) -> Any:
    if isinstance(value, jax.core.Tracer):
        return value
    if isinstance(value, list | tuple):
        if len(value) != spec.obs_dim:
            raise ValueError(
                f"Config.{name}={value!r} must have {spec.obs_dim} entries, one per"
                f" observation dimension of {spec.env_id}"
            )
        return tuple(value)
    array = _concrete(value)
    if array is None or array.ndim == 0 or array.shape[-1] != spec.obs_dim:
        raise ValueError(
            f"Config.{name}={value!r} must be a sequence of {spec.obs_dim} floats,"
            f" one per observation dimension of {spec.env_id}"
        )
    # A batched array (..., obs_dim) splits into one leaf per dimension.
    return tuple(value[..., i] for i in range(spec.obs_dim))


def _float_fields(config: Config) -> list[tuple[str, Any]]:
    """The float fields a user gives, by name (a bound per dimension)."""
    named = [
        (name, getattr(config, name))
        for name in (
            "discount",
            "min_explore_rate",
            "max_explore_rate",
            "min_learning_rate",
            "max_learning_rate",
            "decay_constant",
        )
    ]
    named += [
        (f"algorithm.hyperparameters[{k!r}]", v)
        for k, v in config.algorithm.hyperparameters.items()
    ]
    for side in ("obs_low", "obs_high"):
        named += [(f"{side}[{i}]", v) for i, v in enumerate(getattr(config, side))]
    return named


def _validate_shapes(config: Config) -> None:
    """Float fields are scalars, or all arrays of one shape (a stacked config)."""
    shapes = {
        name: tuple(np.shape(array))
        for name, value in _float_fields(config)
        if (array := _concrete(value)) is not None
    }
    if len(set(shapes.values())) <= 1:
        return
    odd = next(name for name, shape in shapes.items() if shape != ())
    others = sorted({shape for shape in shapes.values() if shape != shapes[odd]})
    raise ValueError(
        f"Config.{odd} has shape {shapes[odd]} while other float fields have"
        f" shape {others[0]}; a config's float fields are scalars (to train"
        " several values at once, stack configs with qjax.stack_configs and"
        " vmap over them)"
    )


def _validate_schedules(config: Config) -> None:
    """Calls each custom schedule at a few episodes: one finite rate in range."""
    last = config.max_episodes - 1
    episodes = sorted({0, 1, last // 2, last} & set(range(config.max_episodes)))
    top, what = _learning_rate_range(config)
    allowed = {
        "explore_schedule": ("in [0, 1]", lambda v: 0.0 <= v <= 1.0),
        # A rate of 0 freezes the table (as min_learning_rate=0 may): allowed.
        "learning_schedule": (what, lambda v: 0.0 <= v <= top),
    }
    for name, (what, ok) in allowed.items():
        schedule = getattr(config, name)
        if schedule is None:
            continue
        for episode in episodes:
            try:
                value = schedule(jnp.int32(episode))
            except Exception as error:  # noqa: BLE001 - reported with the field
                raise ValueError(
                    f"Config.{name} failed at episode {episode}:"
                    f" {type(error).__name__}: {error}"
                ) from None
            if isinstance(value, jax.core.Tracer):
                return  # built under a trace: checked when it runs
            array = np.asarray(value)
            if array.shape != ():
                raise ValueError(
                    f"Config.{name} returned shape {array.shape} at episode"
                    f" {episode}; a schedule returns one rate (a scalar) per"
                    " episode"
                )
            if array.dtype == bool or not np.issubdtype(array.dtype, np.number):
                raise ValueError(
                    f"Config.{name} returned dtype {array.dtype} at episode"
                    f" {episode}; a schedule returns a float rate"
                )
            rate = float(array)
            if not (math.isfinite(rate) and ok(rate)):
                raise ValueError(
                    f"Config.{name} returned {rate!r} at episode {episode}; the"
                    f" rate must be finite and {what}"
                )


def _learning_rate_range(config: Config) -> tuple[float, str]:
    """The largest learning rate ``config`` allows, and the words saying so."""
    top = MAX_TILED_LEARNING_RATE
    if config.tiled:
        return top, (
            f"in [0, {top:g}] with tile coding (tilings={config.tilings}: the"
            " rate is tilings x the step of each weight, the book's 'alpha x"
            " number of tilings')"
        )
    return 1.0, (
        f"in [0, 1] (a rate up to {top:g} is allowed only with tile coding,"
        " tilings > 1)"
    )


def _validate_leaves(config: Config) -> None:
    validate_hyperparameters(config.algorithm, "Config.algorithm")
    _validate_shapes(config)

    def check(name: str, value: Any, ok: Callable[[np.ndarray], np.ndarray], what):
        array = _concrete(value)
        if array is None:
            return
        if not np.all(np.isfinite(array)) or not np.all(ok(array)):
            raise ValueError(f"Config.{name}={_show(value)} must be {what}")

    check("discount", config.discount, lambda v: (v >= 0) & (v <= 1), "in [0, 1]")
    for kind in ("explore", "learning"):
        lo_name, hi_name = f"min_{kind}_rate", f"max_{kind}_rate"
        lo, hi = getattr(config, lo_name), getattr(config, hi_name)
        top, what = (1.0, "in [0, 1]")
        if kind == "learning":
            top, what = _learning_rate_range(config)
        for name, value in ((lo_name, lo), (hi_name, hi)):
            check(name, value, lambda v, top=top: (v >= 0) & (v <= top), what)
        lo_a, hi_a = _concrete(lo), _concrete(hi)
        if lo_a is not None and hi_a is not None and np.any(lo_a > hi_a):
            raise ValueError(
                f"Config.{lo_name}={_show(lo)} must not exceed {hi_name}={_show(hi)}"
            )
    check("decay_constant", config.decay_constant, lambda v: v > 0, "a float > 0")
    for i, (lo, hi) in enumerate(zip(config.obs_low, config.obs_high, strict=True)):
        check(f"obs_low[{i}]", lo, lambda v: v == v, "a finite float")
        check(f"obs_high[{i}]", hi, lambda v: v == v, "a finite float")
        lo_a, hi_a = _concrete(lo), _concrete(hi)
        if lo_a is not None and hi_a is not None and np.any(lo_a >= hi_a):
            raise ValueError(
                f"Config.obs_low[{i}]={_show(lo)} must be below"
                f" obs_high[{i}]={_show(hi)}"
            )


def _edges(config: Config) -> tuple | None:
    if config.discrete:
        return ()
    bounds = list(zip(config.obs_low, config.obs_high, strict=True))
    if any(_concrete(v) is None for pair in bounds for v in pair):
        return None  # traced bounds: discretize uses the formula
    return tuple(
        edges_for(lo, hi, n) if n > 1 else ()
        for (lo, hi), n in zip(bounds, config.buckets, strict=True)
    )


def _rates(config: Config, low: Any, high: Any) -> np.ndarray | None:
    """The article's per-episode rate table, as its Python floats give it.

    Computing it here, in double precision on the host, makes every episode's
    rate the article's value rounded to float32, and the same bits however
    the training is compiled or batched (XLA's vectorized and scalar
    logarithms can differ in the last bit).
    """
    arrays = [_concrete(v) for v in (low, high, config.decay_constant)]
    if any(a is None for a in arrays):
        return None  # traced: the schedule is evaluated in the loop instead
    low, high, constant = np.broadcast_arrays(*arrays)
    episodes = np.arange(config.max_episodes, dtype=np.float64)
    value = 1.0 - np.log10((episodes + 1.0) / constant[..., None])
    rates = np.maximum(low[..., None], np.minimum(high[..., None], value))
    return rates.astype(np.float32)


def _show(value: Any) -> str:
    array = np.asarray(value) if not isinstance(value, jax.core.Tracer) else value
    if getattr(array, "ndim", 0) == 0:
        return repr(value.item() if hasattr(value, "item") else value)
    return f"array of shape {array.shape}"


# --- batching configs ----------------------------------------------------------------


def stack_configs(configs: Sequence[Config]) -> Config:
    """Stacks configs that differ only in float fields into one batched config.

    The float fields include the algorithm's hyperparameters: configs of
    ``sarsa_lambda(trace_decay=0.8)`` and ``sarsa_lambda(trace_decay=0.9)``
    stack, as do a user's algorithm and its ``with_hyperparameters`` copies.

    The result has the same static fields and a leading axis on every leaf, so
    ``jax.vmap(qjax.train, in_axes=(None, 0))(key, stacked)`` trains all of them
    in one call.

    Args:
      configs: a non-empty sequence of :class:`Config` with equal static fields.

    Returns:
      A :class:`Config` whose leaves have shape ``(len(configs),)``.

    Raises:
      ValueError: if ``configs`` is empty or their static fields differ.
    """
    configs = list(configs)
    if not configs:
        raise ValueError("stack_configs: configs must not be empty")
    for i, c in enumerate(configs):
        if not isinstance(c, Config):
            raise ValueError(f"stack_configs: configs[{i}] is not a qjax.Config")
    first = configs[0]
    for i, c in enumerate(configs[1:], start=1):
        for name, a, b in zip(
            STATIC_FIELDS, static_values(c), static_values(first), strict=True
        ):
            if a != b:
                mine, theirs = getattr(c, name), getattr(first, name)
                same_name = name in ("algorithm", "env") and str(mine) == str(theirs)
                advice = ""
                if same_name and name == "algorithm":
                    advice = (
                        "; these are two algorithm values of one name with"
                        " functions of their own (a factory called twice):"
                        " build the algorithm once, declare the swept value in"
                        " its hyperparameters, and vary it with"
                        " Algorithm.with_hyperparameters"
                    )
                elif same_name:
                    advice = (
                        f"; these are two {name} values of one name: build the"
                        " value once and pass the same one to every config"
                    )
                elif name == "algorithm":
                    advice = "; configs that stack share one algorithm's functions"
                raise ValueError(
                    f"stack_configs: configs[{i}].{name}={mine!r} differs from"
                    f" configs[0].{name}={theirs!r}; static fields must agree"
                    " (loop over them instead)" + advice
                )
    return jax.tree.map(
        lambda *xs: np.stack([np.asarray(x, np.float32) for x in xs]), *configs
    )


def check_config(config: Any, where: str) -> None:
    """Raises TypeError unless ``config`` is a :class:`~qjax.Config`."""
    if not isinstance(config, Config):
        raise TypeError(
            f"{where}: config must be a qjax.Config, got {type(config).__name__}"
        )

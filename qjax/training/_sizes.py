"""Sizes up front: the memory a study of a config needs, before allocating it.

:func:`training_sizes` estimates, from the config and the number of seeds
alone (``jax.eval_shape``: nothing is allocated or compiled), the bytes of

* ``loop_state``: every seed's loop state without its records (the
  algorithm's state, ``config.algorithm.init``, the environment's state, the
  keys, the solve rule's window and the scalars of
  :class:`~qjax.internal.TrainState`);
* ``episode_records``: the per-episode records the loop keeps, 3 arrays x
  4 bytes x ``max_episodes`` per seed (none when summary-only);
* ``result``: the :class:`~qjax.TrainResult` (the Q-table, the algorithm's
  result tables, its final state, 5 per-episode arrays x 4 bytes x
  ``max_episodes``, scalars);
* ``checkpoint``: a host copy of the loop states and records
  (``Study.state_arrays``, what ``qjax train`` writes to checkpoint.npz).

:func:`check_training_size` refuses what their sum cannot fit in
:func:`qjax._memory.memory_limit` with a :class:`SizeError` that names the
field to change. The config's own sizes (the table, the rate tables) are
checked by :class:`~qjax.Config` at construction; an evaluation's by
:func:`~qjax.evaluate` (it runs in batches of bounded memory).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import jax
import numpy as np

from qjax._config import Config
from qjax._memory import format_bytes, memory_limit
from qjax.training._state import init_state

# Per episode and seed: the loop's records (length, return, streak) and the
# result's arrays (those three, explore and learning rate), 4 bytes each.
RECORD_ARRAYS = 3
RESULT_ARRAYS = 5


class TrainingSizes(NamedTuple):
    """Bytes of a study's parts (all seeds together)."""

    loop_state: int
    episode_records: int
    result: int
    checkpoint: int

    @property
    def total(self) -> int:
        return sum(self)


def _tree_bytes(tree) -> int:
    return sum(math.prod(x.shape) * np.dtype(x.dtype).itemsize for x in tree)


def seed_state_bytes(config: Config) -> int:
    """Bytes of one seed's loop state without its per-episode records."""

    def state():
        ts = init_state(jax.random.key(0), config, record_episodes=False)
        return ts._replace(
            act_key=jax.random.key_data(ts.act_key),
            reset_key=jax.random.key_data(ts.reset_key),
        )

    return _tree_bytes(jax.tree.leaves(jax.eval_shape(state)))


def algorithm_state_bytes(config: Config) -> int:
    """Bytes of one seed's algorithm state (``TrainResult.algorithm_state``)."""
    rule = config.algorithm
    shapes = jax.eval_shape(
        lambda: rule.initial_state(config.num_states, config.num_actions)
    )
    return _tree_bytes(jax.tree.leaves(shapes))


def training_sizes(
    config: Config,
    num_seeds: int,
    *,
    summary_only: bool = False,
    checkpoint: bool = False,
) -> TrainingSizes:
    """The bytes a study of ``num_seeds`` seeds of ``config`` needs, by part.

    Args:
      config: the :class:`~qjax.Config`.
      num_seeds: seeds held at once (a study's, padding included).
      summary_only: no per-episode records or result arrays.
      checkpoint: count a host copy of the loop states (checkpoints).

    Returns:
      A :class:`TrainingSizes`.
    """
    seeds = int(num_seeds)
    state = seed_state_bytes(config) * seeds
    episodes = 0 if summary_only else config.max_episodes * 4 * seeds
    records = RECORD_ARRAYS * episodes
    tables = 1 + (2 if config.algorithm.result_tables is not None else 0)
    table = config.num_states * config.num_actions * 4
    learned = algorithm_state_bytes(config)  # TrainResult.algorithm_state
    result = (tables * table + learned + 12) * seeds + RESULT_ARRAYS * episodes
    copy = state + records if checkpoint else 0
    return TrainingSizes(state, records, result, copy)


class SizeError(ValueError):
    """A study too big for memory; :meth:`message` words it for a caller.

    Attributes:
      field: what to change: ``"max_episodes"`` (the per-episode arrays are
        the larger part) or ``"num_seeds"`` (the per-seed states and tables).
      value: that field's value.
      num_seeds: the seeds of the study.
      part: bytes of the larger part; ``sizes``: every part.
      limit_text: how the limit reads, e.g. "this machine has 24 GB".
    """

    def __init__(self, field, value, num_seeds, part, sizes, limit_text):
        self.field, self.value, self.num_seeds = field, value, num_seeds
        self.part, self.sizes, self.limit_text = part, sizes, limit_text
        if field == "max_episodes":
            name = f"Config.max_episodes={value!r}"
            remedy = "pass summary_only=True, or use fewer episodes or seeds"
        else:
            name = f"num_seeds={value!r}"
            remedy = "use fewer seeds (or several studies of fewer)"
        super().__init__(self.message(name, remedy))

    def message(self, name: str, remedy: str) -> str:
        """One line: ``{name} needs about ...; {limit}; {remedy}``."""
        what = (
            "per-episode records and results"
            if self.field == "max_episodes"
            else "loop states and Q-tables"
        )
        seeds = f"{self.num_seeds:,} seed{'s' * (self.num_seeds != 1)}"
        return (
            f"{name} needs about {format_bytes(self.part)} for {what} on {seeds}"
            f" ({format_bytes(self.sizes.total)} in all); {self.limit_text};"
            f" {remedy}"
        )


def check_training_size(
    config: Config,
    num_seeds: int,
    *,
    summary_only: bool = False,
    checkpoint: bool = False,
    padded: int | None = None,
) -> TrainingSizes:
    """:func:`training_sizes`, refused if the total exceeds the memory limit.

    Args:
      config, num_seeds, summary_only, checkpoint: as :func:`training_sizes`.
      padded: the seeds actually held (a study pads to whole blocks); None:
        ``num_seeds``. Messages name ``num_seeds``.

    Raises:
      SizeError: (a ValueError) naming ``Config.max_episodes`` or
        ``num_seeds``, whichever drives the larger part, with the figures.
    """
    held = int(num_seeds if padded is None else padded)
    sizes = training_sizes(
        config, held, summary_only=summary_only, checkpoint=checkpoint
    )
    limit = memory_limit()
    if sizes.total <= limit.bytes:
        return sizes
    seeds = int(num_seeds)
    episodes = 0 if summary_only else config.max_episodes * 4 * held
    per_episode = (RESULT_ARRAYS + RECORD_ARRAYS * (2 if checkpoint else 1)) * episodes
    per_seed = sizes.total - per_episode
    if per_episode >= per_seed:
        error = SizeError(
            "max_episodes", config.max_episodes, seeds, per_episode, sizes, limit.text
        )
    else:
        error = SizeError("num_seeds", seeds, seeds, per_seed, sizes, limit.text)
    raise error

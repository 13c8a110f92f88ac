"""Sizes up front: the memory a study of a config needs, before allocating it.

:func:`training_sizes` estimates, from the config and the study's layout alone
(``jax.eval_shape``: nothing is allocated or compiled), the bytes a study
holds at its peak. The parts (all seeds together; ``P`` lanes held, the real
seeds and the padding a study adds to fill whole blocks on every device):

* ``loop_state``: every lane's loop state without its records (the
  algorithm's state, ``config.algorithm.init``, the environment's state, the
  keys, the solve rule's window and the scalars of
  :class:`~qjax.internal.TrainState`);
* ``episode_records``: the per-episode records every lane keeps, 3 arrays (5
  with ``record_td_error``) x 4 bytes x ``max_episodes``, and with
  ``record_steps`` 5 bytes per transition, with ``true_values`` one more
  array (none when summary-only);
* ``working``: XLA's temporaries of the device call, one copy of the blocks
  being advanced (each device gathers a block of lanes, advances it and
  scatters it back into the donated states);
* ``finishing``: those of the final call, and the copies of its result on
  every device where the seeds do not divide evenly among the devices;
* ``rates``: the config's per-episode rate tables (``explore_rates``,
  ``learning_rates``: float32, 4 bytes an episode each), on the host and
  copied to every device for each call;
* ``result``: the :class:`~qjax.TrainResult` of the real seeds (the Q-table,
  the algorithm's result tables, its final state, 5 per-episode arrays (7
  with TD errors) x 4 bytes x ``max_episodes``, scalars);
* ``checkpoint``: a host copy of the loop states and records
  (``Study.state_arrays``, what ``qjax train`` writes to checkpoint.npz) and
  the writer's buffers;
* ``outputs``: what ``qjax train`` holds beside the result while writing
  results.npz (a host copy gathered from several devices, the ``.npz``
  writer's buffers);
* ``pictures``: what it holds beside the result while drawing
  learning_curve.png after that (float64 copies and masks of the per-episode
  arrays, and the curve's points: at most :data:`PICTURE_POINTS`).

These are not all held at once: :attr:`TrainingSizes.total` is the largest
of the phases a run goes through, each the sum of what it holds (training:
the states, their working copy and the rate tables; a checkpoint: the states
and their host copy; the final call: the states and the result; the command's
outputs: the result and the writer's buffers; its pictures, drawn after: the
result and the picture's copies). The figures follow what the
measurements in ``tests/training/test_sizes.py`` find (the peak resident
memory of a fresh process, less a small run's), with :data:`SLACK` over them
for the allocator's fragmentation.

:func:`check_training_size` refuses a total that does not fit in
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

# Per episode and lane: the loop's records (length, return, streak; the TD
# errors' two with Config.record_td_error); per episode and seed: the
# result's arrays (those, explore and learning rate). 4 bytes each.
RECORD_ARRAYS = 3
RESULT_ARRAYS = 5
TD_ARRAYS = 2
# The .npz writer's buffers (numpy writes an array in chunks of 16 MiB, zlib
# and zipfile buffer one more) and a small run's own (compiled programs and
# the like are in the baseline a measurement subtracts).
WRITER_BYTES = 2 * 16 * 2**20
# learning_curve.png: per episode and seed, the float64 copy of the scores,
# their success rate (cumulative sums, float64) and the masks (16 to 48
# bytes measured, qjax.analysis._plots); per point drawn, matplotlib's line,
# band and their paths (a 2,000,000-episode curve of one seed: 60 MB, 32 MB
# of them its copies). A curve draws at most PICTURE_POINTS points, as
# qjax.analysis._plots.MAX_POINTS says (this layer is below it; a test holds
# the two equal).
PICTURE_BYTES_PER_EPISODE = 6 * 8
PICTURE_BYTES_PER_POINT = 4 * 1024
PICTURE_POINTS = 5_000
# Over the sum of the parts: what the allocator holds besides (freed buffers
# it keeps, pages of arrays a call copies to the device and back).
SLACK = 1.5


class TrainingSizes(NamedTuple):
    """Bytes of a study's parts (all seeds together); ``total``: its peak.

    Attributes:
      loop_state: int, every lane's loop state without its records.
      episode_records: int, the lanes' per-episode (and per-step) records.
      working: int, XLA's temporaries of a device call (a copy of the blocks
        being advanced).
      rates: int, the per-episode rate tables, on the host and every device.
      result: int, the :class:`~qjax.TrainResult` of the real seeds.
      checkpoint: int, a host copy of the states and the writer's buffers
        (0 without ``checkpoint=True``).
      outputs: int, what ``qjax train`` holds beside the result while
        writing results.npz (0 without ``outputs=True``).
      finishing: int, the final call's temporaries and result copies.
      pictures: int, what ``qjax train`` holds beside the result while
        drawing learning_curve.png (0 without ``pictures=True``).

    ``phases`` (a property) is the bytes held in each phase of a run
    (``training``, ``checkpoint``, ``result``, ``outputs``, ``pictures``);
    ``total`` the
    peak, the largest phase times ``SLACK`` (1.5). The parts are estimates
    from the shapes (see the module's docstring), not measurements of a run.

    Example:
      >>> import qjax
      >>> config = qjax.Config(env_id="FrozenLake-v1", max_episodes=3)
      >>> sizes = qjax.training.training_sizes(config, 4)
      >>> sizes.total == int(1.5 * max(sizes.phases.values()))
      True
    """

    loop_state: int
    episode_records: int
    working: int
    rates: int
    result: int
    checkpoint: int
    outputs: int
    finishing: int = 0
    pictures: int = 0

    @property
    def phases(self) -> dict[str, int]:
        """The bytes held in each phase of a run (before :data:`SLACK`)."""
        states = self.loop_state + self.episode_records
        return {
            "training": states + self.working + self.rates,
            "checkpoint": states + self.checkpoint + self.rates,
            "result": states + self.finishing + self.rates + self.result,
            "outputs": self.rates + self.result + self.outputs,
            "pictures": self.rates + self.result + self.pictures,
        }

    @property
    def total(self) -> int:
        """The peak: the largest phase, with :data:`SLACK`."""
        return int(SLACK * max(self.phases.values()))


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


def _writer(data: int) -> int:
    """The ``.npz`` writer's buffers for ``data`` bytes of arrays: a chunk of
    each array (at most 16 MiB) and the compressor's copy of it."""
    return min(WRITER_BYTES, 2 * data)


def training_sizes(
    config: Config,
    num_seeds: int,
    *,
    summary_only: bool = False,
    checkpoint: bool = False,
    padded: int | None = None,
    num_devices: int = 1,
    block: int | None = None,
    outputs: bool = False,
    pictures: bool = False,
) -> TrainingSizes:
    """The bytes a study of ``num_seeds`` seeds of ``config`` needs, by part.

    Args:
      config: the :class:`~qjax.Config`.
      num_seeds: the real seeds.
      summary_only: no per-episode records or result arrays.
      checkpoint: count a host copy of the loop states (checkpoints).
      padded: the lanes held, padding included (a study pads to whole
        blocks on every device); None: ``num_seeds``.
      num_devices: the devices the lanes are sharded over (the rate tables
        are copied to each).
      block: lanes one device advances at once (its working copy); None: all
        of its lanes.
      outputs: count what ``qjax train`` holds while writing results.npz.
      pictures: count learning_curve.png's copies too.

    Returns:
      A :class:`TrainingSizes` of ints (bytes). Nothing is allocated or
      compiled: the states' sizes come from ``jax.eval_shape``.

    Example:
      >>> import qjax
      >>> config = qjax.Config(env_id="FrozenLake-v1", max_episodes=3)
      >>> sizes = qjax.training.training_sizes(config, 4)
      >>> sizes.episode_records  # 4 seeds x 3 arrays x 4 bytes x 3 episodes
      144
    """
    seeds = int(num_seeds)
    lanes = seeds if padded is None else int(padded)
    devices = max(1, int(num_devices))
    per_device = math.ceil(lanes / devices)
    block = per_device if block is None else min(int(block), per_device)
    # The optional per-episode arrays: TD errors (Config.record_td_error), the
    # RMS error of V (Config.true_values), kept by the lanes and in the result.
    extra = TD_ARRAYS if config.record_td_error else 0
    extra += config.true_values is not None
    episodes = 0 if summary_only else config.max_episodes
    state = seed_state_bytes(config)
    # Config.record_steps: a float32 reward and a bool flag per transition.
    steps = 0 if summary_only else config.num_recorded_steps
    step_bytes = steps * (4 + (config.env.optimal_actions is not None))
    lane_records = (RECORD_ARRAYS + extra) * 4 * episodes + step_bytes
    # The device call gathers a block of lanes on each device and advances
    # that copy; the final call computes the per-episode arrays with a
    # temporary of about one int32 array per device.
    working = devices * block * (state + lane_records)
    tables = sum(r is not None for r in (config.explore_rates, config.learning_rates))
    rates = tables * 4 * config.max_episodes * (1 + devices)
    table = config.num_states * config.num_actions * 4
    kept = 1 + (2 if config.algorithm.result_tables is not None else 0)
    learned = algorithm_state_bytes(config)  # TrainResult.algorithm_state
    per_seed = kept * table + learned + 12 + (RESULT_ARRAYS + extra) * 4 * episodes
    per_seed += step_bytes
    result = per_seed * seeds
    held = lanes * (state + lane_records)
    copy = held + _writer(held) if checkpoint else 0
    # The final call's result: sharded over the devices where the seeds
    # divide evenly, else on every device whole; its temporaries, about 3
    # int32 per episode on each device.
    copies = 1 if seeds % devices == 0 else devices
    extra = picture = 0
    if outputs:
        # np.asarray gathers a result spread over several devices; the
        # writer buffers a chunk. The pictures are drawn once it is done.
        extra = (result if devices > 1 else 0) + _writer(result)
        if pictures:
            picture = PICTURE_BYTES_PER_EPISODE * episodes * seeds
            picture += PICTURE_BYTES_PER_POINT * min(episodes, PICTURE_POINTS)
    return TrainingSizes(
        loop_state=state * lanes,
        episode_records=lane_records * lanes,
        working=working,
        rates=rates,
        result=result,
        checkpoint=copy,
        outputs=extra,
        finishing=(copies - 1) * result + devices * 3 * 4 * episodes,
        pictures=picture,
    )


class SizeError(ValueError):
    """A study too big for memory; :meth:`message` words it for a caller.

    Attributes:
      field: what to change: ``"max_episodes"`` (the per-episode arrays are
        the larger part) or ``"num_seeds"`` (the per-seed states and tables).
      value: that field's value.
      num_seeds: the seeds of the study.
      part: bytes of the larger part.
      sizes: the :class:`TrainingSizes` of every part.
      limit_text: how the limit reads, e.g. "this machine has 24 GB".

    Example:
      >>> import qjax
      >>> from qjax.training import SizeError, check_training_size
      >>> try:
      ...     check_training_size(qjax.Config(max_episodes=10**6), 10**6)
      ... except SizeError as error:
      ...     print(error.field, isinstance(error, ValueError))
      max_episodes True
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
    num_devices: int = 1,
    block: int | None = None,
    outputs: bool = False,
    pictures: bool = False,
) -> TrainingSizes:
    """:func:`training_sizes`, refused if the total exceeds the memory limit.

    The limit is ``qjax._memory.memory_limit()``: the machine's memory,
    or what ``QJAX_MEMORY_LIMIT`` sets.

    Args:
      config: the :class:`~qjax.Config`.
      num_seeds: the real seeds (messages name ``num_seeds``).
      summary_only: as :func:`training_sizes`.
      checkpoint: as :func:`training_sizes`.
      padded: as :func:`training_sizes`.
      num_devices: as :func:`training_sizes`.
      block: as :func:`training_sizes`.
      outputs: as :func:`training_sizes`.
      pictures: as :func:`training_sizes`.

    Returns:
      The :class:`TrainingSizes`, when the total fits.

    Raises:
      SizeError: (a ValueError) naming ``Config.max_episodes`` or
        ``num_seeds``, whichever drives the larger part, with the figures.

    Example:
      >>> import qjax
      >>> config = qjax.Config(env_id="FrozenLake-v1", max_episodes=3)
      >>> qjax.training.check_training_size(config, 4).total
      9120
    """
    layout = dict(
        checkpoint=checkpoint, padded=padded, num_devices=num_devices,
        block=block, outputs=outputs, pictures=pictures,
    )  # fmt: skip
    sizes = training_sizes(config, num_seeds, summary_only=summary_only, **layout)
    limit = memory_limit()
    if sizes.total <= limit.bytes:
        return sizes
    seeds = int(num_seeds)
    # Without the per-episode arrays (records, results, rate tables): what
    # the seeds' states and tables need.
    base = training_sizes(config, num_seeds, summary_only=True, **layout)
    per_seed = base._replace(rates=0).total
    per_episode = sizes.total - per_seed
    if per_episode >= per_seed:
        error = SizeError(
            "max_episodes", config.max_episodes, seeds, per_episode, sizes, limit.text
        )
    else:
        error = SizeError("num_seeds", seeds, seeds, per_seed, sizes, limit.text)
    raise error

"""The training loop and greedy rollouts, for one seed at a time.

* ``_train``: ``train(key, config) -> TrainResult``, and the loop around a
  chunk (``run_until_stopped``, ``finalize``, ``num_episodes_done``);
* ``_state``: what the loop carries (``TrainState``, its ``Running`` part),
  what it returns (``TrainResult``) and where a seed begins (``init_state``,
  ``episode_start``);
* ``_lanes``: how a chunk is called: a single seed as two identical lanes
  (``run_chunk``, ``run_chunk_lanes``);
* ``_chunk``: one chunk of ``CHUNK_STEPS`` transitions in a ``lax.scan``,
  and the records of the episodes that ended in it;
* ``_transition``: one transition, composed at trace time from the config's
  task and algorithm;
* ``_rows``: a config's table row (``discretize``, ``state_index``,
  ``table_row``: :mod:`qjax.features` read from a :class:`~qjax.Config`;
  one row per tiling for a tile-coded config);
* ``_tables``: how a small table is carried through the loop body (``QCells``);
* ``_random``: per-transition random bits (JAX's threefry, written out);
* ``_keys``: typed and legacy PRNG keys;
* ``_schedules``: the article's per-episode rate decay as an optax schedule;
* ``_metrics``: Gym's "episodes before solve";
* ``_rollout``: greedy episodes (``rollout``, ``evaluate`` and
  ``evaluate_summary``, in batches of bounded memory);
* ``_sizes``: a study's memory, estimated before anything is allocated
  (``training_sizes``, ``check_training_size``).

The loop's pieces are documented for users in :mod:`qjax.internal`.
"""

from qjax.training._chunk import CHUNK_STEPS
from qjax.training._keys import as_key
from qjax.training._lanes import MIN_LANES, run_chunk, run_chunk_lanes
from qjax.training._metrics import solved_episode
from qjax.training._rollout import (
    EvalSummary,
    Trajectory,
    evaluate,
    evaluate_summary,
    flat_q_table,
    rollout,
)
from qjax.training._rows import discretize, state_index, table_row
from qjax.training._schedules import log_decay_schedule, schedules
from qjax.training._sizes import (
    SizeError,
    TrainingSizes,
    check_training_size,
    training_sizes,
)
from qjax.training._state import (
    Running,
    TrainResult,
    TrainState,
    episode_start,
    init_state,
)
from qjax.training._tables import QCells
from qjax.training._train import (
    finalize,
    num_episodes_done,
    run_until_stopped,
    train,
    warn_if_not_finite,
)

__all__ = [
    "CHUNK_STEPS",
    "EvalSummary",
    "MIN_LANES",
    "QCells",
    "Running",
    "SizeError",
    "TrainResult",
    "TrainState",
    "TrainingSizes",
    "Trajectory",
    "as_key",
    "check_training_size",
    "discretize",
    "episode_start",
    "evaluate",
    "evaluate_summary",
    "finalize",
    "flat_q_table",
    "init_state",
    "log_decay_schedule",
    "num_episodes_done",
    "rollout",
    "run_chunk",
    "run_chunk_lanes",
    "run_until_stopped",
    "schedules",
    "solved_episode",
    "state_index",
    "table_row",
    "train",
    "warn_if_not_finite",
    "training_sizes",
]

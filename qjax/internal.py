"""Semi-public internals of the training loop, for those who drive it by hand.

Not part of the curated ``qjax`` namespace, but documented and kept stable
within a minor version (as equinox's ``internal``): the seed-study runner and
the command line drive the loop chunk by chunk through these, and so can a
user who wants to checkpoint or inspect it.

* :class:`TrainState`: everything the loop carries for one seed, and its
  :class:`Running` part, which every transition changes (the algorithm's
  state among it);
* :func:`init_state`, :func:`run_chunk`, :func:`run_until_stopped`,
  :func:`finalize`, :func:`num_episodes_done`: the loop in pieces
  (``train(key, config) == finalize(run_until_stopped(init_state(key,
  config), config), config)``);
* :data:`CHUNK_STEPS`: transitions per chunk;
* :func:`epsilon_greedy_from_bits`: the policy, from given random words;
* :class:`QCells`: how the loop carries a Q-table (one array written lane by
  lane or by a scatter, or cell by cell);
* :class:`StudySchedule`, :func:`study_schedule`: how a study lays seeds out
  on a CPU or a GPU (``qjax.Study(..., schedule=...)``);
* :func:`fuse_small_loops`: the XLA:CPU option that compiles a loop chunk as
  one kernel, which ``import qjax`` sets (``QJAX_FUSE_LOOPS=0`` opts out);
* :data:`BOOTSTRAP_MODES`: the values ``Config.bootstrap`` allows.
"""

from qjax._config import BOOTSTRAP_MODES
from qjax.algorithms import epsilon_greedy_from_bits
from qjax.runners._study import StudySchedule, study_schedule
from qjax.runners._xla import fuse_small_loops
from qjax.training import (
    CHUNK_STEPS,
    QCells,
    Running,
    TrainState,
    as_key,
    finalize,
    init_state,
    num_episodes_done,
    run_chunk,
    run_until_stopped,
    schedules,
)

__all__ = [
    "BOOTSTRAP_MODES",
    "CHUNK_STEPS",
    "QCells",
    "Running",
    "StudySchedule",
    "TrainState",
    "as_key",
    "epsilon_greedy_from_bits",
    "finalize",
    "fuse_small_loops",
    "init_state",
    "num_episodes_done",
    "run_chunk",
    "run_until_stopped",
    "schedules",
    "study_schedule",
]

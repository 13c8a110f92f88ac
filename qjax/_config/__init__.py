"""The training configuration: an immutable, validated pytree of parts.

``Config`` (``_config``) composes a run of parts, each a module of one idea
with its fields' documentation and checks: the task (``_task``), the learner
(``_learner``), the features (``_features``, :class:`Features`), the
schedules (``_schedules``, :class:`Schedules`) and the budget with the stop
rule (``_budget``, :class:`Budget`); ``_fields`` holds what they share
(:data:`TASK_DEFAULT`, field metadata) and ``_tree`` makes a config a pytree
and stacks configs (:func:`stack_configs`).

Fields that fix array shapes or loop lengths are *static*: they live in the
pytree's tree definition, so changing one recompiles. Float hyperparameters
are *leaves*: ``jax.vmap`` can sweep them, e.g. over a stacked batch of
configs built with :func:`stack_configs`.
"""

from qjax._config._budget import Budget
from qjax._config._config import (
    ARTICLE,
    INIT_FIELDS,
    LEAF_FIELDS,
    STATIC_FIELDS,
    Config,
)
from qjax._config._features import Features
from qjax._config._fields import TASK_DEFAULT
from qjax._config._schedules import (
    MAX_TILED_LEARNING_RATE,
    RATE_BYTES_PER_EPISODE,
    Schedules,
)
from qjax._config._task import BOOTSTRAP_MODES
from qjax._config._tree import check_config, stack_configs, static_values

__all__ = [
    "ARTICLE",
    "BOOTSTRAP_MODES",
    "INIT_FIELDS",
    "LEAF_FIELDS",
    "MAX_TILED_LEARNING_RATE",
    "RATE_BYTES_PER_EPISODE",
    "STATIC_FIELDS",
    "TASK_DEFAULT",
    "Budget",
    "Config",
    "Features",
    "Schedules",
    "check_config",
    "stack_configs",
    "static_values",
]

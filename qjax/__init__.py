"""qjax: tabular reinforcement learning as pure, jit-compiled JAX functions.

It began as the CartPole learner of "Balancing CartPole with Machine
Learning" (Sean Saito), kept exact (``qjax.Config()``), and runs the tabular
TD family (Q-learning, Sarsa, Expected Sarsa, Double Q-learning) on any
registered gymnax environment, thousands of seeds at a time.

>>> import jax, qjax
>>> result = jax.jit(qjax.train)(jax.random.key(0), qjax.Config())

The packages, each importing only from those before it (the layers in
``pyproject.toml``, checked by import-linter): the leaves ``qjax._checks``,
``qjax._select``, ``qjax._atomic``; ``qjax.features`` (the article's
discretizer); ``qjax.envs`` (adapters, registry, tasks, their exact models);
``qjax.algorithms`` (TD rules, policies); ``qjax._config`` (``Config``);
``qjax.training`` (the loop, rollouts); ``qjax.exact`` (value iteration,
optima); ``qjax.analysis`` (statistics, plots); ``qjax.runners`` (studies,
sweeps, presets); ``qjax.rendering`` (animations, policy maps, Q-table heat
maps); ``qjax.rundir`` (run directories); ``qjax.cli`` (the ``qjax``
command). ``qjax.internal`` documents the loop's semi-public pieces.
"""

# Before anything can start JAX's backend (QJAX_FUSE_LOOPS=0 opts out): see
# qjax/runners/_xla.py.
from qjax.runners._xla import fuse_small_loops, fuse_small_loops_unless_asked_not

fuse_small_loops_unless_asked_not()

# On by default (QJAX_CACHE_DIR=off turns it off): see qjax/runners/_cache.py.
from qjax.runners._cache import (
    compile_cache_dir,
    disable_compile_cache,
    enable_compile_cache,
    enable_compile_cache_by_default,
)

enable_compile_cache_by_default()

from qjax._config import BOOTSTRAP_MODES, TASK_DEFAULT, Config, stack_configs
from qjax._presets import preset, preset_names
from qjax._version import __version__ as __version__
from qjax.algorithms import (
    ALGORITHMS,
    TIE_BREAKS,
    Algorithm,
    algorithm,
    double_q_td_error,
    epsilon_greedy,
    epsilon_greedy_probs,
    expected_sarsa_td_error,
    greedy,
    q_update,
    sarsa_td_error,
    td_error,
)
from qjax.analysis._plots import (
    plot_learning_curve,
    plot_solve_histogram,
    save_figure,
)
from qjax.analysis._stats import (
    bootstrap_ci,
    episodes_before_solve,
    iqm,
    probability_of_improvement,
    probability_of_improvement_ci,
    success_rate,
    summarize,
)
from qjax.envs import (
    Box,
    Discrete,
    EnvAdapter,
    env_adapter,
    from_gymnax,
    register_env,
    registered_envs,
    unregister_env,
)
from qjax.exact import (
    MDP,
    fraction_of_optimum,
    greedy_policy,
    greedy_value,
    make_mdp,
    mdp,
    optimum,
    policy_value,
    value_iteration,
)
from qjax.rendering._policy_map import plot_policy_map
from qjax.rendering._q_table import plot_q_table
from qjax.rendering._render import frames, render_frame, save_animation
from qjax.runners._study import Study, StudyProgress, study, use_cpu_cores
from qjax.runners._sweep import SweepResult, grid_configs, sweep
from qjax.training import TrainResult, train
from qjax.training._metrics import solved_episode
from qjax.training._rollout import Trajectory, evaluate, rollout
from qjax.training._rows import discretize, state_index, table_row
from qjax.training._schedules import log_decay_schedule

__all__ = [
    "ALGORITHMS",
    "BOOTSTRAP_MODES",
    "MDP",
    "TASK_DEFAULT",
    "TIE_BREAKS",
    "Algorithm",
    "Box",
    "Config",
    "Discrete",
    "EnvAdapter",
    "Study",
    "StudyProgress",
    "SweepResult",
    "TrainResult",
    "Trajectory",
    "algorithm",
    "bootstrap_ci",
    "compile_cache_dir",
    "disable_compile_cache",
    "discretize",
    "double_q_td_error",
    "enable_compile_cache",
    "env_adapter",
    "episodes_before_solve",
    "epsilon_greedy",
    "epsilon_greedy_probs",
    "evaluate",
    "expected_sarsa_td_error",
    "fraction_of_optimum",
    "frames",
    "from_gymnax",
    "fuse_small_loops",
    "greedy",
    "greedy_policy",
    "greedy_value",
    "grid_configs",
    "iqm",
    "log_decay_schedule",
    "make_mdp",
    "mdp",
    "optimum",
    "plot_learning_curve",
    "plot_policy_map",
    "plot_q_table",
    "plot_solve_histogram",
    "policy_value",
    "preset",
    "preset_names",
    "probability_of_improvement",
    "probability_of_improvement_ci",
    "q_update",
    "register_env",
    "registered_envs",
    "render_frame",
    "rollout",
    "sarsa_td_error",
    "save_animation",
    "save_figure",
    "solved_episode",
    "stack_configs",
    "state_index",
    "study",
    "success_rate",
    "summarize",
    "sweep",
    "table_row",
    "td_error",
    "train",
    "unregister_env",
    "use_cpu_cores",
    "value_iteration",
]

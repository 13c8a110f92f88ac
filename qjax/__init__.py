"""qjax: the article's CartPole Q-learning as pure, jit-compiled JAX functions.

>>> import jax, qjax
>>> result = jax.jit(qjax.train)(jax.random.key(0), qjax.Config())
"""

# Opt-in, before anything can start JAX's backend: see qjax/_xla.py.
from qjax._xla import fuse_small_loops, fuse_small_loops_if_asked

fuse_small_loops_if_asked()

from qjax._config import BOOTSTRAP_MODES, Config, stack_configs
from qjax._discretize import discretize, state_index
from qjax._envs import EnvSpec, env_ids, env_spec
from qjax._metrics import solved_episode
from qjax._plots import plot_learning_curve, plot_solve_histogram, save_figure
from qjax._policy import epsilon_greedy, epsilon_greedy_from_bits, greedy
from qjax._presets import preset, preset_names
from qjax._q_learning import q_update, td_error
from qjax._render import frames, render_frame, save_animation
from qjax._rollout import Trajectory, evaluate, rollout
from qjax._schedules import log_decay_schedule
from qjax._stats import (
    bootstrap_ci,
    episodes_before_solve,
    iqm,
    probability_of_improvement,
    probability_of_improvement_ci,
    success_rate,
    summarize,
)
from qjax._study import Study, StudyProgress, study, use_cpu_cores
from qjax._sweep import SweepResult, grid_configs, sweep
from qjax._train import (
    TrainResult,
    TrainState,
    finalize,
    init_state,
    num_episodes_done,
    run_chunk,
    run_until_stopped,
    train,
)

__version__ = "0.1.0"

__all__ = [
    "BOOTSTRAP_MODES",
    "Config",
    "EnvSpec",
    "Study",
    "StudyProgress",
    "SweepResult",
    "TrainResult",
    "TrainState",
    "Trajectory",
    "bootstrap_ci",
    "discretize",
    "env_ids",
    "env_spec",
    "episodes_before_solve",
    "epsilon_greedy",
    "epsilon_greedy_from_bits",
    "evaluate",
    "finalize",
    "frames",
    "grid_configs",
    "greedy",
    "init_state",
    "iqm",
    "log_decay_schedule",
    "num_episodes_done",
    "plot_learning_curve",
    "plot_solve_histogram",
    "preset",
    "preset_names",
    "probability_of_improvement",
    "probability_of_improvement_ci",
    "q_update",
    "render_frame",
    "rollout",
    "run_chunk",
    "run_until_stopped",
    "save_animation",
    "save_figure",
    "solved_episode",
    "stack_configs",
    "state_index",
    "study",
    "success_rate",
    "sweep",
    "summarize",
    "td_error",
    "train",
    "use_cpu_cores",
    "fuse_small_loops",
]

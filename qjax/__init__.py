"""qjax: the article's CartPole Q-learning as pure, jit-compiled JAX functions.

>>> import jax, qjax
>>> result = jax.jit(qjax.train)(jax.random.key(0), qjax.Config())
"""

from qjax._config import BOOTSTRAP_MODES, Config, stack_configs
from qjax._discretize import discretize, state_index
from qjax._envs import EnvSpec, env_ids, env_spec
from qjax._metrics import solved_episode
from qjax._policy import epsilon_greedy, epsilon_greedy_from_bits, greedy
from qjax._presets import preset, preset_names
from qjax._q_learning import q_update, td_error
from qjax._render import frames, render_frame, save_animation
from qjax._rollout import Trajectory, evaluate, rollout
from qjax._schedules import log_decay_schedule
from qjax._study import Study, StudyProgress, study, use_cpu_cores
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
    "TrainResult",
    "TrainState",
    "Study",
    "StudyProgress",
    "Trajectory",
    "discretize",
    "env_ids",
    "env_spec",
    "epsilon_greedy",
    "epsilon_greedy_from_bits",
    "evaluate",
    "finalize",
    "greedy",
    "init_state",
    "num_episodes_done",
    "log_decay_schedule",
    "preset",
    "preset_names",
    "q_update",
    "rollout",
    "run_chunk",
    "run_until_stopped",
    "solved_episode",
    "stack_configs",
    "state_index",
    "td_error",
    "study",
    "train",
    "use_cpu_cores",
    "frames",
    "render_frame",
    "save_animation",
]

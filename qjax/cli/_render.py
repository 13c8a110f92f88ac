"""``qjax render``: an animation of one episode, and the episodes it shows.

The episode helpers here also make ``qjax train``'s ``policy.gif``.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import pathlib
import warnings
from typing import Annotated, Any, Literal

import jax
import numpy as np
import tyro

from qjax._config import Config
from qjax.cli._flags import MAX_SEED, UsageError, arg, check_int
from qjax.envs import EnvAdapter, registered_envs
from qjax.rendering import _render as rendering
from qjax.rundir import _rundir
from qjax.rundir._rundir import RunInfo
from qjax.training._rollout import rollout

RENDER_SUFFIXES = (".gif", ".mp4")
RANDOM_ENV_ID = "CartPole-v0"  # the article's "Running an environment"
RANDOM_STEPS = 100
# The episode of policy.gif starts from this key (and so does `qjax render`'s
# default), so that `qjax render RUN_DIR` shows the same episode.
POLICY_EPISODE_SEED = 0


@dataclasses.dataclass(frozen=True)
class RenderOptions:
    """Write an animation of an episode: random actions, or a run's greedy policy.

    Without RUN_DIR, as the article's "Running an environment" (CartPole-v0
    unless --env-id says otherwise): random actions for up to --steps steps
    (default 100), stopping early when the environment ends the episode (the
    pole falls or the cart leaves the track). With RUN_DIR, one episode of the
    greedy policy of a seed's final Q-table (with the defaults, the episode of
    policy.gif). One frame per observation, the initial one included: an
    episode of L steps gives L + 1 frames. GIF or MP4 by the suffix of --out.
    """

    out: Annotated[pathlib.Path, arg("output file, .gif or .mp4", "FILE")]
    run_dir: Annotated[
        tyro.conf.Positional[pathlib.Path | None],
        arg("run directory of qjax train; omit for the random policy", "[RUN_DIR]"),
    ] = None
    steps: Annotated[
        int | None,
        arg(
            "at most this many steps (default: 100 for the random policy, the"
            " episode's time limit for a run's policy)",
            "N",
        ),
    ] = None
    seed: Annotated[
        int,
        arg("PRNG seed of the initial state (and of the random actions)", "K"),
    ] = 0
    seed_index: Annotated[
        int, arg("which trained seed's Q-table to show (with RUN_DIR)", "I")
    ] = 0
    fps: Annotated[
        float | None,
        arg(
            "frames per second (default: Gym's render_fps for the task; 50 for"
            " CartPole, real time at its 0.02 s step)"
        ),
    ] = None


def parser_class(tokens: list[str]) -> type:
    """RenderOptions with ``--env-id``, whose choices are the registered ids."""
    env_id = (
        "env_id",
        Annotated[
            Literal[registered_envs()] | None,
            arg(f"task of the random policy (default: {RANDOM_ENV_ID})"),
        ],
        dataclasses.field(default=None),
    )
    cls = dataclasses.make_dataclass(
        "Render", [env_id], bases=(RenderOptions,), frozen=True
    )
    cls.__doc__ = RenderOptions.__doc__
    return cls


# --- episodes and animations ------------------------------------------------------


@functools.cache
def _rollout(epsilon: float):
    return jax.jit(functools.partial(rollout, epsilon=epsilon))


def policy_episode(
    q_table: np.ndarray, config: Config, seed: int, steps: int | None
) -> tuple[np.ndarray, str]:
    """One greedy episode: its observations ``obs[: length + 1]`` and why it ended."""
    trajectory = _rollout(0.0)(jax.random.key(seed), q_table, config)
    length = int(trajectory.length)
    if bool(trajectory.terminated):
        ended = config.env.terminated
    else:
        ended = f"stopped at the {length}-step limit"
    if steps is not None and steps < length:
        length, ended = steps, f"stopped at --steps {steps}"
    return np.asarray(trajectory.obs[: length + 1]), ended


def random_episode(config: Config, seed: int) -> tuple[np.ndarray, str]:
    """Random actions for at most ``config.max_time_steps`` steps, as
    qjax.rollout's random policy."""
    steps = config.max_time_steps
    trajectory = _rollout(1.0)(jax.random.key(seed), None, config)
    length = int(trajectory.length)
    if bool(trajectory.terminated):
        ended = config.env.terminated
    elif length < steps:
        ended = f"stopped at the {length}-step time limit"
    else:
        ended = f"stopped at --steps {steps}"
    return np.asarray(trajectory.obs[: length + 1]), ended


def save_animation(
    path: pathlib.Path, obs: np.ndarray, config: Config, fps: float | None, title: str
) -> None:
    with warnings.catch_warnings():
        # MP4s go through an ffmpeg subprocess (fork + exec at once), which JAX
        # warns about; the warning does not apply to an immediate exec.
        warnings.filterwarnings(
            "ignore", message=r"os\.fork\(\) was called", category=RuntimeWarning
        )
        rendering.save_animation(path, obs, env=config, fps=fps, title=title)


def check_seed_index(index: int, info: RunInfo) -> None:
    if not 0 <= index < info.num_seeds:
        raise UsageError(
            f"--seed-index {index} is out of range; the run has {info.num_seeds}"
            f" seed{'s' if info.num_seeds != 1 else ''} (0..{info.num_seeds - 1})"
        )


# --- qjax render ----------------------------------------------------------------------


def run(args: Any, argv: list[str], given: dict[str, list[str]]) -> int:
    if args.out.suffix.lower() not in RENDER_SUFFIXES:
        raise UsageError(
            f"--out {args.out}: the suffix must be one of {', '.join(RENDER_SUFFIXES)}"
        )
    if args.steps is not None:
        check_int("steps", args.steps, 1)
    check_int("seed", args.seed, 0, MAX_SEED)
    if args.fps is not None and (not math.isfinite(args.fps) or args.fps <= 0):
        raise UsageError(f"--fps {args.fps} must be a number > 0")
    if args.out.exists() and args.out.is_dir():
        raise UsageError(f"--out {args.out} is a directory; name a .gif or .mp4 file")

    if args.run_dir is None:
        env_id = args.env_id or RANDOM_ENV_ID
        steps = args.steps if args.steps is not None else RANDOM_STEPS
        # The id is resolved once, here; the task travels as the config's value.
        config = Config(env_id=env_id, max_time_steps=steps)
        if not rendering.drawable(config):
            raise UsageError(f"--env-id {env_id}: {_no_drawing(config.env)}")
        obs, ended = random_episode(config, args.seed)
        title = "random policy"
    else:
        config, info = _rundir.read_run(args.run_dir)
        if args.env_id is not None and args.env_id != config.env_id:
            raise UsageError(
                f"--env-id {args.env_id} differs from the run's {config.env_id};"
                " --env-id is for the random policy"
            )
        if not rendering.drawable(config):
            raise UsageError(f"{args.run_dir} is a run of {_no_drawing(config.env)}")
        check_seed_index(args.seed_index, info)
        result, _ = _rundir.read_results(args.run_dir, config, info)
        obs, ended = policy_episode(
            result.q_table[args.seed_index], config, args.seed, args.steps
        )
        title = f"greedy policy, seed {args.seed_index}"

    args.out.parent.mkdir(parents=True, exist_ok=True)
    save_animation(args.out, obs, config, args.fps, title)
    print(
        f"wrote {args.out}: {len(obs)} frames, one per observation (the initial"
        f" one included) of an episode of {len(obs) - 1} steps ({ended})"
    )
    return 0


def _no_drawing(adapter: EnvAdapter) -> str:
    drawn = [e for e in registered_envs() if _safe_drawable(e)]
    return (
        f"{adapter.env_id}, which qjax cannot draw; tasks it can draw:"
        f" {', '.join(drawn)}"
    )


def _safe_drawable(env_id: str) -> bool:
    try:
        return rendering.drawable(env_id)
    except ValueError:
        return False

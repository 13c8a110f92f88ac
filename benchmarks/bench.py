"""qjax's speed and memory benchmark, with its baselines measured in the same run.

Run from the repository root (after the README's install command)::

    .venv/bin/python benchmarks/bench.py              # the full table (minutes)
    .venv/bin/python benchmarks/bench.py --smoke      # a tiny run, as CI does
    .venv/bin/python benchmarks/bench.py --million    # adds 1,000,000 seeds
    .venv/bin/python benchmarks/bench.py --tasks      # only the tasks section
    .venv/bin/python benchmarks/bench.py --threads    # only XLA's threads

Every measurement runs in a fresh subprocess (so that compile times are cold
and peak memory is that measurement's own) and is repeated ``--repeats`` times;
the table shows medians. (``--smoke``, which checks that every figure is made,
not what it is, runs the workers that need no process of their own one after
another in one shared worker process.) It prints, for ``qjax.Config()`` at 1,
64, 1,000, 1,024 and 16,384 seeds through ``qjax.study`` (and at 1,000, 1,024
and 16,384 once more with loops compiled as single kernels,
``QJAX_FUSE_LOOPS=1``, see ``qjax/runners/_xla.py``): compile time, run time
after compile, learned transitions per second (the sum of episode lengths over
the run time), the share of work spent on stopped seeds, and peak resident
memory; and, as baselines, the article's Python loop on Gymnasium (a few
seeds), gymnax's CartPole stepped by a random policy vmapped over 1,024 seeds,
a plain ``jax.vmap(qjax.train)`` over 1,024 seeds, and the article's learner as
a plain C loop (``benchmarks/c_loop.c``, ``cc -O2``) over 1,024 seeds on every
core. Then 1,024-seed studies of Sarsa, Expected Sarsa and Double Q-learning on
the article's task and of FrozenLake-v1 and CliffWalking-v1 with their
defaults, each next to its task stepped by random actions through the same
adapter. Then the tasks section (``--tasks`` runs it alone, into
``results_tasks.json``, where ``--task-ids`` replaces only the rows of the
tasks it names and ``--algorithm-rows`` only the other algorithms' rows;
``--skip-others`` leaves it out): a 1,024-seed study of every
built-in task with its defaults (the longest with ``max_episodes`` capped, see
``TASK_CAPS``), of MountainCar-v0 tile coded (the ``mountaincar-tiles``
preset) and of the other algorithms on CartPole-v0 and FrozenLake-v1 (each
run in turn with Q-learning's study of its task, and read against it as the
median of the pairs' ratios), each next to the task stepped at random, to a
vectorized NumPy Q-learner over as many seeds (``benchmarks/numpy_learner.py``;
a task it has no stepper for is noted, not measured) and to the same learner
as a plain C loop over as many seeds on every core, the limit of ordinary
compiled code (``benchmarks/c_loops.py`` picks it from the row's config:
``c_loop.c`` for CartPole-v0, ``c_loop_finite.c`` over the outcome table of
any finite task, ``c_loop_blackjack.c``, ``c_loop_mountaincar.c`` on the grid
or the tiles; the other rows say why they have none), with the learned
scores of both (the mean return of the last 100 episodes) and the jaxpr
operations of one transition (``benchmarks/jaxpr_ops.py``); FrozenLake-v1's
study next to its hand-written C loop (``benchmarks/c_loop_frozenlake.c``);
and a 100,000-episode Blackjack-v1 study of 4 seeds against Gymnasium's "Solving
Blackjack with Q-Learning" tutorial loop, per episode. Before the tasks
section, XLA:CPU's intra-op threads: an 8-seed MountainCar-v0 study (its
large table runs kernel by kernel) and a 1,024-seed ``Config()`` study (one
kernel), each on one device, with XLA's default of one thread per core and
with one (``PJRT_NPROC=1``), in fresh processes, the two alternating. Figures
go to a JSON file too."""

from __future__ import annotations

import argparse
import functools
import json
import os
import platform
import resource
import shlex
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def _peak_rss_mib() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


# --- workers: each runs in its own process and prints one JSON line -----------------


def worker_study(
    num_seeds: int,
    summary_only: bool,
    max_episodes: int | None,
    fused: bool = True,
    config: dict | None = None,
    cpu_devices: int | None = None,
) -> dict:
    # Before qjax and JAX start (see qjax/runners/_xla.py); the compile cache
    # is off so that "compile" is a real compilation.
    os.environ["QJAX_FUSE_LOOPS"] = "1" if fused else "0"
    os.environ["QJAX_CACHE_DIR"] = "off"
    import qjax

    qjax.use_cpu_cores(cpu_devices)
    import jax

    fields = dict(config or {})
    if max_episodes is not None:
        fields["max_episodes"] = max_episodes
    config = _config_of(fields)
    start = time.perf_counter()
    study = qjax.Study(jax.random.key(0), config, num_seeds, summary_only=summary_only)
    jax.block_until_ready(study.states)
    setup = time.perf_counter() - start
    compile_seconds = study.compile()
    rss_before_run = _peak_rss_mib()
    run_start = time.perf_counter()
    while not study.done:
        study.advance()
    run = time.perf_counter() - run_start
    result = study.result()
    jax.block_until_ready(result)
    total = time.perf_counter() - start
    steps = int(np.asarray(result.num_steps, np.int64).sum())
    progress = study.progress()
    episodes = np.asarray(result.num_episodes, np.int64).reshape(-1)
    return {
        "num_seeds": num_seeds,
        "config": fields,
        "summary_only": summary_only,
        "fused": fused,
        "block_seeds": study.block,
        "devices": len(jax.devices()),
        "platform": jax.devices()[0].platform,
        "setup_s": setup,
        "compile_s": compile_seconds,
        "run_s": run,
        "end_to_end_s": total,
        "transitions": steps,
        "transitions_per_s": steps / run,
        "episodes": int(episodes.sum()),
        "episodes_per_s": int(episodes.sum()) / run,
        "last_episodes_return": _last_returns(result.episode_return, episodes),
        # The score the C loops report: the last 100 episodes' mean return.
        "last_100_return": _last_returns(result.episode_return, episodes, 100),
        "wasted_fraction": progress.wasted_fraction,
        "peak_rss_mib": _peak_rss_mib(),
        "rss_before_run_mib": rss_before_run,
        "solved": float((result.solved_episode >= 0).mean()),
    }


def _config_of(fields: dict):
    """The ``qjax.Config`` of a benchmark row's fields: ``Config(**fields)``,
    or with ``"preset": name`` that preset with the other fields replaced
    (its ``env_id`` must be the row's)."""
    import qjax

    fields = dict(fields)
    name = fields.pop("preset", None)
    if name is None:
        return qjax.Config(**fields)
    config = qjax.preset(name)
    if fields.pop("env_id", config.env_id) != config.env_id:
        raise ValueError(f"preset {name} is of {config.env_id}, not {fields}")
    return config.replace(**fields) if fields else config


def _last_returns(returns, episodes, last: int = 10) -> float:
    """The mean return of each seed's last ``last`` episodes (fewer where a
    seed ran fewer), over the seeds' episodes."""
    if returns is None:
        return float("nan")
    returns = np.asarray(returns, np.float64).reshape(episodes.size, -1)
    at = episodes[:, None] - 1 - np.arange(last)[None, :]
    picked = np.take_along_axis(returns, np.maximum(at, 0), 1)
    return float(np.nanmean(np.where(at >= 0, picked, np.nan)))


def worker_startup(num_seeds: int, cache_dir: str, started: float) -> dict:
    """A user's process from its start: import, study setup, compile (or the
    compile cache's load), run, result. ``started`` is the parent's
    ``time.time()`` just before it started this process."""
    launched = time.time() - started  # interpreter start and bench.py's imports
    os.environ["QJAX_CACHE_DIR"] = cache_dir
    phases = {}
    mark = time.perf_counter()

    def phase(name: str) -> None:
        nonlocal mark
        now = time.perf_counter()
        phases[name] = now - mark
        mark = now

    import qjax

    qjax.use_cpu_cores()
    import jax

    phase("import_s")
    study = qjax.Study(jax.random.key(0), qjax.Config(), num_seeds)
    jax.block_until_ready(study.states)
    phase("setup_s")
    study.compile()
    phase("compile_s")
    while not study.done:
        study.advance()
    phase("run_s")
    result = jax.block_until_ready(study.result())
    phase("result_s")
    steps = int(np.asarray(result.num_steps, np.int64).sum())
    return {
        "num_seeds": num_seeds,
        "launch_s": launched,
        **phases,
        "to_result_s": time.time() - started,
        "transitions": steps,
    }


def worker_trace(num_seeds: int) -> dict:
    """Tracing the study's device call (the transition loop) once, in a warm
    process's setting: what the export cache spares a later process."""
    os.environ["QJAX_CACHE_DIR"] = "off"
    import qjax

    qjax.use_cpu_cores()
    import jax
    import jax.numpy as jnp

    study = qjax.Study(jax.random.key(0), qjax.Config(), num_seeds)
    args = (study.states, study._order, study._active, study.config, jnp.int32(1))
    start = time.perf_counter()
    traced = study._advance.trace(*args)
    trace = time.perf_counter() - start
    traced.lower()
    return {
        "num_seeds": num_seeds,
        "trace_s": trace,
        "lower_s": time.perf_counter() - start - trace,
    }


def worker_vmap_train(num_seeds: int) -> dict:
    import jax

    import qjax

    config = qjax.Config()
    keys = jax.random.split(jax.random.key(0), num_seeds)
    train = jax.jit(jax.vmap(qjax.train, in_axes=(0, None)))
    start = time.perf_counter()
    compiled = train.lower(keys, config).compile()
    compile_seconds = time.perf_counter() - start
    start = time.perf_counter()
    result = jax.block_until_ready(compiled(keys, config))
    run = time.perf_counter() - start
    steps = int(np.asarray(result.num_steps, np.int64).sum())
    lane_steps = num_seeds * int(result.num_steps.max())
    return {
        "num_seeds": num_seeds,
        "compile_s": compile_seconds,
        "run_s": run,
        "transitions": steps,
        "transitions_per_s": steps / run,
        "wasted_fraction": 1 - steps / lane_steps,
        "peak_rss_mib": _peak_rss_mib(),
    }


def worker_gymnax_random(num_seeds: int, num_steps: int) -> dict:
    import gymnax
    import jax
    import jax.numpy as jnp

    env, params = gymnax.make("CartPole-v1")

    def run(key):
        key, reset_key = jax.random.split(key)
        obs, state = env.reset(reset_key, params)

        def step(carry, key):
            state = carry
            act_key, step_key = jax.random.split(key)
            action = jax.random.randint(act_key, (), 0, 2)
            _, state, reward, _, _, _ = env.step(step_key, state, action, params)
            return state, reward

        _, rewards = jax.lax.scan(step, state, jax.random.split(key, num_steps))
        return jnp.sum(rewards)

    return _time_stepping(run, num_seeds, num_steps)


def _time_stepping(run, num_seeds: int, num_steps: int) -> dict:
    """Compiles ``vmap(run)`` over seeds' keys, then times it (median of 3)."""
    import jax

    keys = jax.random.split(jax.random.key(0), num_seeds)
    start = time.perf_counter()
    compiled = jax.jit(jax.vmap(run)).lower(keys).compile()
    compile_seconds = time.perf_counter() - start
    jax.block_until_ready(compiled(keys))
    runs = []
    for _ in range(3):
        start = time.perf_counter()
        jax.block_until_ready(compiled(keys))
        runs.append(time.perf_counter() - start)
    run_s = statistics.median(runs)
    return {
        "num_seeds": num_seeds,
        "compile_s": compile_seconds,
        "run_s": run_s,
        "env_steps_per_s": num_seeds * num_steps / run_s,
        "peak_rss_mib": _peak_rss_mib(),
    }


def worker_env_random(env_id: str, num_seeds: int, num_steps: int) -> dict:
    """A registered task stepped by uniformly random actions, through its adapter
    (episodes restart when they end), vmapped over seeds: the environment's own
    cost, the floor under any learner's."""
    import jax
    import jax.numpy as jnp

    import qjax

    adapter = qjax.envs.env_adapter(env_id)
    num_actions = qjax.Config(env_id=env_id).num_actions

    def run(key):
        _, state = adapter.reset(key)

        def step(state, key):
            act_key, step_key, reset_key = jax.random.split(key, 3)
            action = jax.random.randint(act_key, (), 0, num_actions)
            _, new, reward, terminated, truncated = adapter.step(
                step_key, state, action, num_actions
            )
            _, fresh = adapter.reset(reset_key)
            done = terminated | truncated
            state = jax.tree.map(lambda f, n: jnp.where(done, f, n), fresh, new)
            # The ends count too: a task whose reward is a constant (MountainCar's
            # -1) would otherwise let XLA drop its dynamics altogether.
            return state, reward + done

        _, rewards = jax.lax.scan(step, state, jax.random.split(key, num_steps))
        return jnp.sum(rewards)

    return {"env_id": env_id, **_time_stepping(run, num_seeds, num_steps)}


def worker_article(num_seeds: int, max_episodes: int | None) -> dict:
    sys.path.insert(0, str(ROOT / "tests"))
    import article_reference

    kwargs = {} if max_episodes is None else {"max_episodes": max_episodes}
    steps, seconds = 0, 0.0
    for seed in range(num_seeds):
        start = time.perf_counter()
        out = article_reference.run_article(seed, **kwargs)
        seconds += time.perf_counter() - start
        steps += int(out["num_steps"])
    return {
        "num_seeds": num_seeds,
        "run_s": seconds,
        "transitions": steps,
        "transitions_per_s": steps / seconds,
        "peak_rss_mib": _peak_rss_mib(),
    }


def worker_c_loop(num_seeds: int, threads: int, source: str = "c_loop.c") -> dict:
    """The article's learner as a plain C loop (``benchmarks/c_loop.c``), compiled
    here with ``cc -O2 -march=native`` and run over ``threads`` POSIX threads;
    ``source="c_loop_frozenlake.c"`` runs the FrozenLake-v1 learner instead.

    Returns ``{"skipped": reason}`` rather than raising when there is no C
    compiler or the program does not build or run, so a machine without one
    still gets the rest of the benchmark.
    """
    return _run_c_loop(source, [str(num_seeds), str(threads)])


def worker_task_c_loop(
    num_seeds: int, threads: int, config: dict, max_episodes: int | None
) -> dict:
    """A tasks row's learner as a plain C loop (``benchmarks/c_loops.py`` picks
    the loop and its options from the row's ``qjax.Config``), over ``threads``
    POSIX threads; ``{"skipped": why}`` for a config with no C loop, or as
    :func:`worker_c_loop` skips."""
    sys.path.insert(0, str(ROOT / "benchmarks"))
    import c_loops

    fields = dict(config)
    if max_episodes is not None:
        fields["max_episodes"] = max_episodes
    try:
        source, options, table = c_loops.c_loop_command(_config_of(fields))
    except ValueError as error:
        return {"skipped": str(error)}
    with tempfile.TemporaryDirectory() as tmp:
        if table is not None:
            path = Path(tmp) / "table.bin"
            path.write_bytes(table)
            options = [*options, "--table", str(path)]
        result = _run_c_loop(source, [str(num_seeds), str(threads), *options])
    return {"source": source, **result}


def _run_c_loop(source: str, arguments: list[str]) -> dict:
    """Builds ``benchmarks/<source>`` with ``cc -O2 -march=native`` and runs it
    with ``arguments``: its JSON line, or ``{"skipped": why}``."""
    cc = shutil.which("cc")
    if cc is None:
        return {"skipped": "no C compiler (cc) on PATH"}
    version = subprocess.run(
        [cc, "--version"], capture_output=True, text=True, check=False
    ).stdout
    source_path = ROOT / "benchmarks" / source
    with tempfile.TemporaryDirectory() as tmp:
        exe = Path(tmp) / source_path.stem
        flags = ["-O2", "-march=native", "-pthread"]
        build = subprocess.run(
            [cc, *flags, str(source_path), "-lm", "-o", str(exe)],
            capture_output=True,
            text=True,
            check=False,
        )
        if build.returncode != 0:
            return {"skipped": f"cc failed: {build.stderr.strip()[-500:]}"}
        out = subprocess.run(
            [str(exe), *arguments], capture_output=True, text=True, check=False
        )
    if out.returncode != 0:
        return {"skipped": f"{source} exited {out.returncode}: {out.stderr.strip()}"}
    result = json.loads(out.stdout.strip().splitlines()[-1])
    result["compiler"] = version.splitlines()[0] if version else cc
    return result


def worker_jaxpr_ops(configs: list[dict]) -> list[int]:
    """The jaxpr operations of one transition (``benchmarks/jaxpr_ops.py``) of
    each config's loop, in one process (tracing only)."""
    sys.path.insert(0, str(ROOT / "benchmarks"))
    import jaxpr_ops

    return [jaxpr_ops.transition_ops(_config_of(fields)) for fields in configs]


def worker_numpy(
    env_id: str,
    num_seeds: int,
    max_episodes: int | None,
    max_seconds: float,
    algorithm: str = "q_learning",
) -> dict:
    """The vectorized NumPy learner (``benchmarks/numpy_learner.py``); a task it
    has no stepper for is ``{"skipped": why}``."""
    sys.path.insert(0, str(ROOT / "benchmarks"))
    import numpy_learner

    import qjax

    fields = {"env_id": env_id}
    if max_episodes is not None:
        fields["max_episodes"] = max_episodes
    try:  # setup only: the stepper exists or says why not
        numpy_learner.make_task(
            env_id, np.random.default_rng(0), 1, qjax.Config(**fields)
        )
    except ValueError as error:
        return {"env_id": env_id, "skipped": str(error)}
    out = numpy_learner.learn(
        env_id,
        num_seeds,
        max_episodes=max_episodes,
        max_seconds=max_seconds,
        algorithm=algorithm,
    )
    return {**out, "peak_rss_mib": _peak_rss_mib()}


def worker_blackjack_python(
    num_seeds: int, num_episodes: int, schedule_episodes: int
) -> dict:
    """Gymnasium's "Solving Blackjack with Q-Learning" tutorial, as written there:
    ``gymnasium.make("Blackjack-v1", sab=False)`` stepped in Python by an
    epsilon-greedy agent whose Q values are a dict of arrays (learning rate
    0.01, epsilon 1 -> 0.1 over the first half of ``schedule_episodes``,
    discount 0.95), for ``num_episodes`` episodes per seed."""
    from collections import defaultdict

    import gymnasium as gym

    episodes, steps, seconds = 0, 0, 0.0
    for seed in range(num_seeds):
        env = gym.make("Blackjack-v1", sab=False)
        env = gym.wrappers.RecordEpisodeStatistics(env, buffer_length=num_episodes)
        env.action_space.seed(seed)
        rng = np.random.default_rng(seed)
        q_values = defaultdict(functools.partial(np.zeros, int(env.action_space.n)))
        epsilon, final_epsilon = 1.0, 0.1
        decay = epsilon / (schedule_episodes / 2)
        learning_rate, discount = 0.01, 0.95
        start = time.perf_counter()
        obs, _ = env.reset(seed=seed)
        for _ in range(num_episodes):
            done = False
            while not done:
                if rng.random() < epsilon:
                    action = env.action_space.sample()
                else:
                    action = int(np.argmax(q_values[obs]))
                next_obs, reward, terminated, truncated, _ = env.step(action)
                future = (not terminated) * np.max(q_values[next_obs])
                error = reward + discount * future - q_values[obs][action]
                q_values[obs][action] += learning_rate * error
                done = terminated or truncated
                obs = next_obs
                steps += 1
            epsilon = max(final_epsilon, epsilon - decay)
            obs, _ = env.reset()
        seconds += time.perf_counter() - start
        episodes += num_episodes
    return {
        "num_seeds": num_seeds,
        "episodes": episodes,
        "transitions": steps,
        "run_s": seconds,
        "episodes_per_s": episodes / seconds,
        "transitions_per_s": steps / seconds,
    }


def worker_n_step_compile(n: int, num_seeds: int) -> dict:
    """A cold compile of a study of n-step Sarsa with ``n`` steps (its program
    must not grow with ``n``: issue #32)."""
    os.environ["QJAX_CACHE_DIR"] = "off"
    import qjax  # before JAX starts (see qjax/runners/_xla.py)

    config = qjax.Config(algorithm=f"n_step_sarsa(n={n})", max_episodes=100)
    import jax

    start = time.perf_counter()
    study = qjax.Study(jax.random.key(0), config, num_seeds)
    setup = time.perf_counter() - start
    return {
        "n": n,
        "num_seeds": num_seeds,
        "setup_s": setup,
        "compile_s": study.compile(),
    }


WORKERS = {
    "study": worker_study,
    "n_step_compile": worker_n_step_compile,
    "startup": worker_startup,
    "trace": worker_trace,
    "vmap_train": worker_vmap_train,
    "gymnax_random": worker_gymnax_random,
    "env_random": worker_env_random,
    "article": worker_article,
    "c_loop": worker_c_loop,
    "task_c_loop": worker_task_c_loop,
    "jaxpr_ops": worker_jaxpr_ops,
    "numpy": worker_numpy,
    "blackjack_python": worker_blackjack_python,
}

# The other algorithms on the article's task, and the textbook's tasks with
# their defaults: one study of each, next to the same task stepped at random.
OTHER_STUDIES = (
    {"algorithm": "sarsa"},
    {"algorithm": "expected_sarsa"},
    {"algorithm": "double_q_learning"},
    {"env_id": "FrozenLake-v1"},
    {"env_id": "CliffWalking-v1"},
)


# Every built-in task with its defaults, then the other algorithms on the
# article's task: each study next to the task stepped at random and to the
# NumPy learner (benchmarks/numpy_learner.py) over as many seeds.
TASK_IDS = (
    "CartPole-v0", "CartPole-v1", "MountainCar-v0", "MountainCarContinuous-v0",
    "Acrobot-v1", "Pendulum-v1", "FrozenLake-v1", "FrozenLake8x8-v1",
    "FrozenLake-misc", "CliffWalking-v1", "Blackjack-v1", "FourRooms-misc",
    "DeepSea-bsuite", "Catch-bsuite", "UmbrellaChain-bsuite",
    "DiscountingChain-bsuite", "BernoulliBandit-misc", "GaussianBandit-misc",
    "Taxi-v3", "Taxi-v4", "WindyGridworld-sutton-barto", "DynaMaze-sutton-barto",
    "BlockingMaze-sutton-barto", "ShortcutMaze-sutton-barto",
)  # fmt: skip
# MountainCar-v0 tile coded too: the "mountaincar-tiles" preset (semi-gradient
# Sarsa over 16 tilings of 12 x 12), the tasks section's one config that is
# not a task's default, so that tile coding has a C loop to be read against.
MOUNTAIN_CAR_TILES = {"env_id": "MountainCar-v0", "preset": "mountaincar-tiles"}
# Every other algorithm on CartPole-v0 and on FrozenLake-v1, each read against
# Q-learning's row of its task (the README's figure).
OTHER_ALGORITHMS = (
    "sarsa", "expected_sarsa", "double_q_learning", "n_step_sarsa",
    "sarsa_lambda", "watkins_q_lambda", "dyna_q",
)  # fmt: skip
ALGORITHM_STUDIES = tuple({"algorithm": name} for name in OTHER_ALGORITHMS) + tuple(
    {"env_id": "FrozenLake-v1", "algorithm": name} for name in OTHER_ALGORITHMS
)
TASK_STUDIES = (
    tuple({"env_id": env_id} for env_id in TASK_IDS)
    + (MOUNTAIN_CAR_TILES,)
    + ALGORITHM_STUDIES
)
# Tasks whose default 1,024-seed study would run well over a minute here (an
# estimate from episodes x steps x seeds at the rates measured), with the
# max_episodes their row uses instead (the row says so): a rate needs no more.
TASK_CAPS = {
    "MountainCar-v0": 400,  # of 40,000 episodes of up to 200 steps
    "MountainCarContinuous-v0": 100,  # of 1,500 of up to 999 steps
    "Acrobot-v1": 200,  # of 3,000 of up to 500 steps
    "Pendulum-v1": 500,  # of 1,000 of 200 steps
    "FrozenLake8x8-v1": 800,  # of 4,000 of up to 200 steps
    # A row of a preset is capped by the preset's name: tile coding's sums
    # over 16 tilings make a transition several times a grid's.
    "mountaincar-tiles": 200,  # of 1,000 of up to 200 steps
}
# The smoke run's tasks: two whose studies the other studies already measure,
# and one algorithm against Q-learning on its task.
SMOKE_TASKS = (
    {"env_id": "FrozenLake-v1"},
    {"env_id": "CliffWalking-v1"},
    {"env_id": "FrozenLake-v1", "algorithm": "sarsa"},
)
# n of n-step Sarsa whose compile time --n-steps measures.
N_STEPS = (1, 16, 256)
# The algorithms benchmarks/numpy_learner.py has.
NUMPY_ALGORITHMS = ("q_learning", "sarsa", "expected_sarsa", "double_q_learning")
# Seconds the NumPy learner runs per measurement at most (it reports a rate).
NUMPY_SECONDS = 10.0


# --- orchestration -------------------------------------------------------------------


# The answer line of a worker process; whatever else it prints is ignored.
_ANSWER = "bench-answer: "


class _SharedWorker:
    """One worker process that runs worker after worker (``--serve``): the
    smoke run's way of paying the interpreter's and qjax's start-up once, not
    once per figure. It runs with the settings a fresh study worker sets
    (``QJAX_FUSE_LOOPS=1``, no compile cache) and drops JAX's in-memory
    caches before each worker, so a compile time is still a compilation;
    peak memory is the shared process's."""

    def __init__(self) -> None:
        self._process: subprocess.Popen | None = None

    def run(self, name: str, kwargs: dict) -> dict:
        if self._process is None:
            env = dict(os.environ, QJAX_FUSE_LOOPS="1", QJAX_CACHE_DIR="off")
            self._process = subprocess.Popen(
                [sys.executable, __file__, "--serve"], cwd=ROOT, env=env, text=True,
                stdin=subprocess.PIPE, stdout=subprocess.PIPE,
            )  # fmt: skip
        process = self._process
        process.stdin.write(json.dumps({"name": name, "kwargs": kwargs}) + "\n")
        process.stdin.flush()
        for line in process.stdout:
            if line.startswith(_ANSWER):
                answer = json.loads(line[len(_ANSWER) :])
                if "error" in answer:
                    raise RuntimeError(
                        f"benchmark worker {name} {kwargs} failed:\n{answer['error']}"
                    )
                return answer["result"]
        self.close()
        raise RuntimeError(f"benchmark worker {name} {kwargs}: the process ended")

    def close(self) -> None:
        if self._process is not None:
            self._process.stdin.close()
            self._process.wait()
            self._process = None


# Set by main() for --smoke (None: every worker in a fresh process).
_shared: _SharedWorker | None = None


def _needs_own_process(name: str, kwargs: dict) -> bool:
    """A cold or warm process is the measurement itself, and XLA reads the
    loop-fusion setting once per process."""
    return name == "startup" or not kwargs.get("fused", True)


def _serve() -> int:
    """``--serve``: runs the workers named on stdin, one JSON request a line,
    answering each on stdout."""
    import traceback

    import jax

    for line in sys.stdin:
        request = json.loads(line)
        jax.clear_caches()
        try:
            answer = {"result": WORKERS[request["name"]](**request["kwargs"])}
        except Exception:  # noqa: BLE001 - reported to the parent, which raises
            answer = {"error": traceback.format_exc()}
        print(_ANSWER + json.dumps(answer), flush=True)
    return 0


def _run_worker(name: str, _env: dict | None = None, **kwargs) -> dict:
    """Runs worker ``name`` in a fresh process (or the smoke run's shared one);
    ``_env`` sets (a string) or removes (None) environment variables, and
    always takes a fresh process."""
    if _shared is not None and _env is None and not _needs_own_process(name, kwargs):
        return _shared.run(name, kwargs)
    env = dict(os.environ)
    for var, value in (_env or {}).items():
        if value is None:
            env.pop(var, None)
        else:
            env[var] = value
    cmd = [sys.executable, __file__, "--worker", name, "--kwargs", json.dumps(kwargs)]
    out = subprocess.run(
        cmd, capture_output=True, text=True, cwd=ROOT, env=env, check=False
    )
    if out.returncode != 0:
        raise RuntimeError(f"benchmark worker {name} {kwargs} failed:\n{out.stderr}")
    return json.loads(out.stdout.strip().splitlines()[-1])


def _median_runs(name: str, repeats: int, first: dict | None = None, **kwargs) -> dict:
    """Medians over ``repeats`` runs of a worker (plus ``first``, a run already
    made, when given) of its numeric figures, with the runs themselves; a
    first run that is a skip (``{"skipped": why}``) is returned as it is."""
    runs = [first] if first is not None else [_run_worker(name, **kwargs)]
    if "skipped" in runs[0]:  # nothing to take medians of, nor to repeat
        return runs[0]
    more = repeats if first is not None else repeats - 1
    runs += [_run_worker(name, **kwargs) for _ in range(more)]
    return _medians(runs)


def _medians(runs: list[dict]) -> dict:
    """The medians of the runs' numeric figures, with the runs themselves."""
    keys = [k for k, v in runs[0].items() if isinstance(v, int | float)]
    summary = {k: statistics.median(r[k] for r in runs) for k in keys}
    summary["runs"] = runs
    return summary


def _paired_runs(repeats: int, q_kwargs: dict, kwargs: dict) -> dict:
    """An algorithm's study and Q-learning's on the same task, run in turn
    (Q-learning, the algorithm, ``repeats`` times), so that a drift of the
    machine's speed moves both: the algorithm's medians as ``study``, and
    ``over_q_learning``, the median of the ratios of each pair's rates."""
    pairs = [
        (_run_worker("study", **q_kwargs), _run_worker("study", **kwargs))
        for _ in range(repeats)
    ]
    return {
        "study": _medians([run for _, run in pairs]),
        "over_q_learning": statistics.median(
            run["transitions_per_s"] / q["transitions_per_s"] for q, run in pairs
        ),
        "q_learning_transitions_per_s": [q["transitions_per_s"] for q, _ in pairs],
    }


def _machine() -> dict:
    import jax

    return {
        "platform": platform.platform(),
        "processor": platform.processor() or platform.machine(),
        "cpu_count": os.cpu_count(),
        "python": platform.python_version(),
        "jax": jax.__version__,
        "date": time.strftime("%Y-%m-%d"),
        # What wrote the file (the docs' performance page shows it).
        "command": shlex.join(["python", "benchmarks/bench.py", *sys.argv[1:]]),
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--smoke", action="store_true", help="tiny sizes, for CI")
    parser.add_argument("--million", action="store_true", help="add 1,000,000 seeds")
    parser.add_argument(
        "--device",
        action="store_true",
        help="only 1,024, 65,536 and 1,048,576 seeds on the default device (a GPU)",
    )
    parser.add_argument(
        "--skip-others",
        action="store_true",
        help="skip the other algorithms' and tasks' studies (the longest part)",
    )
    parser.add_argument(
        "--tasks",
        action="store_true",
        help="only every built-in task's study against random stepping and NumPy",
    )
    parser.add_argument(
        "--task-seeds", type=int, default=1024, help="seeds of the --tasks studies"
    )
    parser.add_argument(
        "--threads",
        action="store_true",
        help="only the studies with XLA's default intra-op threads and with one",
    )
    parser.add_argument(
        "--n-steps",
        action="store_true",
        help="only the cold compile of n-step Sarsa's study at n = 1, 16 and 256",
    )
    parser.add_argument(
        "--task-ids",
        default="",
        help="with --tasks: only these comma-separated env ids (and the FrozenLake C"
        " loop and Blackjack rows only if FrozenLake-v1 and Blackjack-v1 are among"
        " them),"
        " merged into the JSON's rows by config (the other rows stay)",
    )
    parser.add_argument(
        "--algorithm-rows",
        action="store_true",
        help="with --tasks: only the other algorithms' rows (of the tasks that"
        " --task-ids names, or all), each study run in turn with Q-learning's on"
        " its task, merged into the JSON's rows as with --task-ids",
    )
    parser.add_argument("--repeats", type=int, default=3, help="runs per figure")
    parser.add_argument("--json", type=Path, default=None, help="where the JSON goes")
    parser.add_argument("--worker", help=argparse.SUPPRESS)
    parser.add_argument("--kwargs", default="{}", help=argparse.SUPPRESS)
    parser.add_argument("--serve", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)

    if args.worker:
        print(json.dumps(WORKERS[args.worker](**json.loads(args.kwargs))))
        return 0
    if args.serve:
        return _serve()
    if args.smoke:
        global _shared
        _shared = _SharedWorker()
        try:
            return _main(args, parser)
        finally:
            _shared.close()
            _shared = None
    return _main(args, parser)


def _main(args: argparse.Namespace, parser: argparse.ArgumentParser) -> int:
    if args.json is None:
        name = "results_device.json" if args.device else "results.json"
        name = "results_tasks.json" if args.tasks else name
        name = "results_threads.json" if args.threads else name
        name = "results_n_steps.json" if args.n_steps else name
        args.json = ROOT / "benchmarks" / name
    if args.device:
        return _device_main(args)
    if args.n_steps:
        report = {"machine": _machine(), "n_steps": []}
        for n in N_STEPS:
            row = _median_runs("n_step_compile", args.repeats, n=n, num_seeds=64)
            report["n_steps"].append(row)
            print(
                f"n-step Sarsa, n = {n}: cold compile {row['compile_s']:.2f} s"
                f" (setup {row['setup_s']:.2f} s), 64 seeds",
                flush=True,
            )
        _write(args.json, report)
        return 0
    if args.threads:
        repeats = 1 if args.smoke else args.repeats
        report = {"machine": _machine()}
        report["threads"] = _threads_section(args.smoke, repeats)
        _write(args.json, report)
        return 0
    if args.tasks:
        report = {"machine": _machine()}
        repeats = 1 if args.smoke else args.repeats
        seeds = 8 if args.smoke else args.task_seeds
        only = tuple(x for x in args.task_ids.split(",") if x)
        unknown = sorted(set(only) - set(TASK_IDS))
        if unknown:
            parser.error(
                f"--task-ids: not in bench.py's TASK_IDS: {', '.join(unknown)}"
            )
        earlier = None
        partial = bool(only) or args.algorithm_rows
        if partial and not args.smoke and args.json.exists():
            # Only some tasks: the other rows (and the C loop and Blackjack
            # rows, unless measured again) stay as the file has them.
            previous = json.loads(args.json.read_text())
            earlier, report = _partial_report(
                previous, report["machine"], only, args.algorithm_rows
            )
            print(
                f"--tasks: merging into {args.json} ({len(earlier)} rows there)",
                flush=True,
            )
        _tasks_section(
            report, args.smoke, repeats, seeds, {}, args.json, only, earlier,
            algorithms_only=args.algorithm_rows,
        )  # fmt: skip
        _write(args.json, report)
        return 0

    if args.smoke:
        sizes, unfused_sizes, repeats, max_episodes = (1, 8), (8,), 1, 40
        article_seeds, gymnax_steps, startup_seeds = 1, 100, 8
    else:
        sizes, repeats, max_episodes = (1, 64, 1000, 1024, 16384), args.repeats, None
        unfused_sizes = (1000, 1024, 16384)
        article_seeds, gymnax_steps, startup_seeds = 3, 1000, 64

    report: dict = {"machine": _machine(), "config": "qjax.Config()", "study": []}
    if max_episodes is not None:
        report["config"] = f"qjax.Config(max_episodes={max_episodes})"
    report["startup"] = _startup(startup_seeds, repeats, 8 if args.smoke else 100)
    print(_startup_lines(report["startup"]), flush=True)
    for n in sizes:
        row = _median_runs(
            "study", repeats, num_seeds=n, summary_only=False, max_episodes=max_episodes
        )
        report["study"].append(row)
        print(_study_line(row), flush=True)
    # The same, with XLA running the loop kernel by kernel (QJAX_FUSE_LOOPS=0).
    report["study_kernel_by_kernel"] = []
    for n in unfused_sizes:
        row = _median_runs(
            "study", repeats, num_seeds=n, summary_only=False,
            max_episodes=max_episodes, fused=False,
        )  # fmt: skip
        report["study_kernel_by_kernel"].append(row)
        print(_study_line(row), flush=True)
    if args.million:
        row = _median_runs(
            "study", 1, num_seeds=1_000_000, summary_only=True, max_episodes=None
        )
        report["million_summary_only"] = row
        print(_study_line(row), flush=True)
    report["other_studies"] = []
    other_seeds = 8 if args.smoke else 1024
    random_rates: dict[str, float] = {}
    measured: dict[str, dict] = {}  # rows the tasks section can reuse
    for fields in () if args.skip_others else OTHER_STUDIES:
        kwargs = dict(
            num_seeds=other_seeds, summary_only=False, max_episodes=max_episodes,
            config=fields,
        )  # fmt: skip
        row = _median_runs("study", repeats, **kwargs)
        measured[json.dumps(kwargs, sort_keys=True)] = row
        env_id = fields.get("env_id", "CartPole-v0")
        if env_id not in random_rates:
            random_rates[env_id] = _median_runs(
                "env_random", repeats, env_id=env_id, num_seeds=other_seeds,
                num_steps=gymnax_steps,
            )["env_steps_per_s"]  # fmt: skip
        measured[f"random {env_id} {other_seeds}"] = random_rates[env_id]
        row = dict(row)
        row["random_env_steps_per_s"] = random_rates[env_id]
        row["over_random_stepping"] = row["transitions_per_s"] / random_rates[env_id]
        report["other_studies"].append(row)
        print(_study_line(row), flush=True)
    report["article"] = _median_runs(
        "article", repeats, num_seeds=article_seeds, max_episodes=max_episodes
    )
    report["gymnax_random"] = _median_runs(
        "gymnax_random", repeats, num_seeds=1024 if not args.smoke else 8,
        num_steps=gymnax_steps,
    )  # fmt: skip
    report["vmap_train"] = _median_runs(
        "vmap_train",
        1 if args.smoke else repeats,
        num_seeds=1024 if not args.smoke else 8,
    )
    # The C loop may be skipped (no compiler); a skip has no numbers to take
    # medians of, so the first run decides and only a real one is repeated.
    c_kwargs = {
        "num_seeds": 1024 if not args.smoke else 8,
        "threads": os.cpu_count() or 1,
    }
    first = _run_worker("c_loop", **c_kwargs)
    if "skipped" in first:
        report["c_loop"] = first
        print(f"plain C loop skipped: {first['skipped']}", flush=True)
    else:
        report["c_loop"] = _median_runs("c_loop", repeats - 1, first=first, **c_kwargs)
    c_rate = report["c_loop"].get("transitions_per_s")
    article_rate = report["article"]["transitions_per_s"]
    gymnax_rate = report["gymnax_random"]["env_steps_per_s"]
    vmap_rate = report["vmap_train"]["transitions_per_s"]
    report["ratios"] = {}
    for mode in ("study", "study_kernel_by_kernel"):
        at = {row["num_seeds"]: row for row in report[mode]}
        rate = at.get(1024, report[mode][-1])["transitions_per_s"]
        report["ratios"][mode] = {
            "over_article": rate / article_rate,
            "over_gymnax_random": rate / gymnax_rate,
            "over_vmap_train": rate / vmap_rate,
        }
        if c_rate:
            report["ratios"][mode]["over_c_loop"] = rate / c_rate
    print(_baseline_lines(report), flush=True)
    report["threads"] = _threads_section(args.smoke, repeats)
    if not args.skip_others:
        seeds = 8 if args.smoke else args.task_seeds
        _tasks_section(report, args.smoke, repeats, seeds, measured, args.json)
    _write(args.json, report)
    return 0


def _tasks_section(
    report: dict,
    smoke: bool,
    repeats: int,
    num_seeds: int,
    measured: dict,
    path: Path | None = None,
    only: tuple[str, ...] = (),
    earlier: list[dict] | None = None,
    algorithms_only: bool = False,
) -> None:
    """Every built-in task's study (MountainCar's tiles, the other algorithms'
    on CartPole-v0) next to the task stepped at random, the NumPy learner and
    the C loop, over the same seeds, with the jaxpr operations of one
    transition; the FrozenLake C loop; Blackjack against Gymnasium's tutorial
    loop.

    ``measured`` holds rows the other studies measured already (same worker,
    same arguments), which are reused rather than run again. With ``path``,
    the report is written there after each row (the section runs long).
    ``earlier`` holds rows of an earlier report that this one keeps: a row
    measured now replaces the one of the same config, the others stay.
    ``algorithms_only`` keeps only the other algorithms' rows (and leaves out
    the FrozenLake C loop and Blackjack rows).
    """
    studies = SMOKE_TASKS if smoke else TASK_STUDIES
    if only:
        studies = tuple(f for f in studies if f.get("env_id", "CartPole-v0") in only)
    if algorithms_only:
        studies = tuple(f for f in studies if "algorithm" in f)
    steps = 100 if smoke else 1000
    numpy_seconds = 2.0 if smoke else NUMPY_SECONDS
    caps = [
        40 if smoke else TASK_CAPS.get(f.get("preset", f.get("env_id", "CartPole-v0")))
        for f in studies
    ]
    # Tracing only, deterministic: one process for every row, no repeats.
    ops = _run_worker(
        "jaxpr_ops",
        configs=[
            {**f, **({} if cap is None else {"max_episodes": cap})}
            for f, cap in zip(studies, caps, strict=True)
        ],
    )
    threads = os.cpu_count() or 1
    rows = []
    for fields, cap, jaxpr_ops in zip(studies, caps, ops, strict=True):
        env_id = fields.get("env_id", "CartPole-v0")
        kwargs = dict(
            num_seeds=num_seeds, summary_only=False, max_episodes=cap, config=fields
        )
        key = json.dumps(kwargs, sort_keys=True)
        paired = None
        if "algorithm" in fields:  # side by side with Q-learning on its task
            q_kwargs = {**kwargs, "config": {"env_id": env_id}}
            paired = _paired_runs(repeats, q_kwargs, kwargs)
            measured[key] = paired["study"]
        if key not in measured:
            measured[key] = _median_runs("study", repeats, **kwargs)
        study = measured[key]
        if f"random {env_id} {num_seeds}" not in measured:
            measured[f"random {env_id} {num_seeds}"] = _median_runs(
                "env_random", repeats, env_id=env_id, num_seeds=num_seeds,
                num_steps=steps,
            )["env_steps_per_s"]  # fmt: skip
        random_rate = measured[f"random {env_id} {num_seeds}"]
        algorithm = fields.get("algorithm", "q_learning")
        if "preset" in fields:  # it learns the task's defaults only
            numpy_row = {"env_id": env_id, "skipped": "a preset, not the defaults"}
        elif algorithm not in NUMPY_ALGORITHMS:
            numpy_row = {"env_id": env_id, "skipped": f"no NumPy {algorithm}"}
        else:
            numpy_row = _median_runs(
                "numpy", repeats, env_id=env_id, num_seeds=num_seeds,
                max_episodes=cap, max_seconds=numpy_seconds,
                algorithm=fields.get("algorithm", "q_learning"),
            )  # fmt: skip
        c_row = _median_runs(
            "task_c_loop", repeats, num_seeds=num_seeds, threads=threads,
            config=fields, max_episodes=cap,
        )  # fmt: skip
        rate = study["transitions_per_s"]
        row = {
            "config": fields,
            "num_seeds": num_seeds,
            "max_episodes_cap": cap,
            "study": study,
            "random_env_steps_per_s": random_rate,
            "numpy": numpy_row,
            "transitions_per_s": rate,
            "over_random_stepping": rate / random_rate,
            # None where the NumPy learner has no stepper (numpy says why).
            "over_numpy": (
                None
                if "skipped" in numpy_row
                else rate / numpy_row["transitions_per_s"]
            ),
            # The same learner as a plain C loop (None where it has none; the
            # row's c_loop says why), and the two learned scores.
            "c_loop": c_row,
            "over_c_loop": (
                None if "skipped" in c_row else rate / c_row["transitions_per_s"]
            ),
            "last_100_return": study["last_100_return"],
            "c_last_100_return": c_row.get("last_return"),
            "jaxpr_ops": jaxpr_ops,
            "date": time.strftime("%Y-%m-%d"),
        }
        if paired is not None:
            row["over_q_learning"] = paired["over_q_learning"]
            row["q_learning_transitions_per_s"] = paired["q_learning_transitions_per_s"]
        rows.append(row)
        print(_task_line(row), flush=True)
        report["tasks"] = _merged_rows(earlier, rows)
        if path is not None:
            _write(path, report, quiet=True)
    print(_tasks_table(report.get("tasks", rows)), flush=True)

    ids = {f.get("env_id", "CartPole-v0") for f in studies}
    if algorithms_only:
        return
    if "FrozenLake-v1" in ids:
        _frozen_lake_c_row(report, rows, repeats, num_seeds)
    if not only or "Blackjack-v1" in ids:
        _blackjack_row(report, smoke, repeats)


# What a partial run records of its machine (the file's ``machine`` has more).
MACHINE_FIELDS = ("platform", "processor", "cpu_count", "python", "jax")


def _partial_report(
    previous: dict, machine: dict, only: tuple[str, ...], algorithm_rows: bool
) -> tuple[list[dict], dict]:
    """The rows a partial ``--tasks`` run starts from and the report it writes.

    The file's rows keep their dates (a row without one takes the file's),
    and its machine, date and command stay those of the run that wrote it;
    the partial run is listed after them in ``machine["merged"]`` with the
    rows it measures again (``--task-ids``' ids, or the algorithm rows).
    """
    earlier = previous.get("tasks", [])
    date = previous.get("machine", {}).get("date")
    for row in earlier:
        row.setdefault("date", date)
    if algorithm_rows:
        rows = "the algorithm rows of " + (", ".join(only) or "every task")
    else:
        rows = sorted(only)
    merges = [*previous.get("machine", {}).get("merged", [])]
    merges.append(
        {
            "date": machine["date"],
            "command": machine["command"],
            "rows": rows,
            # The partial run's own machine, in case it is not the file's.
            **{k: machine.get(k) for k in MACHINE_FIELDS},
        }
    )
    kept = {**previous.get("machine", machine), "merged": merges}
    return earlier, {**previous, "machine": kept}


def _merged_rows(earlier: list[dict] | None, rows: list[dict]) -> list[dict]:
    """``earlier``'s task rows with those of ``rows`` put in by config (a row
    of the same config replaced), in ``TASK_STUDIES``' order (others last)."""
    order = {json.dumps(f, sort_keys=True): i for i, f in enumerate(TASK_STUDIES)}
    by_config = {json.dumps(r["config"], sort_keys=True): r for r in earlier or ()}
    by_config.update({json.dumps(r["config"], sort_keys=True): r for r in rows})
    keys = sorted(by_config, key=lambda k: order.get(k, len(order)))
    return [by_config[k] for k in keys]


def _frozen_lake_c_row(report: dict, rows: list, repeats: int, num_seeds: int) -> None:
    """FrozenLake-v1's study against the same learner as a plain C loop."""
    c_kwargs = {
        "num_seeds": num_seeds,
        "threads": os.cpu_count() or 1,
        "source": "c_loop_frozenlake.c",
    }
    first = _run_worker("c_loop", **c_kwargs)
    if "skipped" in first:
        c_row = first
        print(f"FrozenLake C loop skipped: {first['skipped']}", flush=True)
    else:
        c_row = _median_runs("c_loop", repeats - 1, first=first, **c_kwargs)
        lake = next(r for r in rows if r["config"] == {"env_id": "FrozenLake-v1"})
        c_row["study_transitions_per_s"] = lake["transitions_per_s"]
        c_row["study_over_c_loop"] = (
            lake["transitions_per_s"] / c_row["transitions_per_s"]
        )
        print(
            f"FrozenLake-v1 as a plain C loop ({int(c_row['threads'])} threads,"
            f" {int(c_row['num_seeds']):,} seeds):"
            f" {c_row['transitions_per_s'] / 1e6:.1f} M transitions/s; the study"
            f" is {c_row['study_over_c_loop']:.2f}x that",
            flush=True,
        )
    report["c_loop_frozenlake"] = c_row


def _blackjack_row(report: dict, smoke: bool, repeats: int) -> None:
    """Blackjack's study against Gymnasium's tutorial loop, per episode."""
    # Blackjack: a 100,000-episode study of 64 seeds against Gymnasium's
    # tutorial loop, per episode (the Python loop runs 4 of the seeds, 5,000
    # episodes each: it is one seed after the other, so that is its rate).
    seeds, episodes = (2, 200) if smoke else (64, 100_000)
    python_seeds, python_episodes = (2, 200) if smoke else (4, 5_000)
    study = _median_runs(
        "study", repeats, num_seeds=seeds, summary_only=False,
        max_episodes=episodes, config={"env_id": "Blackjack-v1"},
    )  # fmt: skip
    python = _median_runs(
        "blackjack_python", repeats, num_seeds=python_seeds,
        num_episodes=python_episodes, schedule_episodes=episodes,
    )  # fmt: skip
    report["blackjack"] = {
        "study": study,
        "python": python,
        "study_episodes_per_s": study["episodes_per_s"],
        "python_episodes_per_s": python["episodes_per_s"],
        "over_python": study["episodes_per_s"] / python["episodes_per_s"],
    }
    print(
        f"Blackjack-v1, {seeds} seeds: study of {episodes:,} episodes each"
        f" {study['episodes_per_s'] / 1e3:.0f} k episodes/s (run"
        f" {study['run_s']:.1f} s, compile {study['compile_s']:.1f} s);"
        f" Gymnasium's tutorial loop ({python_episodes:,} episodes each)"
        f" {python['episodes_per_s'] / 1e3:.1f} k episodes/s;"
        f" the study is {report['blackjack']['over_python']:.1f}x as fast per episode",
        flush=True,
    )


# XLA:CPU's intra-op threads: one per core by default, or PJRT_NPROC of them
# (read when JAX starts its CPU client). Each study runs on one device: a
# client with more devices keeps at least one thread per device.
THREAD_STUDIES = (
    ({"env_id": "MountainCar-v0"}, 8, 2000),  # 6,400 x 3 table: kernel by kernel
    ({}, 1024, None),  # Config(): one kernel
)
THREAD_SETTINGS = (("default", None), ("one", "1"))


def _threads_section(smoke: bool, repeats: int) -> list[dict]:
    """Each study with XLA's default threads and with one, in fresh processes,
    the two alternating; medians of ``repeats`` pairs."""
    rows = []
    for fields, seeds, episodes in THREAD_STUDIES[:1] if smoke else THREAD_STUDIES:
        kwargs = dict(
            num_seeds=seeds, summary_only=True, max_episodes=40 if smoke else episodes,
            config=fields, cpu_devices=1,
        )  # fmt: skip
        runs: dict[str, list[dict]] = {name: [] for name, _ in THREAD_SETTINGS}
        for _ in range(repeats):
            for name, value in THREAD_SETTINGS:
                env = {"PJRT_NPROC": value, "NPROC": None}
                if value is None and not any(map(os.environ.get, env)):
                    # The default already: the smoke run's shared worker, on
                    # that process's devices (only the figures' presence counts).
                    env = None
                runs[name].append(_run_worker("study", _env=env, **kwargs))
        row = {"config": dict(fields), "num_seeds": seeds}
        for name, done in runs.items():
            row[name] = {
                k: statistics.median(r[k] for r in done)
                for k in ("compile_s", "run_s", "transitions_per_s", "transitions")
            }
            row[name]["runs"] = done
        row["one_over_default"] = (
            row["one"]["transitions_per_s"] / row["default"]["transitions_per_s"]
        )
        row["same_transitions"] = all(
            a["transitions"] == b["transitions"]
            for a, b in zip(runs["default"], runs["one"], strict=True)
        )
        rows.append(row)
        print(_threads_line(row), flush=True)
    return rows


def _threads_line(row: dict) -> str:
    name = row["config"].get("env_id", "Config()")
    return (
        f"XLA threads, {name}, {row['num_seeds']} seeds, one device: run"
        f" {row['default']['run_s']:.2f} s with one per core,"
        f" {row['one']['run_s']:.2f} s with one (PJRT_NPROC=1):"
        f" {row['one_over_default']:.2f}x the rate, same transitions:"
        f" {row['same_transitions']}"
    )


def _startup(num_seeds: int, repeats: int, train_seeds: int = 100) -> dict:
    """Cold and warm processes side by side: each pair shares a fresh cache.

    A pair of ``num_seeds``-seed study workers, a pair of ``qjax train --seeds
    train_seeds --out DIR`` commands (the README's quick start, pictures
    included) and ``python -c "import gymnax"``, the floor every process that
    trains pays, all from process start to exit; and the tracing of the loop.
    """
    cold, warm, train_cold, train_warm, gymnax = [], [], [], [], []
    for _ in range(repeats):
        gymnax.append(_wall([sys.executable, "-c", "import gymnax"]))
        with tempfile.TemporaryDirectory() as cache:
            for runs in (cold, warm):
                started = time.time()
                row = _run_worker(
                    "startup", num_seeds=num_seeds, cache_dir=cache, started=started
                )
                row["wall_s"] = time.time() - started  # to the process's exit
                runs.append(row)
        with tempfile.TemporaryDirectory() as cache:
            env = dict(os.environ, QJAX_CACHE_DIR=cache)
            for i, runs in enumerate((train_cold, train_warm)):
                out = Path(cache) / f"run{i}"
                command = [sys.executable, "-m", "qjax", "train", "--seeds"]
                command += [str(train_seeds), "--out", str(out), "--no-progress"]
                runs.append({"wall_s": _wall(command, env=env)})
    out = {}
    named = (
        ("cold", cold), ("warm", warm), ("train_cold", train_cold),
        ("train_warm", train_warm),
    )  # fmt: skip
    for name, runs in named:
        keys = [k for k, v in runs[0].items() if isinstance(v, int | float)]
        out[name] = {k: statistics.median(r[k] for r in runs) for k in keys}
        out[name]["runs"] = runs
    out["train_seeds"] = train_seeds
    out["warm_over_cold"] = statistics.median(
        w["wall_s"] / c["wall_s"] for c, w in zip(cold, warm, strict=True)
    )
    out["import_gymnax_s"] = statistics.median(gymnax)
    out["import_gymnax_runs"] = gymnax
    out["trace"] = _median_runs("trace", repeats, num_seeds=num_seeds)
    base = out["import_gymnax_s"]
    out["targets"] = {
        "train_warm_s": [out["train_warm"]["wall_s"], base + 2.5],
        "study_warm_s": [out["warm"]["wall_s"], base + 1.0],
        "study_cold_s": [out["cold"]["wall_s"], 3 * base],
        # A warm process loads the loop from the export cache instead of
        # tracing it: its whole compile phase bounds what tracing is left.
        "warm_loop_s": [out["warm"]["compile_s"], 0.5],
    }
    return out


def _wall(command: list[str], env: dict | None = None) -> float:
    """Seconds from starting ``command`` to its exit (it must succeed)."""
    started = time.time()
    done = subprocess.run(
        command, cwd=ROOT, env=env, capture_output=True, text=True, check=False
    )
    if done.returncode != 0:
        raise RuntimeError(f"{command} failed:\n{done.stderr}")
    return time.time() - started


def _startup_lines(startup: dict) -> str:
    lines = []
    for name in ("cold", "warm"):
        r = startup[name]
        lines.append(
            f"{name} process, {int(r['num_seeds'])}-seed study of Config():"
            f" wall {r['wall_s']:.2f} s = launch {r['launch_s']:.2f}"
            f" + import {r['import_s']:.2f} + setup {r['setup_s']:.2f}"
            f" + compile {r['compile_s']:.2f} + run {r['run_s']:.2f}"
            f" + result {r['result_s']:.2f} + exit"
            f" {r['wall_s'] - r['to_result_s']:.2f}"
        )
    lines.append(f"warm / cold wall time: {startup['warm_over_cold']:.2f}")
    seeds = startup["train_seeds"]
    for name in ("train_cold", "train_warm"):
        lines.append(
            f"{name[6:]} `qjax train --seeds {seeds} --out DIR`, start to exit:"
            f" {startup[name]['wall_s']:.2f} s"
        )
    lines.append(f'python -c "import gymnax": {startup["import_gymnax_s"]:.2f} s')
    trace = startup["trace"]
    lines.append(
        f"tracing the loop: {trace['trace_s']:.2f} s (lowering it"
        f" {trace['lower_s']:.2f} s); a warm process does neither"
    )
    for name, (value, bound) in startup["targets"].items():
        verdict = "met" if value <= bound else "not met"
        lines.append(f"target {name}: {value:.2f} s <= {bound:.2f} s: {verdict}")
    return "\n".join(lines)


DEVICE_SIZES = ((1024, False), (65536, True), (1_048_576, True))


def _device_main(args) -> int:
    """``--device``: the study of Config() at GPU sizes on the default device."""
    report: dict = {"machine": _machine(), "config": "qjax.Config()", "study": []}
    for n, summary_only in DEVICE_SIZES:
        repeats = 1 if n > 100_000 else args.repeats
        row = _median_runs(
            "study", repeats, num_seeds=n, summary_only=summary_only, max_episodes=None
        )
        report["study"].append(row)
        print(_study_line(row), flush=True)
    _write(args.json, report)
    return 0


def _write(path: Path, report: dict, quiet: bool = False) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".json.tmp")
    tmp.write_text(json.dumps(report, indent=2) + "\n")
    os.replace(tmp, path)
    if not quiet:
        print(f"wrote {path}")


def _study_line(row: dict) -> str:
    mode = "summary" if row.get("summary_only") else "full"
    if not row.get("fused", True):
        mode += ", kernel by kernel"
    fields = row.get("runs", [row])[0].get("config") or {}
    what = ", ".join(f"{k}={v}" for k, v in fields.items() if k != "max_episodes")
    extra = ""
    if "over_random_stepping" in row:
        extra = (
            f", {row['over_random_stepping']:.1f}x random stepping"
            f" ({row['random_env_steps_per_s'] / 1e6:.1f} M/s)"
        )
    return (
        f"study {what or 'Config()'}: "
        f"{int(row['num_seeds']):>9,} seeds ({mode}, {int(row['devices'])}"
        f" {row['runs'][0].get('platform', 'cpu')} dev,"
        f" blocks of {int(row['block_seeds'])}):"
        f" compile {row['compile_s']:.2f} s, setup {row['setup_s']:.2f} s,"
        f" run {row['run_s']:.2f} s, end-to-end {row['end_to_end_s']:.2f} s,"
        f" {row['transitions_per_s'] / 1e6:.1f} M transitions/s,"
        f" wasted {100 * row['wasted_fraction']:.1f}%,"
        f" peak RSS {row['peak_rss_mib']:.0f} MiB" + extra
    )


def _task_name(fields: dict) -> str:
    """A tasks row's name: the task, and the algorithm or preset if not its
    defaults'."""
    what = fields.get("env_id", "CartPole-v0")
    for key in ("algorithm", "preset"):
        if key in fields:
            what += f", {fields[key]}"
    return what


def _score(value) -> str:
    return "–" if value is None or value != value else f"{value:.3f}"


def _task_line(row: dict) -> str:
    """One row of the tasks table (the header is in the first line printed)."""
    study, numpy_row = row["study"], row["numpy"]
    extra = ""
    if row.get("max_episodes_cap") is not None:
        extra += f", max_episodes capped at {row['max_episodes_cap']:,}"
    if "over_q_learning" in row:
        extra += f", {row['over_q_learning']:.2f}x the Q-learning study"
    if row.get("over_numpy") is None:
        numpy_part = f"NumPy skipped ({numpy_row.get('skipped')})"
        ratio_part = ""
    else:
        numpy_part = f"NumPy {numpy_row['transitions_per_s'] / 1e6:.2f} M/s"
        ratio_part = f", study/NumPy {row['over_numpy']:.1f}x"
    c_row = row.get("c_loop") or {"skipped": "not run"}
    if row.get("over_c_loop") is None:
        c_part = f"; C loop skipped ({c_row.get('skipped')})"
    else:
        c_part = (
            f"; C loop ({c_row['runs'][0]['source']})"
            f" {c_row['transitions_per_s'] / 1e6:.1f}"
            f" M/s, study/C {row['over_c_loop']:.3f}x"
        )
    return (
        f"task {_task_name(row['config'])} ({int(row['num_seeds']):,} seeds): study"
        f" {row['transitions_per_s'] / 1e6:.2f} M transitions/s (run"
        f" {study['run_s']:.1f} s, compile {study['compile_s']:.1f} s), random"
        f" stepping {row['random_env_steps_per_s'] / 1e6:.2f} M/s, {numpy_part};"
        f" study/random {row['over_random_stepping']:.2f}x" + ratio_part + c_part
        + f"; last-100 return: study {_score(row.get('last_100_return'))},"
        f" C {_score(row.get('c_last_100_return'))};"
        f" {row.get('jaxpr_ops', '–')} jaxpr ops per transition" + extra
    )  # fmt: skip


def _tasks_table(rows: list[dict]) -> str:
    """The tasks section as a Markdown table (rates in millions per second;
    scores: the mean return of the last 100 episodes, qjax's and the C
    loop's)."""
    lines = [
        "| task | study M/s | wasted | random stepping M/s | NumPy M/s | C loop M/s"
        " | study / random | study / NumPy | study / C | / Q-learning study"
        " | score: study | score: C | jaxpr ops | note |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for row in rows:
        note = []
        if row.get("max_episodes_cap") is not None:
            note.append(f"max_episodes={row['max_episodes_cap']:,}")
        q_ratio = row.get("over_q_learning")
        over_numpy = row.get("over_numpy")
        if over_numpy is None:
            # The NumPy learner learns a task's defaults, not a preset.
            preset = "preset" in row["config"]
            note.append("NumPy: defaults only" if preset else "no NumPy stepper")
            numpy_rate, over_numpy = "–", "–"
        else:
            numpy_rate = f"{row['numpy']['transitions_per_s'] / 1e6:.2f}"
            over_numpy = f"{over_numpy:.1f}x"
        over_c = row.get("over_c_loop")
        if over_c is None:
            c_rate, over_c = "–", "–"
        else:
            c_rate = f"{row['c_loop']['transitions_per_s'] / 1e6:.1f}"
            over_c = f"{over_c:.3f}x"
        lines.append(
            f"| {_task_name(row['config'])} | {row['transitions_per_s'] / 1e6:.2f}"
            f" | {row['study']['wasted_fraction']:.0%}"
            f" | {row['random_env_steps_per_s'] / 1e6:.2f}"
            f" | {numpy_rate} | {c_rate}"
            f" | {row['over_random_stepping']:.2f}x | {over_numpy} | {over_c}"
            f" | {'–' if q_ratio is None else f'{q_ratio:.2f}x'}"
            f" | {_score(row.get('last_100_return'))}"
            f" | {_score(row.get('c_last_100_return'))}"
            f" | {row.get('jaxpr_ops', '–')}"
            f" | {', '.join(note) or '–'} |"
        )
    return "\n".join(lines)


_MODE_NAMES = {"study": "default", "study_kernel_by_kernel": "kernel by kernel"}


def _baseline_lines(report: dict) -> str:
    a, g, v, r = (
        report["article"],
        report["gymnax_random"],
        report["vmap_train"],
        report["ratios"],
    )
    c = report.get("c_loop") or {"skipped": "not run"}
    if "skipped" in c:
        c_line = f"plain C loop: skipped ({c['skipped']})"
    else:
        c_line = (
            f"plain C loop (cc -O2, {int(c['threads'])} threads,"
            f" {int(c['num_seeds']):,} seeds):"
            f" {c['transitions_per_s'] / 1e6:.1f} M transitions/s"
        )
    return "\n".join(
        [
            f"article loop on Gymnasium ({int(a['num_seeds'])} seeds):"
            f" {a['transitions_per_s'] / 1e3:.0f} k transitions/s",
            f"gymnax random policy, vmap over {int(g['num_seeds'])}:"
            f" {g['env_steps_per_s'] / 1e6:.1f} M env steps/s",
            f"jax.vmap(qjax.train) over {int(v['num_seeds'])}:"
            f" {v['transitions_per_s'] / 1e6:.1f} M transitions/s,"
            f" wasted {100 * v['wasted_fraction']:.0f}%",
            c_line,
            *(
                f"ratios at 1,024 seeds ({_MODE_NAMES[mode]}):"
                f" over the article {ratio['over_article']:.0f}x,"
                f" over gymnax random {ratio['over_gymnax_random']:.1f}x,"
                f" over vmap(train) {ratio['over_vmap_train']:.1f}x"
                + (
                    f", over the C loop {ratio['over_c_loop']:.2f}x"
                    if "over_c_loop" in ratio
                    else ""
                )
                for mode, ratio in r.items()
            ),
        ]
    )


if __name__ == "__main__":
    raise SystemExit(main())

"""Which plain C loop runs a qjax config's learner, and with what arguments.

bench.py's tasks section sets each task's 1,024-seed study next to the same
learner as a plain C loop (``cc -O2``, one thread per core): the limit that
ordinary compiled code reaches on the machine. The C loops take the learner
from the config itself (the options of ``benchmarks/c_learner.h``: the
algorithm, the discount, the bootstrap rule, the log-decay schedules' clips
and constant, the tie-break, the episodes and the step limit), so nothing of
a task's learner is written twice:

* ``c_loop.c``: the article's CartPole-v0 learner (``qjax.Config()``), fixed.
* ``c_loop_finite.c``: any finite task, from its outcome table written here
  from qjax's own model: a finite task's ``FiniteParams`` (Taxi, Sutton &
  Barto's grids, their phases and legal actions) or the table of
  ``qjax.mdp(task)`` (FrozenLake, CliffWalking, FourRooms, DeepSea).
* ``c_loop_blackjack.c``: Blackjack-v1 under Gymnasium's rules, simulated in
  C (not from qjax's model, which it checks).
* ``c_loop_mountaincar.c``: gymnax's MountainCar in float32, on qjax's grid
  (the config's bucket edges) or its tiles (``tilings > 1``).

:func:`c_loop_command` gives ``(source, options, table)`` or raises
``ValueError`` saying why a config has no C loop.
"""

from __future__ import annotations

import numpy as np

# The header of c_loop_finite.c's table file: "QTAB" as a little int32.
TABLE_MAGIC = 0x51544142


def c_loop_command(config) -> tuple[str, list[str], bytes | None]:
    """The C loop of a :class:`qjax.Config`: its source file in
    ``benchmarks/``, its options after ``NUM_SEEDS NUM_THREADS`` and the
    bytes of its ``--table`` file (None: it needs none).

    Raises:
      ValueError: saying why the config has no C loop.
    """
    import qjax

    if config == qjax.Config():
        return "c_loop.c", [], None  # the article's learner, written out there
    _check_learner(config)
    options = _learner_options(config)
    env_id = config.env_id
    if env_id == "Blackjack-v1":
        return "c_loop_blackjack.c", options, None
    if env_id == "MountainCar-v0":
        return "c_loop_mountaincar.c", options + _mountain_car_options(config), None
    return "c_loop_finite.c", options, finite_table(config)


def _check_learner(config) -> None:
    """Refuses what the C loops do not implement."""
    name = config.algorithm.name
    if name not in ("q_learning", "sarsa"):
        raise ValueError(f"no C loop for the algorithm {name}")
    if config.streak_to_end is not None:
        raise ValueError("no C loop with a streak stop rule (but CartPole-v0's)")
    if config.explore_schedule is not None or config.learning_schedule is not None:
        raise ValueError("no C loop for a schedule other than the log decay")
    if config.max_total_steps is not None:
        raise ValueError("no C loop with max_total_steps")


def _learner_options(config) -> list[str]:
    limits = [n for n in (config.max_time_steps, config.time_limit) if n is not None]
    settings = {
        "--algorithm": config.algorithm.name,
        "--max-episodes": config.max_episodes,
        "--horizon": min(limits) if limits else 0,
        "--discount": _number(config.discount),
        "--min-explore": _number(config.min_explore_rate),
        "--max-explore": _number(config.max_explore_rate),
        "--min-learning": _number(config.min_learning_rate),
        "--max-learning": _number(config.max_learning_rate),
        "--decay": _number(config.decay_constant),
        "--tie-break": config.tie_break,
        "--bootstrap": config.bootstrap,
    }
    return [str(x) for item in settings.items() for x in item]


def _number(value) -> str:
    """A float as C's strtod reads it back exactly (a config leaf may be an
    array scalar)."""
    return repr(float(np.asarray(value)))


def _floats(values) -> str:
    return ",".join(_number(v) for v in values)


def _mountain_car_options(config) -> list[str]:
    if config.env.features.__class__.__name__ != "Box" or len(config.buckets) != 2:
        raise ValueError("c_loop_mountaincar.c needs MountainCar's two Box features")
    options = [
        "--low", _floats(config.obs_low), "--high", _floats(config.obs_high),
        "--buckets", ",".join(str(b) for b in config.buckets),
    ]  # fmt: skip
    if config.tiled:
        return options + ["--mode", "tiles", "--tilings", str(config.tilings)]
    options += ["--mode", "grid"]
    for d, edges in enumerate(config.bucket_edges):
        if edges:  # one bucket: no edges, the index is always 0
            options += [f"--edges{d}", _floats(edges)]
    return options


def finite_table(config) -> bytes:
    """c_loop_finite.c's table file of a finite task (see its header).

    Raises:
      ValueError: for a task with neither a finite table nor a model whose
        states are its rows.
    """
    import qjax
    from qjax.envs._finite import outcomes_of_mdp
    from qjax.envs._finite_env import FiniteEnv, finite_params

    adapter = config.env
    if isinstance(adapter.env, FiniteEnv):
        params = adapter.params
    else:
        try:
            model = qjax.mdp(adapter)
        except ValueError:
            raise ValueError(
                f"no C loop: {config.env_id} has no finite model"
            ) from None
        if model.observed is not None:
            raise ValueError(
                f"no C loop from {config.env_id}'s model: its states are not its rows"
            )
        params = finite_params(
            [outcomes_of_mdp(model)], model.initial, legal=model.legal
        )
    cumulative = np.asarray(params.cumulative, np.float32)
    phases, states, actions, width = cumulative.shape
    legal = None if params.legal is None else np.asarray(params.legal, np.uint8)
    head = [TABLE_MAGIC, phases, states, actions, width, legal is not None]
    head += [bool(adapter.restarts), 0]
    parts = [
        np.asarray(head, np.int32),
        np.asarray(params.phase_starts, np.int32),
        np.asarray(params.initial, np.float32),
        cumulative,
        np.asarray(params.last, np.int32),
        np.asarray(params.next_row, np.int32),
        np.asarray(params.reward, np.float32),
        np.asarray(params.done, np.uint8),
    ]
    if legal is not None:
        parts.append(legal)
    return b"".join(np.ascontiguousarray(part).tobytes() for part in parts)

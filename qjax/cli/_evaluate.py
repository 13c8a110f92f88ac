"""``qjax evaluate``: each seed's greedy policy, evaluated with qjax.evaluate."""

from __future__ import annotations

import dataclasses
import pathlib
from typing import Annotated

import numpy as np
import tyro

from qjax.cli._flags import MAX_SEED, arg, check_int
from qjax.cli._render import check_seed_index
from qjax.rundir import _rundir

# Seeds evaluated together (jax.lax.map's batch), so memory stays bounded.
SEED_BATCH = 16


@dataclasses.dataclass(frozen=True)
class Evaluate:
    """Evaluate the greedy policy of each seed's final Q-table.

    Runs --episodes episodes per seed with qjax.evaluate (episode j starts from
    jax.random.split(jax.random.key(K), N)[j], the same starts for every seed)
    and prints the mean and minimum episode length and return, and for a task
    scored by success (EnvAdapter.score) the success rate: the share of
    episodes with a return > 0.
    """

    run_dir: Annotated[
        tyro.conf.Positional[pathlib.Path],
        arg("run directory of qjax train", "RUN_DIR"),
    ]
    episodes: Annotated[int, arg("evaluation episodes per seed", "N")] = 100
    seed: Annotated[int, arg("PRNG seed of the episodes' initial states", "K")] = 0
    seed_index: Annotated[
        int | None, arg("evaluate only this trained seed (default: every seed)", "I")
    ] = None


def parser_class(tokens: list[str]) -> type:
    return Evaluate


def run(args: Evaluate, argv: list[str], given: dict[str, list[str]]) -> int:
    import jax

    from qjax.training._rollout import evaluate

    check_int("episodes", args.episodes, 1)
    check_int("seed", args.seed, 0, MAX_SEED)
    config, info = _rundir.read_run(args.run_dir)
    if args.seed_index is not None:
        check_seed_index(args.seed_index, info)
    result, _ = _rundir.read_results(args.run_dir, config, info)
    indices = (
        [args.seed_index]
        if args.seed_index is not None
        else list(range(info.num_seeds))
    )
    key = jax.random.key(args.seed)
    n = args.episodes

    def one(q_table):
        return evaluate(key, q_table, config, n, return_lengths=True)

    q_tables = result.q_table[np.asarray(indices)]
    returns, lengths = jax.jit(lambda q: jax.lax.map(one, q, batch_size=SEED_BATCH))(
        q_tables
    )
    returns, lengths = np.asarray(returns), np.asarray(lengths)
    success = config.env.score == "success"
    print(
        f"greedy policy of {config.env_id} Q-tables, {n} episode"
        f"{'s' if n != 1 else ''} each (starts from jax.random.key({args.seed})):"
    )
    header = f"{'seed':>6} {'mean length':>12} {'min length':>11}"
    header += f" {'mean return':>12} {'min return':>11}"
    print(header + (f" {'success':>8}" if success else ""))
    rows = [(str(i), lengths[j], returns[j]) for j, i in enumerate(indices)]
    if len(indices) > 1:
        rows.append(("all", lengths.reshape(-1), returns.reshape(-1)))
    for name, length, ret in rows:
        line = (
            f"{name:>6} {length.mean():12.2f} {int(length.min()):11d}"
            f" {ret.mean():12.2f} {ret.min():11.2f}"
        )
        print(line + (f" {float(np.mean(ret > 0)):8.3f}" if success else ""))
    return 0

"""``qjax evaluate``: each seed's greedy policy, evaluated with qjax.evaluate."""

from __future__ import annotations

import dataclasses
import pathlib
import sys
from typing import Annotated

import jax
import numpy as np
import tyro

from qjax._memory import INT32_MAX
from qjax.cli._flags import MAX_SEED, UsageError, arg, check_int
from qjax.cli._render import check_seed_index
from qjax.envs._gymnasium import ModelSizeError
from qjax.exact import exact_scores
from qjax.rundir import _rundir
from qjax.rundir._rundir import RunDirError
from qjax.training._rollout import evaluate_summary, evaluation_batch

# Seeds evaluated together (jax.lax.map's batch); each runs its episodes in
# batches too (qjax.training._rollout.evaluate_summary), so memory stays
# bounded for any --episodes.
SEED_BATCH = 16
# The most --start-seeds one command takes (a list the size of its episodes).
MAX_START_SEEDS = 1 << 20


@dataclasses.dataclass(frozen=True)
class Evaluate:
    """Evaluate the greedy policy of each seed's final Q-table.

    Runs --episodes episodes per seed, as qjax.evaluate would (episode j starts
    from jax.random.split(jax.random.key(K), N)[j], the same starts for every
    seed), in batches reduced as they go (qjax.training.evaluate_summary), so
    any N runs in bounded memory, and prints the mean and minimum episode
    length and return, and for a task scored by success (EnvAdapter.score) the
    success rate: the share of episodes with a return > 0. Where the task's
    MDP is known (qjax.mdp), also the exact expected score of each greedy
    policy (no sampling: qjax.greedy_value) and its fraction of the exact
    optimum (qjax.optimum).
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
    start_seeds: Annotated[
        str | None,
        arg(
            "fixed start seeds instead of --seed and --episodes: episode j starts"
            " from jax.random.key(S_j), as qjax.evaluate(seeds=...); a list of"
            " ints and A:B ranges (B excluded), e.g. 0:100 or 3,7,42",
            "S",
        ),
    ] = None


def parser_class(tokens: list[str]) -> type:
    return Evaluate


def parse_start_seeds(text: str) -> list[int]:
    """``--start-seeds``: ints and ``A:B`` ranges, separated by commas."""
    seeds: list[int] = []
    allowed = (
        f"a comma-separated list of ints in [0, {MAX_SEED}] and A:B ranges"
        " (B excluded), e.g. 0:100 or 3,7,42"
    )
    for item in text.split(","):
        bounds = item.strip().split(":")
        try:
            values = [int(b) for b in bounds]
        except ValueError:
            values = []
        if len(values) == 2 and values[0] < values[1]:
            values = list(range(values[0], values[1]))
        elif len(values) != 1:
            values = []
        if not values or min(values) < 0 or max(values) > MAX_SEED:
            raise UsageError(f"--start-seeds {text!r}: {item!r} is not {allowed}")
        seeds.extend(values)
    if len(seeds) > MAX_START_SEEDS:
        raise UsageError(
            f"--start-seeds {text!r}: {len(seeds):,} seeds; at most"
            f" {MAX_START_SEEDS:,} (use --episodes and --seed for more)"
        )
    return seeds


def run(args: Evaluate, argv: list[str], given: dict[str, list[str]]) -> int:
    if args.episodes > INT32_MAX:  # before check_int: say why the bound
        raise UsageError(
            f"--episodes {args.episodes} must be an integer in [1, {INT32_MAX:,}]"
            " (the evaluation counts its episodes in int32)"
        )
    check_int("episodes", args.episodes, 1)
    check_int("seed", args.seed, 0, MAX_SEED)
    seeds = None
    if args.start_seeds is not None:
        for name in ("episodes", "seed"):
            if name in given:
                raise UsageError(
                    f"--start-seeds sets the episodes and their starts; drop --{name}"
                )
        seeds = parse_start_seeds(args.start_seeds)
    config, info = _rundir.read_run(args.run_dir)
    if args.seed_index is not None:
        check_seed_index(args.seed_index, info)
    result, _ = _rundir.read_results(args.run_dir, config, info)
    indices = (
        [args.seed_index]
        if args.seed_index is not None
        else list(range(info.num_seeds))
    )
    key = jax.random.key(args.seed) if seeds is None else None
    n = args.episodes if seeds is None else len(seeds)
    q_tables = result.q_table[np.asarray(indices)]
    bad = ~np.isfinite(q_tables)
    if bad.any():
        where = np.unravel_index(int(np.argmax(bad)), q_tables.shape)
        raise RunDirError(
            f"{args.run_dir}: seed {indices[where[0]]}'s Q-table is not finite"
            f" (q_table[{', '.join(map(str, where[1:]))}]={q_tables[where]}); its"
            " greedy policy cannot be evaluated"
        )
    batch = max(2, evaluation_batch(config, n) // SEED_BATCH)

    def one(q_table):
        if seeds is not None:
            return evaluate_summary(
                None, q_table, config, seeds=seeds, batch_size=batch
            )
        return evaluate_summary(key, q_table, config, n, batch_size=batch)

    summaries = jax.jit(lambda q: jax.lax.map(one, q, batch_size=SEED_BATCH))(q_tables)
    summaries = jax.tree.map(lambda x: np.asarray(x, np.float64), summaries)
    success = config.env.score == "success"
    starts = (
        f"starts from jax.random.key({args.seed})"
        if seeds is None
        else "episode j starts from jax.random.key(S_j),"
        f" --start-seeds {args.start_seeds}"
    )
    print(
        f"greedy policy of {config.env_id} Q-tables, {n} episode"
        f"{'s' if n != 1 else ''} each ({starts}):"
    )
    header = f"{'seed':>6} {'mean length':>12} {'min length':>11}"
    header += f" {'mean return':>12} {'min return':>11}"
    # Every seed runs the same number of episodes: the means of all are the
    # means of the seeds' means.
    rows = [
        (str(i), jax.tree.map(lambda x, j=j: x[j], summaries))
        for j, i in enumerate(indices)
    ]
    if len(indices) > 1:
        s = summaries
        rows.append(
            (
                "all",
                type(s)(s[0].mean(), s[1].min(), s[2].mean(), s[3].min(), s[4].mean()),
            )
        )
    exact = None
    if config.env.model is not None:
        try:
            exact = exact_scores(q_tables, config)
        except ModelSizeError as error:  # too large to tabulate: no exact column
            print(f"no exact scores: {error}", file=sys.stderr)
    if exact is not None:
        print(
            header
            + (f" {'success':>8}" if success else "")
            + f" {'exact':>8} {'of optimum':>10}"
        )
    else:
        print(header + (f" {'success':>8}" if success else ""))
    for row, (name, s) in enumerate(rows):
        line = (
            f"{name:>6} {s.mean_length:12.2f} {int(s.min_length):11d}"
            f" {s.mean_return:12.2f} {s.min_return:11.2f}"
        )
        line += f" {s.success_rate:8.3f}" if success else ""
        if exact is not None:
            values, fractions = exact.values, exact.fractions
            value = values[row] if row < len(indices) else values.mean()
            fraction = fractions[row] if row < len(indices) else fractions.mean()
            line += f" {value:8.4f} {fraction:10.3f}"
        print(line)
    if exact is not None:
        best = exact.optimum
        within = (
            f"within {best.horizon} steps" if best.horizon is not None else "no limit"
        )
        print(
            f"exact: the greedy policy's expected {best.score} {within}, from"
            f" qjax.mdp; optimum {best.value:.4f} (qjax optimum {config.env_id})"
        )
    return 0

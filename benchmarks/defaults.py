"""What each registered task's defaults learn: the README's table of environments.

Run from the repository root (after the README's install command)::

    .venv/bin/python benchmarks/defaults.py                 # every built-in task
    .venv/bin/python benchmarks/defaults.py FrozenLake-v1   # some of them

For each task, ``qjax.study(jax.random.key(0), qjax.Config(env_id=X), 16)``
trains 16 seeds with the task's defaults (and nothing else), then each seed's
greedy policy runs 200 episodes (``qjax.evaluate`` with ``jax.random.key(1)``).
It prints and writes (``benchmarks/defaults.json``), per task: the defaults,
the median, worst and best seed's greedy score (the success rate for
"success"-scored tasks, the mean episode length for CartPole, the mean return
otherwise), how many seeds reach the task's solve threshold, the median
number of training episodes, and the wall time (compilation included), on
this machine.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
NUM_SEEDS = 16
NUM_EVAL = 200


def measure(env_id: str) -> dict:
    import jax
    import numpy as np

    import qjax
    from qjax._defaults import task_defaults

    config = qjax.Config(env_id=env_id)
    adapter = config.env
    start = time.perf_counter()
    result = qjax.study(jax.random.key(0), config, NUM_SEEDS)
    evaluate = jax.jit(
        jax.vmap(
            lambda q: qjax.evaluate(
                jax.random.key(1), q, config, NUM_EVAL, return_lengths=True
            )
        )
    )
    returns, lengths = (np.asarray(x) for x in evaluate(result.q_table))
    seconds = time.perf_counter() - start
    if adapter.score == "success":
        scores = (returns > 0).mean(axis=1)
    elif adapter.score == "length":
        scores = lengths.mean(axis=1)
    else:
        scores = returns.mean(axis=1)
    mean_returns = returns.mean(axis=1)
    reached = None
    if adapter.threshold is not None:
        reached = int((mean_returns >= adapter.threshold).sum())
    defaults = {
        k: (list(v) if isinstance(v, tuple) else v)
        for k, v in task_defaults(env_id, adapter.defaults).items()
        if not callable(v)
    }
    return {
        "env_id": env_id,
        "score": adapter.score,
        "defaults": defaults,
        "rows": config.num_states,
        "actions": config.num_actions,
        "median": float(np.median(scores)),
        "worst": float(scores.min()),
        "best": float(scores.max()),
        "threshold": adapter.threshold,
        "seeds_reaching_threshold": reached,
        "median_episodes": float(np.median(np.asarray(result.num_episodes))),
        "wall_s": seconds,
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("env_ids", nargs="*", help="tasks (default: every built-in)")
    parser.add_argument("--json", type=Path, default=ROOT / "benchmarks/defaults.json")
    args = parser.parse_args(argv)
    import qjax

    qjax.use_cpu_cores()
    env_ids = args.env_ids or list(qjax.registered_envs())
    rows = []
    for env_id in env_ids:
        row = measure(env_id)
        rows.append(row)
        reached = row["seeds_reaching_threshold"]
        print(
            f"{env_id}: {row['score']} median {row['median']:.3f} (worst"
            f" {row['worst']:.3f}, best {row['best']:.3f})"
            + (
                f", {reached}/{NUM_SEEDS} reach {row['threshold']:g}"
                if reached is not None
                else ""
            )
            + f", median {row['median_episodes']:.0f} episodes, {row['wall_s']:.1f} s",
            flush=True,
        )
    old = {}
    if args.json.exists():
        old = {r["env_id"]: r for r in json.loads(args.json.read_text())["tasks"]}
    old.update({r["env_id"]: r for r in rows})
    report = {
        "machine": f"{os.cpu_count()} CPU cores, {sys.platform}",
        "num_seeds": NUM_SEEDS,
        "eval_episodes": NUM_EVAL,
        "tasks": list(old.values()),
    }
    tmp = args.json.with_suffix(".json.tmp")
    tmp.write_text(json.dumps(report, indent=1) + "\n")
    os.replace(tmp, args.json)
    print(f"wrote {args.json}")
    print(markdown(report["tasks"]))
    return 0


def markdown(rows: list[dict]) -> str:
    """The README's table of environments."""
    what = {"success": "success rate", "length": "episode length", "return": "return"}
    lines = [
        "| `env_id` | table | greedy score: median (worst, best) | seeds at"
        " threshold | training episodes (median) | wall time |",
        "|---|---|---|---|---|---|",
    ]
    for r in rows:
        digits = 2 if r["score"] == "success" or abs(r["median"]) < 10 else 1
        reached = r["seeds_reaching_threshold"]
        at = "–" if reached is None else f"{reached}/{NUM_SEEDS} ≥ {r['threshold']:g}"
        lines.append(
            f"| `{r['env_id']}` | {r['rows']:,} × {r['actions']} |"
            f" {what[r['score']]} {r['median']:.{digits}f} ({r['worst']:.{digits}f},"
            f" {r['best']:.{digits}f}) | {at} | {r['median_episodes']:,.0f} |"
            f" {r['wall_s']:.0f} s |"
        )
    return "\n".join(lines)


if __name__ == "__main__":
    raise SystemExit(main())

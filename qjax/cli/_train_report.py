"""What ``qjax train`` prints on stdout when a run ends."""

from __future__ import annotations

import pathlib
from typing import Any

import numpy as np

from qjax._config import Config
from qjax.cli._progress import secs


def print_episodes(result: Any) -> None:
    """--verbose: seed 0's per-episode metrics, as the article's loop prints them."""
    count = int(result.num_episodes[0])
    print("seed 0, per episode (steps: the episode's length):")
    print(f"{'episode':>8} {'steps':>6} {'explore rate':>13} {'learning rate':>14}"
          f" {'streak':>7}")  # fmt: skip
    for e in range(count):
        print(
            f"{e:8d} {int(result.episode_length[0, e]):6d}"
            f" {float(result.explore_rate[0, e]):13.4f}"
            f" {float(result.learning_rate[0, e]):14.4f}"
            f" {int(result.streak[0, e]):7d}"
        )
    best = float(np.max(result.q_table[0]))
    print(f"best Q value (max of seed 0's final Q-table): {best:.6f}")


def print_summary(run_dir: pathlib.Path, config: Config, summary: dict) -> None:
    """The run's summary on stdout: seeds solved, episodes, time, exact scores."""
    n, solved = summary["num_seeds"], summary["seeds_solved"]
    max_episodes = summary["max_episodes"]
    median = summary["median_episodes_before_solve"]
    ci = summary["iqm_ci95"]
    ci_text = f"[{ci[0]:.1f}, {ci[1]:.1f}]" if ci else "n/a (one seed)"
    timing = summary["timing"]
    rate = timing.get("transitions_per_s")
    seeds = f"{n} seed{'s' if n != 1 else ''}"
    if config.env.threshold is None:
        # Without a solve rule every seed runs its budget and none is
        # "solved": the episodes-before-solve statistics say nothing.
        print(
            f"{config.env_id} ({config.algorithm}): {seeds}, {max_episodes:,}"
            f" episode{'s' if max_episodes != 1 else ''} each"
            " (the task has no solve rule)"
        )
    else:
        print(
            f"{config.env_id} ({config.algorithm}): {solved} of {seeds} solved"
            f" ({100 * summary['success_rate']:.0f}%) within {max_episodes} episodes"
        )
        print(
            "episodes before solve: median "
            + (f"{median:.1f} (solved seeds)" if median is not None else "n/a (none)")
            + f", IQM {summary['iqm_episodes_before_solve']:.1f} (unsolved count as"
            f" {max_episodes}), 95% bootstrap CI {ci_text}"
        )
    print(
        f"wall time {secs(timing['wall_s'])}, training {secs(timing['train_s'])}"
        + (
            f" (+ compilation {secs(timing['compile_s'])})"
            if "compile_s" in timing
            else ""
        )
        + (f", {rate:,.0f} transitions/s" if rate else "")
        + f" ({summary['total_steps']:,} transitions)"
    )
    exact = summary.get("exact")
    if exact is not None:
        within = (
            f"within {exact['horizon']} steps" if exact["horizon"] else "no time limit"
        )
        # null in summary.json marks -inf (a policy that never ends), not 0.
        median = exact["median_greedy_value"]
        median = float("-inf") if median is None else median
        print(
            f"greedy policies, exact expected {exact['score']} ({within}): median"
            f" {median:.4f}, that is"
            f" {exact['median_fraction_of_optimum']:.3f} of the optimum"
            f" {exact['optimum']:.4f}"
        )
    steps = summary.get("steps")
    if steps is not None:
        line = (
            f"per step, mean over seeds: average reward {steps['average_reward']:.3f}"
            f" ({steps['average_reward_last']:.3f} over the last"
            f" {steps['last_steps']} of {steps['recorded_steps']} steps)"
        )
        if "optimal_action" in steps:
            line += (
                f", optimal action {100 * steps['optimal_action']:.1f}%"
                f" ({100 * steps['optimal_action_last']:.1f}% over the last"
                f" {steps['last_steps']})"
            )
        print(line)
    print(f"run directory: {run_dir}")

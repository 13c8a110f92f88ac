"""Regenerates the README's figures: docs/learning_curve.png and docs/balancing.gif.

Run from anywhere (about half a minute on two idle CPU cores)::

    .venv/bin/python docs/make_figures.py

* ``learning_curve.png``: episode length per episode over 100 seeds of
  ``qjax.Config()`` (the article's setup): the median over the seeds still
  training, their interquartile band and Gym's 195 line.
* ``balancing.gif``: the greedy policy of seed 0 of that study balancing the
  pole for CartPole-v0's 200 steps, every step one frame at 50 fps (real time).

Seed ``i`` trains on ``jax.random.split(jax.random.key(0), 100)[i]`` and the
episode starts from ``jax.random.key(0)``, as ``qjax train --seeds 100`` and its
``policy.gif`` do.
"""

from __future__ import annotations

import pathlib

import qjax

qjax.use_cpu_cores()  # before any JAX computation

import jax  # noqa: E402
import numpy as np  # noqa: E402

DOCS = pathlib.Path(__file__).resolve().parent
NUM_SEEDS = 100
STUDY_KEY = 0
EPISODE_KEY = 0
GIF_SIZE = (320, 240)


def main() -> None:
    config = qjax.Config()
    result = qjax.study(jax.random.key(STUDY_KEY), config, NUM_SEEDS)

    ax = qjax.plot_learning_curve(
        result,
        threshold=config.env.threshold,
        title=f"{config.env_id}, {NUM_SEEDS} seeds of the article's setup",
    )
    curve = qjax.save_figure(ax.figure, DOCS / "learning_curve.png")
    solved = np.asarray(result.solved_episode)
    print(
        f"{curve}: {int((solved >= 0).sum())} of {NUM_SEEDS} seeds solved, median"
        f" episodes before solve {np.median(solved[solved >= 0]):g}"
    )

    trajectory = qjax.rollout(jax.random.key(EPISODE_KEY), result.q_table[0], config)
    steps = int(trajectory.length)
    if steps != config.horizon:
        raise RuntimeError(
            f"seed 0's greedy policy kept the pole up for {steps} steps, not"
            f" {config.horizon}; pick another seed or episode key"
        )
    gif = qjax.save_animation(
        DOCS / "balancing.gif",
        trajectory.obs[: steps + 1],
        title="greedy policy, seed 0",
        size=GIF_SIZE,
    )
    print(f"{gif}: {steps} steps, {gif.stat().st_size / 1024:.0f} KiB")


if __name__ == "__main__":
    main()

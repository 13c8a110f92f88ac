"""Writes tests/golden/train_results.json: the pinned results of the golden tests.

Run once, before a change to the training loop, with the code whose results
are to be kept (``python tests/golden/capture.py``); ``tests/test_golden.py``
then checks every later version against the file. The file is not to be
regenerated to make a test pass: a difference means the loop changed what it
computes.
"""

from __future__ import annotations

import hashlib
import json
import pathlib
import sys

import jax
import numpy as np

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
from cases import CASES, KEY, NUM_SEEDS  # noqa: E402

import qjax  # noqa: E402

OUT = pathlib.Path(__file__).resolve().parent / "train_results.json"


def digest(array) -> str:
    return hashlib.sha256(np.ascontiguousarray(np.asarray(array)).tobytes()).hexdigest()


def fingerprint(result) -> dict:
    """Per seed: the scalars and the hashes of the Q-table and per-episode arrays."""
    result = jax.tree.map(np.asarray, jax.device_get(result))
    return {
        "num_episodes": result.num_episodes.tolist(),
        "num_steps": result.num_steps.tolist(),
        "solved_episode": result.solved_episode.tolist(),
        "q_table": [digest(q) for q in result.q_table],
        "episode_length": [digest(x) for x in result.episode_length],
        "episode_return": [digest(x) for x in result.episode_return],
    }


def train_batched(config):
    keys = jax.random.split(KEY(), NUM_SEEDS)
    return jax.jit(jax.vmap(qjax.train, in_axes=(0, None)))(keys, config)


def train_single(config):
    """Seed by seed, stacked: a single seed's compilation rounds sin and cos
    (Pendulum) differently from a batch's, so each way is pinned."""
    keys = jax.random.split(KEY(), NUM_SEEDS)
    train = jax.jit(qjax.train)
    results = [train(keys[i], config) for i in range(NUM_SEEDS)]
    return jax.tree.map(lambda *xs: np.stack(xs), *results)


def main() -> None:
    out = {}
    for name, make in CASES.items():
        config = make()
        out[name] = {
            "batched": fingerprint(train_batched(config)),
            "single": fingerprint(train_single(config)),
            "study": fingerprint(qjax.study(KEY(), config, NUM_SEEDS)),
        }
        print(name, out[name]["batched"]["num_episodes"])
    OUT.write_text(json.dumps(out, indent=1) + "\n")


if __name__ == "__main__":
    main()

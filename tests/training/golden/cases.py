"""The configurations whose results tests/test_golden.py pins, and their keys.

Every field that the result depends on is spelled out, so that a change of a
default elsewhere cannot change what is pinned here; only ``Config()`` and the
presets are taken as qjax builds them, since their defaults are what is pinned.
Long presets are cut to their first episodes (``max_episodes``): the rates of
an episode depend only on its index, so the prefix of a run is pinned exactly.
"""

from __future__ import annotations

import jax

import qjax

NUM_SEEDS = 4


def KEY() -> jax.Array:  # noqa: N802 - a constant, built lazily
    return jax.random.key(20261216)


CASES = {
    "article": qjax.Config,
    "cartpole-v1": lambda: qjax.Config(
        env_id="CartPole-v1", max_time_steps=500, solved_time=499, max_episodes=400
    ),
    "textbook": lambda: qjax.Config(bootstrap="textbook"),
    "preset:article": lambda: qjax.preset("article"),
    "preset:cartpole-v0-tuned": lambda: qjax.preset("cartpole-v0-tuned"),
    "preset:cartpole-v1-tuned": lambda: qjax.preset("cartpole-v1-tuned"),
    "preset:mountaincar-v0": lambda: qjax.preset("mountaincar-v0").replace(
        max_episodes=150
    ),
    "preset:acrobot-v1": lambda: qjax.preset("acrobot-v1").replace(max_episodes=150),
    "preset:pendulum-v1": lambda: qjax.preset("pendulum-v1").replace(max_episodes=150),
}

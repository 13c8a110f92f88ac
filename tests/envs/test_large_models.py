"""Finite models too large to tabulate: checked before they are built.

A toy-text environment's exact model is dense, ``S x A x S`` float64
transitions and rewards: a 60,000-state chain's would need 230 GB (numpy used
to raise ``MemoryError: Unable to allocate 53.6 GiB`` after 27 s). The task
still trains (it samples ``P`` itself); only what needs the whole model
(``qjax.mdp``, ``qjax.optimum``, ``mdp_of_gymnasium``) refuses, in one line.
"""

from __future__ import annotations

import time

import gymnasium
import jax
import numpy as np
import pytest

import qjax


class Chain:
    """A toy-text chain of ``n`` states: left, or right (slipping back a
    tenth of the time); reaching the last state pays 1 and ends."""

    def __init__(self, n: int):
        self.observation_space = gymnasium.spaces.Discrete(n)
        self.action_space = gymnasium.spaces.Discrete(2)
        last = n - 1
        self.P = {
            s: {
                0: [(1.0, max(s - 1, 0), 0.0, False)],
                1: [
                    (0.9, s + 1, float(s + 1 == last), s + 1 == last),
                    (0.1, s, 0.0, False),
                ],
            }
            for s in range(last)
        }
        self.P[last] = {0: [(1.0, last, 0.0, True)], 1: [(1.0, last, 0.0, True)]}
        self.initial_state_distrib = np.zeros(n)
        self.initial_state_distrib[0] = 1.0
        self.unwrapped = self


def test_a_model_too_large_to_tabulate_trains_and_only_the_model_refuses(
    monkeypatch,
):
    monkeypatch.setenv("QJAX_MEMORY_LIMIT", "1e10")
    chain = Chain(60_000)
    start = time.perf_counter()
    task = qjax.envs.from_gymnasium_toy_text(chain, env_id="chain", time_limit=50)
    assert time.perf_counter() - start < 20  # 27 s to a MemoryError before
    result = qjax.train(jax.random.key(0), qjax.Config(env=task, max_episodes=3))
    assert int(result.num_episodes) == 3
    assert result.q_table.shape == (60_000, 2)
    needle = (
        r"the exact model of 60,000 states x 2 actions needs about 230 GB"
        r" \(dense 60,000 x 2 x 60,000 float64.*QJAX_MEMORY_LIMIT allows 10 GB"
    )
    for build in (
        lambda: qjax.mdp(task),
        lambda: qjax.optimum(task),
        lambda: qjax.envs.mdp_of_gymnasium(chain),
    ):
        with pytest.raises(ValueError, match=needle) as error:
            build()
        assert "\n" not in str(error.value)


def test_a_model_of_two_thousand_states_is_read_in_seconds():
    # 24 s before: the walk from the start stepped one state a sweep.
    start = time.perf_counter()
    task = qjax.envs.from_gymnasium_toy_text(Chain(2000), env_id="chain")
    model = task.model(task)
    assert time.perf_counter() - start < 10
    assert model.transitions.shape == (2000, 2, 2000)
    assert np.flatnonzero(model.terminal).tolist() == [1999]
    assert model.rewards[1998, 1, 1999] == 1.0

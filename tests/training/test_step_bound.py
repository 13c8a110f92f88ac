"""Config.max_total_steps: runs bounded by time steps, as the book's figures are."""

from __future__ import annotations

import jax
import numpy as np
import pytest

import qjax

# Example 6.6's Sarsa on the cliff, with no episode limit of its own.
BOUNDED = qjax.preset("cliffwalking-sarsa").replace(
    max_time_steps=None, max_total_steps=2000, max_episodes=400, streak_to_end=None
)
UNBOUNDED = BOUNDED.replace(max_total_steps=None, max_time_steps=2000)
KEY = jax.random.key(4)


@pytest.fixture(scope="module")
def runs():
    keys = jax.random.split(KEY, 3)
    batch = jax.jit(jax.vmap(qjax.train, in_axes=(0, None)))
    return {
        "unbounded": batch(keys, UNBOUNDED),
        "vmap": batch(keys, BOUNDED),
        "study": qjax.study(KEY, BOUNDED, 3),
    }


def test_the_bound_stops_the_run_and_counts_completed_episodes(runs):
    bounded, unbounded = runs["vmap"], runs["unbounded"]
    lengths = np.asarray(bounded.episode_length)
    for i in range(3):
        n = int(bounded.num_episodes[i])
        assert int(bounded.num_steps[i]) == BOUNDED.max_total_steps
        # The episodes it counts are those of the unbounded run, up to the one
        # the bound cut, which is left out.
        full = np.asarray(unbounded.episode_length[i])
        np.testing.assert_array_equal(lengths[i, :n], full[:n])
        assert full[:n].sum() <= BOUNDED.max_total_steps < full[: n + 1].sum()
        assert (lengths[i, n:] == 0).all()


def test_an_episode_ending_on_the_bound_is_counted(runs):
    full = np.asarray(runs["unbounded"].episode_length[0])
    bound = int(full[:5].sum())
    result = jax.jit(qjax.train)(
        jax.random.split(KEY, 3)[0], BOUNDED.replace(max_total_steps=bound)
    )
    assert int(result.num_episodes) == 5
    assert int(result.num_steps) == bound


def test_vmap_and_study_agree_under_the_bound(runs):
    for name in ("num_episodes", "num_steps", "episode_length", "q_table"):
        vmap = np.asarray(getattr(runs["vmap"], name))
        np.testing.assert_array_equal(np.asarray(getattr(runs["study"], name)), vmap)


def test_no_episode_limit_needs_a_bound():
    assert BOUNDED.horizon == BOUNDED.max_total_steps
    with pytest.raises(ValueError, match="max_time_steps=None: CliffWalking-v1 has no"):
        BOUNDED.replace(max_total_steps=None)
    for bad in (0, -3, 1.5, "100"):
        with pytest.raises(ValueError, match=f"max_total_steps={bad!r} must be an int"):
            BOUNDED.replace(max_total_steps=bad)
    # A task with a time limit needs no other bound.
    assert qjax.Config(env_id="FrozenLake-v1", max_time_steps=None).horizon == 100

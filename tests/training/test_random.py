"""qjax.training._random: the loop's per-transition bits are JAX's own fold_in."""

from __future__ import annotations

import hypothesis
import hypothesis.strategies as st
import jax
import jax.numpy as jnp
import numpy as np

import qjax
from qjax.training import _random

U32 = st.integers(0, 2**32 - 1)


@hypothesis.given(
    seed=st.integers(0, 2**31 - 1), counters=st.lists(U32, min_size=1, max_size=64)
)
def test_fold_in_bits_equal_jax_fold_in(seed, counters):
    # Padded to one length (repeating the last counter), so that every example
    # runs the same two compiled programs rather than one pair per length.
    padded = counters + counters[-1:] * (64 - len(counters))
    key = jax.random.key_data(jax.random.key(seed))
    n = jnp.asarray(padded, jnp.uint32)
    expected, actual = _fold_in_both(key, n)
    np.testing.assert_array_equal(np.asarray(actual), np.asarray(expected))


@jax.jit
def _fold_in_both(key_data, counters):
    key = jax.random.wrap_key_data(key_data)
    expected = jax.vmap(lambda c: jax.random.key_data(jax.random.fold_in(key, c)))
    actual = jax.vmap(lambda c: _random.fold_in_bits(key_data, c))
    return expected(counters), actual(counters)


def test_threefry_matches_the_published_known_answer():
    # Random123's known-answer test for Threefry-2x32 (20 rounds): key and
    # counter all ones gives (0x1cb996fc, 0xbb002be7).
    ones = np.uint32(0xFFFFFFFF)
    y = _random.threefry2x32(*(jnp.asarray(ones),) * 4)
    assert [int(v) for v in y] == [0x1CB996FC, 0xBB002BE7]


def test_is_threefry_tells_the_key_implementation():
    assert _random.is_threefry(jax.random.key(0))
    assert not _random.is_threefry(jax.random.key(0, impl="rbg"))


def test_train_agrees_with_itself_under_vmap():
    # With JAX's default threefry keys the bits are drawn inside the
    # transition loop from each seed's counter: a batched run equals the
    # single runs bit for bit.
    config = qjax.Config(max_episodes=40)
    keys = jax.random.split(jax.random.key(3), 3)
    batched = jax.jit(jax.vmap(qjax.train, in_axes=(0, None)))(keys, config)
    for i in range(3):
        single = jax.jit(qjax.train)(keys[i], config)
        np.testing.assert_array_equal(batched.episode_length[i], single.episode_length)
        np.testing.assert_array_equal(batched.q_table[i], single.q_table)


def test_other_key_implementations_draw_their_bits_per_chunk():
    # An "rbg" key goes through jax.random.fold_in in bulk per chunk. JAX's
    # rbg bits are not batch-invariant (its documentation says so), but a run
    # is still a function of its key.
    config = qjax.Config(max_episodes=40)
    key = jax.random.key(3, impl="rbg")
    first = jax.jit(qjax.train)(key, config)
    again = jax.jit(lambda k: qjax.train(k, config))(key)
    np.testing.assert_array_equal(first.episode_length, again.episode_length)
    assert int(first.num_episodes) == 40
    assert int(first.num_steps) == int(np.sum(first.episode_length))

"""Per-transition random bits: JAX's threefry ``fold_in``, written out elementwise.

The training loop draws the random bits of transition ``n`` of a seed as
``key_data(fold_in(act_key, n))``. For JAX's default PRNG (threefry2x32) that
is one Threefry-2x32 block: the key's two words as the cipher key, the counter
pair ``(0, n)`` as the plaintext (Salmon, Moraes, Dror & Shaw, "Parallel
random numbers: as easy as 1, 2, 3", SC 2011; 20 rounds, the rotation
constants and key-schedule parity of the Threefish-256 specification).

:func:`fold_in_bits` computes that block with plain ``uint32`` arithmetic,
unrolled. On the CPU, JAX lowers ``threefry2x32`` to a rolled loop of five
iterations; inside the training loop's per-transition body that loop would be
a nested XLA loop per step, while the unrolled form fuses into the step's own
elementwise kernels. The bits are exactly those of ``jax.random.fold_in``
(tested bit for bit in ``tests/test_random.py``).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

# Rotation constants of Threefry-2x32, alternating groups of four rounds.
_ROTATIONS = ((13, 15, 26, 6), (17, 29, 16, 24))
# Key-schedule parity constant (Threefish): ks[2] = k0 ^ k1 ^ PARITY.
_PARITY = np.uint32(0x1BD11BDA)


def _rotl(x: jax.Array, d: int) -> jax.Array:
    return (x << np.uint32(d)) | (x >> np.uint32(32 - d))


def threefry2x32(
    k0: jax.Array, k1: jax.Array, x0: jax.Array, x1: jax.Array
) -> tuple[jax.Array, jax.Array]:
    """One Threefry-2x32 block (20 rounds) of the words ``(x0, x1)``.

    All arguments are uint32 arrays of one shape (or broadcastable); returns
    the two output words.
    """
    ks = (k0, k1, k0 ^ k1 ^ _PARITY)
    x0, x1 = x0 + ks[0], x1 + ks[1]
    for block in range(5):
        for rotation in _ROTATIONS[block % 2]:
            x0 = x0 + x1
            x1 = _rotl(x1, rotation) ^ x0
        x0 = x0 + ks[(block + 1) % 3]
        x1 = x1 + ks[(block + 2) % 3] + np.uint32(block + 1)
    return x0, x1


def is_threefry(key: jax.Array) -> bool:
    """Whether a typed PRNG key uses JAX's threefry2x32 implementation."""
    return str(jax.random.key_impl(key)) in ("threefry2x32", "fry")


def fold_in_bits(key_words: jax.Array, n: jax.Array) -> jax.Array:
    """``key_data(fold_in(key, n))`` of a threefry key, as uint32 ``(2,)``.

    Args:
      key_words: uint32 ``(2,)``, the key's data (``jax.random.key_data``).
      n: integer scalar counter (taken as uint32, as ``fold_in`` does).

    Returns:
      uint32 array of shape ``(2,)``.
    """
    key_words = jnp.asarray(key_words, jnp.uint32)
    n = jnp.asarray(n).astype(jnp.uint32)
    y0, y1 = threefry2x32(key_words[0], key_words[1], jnp.zeros_like(n), n)
    return jnp.stack([y0, y1])


def more_bits(bits: jax.Array, k: int) -> tuple[jax.Array, jax.Array]:
    """Two more uint32 words of a transition: ``key_data(fold_in(key_n, k))``.

    ``bits`` are the transition's own two words, the data of its key
    ``key_n = fold_in(act_key, n)``; block ``k`` of them is an independent
    draw for another use (a random tie-break, Double Q's coin, the
    environment's step key, Sarsa's next action), the same however seeds are
    batched.
    """
    return threefry2x32(
        bits[0],
        bits[1],
        jnp.zeros_like(bits[0]),
        jnp.uint32(k) + jnp.zeros_like(bits[0]),
    )

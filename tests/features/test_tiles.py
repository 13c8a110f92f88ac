"""Tile coding (qjax.features.tile_rows) against a NumPy transcription of
Sutton & Barto's section 9.5.4, and the generalization it promises."""

from __future__ import annotations

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from qjax.features import tile_displacements, tile_rows, tiles_per_tiling


def numpy_tile_rows(obs, tiles, low, high, num_tilings):
    """The book's tile coder, one tiling and one dimension at a time: tiling
    ``j`` is displaced by ``j * (2 d + 1) / n`` tile widths along dimension
    ``d`` (modulo a tile), and each displaced grid has one tile more."""
    per_tiling = math.prod(t + 1 for t in tiles)
    rows = []
    for j in range(num_tilings):
        flat = 0
        for d, t in enumerate(tiles):
            fraction = (float(obs[d]) - low[d]) / (high[d] - low[d])
            position = min(max(fraction, 0.0), 1.0) * t
            displacement = (j * (2 * d + 1) % num_tilings) / num_tilings
            flat = flat * (t + 1) + min(math.floor(position + displacement), t)
        rows.append(j * per_tiling + flat)
    return rows


# Mountain Car's box (position, velocity) with the book's 8 tilings of 8 x 8.
LOW, HIGH = (-1.2, -0.07), (0.6, 0.07)


@pytest.mark.parametrize(
    ("tiles", "num_tilings", "low", "high"),
    [
        ((8, 8), 8, LOW, HIGH),
        ((4, 3, 5), 16, (0, -1, 2), (1, 1, 3)),
        ((10,), 4, (0,), (1,)),
    ],
)
def test_tile_rows_match_the_numpy_transcription(tiles, num_tilings, low, high):
    rng = np.random.default_rng(0)
    lo, hi = np.asarray(low, float), np.asarray(high, float)
    # Inside the box, and some points outside it (they count as its face).
    obs = rng.uniform(lo - 0.2 * (hi - lo), hi + 0.2 * (hi - lo), (500, len(tiles)))
    obs = obs.astype(np.float32)
    code = jax.jit(jax.vmap(lambda o: tile_rows(o, tiles, lo, hi, num_tilings)))
    got = np.asarray(code(obs))
    expected = [numpy_tile_rows(o, tiles, low, high, num_tilings) for o in obs]
    np.testing.assert_array_equal(got, expected)
    assert got.dtype == np.int32
    per = tiles_per_tiling(tiles)
    # One tile in each tiling, in that tiling's own rows.
    assert (
        (got >= np.arange(num_tilings) * per)
        & (got < (np.arange(num_tilings) + 1) * per)
    ).all()
    # One seed at a time, without jit, gives the same rows.
    np.testing.assert_array_equal(tile_rows(obs[0], tiles, lo, hi, num_tilings), got[0])


def test_generalization_falls_linearly_with_distance():
    """Two points m / n tile widths apart share n - m of the n tilings (one
    dimension, section 9.5.4's figure 9.11): broad generalization, fine
    discrimination."""
    n, tiles = 8, (5,)
    width = 1.0 / tiles[0]
    code = jax.jit(jax.vmap(lambda o: tile_rows(o, tiles, (0.0,), (1.0,), n)))
    base = np.float64(0.3141)
    for m in range(n + 1):
        x = np.asarray([[base], [base + m * width / n]], np.float32)
        rows = np.asarray(code(x))
        assert (rows[0] == rows[1]).sum() == n - m, m


def test_displacements_are_asymmetric_and_distinct():
    """Miller and Glanz's displacements (1, 3, 5, ...): with n a power of two
    at least 4 x the dimensions, no two tilings coincide, and no tiling is
    displaced along the diagonal only."""
    d = tile_displacements(8, 2)
    np.testing.assert_array_equal(d[1], [1 / 8, 3 / 8])
    assert len({tuple(row) for row in d}) == 8
    assert ((d >= 0) & (d < 1)).all()


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (((0.5,), (0,), 2), "tiles=\\(0,\\) must be a tuple of ints >= 1"),
        (((0.5,), (2,), 0), "num_tilings=0 must be an int >= 1"),
        (
            ((0.5, 0.5), (2,), 2),
            "obs has shape \\(2,\\); tiles=\\(2,\\) needs \\(1,\\)",
        ),
    ],
)
def test_bad_arguments_name_themselves(args, message):
    obs, tiles, n = args
    with pytest.raises(ValueError, match=message):
        tile_rows(jnp.asarray(obs), tiles, (0.0,), (1.0,), n)

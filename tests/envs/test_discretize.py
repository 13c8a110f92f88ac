"""qjax.training.discretize and state_index against the article's
bucketize_state_value."""

from __future__ import annotations

import functools
import itertools

import hypothesis
import hypothesis.strategies as st
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from article_reference import article_bounds, bucketize, make_env

import qjax

BUCKETS = ((1, 1, 6, 3), (3, 3, 6, 5), (1, 1, 1, 1), (10, 10, 10, 10), (2, 4, 2, 4))
# Custom bounds: symmetric with float32-exact values, and asymmetric ones that
# float32 cannot represent exactly (0.1, 0.3, ...).
CUSTOM_BOUNDS = (
    ((-1.0, -2.0, -0.25, -1.5), (1.0, 2.0, 0.25, 1.5)),
    ((0.0, -1.0, -0.1, 0.5), (3.0, 0.5, 0.3, 2.0)),
)


def _config(buckets=(1, 1, 6, 3), bounds=None) -> qjax.Config:
    if bounds is None:
        return qjax.Config(buckets=buckets)
    return qjax.Config(buckets=buckets, obs_low=bounds[0], obs_high=bounds[1])


def _reference_bounds(config: qjax.Config) -> list[tuple[float, float]]:
    """The bounds the article would use for ``config``.

    The article's own bounds come from Gymnasium's (float32) observation space.
    Custom bounds are passed as the float32 numbers qjax computes with.
    """
    if config == qjax.Config(buckets=config.buckets):
        return article_bounds(make_env(config.env_id).unwrapped)
    return [
        (float(np.float32(lo)), float(np.float32(hi)))
        for lo, hi in zip(config.obs_low, config.obs_high, strict=True)
    ]


def _reference(obs: np.ndarray, config: qjax.Config) -> np.ndarray:
    bounds = _reference_bounds(config)
    return np.array([bucketize(o, bounds, config.buckets) for o in obs], np.int64)


@functools.cache
def _batched_discretize():
    return jax.jit(jax.vmap(qjax.training.discretize, in_axes=(0, None)))


def _discretize(obs: np.ndarray, config: qjax.Config) -> np.ndarray:
    out = _batched_discretize()(jnp.asarray(obs, jnp.float32), config)
    assert out.dtype == jnp.int32
    assert out.shape == obs.shape
    return np.asarray(out)


def _bounds32(config: qjax.Config) -> tuple[np.ndarray, np.ndarray]:
    return (
        np.asarray(config.obs_low, np.float32),
        np.asarray(config.obs_high, np.float32),
    )


def _ulp_neighbours(values: np.ndarray, ulps: int) -> np.ndarray:
    """``values`` (float32) and their ``ulps`` nearest float32 neighbours each side."""
    out = [values]
    up, down = values.copy(), values.copy()
    for _ in range(ulps):
        up = np.nextafter(up, np.float32(np.inf))
        down = np.nextafter(down, np.float32(-np.inf))
        out += [up, down]
    return np.concatenate(out)


def _observations(config: qjax.Config, n: int, seed: int) -> np.ndarray:
    """``n`` float32 observations in, around, on and far outside the bounds.

    Each dimension of each observation independently comes from one of:
    uniform over the bounds widened by half their width on both sides; a bound
    itself or a float32 neighbour of it (a few ulps away); far outside
    (+-1e6, +-inf); the value 0.
    """
    rng = np.random.default_rng(seed)
    lo, hi = _bounds32(config)
    width = hi - lo
    around = rng.uniform(lo - width / 2, hi + width / 2, size=(n, 4))
    near_bound = np.stack(
        [rng.choice(_ulp_neighbours(np.array([lo[i], hi[i]]), 3), n) for i in range(4)],
        axis=1,
    )
    far = rng.choice(np.array([-1e6, 1e6, -np.inf, np.inf], np.float32), (n, 4))
    kind = rng.choice(4, size=(n, 4), p=[0.6, 0.25, 0.1, 0.05])
    obs = np.choose(kind, [around, near_bound, far, np.zeros((n, 4))])
    return obs.astype(np.float32)


@pytest.mark.parametrize(
    ("buckets", "bounds", "n"),
    [((1, 1, 6, 3), None, 100_000)]
    + [(b, None, 30_000) for b in BUCKETS[1:]]
    + [(b, bounds, 30_000) for b in BUCKETS[:2] for bounds in CUSTOM_BOUNDS],
)
def test_matches_article_on_random_observations(buckets, bounds, n):
    config = _config(buckets, bounds)
    obs = _observations(config, n, seed=sum(buckets))
    np.testing.assert_array_equal(_discretize(obs, config), _reference(obs, config))


@pytest.mark.parametrize("buckets", BUCKETS)
def test_matches_article_on_and_next_to_the_bounds(buckets):
    config = _config(buckets)
    lo, hi = _bounds32(config)
    rows = []
    for i in range(4):
        for value in _ulp_neighbours(np.array([lo[i], hi[i]]), 3):
            # The other dimensions sit on a bound, far away or in the middle.
            for other in (lo, hi, (lo + hi) / 2, np.full(4, 1e6, np.float32)):
                row = np.array(other, np.float32)
                row[i] = value
                rows.append(row)
    obs = np.stack(rows)
    got = _discretize(obs, config)
    np.testing.assert_array_equal(got, _reference(obs, config))

    # On or below the lower bound: bucket 0; on or above the upper: the last one.
    n = np.array(buckets)
    np.testing.assert_array_equal(_discretize(lo[None], config)[0], 0)
    np.testing.assert_array_equal(_discretize(hi[None], config)[0], n - 1)


@pytest.mark.parametrize(
    "buckets", [(1, 1, 6, 3), (3, 3, 6, 5), (10, 10, 10, 10), (2, 4, 2, 4)]
)
def test_matches_article_next_to_bucket_midpoints(buckets):
    # Halfway between two bucket centres the article rounds half to even, in
    # float64 arithmetic on float32 observations. Observations a few ulps
    # either side of a midpoint must land where the article puts them.
    config = _config(buckets)
    bounds = _reference_bounds(config)
    rows = []
    for i, ((lo, hi), n) in enumerate(zip(bounds, buckets, strict=True)):
        midpoints = [lo + (k + 0.5) * (hi - lo) / (n - 1) for k in range(n - 1)]
        for value in _ulp_neighbours(np.array(midpoints, np.float32), 4):
            row = np.zeros(4, np.float32)
            row[i] = value
            rows.append(row)
    obs = np.stack(rows)
    got, want = _discretize(obs, config), _reference(obs, config)
    bad = np.flatnonzero((got != want).any(axis=1))
    assert bad.size == 0, (
        f"{bad.size} of {len(obs)} observations next to a bucket midpoint differ"
        f" from the article, e.g. obs={obs[bad[0]].tolist()}: qjax"
        f" {got[bad[0]].tolist()}, article {want[bad[0]].tolist()}"
    )


@pytest.mark.parametrize(
    ("buckets", "obs", "expected"),
    [
        # theta: 5 * (0 + 0.4189) / 0.8378 = 2.5 -> 2 (half to even);
        # theta_dot: 2 * (0 + 0.8727) / 1.7453 = 1.
        ((1, 1, 6, 3), (0.0, 0.0, 0.0, 0.0), (0, 0, 2, 1)),
        # theta: 5 * 0.4689 / 0.8378 = 2.80 -> 3; theta_dot: 2 * 0.5727 / 1.7453
        # = 0.656 -> 1 (the docstring's example).
        ((1, 1, 6, 3), (0.0, 0.0, 0.05, -0.3), (0, 0, 3, 1)),
        # Two buckets: 0.5 -> 0; four buckets: 1.5 -> 2 (both half to even).
        ((2, 4, 2, 4), (0.0, 0.0, 0.0, 0.0), (0, 2, 0, 2)),
        # x: 2 * 5.8 / 9.6 = 1.21 -> 1; x_dot: 2 * 0.8 / 1 = 1.6 -> 2;
        # theta: 5 * 0.3189 / 0.8378 = 1.90 -> 2; theta_dot: 4 * 1.3727 / 1.7453
        # = 3.15 -> 3.
        ((3, 3, 6, 5), (1.0, 0.3, -0.1, 0.5), (1, 2, 2, 3)),
        # Far outside, and exactly +-inf.
        ((3, 3, 6, 5), (-1e6, 1e6, -np.inf, np.inf), (0, 2, 0, 4)),
        # A single bucket takes everything.
        ((1, 1, 1, 1), (-1e6, 0.3, np.inf, 0.0), (0, 0, 0, 0)),
    ],
)
def test_hand_computed(buckets, obs, expected):
    config = qjax.Config(buckets=buckets)
    got = qjax.training.discretize(jnp.array(obs, jnp.float32), config)
    assert got.dtype == jnp.int32
    assert got.tolist() == list(expected)
    assert bucketize(np.float32(obs), _reference_bounds(config), buckets) == expected


def test_jit_vmap_and_eager_agree():
    config = qjax.Config(buckets=(3, 3, 6, 5))
    obs = _observations(config, 64, seed=7)
    eager = np.stack([np.asarray(qjax.training.discretize(o, config)) for o in obs])
    jitted = np.stack(
        [np.asarray(jax.jit(qjax.training.discretize)(o, config)) for o in obs]
    )
    np.testing.assert_array_equal(eager, jitted)
    np.testing.assert_array_equal(eager, _discretize(obs, config))


def test_bounds_are_sweepable_leaves():
    narrow = qjax.Config(
        obs_low=(-1.0, -1.0, -0.1, -1.0), obs_high=(1.0, 1.0, 0.1, 1.0)
    )
    configs = qjax.stack_configs([qjax.Config(), narrow])
    obs = jnp.array([0.0, 0.0, 0.06, 0.0], jnp.float32)
    got = jax.vmap(qjax.training.discretize, in_axes=(None, 0))(obs, configs)
    # theta 0.06: 5 * 0.4789 / 0.8378 = 2.86 -> 3 with the article's bounds,
    # 5 * 0.16 / 0.2 = 4 with +-0.1.
    assert got.tolist() == [[0, 0, 3, 1], [0, 0, 4, 1]]


# --- properties ------------------------------------------------------------------

_PROPERTY_CONFIGS = (
    qjax.Config(),
    qjax.Config(buckets=(3, 3, 6, 5)),
    qjax.Config(buckets=(1, 1, 1, 1)),
    qjax.Config(
        buckets=(10, 10, 10, 10),
        obs_low=CUSTOM_BOUNDS[1][0],
        obs_high=CUSTOM_BOUNDS[1][1],
    ),
)
_any_float32 = st.floats(
    width=32, allow_nan=True, allow_infinity=True, allow_subnormal=True
)
_special_float32 = st.sampled_from(
    [np.nan, np.inf, -np.inf, 0.0, -0.0, 1e-45, -1e-45, 1e-40, 3.4e38, -3.4e38]
)


@hypothesis.given(
    obs=st.lists(_any_float32 | _special_float32, min_size=4, max_size=4),
    config=st.sampled_from(_PROPERTY_CONFIGS),
)
def test_any_input_gives_valid_int32_buckets(obs, config):
    got = jax.jit(qjax.training.discretize)(np.array(obs, np.float32), config)
    assert got.dtype == jnp.int32
    assert got.shape == (4,)
    assert np.all(np.asarray(got) >= 0)
    assert np.all(np.asarray(got) <= np.array(config.buckets) - 1)
    row = jax.jit(qjax.training.state_index)(got, config)
    assert 0 <= int(row) < config.num_states


# --- state_index -----------------------------------------------------------------


@pytest.mark.parametrize("buckets", BUCKETS)
def test_state_index_is_ravel_multi_index(buckets):
    config = qjax.Config(buckets=buckets)
    index = np.array(list(itertools.product(*(range(b) for b in buckets))), np.int32)
    got = jax.jit(jax.vmap(qjax.training.state_index, in_axes=(0, None)))(index, config)
    assert got.dtype == jnp.int32
    np.testing.assert_array_equal(got, np.ravel_multi_index(index.T, buckets))
    # So a flat Q-table row is the bucketed table's cell.
    q_table = np.arange(config.num_states * 2).reshape(buckets + (2,))
    flat = q_table.reshape(-1, 2)
    for b in index[:: max(1, len(index) // 50)]:
        np.testing.assert_array_equal(
            flat[int(qjax.training.state_index(b, config))], q_table[tuple(b)]
        )

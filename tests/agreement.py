"""One check that many test files share: a config trains to the same bits
through ``jit(train)`` seed by seed, ``vmap(train)`` and ``study``."""

from __future__ import annotations

import jax
import numpy as np

import qjax


def assert_same(a, b, what: str) -> None:
    """Two TrainResults (or their rows) are equal field by field, bit for bit."""
    for name, x, y in zip(a._fields, a, b, strict=True):
        if x is None or y is None:
            assert x is None and y is None, f"{what}: {name}"
            continue
        # algorithm_state is a pytree (the table, two, counts, a model).
        assert jax.tree.structure(x) == jax.tree.structure(y), f"{what}: {name}"
        for u, v in zip(jax.tree.leaves(x), jax.tree.leaves(y), strict=True):
            np.testing.assert_array_equal(
                np.asarray(u), np.asarray(v), f"{what}: {name}"
            )


def assert_train_vmap_study_agree(
    config: qjax.Config, key: jax.Array, num_seeds: int, singles=(0,)
) -> qjax.TrainResult:
    """Seed ``i`` of ``study(key, config, n)`` equals ``vmap(train)`` over
    ``split(key, n)`` and ``jit(train)(split(key, n)[i])`` for ``i`` in
    ``singles``; returns the study's result."""
    keys = jax.random.split(key, num_seeds)
    batched = jax.jit(jax.vmap(qjax.train, in_axes=(0, None)))(keys, config)
    studied = qjax.study(key, config, num_seeds)
    assert_same(batched, studied, "vmap(train) vs study")
    train = jax.jit(qjax.train)
    for i in singles:
        row = jax.tree.map(lambda x, i=i: x[i], batched)
        assert_same(train(keys[i], config), row, f"train vs vmap, seed {i}")
    return studied

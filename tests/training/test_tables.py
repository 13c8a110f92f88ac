"""The loop's table layouts: which one a table gets, and that both give the same
bits (qjax.training._tables)."""

from __future__ import annotations

import jax
import numpy as np
import pytest

import qjax
from qjax.training import _tables
from qjax.training._tables import QCells


def test_cell_by_cell_only_for_small_tables_in_a_one_kernel_body():
    assert QCells(18, 2, one_kernel=True).cellwise  # CartPole's
    assert not QCells(16, 4, one_kernel=False).cellwise  # FrozenLake's
    assert not QCells(48, 4, one_kernel=True).cellwise  # more than CELLWISE_MAX


def _train(config, cellwise_max, monkeypatch):
    monkeypatch.setattr(_tables, "CELLWISE_MAX", cellwise_max)
    jax.clear_caches()  # the layout is read at trace time
    return jax.jit(qjax.train)(jax.random.key(3), config)


@pytest.mark.parametrize(
    "fields",
    [
        dict(max_episodes=40),
        dict(algorithm="double_q_learning", max_episodes=40),
        dict(env_id="FrozenLake-v1", max_episodes=60),
    ],
)
def test_both_layouts_give_the_same_bits(fields, monkeypatch):
    config = qjax.Config(**fields)
    cells = _train(config, _tables.FORCED, monkeypatch)
    array = _train(config, 0, monkeypatch)
    for a, b in zip(jax.tree.leaves(cells), jax.tree.leaves(array), strict=True):
        np.testing.assert_array_equal(np.asarray(a), np.asarray(b))

"""The loop's table layouts: which one a table gets, and that both give the same
bits (qjax.training._tables)."""

from __future__ import annotations

import jax
import numpy as np
import pytest

import qjax
from qjax.training import _tables
from qjax.training._tables import QCells


def test_which_layout_a_table_gets(monkeypatch):
    # A small table in a body of one kernel is written lane by lane, whatever
    # the observations (CartPole's); so is a discrete task's up to
    # LANE_WRITE_MAX cells; a continuous task's large table takes a scatter
    # unless its dynamics round alike (the test below).
    cartpole = QCells(18, 2, one_kernel=True)
    assert cartpole.by_lane and not cartpole.cellwise
    assert QCells(16, 4, one_kernel=False, by_lane=True).by_lane  # FrozenLake's
    assert not QCells(16, 4, one_kernel=False).by_lane  # a large pool's scatter
    assert not QCells(6400, 3, one_kernel=True).by_lane  # MountainCar's grid
    assert not QCells(48, 4, one_kernel=True).by_lane  # more than CELLWISE_MAX
    assert not QCells(18, 2, tilings=4).by_lane  # tile coded: rows, not a cell
    # Cell by cell only where benchmarks/layouts.py forces it.
    monkeypatch.setattr(_tables, "CELLWISE_MAX", _tables.FORCED)
    assert QCells(18, 2, one_kernel=True).cellwise


def _train(config, cellwise_max, monkeypatch):
    monkeypatch.setattr(_tables, "CELLWISE_MAX", cellwise_max)
    jax.clear_caches()  # the layout is read at trace time
    return jax.jit(qjax.train)(jax.random.key(3), config)


@pytest.mark.parametrize(
    "fields",
    [
        dict(max_episodes=40),
        dict(algorithm="double_q_learning", max_episodes=40),
        dict(algorithm="sarsa_lambda", max_episodes=30),
        dict(env_id="FrozenLake-v1", max_episodes=60),
    ],
)
def test_every_layout_gives_the_same_bits(fields, monkeypatch):
    # Cell by cell, one array written lane by lane (the default for these),
    # and one array written by a scatter (CELLWISE_MAX = 0, for CartPole).
    config, default = qjax.Config(**fields), _tables.CELLWISE_MAX
    cells = _train(config, _tables.FORCED, monkeypatch)
    for cellwise_max in (default, 0):
        array = _train(config, cellwise_max, monkeypatch)
        for a, b in zip(jax.tree.leaves(cells), jax.tree.leaves(array), strict=True):
            np.testing.assert_array_equal(np.asarray(a), np.asarray(b))


@pytest.mark.parametrize("tiles", [False, True])
@pytest.mark.parametrize("batched", ["all", "table", "indices"])
def test_lane_by_lane_writes_equal_a_scatter(tiles, batched):
    # qjax._select.set_cells under vmap: a loop over the lanes of dynamic update
    # slices, which must write what the scatter writes, whichever of its
    # arguments vary with the lane.
    from qjax._select import set_cells

    rng = np.random.default_rng(0)
    lanes, rows, cols = 5, 7, 3
    shape = (lanes, 4) if tiles else (lanes,)
    values = rng.normal(size=(lanes, rows, cols)).astype(np.float32)
    # Distinct rows within a lane, as a tile-coded state's are.
    k = 4 if tiles else 1
    r = np.stack([rng.permutation(rows)[:k] for _ in range(lanes)])
    r = r.reshape(shape).astype(np.int32)
    # One action per lane, also for a tile-coded state's several rows.
    c = rng.integers(0, cols, size=lanes).astype(np.int32)
    new = rng.normal(size=shape).astype(np.float32)
    axes = {
        "all": (0, 0, 0, 0),
        "table": (0, None, None, None),
        "indices": (None, 0, 0, 0),
    }[batched]
    args = [
        jax.numpy.asarray(x if axis == 0 else x[0])
        for x, axis in zip((values, r, c, new), axes, strict=True)
    ]

    def scatter(v, r, c, x):
        return v.at[r, c].set(x)

    got = jax.jit(jax.vmap(set_cells, in_axes=axes, axis_size=lanes))(*args)
    want = jax.vmap(scatter, in_axes=axes, axis_size=lanes)(*args)
    np.testing.assert_array_equal(np.asarray(got), np.asarray(want))
    # Unbatched, it is the scatter itself.
    one = [jax.numpy.asarray(x[0]) for x in (values, r, c, new)]
    np.testing.assert_array_equal(
        np.asarray(set_cells(*one)), np.asarray(scatter(*one))
    )


def test_which_tasks_tables_are_written_by_lane():
    from qjax.training._chunk import lane_writes

    assert lane_writes(qjax.Config(env_id="CliffWalking-v1"))
    # Continuous tasks: where their dynamics round alike in both emitters
    # and the table is at most ROUNDS_ALIKE_LANE_MAX cells.
    assert lane_writes(qjax.Config(env_id="Acrobot-v1"))  # 324 x 3
    assert lane_writes(qjax.preset("mountaincar-tiles"))  # 2,704 x 3
    assert not lane_writes(qjax.Config(env_id="MountainCar-v0"))  # 6,400 x 3
    assert not lane_writes(qjax.Config(env_id="Pendulum-v1"))
    assert not lane_writes(qjax.Config(env_id="MountainCarContinuous-v0"))
    assert QCells(48, 4, by_lane=True).by_lane  # CliffWalking's
    assert QCells(500, 6, by_lane=True).by_lane  # Taxi's
    assert QCells(441, 11, by_lane=True).by_lane  # Jack's car rental
    assert not QCells(30000, 3, by_lane=True).by_lane  # more than LANE_WRITE_MAX
    assert not QCells(324, 3).by_lane  # without by_lane: a task not rounding alike


@pytest.mark.parametrize(
    "config",
    [
        qjax.Config(tilings=4, max_episodes=30),  # CartPole-v0's 448 x 2
        qjax.preset("mountaincar-tiles").replace(max_episodes=3),
        # Acrobot's own tile coding (230,496 cells) keeps the scatter; a
        # smaller one of its dynamics is written lane by lane.
        qjax.preset("acrobot-tiles").replace(
            tilings=4, buckets=(4, 4, 4, 4), max_episodes=2
        ),
    ],
    ids=["cartpole", "mountaincar", "acrobot"],
)
def test_tile_codings_written_lane_by_lane_keep_the_scatters_bits(config, monkeypatch):
    # CartPole's, MountainCar-v0's and Acrobot's dynamics round alike in a
    # loop of one kernel and kernel by kernel (EnvAdapter.rounds_alike), so
    # their tile codings' weights are written lane by lane, and the loop is
    # one kernel; a scatter (the layout of a task that does not round alike)
    # keeps it kernel by kernel. Both must give the same bits. (Acrobot's grid
    # is checked by its golden preset, pinned when it took the scatter.)
    from qjax.runners._xla import loops_fused
    from qjax.training import _chunk

    if not loops_fused():
        pytest.skip("loops run kernel by kernel here (QJAX_FUSE_LOOPS=0)")
    assert _chunk.lane_writes(config)
    keys = jax.random.split(jax.random.key(5), 2)

    def run():
        jax.clear_caches()  # the layout is read at trace time
        lowered = jax.jit(jax.vmap(qjax.train, in_axes=(0, None))).lower(keys, config)
        scatters = lowered.as_text().count('"stablehlo.scatter"(')
        return scatters, lowered.compile()(keys, config)

    lane_scatters, lanes = run()
    monkeypatch.setattr(_chunk, "lane_writes", lambda config: False)
    scatters, scatter = run()
    jax.clear_caches()  # the scatter's trace must not outlive the patch
    assert lane_scatters < scatters  # two programs: the table's writes differ
    assert int(np.asarray(lanes.episode_length).sum()) > 200
    for a, b in zip(jax.tree.leaves(lanes), jax.tree.leaves(scatter), strict=True):
        np.testing.assert_array_equal(np.asarray(a), np.asarray(b))

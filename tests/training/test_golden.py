"""Golden results: the training loop computes exactly what it computed before.

``tests/golden/train_results.json`` was written by ``tests/golden/capture.py``
from the loop as it stood before environments and algorithms became plug-ins.
Each case (``tests/golden/cases.py``: the article's ``Config()``, CartPole-v1,
the textbook bootstrap and every preset) is trained on fixed keys through
``train`` seed by seed, ``vmap(train)`` and ``study``, and each seed's episode
count, transitions, solve episode and the hashes of its Q-table, episode
lengths and returns must be the pinned ones, bit for bit. (A single seed's
compilation may round differently from a batch's, as Pendulum's sin and cos
do, so each of the three ways has its own pinned values; for every other case
they are equal.) Since a single seed runs as two lanes and a batch goes
through the chunk's ``custom_vmap`` rule, Pendulum's three ways agree too, on
the single seed's values. For the two cases whose rounding is most fragile,
a batch of one, stacked configs and a study over two devices must give the
pinned bits as well. ``test_golden_modes.py`` runs this file again in
processes with two CPU devices: all of it with ``QJAX_FUSE_LOOPS=0`` (loops
kernel by kernel, not single kernels), and the two-device studies, which
this one-device process skips, with loops fused.
"""

from __future__ import annotations

import json
import pathlib
import sys

import jax
import pytest

GOLDEN = pathlib.Path(__file__).resolve().parent / "golden"
sys.path.insert(0, str(GOLDEN))

from capture import fingerprint, train_batched, train_single  # noqa: E402
from cases import CASES, KEY, NUM_SEEDS  # noqa: E402

import qjax  # noqa: E402

PINNED = json.loads((GOLDEN / "train_results.json").read_text())
# preset:article is Config() itself (tested by "article").
NAMES = [name for name in CASES if name != "preset:article"]


def _check(name: str, result, kind: str = "batched") -> None:
    got, want = fingerprint(result), PINNED[name][kind]
    for field, values in want.items():
        assert got[field] == values, f"{name}: {field} differs from the golden run"


def test_every_case_is_pinned():
    assert set(PINNED) == set(CASES)
    assert qjax.preset("article") == qjax.Config()


@pytest.mark.parametrize("name", NAMES)
def test_train_seed_by_seed(name):
    _check(name, train_single(CASES[name]()), "single")


def _vmap_kind(name: str) -> str:
    # Pendulum's old 4-seed vmap evaluated sin and cos in another vector form;
    # since a batch is stepped through the chunk's custom_vmap rule, it
    # compiles as one seed's two lanes and a study's block do, in both modes.
    return "single" if name == "preset:pendulum-v1" else "batched"


@pytest.mark.parametrize("name", NAMES)
def test_vmap_train(name):
    _check(name, train_batched(CASES[name]()), _vmap_kind(name))


@pytest.mark.parametrize("name", NAMES)
def test_study(name):
    config = CASES[name]()
    _check(
        name, qjax.study(KEY(), config, NUM_SEEDS, devices=jax.devices()[:1]), "study"
    )


# --- the other ways of calling the loop ----------------------------------------------
#
# The two cases whose dynamics round differently wherever LLVM may contract a
# multiply into an add across the body (qjax.runners._xla): a batch of one,
# stacked configs and a study sharded over two devices give each seed's pinned
# single-seed bits too.
WAYS = ["cartpole-v1", "preset:acrobot-v1"]


def _check_first_seed(name: str, result) -> None:
    got, want = fingerprint(result), PINNED[name]["single"]
    for field, values in want.items():
        assert got[field] == values[:1], f"{name}: {field} differs from seed 0's"


@pytest.mark.parametrize("name", WAYS)
def test_vmap_over_one_seed(name):
    keys = jax.random.split(KEY(), NUM_SEEDS)[:1]
    batch = jax.jit(jax.vmap(qjax.train, in_axes=(0, None)))
    _check_first_seed(name, batch(keys, CASES[name]()))


@pytest.mark.parametrize("name", WAYS)
def test_vmap_over_stacked_configs(name):
    config = CASES[name]()
    stacked = qjax.stack_configs([config, config.replace(discount=0.98)])
    key = jax.random.split(KEY(), NUM_SEEDS)[0]
    result = jax.jit(jax.vmap(qjax.train, in_axes=(None, 0)))(key, stacked)
    _check_first_seed(name, jax.tree.map(lambda x: x[:1], result))
    # The other config learned something else (the batch did not share rows).
    assert fingerprint(result)["q_table"][1] != PINNED[name]["single"]["q_table"][0]


@pytest.mark.parametrize("name", WAYS)
def test_study_over_two_devices(name):
    """Run by test_golden_modes.py in processes with two CPU devices."""
    if jax.device_count() < 2:
        pytest.skip("one device here; test_golden_modes.py runs this on two")
    runner = qjax.Study(KEY(), CASES[name](), NUM_SEEDS, devices=jax.devices()[:2])
    assert runner.num_devices == 2
    _check(name, runner.run(), "study")

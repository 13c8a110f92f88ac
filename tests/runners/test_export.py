"""The export cache (qjax/runners/_export.py): a second process loads a study's
programs instead of tracing them, with the same bits as tracing; a user's task,
algorithm or schedule is traced as before; a corrupt entry falls back."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import gymnax
import jax
import numpy as np
import optax
import pytest

import qjax
from qjax.runners import _export

# A small study; prints its result and the programs read from the export cache.
_PROBE = textwrap.dedent(
    """
    import json, jax, numpy as np
    import qjax
    from qjax.runners import _export
    result = qjax.study(jax.random.key(3), qjax.Config(max_episodes=30), 4)
    print(json.dumps({
        "read": _export.READ,
        "leaves": [np.asarray(x).tolist() for x in jax.tree.leaves(result)],
    }))
    """
)


def _probe(cache: Path) -> dict:
    env = dict(os.environ, JAX_PLATFORMS="cpu", QJAX_CACHE_DIR=str(cache))
    env.pop("XLA_FLAGS", None)
    done = subprocess.run(
        [sys.executable, "-c", _PROBE], env=env, capture_output=True, text=True,
        timeout=1800, check=False,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr[-3000:]
    return json.loads(done.stdout.strip().splitlines()[-1])


def _leaves(result) -> list:
    return [np.asarray(x).tolist() for x in jax.tree.leaves(result)]


@pytest.fixture
def cache_dir(tmp_path):
    """This process's compile (and export) cache in ``tmp_path``, for one test."""
    before = qjax.compile_cache_dir()
    _export._LOADED.clear()
    try:
        yield qjax.enable_compile_cache(tmp_path / "cache")
    finally:
        _export._LOADED.clear()
        if before is None:
            qjax.disable_compile_cache()
        else:
            qjax.enable_compile_cache(before)


def _entries(cache: Path) -> list[Path]:
    return sorted((cache / _export.SUBDIR).glob(f"*{_export.SUFFIX}"))


def test_a_second_process_loads_the_programs_with_the_bits_of_tracing(tmp_path):
    cold = _probe(tmp_path / "cache")
    names = sorted(p.name.split("-")[0] for p in _entries(tmp_path / "cache"))
    assert names == ["finalize", "init", "local"]
    assert cold["read"] == []
    warm = _probe(tmp_path / "cache")
    assert sorted(warm["read"]) == ["finalize", "init", "local"]
    assert warm["leaves"] == cold["leaves"]
    # The same study traced in this process, the export cache unused.
    config = qjax.Config(max_episodes=30)
    before = qjax.compile_cache_dir()
    qjax.disable_compile_cache()
    try:
        traced = qjax.study(jax.random.key(3), config, 4)
    finally:
        if before is not None:
            qjax.enable_compile_cache(before)
    assert _leaves(traced) == cold["leaves"]


def _same(table):
    return table


def _user_env():
    env, params = gymnax.make("FrozenLake-misc")  # the same task, as a user's
    return qjax.envs.from_gymnax("test/Export-v0", env, params)


@pytest.mark.parametrize(
    "fields",
    [
        {"learning_schedule": optax.constant_schedule(0.5)},
        {"explore_schedule": optax.constant_schedule(0.1)},
        # A variation of a built-in algorithm, under its name.
        {"algorithm": qjax.algorithms.q_learning()._replace(greedy_table=_same)},
        "user env",
    ],
    ids=["learning_schedule", "explore_schedule", "algorithm_value", "user_env"],
)
def test_a_users_function_is_traced_not_exported(cache_dir, fields):
    if fields == "user env":
        fields = {"env": _user_env()}
    config = qjax.Config(max_episodes=20, **fields)
    assert not _export.cacheable(config)
    qjax.study(jax.random.key(0), config, 2)
    assert _entries(cache_dir) == []


def test_built_in_names_are_cached():
    assert _export.cacheable(qjax.Config())
    assert _export.cacheable(qjax.Config(env_id="FrozenLake-v1", algorithm="sarsa"))
    adapter = qjax.envs.env_adapter("CartPole-v0")
    assert _export.cacheable(qjax.Config(env=adapter))


def test_a_corrupt_entry_falls_back_and_is_written_anew(cache_dir):
    config = qjax.Config(max_episodes=20)
    first = _leaves(qjax.study(jax.random.key(1), config, 2))
    entries = _entries(cache_dir)
    assert len(entries) == 3
    for path in entries:
        path.write_bytes(b"not an exported program")
    _export._LOADED.clear()
    del _export.READ[:]
    again = _leaves(qjax.study(jax.random.key(1), config, 2))
    assert again == first
    assert _export.READ == []  # nothing usable was read
    for path in _entries(cache_dir):  # exported again, whole
        assert _export._read(path) is not None
    del _export.READ[:]
    _export._LOADED.clear()
    assert _leaves(qjax.study(jax.random.key(1), config, 2)) == first
    assert sorted(_export.READ) == ["finalize", "init", "local"]


def test_a_program_that_cannot_be_exported_is_traced(cache_dir, monkeypatch):
    # As when jax.export's serializer (flatbuffers) is missing.
    monkeypatch.setattr(_export, "_export", lambda *args: None)
    config = qjax.Config(max_episodes=20)
    result = qjax.study(jax.random.key(1), config, 2)
    assert int(np.asarray(result.num_episodes).min()) > 0
    assert _entries(cache_dir) == []

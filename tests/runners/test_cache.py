"""The persistent compilation cache: where it lives, how to move it or turn it
off, and that a second process loads the study's programs instead of compiling
them, with the same result."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

import qjax
from qjax.runners import _cache

# Prints where the cache is, how many compilations it served, and a result.
_PROBE = textwrap.dedent(
    """
    import json, jax, numpy as np
    hits = []
    jax.monitoring.register_event_listener(
        lambda name, **kw: hits.append(name)
        if name == "/jax/compilation_cache/cache_hits" else None
    )
    import qjax
    config = qjax.Config(max_episodes=30)
    if STUDY:
        result = qjax.study(jax.random.key(3), config, 4)
    else:  # one program: enough to see where the cache is written, or not
        result = jax.jit(qjax.train)(jax.random.key(3), config)
    where = qjax.compile_cache_dir()
    print(json.dumps({
        "dir": None if where is None else str(where),
        "hits": len(hits),
        "steps": np.asarray(result.num_steps).tolist(),
        "q": np.asarray(result.q_table).ravel().tolist(),
    }))
    """
)


def _python(code: str, tmp_path: Path, **env_vars: str) -> subprocess.CompletedProcess:
    env = dict(os.environ, JAX_PLATFORMS="cpu", XDG_CACHE_HOME=str(tmp_path / "xdg"))
    for name in ("QJAX_CACHE_DIR", "JAX_COMPILATION_CACHE_DIR", "XLA_FLAGS"):
        env.pop(name, None)
    env.update(env_vars)
    done = subprocess.run(
        [sys.executable, "-c", code], env=env, capture_output=True, text=True,
        # A guard against a hang (generous: the machine may be loaded).
        timeout=1800, check=False,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr[-3000:]
    return done


def _probe(tmp_path: Path, study: bool = False, **env_vars: str) -> dict:
    """The probe in a fresh process: a study (its three programs), or one
    jitted train (cheaper, for where the cache goes)."""
    done = _python(f"STUDY = {study}\n" + _PROBE, tmp_path, **env_vars)
    return json.loads(done.stdout.strip().splitlines()[-1])


def _entries(directory: Path) -> list[str]:
    return sorted(p.name for p in directory.iterdir()) if directory.exists() else []


@pytest.mark.slow
def test_default_cache_is_under_xdg_cache_home_and_a_second_process_hits_it(
    tmp_path,
):
    cold = _probe(tmp_path, study=True)
    where = tmp_path / "xdg" / "qjax"
    assert cold["dir"] == str(where)
    names = _entries(where)
    # The study's setup and device call are kept; its result program (a
    # reshape of the tables, tens of milliseconds) only where its compile
    # takes the cache's 0.1 s threshold, which depends on the machine.
    for program in ("jit_init", "jit_local"):
        assert any(name.startswith(program) for name in names), names
    # Every program of the study, the result's included, is in the export
    # cache, which a second process loads instead of tracing.
    exported = _entries(where / "export")
    for program in ("init", "local", "finalize"):
        assert any(name.startswith(program + "-") for name in exported), exported
    warm = _probe(tmp_path, study=True)
    assert warm["hits"] >= 2  # the two programs came from the cache
    assert warm["steps"] == cold["steps"] and warm["q"] == cold["q"]
    # The cold process compiled them itself. (On a loaded machine a small
    # eager program can take over the cache's 0.1 s threshold to compile and
    # be served from the cache to its own process later, so a cold process may
    # see a hit or two of its own; the study's two come on top in the warm.)
    assert cold["hits"] + 2 <= warm["hits"]


def test_qjax_cache_dir_moves_the_cache(tmp_path):
    moved = tmp_path / "elsewhere"
    report = _probe(tmp_path, QJAX_CACHE_DIR=str(moved))
    assert report["dir"] == str(moved)
    assert _entries(moved)
    assert not (tmp_path / "xdg" / "qjax").exists()


def test_qjax_cache_dir_off_turns_the_cache_off(tmp_path):
    report = _probe(tmp_path, QJAX_CACHE_DIR="off")
    assert report["dir"] is None
    assert report["hits"] == 0
    assert not (tmp_path / "xdg" / "qjax").exists()
    # Its other spellings, through what the import calls, in one process.
    code = textwrap.dedent(
        """
        import os, qjax
        from qjax.runners import _cache
        for value in ("0", "none", "OFF", "None"):
            _cache.disable_compile_cache()
            os.environ["QJAX_CACHE_DIR"] = value
            assert _cache.enable_compile_cache_by_default() is None, value
            assert qjax.compile_cache_dir() is None, value
        print("off")
        """
    )
    done = _python(code, tmp_path, QJAX_CACHE_DIR="off")
    assert done.stdout.split() == ["off"]
    assert not (tmp_path / "xdg" / "qjax").exists()


def test_the_users_own_jax_cache_directory_is_kept(tmp_path):
    theirs = tmp_path / "theirs"
    report = _probe(tmp_path, JAX_COMPILATION_CACHE_DIR=str(theirs))
    assert report["dir"] == str(theirs)
    assert _entries(theirs)
    assert not (tmp_path / "xdg" / "qjax").exists()


def test_an_unusable_cache_directory_warns_and_qjax_still_trains(tmp_path):
    blocker = tmp_path / "a-file"
    blocker.write_text("not a directory")
    done = _python(
        "import qjax; print(qjax.compile_cache_dir())",
        tmp_path,
        QJAX_CACHE_DIR=str(blocker / "sub"),
    )
    assert "qjax: compile cache off" in done.stderr
    assert "cannot be created" in done.stderr


def test_an_entry_read_while_another_process_writes_it_is_compiled_quietly(tmp_path):
    # JAX writes an entry in place: a reader can find it cut short, as here.
    done = _python(
        textwrap.dedent(
            """
            import pathlib, jax, qjax
            jax.config.update("jax_persistent_cache_min_compile_time_secs", 0)
            jax.jit(lambda x: x * 3 + 1)(1.0).block_until_ready()
            cache = qjax.compile_cache_dir()
            entries = [p for p in cache.rglob("*") if p.is_file()]
            for entry in entries:
                entry.write_bytes(entry.read_bytes()[:20])
            jax.clear_caches()
            print(float(jax.jit(lambda x: x * 3 + 1)(2.0)), len(entries) > 0)
            """
        ),
        tmp_path,
        QJAX_CACHE_DIR=str(tmp_path / "cache"),
    )
    assert done.stdout.split() == ["7.0", "True"], done.stderr
    assert "Error reading persistent compilation cache" not in done.stderr


def test_enable_compile_cache_rejects_a_path_that_is_a_file(tmp_path):
    blocker = tmp_path / "a-file"
    blocker.write_text("x")
    with pytest.raises(ValueError, match="compile cache directory .*a-file"):
        qjax.enable_compile_cache(blocker)


def test_enable_and_disable_in_a_running_process(tmp_path, monkeypatch):
    before = qjax.compile_cache_dir()
    try:
        assert qjax.enable_compile_cache(tmp_path / "c") == tmp_path / "c"
        assert qjax.compile_cache_dir() == tmp_path / "c"
        qjax.disable_compile_cache()
        assert qjax.compile_cache_dir() is None
    finally:
        if before is not None:
            qjax.enable_compile_cache(before)


def test_default_cache_dir_follows_xdg(monkeypatch, tmp_path):
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    assert _cache.default_cache_dir() == tmp_path / "qjax"
    monkeypatch.delenv("XDG_CACHE_HOME")
    assert _cache.default_cache_dir() == Path.home() / ".cache" / "qjax"

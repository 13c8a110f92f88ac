"""qjax.fuse_small_loops: the opt-in XLA:CPU option, and what it keeps."""

from __future__ import annotations

import ast
import json
import os
import subprocess
import sys
import textwrap

import pytest

import qjax
from qjax.runners import _xla

OPTION = "xla_cpu_small_while_loop_byte_threshold"


def _python(code: str, **env_vars: str) -> subprocess.CompletedProcess:
    env = dict(os.environ, JAX_PLATFORMS="cpu")
    for name in ("XLA_FLAGS", "QJAX_FUSE_LOOPS"):
        env.pop(name, None)
    env.update(env_vars)
    return subprocess.run(
        [sys.executable, "-c", textwrap.dedent(code)],
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )


def _flags_after(code: str, **env_vars: str) -> tuple[str, str]:
    code += "\nimport os; print(repr(os.environ.get('XLA_FLAGS', '')))"
    done = _python(code, **env_vars)
    assert done.returncode == 0, done.stderr[-3000:]
    *_, returned, flags = done.stdout.strip().splitlines()
    return returned, ast.literal_eval(flags)


def test_import_leaves_xla_flags_alone_unless_asked():
    returned, flags = _flags_after("import qjax; print('-')")
    assert flags == ""
    returned, flags = _flags_after("import qjax; print('-')", QJAX_FUSE_LOOPS="1")
    assert flags == f"--xla_backend_extra_options={OPTION}={_xla.LOOP_BYTES}"


@pytest.mark.parametrize(
    ("before", "after"),
    [
        ("", f"--xla_backend_extra_options={OPTION}=4096"),
        (
            "--xla_force_host_platform_device_count=2",
            "--xla_force_host_platform_device_count=2"
            f" --xla_backend_extra_options={OPTION}=4096",
        ),
        (  # joins the user's own backend options
            "--xla_backend_extra_options=xla_cpu_disable_loop_unrolling=true",
            "--xla_backend_extra_options=xla_cpu_disable_loop_unrolling=true,"
            f"{OPTION}=4096",
        ),
        (  # keeps the user's own value
            f"--xla_backend_extra_options={OPTION}=99",
            f"--xla_backend_extra_options={OPTION}=99",
        ),
    ],
)
def test_fuse_small_loops_edits_xla_flags(before, after):
    returned, flags = _flags_after(
        "import qjax; print(qjax.fuse_small_loops(4096))", XLA_FLAGS=before
    )
    assert returned == "True"
    assert flags == after


def test_fuse_small_loops_does_nothing_once_jax_has_started():
    returned, flags = _flags_after(
        "import jax, qjax; jax.numpy.zeros(1).block_until_ready();"
        " print(qjax.fuse_small_loops())"
    )
    assert returned == "False"
    assert flags == ""


@pytest.mark.parametrize("bad", [-1, 1.5, "1024", True])
def test_fuse_small_loops_rejects_bad_thresholds(bad):
    with pytest.raises(ValueError, match="threshold=.*integer >= 0"):
        qjax.fuse_small_loops(bad)


def test_bad_environment_value_is_a_clear_error():
    done = _python("import qjax", QJAX_FUSE_LOOPS="yes")
    assert done.returncode != 0
    assert "QJAX_FUSE_LOOPS='yes'; allowed: 1 (fuse loops) or 0" in done.stderr


_FUSED_STUDY = """
import json, jax, numpy as np, qjax
assert qjax.use_cpu_cores(2) == 2
config = qjax.Config()
key = jax.random.key(11)
study = qjax.Study(key, config, 128)
lengths = np.asarray(study.run().episode_length)
keys = jax.random.split(key, 128)
train = jax.jit(qjax.train)
same = [
    bool(np.array_equal(lengths[i], train(keys[i], config).episode_length))
    for i in range(128)
]
print(json.dumps({"block": study.block, "same": same}))
"""


def test_fused_study_still_reproduces_train_seed_by_seed():
    done = _python(_FUSED_STUDY, QJAX_FUSE_LOOPS="1")
    assert done.returncode == 0, done.stderr[-3000:]
    report = json.loads(done.stdout.strip().splitlines()[-1])
    assert report["block"] == 64  # 128 seeds on 2 devices: one fused block each
    assert all(report["same"])

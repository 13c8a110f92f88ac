"""qjax.internal.fuse_small_loops: the XLA:CPU options import qjax sets, and
what they keep."""

from __future__ import annotations

import ast
import os
import subprocess
import sys
import textwrap

import pytest

import qjax
from qjax.runners import _xla

OPTION = "xla_cpu_small_while_loop_byte_threshold"
NO_UNROLL = "xla_cpu_disable_loop_unrolling=true"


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
        timeout=1800,  # a guard against a hang (generous: the machine may be loaded)
        check=False,
    )


def _flags_after(code: str, **env_vars: str) -> tuple[str, str]:
    code += "\nimport os; print(repr(os.environ.get('XLA_FLAGS', '')))"
    done = _python(code, **env_vars)
    assert done.returncode == 0, done.stderr[-3000:]
    *_, returned, flags = done.stdout.strip().splitlines()
    return returned, ast.literal_eval(flags)


def test_import_fuses_loops_unless_asked_not():
    """And a study's blocks follow: 64 seeds with loops fused, 128 without.

    (That every way of calling the loop computes the same bits in both modes,
    ``tests/training/test_golden_modes.py`` checks.)
    """
    both = f"--xla_backend_extra_options={OPTION}={_xla.LOOP_BYTES},{NO_UNROLL}"
    block = "import qjax; print(qjax.internal.study_schedule('cpu').block_seeds)"
    assert _flags_after(block) == ("64", both)
    assert _flags_after(block, QJAX_FUSE_LOOPS="1") == ("64", both)
    assert _flags_after(block, QJAX_FUSE_LOOPS="0") == ("128", "")


def test_import_after_jax_started_leaves_flags_alone():
    returned, flags = _flags_after(
        "import jax; jax.numpy.zeros(1).block_until_ready(); import qjax; print('-')"
    )
    assert flags == ""


@pytest.mark.parametrize(
    ("before", "after"),
    [
        ("", f"--xla_backend_extra_options={OPTION}=4096,{NO_UNROLL}"),
        (
            "--xla_force_host_platform_device_count=2",
            "--xla_force_host_platform_device_count=2"
            f" --xla_backend_extra_options={OPTION}=4096,{NO_UNROLL}",
        ),
        (  # joins the user's own backend options, keeping their unrolling
            "--xla_backend_extra_options=xla_cpu_disable_loop_unrolling=false",
            "--xla_backend_extra_options=xla_cpu_disable_loop_unrolling=false,"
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
        "import qjax; print(qjax.internal.fuse_small_loops(4096))",
        XLA_FLAGS=before,
        QJAX_FUSE_LOOPS="0",
    )
    assert returned == "True"
    assert flags == after


def test_fuse_small_loops_does_nothing_once_jax_has_started():
    returned, flags = _flags_after(
        "import jax, qjax; jax.numpy.zeros(1).block_until_ready();"
        " print(qjax.internal.fuse_small_loops())",
        QJAX_FUSE_LOOPS="0",
    )
    assert returned == "False"
    assert flags == ""


@pytest.mark.parametrize("bad", [-1, 1.5, "1024", True])
def test_fuse_small_loops_rejects_bad_thresholds(bad):
    with pytest.raises(ValueError, match="threshold=.*integer >= 0"):
        qjax.internal.fuse_small_loops(bad)


def test_bad_environment_value_is_a_clear_error():
    done = _python("import qjax", QJAX_FUSE_LOOPS="yes")
    assert done.returncode != 0
    assert "QJAX_FUSE_LOOPS='yes'; allowed: 1 (fuse loops) or 0" in done.stderr

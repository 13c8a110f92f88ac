"""The golden results once more, with XLA running the loop kernel by kernel.

``import qjax`` compiles small loops as single kernels unless
``QJAX_FUSE_LOOPS=0``; both ways must compute the pinned bits. XLA reads the
setting once per process, so ``test_golden.py`` runs again in a fresh one.
"""

from __future__ import annotations

import os
import pathlib
import subprocess
import sys

import pytest

HERE = pathlib.Path(__file__).resolve().parent


@pytest.mark.slow
def test_golden_results_kernel_by_kernel():
    env = dict(os.environ, QJAX_FUSE_LOOPS="0", JAX_PLATFORMS="cpu")
    env.pop("XLA_FLAGS", None)
    done = subprocess.run(
        [
            sys.executable, "-m", "pytest", str(HERE / "test_golden.py"),
            "-q", "-p", "no:cacheprovider", "-p", "no:xdist", "-o", "addopts=",
        ],
        cwd=HERE.parents[1], env=env, capture_output=True, text=True,
        timeout=1800, check=False,
    )  # fmt: skip
    assert done.returncode == 0, done.stdout[-4000:] + done.stderr[-2000:]
    assert " passed" in done.stdout and "failed" not in done.stdout

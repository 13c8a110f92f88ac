"""A study across processes (``jax.distributed``) equals the same study in one.

As the README's multi-host paragraph says to run it: two processes on this
machine, each calling ``jax.distributed.initialize`` with a localhost
coordinator and Gloo's CPU collectives, then the same ``qjax.Study`` call.
Each process holds one CPU device; every process must end with the whole
result, seed for seed the one a single process computes, and a checkpoint
taken across processes must resume to the same result.
"""

from __future__ import annotations

import os
import socket
import subprocess
import sys
import textwrap

import jax
import numpy as np
import pytest

import qjax

KEY = 7
NUM_SEEDS = 96  # 48 per process: 96 does not divide into full 128-seed blocks
CONFIG = dict(max_episodes=400)

_WORKER = (
    textwrap.dedent(
        """
    import sys
    import jax
    import numpy as np

    port, process_id, out = sys.argv[1], int(sys.argv[2]), sys.argv[3]
    jax.config.update("jax_cpu_collectives_implementation", "gloo")
    jax.distributed.initialize(
        coordinator_address=f"localhost:{port}", num_processes=2,
        process_id=process_id,
    )
    import qjax

    assert len(jax.devices()) == 2 and len(jax.local_devices()) == 1
    config = qjax.Config(**CONFIG)
    study = qjax.Study(jax.random.key(KEY), config, NUM_SEEDS)
    reports = []
    study.advance(num_chunks=4)
    reports.append(study.progress())
    # A checkpoint across processes, resumed by a fresh Study.
    arrays = study.state_arrays()
    resumed = qjax.Study(jax.random.key(KEY), config, NUM_SEEDS)
    resumed.load_state_arrays(arrays)
    result = resumed.run(progress=reports.append)
    fields = {
        name: np.asarray(value)
        for name, value in result._asdict().items() if value is not None
    }
    fields["episodes_done"] = resumed.episodes_done()
    fields["steps_done"] = np.asarray(reports[-1].steps_done)
    np.savez(out, **fields)
    """
    )
    .replace("CONFIG", repr(CONFIG))
    .replace("KEY", str(KEY))
    .replace("NUM_SEEDS", str(NUM_SEEDS))
)


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("localhost", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="module")
def two_processes(tmp_path_factory):
    """Runs the worker in 2 processes; returns each one's result arrays."""
    tmp = tmp_path_factory.mktemp("multiprocess")
    env = dict(os.environ, JAX_PLATFORMS="cpu", QJAX_CACHE_DIR=str(tmp / "cache"))
    env.pop("XLA_FLAGS", None)  # one CPU device per process
    port = _free_port()
    outs = [tmp / f"process{i}.npz" for i in range(2)]
    procs = [
        subprocess.Popen(
            [sys.executable, "-c", _WORKER, str(port), str(i), str(outs[i])],
            env=env,
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
        )  # fmt: skip
        for i in range(2)
    ]
    logs = []
    for proc in procs:
        try:
            logs.append(proc.communicate(timeout=1800)[0])
        except subprocess.TimeoutExpired:
            for p in procs:
                p.kill()
            pytest.fail("the two-process study did not finish in 600 s")
    for i, proc in enumerate(procs):
        assert proc.returncode == 0, f"process {i}:\n{logs[i][-4000:]}"
    return [dict(np.load(out)) for out in outs]


def test_every_process_gets_the_same_whole_result(two_processes):
    first, second = two_processes
    assert first.keys() == second.keys()
    for name in first:
        np.testing.assert_array_equal(first[name], second[name], err_msg=name)
    assert first["num_steps"].shape == (NUM_SEEDS,)


def test_two_processes_equal_one_process_seed_for_seed(two_processes):
    config = qjax.Config(**CONFIG)
    study = qjax.Study(jax.random.key(KEY), config, NUM_SEEDS)
    result = study.run()
    got = two_processes[0]
    for name, value in result._asdict().items():
        if value is None:
            assert name not in got
            continue
        # Bit for bit: the same seeds in the same blocks' program.
        np.testing.assert_array_equal(got[name], np.asarray(value), err_msg=name)
    np.testing.assert_array_equal(got["episodes_done"], study.episodes_done())
    assert int(got["steps_done"]) == int(np.asarray(result.num_steps).sum())

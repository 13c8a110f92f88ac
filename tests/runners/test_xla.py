"""qjax.internal.fuse_small_loops: the XLA:CPU options import qjax sets, and
what they keep."""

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
    both = f"--xla_backend_extra_options={OPTION}={_xla.LOOP_BYTES},{NO_UNROLL}"
    returned, flags = _flags_after("import qjax; print('-')")
    assert flags == both
    returned, flags = _flags_after("import qjax; print('-')", QJAX_FUSE_LOOPS="1")
    assert flags == both
    returned, flags = _flags_after("import qjax; print('-')", QJAX_FUSE_LOOPS="0")
    assert flags == ""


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


# The same seeds through every way of calling the loop: one jitted seed, vmap
# over 3 and over 1, stacked configs, and a study sharded over 2 devices. Each
# seed's digest covers its Q-table's bits, episode lengths and returns.
_WAYS = """
import hashlib, json, jax, numpy as np, qjax, qjax.internal
assert qjax.use_cpu_cores(2) == 2
def digest(result, i):
    parts = [np.asarray(x)[i] for x in
             (result.q_table, result.episode_length, result.episode_return)]
    return hashlib.sha256(b"".join(p.tobytes() for p in parts)).hexdigest()
cases = {
    "acrobot": qjax.preset("acrobot-v1").replace(max_episodes=25),
    "cartpole-v1": qjax.preset("cartpole-v1-tuned").replace(max_episodes=60),
}
key = jax.random.key(5)
keys = jax.random.split(key, 3)
batch = jax.jit(jax.vmap(qjax.train, in_axes=(0, None)))
over_configs = jax.jit(jax.vmap(qjax.train, in_axes=(None, 0)))
out = {}
for name, config in cases.items():
    single = jax.jit(qjax.train)
    other = config.replace(discount=0.98)
    stacked = over_configs(keys[0], qjax.stack_configs([config, other]))
    out[name] = {
        "single": [digest(jax.tree.map(lambda x: x[None], single(k, config)), 0)
                   for k in keys],
        "vmap": [digest(batch(keys, config), i) for i in range(3)],
        "vmap1": [digest(batch(keys[:1], config), 0)],
        "stacked": [digest(stacked, 0)],
        "study": [digest(qjax.study(key, config, 3), i) for i in range(3)],
    }
print(json.dumps({"fused": qjax.internal.study_schedule("cpu").block_seeds == 64,
                  "ways": out}))
"""


def _ways(fuse: str) -> dict:
    done = _python(_WAYS, QJAX_FUSE_LOOPS=fuse)
    assert done.returncode == 0, done.stderr[-3000:]
    return json.loads(done.stdout.strip().splitlines()[-1])


@pytest.mark.slow
def test_every_way_of_calling_the_loop_gives_the_same_bits_fused_or_not():
    fused, kernel_by_kernel = _ways("1"), _ways("0")
    assert fused["fused"] and not kernel_by_kernel["fused"]
    assert fused["ways"] == kernel_by_kernel["ways"]
    for name, ways in fused["ways"].items():
        seeds = ways["single"]
        assert len(set(seeds)) == 3, name  # the seeds differ from each other
        assert ways["vmap"] == seeds, name
        assert ways["study"] == seeds, name
        assert ways["vmap1"] == seeds[:1], name
        assert ways["stacked"] == seeds[:1], name

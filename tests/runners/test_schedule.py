"""Study schedules per backend, and the GPU's layout run here on the CPU.

No GPU is available to the test suite, so the GPU path is exercised as the
issue asks: the same study code with the GPU's schedule (65,536 seeds in one
block, longer device calls), which must give every seed the bits that the
CPU's schedule and ``train`` give.
"""

from __future__ import annotations

import jax
import numpy as np
import pytest

import qjax
from qjax.internal import StudySchedule, study_schedule
from qjax.runners import _study

# Short: every seed stops within 3 episodes, so 65,536 seeds stay cheap here.
TINY = qjax.Config(max_episodes=3)


def test_schedules_per_platform():
    assert study_schedule("cpu", fused=False).block_seeds == 128
    assert study_schedule("cpu", fused=True).block_seeds == 64
    for platform in ("gpu", "cuda", "rocm", "tpu"):
        plan = study_schedule(platform)
        assert plan.block_seeds >= 32768  # tens of thousands of seeds a batch
        assert plan.max_chunks >= study_schedule("cpu").max_chunks
    with pytest.raises(ValueError, match="platform='metal'; allowed: 'cpu'"):
        study_schedule("metal")


def test_study_picks_the_schedule_of_its_devices():
    study = qjax.Study(jax.random.key(0), TINY, 4)
    assert study.schedule == study_schedule(jax.devices()[0].platform)


def test_bad_schedule_and_devices_are_clear_errors():
    with pytest.raises(ValueError, match="schedule=.*StudySchedule"):
        qjax.Study(jax.random.key(0), TINY, 4, schedule=(64, 1, 2, 0.5))
    with pytest.raises(ValueError, match=r"devices=\[\] must name at least one"):
        qjax.Study(jax.random.key(0), TINY, 4, devices=[])


@pytest.mark.slow
def test_the_gpu_schedule_on_the_cpu_gives_every_seed_the_same_bits():
    num_seeds = _study.GPU.block_seeds + 3  # one full GPU block and a tail
    key = jax.random.key(8)
    gpu = qjax.Study(key, TINY, num_seeds, summary_only=True, schedule=_study.GPU)
    devices = len(jax.devices())
    assert gpu.block == min(_study.GPU.block_seeds, -(-num_seeds // devices))
    got = gpu.run()
    cpu = qjax.study(key, TINY, num_seeds, summary_only=True)
    for name in ("num_steps", "num_episodes", "solved_episode", "q_table"):
        np.testing.assert_array_equal(
            np.asarray(getattr(got, name)), np.asarray(getattr(cpu, name)), name
        )
    keys = jax.random.split(key, num_seeds)
    train = jax.jit(qjax.train)
    for i in (0, 1, num_seeds - 1):
        one = train(keys[i], TINY)
        assert int(one.num_steps) == int(got.num_steps[i])
        np.testing.assert_array_equal(np.asarray(one.q_table), got.q_table[i])


def test_a_custom_schedule_is_followed():
    plan = StudySchedule(
        block_seeds=3, min_chunks=1, max_chunks=2, target_call_seconds=0.01
    )
    study = qjax.Study(jax.random.key(1), TINY, 10, schedule=plan)
    assert study.block == min(3, -(-10 // len(jax.devices())))
    calls = 0
    while not study.done:
        study.advance()
        calls += 1
        assert study._chunks <= plan.max_chunks
    want = qjax.study(jax.random.key(1), TINY, 10)
    np.testing.assert_array_equal(study.result().num_steps, want.num_steps)
    assert calls >= 2

"""The size estimate against what a run really holds at its peak.

Each size runs in a fresh process (the library's ``qjax.Study``, or ``qjax
train`` through :func:`qjax.cli.main`); its peak resident memory
(``ru_maxrss`` of that child, from ``os.wait4``), less a small run's of the
same path, must lie between the estimate's half and the estimate
(:func:`qjax.training.training_sizes`, computed in the child for the layout
its study uses). The runs stop after their first episode (``streak_to_end=0``,
``solved_time=1``) but hold every episode's records, so that the memory is
large and the run short.
"""

from __future__ import annotations

import concurrent.futures
import json
import os
import subprocess
import sys
import textwrap

import pytest

QUICK = {"streak_to_end": 0, "solved_time": 1}

CHILD = textwrap.dedent(
    """
    import json, os, sys
    kind, fields, seeds, out = sys.argv[1:]
    fields, seeds = json.loads(fields), int(seeds)
    def peak():  # the process's own high-water mark of resident memory, bytes
        with open("/proc/self/status") as status:
            for line in status:
                if line.startswith("VmHWM:"):
                    return int(line.split()[1]) * 1024
        import resource
        return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
    import jax, qjax
    from qjax.training import training_sizes
    if kind == "lib":
        config = qjax.Config(**fields)
        study = qjax.Study(jax.random.key(0), config, seeds)
        sizes = training_sizes(
            config, seeds, padded=study.padded, num_devices=study.num_devices,
            block=study.block,
        )
        print(json.dumps({"estimate": sizes.total}), flush=True)
        jax.block_until_ready(study.run())
        print(json.dumps({"peak": peak()}), flush=True)
        os._exit(0)
    qjax.use_cpu_cores()  # as qjax.cli.main does, before JAX starts
    # The command imports matplotlib and loads its fonts when it draws, after
    # the study's memory is freed: done first, they are in both runs'
    # baselines, and the difference is what the run's size adds.
    import io
    qjax.plot_learning_curve([1, 2]).figure.savefig(io.BytesIO(), format="png")
    from qjax.cli import main
    from qjax.cli._train_plan import run_layout
    sizes = training_sizes(
        qjax.Config(**fields), seeds, checkpoint=True, outputs=True,
        pictures=True, **run_layout(seeds),
    )
    print(json.dumps({"estimate": sizes.total}), flush=True)
    # A checkpoint after the first call: the run goes through every phase
    # that the estimate counts (checkpoint, result, results.npz, pictures).
    argv = ["train", "--seeds", str(seeds), "--out", out, "--no-progress",
            "--checkpoint-every", "0"]
    for name, value in fields.items():
        argv += ["--" + name.replace("_", "-"), str(value)]
    status = main(argv)
    print(json.dumps({"peak": peak()}), flush=True)
    os._exit(status)
    """
)


def _peak(kind: str, fields: dict, seeds: int, out: str) -> tuple[int, int]:
    """(peak resident bytes, estimated bytes) of one run in a fresh process."""
    env = dict(os.environ, QJAX_CACHE_DIR="off")
    child = subprocess.Popen(
        [sys.executable, "-c", CHILD, kind, json.dumps(fields), str(seeds), out],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        env=env,
        text=True,
    )
    stdout, stderr = child.communicate()
    assert child.returncode == 0, stderr[-3000:]
    # The child reports its own peak (its first and last JSON lines): a
    # rusage read by the parent is at the mercy of whoever reaps the child.
    lines = [json.loads(x) for x in stdout.splitlines() if x.startswith("{")]
    estimate, peak = lines[0]["estimate"], lines[-1]["peak"]
    assert peak > 0, stdout[-2000:]
    return peak, estimate


SIZES = {
    # name: (path, Config fields, seeds)
    "episodes": ("lib", {"max_episodes": 4_000_000, **QUICK}, 1),
    "seeds": ("lib", {"max_episodes": 20_000, **QUICK}, 1000),
    "table": (
        "lib",
        {"env_id": "MountainCar-v0", "buckets": (60, 60), "max_episodes": 10, **QUICK},
        2048,
    ),
    "tiles": (
        "lib",
        {"tilings": 32, "buckets": (1, 1, 20, 20), "max_episodes": 10, **QUICK},
        256,
    ),
    "command": ("cli", {"max_episodes": 2_000_000, **QUICK}, 1),
}
BASELINES = {
    "lib": ("lib", {"max_episodes": 10, **QUICK}, 1),
    "cli": ("cli", {"max_episodes": 10, **QUICK}, 1),
}


@pytest.mark.slow
def test_the_estimate_holds_the_peak_within_a_factor_of_two(tmp_path):
    runs = {**{f"base {k}": v for k, v in BASELINES.items()}, **SIZES}
    with concurrent.futures.ThreadPoolExecutor(3) as pool:
        futures = {
            name: pool.submit(_peak, kind, fields, seeds, str(tmp_path / name))
            for name, (kind, fields, seeds) in runs.items()
        }
        peaks = {name: future.result() for name, future in futures.items()}
    report = []
    for name, (kind, _, _) in SIZES.items():
        peak, estimate = peaks[name]
        used = max(peak - peaks[f"base {kind}"][0], 1)
        report.append(
            f"{name}: {used / 1e6:.0f} MB over a small run, estimate"
            f" {estimate / 1e6:.0f} MB ({estimate / used:.2f}x)"
        )
    print("\n".join(report))
    for (name, (kind, _, _)), line in zip(SIZES.items(), report, strict=True):
        peak, estimate = peaks[name]
        used = peak - peaks[f"base {kind}"][0]
        assert used <= estimate <= 2 * used, line


def test_a_run_too_big_for_memory_is_one_line_before_it_allocates(tmp_path):
    # The probe's case: the estimate used to pass 100,000,000 episodes of one
    # seed at 4.4 GB; the run grew to 20.7 GB. On an 8 GB machine it is refused.
    env = dict(os.environ, QJAX_MEMORY_LIMIT="8e9", QJAX_CACHE_DIR="off")
    out = tmp_path / "big"
    child = subprocess.Popen(
        [sys.executable, "-m", "qjax", "train", "--max-episodes", "100000000",
         "--out", str(out)],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env, text=True,
    )  # fmt: skip
    stderr = child.stderr.read()
    child.stdout.read()
    _, status, usage = os.wait4(child.pid, 0)
    assert os.waitstatus_to_exitcode(status) == 2, stderr
    message = stderr.strip()
    assert "\n" not in message, message
    assert message.startswith("qjax train: error: --max-episodes 100000000 needs")
    assert "QJAX_MEMORY_LIMIT allows 8 GB" in message
    assert "use fewer --max-episodes or --seeds" in message
    assert not out.exists()
    # Nothing but the config's rate tables (800 MB) was allocated.
    assert usage.ru_maxrss * 1024 < 2e9


def test_the_pictures_are_drawn_after_the_writer_is_done():
    import qjax
    from qjax.analysis._plots import MAX_POINTS
    from qjax.training import _sizes, training_sizes

    assert _sizes.PICTURE_POINTS == MAX_POINTS
    config = qjax.Config(env_id="FrozenLake-v1", max_episodes=100_000)
    sizes = training_sizes(config, 8, outputs=True, pictures=True)
    plain = training_sizes(config, 8, outputs=True)
    assert plain.pictures == 0 and sizes.outputs == plain.outputs
    # Two phases, not one sum: the writer's buffers are freed before drawing.
    phases = sizes.phases
    assert phases["outputs"] == sizes.rates + sizes.result + sizes.outputs
    assert phases["pictures"] == sizes.rates + sizes.result + sizes.pictures
    # Per episode and seed, plus the curve's points, at most MAX_POINTS.
    longer = training_sizes(
        config.replace(max_episodes=200_000), 8, outputs=True, pictures=True
    )
    assert (
        longer.pictures - sizes.pictures
        == _sizes.PICTURE_BYTES_PER_EPISODE * 8 * 100_000
    )

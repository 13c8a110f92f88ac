"""The ``qjax`` command end to end: real subprocesses in temporary directories.

Each test runs ``python -m qjax ...`` (the console script's ``main``) and checks
what it wrote against independent computations in this process: the summary
against ``qjax.analysis._stats.summarize`` of the saved arrays, the GIF's frame count
against ``qjax.rollout``, the evaluation against ``qjax.evaluate``, a resumed
run against an uninterrupted one. Further error cases call ``main()`` in this
process, which saves the subprocess start-ups (about two seconds each).
"""

from __future__ import annotations

import fcntl
import importlib.util
import json
import os
import pathlib
import re
import shutil
import signal
import subprocess
import sys
import time

import jax
import numpy as np
import pytest
from PIL import Image

import qjax
from qjax.analysis._stats import summarize
from qjax.cli import _flags, _train_flags
from qjax.cli._main import main, parse
from qjax.rundir import _rundir

QJAX = [sys.executable, "-m", "qjax"]
# A guard against a hang, not a speed check: a machine loaded by other jobs
# can take many times the usual time, and must not fail the test for it.
TIMEOUT = 1800
SMALL = ["--max-episodes", "150", "--seeds", "3"]
SMALL_CONFIG = qjax.Config(max_episodes=150)
# Long enough (about a second of device time) to interrupt it reliably; Double
# Q-learning, so that results.npz holds q_tables.
RESUMABLE = [
    "--max-episodes", "1500", "--streak-to-end", "None", "--seeds", "2",
    "--algorithm", "double_q_learning",
]  # fmt: skip
RUN_FILES = {
    "config.json",
    "run.json",
    "results.npz",
    "summary.json",
    "learning_curve.png",
    "policy.gif",
    "policy.png",
}
HAS_FFMPEG = (
    importlib.util.find_spec("imageio") is not None
    and importlib.util.find_spec("imageio_ffmpeg") is not None
)


@pytest.fixture(scope="session")
def env() -> dict[str, str]:
    """The subprocesses' environment: they import the qjax this process tests
    (not another checkout's), and keep qjax's default compile cache, which
    this process and the rest of the suite share (a program compiled by one
    of them is loaded by the others)."""
    out = dict(os.environ)
    root = str(pathlib.Path(qjax.__file__).resolve().parents[1])
    out["PYTHONPATH"] = os.pathsep.join(
        [root, *filter(None, [os.environ.get("PYTHONPATH")])]
    )
    out["PYTHONUNBUFFERED"] = "1"
    return out


def run(args, cwd, env, **kwargs) -> subprocess.CompletedProcess:
    return subprocess.run(
        [*QJAX, *map(str, args)],
        cwd=cwd,
        env=env,
        capture_output=True,
        text=True,
        timeout=TIMEOUT,
        **kwargs,
    )


def start(args, cwd, env) -> subprocess.Popen:
    return subprocess.Popen(
        [*QJAX, *map(str, args)],
        cwd=cwd,
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


def finish(process: subprocess.Popen) -> subprocess.CompletedProcess:
    stdout, stderr = process.communicate(timeout=TIMEOUT)
    return subprocess.CompletedProcess(process.args, process.returncode, stdout, stderr)


def load_result(run_dir: pathlib.Path) -> tuple[qjax.TrainResult, dict]:
    with np.load(run_dir / "results.npz", allow_pickle=False) as data:
        arrays = {name: data[name] for name in data.files}
    result = qjax.TrainResult(**{f: arrays.get(f) for f in qjax.TrainResult._fields})
    return result, arrays


def assert_one_line_error(completed, status: int, *needles: str) -> None:
    assert completed.returncode == status, completed.stderr
    message = completed.stderr.strip()
    assert "\n" not in message, message
    assert "Traceback" not in message
    assert message.startswith("qjax"), message
    assert "error:" in message
    for needle in needles:
        assert needle in message, message


@pytest.fixture
def in_process(capsys, monkeypatch, tmp_path):
    """Runs ``main(args)`` in ``tmp_path``; returns a ``CompletedProcess``.

    JAX's backend is started first, so that ``main``'s ``use_cpu_cores()`` cannot
    change the device count of this test process.
    """
    jax.devices()
    monkeypatch.chdir(tmp_path)

    def call(args):
        status = main([str(a) for a in args])
        captured = capsys.readouterr()
        return subprocess.CompletedProcess(args, status, captured.out, captured.err)

    return call


@pytest.fixture(scope="module")
def trained(tmp_path_factory, env):
    """One small training run (with --verbose), shared by the tests below.

    It trains with --force into an old qjax run directory (its run.json)
    holding a stale run file and a file of the user's: the first is replaced,
    the second kept.
    """
    cwd = tmp_path_factory.mktemp("train")
    (cwd / "run").mkdir()
    (cwd / "run" / "notes.txt").write_text("mine")
    (cwd / "run" / "checkpoint.npz").write_bytes(b"stale")
    old_run = {"format": "qjax-run", "format_version": 1, "num_seeds": 9, "seed": 5}
    (cwd / "run" / "run.json").write_text(json.dumps(old_run))
    args = ["train", *SMALL, "--out", "run", "--verbose", "--force"]
    completed = run(args, cwd, env)
    assert completed.returncode == 0, completed.stderr
    return cwd / "run", completed


# --- qjax train ----------------------------------------------------------------------


def test_train_writes_the_run_directory(trained):
    run_dir, completed = trained
    # The checkpoint is gone once the results are written; --force kept notes.txt.
    assert {p.name for p in run_dir.iterdir()} == RUN_FILES | {"notes.txt"}
    assert (run_dir / "notes.txt").read_text() == "mine"
    assert not any(p.name.endswith(".tmp") for p in run_dir.iterdir())

    result, arrays = load_result(run_dir)
    assert "q_tables" not in arrays  # one table: Q-learning
    assert result.episode_length.shape == (3, 150)
    assert result.q_table.shape == (3, 1, 1, 6, 3, 2)
    np.testing.assert_array_equal(arrays["seed_index"], np.arange(3))
    assert int(arrays["seed"]) == 0
    keys = jax.random.split(jax.random.key(0), 3)
    np.testing.assert_array_equal(arrays["key_data"], jax.random.key_data(keys))
    np.testing.assert_array_equal(
        result.num_steps, result.episode_length.sum(axis=1, dtype=np.int64)
    )

    # The progress bar ran on stderr; the summary went to stdout.
    assert "transitions/s" in completed.stderr
    assert "seeds stopped" in completed.stderr
    assert re.search(r"\b\d of 3 seeds solved \(\d+%\)", completed.stdout)
    assert "episodes before solve: median" in completed.stdout
    assert "95% bootstrap CI" in completed.stdout
    assert "wall time" in completed.stdout


def test_config_json_round_trips(trained):
    run_dir, _ = trained
    data = json.loads((run_dir / "config.json").read_text())
    # Every Config field, and the algorithm's hyperparameters (none here).
    assert data.pop("algorithm_hyperparameters") == {}
    config = qjax.Config(**data)
    assert config == SMALL_CONFIG
    run_info = json.loads((run_dir / "run.json").read_text())
    assert (run_info["num_seeds"], run_info["seed"]) == (3, 0)


def test_summary_matches_the_saved_results(trained):
    run_dir, _ = trained
    summary = json.loads((run_dir / "summary.json").read_text())
    result, _ = load_result(run_dir)
    expected = summarize(result, max_episodes=150)
    assert {k: summary[k] for k in expected} == expected
    # The progress bar costs well under 5% of the training loop.
    timing = summary["timing"]
    assert timing["progress_bar_s"] < 0.05 * timing["loop_s"]


def test_verbose_prints_seed_zeros_episodes(trained):
    run_dir, completed = trained
    result, _ = load_result(run_dir)
    rows = [
        line.split()
        for line in completed.stdout.splitlines()
        if line.strip() and line.split()[0].isdigit() and len(line.split()) == 5
    ]
    count = int(result.num_episodes[0])
    assert len(rows) == count
    for e, (episode, steps, explore, learn, streak) in enumerate(rows):
        assert int(episode) == e
        assert int(steps) == result.episode_length[0, e]
        assert float(explore) == pytest.approx(result.explore_rate[0, e], abs=1e-4)
        assert float(learn) == pytest.approx(result.learning_rate[0, e], abs=1e-4)
        assert int(streak) == result.streak[0, e]
    best = [line for line in completed.stdout.splitlines() if "best Q value" in line]
    assert float(best[0].split()[-1]) == pytest.approx(result.q_table[0].max())


def test_seed_i_trains_on_the_ith_split_key(trained):
    run_dir, _ = trained
    result, _ = load_result(run_dir)
    key = jax.random.split(jax.random.key(0), 3)[2]
    expected = jax.jit(qjax.train)(key, SMALL_CONFIG)
    np.testing.assert_array_equal(result.episode_length[2], expected.episode_length)
    np.testing.assert_allclose(
        result.q_table[2], expected.q_table, rtol=1e-4, atol=1e-4
    )


def test_images_decode(trained):
    run_dir, _ = trained
    with Image.open(run_dir / "learning_curve.png") as png:
        assert png.format == "PNG"
        png.load()
    result, _ = load_result(run_dir)
    trajectory = qjax.rollout(jax.random.key(0), result.q_table[0], SMALL_CONFIG)
    with Image.open(run_dir / "policy.gif") as gif:
        assert gif.format == "GIF"
        # One frame per observation row: the episode's length + 1.
        assert gif.n_frames == int(trajectory.length) + 1


def test_cartpole_policy_png_is_the_q_table_heat_map(trained):
    run_dir, _ = trained
    result, _ = load_result(run_dir)
    # The picture of seed 0's table, as qjax.plot_q_table draws it.
    figure = qjax.plot_q_table(result.q_table[0], SMALL_CONFIG)
    width, height = (figure.get_size_inches() * figure.dpi).round().astype(int)
    with Image.open(run_dir / "policy.png") as png:
        assert png.format == "PNG"
        assert png.size == (width, height)
        png.load()


def test_frozen_lake_run_writes_the_policy_map(in_process, tmp_path):
    args = ["train", "--env-id", "FrozenLake-v1", "--max-episodes", "30"]
    completed = in_process([*args, "--seeds", "2", "--out", "lake", "--no-progress"])
    assert completed.returncode == 0, completed.stderr
    run_dir = tmp_path / "lake"
    assert {p.name for p in run_dir.iterdir()} == RUN_FILES
    result, _ = load_result(run_dir)
    assert result.q_table.shape == (2, 16, 4)
    ax = qjax.plot_policy_map("FrozenLake-v1", q_table=result.q_table[0])
    width, height = (ax.figure.get_size_inches() * ax.figure.dpi).round().astype(int)
    with Image.open(run_dir / "policy.png") as png:
        assert png.format == "PNG"
        assert png.size == (width, height)
        png.load()
    # --force clears the run files, policy.png included, and missing ones are fine.
    (run_dir / "notes.txt").write_text("mine")
    _rundir.remove_run_files(run_dir)
    assert [p.name for p in run_dir.iterdir()] == ["notes.txt"]
    _rundir.remove_run_files(run_dir)


def test_an_exact_median_of_zero_is_printed_as_zero(in_process, tmp_path):
    """A greedy policy worth exactly 0 (DeepSea's, early: "right" costs and
    nothing has reached the treasure) prints as 0; null in summary.json, a
    policy that never ends, is the one that prints as -inf."""
    args = ["train", "--env-id", "DeepSea-bsuite", "--max-episodes", "20"]
    completed = in_process([*args, "--seeds", "2", "--out", "sea", "--no-progress"])
    assert completed.returncode == 0, completed.stderr
    exact = json.loads((tmp_path / "sea" / "summary.json").read_text())["exact"]
    assert exact["median_greedy_value"] == 0.0
    assert "median 0.0000, that is 0.000 of the optimum 0.9900" in completed.stdout


# --- qjax evaluate -------------------------------------------------------------------


def _table(stdout: str) -> dict[str, list[float]]:
    rows = {}
    for line in stdout.splitlines():
        parts = line.split()
        if len(parts) == 5 and (parts[0].isdigit() or parts[0] == "all"):
            rows[parts[0]] = [float(p) for p in parts[1:]]
    return rows


def test_evaluate_matches_qjax_evaluate(trained, env):
    run_dir, _ = trained
    completed = run(["evaluate", run_dir, "--episodes", "20", "--seed", "3"], None, env)
    assert completed.returncode == 0, completed.stderr
    rows = _table(completed.stdout)
    assert set(rows) == {"0", "1", "2", "all"}
    result, _ = load_result(run_dir)
    evaluate = jax.jit(
        qjax.evaluate, static_argnums=(3,), static_argnames=("return_lengths",)
    )
    for i in range(3):
        returns, lengths = evaluate(
            jax.random.key(3), result.q_table[i], SMALL_CONFIG, 20, return_lengths=True
        )
        returns, lengths = np.asarray(returns), np.asarray(lengths)
        mean_length, min_length, mean_return, min_return = rows[str(i)]
        assert mean_return == pytest.approx(returns.mean(), abs=0.005)
        assert min_return == pytest.approx(returns.min())
        assert mean_length == pytest.approx(lengths.mean(), abs=0.005)
        assert min_length == lengths.min()
        # CartPole pays 1 per step: lengths equal returns.
        assert (mean_length, min_length) == (mean_return, min_return)


def test_evaluate_one_seed_and_a_bad_index(trained, in_process):
    run_dir, _ = trained
    one = in_process(["evaluate", run_dir, "--episodes", "5", "--seed-index", "1"])
    assert one.returncode == 0, one.stderr
    assert set(_table(one.stdout)) == {"1"}
    bad = in_process(["evaluate", run_dir, "--seed-index", "3"])
    assert_one_line_error(bad, 2, "--seed-index", "0..2")


def test_evaluate_on_fixed_start_seeds(trained, in_process):
    """--start-seeds runs qjax.evaluate(seeds=...): the same episodes for every
    trained seed, episode j from jax.random.key(S_j)."""
    run_dir, _ = trained
    done = in_process(
        ["evaluate", run_dir, "--start-seeds", "3:6,40", "--seed-index", "2"]
    )
    assert done.returncode == 0, done.stderr
    assert "4 episodes each" in done.stdout
    result, _ = load_result(run_dir)
    returns = qjax.evaluate(None, result.q_table[2], SMALL_CONFIG, seeds=[3, 4, 5, 40])
    assert _table(done.stdout)["2"][2] == pytest.approx(
        float(returns.mean()), abs=0.005
    )
    for flags, message in [
        (["--start-seeds", "0:5", "--episodes", "5"], "drop --episodes"),
        (["--start-seeds", "0:5", "--seed", "1"], "drop --seed"),
        (["--start-seeds", "5:5"], "'5:5' is not a comma-separated list"),
        (["--start-seeds", "1,x"], "'x' is not"),
        (["--start-seeds", "-1"], "'-1' is not"),
    ]:
        assert_one_line_error(in_process(["evaluate", run_dir, *flags]), 2, message)


# --- qjax render ---------------------------------------------------------------------


def test_render_random_policy(tmp_path, env, in_process):
    completed = run(["render", "--out", "random.gif"], tmp_path, env)
    assert completed.returncode == 0, completed.stderr
    with Image.open(tmp_path / "random.gif") as gif:
        # At most the article's 100 steps; it stops when the pole falls.
        assert 2 <= gif.n_frames <= 101
        assert f"{gif.n_frames} frames" in completed.stdout
    # The random policy is qjax.rollout's (q_table None, epsilon 1).
    config = qjax.Config(env_id="CartPole-v0", max_time_steps=100)
    trajectory = qjax.rollout(jax.random.key(0), None, config, epsilon=1.0)
    with Image.open(tmp_path / "random.gif") as gif:
        assert gif.n_frames == int(trajectory.length) + 1
    if bool(trajectory.terminated):
        assert qjax.envs.env_adapter("CartPole-v0").terminated in completed.stdout
    short = in_process(["render", "--out", "short.gif", "--steps", "5"])
    assert short.returncode == 0, short.stderr
    with Image.open("short.gif") as gif:
        assert gif.n_frames == 6  # no random episode ends within 5 steps
    assert "stopped at --steps 5" in short.stdout


@pytest.mark.skipif(not HAS_FFMPEG, reason="needs imageio-ffmpeg")
# imageio reads the MP4 through an ffmpeg subprocess (fork + exec at once).
@pytest.mark.filterwarnings("ignore:os.fork\\(\\) was called:RuntimeWarning")
def test_render_run_directory_mp4(trained, tmp_path, env):
    import imageio.v3 as iio

    run_dir, _ = trained
    completed = run(["render", run_dir, "--out", tmp_path / "policy.mp4"], None, env)
    assert completed.returncode == 0, completed.stderr
    frames = iio.imread(tmp_path / "policy.mp4")
    with Image.open(run_dir / "policy.gif") as gif:
        assert len(frames) == gif.n_frames  # the same episode as policy.gif
    assert frames.shape[1:] == (300, 400, 3)


# --- resuming ------------------------------------------------------------------------


def test_interrupted_run_resumes_to_the_uninterrupted_result(tmp_path, env, in_process):
    # The reference first: the interrupted run then finds its compiled program
    # in the compilation cache.
    reference = run(["train", *RESUMABLE, "--out", tmp_path / "reference"], None, env)
    assert reference.returncode == 0, reference.stderr

    run_dir = tmp_path / "run"
    args = ["train", *RESUMABLE, "--out", run_dir, "--checkpoint-every", "0"]
    interrupted = start(args, None, env)
    checkpoint = run_dir / "checkpoint.npz"
    deadline = time.monotonic() + TIMEOUT
    while not checkpoint.exists() and interrupted.poll() is None:
        assert time.monotonic() < deadline
        time.sleep(0.01)
    interrupted.send_signal(signal.SIGINT)
    stopped = finish(interrupted)
    assert stopped.returncode == 130, stopped.stderr
    assert "Traceback" not in stopped.stderr
    assert f"qjax train --resume {run_dir}" in stopped.stderr
    assert {p.name for p in run_dir.iterdir()} == {
        "config.json",
        "run.json",
        "checkpoint.npz",
    }

    # A resume keeps its config, and --out will not mix runs; a refusal
    # touches nothing.
    before = checkpoint.read_bytes()
    refused = in_process(["train", "--resume", run_dir, "--discount", "0.5"])
    assert_one_line_error(refused, 2, "--discount", "0.99")
    other = in_process(["train", *RESUMABLE, "--out", run_dir, "--seed", "1"])
    assert_one_line_error(other, 1, "--seed", "--force")
    assert checkpoint.read_bytes() == before

    resumed = run(["train", "--resume", run_dir], None, env)
    assert resumed.returncode == 0, resumed.stderr
    assert not checkpoint.exists()

    got, got_arrays = load_result(run_dir)
    want, want_arrays = load_result(tmp_path / "reference")
    assert int(got.num_episodes.min()) == 1500  # it ran past the interruption
    for name in ("episode_length", "streak", "num_episodes", "num_steps"):
        np.testing.assert_array_equal(getattr(got, name), getattr(want, name))
    np.testing.assert_array_equal(got.solved_episode, want.solved_episode)
    assert got.q_tables.shape == (2, 2, 1, 1, 6, 3, 2)  # Double Q's two tables
    for name in (
        "q_table",
        "q_tables",
        "episode_return",
        "explore_rate",
        "learning_rate",
    ):
        np.testing.assert_allclose(
            getattr(got, name), getattr(want, name), rtol=0, atol=1e-4
        )
    np.testing.assert_array_equal(got_arrays["key_data"], want_arrays["key_data"])
    summary = json.loads((run_dir / "summary.json").read_text())
    assert summary["total_steps"] == int(want.num_steps.sum())


# --- bad input -----------------------------------------------------------------------

# The cases, each run as a real subprocess.
BAD_INPUT = {
    "unknown flag": (["train", "--bogus", "1"], "--bogus", "Unrecognized"),
    "discount": (["train", "--discount", "2"], "--discount", "[0, 1]"),
    "buckets": (["train", "--buckets", "0", "1", "6", "3"], "--buckets", ">= 1"),
    "env id": (["train", "--env-id", "Foo"], "--env-id", "CartPole-v0"),
    "seeds": (["train", "--seeds", "0"], "--seeds", ">= 1"),
}
# More cases, through main() in this process.
MORE_BAD_INPUT = {
    "misspelt flag": (["train", "--discont", "1"], "--discont", "--discount"),
    "buckets length": (["train", "--buckets", "1", "6"], "--buckets", "4"),
    "not a number": (["train", "--discount", "x"], "--discount", "FLOAT"),
    "not an int": (["train", "--streak-to-end", "x"], "--streak-to-end", "None"),
    "rates": (
        ["train", "--min-explore-rate", "0.5", "--max-explore-rate", "0.1"],
        "--min-explore-rate",
        "--max-explore-rate",
    ),
    "bounds": (["train", "--obs-low", "1", "2"], "--obs-low", "4"),
    "seed": (["train", "--seed", "-1"], "--seed", "[0, "),
    "checkpoint": (["train", "--checkpoint-every", "-1"], "--checkpoint-every", ">="),
    "force and resume": (["train", "--resume", "x", "--force"], "--force"),
    "render suffix": (["render", "--out", "a.png"], "--out", ".gif"),
    "render steps": (["render", "--out", "a.gif", "--steps", "0"], "--steps", ">= 1"),
    "render env": (["render", "--out", "a.gif", "--env-id", "Foo"], "--env-id"),
    "render no out": (["render"], "--out"),
    "evaluate episodes": (["evaluate", "run", "--episodes", "0"], "--episodes"),
    "evaluate episodes beyond int32": (
        ["evaluate", "run", "--episodes", str(2**31)],
        "--episodes 2147483648",
        "2,147,483,647",
        "int32",
    ),
    "evaluate episodes 2**32": (
        ["evaluate", "run", "--episodes", str(2**32)],
        "--episodes 4294967296",
    ),
    "evaluate episodes float": (["evaluate", "run", "--episodes", "1e20"], "INT"),
    "no run dir": (["evaluate"], "RUN_DIR"),
    "no command": ([], "train"),
    "unknown command": (["trian"], "train"),
    "algorithm": (["train", "--algorithm", "dqn"], "--algorithm", "sarsa"),
    "tie break": (["train", "--tie-break", "last"], "--tie-break", "random"),
    "preset": (["train", "--preset", "fast"], "--preset", "cartpole-v1-tuned"),
    "preset env": (["train", "--preset", "article", "--env-id", "x"], "--env-id"),
    "bootstrap": (["train", "--bootstrap", "x"], "--bootstrap", "textbook"),
    "no value": (["train", "--discount"], "--discount", "FLOAT"),
    "switch value": (["train", "--force=1"], "--force"),
    "n steps": (["train", "--n-steps", "3"], "--n-steps", "n_step_sarsa", "q_learning"),
    "trace decay": (["train", "--trace-decay", "0.5"], "--trace-decay", "sarsa_lambda"),
    "bonus": (
        ["train", "--algorithm", "dyna_q", "--exploration-bonus", "0.1"],
        "--exploration-bonus",
        "dyna_q_plus",
    ),
    "bad n": (
        ["train", "--algorithm", "n_step_sarsa", "--n-steps", "0"],
        "--n-steps 0",
    ),
    "planning": (
        ["train", "--algorithm", "dyna_q", "--planning-steps", "-1"],
        "--planning-steps -1",
    ),
    "traces": (["train", "--algorithm", "sarsa_lambda", "--traces", "x"], "--traces"),
    "n steps beyond int32": (
        ["train", "--algorithm", "n_step_sarsa", "--n-steps", str(2**31)],
        "--n-steps 2147483648",
        "at most 2,147,483,647",
    ),
    "lambda": (
        ["train", "--algorithm", "sarsa_lambda", "--trace-decay", "2"],
        "--trace-decay",
        "[0, 1]",
    ),
}


@pytest.fixture(scope="module")
def bad_input_runs(tmp_path_factory, env):
    """Runs the bad command lines at once, each in its own empty directory."""
    runs = {}
    for name, (args, *_) in BAD_INPUT.items():
        cwd = tmp_path_factory.mktemp("bad")
        runs[name] = (cwd, start([*args, "--out", cwd / "out"], cwd, env))
    return {name: (cwd, finish(p)) for name, (cwd, p) in runs.items()}


@pytest.mark.parametrize("name", list(BAD_INPUT))
def test_bad_input_exits_2_and_writes_nothing(bad_input_runs, name):
    cwd, completed = bad_input_runs[name]
    _, *needles = BAD_INPUT[name]
    assert_one_line_error(completed, 2, *needles)
    assert list(cwd.iterdir()) == []
    assert completed.stdout == ""


@pytest.mark.parametrize("name", list(MORE_BAD_INPUT))
def test_more_bad_input_exits_2_and_writes_nothing(in_process, tmp_path, name):
    args, *needles = MORE_BAD_INPUT[name]
    completed = in_process(args)
    assert_one_line_error(completed, 2, *needles)
    assert list(tmp_path.iterdir()) == []
    assert completed.stdout == ""


def test_help_lists_every_config_field(env, in_process):
    completed = in_process(["train", "--help"])
    assert completed.returncode == 0, completed.stderr
    for field in _flags.CONFIG_FLAG_NAMES:
        assert _flags.flag(field) in completed.stdout
    assert "--discount FLOAT" in completed.stdout
    assert "1 1 6 3" in completed.stdout  # the default buckets
    assert "--explore-schedule" not in completed.stdout  # Python-only fields
    script = pathlib.Path(sys.executable).parent / "qjax"
    if script.exists():  # the installed console script
        completed = subprocess.run(
            [script, "--help"], env=env, capture_output=True, text=True, timeout=TIMEOUT
        )
        assert completed.returncode == 0
        assert "train" in completed.stdout and "render" in completed.stdout


# --- unusable run directories --------------------------------------------------------


def _corrupt_cases(run_dir: pathlib.Path, root: pathlib.Path):
    """(name, directory, command, expected text) for each way a run can be broken."""

    def copy(name: str) -> pathlib.Path:
        target = root / name
        shutil.copytree(run_dir, target)
        return target

    truncated = copy("truncated")
    data = (truncated / "results.npz").read_bytes()
    (truncated / "results.npz").write_bytes(data[: len(data) // 2])
    yield "truncated results", ["evaluate", truncated], "results.npz"

    garbage = copy("garbage")
    (garbage / "results.npz").write_bytes(b"not an npz file")
    yield "garbage results", ["render", garbage, "--out", root / "x.gif"], "results.npz"

    flipped = copy("flipped")
    data = bytearray((flipped / "results.npz").read_bytes())
    middle = len(data) // 3
    data[middle : middle + 64] = bytes(64)
    (flipped / "results.npz").write_bytes(bytes(data))
    yield "damaged results", ["evaluate", flipped], "results.npz"

    mismatched = copy("mismatched")
    config = json.loads((mismatched / "config.json").read_text())
    config["buckets"] = [1, 1, 3, 3]
    (mismatched / "config.json").write_text(json.dumps(config))
    yield "mismatched config", ["evaluate", mismatched], "another config"

    bad_json = copy("bad-json")
    (bad_json / "config.json").write_text('{"env_id": ')
    yield "bad config.json", ["evaluate", bad_json], "config.json"

    yield "missing run", ["evaluate", root / "nowhere"], "does not exist"

    not_a_run = root / "not-a-run"
    not_a_run.mkdir()
    (not_a_run / "notes.txt").write_text("keep me")
    yield "not a run", ["train", *SMALL, "--out", not_a_run], "--force"

    # An unfinished run with a broken checkpoint.
    for name, damage in (("truncated", "half"), ("foreign", "foreign")):
        broken = copy(f"{name}-checkpoint")
        (broken / "results.npz").unlink()
        checkpoint = broken / "checkpoint.npz"
        if damage == "half":
            checkpoint.write_bytes(b"PK\x03\x04" + bytes(100))
        else:  # a checkpoint of another config
            np.savez(checkpoint, **{"__qjax_config__": np.asarray("{}")})
        yield f"{name} checkpoint", ["train", "--resume", broken], "checkpoint.npz"


def test_unusable_run_directories_fail_cleanly(trained, tmp_path, env, in_process):
    run_dir, _ = trained
    cases = list(_corrupt_cases(run_dir, tmp_path))
    before = {p: p.read_bytes() for p in tmp_path.rglob("*") if p.is_file()}
    # The two cases as real subprocesses, the others through main().
    real = {"truncated results", "truncated checkpoint"}
    processes = {name: start(cmd, None, env) for name, cmd, _ in cases if name in real}
    for name, command, text in cases:
        if name in real:
            completed = finish(processes[name])
        else:
            completed = in_process(command)
        assert completed.returncode == 1, (name, completed.stderr)
        assert_one_line_error(completed, 1, text)
    after = {p: p.read_bytes() for p in tmp_path.rglob("*") if p.is_file()}
    assert after == before  # nothing was written or removed


def test_importing_the_command_stays_light():
    """The pictures' modules import matplotlib only when they draw."""
    code = (
        "import sys, qjax.cli._main;"
        " print([m for m in ('matplotlib', 'scipy.stats') if m in sys.modules])"
    )
    out = subprocess.run(
        [sys.executable, "-c", code],
        capture_output=True,
        text=True,
        timeout=TIMEOUT,
        check=True,
    )
    assert out.stdout.strip() == "[]"


# --- flags from the Config and the task's defaults -----------------------------------


def test_help_shows_the_tasks_defaults(in_process):
    mountain_car = qjax.Config(env_id="MountainCar-v0")
    completed = in_process(["train", "--env-id", "MountainCar-v0", "--help"])
    assert completed.returncode == 0, completed.stderr
    text = " ".join(completed.stdout.split())
    assert f"(default: {mountain_car.max_episodes})" in text
    assert "(default: " + " ".join(map(str, mountain_car.buckets)) + ")" in text
    names = ",".join(qjax.algorithms.ALGORITHMS)  # every built-in, wrapped or not
    assert "--algorithm{" + names + "}" in "".join(completed.stdout.split())
    assert "--tie-break {first,random}" in text
    assert "--preset" in text


def test_flags_left_out_keep_the_tasks_or_presets_defaults(in_process):
    def config(*args):
        _, parsed, _ = parse(["train", *args])
        return _train_flags.config_from_flags(parsed)

    assert config() == qjax.Config()
    assert config("--env-id", "MountainCar-v0") == qjax.Config(env_id="MountainCar-v0")
    assert config("--algorithm", "sarsa", "--tie-break", "random") == qjax.Config(
        algorithm="sarsa", tie_break="random"
    )
    tuned = qjax.preset("cartpole-v1-tuned")
    assert config("--preset", "cartpole-v1-tuned") == tuned
    # Flags override the preset's values, before or after --preset.
    assert config("--discount", "0.9", "--preset", "cartpole-v1-tuned") == (
        tuned.replace(discount=0.9)
    )
    assert config("--preset", "mountaincar-v0", "--max-episodes", "7") == (
        qjax.preset("mountaincar-v0").replace(max_episodes=7)
    )


def test_time_limit_flag_overrides_or_lifts_the_tasks_limit(in_process):
    def config(*args):
        _, parsed, given = parse(["train", "--env-id", "MountainCar-v0", *args])
        return _train_flags.config_from_flags(parsed, given)

    assert config().time_limit == 200 and config().env.time_limit == 200
    short = config("--time-limit", "50")
    assert short == qjax.Config(env_id="MountainCar-v0", time_limit=50)
    assert (short.time_limit, short.max_time_steps, short.horizon) == (50, None, 50)
    lifted = config("--time-limit", "None", "--max-time-steps", "1000")
    assert lifted.env.time_limit is None and lifted.horizon == 1000
    # Lifted with no bound of the loop's own, an episode could run forever.
    refused = in_process(
        ["train", "--env-id", "MountainCar-v0", "--time-limit", "None"]
    )
    assert_one_line_error(refused, 2, "--max-time-steps None", "time-limit None")
    # config.json records the limit; a run file from before it takes the task's.
    data = _rundir.config_to_json(short)
    assert data["time_limit"] == 50
    assert _rundir.config_from_json(data, "config.json") == short
    del data["time_limit"]
    assert _rundir.config_from_json(data, "old").time_limit == 200


def test_task_run_with_another_algorithm(in_process, tmp_path):
    """MountainCar keeps its defaults for the flags left out; Sarsa, random ties."""
    args = ["train", "--env-id", "MountainCar-v0", "--max-episodes", "20"]
    args += ["--algorithm", "sarsa", "--tie-break", "random", "--seeds", "2"]
    completed = in_process([*args, "--out", "mc", "--no-progress"])
    assert completed.returncode == 0, completed.stderr
    want = qjax.Config(
        env_id="MountainCar-v0", max_episodes=20, algorithm="sarsa", tie_break="random"
    )
    data = json.loads((tmp_path / "mc" / "config.json").read_text())
    assert _rundir.config_from_json(data, "config.json") == want
    assert data["algorithm"] == "sarsa" and data["tie_break"] == "random"
    result, arrays = load_result(tmp_path / "mc")
    assert "q_tables" not in arrays
    key = jax.random.split(jax.random.key(0), 2)[1]
    expected = jax.jit(qjax.train)(key, want)
    np.testing.assert_array_equal(result.episode_length[1], expected.episode_length)
    assert (tmp_path / "mc" / "learning_curve.png").exists()
    # Given again with --resume, a flag must agree; left out, it is not looked at.
    rerun = in_process(["train", "--resume", "mc", "--algorithm", "q_learning"])
    assert_one_line_error(rerun, 2, "--algorithm", "sarsa")
    again = in_process(["train", "--resume", "mc", "--algorithm", "sarsa"])
    assert again.returncode == 0, again.stderr


def test_an_algorithm_with_static_flags_and_its_hyperparameter(in_process, tmp_path):
    """--traces is part of the algorithm's functions, --trace-decay its
    hyperparameter (a leaf); the run file records both, and a resumed run
    must keep them."""
    args = ["train", "--env-id", "FrozenLake-v1", "--max-episodes", "3"]
    args += ["--algorithm", "sarsa_lambda", "--traces", "replacing"]
    args += ["--trace-decay", "0.8", "--no-pictures", "--no-progress"]
    completed = in_process([*args, "--out", "lake"])
    assert completed.returncode == 0, completed.stderr
    data = json.loads((tmp_path / "lake" / "config.json").read_text())
    assert data["algorithm"] == "sarsa_lambda(traces=replacing)"
    assert data["algorithm_hyperparameters"] == {"trace_decay": pytest.approx(0.8)}
    want = qjax.Config(
        env_id="FrozenLake-v1", max_episodes=3,
        algorithm=qjax.algorithms.sarsa_lambda(0.8, traces="replacing"),
    )  # fmt: skip
    assert _rundir.config_from_json(data, "config.json") == want
    # What the run learned comes out whole: Sarsa(lambda)'s values and traces.
    config, info = _rundir.read_run(tmp_path / "lake")
    result, _ = _rundir.read_results(tmp_path / "lake", config, info)
    state = result.algorithm_state
    assert type(state).__name__ == "TraceState"
    assert state.e.shape == (1, config.num_states, config.num_actions)
    np.testing.assert_array_equal(state.q.reshape(result.q_table.shape), result.q_table)
    with np.load(tmp_path / "lake" / "results.npz") as saved:
        assert {"algorithm_state.q", "algorithm_state.e"} <= set(saved.files)
    rerun = in_process(["train", "--resume", "lake", "--traces", "accumulating"])
    assert_one_line_error(rerun, 2, "--algorithm", "sarsa_lambda(traces=replacing)")
    rerun = in_process(["train", "--resume", "lake", "--trace-decay", "0.5"])
    assert_one_line_error(rerun, 2, "--trace-decay 0.5", "--trace-decay 0.8")
    # The same value again resumes (here: rewrites the finished run's outputs).
    rerun = in_process(["train", "--resume", "lake", "--trace-decay", "0.8"])
    assert rerun.returncode == 0, rerun.stderr
    # A run file of qjax 0.2 kept lambda among the Config fields.
    old = {k: v for k, v in data.items() if k != "algorithm_hyperparameters"}
    assert _rundir.config_from_json(old | {"trace_decay": 0.8}, "old") == want


def test_a_task_without_drawing_skips_policy_gif(in_process, tmp_path):
    import gymnax

    blind = "test/BlindLake-v0"  # registered without a drawing
    adapter = qjax.register_env(
        blind, lambda: gymnax.make("FrozenLake-misc"), score="success"
    )
    assert adapter.drawing is None
    try:
        args = ["train", "--env-id", blind, "--max-episodes", "30", "--out", "lake"]
        completed = in_process([*args, "--no-progress"])
        assert completed.returncode == 0, completed.stderr
        assert "policy.gif skipped" in completed.stdout
        assert not (tmp_path / "lake" / "policy.gif").exists()
        assert not (tmp_path / "lake" / "policy.png").exists()  # not a grid task
        evaluated = in_process(["evaluate", "lake", "--episodes", "10"])
        assert evaluated.returncode == 0, evaluated.stderr
        assert "success" in evaluated.stdout
        drawn = in_process(["render", "lake", "--out", "lake.gif"])
        assert_one_line_error(drawn, 2, "cannot draw")
    finally:
        qjax.envs.unregister_env(blind)


# --- run files tied to their config; the run directory's lock ------------------------

TINY = ["--max-episodes", "5", "--seeds", "2", "--no-progress"]


@pytest.fixture(scope="module")
def tiny_runs(tmp_path_factory):
    """Three tiny finished runs: "a", "b" (another discount) and "c" (3 seeds)."""
    jax.devices()  # before main's use_cpu_cores(), as in_process
    root = tmp_path_factory.mktemp("tiny")
    for name, extra in (
        ("a", []),
        ("b", ["--discount", "0.9"]),
        ("c", ["--seeds", "3"]),
    ):
        assert main(["train", *TINY, *extra, "--out", str(root / name)]) == 0
    return root


def _copy_run(tiny_runs, name: str, target: pathlib.Path) -> pathlib.Path:
    shutil.copytree(tiny_runs / name, target)
    return target


def _files(run_dir: pathlib.Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in run_dir.iterdir()}


def test_results_of_another_run_are_refused(tiny_runs, tmp_path, in_process):
    for other, why in (
        ("b", "results.npz was written for another config (hash "),
        ("c", "results.npz was written for 3 seeds of PRNG seed 0, not"),
    ):
        run_dir = _copy_run(tiny_runs, "a", tmp_path / f"a-with-{other}")
        shutil.copy(tiny_runs / other / "results.npz", run_dir / "results.npz")
        before = _files(run_dir)
        for command in (
            ["train", "--resume", run_dir],
            ["evaluate", run_dir],
            ["render", run_dir, "--out", tmp_path / "x.gif"],
        ):
            completed = in_process(command)
            assert_one_line_error(completed, 1, why, str(run_dir / "results.npz"))
            if other == "b":
                assert f"not {run_dir / 'config.json'}'s (hash " in completed.stderr
            else:
                assert f"{run_dir / 'run.json'}'s 2 seeds" in completed.stderr
        assert _files(run_dir) == before  # summary.json was not rewritten
        assert not (tmp_path / "x.gif").exists()


def test_results_and_summary_record_their_config_and_seeds(tiny_runs):
    run_dir = tiny_runs / "a"
    config, info = _rundir.read_run(run_dir)
    digest = _rundir.config_hash(config)
    assert len(digest) == 64 and digest != _rundir.config_hash(
        config.replace(discount=0.5)
    )
    _, arrays = load_result(run_dir)
    assert str(arrays["config_hash"]) == digest
    assert int(arrays["num_seeds"]) == 2 and int(arrays["seed"]) == 0
    summary = json.loads((run_dir / "summary.json").read_text())
    assert (summary["config_hash"], summary["num_seeds"], summary["seed"]) == (
        digest,
        2,
        0,
    )
    assert _rundir.read_summary(run_dir, config, info) == summary


def test_summary_of_another_run_is_refused(tiny_runs, tmp_path, capsys):
    run_dir = _copy_run(tiny_runs, "a", tmp_path / "a")
    config, info = _rundir.read_run(run_dir)
    shutil.copy(tiny_runs / "b" / "summary.json", run_dir / "summary.json")
    with pytest.raises(_rundir.RunDirError, match="another config") as error:
        _rundir.read_summary(run_dir, config, info)
    assert str(run_dir / "summary.json") in str(error.value)
    shutil.copy(tiny_runs / "c" / "summary.json", run_dir / "summary.json")
    with pytest.raises(_rundir.RunDirError, match="3 seeds of PRNG seed 0, not"):
        _rundir.read_summary(run_dir, config, info)
    # One from before the check: read, with a warning.
    old = json.loads((tiny_runs / "a" / "summary.json").read_text())
    del old["config_hash"], old["seed"]
    (run_dir / "summary.json").write_text(json.dumps(old))
    assert _rundir.read_summary(run_dir, config, info) == old
    assert "predates qjax's config check" in capsys.readouterr().err


def test_results_from_before_the_check_are_read_with_a_warning(
    tiny_runs, tmp_path, in_process
):
    run_dir = _copy_run(tiny_runs, "a", tmp_path / "old")
    _, arrays = load_result(run_dir)
    del arrays["config_hash"], arrays["num_seeds"]
    np.savez_compressed(run_dir / "results.npz", **arrays)
    evaluated = in_process(["evaluate", run_dir, "--episodes", "2"])
    assert evaluated.returncode == 0, evaluated.stderr
    assert "results.npz predates qjax's config check" in evaluated.stderr
    assert f"qjax train --resume {run_dir}` records the hash" in evaluated.stderr
    # --resume records it (after the shape and seed checks); then no warning.
    assert in_process(["train", "--resume", run_dir]).returncode == 0
    _, stamped = load_result(run_dir)
    assert str(stamped["config_hash"]) == _rundir.config_hash(
        SMALL_CONFIG.replace(max_episodes=5)
    )
    np.testing.assert_array_equal(stamped["q_table"], arrays["q_table"])
    again = in_process(["evaluate", run_dir, "--episodes", "2"])
    assert again.returncode == 0 and "warning" not in again.stderr


def test_evaluate_an_unfinished_run_says_how_to_finish_it(
    tiny_runs, tmp_path, in_process
):
    run_dir = _copy_run(tiny_runs, "a", tmp_path / "unfinished")
    (run_dir / "results.npz").unlink()
    for has_checkpoint, text in ((False, "no checkpoint.npz"), (True, "holds its")):
        if has_checkpoint:
            (run_dir / "checkpoint.npz").write_bytes(b"not read by evaluate")
        for command in (
            ["evaluate", run_dir],
            ["render", run_dir, "--out", tmp_path / "x.gif"],
        ):
            completed = in_process(command)
            assert_one_line_error(
                completed,
                1,
                f"{run_dir} is an unfinished run",
                text,
                f"finish it with: qjax train --resume {run_dir}",
            )


def test_a_held_lock_refuses_a_second_writer(tiny_runs, tmp_path, in_process):
    run_dir = _copy_run(tiny_runs, "a", tmp_path / "busy")
    (run_dir / "results.npz").unlink()  # an unfinished run, as while training
    fd = os.open(run_dir / ".lock", os.O_RDWR | os.O_CREAT)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)  # another open file: flock refuses main()
        os.write(fd, b"4242\n")
        before = _files(run_dir)
        for command in (
            ["train", "--resume", run_dir],
            ["train", *TINY, "--out", run_dir],
            ["train", *TINY, "--out", run_dir, "--force"],
        ):
            completed = in_process(command)
            assert_one_line_error(
                completed,
                1,
                f"{run_dir} is being written by another qjax process (pid 4242)",
            )
        assert _files(run_dir) == before
        # Readers take no lock.
        evaluated = in_process(["evaluate", tiny_runs / "a", "--episodes", "2"])
        assert evaluated.returncode == 0, evaluated.stderr
    finally:
        os.close(fd)
    # Released: the run goes on, and the lock file is gone afterwards.
    resumed = in_process(["train", "--resume", run_dir])
    assert resumed.returncode == 0, resumed.stderr
    assert not (run_dir / ".lock").exists()


def test_the_lock_goes_with_a_killed_holder(tmp_path, env, in_process):
    run_dir = tmp_path / "run"
    run_dir.mkdir()
    holder = subprocess.Popen(
        [
            sys.executable,
            "-c",
            "import pathlib, sys, time; from qjax.rundir import _rundir\n"
            "with _rundir.lock(pathlib.Path(sys.argv[1])):\n"
            "    print('locked', flush=True); time.sleep(600)",
            str(run_dir),
        ],
        env=env,
        stdout=subprocess.PIPE,
        text=True,
    )
    try:
        assert holder.stdout.readline().strip() == "locked"
        refused = in_process(["train", *TINY, "--out", run_dir])
        assert_one_line_error(refused, 1, f"(pid {holder.pid})")
        # The lock file alone neither makes the directory a run nor non-empty.
        assert _rundir.is_empty(run_dir)
        _rundir.remove_run_files(run_dir)
        assert [p.name for p in run_dir.iterdir()] == [".lock"]
    finally:
        holder.kill()
        holder.wait(timeout=TIMEOUT)
        holder.stdout.close()
    assert (run_dir / ".lock").exists()  # left by the killed holder, unlocked
    completed = in_process(["train", *TINY, "--out", run_dir])
    assert completed.returncode == 0, completed.stderr
    assert {p.name for p in run_dir.iterdir()} == RUN_FILES


# --- where --out may write, what --force replaces, stale temporaries -----------------

QUICK = [*TINY, "--no-pictures"]


def _tree(root: pathlib.Path) -> dict[str, bytes]:
    return {
        str(p.relative_to(root)): p.read_bytes() for p in root.rglob("*") if p.is_file()
    }


def _users_files(root: pathlib.Path) -> None:
    """A directory of the user's own: a config.json qjax did not write, notes."""
    root.mkdir(exist_ok=True)
    (root / "config.json").write_text('{"mine": true}\n')
    (root / "notes.txt").write_text("keep me")


def test_out_must_be_a_directory_of_its_own(in_process, tmp_path, monkeypatch):
    _users_files(tmp_path)
    home = tmp_path / "home"
    _users_files(home)
    monkeypatch.setenv("HOME", str(home))
    before = _tree(tmp_path)
    for out, why in (
        ("", "--out '' is empty"),  # OUTDIR= ; qjax train --out "$OUTDIR"
        (".", "--out . is the current directory"),
        (str(tmp_path), "is the current directory"),
        ("home/..", "is the current directory"),
        (str(home), "is the home directory"),
        ("/", "--out / is the root directory"),
    ):
        for force in ([], ["--force"]):
            completed = in_process(["train", *QUICK, "--out", out, *force])
            assert_one_line_error(completed, 2, why)
            assert completed.stdout == ""
    assert _tree(tmp_path) == before


def test_force_replaces_only_a_qjax_runs_files(in_process, tmp_path):
    # A directory with a run file's name that qjax did not write: refused.
    _users_files(tmp_path / "mine")
    before = _tree(tmp_path)
    refused = in_process(["train", *QUICK, "--out", "mine", "--force"])
    assert_one_line_error(
        refused, 1, "--out mine holds config.json but no qjax run.json", "--force"
    )
    assert _tree(tmp_path) == before
    # Only the user's other files: --force writes the run beside them.
    (tmp_path / "notes").mkdir()
    (tmp_path / "notes" / "notes.txt").write_text("keep me")
    first = in_process(["train", *QUICK, "--out", "notes", "--force"])
    assert first.returncode == 0, first.stderr
    assert "replacing" not in first.stderr
    # A qjax run: its run files are replaced, and the command says which.
    again = in_process(["train", *QUICK, "--out", "notes", "--force", "--seed", "1"])
    assert again.returncode == 0, again.stderr
    assert (
        "--force: replacing the run files config.json, run.json, results.npz,"
        " summary.json in notes (other files are kept)"
    ) in again.stderr
    assert (tmp_path / "notes" / "notes.txt").read_text() == "keep me"
    assert _rundir.read_run(tmp_path / "notes")[1].seed == 1
    assert {p: b for p, b in _tree(tmp_path).items() if p.startswith("mine")} == before


def test_resume_removes_the_temporaries_of_a_killed_write(
    tiny_runs, tmp_path, in_process
):
    run_dir = _copy_run(tiny_runs, "a", tmp_path / "killed")
    (run_dir / "results.npz").unlink()  # killed before its results
    # What SIGKILL in the middle of atomic writes leaves (qjax/_atomic.py).
    stale = [".checkpoint.0a1b2c3d.tmp.npz", ".results.deadbeef.tmp.npz"]
    for name in stale:
        (run_dir / name).write_bytes(b"PK\x03\x04 half written")
    (run_dir / ".mine.0a1b2c3d.tmp.txt").write_text("not qjax's")
    resumed = in_process(["train", "--resume", run_dir, "--no-pictures"])
    assert resumed.returncode == 0, resumed.stderr
    assert f"removed 2 temporary files of an interrupted write from {run_dir}" in (
        resumed.stderr
    )
    names = {p.name for p in run_dir.iterdir()}
    assert not names & set(stale)
    assert ".mine.0a1b2c3d.tmp.txt" in names
    assert "results.npz" in names and "checkpoint.npz" not in names
    # A directory that holds only such a leftover counts as empty: a fresh
    # run goes into it, and removes it.
    fresh = tmp_path / "fresh"
    fresh.mkdir()
    (fresh / ".config.0a1b2c3d.tmp.json").write_text('{"env_')
    completed = in_process(["train", *QUICK, "--out", fresh])
    assert completed.returncode == 0, completed.stderr
    assert not (fresh / ".config.0a1b2c3d.tmp.json").exists()


# A writer killed in the middle of two atomic writes: config.json over the
# run's own, and a large checkpoint.npz that did not exist yet. It flushes as
# it goes, so that the temporaries hold data when the kill comes.
_KILLED_WRITER = """
import pathlib, sys, time
from qjax._atomic import atomic_file

run_dir = pathlib.Path(sys.argv[1])
with atomic_file(run_dir / "config.json") as config:
    config.write(b'{"env_id": "half')
    config.flush()
    with atomic_file(run_dir / "checkpoint.npz") as checkpoint:
        chunk = bytes(1 << 20)
        for _ in range(100_000):
            checkpoint.write(chunk)
            checkpoint.flush()
            time.sleep(0.005)
"""


def test_sigkill_mid_write_leaves_the_old_file_and_resume_cleans_up(
    tiny_runs, tmp_path, env, in_process
):
    run_dir = _copy_run(tiny_runs, "a", tmp_path / "killed")
    (run_dir / "results.npz").unlink()  # unfinished: --resume trains it
    config = (run_dir / "config.json").read_bytes()
    writer = subprocess.Popen(
        [sys.executable, "-c", _KILLED_WRITER, str(run_dir)], env=env
    )
    try:
        deadline = time.monotonic() + TIMEOUT
        while time.monotonic() < deadline and writer.poll() is None:
            temps = {p.name.split(".")[1]: p for p in run_dir.glob(".*.tmp.*")}
            big = temps.get("checkpoint")
            if "config" in temps and big and big.stat().st_size >= 4 << 20:
                break
            time.sleep(0.02)
        else:
            pytest.fail(f"the writer never got to its checkpoint: {writer.poll()}")
        os.kill(writer.pid, signal.SIGKILL)
    finally:
        writer.kill()
        writer.wait(timeout=TIMEOUT)
    assert writer.returncode == -signal.SIGKILL
    # The old file is intact, the new one absent: never a partial file.
    assert (run_dir / "config.json").read_bytes() == config
    assert not (run_dir / "checkpoint.npz").exists()
    left = sorted(p.name.split(".")[1] for p in run_dir.glob(".*.tmp.*"))
    assert left == ["checkpoint", "config"]
    resumed = in_process(["train", "--resume", run_dir, "--no-pictures"])
    assert resumed.returncode == 0, resumed.stderr
    assert "removed 2 temporary files of an interrupted write" in resumed.stderr
    assert not list(run_dir.glob(".*.tmp.*"))
    assert (run_dir / "config.json").read_bytes() == config
    assert (run_dir / "results.npz").exists()
    assert not (run_dir / "checkpoint.npz").exists()


@pytest.mark.parametrize("depth", [100_000, 600])
def test_a_config_json_of_deeply_nested_lists_is_one_line(
    depth, tiny_runs, tmp_path, in_process
):
    # Reliability III: 100,000 nested lists were a RecursionError traceback.
    run_dir = _copy_run(tiny_runs, "a", tmp_path / "deep")
    config = json.loads((run_dir / "config.json").read_text())
    text = json.dumps(config).replace('"buckets": [1, 1, 6, 3]', '"buckets": DEEP')
    deep = "[" * depth + "]" * depth
    (run_dir / "config.json").write_text(text.replace("DEEP", deep))
    before = _files(run_dir)
    for command in (
        ["train", "--resume", run_dir],
        ["evaluate", run_dir],
        ["render", run_dir, "--out", tmp_path / "x.gif"],
    ):
        completed = in_process(command)
        assert_one_line_error(completed, 1, "config.json")
        if depth > 1000:
            assert "nests deeper than" in completed.stderr
    assert _files(run_dir) == before
    assert not (tmp_path / "x.gif").exists()


# --- sizes up front -------------------------------------------------------------------

TOO_BIG = {
    "episodes": (
        ["--max-episodes", "100000", "--seeds", "10"],
        "--max-episodes 100000 needs about",
        "on 10 seeds",
    ),
    "seeds": (["--seeds", "100000", "--max-episodes", "5"], "--seeds 100000 needs"),
    "buckets": (["--buckets", "1", "1", "1000", "2000"], "--buckets", "2,000,000 rows"),
    # What drives the size is named: the tilings, the algorithm's static
    # argument, the table of a single seed.
    "tilings": (
        ["--tilings", "100000"],
        "--tilings 100000 with --buckets",
        "use fewer tilings",
    ),
    "n steps": (
        ["--algorithm", "n_step_sarsa", "--n-steps", "1000000", "--seeds", "1"],
        "--n-steps 1000000 needs about",
        "use a smaller --n-steps",
    ),
    "one seed": (
        ["--buckets", "1", "1", "700", "700", "--seeds", "1"],
        "--seeds 1 needs",
        "use a smaller table (--buckets, --tilings)",
    ),
}


@pytest.mark.parametrize("case", TOO_BIG)
def test_train_refuses_what_memory_cannot_hold(case, in_process, monkeypatch, tmp_path):
    # A small limit makes small sizes "too big" (no test allocates gigabytes).
    monkeypatch.setenv("QJAX_MEMORY_LIMIT", "8e6")
    flags, *needles = TOO_BIG[case]
    completed = in_process(["train", *flags, "--out", "big"])
    assert_one_line_error(completed, 2, *needles, "QJAX_MEMORY_LIMIT allows 8 MB")
    assert not (tmp_path / "big").exists()


def test_train_refuses_episode_counts_beyond_int32(in_process, tmp_path):
    completed = in_process(["train", "--max-episodes", "10000000000", "--out", "big"])
    assert_one_line_error(completed, 2, "--max-episodes 10000000000", "2,147,483,647")
    assert not (tmp_path / "big").exists()


@pytest.mark.parametrize("value", ["abc", "1e400", "0"])
@pytest.mark.parametrize(
    "command",
    [["train", *TINY, "--out", "run"], ["evaluate", "run"], ["optimum"]],
)
def test_a_bad_memory_limit_is_one_line(value, command, in_process, monkeypatch):
    monkeypatch.setenv("QJAX_MEMORY_LIMIT", value)
    completed = in_process(command)
    assert_one_line_error(
        completed, 2, f"QJAX_MEMORY_LIMIT={value!r}", "number of bytes > 0"
    )
    assert list(pathlib.Path.cwd().iterdir()) == []


def test_evaluate_many_episodes_in_bounded_memory(trained, in_process, monkeypatch):
    run_dir, _ = trained
    # The per-episode returns of every seed would not fit; summaries do.
    monkeypatch.setenv("QJAX_MEMORY_LIMIT", "2e8")
    completed = in_process(["evaluate", run_dir, "--episodes", "30000"])
    assert completed.returncode == 0, completed.stderr
    rows = _table(completed.stdout)
    assert set(rows) == {"0", "1", "2", "all"}
    for mean_length, min_length, mean_return, min_return in rows.values():
        assert 1 <= min_length <= mean_length <= 200
        assert (mean_length, min_length) == (mean_return, min_return)

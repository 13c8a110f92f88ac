"""``qjax optimum`` and the exact columns of ``qjax evaluate``."""

from __future__ import annotations

import numpy as np
import pytest
from PIL import Image

import qjax
from qjax.cli._main import main
from qjax.rundir import _rundir


def test_optimum_prints_the_exact_value(capsys):
    assert main(["optimum", "FrozenLake-v1"]) == 0
    out = capsys.readouterr().out
    assert "16 states x 4 actions" in out
    assert "success probability from the start (within 100 steps, undiscounted):" in out
    assert f"{qjax.optimum('FrozenLake-v1').value:.4f}" in out
    assert main(["optimum", "CliffWalking-v1"]) == 0
    assert "(no time limit, undiscounted): -13.0000" in capsys.readouterr().out


def test_optimum_flags_change_the_measure(capsys):
    assert (
        main(["optimum", "FrozenLake-v1", "--discount", "0.99", "--no-time-limit"]) == 0
    )
    out = capsys.readouterr().out
    lake = qjax.mdp("FrozenLake-v1")
    expected = float(lake.start_value(qjax.value_iteration(lake, 0.99).v))
    assert f"(no time limit, discount 0.99): {expected:.4f}" in out
    assert main(["optimum", "FrozenLake-v1", "--horizon", "10"]) == 0
    expected = qjax.optimum("FrozenLake-v1", horizon=10).value
    assert f"within 10 steps, undiscounted): {expected:.4f}" in capsys.readouterr().out


def test_optimum_draws_the_optimal_policy(tmp_path, capsys):
    out = tmp_path / "optimal.png"
    assert main(["optimum", "CliffWalking-v1", "--out", str(out)]) == 0
    assert f"wrote {out}" in capsys.readouterr().out
    with Image.open(out) as image:
        assert image.size[0] > 100


@pytest.mark.parametrize(
    "argv, message",
    [
        (["optimum", "CartPole-v0"], "'CartPole-v0' has no known finite model"),
        (["optimum", "Nope-v0"], "tasks with one: FrozenLake-v1"),
        (
            ["optimum", "FrozenLake-v1", "--discount", "1.5"],
            "--discount 1.5 must be in",
        ),
        (
            ["optimum", "FrozenLake-v1", "--horizon", "0"],
            "--horizon 0 must be an integer",
        ),
        (
            ["optimum", "FrozenLake-v1", "--horizon", "5", "--no-time-limit"],
            "cannot be used together",
        ),
        (["optimum", "DeepSea-bsuite", "--out", "x.png"], "not a grid task"),
        (["optimum", "FrozenLake-v1", "--out", "x.jpg"], "must end in .png"),
    ],
)
def test_optimum_usage_errors_exit_2_and_write_nothing(
    argv, message, tmp_path, monkeypatch, capsys
):
    monkeypatch.chdir(tmp_path)
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("qjax optimum: error:") and message in err
    assert list(tmp_path.iterdir()) == []


def test_evaluate_reports_the_fraction_of_the_optimum(tmp_path, capsys):
    run = tmp_path / "lake"
    argv = ["train", "--env-id", "FrozenLake-v1", "--seeds", "2", "--out", str(run)]
    assert main(argv + ["--max-episodes", "300", "--no-progress"]) == 0
    capsys.readouterr()
    assert main(["evaluate", str(run), "--episodes", "20"]) == 0
    out = capsys.readouterr().out
    assert "exact of optimum" in out
    config, info = _rundir.read_run(run)
    result, _ = _rundir.read_results(run, config, info)
    values = np.asarray(qjax.greedy_value(result.q_table, config))
    best = qjax.optimum("FrozenLake-v1").value
    for seed, value in enumerate(values):
        row = next(line for line in out.splitlines() if line.split()[0] == str(seed))
        assert row.split()[-2:] == [f"{value:.4f}", f"{value / best:.3f}"]
    assert f"optimum {best:.4f}" in out

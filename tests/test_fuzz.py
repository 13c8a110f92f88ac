"""Fuzzing the library and the command with careless and hostile input.

Hypothesis generates ``from_mdp`` models, ``Config`` fields and ``qjax
train``/``evaluate``/``optimum`` command lines, full of NaN, infinities, huge
and negative numbers, wrong types and empty strings (Reliability III, item 6).
Every one must end either in a run or in a one-line error: a ``ValueError``
or ``TypeError`` that qjax raises, naming what it refuses, from the library;
exit status 2 (a bad flag or value) or 1 (an unusable run directory) and one
line on stderr from the command. Never a traceback, a hang, or a file changed
outside the run's ``--out``.

The examples are drawn from a fixed seed (``derandomize``): the suite sees the
same ones every time, and the programs of the runs among them come from the
compile cache after the first time. A wider search: ``QJAX_FUZZ_SCALE=10``
runs ten times the examples; each defect found gets a regression test of its
own (the last tests below).
"""

from __future__ import annotations

import contextlib
import io
import itertools
import math
import os
import pathlib
import re

import hypothesis
import hypothesis.extra.numpy as hnp
import hypothesis.strategies as st
import jax
import jax.numpy as jnp
import numpy as np
import pytest

import qjax
from qjax._config import INIT_FIELDS, LEAF_FIELDS
from qjax.cli._main import main

QJAX_DIR = pathlib.Path(qjax.__file__).resolve().parent
# QJAX_FUZZ_SCALE=10: ten times the examples (a wider search, by hand).
SCALE = int(os.environ.get("QJAX_FUZZ_SCALE", "1"))


def settings(examples: int) -> hypothesis.settings:
    return hypothesis.settings(
        max_examples=examples * SCALE,
        deadline=None,
        derandomize=True,
        database=None,  # no .hypothesis directory written
        suppress_health_check=list(hypothesis.HealthCheck),
    )


# --- what careless and hostile input is made of ---------------------------------------

NUMBERS = st.sampled_from(
    [math.nan, math.inf, -math.inf, 1e300, -1e300, 1e-320, -1.0, -0.0, 0.0, 0.5]
    + [1, 2, 3, -1, -5, 0, 2**31, 2**31 - 1, 2**63, 10**30, -(2**31)]
)
ODD = st.sampled_from(
    ["", " ", "abc", "nan", "1", None, True, False, b"x", (), [], {}, object()]
    + [np.float32(math.nan), np.int64(-3), np.int8(3), np.bool_(True)]
    + [jnp.int32(2), jnp.float32(math.inf), np.zeros((2, 2)), np.array([])]
    + [1 + 2j, print]
)
VALUES = st.one_of(
    NUMBERS,
    ODD,
    st.lists(st.one_of(NUMBERS, ODD), max_size=3),
    st.tuples(NUMBERS, NUMBERS),
)


def raised_by_qjax(error: BaseException) -> bool:
    """Whether ``error`` was raised in qjax's own code (the frame it came from)."""
    tb = error.__traceback__
    while tb is not None and tb.tb_next is not None:
        tb = tb.tb_next
    if tb is None:
        return False
    where = pathlib.Path(tb.tb_frame.f_code.co_filename).resolve()
    return where.is_relative_to(QJAX_DIR)


def assert_one_line(error: BaseException, *starts: str) -> None:
    """``error`` is a ValueError or TypeError that qjax raised, one line long,
    starting with one of ``starts`` (where qjax says whose value it is)."""
    assert isinstance(error, ValueError | TypeError), repr(error)
    message = str(error)
    assert message and "\n" not in message, repr(message)
    assert raised_by_qjax(error), repr(error)
    assert message.startswith(starts), message


# --- the library: from_mdp models -----------------------------------------------------


@st.composite
def models(draw):
    """A finite MDP's four arrays, mostly sound, each perhaps broken."""
    s, a = draw(st.integers(1, 3)), draw(st.integers(1, 2))
    nxt = draw(hnp.arrays(np.int64, (s, a), elements=st.integers(0, s - 1)))
    transitions = np.eye(s)[nxt]
    rewards = draw(hnp.arrays(np.float64, (s, a, s), elements=st.floats(-2, 2)))
    terminal = np.zeros(s, bool)
    if s > 1:
        terminal[-1] = draw(st.booleans())
    initial = np.eye(s)[0]
    parts = [transitions, rewards, terminal, initial]
    for i in draw(st.sets(st.integers(0, 3), max_size=2)):
        how = draw(st.sampled_from(["entry", "value", "shape"]))
        if how == "entry":  # one entry NaN, infinite, huge or negative
            part = np.array(parts[i], np.float64)
            index = tuple(draw(st.integers(0, n - 1)) for n in part.shape)
            part[index] = draw(NUMBERS)
            parts[i] = part
        elif how == "value":  # not an array at all
            parts[i] = draw(VALUES)
        else:
            parts[i] = np.asarray(parts[i])[..., :0]
    return parts


OPTIONS = {
    "env_id": st.one_of(st.just("fuzz/mdp"), VALUES),
    "time_limit": st.one_of(st.just(5), st.none(), VALUES),
    "threshold": st.one_of(st.none(), VALUES),
    "window": VALUES,
    "score": st.one_of(st.sampled_from(["return", "success", "length"]), VALUES),
    "episode_steps": st.one_of(st.none(), VALUES),
    "legal_actions": st.one_of(st.none(), VALUES),
    "state_name": VALUES,
    "defaults": st.one_of(
        st.none(), VALUES, st.dictionaries(st.sampled_from(INIT_FIELDS), VALUES)
    ),
}


@settings(examples=150)
@hypothesis.given(
    parts=models(),
    options=st.fixed_dictionaries({}, optional=OPTIONS),
)
def test_from_mdp_builds_a_task_or_says_why_in_one_line(parts, options):
    options = {"env_id": "fuzz/mdp", "time_limit": 5, **options}
    env_id = options["env_id"]
    starts = ("from_mdp", f"{env_id}:", "Config")
    try:
        task = qjax.envs.from_mdp(qjax.envs.MDP(*parts), **options)
    except Exception as error:  # noqa: BLE001 - what the test is about
        assert_one_line(error, *starts)
        hypothesis.event("from_mdp refused")
        return
    assert isinstance(task, qjax.envs.EnvAdapter)
    try:
        config = qjax.Config(env=task, max_episodes=2)
    except Exception as error:  # noqa: BLE001
        assert_one_line(error, "Config")
        hypothesis.event("Config refused")
        return
    assert config.num_states == task.features.n
    try:
        value = qjax.optimum(task).value  # the model is sound: its optimum exists
    except Exception as error:  # noqa: BLE001
        assert_one_line(error, "value_iteration", "optimum")
        hypothesis.event("optimum refused")
        return
    assert np.isfinite(value)
    hypothesis.event("solved")


# --- the library: Config fields -------------------------------------------------------

# The fields a hostile value goes to (the task's own, env and env_id, too).
FIELDS = [n for n in INIT_FIELDS if n != "env"] + ["trace_decay"]
FIELD_VALUES = st.one_of(
    VALUES,
    st.sampled_from(["q_learning", "n_step_sarsa(n=0)", "dyna_q(planning_steps=-5)"]),
    st.sampled_from(["FrozenLake-v1", "nope", "n_step_sarsa(n=4, n=5)", "sarsa("]),
    st.just(lambda episode: episode),
)


@settings(examples=200)
@hypothesis.given(
    fields=st.dictionaries(st.sampled_from(FIELDS), FIELD_VALUES, max_size=3)
)
def test_config_takes_a_field_or_says_why_in_one_line(fields):
    try:
        config = qjax.Config(**fields)
    except Exception as error:  # noqa: BLE001
        assert_one_line(error, "Config", "qjax.algorithms", "algorithm")
        hypothesis.event("refused")
        return
    hypothesis.event("taken")
    for name, value in fields.items():  # a float field holds real numbers
        if name in LEAF_FIELDS and value is not None:
            kind = np.asarray(getattr(config, name)).dtype.kind
            assert kind in "biuf", (name, getattr(config, name))
    assert isinstance(config, qjax.Config)
    assert config == config.replace()


# --- the command ----------------------------------------------------------------------

BAD = ["", " ", "abc", "nan", "inf", "-inf", "-1", "0", "-0", "1e308", "1e20"]
BAD += ["2147483648", "4294967296", "-2147483649", "None", "1.5", "0x10", "--"]
BAD += ["\n", "1 2", "∞", "1e-400", "-1e308", "'", "[1]", "--help", "-h", "\x00"]
# Counts that make work: small valid ones only (a valid huge one is a long
# run the user asked for, not a defect).
COUNTS = st.sampled_from(BAD + ["1", "2", "3"])
REALS = st.sampled_from(BAD + ["0.5", "1", "0.99", "1e-3", "2"])

TRAIN = {
    "--env-id": st.sampled_from(["FrozenLake-v1", "CartPole-v0", "nope", "", "-1"]),
    "--algorithm": st.sampled_from(
        ["sarsa", "expected_sarsa", "n_step_sarsa(n=2)", "dyna_q(planning_steps=2)"]
        + ["n_step_sarsa(n=-1)", "dyna_q(planning_steps=nan)", "x(", "", "sarsa()"]
        + ["n_step_sarsa(n=2147483648)", "dyna_q(n=1)"]
    ),
    "--buckets": st.lists(COUNTS, min_size=0, max_size=5),
    "--tilings": COUNTS,
    "--max-episodes": COUNTS,
    "--max-time-steps": COUNTS,
    "--time-limit": COUNTS,
    "--max-total-steps": COUNTS,
    "--streak-to-end": COUNTS,
    "--solved-time": COUNTS,
    "--num-actions": COUNTS,
    "--seeds": COUNTS,
    "--seed": st.sampled_from(BAD + ["1", "2147483647", "-5"]),
    "--n-steps": COUNTS,
    "--planning-steps": COUNTS,
    "--traces": st.sampled_from(["replacing", "accumulating", "", "nan", "None"]),
    "--trace-decay": REALS,
    "--exploration-bonus": REALS,
    "--discount": REALS,
    "--min-explore-rate": REALS,
    "--max-learning-rate": REALS,
    "--decay-constant": REALS,
    "--streak-return": REALS,
    "--obs-low": st.lists(REALS, min_size=0, max_size=5),
    "--tie-break": st.sampled_from(["first", "random", "", "last"]),
    "--bootstrap": st.sampled_from(["article", "textbook", "", "nan"]),
    "--preset": st.sampled_from(["", "nope", "example-6.5"]),
    "--checkpoint-every": REALS,
    "--out": st.sampled_from(["", ".", "/", "~", "user.txt"]),
}
EVALUATE = {
    "--episodes": COUNTS,
    "--seed": st.sampled_from(BAD + ["3"]),
    "--seed-index": COUNTS,
    "--start-seeds": st.lists(st.sampled_from(BAD + ["0", "7"]), max_size=3),
}
OPTIMUM = {
    "--discount": REALS,
    "--horizon": COUNTS,
    "--no-time-limit": st.just([]),
    "--out": st.sampled_from(["", ".", "user.txt", "OUT/policy.png", "OUT"]),
}
TINY = ["--max-episodes", "2", "--seeds", "1", "--no-pictures", "--no-progress"]


def _flags(draw, flags: dict) -> list[str]:
    chosen = draw(st.lists(st.sampled_from(sorted(flags)), max_size=3, unique=True))
    argv = []
    for flag in chosen:
        value = draw(flags[flag])
        argv += [flag, *(value if isinstance(value, list) else [value])]
    return argv


@st.composite
def command_lines(draw):
    """``(argv, out)``: a command line and what its run may write."""
    command = draw(st.sampled_from(["train", "train", "evaluate", "optimum"]))
    if command == "train":
        argv = ["train", *TINY, "--out", "OUT", *_flags(draw, TRAIN)]
        return argv, argv[len(argv) - 1 - argv[::-1].index("--out") + 1]  # the last
    if command == "evaluate":
        run = draw(st.sampled_from(["RUN", "RUN", "", "nowhere", "user.txt"]))
        return ["evaluate", run, *_flags(draw, EVALUATE)], None
    task = draw(st.sampled_from(["FrozenLake-v1", "FrozenLake-v1", "CartPole-v0", ""]))
    argv = ["optimum", task, *_flags(draw, OPTIMUM)]
    out = argv[argv.index("--out") + 1] if "--out" in argv else None
    return argv, out


def _tree(root: pathlib.Path) -> dict[str, bytes]:
    return {
        str(p.relative_to(root)): p.read_bytes() for p in root.rglob("*") if p.is_file()
    }


@pytest.fixture(scope="module")
def workdir(tmp_path_factory):
    """A directory holding the user's own files and a tiny finished run."""
    jax.devices()  # before main's use_cpu_cores(), as test_cli's in_process
    root = tmp_path_factory.mktemp("fuzz")
    (root / "user.txt").write_text("the user's own\n")
    (root / "config.json").write_text('{"mine": true}\n')
    with _inside(root):
        assert main(["train", *TINY, "--env-id", "FrozenLake-v1", "--out", "RUN"]) == 0
    return root


@contextlib.contextmanager
def _inside(root: pathlib.Path):
    before = os.getcwd()
    os.chdir(root)
    try:
        yield
    finally:
        os.chdir(before)


_COUNTER = itertools.count()


def run_command(root: pathlib.Path, argv: list[str]) -> tuple[int, str]:
    """``main(argv)`` in ``root``: its status and what it wrote to stderr."""
    out, err = io.StringIO(), io.StringIO()
    with (
        _inside(root),
        contextlib.redirect_stdout(out),
        contextlib.redirect_stderr(err),
    ):
        status = main(argv)
    return status, err.getvalue()


@settings(examples=40)
@hypothesis.given(case=command_lines())
def test_a_command_line_runs_or_exits_with_one_line(workdir, case):
    argv, out = case
    target = f"out-{next(_COUNTER)}"  # a fresh --out for each run
    argv = [a.replace("OUT", target) for a in argv]
    out = None if out is None else out.replace("OUT", target)
    before = _tree(workdir)
    status, stderr = run_command(workdir, argv)
    hypothesis.event(f"{argv[0]} exit {status}")
    if status != 0:
        message = stderr.strip().splitlines()
        assert status in (1, 2), (argv, status, stderr)
        assert len(message) == 1, (argv, stderr)
        assert message[0].startswith(f"qjax {argv[0]}: error: "), (argv, stderr)
    assert "Traceback" not in stderr, (argv, stderr)
    after = _tree(workdir)
    if out:  # what the run was asked to write
        mine = (workdir / out).resolve()
        for tree in (before, after):
            for name in list(tree):
                path = (workdir / name).resolve()
                if path == mine or path.is_relative_to(mine):
                    del tree[name]
    assert after == before, (argv, status, stderr)


# --- what the fuzzing found, one regression test each ---------------------------------


def _model(**changes):
    p = np.zeros((2, 1, 2))
    p[:, :, 1] = 1.0
    parts = {"transitions": p, "rewards": np.zeros((2, 1, 2))}
    parts |= {"terminal": np.array([False, True]), "initial": np.array([1.0, 0.0])}
    return {**parts, **changes}


def _from_mdp(model=None, **options):
    model = _model() if model is None else model
    return qjax.envs.from_mdp(
        qjax.envs.MDP(**model), **{"env_id": "fuzz/two", "time_limit": 5, **options}
    )


FOUND = {
    # show() could not write a ragged value: NumPy's "inhomogeneous shape".
    "a ragged float field": (
        lambda: qjax.Config(discount=[math.nan, ()]),
        r"^Config.discount=\[nan, \(\)\] must be in \[0, 1\]$",
    ),
    # An array's repr split the message over lines.
    "an array for a static field": (
        lambda: qjax.Config(max_episodes=np.zeros((2, 2))),
        r"^Config.max_episodes=array\(\[\[0., 0.\], \[0., 0.\]\]\) must be an",
    ),
    # A complex number was taken as a float field (its imaginary part dropped).
    "a complex discount": (
        lambda: qjax.Config(discount=0.5 + 2j),
        r"^Config.discount=\(0.5\+2j\) must be in \[0, 1\]$",
    ),
    # `tie_break not in (...)` compared an array: "truth value ... ambiguous".
    "an array for a choice": (
        lambda: qjax.Config(tie_break=np.zeros(2)),
        r"^Config.tie_break=array\(\[0., 0.\]\) is not supported; allowed:",
    ),
    "an array for the time limit": (
        lambda: qjax.Config(time_limit=np.zeros(2)),
        r"^Config.time_limit=array\(\[0., 0.\]\) must be an integer in",
    ),
    # NumPy's "could not convert string to float: ''".
    "a string for rewards": (
        lambda: _from_mdp(_model(rewards="")),
        r"^from_mdp\('fuzz/two'\): rewards is a str that is not an array of numbers$",
    ),
    "a ragged start": (
        lambda: _from_mdp(_model(initial=[1.0, ()])),
        r"^from_mdp\('fuzz/two'\): initial is a list that is not an array of",
    ),
    # dict(nan): "'float' object is not iterable".
    "defaults that are no mapping": (
        lambda: _from_mdp(defaults=math.nan),
        r"^fuzz/two: defaults is a float; it must be a mapping of qjax.Config field",
    ),
    "defaults keyed by numbers": (
        lambda: _from_mdp(defaults={1: 2}),
        r"^fuzz/two: defaults has the key 1; its keys must be qjax.Config field",
    ),
    # np.ndim of a ragged list raised inside as_real.
    "a ragged threshold": (
        lambda: _from_mdp(threshold=[math.nan, ()]),
        r"^fuzz/two: threshold=\[nan, \(\)\] must be a finite float, or None",
    ),
    "a ragged legal-action table": (
        lambda: _from_mdp(legal_actions=[math.nan, ()]),
        r"^from_mdp\('fuzz/two'\): legal_actions has shape \(\) and dtype object;",
    ),
    "an array for the id": (
        lambda: _from_mdp(env_id=np.zeros((2, 2))),
        r"^from_mdp: env_id=array\(\[\[0., 0.\], \[0., 0.\]\]\) must be a non-empty",
    ),
    # A reward finite in float64 is inf in the loop's float32.
    "a reward beyond float32": (
        lambda: _from_mdp(_model(rewards=np.full((2, 1, 2), 1e300))),
        r"^fuzz/two: outcome 0 of row 0 under action 0 has reward 1e\+300; rewards"
        r" must be finite in float32",
    ),
    # The finite-horizon solver allocated 17 GB for 2**31 - 1 steps and the
    # process was killed.
    "a horizon memory cannot hold": (
        lambda: qjax.optimum(_from_mdp(time_limit=2**31 - 1)),
        r"^value_iteration: horizon=2,147,483,647 needs about .* for the Q-table"
        r" and policy of each of its steps \(2 states, 1 actions\); .*use a shorter",
    ),
    # Found reading the code beside them: float("abc") in from_gymnax.
    "a bound that is no number": (
        lambda: qjax.envs.from_gymnax(
            "fuzz/cart", *gymnax_cartpole(), obs_low=["abc"] * 4, obs_high=[1] * 4
        ),
        r"^fuzz/cart: obs_low=\['abc', 'abc', 'abc', 'abc'\] must be a sequence of",
    ),
}


def gymnax_cartpole():
    import gymnax

    return gymnax.make("CartPole-v1")


@pytest.mark.parametrize("case", FOUND)
def test_what_the_fuzzing_found_is_one_line(case):
    call, message = FOUND[case]
    with pytest.raises((ValueError, TypeError), match=message) as caught:
        call()
    assert_one_line(caught.value, "")


CLI_FOUND = {
    # --help in place of a value: tyro drew its box of "Missing argument".
    "help as a value": (
        ["evaluate", "RUN", "--episodes", "--help"],
        "qjax evaluate: error: invalid command line (see qjax evaluate --help)",
    ),
    "-h as a value": (
        ["train", "--discount", "-h"],
        "qjax train: error: invalid command line (see qjax train --help)",
    ),
    # A literal ~ made a directory named ~ in the working directory.
    "a literal ~ for --out": (
        ["train", "--out", "~/runs/a"],
        "qjax train: error: --out ~/runs/a starts with a literal ~ (no shell"
        " expanded it), which would make a directory named ~ here; give the path"
        f" itself, e.g. --out {pathlib.Path.home() / 'runs' / 'a'}",
    ),
    # The value was echoed as it was: a newline split the message.
    "a newline for a value": (
        ["train", "--checkpoint-every", "\n"],
        "qjax train: error: --checkpoint-every '\\n': expected FLOAT",
    ),
    "an empty value": (
        ["optimum", "FrozenLake-v1", "--horizon", ""],
        "qjax optimum: error: --horizon '': expected INT or None",
    ),
    # 2.5 TB of tables: value iteration was sent to allocate them.
    "a horizon memory cannot hold": (
        ["optimum", "FrozenLake-v1", "--horizon", "2147483648"],
        "qjax optimum: error: --horizon 2147483648: value_iteration:"
        " horizon=2,147,483,648 needs about 2.5 TB for the Q-table and policy of"
        " each of its steps (16 states, 4 actions); MEMORY: use a shorter horizon,"
        " or None (the infinite horizon)",
    ),
}


@pytest.mark.parametrize("case", CLI_FOUND)
def test_what_the_fuzzing_found_on_the_command_line_is_one_line(workdir, case):
    argv, expected = CLI_FOUND[case]
    before = _tree(workdir)
    status, stderr = run_command(workdir, argv)
    stderr = re.sub(r"this machine has [^:]*", "MEMORY", stderr)
    assert (status, stderr) == (2, expected + "\n")
    assert _tree(workdir) == before

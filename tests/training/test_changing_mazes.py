"""Sutton & Barto's shortcut maze (Example 8.3, Figure 8.5) through the loop.

The goal is terminal for learning while the run's clock goes on
(``EnvAdapter.restarts``): Dyna-Q+ in qjax is checked against a plain-Python
transcription of the book's experiment, where the move into the goal has the
target 1 (the book's episode ends there) and the next episode starts from
the start cell, the steps counted across episodes. With the move into the
goal an ordinary transition back to the start (target ``1 + gamma max
Q(start)``), all values grow, the bonus shrinks beside them, Dyna-Q+
explores less and collects about 12 more goals before the shortcut opens
(133 against 122 at step 3,000 over 30 runs), which these checks refuse.
"""

from __future__ import annotations

import functools
import math
import random

import jax
import numpy as np

import qjax
from qjax.algorithms import dyna_q, dyna_q_plus

ENV_ID = "ShortcutMaze-sutton-barto"
# The settings notebook 07 runs Figure 8.5 with (the task's defaults): alpha
# 1, epsilon 0.1, gamma 0.95, ties at random; 10 planning steps, kappa 1e-3.
KAPPA, PLANNING, ALPHA, EPSILON, GAMMA = 1e-3, 10, 1.0, 0.1, 0.95
SWITCH, STEPS = 3000, 6000
RUNS = 20

# The book's maze, written out again: 6 x 9, start (5, 3), goal (0, 8); the
# wall along row 3 over columns 1-8, then (the shortcut) over columns 1-7.
ROWS, COLS = 6, 9
START, GOAL = (5, 3), (0, 8)
WALLS = ({(3, c) for c in range(1, 9)}, {(3, c) for c in range(1, 8)})
MOVES = ((-1, 0), (0, 1), (1, 0), (0, -1))  # up, right, down, left


def _move(walls: set, s: tuple, a: int) -> tuple:
    r, c = s[0] + MOVES[a][0], s[1] + MOVES[a][1]
    if not (0 <= r < ROWS and 0 <= c < COLS) or (r, c) in walls:
        return s
    return (r, c)


def _book_dyna_q_plus(seed: int) -> list[float]:
    """Section 8.3's Dyna-Q+ on the shortcut maze: the cumulative reward after
    each of ``STEPS`` steps.

    Tabular Dyna-Q with planning over the states visited so far and every
    action (one never tried leads back to its state with reward 0, the
    book's footnote), each planned reward plus ``kappa sqrt(tau)``, tau the
    steps since the pair was last tried.
    """
    rng = random.Random(seed)
    q: dict[tuple, list[float]] = {}
    model, tried, visited = {}, {}, []
    s, total, curve = START, 0.0, []
    for t in range(STEPS):
        walls = WALLS[t >= SWITCH]
        values = q.setdefault(s, [0.0] * 4)
        if rng.random() < EPSILON:
            a = rng.randrange(4)
        else:
            a = rng.choice([b for b in range(4) if values[b] == max(values)])
        s2 = _move(walls, s, a)
        r, end = (1.0, True) if s2 == GOAL else (0.0, False)
        nxt = START if end else s2  # the next episode begins at the start
        target = r if end else r + GAMMA * max(q.setdefault(s2, [0.0] * 4))
        values[a] += ALPHA * (target - values[a])
        if s not in visited:
            visited.append(s)
        model[s, a] = (r, nxt, end)
        tried[s, a] = t + 1
        for _ in range(PLANNING):
            ps, pa = rng.choice(visited), rng.randrange(4)
            pr, pn, pend = model.get((ps, pa), (0.0, ps, False))
            bonus = KAPPA * math.sqrt(t + 1 - tried.get((ps, pa), 0))
            planned = q[ps]
            target = (
                pr + bonus + (0.0 if pend else GAMMA * max(q.setdefault(pn, [0.0] * 4)))
            )
            planned[pa] += ALPHA * (target - planned[pa])
        total += r
        curve.append(total)
        s = nxt
    return curve


@functools.cache
def _qjax(agent: str, steps: int) -> np.ndarray:
    """Each of ``RUNS`` seeds' cumulative reward after ``steps`` steps: the
    return of one episode cut there (a cut run is the first steps of the
    whole run, each seed's draws keyed by its own transition count)."""
    rule = (
        dyna_q_plus(exploration_bonus=KAPPA, planning_steps=PLANNING)
        if agent == "Dyna-Q+"
        else dyna_q(planning_steps=PLANNING)
    )
    config = qjax.Config(
        env_id=ENV_ID, algorithm=rule, max_episodes=1, max_time_steps=steps
    )
    assert (config.bootstrap, config.discount, config.tie_break) == (
        "textbook", GAMMA, "random",
    )  # fmt: skip
    assert config.max_explore_rate == config.min_explore_rate == EPSILON
    assert config.max_learning_rate == config.min_learning_rate == ALPHA
    result = qjax.study(jax.random.key(0), config, RUNS)
    return np.asarray(result.episode_return, np.float64)[:, 0]


def _mean_se(x: np.ndarray) -> tuple[float, float]:
    return float(x.mean()), float(x.std(ddof=1) / np.sqrt(len(x)))


def test_dyna_q_plus_follows_the_books_figure_8_5():
    """Mean cumulative reward at the opening (step 3,000), at the end (6,000)
    and gained in between, qjax's runs against the transcription's (other
    random numbers): each within 4 standard errors of the difference.

    Measured over 30 runs: qjax 121.3 +- 1.2 at 3,000, 345.2 +- 2.0 at 6,000
    (224.0 +- 1.4 gained after the opening, a goal every 13 steps: the
    10-step shortcut); the transcription 121.9 +- 1.0, 342.5 +- 2.0, 220.6
    +- 1.6. With the goal not terminal, qjax's were 133.0 +- 1.4, 338.4 +-
    5.9 and 205.4 +- 6.1.
    """
    book = np.array([_book_dyna_q_plus(seed) for seed in range(RUNS)])
    ours = {t: _qjax("Dyna-Q+", t) for t in (SWITCH, STEPS)}
    cases = {
        "at the opening": (ours[SWITCH], book[:, SWITCH - 1]),
        "at the end": (ours[STEPS], book[:, STEPS - 1]),
        "gained after the opening": (
            ours[STEPS] - ours[SWITCH],
            book[:, STEPS - 1] - book[:, SWITCH - 1],
        ),
    }
    for what, (a, b) in cases.items():
        (ma, sa), (mb, sb) = _mean_se(a), _mean_se(b)
        assert abs(ma - mb) <= 4 * math.hypot(sa, sb), (what, ma, sa, mb, sb)
    # The shortcut is found: after the opening, faster than the 16-step way
    # round allows (a goal every 17 steps or more with epsilon = 0.1).
    assert np.mean(cases["gained after the opening"][0]) > (STEPS - SWITCH) / 15


def test_dyna_q_plus_reaches_the_goal_more_often_than_dyna_q_after_the_opening():
    """The book's claim: Dyna-Q keeps the long way round (its model says the
    shortcut is a wall); Dyna-Q+ explores it and gains faster."""
    gained = {
        agent: _qjax(agent, STEPS) - _qjax(agent, SWITCH)
        for agent in ("Dyna-Q", "Dyna-Q+")
    }
    assert np.all(gained["Dyna-Q"] < (STEPS - SWITCH) / 15)  # the long way
    (plus, sp), (plain, sq) = _mean_se(gained["Dyna-Q+"]), _mean_se(gained["Dyna-Q"])
    assert plus - plain > 10 * math.hypot(sp, sq), (plus, plain)

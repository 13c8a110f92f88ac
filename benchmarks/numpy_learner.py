"""The NumPy baseline of qjax's benchmark: tabular TD learning vectorized over seeds.

What a NumPy user writes instead of qjax: every built-in task stepped for N
seeds at once with NumPy arrays (one array operation per step across all
seeds, no Python loop over seeds), an epsilon-greedy Q-learner (or Sarsa,
Expected Sarsa, Double Q-learning) with ``(N, rows, actions)`` float32
tables, and the task's learner settings from
``qjax.Config(env_id=...)``: the same rows (the article's bucketize for Box
tasks, the adapters' documented rows for Discrete ones), the per-episode
exploration and learning rates, discount, bootstrap rule, greedy tie-break,
``max_time_steps``, ``max_episodes`` and the streak stop rule. A seed whose
episode ends resets in place; a seed that has stopped is still stepped (its
lane is masked out), which is what such a loop does.

CartPole is Gymnasium's own NumPy vector env (``CartPoleVectorEnv``, its
physics and reset, with the resets done here in place rather than by its
next-step autoreset); Gymnasium has no NumPy vector version of the other
tasks, so they are transcriptions of the dynamics qjax steps: gymnax's
classic control (MountainCar, its continuous twin, Acrobot, Pendulum),
gymnax's slippery FrozenLake, Gymnasium's CliffWalking and infinite-deck
Blackjack (``sab=True``), and gymnax's misc and bsuite tasks. The tasks
qjax itself steps as a finite table of outcomes (Taxi, Sutton & Barto's
grids and mazes) have one generic stepper, :class:`FiniteTask`, which reads
that table (and the legal-action mask, which the learner then applies as
qjax does) from the task's adapter. Random numbers come from one
``numpy.random.Generator``, so runs are not bit-identical with qjax's; the
learning problem is the same.

Run as a script for a quick check (``python benchmarks/numpy_learner.py
CartPole-v0 --seeds 64``).
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

# --- tasks: each keeps (num_seeds,)-shaped state and steps all seeds at once -------


class CartPole:
    """Gymnasium's ``CartPoleVectorEnv``, reset in place by this learner."""

    def __init__(self, rng, n):
        from gymnasium.envs.classic_control.cartpole import CartPoleVectorEnv

        self.env = CartPoleVectorEnv(num_envs=n, max_episode_steps=1 << 30)
        self.obs, _ = self.env.reset(seed=int(rng.integers(1 << 31)))

    def reset(self, mask):
        env = self.env
        env.state[:, mask] = env.np_random.uniform(-0.05, 0.05, (4, mask.sum()))
        env.steps[mask] = 0
        self.obs[mask] = env.state.T[mask].astype(np.float32)

    def step(self, action):
        self.env.prev_done[:] = False  # resets are ours, not its autoreset's
        self.obs, reward, terminated, _, _ = self.env.step(action)
        return reward, terminated

    def features(self):
        return self.obs


class MountainCar:
    """gymnax's MountainCar-v0 (or the continuous one with ``forces``)."""

    def __init__(self, rng, n, forces=None):
        self.rng, self.forces = rng, forces
        self.position = np.zeros(n)
        self.velocity = np.zeros(n)
        self.reset(np.ones(n, bool))

    def reset(self, mask):
        self.position[mask] = self.rng.uniform(-0.6, -0.4, mask.sum())
        self.velocity[mask] = 0.0

    def step(self, action):
        if self.forces is None:
            push, gravity, goal = (action - 1) * 0.001, 0.0025, 0.5
        else:
            force = self.forces[action]
            push, gravity, goal = force * 0.0015, 0.0025, 0.45
        velocity = self.velocity + push - np.cos(3 * self.position) * gravity
        velocity = np.clip(velocity, -0.07, 0.07)
        position = np.clip(self.position + velocity, -1.2, 0.6)
        if self.forces is None:
            velocity = np.where((position == -1.2) & (velocity < 0), 0.0, velocity)
        else:  # gymnax's continuous car stops a backward car at the goal line
            velocity = np.where((position >= goal) & (velocity < 0), 0.0, velocity)
        terminated = (position >= goal) & (velocity >= 0.0)
        if self.forces is None:
            reward = np.full(position.shape, -1.0)
        else:
            reward = -0.1 * force**2 + 100.0 * terminated
        self.position, self.velocity = position, velocity
        return reward, terminated

    def features(self):
        return np.stack([self.position, self.velocity], 1).astype(np.float32)


class Acrobot:
    """gymnax's Acrobot-v1 (Sutton & Barto's book dynamics, RK4 over 0.2 s)."""

    def __init__(self, rng, n):
        self.rng = rng
        self.s = np.zeros((4, n))
        self.reset(np.ones(n, bool))

    def reset(self, mask):
        self.s[:, mask] = self.rng.uniform(-0.1, 0.1, (4, mask.sum()))

    @staticmethod
    def _dsdt(s, torque):
        theta1, theta2, dtheta1, dtheta2 = s
        m2, l1, lc1, lc2, inertia, g = 1.0, 1.0, 0.5, 0.5, 1.0, 9.8
        d1 = lc1**2 + m2 * (l1**2 + lc2**2 + 2 * l1 * lc2 * np.cos(theta2))
        d1 = d1 + 2 * inertia
        d2 = m2 * (lc2**2 + l1 * lc2 * np.cos(theta2)) + inertia
        phi2 = m2 * lc2 * g * np.cos(theta1 + theta2 - np.pi / 2.0)
        phi1 = (
            -m2 * l1 * lc2 * dtheta2**2 * np.sin(theta2)
            - 2 * m2 * l1 * lc2 * dtheta2 * dtheta1 * np.sin(theta2)
            + (lc1 + m2 * l1) * g * np.cos(theta1 - np.pi / 2)
            + phi2
        )
        ddtheta2 = (
            torque + d2 / d1 * phi1 - m2 * l1 * lc2 * dtheta1**2 * np.sin(theta2) - phi2
        ) / (m2 * lc2**2 + inertia - d2**2 / d1)
        ddtheta1 = -(d2 * ddtheta2 + phi1) / d1
        return np.stack([dtheta1, dtheta2, ddtheta1, ddtheta2])

    def step(self, action):
        torque, dt = action - 1.0, 0.2
        k1 = self._dsdt(self.s, torque)
        k2 = self._dsdt(self.s + dt / 2 * k1, torque)
        k3 = self._dsdt(self.s + dt / 2 * k2, torque)
        k4 = self._dsdt(self.s + dt * k3, torque)
        s = self.s + dt / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
        s[:2] = (s[:2] + np.pi) % (2 * np.pi) - np.pi
        s[2] = np.clip(s[2], -4 * np.pi, 4 * np.pi)
        s[3] = np.clip(s[3], -9 * np.pi, 9 * np.pi)
        self.s = s
        terminated = -np.cos(s[0]) - np.cos(s[1] + s[0]) > 1.0
        return np.where(terminated, 0.0, -1.0), terminated

    def features(self):
        return self.s.T.astype(np.float32)


class Pendulum:
    """gymnax's Pendulum-v1 with ``torques`` for the discrete actions."""

    def __init__(self, rng, n, torques):
        self.rng, self.torques = rng, torques
        self.theta, self.theta_dot = np.zeros(n), np.zeros(n)
        self.reset(np.ones(n, bool))

    def reset(self, mask):
        self.theta[mask] = self.rng.uniform(-np.pi, np.pi, mask.sum())
        self.theta_dot[mask] = self.rng.uniform(-1.0, 1.0, mask.sum())

    def step(self, action):
        u = self.torques[action]
        wrapped = (self.theta + np.pi) % (2 * np.pi) - np.pi
        reward = -(wrapped**2 + 0.1 * self.theta_dot**2 + 0.001 * u**2)
        g, m, length, dt = 10.0, 1.0, 1.0, 0.05
        accel = 3 * g / (2 * length) * np.sin(self.theta) + 3.0 / (m * length**2) * u
        self.theta_dot = np.clip(self.theta_dot + accel * dt, -8.0, 8.0)
        self.theta = self.theta + self.theta_dot * dt
        return reward, np.zeros(u.shape, bool)

    def features(self):
        wrapped = (self.theta + np.pi) % (2 * np.pi) - np.pi
        return np.stack([wrapped, self.theta_dot], 1).astype(np.float32)


FROZEN_LAKE_MAPS = {
    "4x4": ("SFFF", "FHFH", "FFFH", "HFFG"),
    "8x8": (
        "SFFFFFFF", "FFFFFFFF", "FFFHFFFF", "FFFFFHFF",
        "FFFHFFFF", "FHHFFFHF", "FHFFHFHF", "FFFHFFFG",
    ),
}  # fmt: skip


class FrozenLake:
    """gymnax's slippery FrozenLake: the intended move with probability 1/3,
    else one of the two perpendicular ones (actions: left, down, right, up)."""

    MOVES = np.array([(0, -1), (1, 0), (0, 1), (-1, 0)])

    def __init__(self, rng, n, desc):
        self.rng = rng
        tiles = np.array([list(row) for row in desc])
        self.size = tiles.shape[0]
        self.hole = (tiles == "H").reshape(-1)
        self.goal = (tiles == "G").reshape(-1)
        self.position = np.zeros(n, np.int64)

    def reset(self, mask):
        self.position[mask] = 0  # the start tile is the top-left corner

    def step(self, action):
        n = action.shape[0]
        slip = self.rng.random(n) >= 1.0 / 3.0
        turn = np.where(self.rng.random(n) < 0.5, -1, 1)
        action = np.where(slip, (action + turn) % 4, action)
        row, col = np.divmod(self.position, self.size)
        row = np.clip(row + self.MOVES[action, 0], 0, self.size - 1)
        col = np.clip(col + self.MOVES[action, 1], 0, self.size - 1)
        self.position = row * self.size + col
        return self.goal[self.position].astype(np.float32), (
            self.hole[self.position] | self.goal[self.position]
        )

    def features(self):
        return self.position


class CliffWalking:
    """Gymnasium's CliffWalking (4x12): -1 a step, -100 and back to the start
    for the cliff, ends at the goal (actions: up, right, down, left)."""

    MOVES = np.array([(-1, 0), (0, 1), (1, 0), (0, -1)])

    def __init__(self, rng, n):
        self.row, self.col = np.full(n, 3), np.zeros(n, np.int64)

    def reset(self, mask):
        self.row[mask], self.col[mask] = 3, 0

    def step(self, action):
        row = np.clip(self.row + self.MOVES[action, 0], 0, 3)
        col = np.clip(self.col + self.MOVES[action, 1], 0, 11)
        fallen = (row == 3) & (col >= 1) & (col <= 10)
        self.row, self.col = np.where(fallen, 3, row), np.where(fallen, 0, col)
        reward = np.where(fallen, -100.0, -1.0)
        return reward, (self.row == 3) & (self.col == 11)

    def features(self):
        return self.row * 12 + self.col


class Blackjack:
    """Gymnasium's Blackjack-v1 with ``sab=True`` (an infinite deck; 0 sticks,
    1 hits). A hand is its sum with aces counted as 1, and whether it has one."""

    CARDS = np.array([1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 10, 10, 10])

    def __init__(self, rng, n):
        self.rng = rng
        self.player, self.player_ace = np.zeros(n, np.int64), np.zeros(n, bool)
        self.dealer, self.dealer_ace = np.zeros(n, np.int64), np.zeros(n, bool)
        self.showing = np.zeros(n, np.int64)
        self.two_cards = np.ones(n, bool)  # the player has not hit yet
        self.reset(np.ones(n, bool))

    def _draw(self, size):
        return self.CARDS[self.rng.integers(0, 13, size)]

    def reset(self, mask):
        k = mask.sum()
        p1, p2, d1, d2 = self._draw((4, k))
        self.player[mask], self.player_ace[mask] = p1 + p2, (p1 == 1) | (p2 == 1)
        self.dealer[mask], self.dealer_ace[mask] = d1 + d2, (d1 == 1) | (d2 == 1)
        self.showing[mask] = d1
        self.two_cards[mask] = True

    @staticmethod
    def _total(raw, ace):
        return np.where(ace & (raw + 10 <= 21), raw + 10, raw)

    def step(self, action):
        hit = action == 1
        card = self._draw(action.shape[0])
        self.player = np.where(hit, self.player + card, self.player)
        self.player_ace |= hit & (card == 1)
        bust = self.player > 21
        stick = ~hit
        # The dealer draws to 17 or more, for the hands that stuck.
        dealer, dealer_ace = self.dealer.copy(), self.dealer_ace.copy()
        drawing = stick & (self._total(dealer, dealer_ace) < 17)
        while drawing.any():
            card = self._draw(drawing.sum())
            dealer[drawing] += card
            dealer_ace[drawing] |= card == 1
            drawing &= self._total(dealer, dealer_ace) < 17
        player_total = self._total(self.player, self.player_ace)
        dealer_total = self._total(dealer, dealer_ace)
        player_score = np.where(player_total > 21, 0, player_total)
        dealer_score = np.where(dealer_total > 21, 0, dealer_total)
        reward = np.sign(player_score - dealer_score).astype(np.float64)
        # sab: a natural (ace and ten in two cards) beats any other 21.
        natural = (self.player == 11) & self.player_ace & self.two_cards
        dealer_natural = (self.dealer == 11) & self.dealer_ace
        reward = np.where(stick & natural & ~dealer_natural, 1.0, reward)
        reward = np.where(hit, np.where(bust, -1.0, 0.0), reward)
        self.two_cards &= stick
        return reward, bust | stick

    def features(self):
        total = self._total(self.player, self.player_ace)
        usable = self.player_ace & (self.player + 10 <= 21)
        player = np.clip(total, 4, 22) - 4
        return (player * 10 + self.showing - 1) * 2 + usable


class FourRooms:
    """gymnax's FourRooms: start (4, 1), goal (8, 9); with probability 4/9 a
    uniformly random action replaces the chosen one (actions: up, right, down,
    left); reward 1 at the goal, which ends the episode."""

    MOVES = np.array([(-1, 0), (0, 1), (1, 0), (0, -1)])

    def __init__(self, rng, n):
        from gymnax.environments.misc.rooms import four_rooms_map

        self.rng = rng
        rows = four_rooms_map.split("\n")[1:]
        self.open = np.array([[c == " " for c in row] for row in rows])
        self.y, self.x = np.full(n, 4), np.full(n, 1)

    def reset(self, mask):
        self.y[mask], self.x[mask] = 4, 1

    def step(self, action):
        n = action.shape[0]
        random = self.rng.random(n) < 4.0 / 9.0
        action = np.where(random, self.rng.integers(0, 4, n), action)
        y, x = self.y + self.MOVES[action, 0], self.x + self.MOVES[action, 1]
        ok = self.open[y, x]
        self.y, self.x = np.where(ok, y, self.y), np.where(ok, x, self.x)
        at_goal = (self.y == 8) & (self.x == 9)
        return at_goal.astype(np.float32), at_goal

    def features(self):
        return self.y * 13 + self.x


class DeepSea:
    """gymnax's deterministic DeepSea (8x8, its fixed action mapping)."""

    def __init__(self, rng, n, size=8):
        import jax
        from gymnax.environments.bsuite.deep_sea import DeepSea as GymnaxDeepSea

        with jax.default_device(jax.devices("cpu")[0]):
            self.mapping = np.asarray(GymnaxDeepSea(size).action_mapping)
        self.size = size
        self.row, self.col = np.zeros(n, np.int64), np.zeros(n, np.int64)

    def reset(self, mask):
        self.row[mask], self.col[mask] = 0, 0

    def step(self, action):
        size = self.size
        right = action == self.mapping[np.minimum(self.row, size - 1), self.col]
        reward = (self.col == size - 1) & right
        reward = reward - right * 0.01 / size
        self.col = np.clip(np.where(right, self.col + 1, self.col - 1), 0, size - 1)
        self.row = self.row + 1
        return reward, self.row == size

    def features(self):
        return self.row * self.size + self.col


class Catch:
    """gymnax's Catch (10x5): the ball falls a row a step from a random column."""

    def __init__(self, rng, n):
        self.rng = rng
        self.ball_x, self.ball_y = np.zeros(n, np.int64), np.zeros(n, np.int64)
        self.paddle = np.zeros(n, np.int64)
        self.reset(np.ones(n, bool))

    def reset(self, mask):
        self.ball_x[mask] = self.rng.integers(0, 5, mask.sum())
        self.ball_y[mask], self.paddle[mask] = 0, 2

    def step(self, action):
        self.paddle = np.clip(self.paddle + action - 1, 0, 4)
        self.ball_y = self.ball_y + 1
        done = self.ball_y == 9
        reward = np.where(done, np.where(self.paddle == self.ball_x, 1.0, -1.0), 0.0)
        return reward, done

    def features(self):
        return (self.ball_y * 5 + self.ball_x) * 5 + self.paddle


class UmbrellaChain:
    """gymnax's UmbrellaChain (length 10): the first action takes the umbrella
    or not; the last step pays +1 if that matched the need, else -1; the steps
    between pay a random +-1."""

    def __init__(self, rng, n):
        self.rng = rng
        self.need, self.has = np.zeros(n, np.int64), np.zeros(n, np.int64)
        self.time = np.zeros(n, np.int64)
        self.reset(np.ones(n, bool))

    def reset(self, mask):
        self.need[mask] = self.rng.integers(0, 2, mask.sum())
        self.has[mask] = self.rng.integers(0, 2, mask.sum())
        self.time[mask] = 0

    def step(self, action):
        self.has = np.where(self.time == 0, action, self.has)
        self.time = self.time + 1
        full = self.time == 10
        noise = 2.0 * self.rng.integers(0, 2, action.shape[0]) - 1.0
        reward = np.where(full, np.where(self.has == self.need, 1.0, -1.0), noise)
        return reward, full

    def features(self):
        return (self.time * 2 + self.need) * 2 + self.has


class DiscountingChain:
    """gymnax's DiscountingChain: the first action picks a chain whose reward
    (1.1 for chain 0, else 1) arrives after 1, 3, 10, 30 or 100 steps."""

    DELAY = np.array([1, 3, 10, 30, 100])
    PAY = np.array([1.1, 1.0, 1.0, 1.0, 1.0])

    def __init__(self, rng, n):
        self.context, self.time = np.full(n, -1), np.zeros(n, np.int64)

    def reset(self, mask):
        self.context[mask], self.time[mask] = -1, 0

    def step(self, action):
        self.context = np.where(self.time == 0, action, self.context)
        self.time = self.time + 1
        paid = self.time == self.DELAY[self.context]
        return np.where(paid, self.PAY[self.context], 0.0), np.zeros(paid.shape, bool)

    def features(self):
        return (self.context + 1) * 101 + np.minimum(self.time, 100)


class BernoulliBandit:
    """gymnax's two-armed Bernoulli bandit (0.1 and 0.9, drawn at each reset)."""

    def __init__(self, rng, n):
        self.rng = rng
        self.p0 = np.zeros(n)
        self.time = np.zeros(n, np.int64)
        self.last_action, self.last_reward = (
            np.zeros(n, np.int64),
            np.zeros(n, np.int64),
        )
        self.reset(np.ones(n, bool))

    def reset(self, mask):
        self.p0[mask] = np.where(self.rng.random(mask.sum()) < 0.5, 0.1, 0.9)
        self.time[mask], self.last_action[mask], self.last_reward[mask] = 0, 0, 0

    def step(self, action):
        p = np.where(action == 0, self.p0, 1.0 - self.p0)
        reward = (self.rng.random(action.shape[0]) < p).astype(np.int64)
        self.time, self.last_action, self.last_reward = self.time + 1, action, reward
        return reward.astype(np.float32), np.zeros(action.shape, bool)

    def features(self):
        return np.where(self.time == 0, 0, 1 + 2 * self.last_action + self.last_reward)


class GaussianBandit:
    """gymnax's Gaussian bandit: arm 0 pays 0, arm 1 pays mu + 0.1 N(0, 1),
    mu ~ N(-1, 1) drawn at each reset."""

    def __init__(self, rng, n):
        self.rng = rng
        self.mu = np.zeros(n)
        self.time = np.zeros(n, np.int64)
        self.last_action, self.last_reward = np.zeros(n, np.int64), np.zeros(n)
        self.reset(np.ones(n, bool))

    def reset(self, mask):
        self.mu[mask] = -1.0 + self.rng.standard_normal(mask.sum())
        self.time[mask], self.last_action[mask], self.last_reward[mask] = 0, 0, 0.0

    def step(self, action):
        pull = self.mu + 0.1 * self.rng.standard_normal(action.shape[0])
        reward = np.where(action == 0, 0.0, pull)
        self.time, self.last_action, self.last_reward = self.time + 1, action, reward
        return reward, np.zeros(action.shape, bool)

    def features(self):
        arm1 = 2 + (self.last_reward > 0)
        return np.where(self.time == 0, 0, np.where(self.last_action == 0, 1, arm1))


class FiniteTask:
    """Any finite task qjax steps as a table of outcomes (``FiniteEnv``: Taxi,
    Sutton & Barto's grids and mazes, ``from_mdp`` tasks), read from its
    adapter's parameters rather than written out again.

    The table is the one qjax samples (``qjax/envs/_finite_env.py``): from
    row ``s`` under ``a`` in phase ``p`` the ``k``-th outcome has cumulative
    probability ``cumulative[p, s, a, k]`` and leads to ``next_row``, paying
    ``reward`` (Gymnasium's own per-outcome reward for toy text, the MDP's
    ``rewards[s, a, s']`` for ``from_mdp``) and ending the episode where
    ``done``. One uniform number per seed and step picks the first outcome
    whose cumulative probability exceeds it (clipped to the last used one);
    a start is drawn from ``initial`` the same way. A table with several
    phases (the blocking and shortcut mazes' walls) uses phase ``p`` from
    step ``phase_starts[p]`` of the episode on, counted from its reset as
    qjax's environment state counts ``time``. ``legal`` is the bool
    ``(S, A)`` legal-action table (``qjax.envs.legal_action_table``), or None.
    """

    def __init__(self, rng, n, adapter):
        import qjax

        params = adapter.params
        self.rng = rng
        self.cumulative = np.asarray(params.cumulative, np.float32)
        self.last = np.asarray(params.last, np.int64)
        self.next_row = np.asarray(params.next_row, np.int64)
        self.reward = np.asarray(params.reward, np.float32)
        self.done = np.asarray(params.done, bool)
        self.initial = np.asarray(params.initial, np.float32)
        self.phase_starts = np.asarray(params.phase_starts, np.int64)
        self.legal = qjax.envs.legal_action_table(adapter)
        self.row = np.zeros(n, np.int64)
        self.time = np.zeros(n, np.int64)  # steps since the episode's reset
        self.reset(np.ones(n, bool))

    def reset(self, mask):
        u = self.rng.random(int(mask.sum()), dtype=np.float32)
        start = np.searchsorted(self.initial, u, side="right")
        self.row[mask] = np.minimum(start, self.initial.shape[0] - 1)
        self.time[mask] = 0

    def step(self, action):
        if self.phase_starts.shape[0] > 1:
            phase = (self.time[:, None] >= self.phase_starts).sum(1) - 1
        else:
            phase = 0
        at = (phase, self.row, action)
        u = self.rng.random(action.shape[0], dtype=np.float32)
        k = (self.cumulative[at] <= u[:, None]).sum(1)
        at = (*at, np.minimum(k, self.last[at]))
        self.row = self.next_row[at]
        self.time = self.time + 1
        return self.reward[at], self.done[at]

    def features(self):
        return self.row


def make_task(env_id: str, rng: np.random.Generator, n: int, config=None):
    """The NumPy stepper of a built-in task, for ``n`` seeds.

    The hand-written steppers first; then any task qjax steps as a finite
    table (:class:`FiniteTask`, read from ``config.env``).

    Raises:
      ValueError: for a task with neither (the message says why).
    """
    if env_id in ("CartPole-v0", "CartPole-v1"):
        return CartPole(rng, n)
    if env_id == "MountainCar-v0":
        return MountainCar(rng, n)
    if env_id in ("MountainCarContinuous-v0", "Pendulum-v1"):
        low, high = config.env.continuous_action
        values = np.linspace(low, high, config.num_actions)
        if env_id == "Pendulum-v1":
            return Pendulum(rng, n, values)
        return MountainCar(rng, n, forces=values)
    if env_id == "Acrobot-v1":
        return Acrobot(rng, n)
    if env_id in ("FrozenLake-v1", "FrozenLake-misc"):
        return FrozenLake(rng, n, FROZEN_LAKE_MAPS["4x4"])
    if env_id == "FrozenLake8x8-v1":
        return FrozenLake(rng, n, FROZEN_LAKE_MAPS["8x8"])
    tasks = {
        "CliffWalking-v1": CliffWalking,
        "Blackjack-v1": Blackjack,
        "FourRooms-misc": FourRooms,
        "DeepSea-bsuite": DeepSea,
        "Catch-bsuite": Catch,
        "UmbrellaChain-bsuite": UmbrellaChain,
        "DiscountingChain-bsuite": DiscountingChain,
        "BernoulliBandit-misc": BernoulliBandit,
        "GaussianBandit-misc": GaussianBandit,
    }
    if env_id in tasks:
        return tasks[env_id](rng, n)
    if config is None:
        import qjax

        config = qjax.Config(env_id=env_id)
    adapter = config.env
    if type(adapter.env).__name__ == "FiniteEnv":
        return FiniteTask(rng, n, adapter)
    raise ValueError(
        f"no NumPy stepper for env_id={env_id!r}: it has no hand-written one and"
        f" qjax does not step it as a finite table ({type(adapter.env).__name__})"
    )


# --- the learner ---------------------------------------------------------------------


def bucket_rows(features, buckets, low, high):
    """The article's bucketize on float32 features ``(n, d)``, flattened to rows.

    ``round(float32(scaling) * x - float32(offset))`` inside the bounds, the
    end buckets outside them ("Balancing CartPole with Machine Learning").
    """
    row = np.zeros(features.shape[0], np.int64)
    for i, n in enumerate(buckets):
        x = features[:, i]
        index = np.zeros(x.shape, np.int64)
        if n > 1:
            width = high[i] - low[i]
            scaling = np.float32((n - 1) / width)
            offset = np.float32((n - 1) * low[i] / width)
            inside = np.clip(np.rint(scaling * x - offset), 0, n - 1).astype(np.int64)
            index = np.where(
                x <= np.float32(low[i]),
                0,
                np.where(x >= np.float32(high[i]), n - 1, inside),
            )
        row = row * n + index
    return row


def learn(
    env_id: str,
    num_seeds: int,
    *,
    max_episodes: int | None = None,
    max_seconds: float | None = None,
    algorithm: str = "q_learning",
    seed: int = 0,
) -> dict:
    """Learns ``env_id`` with its qjax defaults over ``num_seeds`` seeds at once.

    The TD rules are Sutton & Barto's (2nd ed.): Q-learning (6.5), Sarsa
    (6.4: the next action is chosen before the update, then taken), Expected
    Sarsa (6.6: the epsilon-greedy policy's expectation at the next state) and
    Double Q-learning (6.7: two tables, acting on their sum, a fair coin picks
    the table each step updates).

    Args:
      env_id: a built-in qjax task id.
      num_seeds: seeds (lanes of every array).
      max_episodes: a cap on the episodes per seed (default: the Config's).
      max_seconds: stop once the loop has run this long (a rate needs no more).
      algorithm: ``q_learning``, ``sarsa``, ``expected_sarsa`` or
        ``double_q_learning``.
      seed: seeds the one NumPy generator.

    Returns:
      A dict with ``transitions`` (taken by seeds still training),
      ``run_s`` (the loop's wall time, setup excluded), ``transitions_per_s``,
      the mean return and length of each seed's first and last ten episodes,
      and the fraction of seeds that met the streak rule.
    """
    import qjax

    fields = {"env_id": env_id}
    if max_episodes is not None:
        fields["max_episodes"] = max_episodes
    config = qjax.Config(**fields)
    if algorithm not in ("q_learning", "sarsa", "expected_sarsa", "double_q_learning"):
        raise ValueError(f"learn: algorithm={algorithm!r} is not one of the four")
    rng = np.random.default_rng(seed)
    task = make_task(env_id, rng, num_seeds, config)
    n, actions = num_seeds, config.num_actions
    episodes = config.max_episodes
    explore = np.asarray(config.explore_rates, np.float32)
    rates = np.asarray(config.learning_rates, np.float32)
    limit = config.env.time_limit or (1 << 62)
    box = bool(config.obs_low)
    low, high = config.obs_low, config.obs_high
    discount = np.float32(config.discount)
    textbook = config.bootstrap == "textbook"
    random_ties = config.tie_break == "random"
    streak_to_end = config.streak_to_end
    solved_time, streak_return = config.solved_time, config.streak_return

    def rows():
        features = task.features()
        if box:
            return bucket_rows(features, config.buckets, low, high)
        return np.asarray(features, np.int64)

    # One table, or Double Q's two: tables[k, seed, row, action].
    num_tables = 2 if algorithm == "double_q_learning" else 1
    tables = np.zeros((num_tables, n, config.num_states, actions), np.float32)
    lanes = np.arange(n)
    t = np.zeros(n, np.int64)
    episode = np.zeros(n, np.int64)
    streak = np.zeros(n, np.int64)
    ret = np.zeros(n, np.float64)
    active = np.ones(n, bool)
    solved = np.zeros(n, bool)
    sums = {k: np.zeros(episodes) for k in ("return", "length", "count")}
    row = rows()
    next_action = np.zeros(n, np.int64)  # Sarsa's, chosen last step
    transitions = 0
    # The legal actions of each row (Taxi's action_mask), or None: all. As
    # qjax's policies (qjax/algorithms/_policy.py): exploration draws among the
    # legal actions, greedy max/argmax range over them, and a row with none
    # bootstraps 0.
    legal = getattr(task, "legal", None)
    if legal is not None:  # each row's legal actions first, and how many
        legal_first = np.argsort(~legal, 1, kind="stable")
        legal_count = np.maximum(legal.sum(1), 1)

    def greedy(values, ok=None):
        if ok is not None:
            values = np.where(ok, values, -np.inf)
        if random_ties:
            best = values == values.max(1, keepdims=True)
            if ok is not None:
                best &= ok
            return np.argmax(np.where(best, rng.random((n, actions)), -1.0), 1)
        return np.argmax(values, 1)

    def choose(at, epsilon):
        values = tables[0, lanes, at]
        if num_tables == 2:
            values = values + tables[1, lanes, at]
        explores = rng.random(n) < epsilon
        if legal is None:
            return np.where(explores, rng.integers(0, actions, n), greedy(values))
        # The k-th legal action, k uniform among the row's legal ones.
        drawn = legal_first[at, rng.integers(0, legal_count[at])]
        return np.where(explores, drawn, greedy(values, legal[at]))

    start = time.perf_counter()
    stop_at = start + (max_seconds if max_seconds is not None else float("inf"))
    while time.perf_counter() < stop_at:
        epsilon = explore[episode]
        action = choose(row, epsilon)
        if algorithm == "sarsa":
            action = np.where(t == 0, action, next_action)
        reward, terminated = task.step(action)
        t += 1
        next_row = rows()
        gamma = np.where(terminated, np.float32(0), discount) if textbook else discount
        if num_tables == 2:
            which = rng.integers(0, 2, n)
            table, other = tables[which, lanes], tables[1 - which, lanes]
        else:  # a view: the single table indexed as plainly as it can be
            table = tables[0]
        values_t = table[lanes, next_row]
        ok_t = None if legal is None else legal[next_row]
        if algorithm == "q_learning" and ok_t is None:
            bootstrap = values_t.max(1)
        elif algorithm == "q_learning":
            bootstrap = np.where(ok_t, values_t, -np.inf).max(1)
            bootstrap = np.where(ok_t.any(1), bootstrap, np.float32(0))
        elif algorithm == "sarsa":
            next_action = choose(next_row, epsilon)
            bootstrap = values_t[lanes, next_action]
        elif algorithm == "expected_sarsa" and ok_t is None:
            best = values_t == values_t.max(1, keepdims=True)
            if not random_ties:  # all the greedy mass on the first maximizer
                best = np.arange(actions) == np.argmax(values_t, 1)[:, None]
            probs = epsilon[:, None] / actions + (1 - epsilon[:, None]) * best / (
                best.sum(1, keepdims=True)
            )
            bootstrap = (probs * values_t).sum(1, dtype=np.float32)
        elif algorithm == "expected_sarsa":  # epsilon / L on the L legal actions
            masked = np.where(ok_t, values_t, -np.inf)
            best = (masked == masked.max(1, keepdims=True)) & ok_t
            if not random_ties:
                best = np.arange(actions) == np.argmax(masked, 1)[:, None]
            count = np.maximum(ok_t.sum(1, keepdims=True), 1)
            probs = np.where(ok_t, epsilon[:, None] / count, 0) + (
                1 - epsilon[:, None]
            ) * best / np.maximum(best.sum(1, keepdims=True), 1)
            bootstrap = (probs * values_t).sum(1, dtype=np.float32)
        else:  # Double Q: the other table evaluates this one's greedy action
            bootstrap = other[lanes, next_row, greedy(values_t, ok_t)]
            if ok_t is not None:
                bootstrap = np.where(ok_t.any(1), bootstrap, np.float32(0))
        target = reward.astype(np.float32) + gamma * bootstrap
        old = table[lanes, row, action]
        lr = np.where(active, rates[episode], np.float32(0))
        if num_tables == 2:
            tables[which, lanes, row, action] = old + lr * (target - old)
        else:
            table[lanes, row, action] = old + lr * (target - old)
        transitions += int(active.sum())
        ret += reward

        done = terminated | (t >= limit)
        over = done | (t >= config.max_time_steps)
        ended = over & active
        if streak_return is None:
            counts = t - 1 >= solved_time
        else:
            counts = ret >= streak_return
        streak = np.where(ended & done, np.where(counts, streak + 1, 0), streak)
        if ended.any():
            at = episode[ended]
            sums["return"] += np.bincount(at, ret[ended], episodes)
            sums["length"] += np.bincount(at, t[ended], episodes)
            sums["count"] += np.bincount(at, None, episodes)
            episode = episode + ended
            met = streak > streak_to_end if streak_to_end is not None else False
            solved |= ended & met
            active &= ~(ended & ((episode >= episodes) | met))
            if not active.any():
                break
            episode = np.minimum(episode, episodes - 1)
            task.reset(over)
            t[over], ret[over] = 0, 0.0
            next_row = rows()
        row = next_row
    run = time.perf_counter() - start

    count = np.maximum(sums["count"], 1)
    ran = np.flatnonzero(sums["count"])
    first, last = ran[:10], ran[-10:]

    def mean(key, which):
        return float((sums[key][which] / count[which]).mean())

    return {
        "env_id": env_id,
        "algorithm": algorithm,
        "num_seeds": num_seeds,
        "max_episodes": episodes,
        "transitions": transitions,
        "run_s": run,
        "transitions_per_s": transitions / run,
        "first_episodes_return": mean("return", first),
        "last_episodes_return": mean("return", last),
        "first_episodes_length": mean("length", first),
        "last_episodes_length": mean("length", last),
        "solved": float(solved.mean()),
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("env_id")
    parser.add_argument("--seeds", type=int, default=64)
    parser.add_argument("--max-episodes", type=int, default=None)
    parser.add_argument("--algorithm", default="q_learning")
    args = parser.parse_args(argv)
    out = learn(
        args.env_id,
        args.seeds,
        max_episodes=args.max_episodes,
        algorithm=args.algorithm,
    )
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

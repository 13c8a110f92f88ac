"""gymnax's misc and bsuite tasks that a table can hold, each with a documented row.

* ``FourRooms-misc`` (Sutton, Precup & Singh, 1999): the 13x13 map of four
  rooms, start (4, 1) and goal (8, 9) fixed (gymnax's defaults). The row is
  the agent's cell ``y * 13 + x`` from gymnax's state's ``pos`` (169 rows, the
  walls' never visited; the observation repeats the fixed goal). Stochastic: with
  probability 1/3 * 4/3 a uniformly random action replaces the chosen one.
  Reward 1 at the goal, which ends the episode; 500-step limit (gymnax's).
* ``DeepSea-bsuite`` (Osband et al., 2019): an 8x8 grid descended one row
  per step, so every episode lasts 8 steps. The observation is a one-hot
  image; the row is ``row * 8 + column`` of gymnax's state (its row reaches
  8 when the episode ends: 9 * 8 = 72 rows). gymnax's defaults: deterministic
  moves and rewards, a fixed per-cell action mapping (from key 0); +1 for
  "right" at the bottom-right cell, a cost of 0.01 / 8 for each "right".
* ``Catch-bsuite``: a ball falls down a 10x5 board, one row per step, from a
  random column (stochastic at reset); the paddle on the bottom row moves
  left, stays or moves right. The observation is an image; the row is
  ``(ball_y * 5 + ball_x) * 5 + paddle_x`` from ``env_state`` (250 rows).
  Reward +1 for a catch, -1 for a miss, when the ball reaches the bottom row,
  which ends the episode (9 steps).
* ``UmbrellaChain-bsuite``: the first action (take the umbrella or not)
  decides the +1/-1 at the end of a 10-step chain; the steps between pay a
  random +-1 (a stochastic distraction). The observation shows ``need`` and
  ``has`` umbrella and the time left: the row is ``(time * 2 + need) * 2 +
  has`` from those (11 * 4 = 44 rows).
* ``DiscountingChain-bsuite``: the first action picks a chain whose single
  reward arrives after 1, 3, 10, 30 or 100 steps (chain 0's is 1.1, the
  others' 1); deterministic, never terminates, truncated at 100 steps. The
  observation shows the chosen chain (-1 before the choice) and the time: the
  row is ``(context + 1) * 101 + time`` (6 * 101 = 606 rows).
* FourRooms and DeepSea step from their exact models
  (:func:`four_rooms_model`, :func:`deep_sea_model`, tabulated from gymnax's
  own step when the task is built; ``_finite.stepped_from_model``): one
  uniform draw against a row of cumulative probabilities, where gymnax's
  step splits its key and draws Threefry values every transition. The rows
  above are the model's states; the environment state is a ``FiniteState``.
  The same distributions from every row (``tests/exact/test_mdp.py`` samples
  gymnax's own step against the models); DeepSea, deterministic with one
  start, draws nothing, so its runs are gymnax's bit for bit.
* ``BernoulliBandit-misc`` (Wang et al., 2017): two arms paying 1 with
  probability 0.1 and 0.9, which is which drawn at every reset, for 100
  pulls. A table cannot see the draw, but the observation shows the last
  action and reward: the row is 0 at the first pull and ``1 + 2 * last_action
  + last_reward`` after (5 rows), so a table can learn win-stay, lose-shift.
* ``GaussianBandit-misc``: arm 0 pays 0, arm 1 pays ``mu + 0.1 noise`` with
  ``mu ~ N(-1, 1)`` drawn at every reset, for 100 pulls. The row is 0 at the
  first pull, 1 after pulling arm 0, 2 after arm 1 paid at most 0 and 3 after
  it paid more (4 rows): try arm 1 once, keep it if it paid.

Refused in ``_builtin``: ``MemoryChain-bsuite`` (its context is shown only
once; a table has no memory) and ``SimpleBandit-bsuite`` (gymnax reshuffles
the arms at every one-pull episode, so no arm is better on average).

The settings that learn each task are the learner's, in one table
(``qjax/_defaults.py``); ``benchmarks/defaults.py`` measures what they reach,
and the README shows its figures.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from qjax.envs._adapter import Discrete, EnvAdapter
from qjax.envs._finite import stepped_from_model
from qjax.envs._from_gymnax import from_gymnax
from qjax.envs._grids import grid_map
from qjax.envs._gymnax import import_gymnax
from qjax.envs._tabulate import tabulate

# --- FourRooms -----------------------------------------------------------------

_ROOMS = 13


def _four_rooms_row(obs, env_state) -> jax.Array:
    del obs
    pos = jnp.asarray(env_state.pos, jnp.int32)
    return pos[0] * _ROOMS + pos[1]


def four_rooms_model(adapter: EnvAdapter):
    """FourRooms' exact MDP, from gymnax's step with the random action off.

    gymnax replaces the chosen action, with probability ``fail_prob * 4/3``,
    by one drawn uniformly from all four (the chosen one included); the moves
    are gymnax's, stepped from every open cell with ``fail_prob=0``. Walls
    cannot be stood in (marked terminal); the goal ends the episode. Needs
    gymnax's fixed start and goal (``resample_init_pos`` and
    ``resample_goal_pos`` off).
    """
    import numpy as np

    import_gymnax()
    from gymnax.environments.misc.rooms import EnvState

    env, params = adapter.env, adapter.params
    if params.resample_init_pos or params.resample_goal_pos:
        raise ValueError(
            f"{adapter.env_id}: no finite model with a start or goal drawn at each"
            " reset (resample_init_pos/resample_goal_pos)"
        )
    cells = np.argwhere(np.asarray(env.env_map))
    count = len(cells)
    states = EnvState(
        pos=jnp.asarray(cells, jnp.int32),
        goal=jnp.broadcast_to(jnp.asarray(env.goal_fixed, jnp.int32), (count, 2)),
        time=jnp.zeros(count, jnp.int32),
    )
    exact = params.replace(fail_prob=0.0)

    def step(key, state, action):
        _, state, reward, done, _ = env.step_env(key, state, action, exact)
        return _four_rooms_row(None, state), reward, done

    actions = adapter.num_actions
    slip = min(1.0, float(params.fail_prob) * 4 / 3)
    mix = (1.0 - slip) * np.eye(actions) + slip / actions
    initial = np.zeros(_ROOMS * _ROOMS)
    start = np.asarray(env.pos_fixed)
    initial[start[0] * _ROOMS + start[1]] = 1.0
    return tabulate(
        step,
        states,
        cells[:, 0] * _ROOMS + cells[:, 1],
        num_states=_ROOMS * _ROOMS,
        num_actions=actions,
        initial=initial,
        action_mix=mix,
        where=adapter.env_id,
    )


def _four_rooms_tiles(env_map, goal: tuple[int, int]) -> tuple[str, ...]:
    """The rooms' map: floor where ``env_map`` is open, walls elsewhere, the goal."""
    import numpy as np

    tiles = np.where(np.asarray(env_map, bool), ".", "#")
    tiles[goal] = "G"
    return tuple("".join(row) for row in tiles)


def four_rooms() -> EnvAdapter:
    """``FourRooms-misc``, stepped from its model (:func:`four_rooms_model`)."""
    return stepped_from_model(four_rooms_on_gymnax())


def four_rooms_on_gymnax() -> EnvAdapter:
    """``FourRooms-misc`` stepped through gymnax's own step: its model's
    source (and the tests' peer)."""
    gymnax = import_gymnax()
    import numpy as np

    env, params = gymnax.make("FourRooms-misc")
    goal = tuple(int(v) for v in np.asarray(env.goal_fixed))
    return from_gymnax(
        "FourRooms-misc",
        env,
        params,
        observe=_four_rooms_row,
        features=Discrete(_ROOMS * _ROOMS, "cell of the 13x13 map (y * 13 + x)"),
        score="success",
        terminated="the agent reached the goal",
        model=four_rooms_model,
        # env.directions: the (drow, dcol) of each action (up, right, down, left).
        drawing=grid_map(
            "four_rooms", _four_rooms_tiles(env.env_map, goal), env.directions
        ),
        description="find the goal in four rooms (13x13, slippery, 500 steps)",
    )


# --- DeepSea -------------------------------------------------------------------


def _deep_sea_row(size: int):
    def row(obs, env_state) -> jax.Array:
        del obs
        return (
            jnp.asarray(env_state.row, jnp.int32) * size
            + jnp.asarray(env_state.column, jnp.int32)
        ).reshape(())

    return row


def deep_sea_model(adapter: EnvAdapter):
    """DeepSea's exact MDP: gymnax's deterministic step from every cell.

    The states are gymnax's reset state moved to each (row, column) above
    the bottom, so the per-cell action mapping is the environment's own; the
    row below the grid (reached after ``size`` steps) ends the episode. Needs
    gymnax's default ``deterministic=True`` (tabulate checks it).
    """
    import numpy as np

    size = adapter.env.size
    cells = np.arange(size * size)

    @jax.jit  # one program: each operation run outside one compiles on its own
    def cell_states(params):
        _, start = adapter.env.reset_env(jax.random.key(0), params)
        states = jax.tree.map(
            lambda leaf: jnp.broadcast_to(leaf, (cells.size, *jnp.shape(leaf))),
            start,
        )
        return states.replace(
            row=jnp.asarray(cells // size, jnp.int32),
            column=jnp.asarray(cells % size, jnp.int32),
        )

    states = cell_states(adapter.params)
    row_of = _deep_sea_row(size)

    def step(key, state, action):
        _, state, reward, done, _ = adapter.env.step_env(
            key, state, action, adapter.params
        )
        return row_of(None, state), reward, done

    initial = np.zeros((size + 1) * size)
    initial[0] = 1.0
    return tabulate(
        step,
        states,
        cells,
        num_states=(size + 1) * size,
        num_actions=adapter.num_actions,
        initial=initial,
        where=adapter.env_id,
    )


def deep_sea() -> EnvAdapter:
    """``DeepSea-bsuite``, stepped from its model (:func:`deep_sea_model`)."""
    return stepped_from_model(deep_sea_on_gymnax())


def deep_sea_on_gymnax() -> EnvAdapter:
    """``DeepSea-bsuite`` stepped through gymnax's own step: its model's
    source (and the tests' peer)."""
    gymnax = import_gymnax()

    env, params = gymnax.make("DeepSea-bsuite")
    size = env.size
    return from_gymnax(
        "DeepSea-bsuite",
        env,
        params,
        observe=_deep_sea_row(size),
        features=Discrete((size + 1) * size, f"(row 0..{size}, column) of the grid"),
        score="return",
        terminated="the agent reached the bottom row",
        model=deep_sea_model,
        episode_steps=size,  # every episode dives one row a step
        description=f"dive to the bottom-right of a {size}x{size} deep sea (bsuite)",
    )


# --- Catch ---------------------------------------------------------------------


def _catch_row(columns: int):
    def row(obs, env_state) -> jax.Array:
        del obs
        ball_x = jnp.asarray(env_state.ball_x, jnp.int32)
        ball_y = jnp.asarray(env_state.ball_y, jnp.int32)
        paddle_x = jnp.asarray(env_state.paddle_x, jnp.int32)
        return ((ball_y * columns + ball_x) * columns + paddle_x).reshape(())

    return row


def catch() -> EnvAdapter:
    gymnax = import_gymnax()

    env, params = gymnax.make("Catch-bsuite")
    rows, columns = env.rows, env.columns
    return from_gymnax(
        "Catch-bsuite",
        env,
        params,
        observe=_catch_row(columns),
        features=Discrete(
            rows * columns * columns, "(ball row, ball column, paddle column)"
        ),
        score="return",
        terminated="the ball reached the bottom row",
        episode_steps=rows - 1,  # the ball falls one row a step
        description=f"catch a falling ball with a paddle ({rows}x{columns}, bsuite)",
    )


# --- UmbrellaChain -------------------------------------------------------------


def _umbrella_row(obs, env_state) -> jax.Array:
    del obs
    time = jnp.asarray(env_state.time, jnp.int32)
    need = jnp.asarray(env_state.need_umbrella, jnp.int32)
    has = jnp.asarray(env_state.has_umbrella, jnp.int32)
    return ((time * 2 + need) * 2 + has).reshape(())


def umbrella_chain() -> EnvAdapter:
    gymnax = import_gymnax()

    env, params = gymnax.make("UmbrellaChain-bsuite")
    length = int(params.chain_length)
    return from_gymnax(
        "UmbrellaChain-bsuite",
        env,
        params,
        observe=_umbrella_row,
        features=Discrete((length + 1) * 4, "(time, need umbrella, has umbrella)"),
        score="return",
        terminated=f"the chain ended ({length} steps)",
        episode_steps=length,
        description=f"take the umbrella if rain is coming, {length} steps ahead"
        " (bsuite)",
    )


# --- DiscountingChain ----------------------------------------------------------


def _discounting_row(limit: int):
    def row(obs, env_state) -> jax.Array:
        del obs
        context = jnp.asarray(env_state.context, jnp.int32)
        time = jnp.asarray(env_state.time, jnp.int32)
        return ((context + 1) * (limit + 1) + jnp.clip(time, 0, limit)).reshape(())

    return row


def discounting_chain() -> EnvAdapter:
    gymnax = import_gymnax()

    env, params = gymnax.make("DiscountingChain-bsuite")
    limit = int(params.max_steps_in_episode)
    return from_gymnax(
        "DiscountingChain-bsuite",
        env,
        params,
        observe=_discounting_row(limit),
        features=Discrete(
            (env.n_actions + 1) * (limit + 1), "(chosen chain + 1, time)"
        ),
        score="return",
        terminated="never (the chain ends at its time limit)",
        description="pick the chain whose delayed reward is worth most (bsuite)",
    )


# --- Bandits -------------------------------------------------------------------


def _bernoulli_row(obs, env_state) -> jax.Array:
    del obs
    first = jnp.asarray(env_state.time) == 0
    action = jnp.asarray(env_state.last_action, jnp.int32).reshape(())
    reward = jnp.asarray(env_state.last_reward, jnp.int32).reshape(())
    return jnp.where(first, 0, 1 + 2 * action + reward)


def bernoulli_bandit() -> EnvAdapter:

    import_gymnax()
    from gymnax.environments.misc.bernoulli_bandit import BernoulliBandit

    env = BernoulliBandit()
    params = env.default_params
    return from_gymnax(
        "BernoulliBandit-misc",
        env,
        params,
        observe=_bernoulli_row,
        features=Discrete(5, "first pull, or (last action, last reward)"),
        time_limit=int(params.max_steps_in_episode),
        score="return",
        terminated="never (the bandit ends at its time limit)",
        description="two Bernoulli arms (0.1 / 0.9, swapped at random each episode)",
    )


def _gaussian_row(obs, env_state) -> jax.Array:
    del obs
    first = jnp.asarray(env_state.time) == 0
    action = jnp.asarray(env_state.last_action, jnp.int32).reshape(())
    paid = jnp.asarray(env_state.last_reward).reshape(()) > 0
    return jnp.where(first, 0, jnp.where(action == 0, 1, 2 + paid.astype(jnp.int32)))


def gaussian_bandit() -> EnvAdapter:
    import_gymnax()
    from gymnax.environments.misc.gaussian_bandit import GaussianBandit

    env = GaussianBandit()
    params = env.default_params
    return from_gymnax(
        "GaussianBandit-misc",
        env,
        params,
        observe=_gaussian_row,
        features=Discrete(4, "first pull, last arm 0, arm 1 paid <= 0, paid > 0"),
        time_limit=int(params.max_steps_in_episode),
        score="return",
        terminated="never (the bandit ends at its time limit)",
        description="a safe arm (0) and a Gaussian arm (mean drawn each episode)",
    )

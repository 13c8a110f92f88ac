"""Toy text: FrozenLake (4x4, 8x8), CliffWalking and Blackjack, under Gymnasium's ids.

* ``FrozenLake-v1`` and ``FrozenLake8x8-v1``: gymnax's ``FrozenLake`` with
  Gymnasium's maps, slippery dynamics (the intended move with probability
  1/3, each perpendicular move with 1/3: a stochastic task) and time limits
  (100 and 200 steps). The row is the cell, ``row * ncol + col``. Reward 1 at
  the goal, 0 elsewhere; an episode ends in a hole or at the goal. Gymnasium's
  solve rule: an average return of 0.70 (4x4) and 0.85 (8x8) over 100
  episodes; the score is the success rate. ``FrozenLake-misc`` is gymnax's
  own registration (the 4x4 map with its defaults, the same task).
* ``CliffWalking-v1``: Gymnasium's functional JAX ``CliffWalkingFunctional``
  (the 4x12 grid of Sutton & Barto's Example 6.6, deterministic): -1 per
  step, -100 and back to the start for a step into the cliff, the episode
  ends at the goal. The row is the cell, ``row * 12 + col``. Gymnasium sets
  no time limit; qjax sets none either (``time_limit=None``) and its
  ``max_time_steps`` default bounds a training episode instead.
* ``Blackjack-v1``: Gymnasium's functional JAX ``BlackjackFunctional`` with
  Gymnasium's ``Blackjack-v1`` rules (Sutton & Barto's: ``sab=True``, no
  natural bonus; an infinite deck, a stochastic task). The observation (player
  sum, dealer's showing card, usable ace) becomes the row ``(s * 10 + (d -
  1)) * 2 + a`` with ``s = clip(player sum, 4, 22) - 4`` (22 stands for any
  bust), ``d`` in 1..10 (1 is an ace) and ``a`` the usable-ace flag: 19 * 10
  * 2 = 380 rows. An episode ends when the player sticks or busts; there is no
  time limit. Its exact model (an infinite deck over the same rows) is
  ``_blackjack_model``'s; :func:`blackjack` builds Gymnasium's other rules
  (``sab``, ``natural``).

:class:`FunctionalEnv` wraps a Gymnasium functional environment
(``gymnasium.functional.FuncEnv``: ``initial``, ``transition``,
``observation``, ``reward``, ``terminal``) as a gymnax ``Environment``: its
state is the functional state plus gymnax's ``time`` step counter. The
functional environments differ in which functions take an rng: CliffWalking's
``observation``, ``terminal`` and ``reward`` take none, Blackjack's take one
before ``params``; the wrapper reads each signature and passes the step's key
where one is taken, as Gymnasium's ``FunctionalJaxEnv`` does (one key per
step, used by ``transition`` and the others alike).
"""

from __future__ import annotations

import inspect
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np
from flax import struct
from gymnax.environments import environment, spaces

from qjax.envs._adapter import Discrete, EnvAdapter
from qjax.envs._blackjack_learner import BLACKJACK_LEARNER
from qjax.envs._blackjack_model import blackjack_mdp
from qjax.envs._from_gymnax import from_gymnax
from qjax.envs._grids import grid_map
from qjax.envs._tabulate import tabulate

# Gymnasium's standard maps (gymnasium/envs/toy_text/frozen_lake.py MAPS).
FROZEN_LAKE_MAPS = {
    "4x4": ("SFFF", "FHFH", "FFFH", "HFFG"),
    "8x8": (
        "SFFFFFFF",
        "FFFFFFFF",
        "FFFHFFFF",
        "FFFFFHFF",
        "FFFHFFFF",
        "FHHFFFHF",
        "FHFFHFHF",
        "FFFHFFFG",
    ),
}

# Blackjack's derived state: player sums 4..21 and 22 for a bust.
BLACKJACK_MIN_SUM = 4
BLACKJACK_SUMS = 19
BLACKJACK_ROWS = BLACKJACK_SUMS * 10 * 2


@struct.dataclass
class FunctionalState(environment.EnvState):
    """A functional environment's state and gymnax's step counter."""

    inner: Any


@struct.dataclass
class FunctionalParams(environment.EnvParams):
    """gymnax's parameters; the functional environment's own stay static."""

    # Only gymnax's own ``step`` reads this; qjax's adapters set their limit.
    max_steps_in_episode: int = 1_000_000


def _takes_rng(function) -> bool:
    return "rng" in inspect.signature(function).parameters


class FunctionalEnv(environment.Environment):
    """A Gymnasium functional JAX environment as a gymnax ``Environment``.

    Args:
      func_env: a ``gymnasium.functional.FuncEnv`` written in JAX.
      func_params: its parameters (static: Blackjack branches on them in
        Python), or None.
      num_actions: its number of discrete actions.
      num_states: the size of its discrete observation (for
        ``observation_space``), or None for a Box observation.
      action_shape: the shape ``transition`` wants each action in (``(1,)``
        for CliffWalking); gymnax's integer actions are reshaped to it.
      canonical: ``state -> state`` that fixes the dtypes and shapes of the
        functional state, so that ``initial`` and ``transition`` give the
        same pytree (a loop carry must keep one type).
      name: the id reported by ``name``.
    """

    def __init__(
        self,
        func_env: Any,
        func_params: Any,
        *,
        num_actions: int,
        num_states: int | None,
        action_shape: tuple[int, ...] = (),
        canonical=lambda state: state,
        name: str = "functional",
    ):
        super().__init__()
        self.func_env = func_env
        self.func_params = func_params
        self.n_actions = num_actions
        self.num_states = num_states
        self.action_shape = action_shape
        self.canonical = canonical
        self._name = name
        self._rng = {
            fn: _takes_rng(getattr(func_env, fn))
            for fn in ("observation", "terminal", "reward")
        }

    def _call(self, fn: str, *args, key):
        function = getattr(self.func_env, fn)
        if self._rng[fn]:
            return function(*args, key, params=self.func_params)
        return function(*args, params=self.func_params)

    @property
    def default_params(self) -> FunctionalParams:
        return FunctionalParams()

    @property
    def name(self) -> str:
        return self._name

    @property
    def num_actions(self) -> int:
        return self.n_actions

    def reset_env(self, key, params):
        del params
        inner = self.canonical(self.func_env.initial(key, params=self.func_params))
        obs = self._call("observation", inner, key=key)
        return obs, FunctionalState(time=jnp.int32(0), inner=inner)

    def step_env(self, key, state, action, params):
        del params
        action = jnp.asarray(action, jnp.int32).reshape(self.action_shape)
        inner = self.canonical(
            self.func_env.transition(state.inner, action, key, params=self.func_params)
        )
        obs = self._call("observation", inner, key=key)
        reward = self._call("reward", state.inner, action, inner, key=key)
        terminated = self._call("terminal", inner, key=key)
        reward = jnp.asarray(reward, jnp.float32).reshape(())
        terminated = jnp.asarray(terminated, jnp.bool_).reshape(())
        next_state = FunctionalState(time=state.time + 1, inner=inner)
        return obs, next_state, reward, terminated, {}

    def is_terminated(self, state, params):
        del params
        key = jax.random.key(0)
        return jnp.asarray(self._call("terminal", state.inner, key=key), jnp.bool_)

    def action_space(self, params=None) -> spaces.Discrete:
        return spaces.Discrete(self.n_actions)

    def observation_space(self, params) -> spaces.Space:
        if self.num_states is not None:
            return spaces.Discrete(self.num_states)
        return spaces.Box(0, 32, (3,), jnp.int32)


# --- FrozenLake --------------------------------------------------------------


def _frozen_lake_moves() -> tuple[tuple[int, int], ...]:
    """The ``(drow, dcol)`` of each action, read from gymnax's FrozenLake itself.

    Each action is stepped once from the centre of a 3x3 lake without slips,
    with the environment's public ``step_env``; where the agent lands is the
    move (0 left, 1 down, 2 right, 3 up; a slip turns it by 90 degrees).
    """
    from gymnax.environments.misc.frozen_lake import EnvState, FrozenLake

    lake = FrozenLake(desc=("FFF", "FSF", "FFG"), is_slippery=False)
    centre = EnvState(position=jnp.int32(4), time=jnp.int32(0))
    moves = []
    for action in range(lake.num_actions):
        _, state, _, _, _ = lake.step_env(
            jax.random.key(0), centre, jnp.int32(action), lake.default_params
        )
        row, col = divmod(int(state.position), lake.ncol)
        moves.append((row - 1, col - 1))
    return tuple(moves)


def frozen_lake_model(adapter: EnvAdapter):
    """FrozenLake's exact MDP, from gymnax's own step with the slip turned off.

    A slippery step executes the chosen action with probability
    ``success_rate`` and each perpendicular one with half the rest (gymnax's
    ``_transition_action``); the moves and rewards are gymnax's, stepped from
    every cell. The goal and the holes are terminal.
    """
    from gymnax.environments.misc.frozen_lake import EnvState, FrozenLake

    env = adapter.env
    tiles = np.asarray(env.desc)
    desc = ["".join("SFHG"[int(t)] for t in row) for row in tiles]
    twin = FrozenLake(
        desc=desc,
        is_slippery=False,
        reward_schedule=tuple(float(r) for r in np.asarray(env.reward_schedule)),
    )
    n = env.n_states
    states = EnvState(
        position=jnp.arange(n, dtype=jnp.int32), time=jnp.zeros(n, jnp.int32)
    )

    def step(key, state, action):
        obs, _, reward, done, _ = twin.step_env(key, state, action, adapter.params)
        return obs, reward, done

    actions = env.num_actions
    if env.is_slippery:
        intended = env.success_rate
        mix = intended * np.eye(actions)
        for offset in (-1, 1):
            mix += (1.0 - intended) / 2 * np.roll(np.eye(actions), offset, axis=1)
    else:
        mix = None
    initial = (tiles.reshape(-1) == 0).astype(np.float64)  # the start tile
    return tabulate(
        step,
        states,
        np.arange(n),
        num_states=n,
        num_actions=actions,
        initial=initial,
        action_mix=mix,
        where=adapter.env_id,
    )


def frozen_lake(
    env_id: str = "FrozenLake-v1", map_name: str = "4x4", threshold: float = 0.70
) -> EnvAdapter:
    from gymnax.environments.misc.frozen_lake import FrozenLake

    desc = FROZEN_LAKE_MAPS[map_name]
    env = FrozenLake(desc=desc, is_slippery=True)
    # Gymnasium's registrations: 100 steps (4x4) and 200 steps (8x8).
    limit = 200 if map_name == "8x8" else 100
    params = env.default_params.replace(max_steps_in_episode=limit)
    size = len(desc)
    return from_gymnax(
        env_id,
        env,
        params,
        threshold=threshold,
        score="success",
        terminated="the agent fell into a hole or reached the goal",
        model=frozen_lake_model,
        drawing=grid_map("frozen_lake", desc, _frozen_lake_moves()),
        # Random episodes last 7.8 steps on 4x4 (a hole is near) and 32 on
        # 8x8, which is long (tests/envs/test_registry.py measures both).
        episode_steps=7.8 if map_name == "4x4" else None,
        description=f"cross a slippery {size}x{size} frozen lake to the goal"
        f" ({limit} steps, solved at {threshold:g})",
    )


def frozen_lake_misc() -> EnvAdapter:
    import gymnax

    env, params = gymnax.make("FrozenLake-misc")
    desc = FROZEN_LAKE_MAPS["4x4"]
    return from_gymnax(
        "FrozenLake-misc",
        env,
        params,
        threshold=0.70,
        score="success",
        terminated="the agent fell into a hole or reached the goal",
        model=frozen_lake_model,
        drawing=grid_map("frozen_lake", desc, _frozen_lake_moves()),
        episode_steps=7.8,
        description="gymnax's FrozenLake (slippery 4x4, 100 steps)",
    )


# --- CliffWalking ------------------------------------------------------------


def _cliff_canonical(state):
    # transition() returns fallen of shape (1,) and an int32 last action;
    # initial() returns Python values: make both the same pytree.
    return state._replace(
        player_position=jnp.asarray(state.player_position, jnp.int32).reshape(2),
        last_action=jnp.asarray(state.last_action, jnp.int32).reshape(()),
        fallen=jnp.asarray(state.fallen, jnp.bool_).reshape(1),
    )


# The (drow, dcol) of each action, as CliffWalkingFunctional.transition moves
# the player: 0 up, 1 right, 2 down, 3 left (Gymnasium writes the moves inline,
# with no table to read; tests/rendering/test_policy_map.py checks this one
# against its transition).
CLIFF_WALKING_MOVES = ((-1, 0), (0, 1), (1, 0), (0, -1))
# Its 4x12 map: the start and the goal at the ends of the bottom row, the
# cliff between them.
CLIFF_WALKING_TILES = ("." * 12,) * 3 + ("S" + "C" * 10 + "G",)


def _cell(obs, env_state) -> jax.Array:
    del env_state
    return jnp.asarray(obs, jnp.int32).reshape(())


def cliff_walking_model(adapter: EnvAdapter):
    """CliffWalking's exact MDP, from Gymnasium's functional step.

    Deterministic: every standable cell (the top three rows and the start) is
    stepped with every action through the adapter; the cliff's cells can
    never be stood in (a step into the cliff returns to the start with -100)
    and, like the goal, are marked terminal.
    """
    from gymnasium.envs.tabular.cliffwalking import EnvState as CliffState

    rows = np.arange(3 * 12 + 1)  # the top three rows, then the start (3, 0)
    inner = CliffState(
        player_position=jnp.asarray(np.stack(np.divmod(rows, 12), 1), jnp.int32),
        last_action=jnp.zeros(rows.size, jnp.int32),
        fallen=jnp.zeros((rows.size, 1), jnp.bool_),
    )
    states = FunctionalState(time=jnp.zeros(rows.size, jnp.int32), inner=inner)

    def step(key, state, action):
        row, _, reward, done, _ = adapter.step(key, state, action, adapter.num_actions)
        return row, reward, done

    initial = np.zeros(48)
    initial[36] = 1.0
    return tabulate(
        step,
        states,
        rows,
        num_states=48,
        num_actions=adapter.num_actions,
        initial=initial,
        where=adapter.env_id,
    )


def cliff_walking() -> EnvAdapter:
    from gymnasium.envs.tabular.cliffwalking import CliffWalkingFunctional

    env = FunctionalEnv(
        CliffWalkingFunctional(),
        None,
        num_actions=4,
        num_states=48,
        action_shape=(1,),
        canonical=_cliff_canonical,
        name="CliffWalking-v1",
    )
    return from_gymnax(
        "CliffWalking-v1",
        env,
        env.default_params,
        observe=_cell,
        features=Discrete(48, "cell of the 4x12 grid (row * 12 + col)"),
        # Gymnasium registers CliffWalking-v1 with no time limit and no
        # threshold; the default max_time_steps below bounds each training
        # episode instead (a random walk can take thousands of steps).
        time_limit=None,
        score="return",
        terminated="the agent reached the goal",
        model=cliff_walking_model,
        drawing=grid_map("cliff_walking", CLIFF_WALKING_TILES, CLIFF_WALKING_MOVES),
        description="walk along a cliff to the goal (4x12, -1 a step, -100 a fall;"
        " no time limit)",
    )


# --- Blackjack ---------------------------------------------------------------


def _blackjack_canonical(state):
    return state._replace(
        dealer_hand=jnp.asarray(state.dealer_hand, jnp.float32).reshape(21),
        player_hand=jnp.asarray(state.player_hand, jnp.float32).reshape(21),
        dealer_cards=jnp.asarray(state.dealer_cards, jnp.int32).reshape(()),
        player_cards=jnp.asarray(state.player_cards, jnp.int32).reshape(()),
        done=jnp.asarray(state.done, jnp.int32).reshape(()),
    )


def blackjack_row(obs, env_state=None) -> jax.Array:
    """The table row of a Blackjack observation (player sum, dealer card, ace)."""
    del env_state
    obs = jnp.asarray(obs, jnp.int32)
    player = jnp.clip(obs[0], BLACKJACK_MIN_SUM, BLACKJACK_MIN_SUM + BLACKJACK_SUMS - 1)
    dealer = jnp.clip(obs[1], 1, 10) - 1
    ace = jnp.clip(obs[2], 0, 1)
    return ((player - BLACKJACK_MIN_SUM) * 10 + dealer) * 2 + ace


def blackjack_model(adapter: EnvAdapter):
    """Blackjack's exact infinite-deck MDP under the adapter's rules
    (:func:`~qjax.envs._blackjack_model.blackjack_mdp`)."""
    rules = adapter.env.func_params
    return blackjack_mdp(sab=rules.sutton_and_barto, natural=rules.natural)


def blackjack(sab: bool = True, natural: bool = False) -> EnvAdapter:
    """Blackjack under Gymnasium's ``sab`` and ``natural`` rules (the public
    :func:`qjax.envs.blackjack`, which imports this module on first use)."""
    from gymnasium.envs.tabular.blackjack import BlackjackFunctional, BlackJackParams

    env_id = "Blackjack-v1" if sab else f"Blackjack-v1[sab=False,natural={natural}]"
    env = FunctionalEnv(
        BlackjackFunctional(),
        BlackJackParams(natural=bool(natural), sutton_and_barto=bool(sab)),
        num_actions=2,
        num_states=None,
        canonical=_blackjack_canonical,
        name=env_id,
    )
    rules = (
        "Sutton & Barto's rules"
        if sab
        else ("a natural pays 1.5" if natural else "a natural is an ordinary 21")
    )
    return from_gymnax(
        env_id,
        env,
        env.default_params,
        observe=blackjack_row,
        features=Discrete(
            BLACKJACK_ROWS,
            "(player sum 4..21 or 22 for bust, dealer card 1..10, usable ace)",
        ),
        time_limit=None,
        score="return",
        terminated="the player stuck or went bust",
        defaults=None if sab else BLACKJACK_LEARNER,
        model=blackjack_model,
        episode_steps=1.4,  # a hand is one or two decisions
        description=f"play Blackjack against the dealer ({rules}, stick 0 / hit 1)",
    )

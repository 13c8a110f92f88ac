"""Toy text: FrozenLake (4x4, 8x8), CliffWalking and Blackjack, under Gymnasium's ids.

Each steps from its exact table of outcomes (``_finite``: one uniform draw
a step, against a row of cumulative probabilities):

* ``FrozenLake-v1`` and ``FrozenLake8x8-v1``: Gymnasium's own table ``P``
  (:func:`~qjax.envs.from_gymnasium_toy_text`) of its registrations: its
  maps, slippery dynamics (the intended move with probability 1/3, each
  perpendicular move with 1/3: a stochastic task) and time limits (100 and
  200 steps). The row is the cell, ``row * ncol + col``. Reward 1 at the
  goal, 0 elsewhere; an episode ends in a hole or at the goal. Gymnasium's
  solve rule: an average return of 0.70 (4x4) and 0.85 (8x8) over 100
  episodes; the score is the success rate. ``FrozenLake-misc`` is gymnax's
  own registration (the 4x4 map with its defaults, the same task), its
  model tabulated from gymnax's step, and stepped from that model
  (:func:`~qjax.envs._finite.stepped_from_model`), as the others are.
* ``CliffWalking-v1``: Gymnasium's table ``P`` (the 4x12 grid of Sutton &
  Barto's Example 6.6, deterministic): -1 per step, -100 and back to the
  start for a step into the cliff, the episode ends at the goal. The row is
  the cell, ``row * 12 + col``. Gymnasium sets no time limit; qjax sets none
  either (``time_limit=None``) and its ``max_time_steps`` default bounds a
  training episode instead.
* ``Blackjack-v1``: Gymnasium's ``Blackjack-v1`` rules (Sutton & Barto's:
  ``sab=True``, no natural bonus; an infinite deck, a stochastic task), the
  sampled game of ``_blackjack_table``. The observation (player sum,
  dealer's showing card, usable ace) is the row ``(s * 10 + (d - 1)) * 2 +
  a`` with ``s = clip(player sum, 4, 22) - 4`` (22 stands for any bust),
  ``d`` in 1..10 (1 is an ace) and ``a`` the usable-ace flag: 19 * 10 * 2 =
  380 rows (:func:`blackjack_row`). An episode ends when the player sticks
  or busts; there is no time limit. Its exact model (an infinite deck over
  the same rows) is ``_blackjack_model``'s; :func:`blackjack` builds
  Gymnasium's other rules (``sab``, ``natural``).

Reference: Gymnasium, ``gymnasium/envs/toy_text/`` (``frozen_lake.py``,
``cliffwalking.py``, ``blackjack.py``).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from qjax.envs._adapter import EnvAdapter
from qjax.envs._blackjack_learner import BLACKJACK_LEARNER
from qjax.envs._blackjack_model import row_of
from qjax.envs._blackjack_table import blackjack_table
from qjax.envs._finite import finite_adapter, stepped_from_model
from qjax.envs._from_gymnax import from_gymnax
from qjax.envs._grids import grid_map
from qjax.envs._gymnasium import FROZEN_LAKE_MOVES, from_gymnasium_toy_text
from qjax.envs._gymnax import import_gymnax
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


# --- FrozenLake --------------------------------------------------------------


def _frozen_lake_moves() -> tuple[tuple[int, int], ...]:
    """The ``(drow, dcol)`` of each action, read from gymnax's FrozenLake itself.

    Each action is stepped once from the centre of a 3x3 lake without slips,
    with the environment's public ``step_env``; where the agent lands is the
    move (0 left, 1 down, 2 right, 3 up; a slip turns it by 90 degrees).
    """
    import_gymnax()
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
    import_gymnax()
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
    """Gymnasium's registration ``env_id`` (``FrozenLake-v1`` or
    ``FrozenLake8x8-v1``, whose map is ``map_name``), stepped from its ``P``."""
    import gymnasium

    env = gymnasium.make(env_id)
    desc = FROZEN_LAKE_MAPS[map_name]
    # Gymnasium's registrations: 100 steps (4x4) and 200 steps (8x8).
    limit = 200 if map_name == "8x8" else 100
    size = len(desc)
    return from_gymnasium_toy_text(
        env,
        env_id=env_id,
        time_limit=limit,
        threshold=threshold,
        legal_actions=False,
        score="success",
        state_name=f"cell of the {size}x{size} map (row * {size} + col)",
        terminated="the agent fell into a hole or reached the goal",
        drawing=grid_map("frozen_lake", desc, FROZEN_LAKE_MOVES),
        # Random episodes last 7.8 steps on 4x4 (a hole is near) and 32 on
        # 8x8, which is long (tests/envs/test_registry.py measures both).
        episode_steps=7.8 if map_name == "4x4" else None,
        description=f"cross a slippery {size}x{size} frozen lake to the goal"
        f" ({limit} steps, solved at {threshold:g})",
    )


def frozen_lake_misc() -> EnvAdapter:
    """``FrozenLake-misc``, stepped from its model (:func:`frozen_lake_model`)."""
    return stepped_from_model(
        frozen_lake_misc_on_gymnax(), state_name="cell of the 4x4 map (row * 4 + col)"
    )


def frozen_lake_misc_on_gymnax() -> EnvAdapter:
    """``FrozenLake-misc`` stepped through gymnax's own step: its model's
    source (and the tests' peer)."""
    gymnax = import_gymnax()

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


# The (drow, dcol) of each action, as Gymnasium moves the player: 0 up, 1
# right, 2 down, 3 left (Gymnasium writes the moves inline, with no table to
# read; tests/rendering/test_policy_map.py checks this one against its
# functional CliffWalking's transition).
CLIFF_WALKING_MOVES = ((-1, 0), (0, 1), (1, 0), (0, -1))
# Its 4x12 map: the start and the goal at the ends of the bottom row, the
# cliff between them.
CLIFF_WALKING_TILES = ("." * 12,) * 3 + ("S" + "C" * 10 + "G",)


def cliff_walking() -> EnvAdapter:
    """Gymnasium's ``CliffWalking-v1``, stepped from its ``P`` (its model too)."""
    import gymnasium

    return from_gymnasium_toy_text(
        gymnasium.make("CliffWalking-v1"),
        env_id="CliffWalking-v1",
        # Gymnasium registers CliffWalking-v1 with no time limit and no
        # threshold; the default max_time_steps bounds each training episode
        # instead (a random walk can take thousands of steps).
        time_limit=None,
        threshold=None,
        legal_actions=False,
        score="return",
        state_name="cell of the 4x12 grid (row * 12 + col)",
        terminated="the agent reached the goal",
        drawing=grid_map("cliff_walking", CLIFF_WALKING_TILES, CLIFF_WALKING_MOVES),
        description="walk along a cliff to the goal (4x12, -1 a step, -100 a fall;"
        " no time limit)",
    )


# --- Blackjack ---------------------------------------------------------------


def blackjack_row(obs, env_state=None) -> jax.Array:
    """The table row of a Blackjack observation (player sum, dealer card, ace)."""
    del env_state
    obs = jnp.asarray(obs, jnp.int32)
    player = jnp.clip(obs[0], BLACKJACK_MIN_SUM, BLACKJACK_MIN_SUM + BLACKJACK_SUMS - 1)
    dealer = jnp.clip(obs[1], 1, 10) - 1
    ace = jnp.clip(obs[2], 0, 1)
    return ((player - BLACKJACK_MIN_SUM) * 10 + dealer) * 2 + ace


def blackjack(
    sab: bool = True,
    natural: bool = False,
    *,
    start: tuple[int, int, int] | None = None,
) -> EnvAdapter:
    """Blackjack with Gymnasium's rules: ``gymnasium.make("Blackjack-v1", sab=...,
    natural=...)``, stepped from the sampled game's table (``_blackjack_table``).

    ``sab=True`` (Sutton & Barto's rules, ``Blackjack-v1``'s registration):
    a natural wins +1 unless the dealer has one too, and ``natural`` is
    ignored; ``sab=False, natural=True``: a natural's win pays 1.5;
    ``sab=False, natural=False``: a natural is an ordinary 21. The rows are
    ``Blackjack-v1``'s 380; the exact infinite-deck model is
    :func:`~qjax.envs._blackjack_model.blackjack_mdp` (``qjax.mdp``,
    ``qjax.optimum``: about -0.043 per hand with ``sab=True``).

    ``start`` fixes the first state instead of the deal: ``(player sum,
    dealer card, usable ace)``, as Example 5.4 starts every episode in
    ``(13, 2, 1)`` (Sutton & Barto, 2nd ed., section 5.5: the dealer shows a
    deuce, the player's cards sum to 13 with a usable ace). The model's
    ``initial`` is then that row, so ``qjax.policy_value`` gives the state's
    value (-0.27720 for the policy that sticks on 20 or 21, the book's
    -0.27726 of 100 million episodes).

    Args:
      sab, natural: Gymnasium's keyword arguments.
      start: None (the deal), or the ``(player sum, dealer card, usable
        ace)`` of a hand: a sum in 4..21 (12..21 with a usable ace), a card
        in 1..10 (1 is an ace), an ace flag 0 or 1.

    Returns:
      The adapter: ``Blackjack-v1`` for ``sab=True`` (the registered task's
      twin), else ``"Blackjack-v1[sab=False,natural=...]"`` with
      ``Blackjack-v1``'s learner settings as its defaults; with ``start``,
      ``"Blackjack-v1[start=13,2,1]"`` (the rules too where they differ),
      with those settings as well.

    Raises:
      ValueError: naming ``start``, for a hand that is not one of the above.

    Example:
      >>> import qjax
      >>> round(qjax.optimum(qjax.envs.blackjack()).value, 4)
      -0.0431
      >>> qjax.envs.blackjack(start=(13, 2, 1)).env_id
      'Blackjack-v1[start=13,2,1]'
    """
    sab, natural = bool(sab), bool(natural)
    options = [] if sab else ["sab=False", f"natural={natural}"]
    table = blackjack_table(sab=sab, natural=natural)
    if start is not None:
        row = _start_row(start)
        options.append("start=" + ",".join(str(int(v)) for v in start))
        initial = np.zeros_like(table.initial)
        initial[row] = 1.0
        table = table._replace(
            initial=initial, model=table.model._replace(initial=initial.copy())
        )
    env_id = "Blackjack-v1" + (f"[{','.join(options)}]" if options else "")
    rules = (
        "Sutton & Barto's rules"
        if sab
        else ("a natural pays 1.5" if natural else "a natural is an ordinary 21")
    )
    return finite_adapter(
        [table.outcomes],
        table.initial,
        env_id=env_id,
        observed=table.observed,
        state_name="(player sum 4..21 or 22 for bust, dealer card 1..10, usable ace)",
        time_limit=None,
        score="return",
        terminated="the player stuck or went bust",
        defaults=None if env_id == "Blackjack-v1" else BLACKJACK_LEARNER,
        model=lambda adapter: table.model,
        episode_steps=1.4,  # a hand is one or two decisions
        description=f"play Blackjack against the dealer ({rules}, stick 0 / hit 1)",
    )


def _start_row(start) -> int:
    """The row of a hand ``(player sum, dealer card, usable ace)``."""
    try:
        total, dealer, ace = (int(v) for v in start)
        ok = tuple(start) == (total, dealer, ace)
    except (TypeError, ValueError):
        ok = False
    if ok:
        low = 12 if ace == 1 else BLACKJACK_MIN_SUM
        ok = low <= total <= 21 and 1 <= dealer <= 10 and ace in (0, 1)
    if not ok:
        raise ValueError(
            f"blackjack: start={start!r} must be a hand (player sum, dealer card,"
            " usable ace): a sum in 4..21 (12..21 with a usable ace), a card in"
            " 1..10, an ace flag 0 or 1, e.g. (13, 2, 1)"
        )
    return int(row_of(total, dealer, ace))


def blackjack_policy(stick_from: int = 20) -> np.ndarray:
    """The policy that sticks on a sum of ``stick_from`` or more and hits below.

    Sutton & Barto, 2nd ed., Example 5.1 (Figure 5.1 evaluates it with
    ``stick_from=20``: it sticks on 20 or 21); the target policy of Example
    5.4. A natural is shown as the soft 21 it looks like, so the policy
    sticks on it too.

    Args:
      stick_from: the least sum the policy sticks on, an integer in 4..22.

    Returns:
      float32 ``(380, 2)``: the probability of each action (0 stick, 1 hit)
      in each of ``Blackjack-v1``'s rows (a bust's rows stick: no episode
      steps from them).

    Raises:
      ValueError: naming ``stick_from``, for one out of range.

    Example:
      >>> import qjax
      >>> from qjax.envs._blackjack_model import row_of
      >>> qjax.envs.blackjack_policy()[row_of(20, 10, 0)].tolist()
      [1.0, 0.0]
    """
    if isinstance(stick_from, bool) or not isinstance(stick_from, (int, np.integer)):
        raise ValueError(f"blackjack_policy: stick_from={stick_from!r} must be an int")
    if not BLACKJACK_MIN_SUM <= stick_from <= 22:
        raise ValueError(f"blackjack_policy: stick_from={stick_from} must be in 4..22")
    rows = np.arange(BLACKJACK_ROWS)
    total = rows // 20 + BLACKJACK_MIN_SUM
    hits = total < stick_from
    return np.stack([~hits, hits], axis=1).astype(np.float32)

"""Environments: adapters, the registry, the built-in tasks and their models.

* ``_adapter``: :class:`EnvAdapter`, everything qjax knows about one task
  (with :class:`Box`, :class:`Discrete` and :class:`AdapterError`);
* ``_from_gymnax``: :func:`from_gymnax`, which builds one from a gymnax
  ``Environment``, step by step; ``_gymnax``: gymnax's import, the plotting
  libraries of its renderers deferred to their first use;
* ``_registry``: :func:`prepare_env` and :func:`add_env` (``qjax.register_env``
  checks a task with these), :func:`registered_envs`,
  :func:`env_adapter`; ``_eager``: a task built outside any trace, under
  ``jax.ensure_compile_time_eval`` only where it is first asked for inside
  one;
* ``_builtin``: the ids registered out of the box, by family:
  ``_classic_control`` (CartPole, MountainCar, Acrobot, Pendulum);
  ``_toy_text`` (FrozenLake-v1, FrozenLake8x8-v1, CliffWalking-v1 and
  Blackjack-v1, each stepped from its exact table of outcomes, and gymnax's
  FrozenLake-misc, stepped from the model of gymnax's step); ``_misc``
  (FourRooms-misc and DeepSea-bsuite, stepped from the models of gymnax's
  steps, and Catch-bsuite, UmbrellaChain-bsuite, DiscountingChain-bsuite,
  BernoulliBandit-misc, GaussianBandit-misc through gymnax's own, each with
  a documented table row); and the ids a
  table cannot hold (MinAtar's images, MemoryChain, ...), refused with why;
* ``_blackjack_model``: Blackjack's exact infinite-deck model over qjax's
  rows; ``_blackjack_table``: the sampled game over the same states, the
  table Blackjack-v1 steps from; ``_blackjack_learner``: the learner's
  settings for Blackjack, read by Blackjack-v1's entry in
  ``qjax/_defaults.py`` and by :func:`blackjack`'s other rules (written
  once, importing nothing);
* ``_finite``: :func:`from_mdp`, any finite MDP as a task (a gymnax
  environment over a table of outcomes, ``_finite_env``);
* ``_gymnasium``: Gymnasium's toy text read from its own table ``P``
  (:func:`mdp_of_gymnasium`, :func:`from_gymnasium_toy_text`): Taxi-v3/v4,
  :func:`frozen_lake` on any map (and FrozenLake-v1, FrozenLake8x8-v1 and
  CliffWalking-v1 in ``_toy_text``);
* ``_sutton_barto``: Sutton & Barto's grid worlds: the 5x5 gridworld of
  Example 3.5, the 4x4 one of Example 4.1, the windy gridworld, the Dyna
  maze and the blocking and shortcut mazes; ``_car_rental``: Jack's car
  rental (Example 4.2); ``_gambler``: the gambler's problem (Example 4.3);
* ``_bandits``: Sutton & Barto's 10-armed testbed, stationary and
  nonstationary (:func:`ten_armed_testbed`; the learner's settings in
  ``_bandit_learner``): one episode is one run of 1,000 pulls;
  ``_access_control``: the access-control queue (Example 10.2, average
  reward); ``_short_corridor``: the short corridor with switched actions
  (Example 13.1, policy gradient); ``_random_walk``: the random walks of
  Examples 6.2, 7.1 and 9.1 (:func:`random_walk_mdp`);
* ``_mdp``, ``_tabulate``: a task's exact finite model, :class:`MDP`
  (:func:`make_mdp`), built by tabulating the task's own step function
  (:func:`tabulate`); solved in :mod:`qjax.exact`;
* ``_grids``: :class:`GridMap`, a grid task's tiles and moves, and
  :class:`TaxiMap`, Taxi's walls and depots, as plain data
  (:mod:`qjax.rendering` draws it; an environment never imports the
  renderer).

The discretizer that turns a Box task's features into a table row is
:mod:`qjax.features`.
"""

from qjax.envs._adapter import (
    MAX_BOX_FEATURES,
    AdapterError,
    Box,
    Discrete,
    EnvAdapter,
)
from qjax.envs._bandits import ten_armed_testbed
from qjax.envs._finite import from_mdp, legal_action_table
from qjax.envs._from_gymnax import from_gymnax
from qjax.envs._grids import GridMap, TaxiMap
from qjax.envs._gymnasium import (
    from_gymnasium_toy_text,
    frozen_lake,
    mdp_of_gymnasium,
)
from qjax.envs._mdp import MDP, make_mdp
from qjax.envs._random_walk import random_walk_mdp
from qjax.envs._registry import (
    add_env,
    as_adapter,
    env_adapter,
    is_registered,
    prepare_env,
    registered_envs,
    unregister_env,
)
from qjax.envs._short_corridor import start_value as short_corridor_start_value
from qjax.envs._tabulate import tabulate
from qjax.envs._toy_text import blackjack, blackjack_policy

__all__ = [
    "MAX_BOX_FEATURES",
    "MDP",
    "AdapterError",
    "Box",
    "Discrete",
    "EnvAdapter",
    "GridMap",
    "TaxiMap",
    "as_adapter",
    "blackjack",
    "blackjack_policy",
    "env_adapter",
    "from_gymnasium_toy_text",
    "from_gymnax",
    "from_mdp",
    "frozen_lake",
    "legal_action_table",
    "mdp_of_gymnasium",
    "is_registered",
    "make_mdp",
    "add_env",
    "prepare_env",
    "random_walk_mdp",
    "registered_envs",
    "short_corridor_start_value",
    "tabulate",
    "ten_armed_testbed",
    "unregister_env",
]

"""Environments: adapters, the registry, and the built-in tasks.

* ``_adapter``: :class:`EnvAdapter`, everything qjax knows about one task,
  and :func:`from_gymnax`, which builds one from a gymnax ``Environment``;
* ``_registry``: :func:`register_env`, :func:`registered_envs`,
  :func:`env_adapter`;
* ``_builtin``: the ids registered out of the box, by family:
  ``_classic_control`` (CartPole, MountainCar, Acrobot, Pendulum);
  ``_toy_text`` (FrozenLake-v1, FrozenLake8x8-v1, FrozenLake-misc,
  CliffWalking-v1, Blackjack-v1; the last two wrap Gymnasium's functional JAX
  environments); ``_misc`` (FourRooms-misc, DeepSea-bsuite, Catch-bsuite,
  UmbrellaChain-bsuite, DiscountingChain-bsuite, BernoulliBandit-misc,
  GaussianBandit-misc, each with a documented table row); and the ids a
  table cannot hold (MinAtar's images, MemoryChain, ...), refused with why;
* ``_buckets``, ``_discretize``: the article's discretizer, which turns a
  Box task's features into a table row.
"""

from qjax.envs._adapter import (
    MAX_BOX_FEATURES,
    AdapterError,
    Box,
    Discrete,
    EnvAdapter,
    from_gymnax,
)
from qjax.envs._registry import (
    env_adapter,
    is_registered,
    register_env,
    registered_envs,
    unregister_env,
)

__all__ = [
    "MAX_BOX_FEATURES",
    "AdapterError",
    "Box",
    "Discrete",
    "EnvAdapter",
    "env_adapter",
    "from_gymnax",
    "is_registered",
    "register_env",
    "registered_envs",
    "unregister_env",
]

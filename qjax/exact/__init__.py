"""Exact references for finite tasks: the :class:`MDP` of a task (``_mdp``),
built by tabulating its own step function (``_tabulate``); value iteration
and policy evaluation in JAX (``_value_iteration``); a task's optimum and the
exact score of a learned greedy policy (``_optimum``)."""

from qjax.exact._mdp import MDP, make_mdp, mdp
from qjax.exact._optimum import (
    ExactScores,
    Optimum,
    exact_scores,
    fraction_of_optimum,
    greedy_policy,
    greedy_value,
    optimum,
)
from qjax.exact._tabulate import tabulate
from qjax.exact._value_iteration import Solution, policy_value, value_iteration

__all__ = [
    "MDP",
    "ExactScores",
    "Optimum",
    "Solution",
    "exact_scores",
    "fraction_of_optimum",
    "greedy_policy",
    "greedy_value",
    "make_mdp",
    "mdp",
    "optimum",
    "policy_value",
    "tabulate",
    "value_iteration",
]

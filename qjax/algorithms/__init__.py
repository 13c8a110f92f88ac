"""Algorithms: the TD rules and the policies they act with.

* ``_algorithm``: the :class:`Algorithm` plug-in (a NamedTuple of pure
  functions) and its four instances: :func:`q_learning` (the article's),
  :func:`sarsa`, :func:`expected_sarsa`, :func:`double_q_learning`;
* one file per TD error, for one transition in rlax's conventions:
  ``_q_learning`` (with the article's table update), ``_sarsa``,
  ``_expected_sarsa``, ``_double_q_learning``;
* ``_policy``: greedy and epsilon-greedy selection, with legal-action masks
  and random tie-breaks.
"""

from qjax.algorithms._algorithm import (
    ALGORITHMS,
    Algorithm,
    TDInputs,
    algorithm,
    double_q_learning,
    expected_sarsa,
    q_learning,
    sarsa,
)
from qjax.algorithms._double_q_learning import double_q_td_error
from qjax.algorithms._expected_sarsa import expected_sarsa_td_error
from qjax.algorithms._policy import (
    TIE_BREAKS,
    epsilon_greedy,
    epsilon_greedy_from_bits,
    epsilon_greedy_probs,
    greedy,
    max_value,
)
from qjax.algorithms._q_learning import q_update, td_error
from qjax.algorithms._sarsa import sarsa_td_error

__all__ = [
    "ALGORITHMS",
    "TIE_BREAKS",
    "Algorithm",
    "TDInputs",
    "algorithm",
    "double_q_learning",
    "double_q_td_error",
    "epsilon_greedy",
    "epsilon_greedy_from_bits",
    "epsilon_greedy_probs",
    "expected_sarsa",
    "expected_sarsa_td_error",
    "greedy",
    "max_value",
    "q_learning",
    "q_update",
    "sarsa",
    "sarsa_td_error",
    "td_error",
]

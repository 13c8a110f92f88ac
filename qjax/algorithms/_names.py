"""The built-in algorithms by name: the convenience at the edge.

``Config(algorithm="sarsa")`` and the command's ``--algorithm sarsa`` resolve
a name here once; everything past the config holds the :class:`Algorithm`
value itself.

>>> import qjax
>>> qjax.algorithms.algorithm("double_q_learning").name
'double_q_learning'
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from qjax.algorithms._algorithm import Algorithm
from qjax.algorithms._double_q_learning import double_q_learning
from qjax.algorithms._expected_sarsa import expected_sarsa
from qjax.algorithms._q_learning import q_learning
from qjax.algorithms._sarsa import sarsa

ALGORITHMS: dict[str, Callable[[], Algorithm]] = {
    "q_learning": q_learning,
    "sarsa": sarsa,
    "expected_sarsa": expected_sarsa,
    "double_q_learning": double_q_learning,
}


def algorithm(value: str | Algorithm, where: str = "algorithm") -> Algorithm:
    """The :class:`Algorithm` a name stands for (one of ``ALGORITHMS``), or
    ``value`` itself if it already is one.

    Raises:
      ValueError: for an unknown name or a value that is not an Algorithm.
    """
    if isinstance(value, Algorithm):
        return value
    if isinstance(value, str) and value in ALGORITHMS:
        return ALGORITHMS[value]()
    allowed = ", ".join(ALGORITHMS)
    if isinstance(value, str):
        raise ValueError(f"{where}={value!r} is not supported; allowed: {allowed}")
    raise ValueError(
        f"{where}={_short(value)} must be a qjax.algorithms.Algorithm or one of"
        f" the names {allowed}"
    )


def is_builtin_algorithm(value: Any) -> bool:
    """Whether ``value`` is a built-in algorithm itself (each factory returns
    one value), not a user's nor a variation of a built-in one."""
    name = getattr(value, "name", None)
    return isinstance(name, str) and name in ALGORITHMS and value is ALGORITHMS[name]()


def _short(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."

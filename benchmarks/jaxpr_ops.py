"""The jaxpr operations of one transition: a measure of a config's work per step.

qjax runs a seed's training as chunks of transitions, each chunk a
``lax.scan`` whose body is one transition (``qjax.training._chunk
.run_lane_chunk``). The number of equations in that body, counted into every
nested jaxpr (a ``pjit``'s, a ``cond``'s branches, a ``while``'s body), is how
much program XLA compiles and runs per transition and per seed: a figure that
does not depend on the machine, to read next to the transitions per second
(CartPole-v0's article learner and FrozenLake-v1's, for instance, differ in
it). Tracing only: nothing is compiled or run.
"""

from __future__ import annotations

from typing import Any


def _inner_jaxprs(equation) -> list:
    """The jaxprs an equation holds in its parameters (a ``pjit``'s ``jaxpr``,
    a ``cond``'s ``branches``, a ``while``'s ``cond_jaxpr`` and
    ``body_jaxpr``, ...)."""
    from jax.extend import core

    found = []
    for value in equation.params.values():
        for item in value if isinstance(value, tuple | list) else (value,):
            if isinstance(item, core.ClosedJaxpr):
                found.append(item.jaxpr)
            elif isinstance(item, core.Jaxpr):
                found.append(item)
    return found


def count_equations(jaxpr) -> int:
    """Equations of ``jaxpr``, each nested jaxpr's counted too."""
    return sum(1 + sum(map(count_equations, _inner_jaxprs(e))) for e in jaxpr.eqns)


def _first_scan(jaxpr):
    """The first ``scan`` equation, looked for depth first."""
    for equation in jaxpr.eqns:
        if equation.primitive.name == "scan":
            return equation
        for inner in _inner_jaxprs(equation):
            found = _first_scan(inner)
            if found is not None:
                return found
    return None


def transition_ops(config: Any) -> int:
    """The equations of the transition loop's body for one seed of ``config``
    (a :class:`qjax.Config`), nested jaxprs included."""
    import jax

    from qjax import training
    from qjax.training import _chunk

    state = training.init_state(jax.random.key(0), config)
    traced = jax.make_jaxpr(lambda ts: _chunk.run_lane_chunk(ts, config))(state)
    scan = _first_scan(traced.jaxpr)
    if scan is None:
        raise ValueError("run_lane_chunk has no scan: its loop changed shape")
    return count_equations(scan.params["jaxpr"].jaxpr)

"""A task looked up for the first time inside ``jax.jit`` is built as outside it.

The built-in tasks are set up on first use, and first use may be under a
trace: ``qjax.Config(env_id=...)`` or ``qjax.mdp(...)`` in a jitted function.
Only a fresh process shows whether that works, since a task already built (or
gymnax already imported) by another test hides the failure.
"""

from __future__ import annotations

import json
import os
import pathlib
import subprocess
import sys

import qjax

# Every id's Config, and a model tabulated from its task's steps, all first
# built inside one trace (the registry itself is first loaded there too); then
# again outside it, where they are cached. Nothing trains: the jitted function
# only returns sizes read from the values. (One model: each costs a second or
# so to tabulate, and all are built through the same path.)
_CHILD = """
import json
import jax, jax.numpy as jnp, qjax

def sizes():
    ids = qjax.registered_envs()
    states = [qjax.Config(env_id=i).num_states for i in ids]
    return ids, states, qjax.mdp("FrozenLake-v1").transitions.shape

traced = jax.jit(lambda: [jnp.array(x) for x in sizes()[1:]])()
ids, *eager = sizes()

# A user's gymnax task whose model is tabulated from its step, registered and
# tabulated inside a trace (the model's programs then run eagerly).
import gymnax
from qjax.envs._toy_text import frozen_lake_model

def lake():
    qjax.register_env(
        "test/TracedLake-v0", lambda: gymnax.make("FrozenLake-misc"),
        model=frozen_lake_model,
    )
    return jnp.asarray(qjax.mdp("test/TracedLake-v0").transitions)

same = bool((jax.jit(lake)() == qjax.mdp("FrozenLake-misc").transitions).all())
print(json.dumps([ids, [x.tolist() for x in traced], eager, same]))
"""


def test_every_registered_task_can_be_set_up_inside_jit():
    env = dict(os.environ)
    root = str(pathlib.Path(qjax.__file__).resolve().parents[1])
    env["PYTHONPATH"] = os.pathsep.join([root, *filter(None, [env.get("PYTHONPATH")])])
    done = subprocess.run(
        [sys.executable, "-c", _CHILD],
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 0, done.stderr[-3000:]
    ids, traced, eager, same = json.loads(done.stdout.strip().splitlines()[-1])
    assert ids == list(qjax.registered_envs())
    assert traced == [list(x) for x in eager]
    assert same  # the model tabulated inside the trace is the built-in one


def test_eager_enters_compile_time_eval_only_inside_a_trace():
    """Outside a trace nothing is entered (jitted programs stay whole); inside
    one, the work under it sees concrete values."""
    import jax
    import jax.numpy as jnp

    from qjax.envs._eager import eager, under_trace

    assert not under_trace()
    assert type(eager()).__name__ == "nullcontext"
    seen = []

    def f(x):
        seen.append(under_trace())
        with eager():
            seen.append(under_trace())
            seen.append(float(jnp.ones(()) * 2))  # concrete: no tracer error
        return x

    jax.jit(f)(1.0)
    assert seen == [True, False, 2.0]

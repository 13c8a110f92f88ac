"""The exact finite model of a registered task: :func:`mdp`.

The :class:`~qjax.envs.MDP` and the task's ``model`` live with the
environments (``qjax.envs._mdp``, ``qjax.envs._tabulate``); this asks the
registry for a task's adapter and checks what its model returns.
"""

from __future__ import annotations

from qjax.envs import MDP, env_adapter, registered_envs


def mdp(env_id: str) -> MDP:
    """The exact finite model of a registered task, built from its definition.

    Available for the tasks whose adapter has a ``model``: FrozenLake-v1,
    FrozenLake8x8-v1, FrozenLake-misc, CliffWalking-v1, FourRooms-misc and
    DeepSea-bsuite, and any environment registered with ``model=``.

    Args:
      env_id: a registered id.

    Returns:
      The :class:`MDP`, whose states are the task's table rows.

    Raises:
      ValueError: for an unknown id, or a task with no known finite model
        (the message lists those that have one).

    Example:
      >>> import qjax
      >>> lake = qjax.mdp("FrozenLake-v1")
      >>> lake.transitions.shape
      (16, 4, 16)
    """
    adapter = env_adapter(env_id)
    if adapter.model is None:
        known = [i for i in registered_envs() if env_adapter(i).model is not None]
        raise ValueError(
            f"mdp: {env_id} has no known finite model; tasks with one:"
            f" {', '.join(known)}"
        )
    model = adapter.model(adapter)
    rows = adapter.features.n if hasattr(adapter.features, "n") else None
    if not isinstance(model, MDP) or (rows is not None and model.num_states != rows):
        raise ValueError(
            f"mdp: {env_id}'s model must return an MDP with one state per table"
            f" row ({rows}); it returned {type(model).__name__}"
            + (f" with {model.num_states} states" if isinstance(model, MDP) else "")
        )
    if model.num_actions != adapter.num_actions:
        raise ValueError(
            f"mdp: {env_id}'s model has {model.num_actions} actions; the task"
            f" has {adapter.num_actions}"
        )
    return model

"""``qjax optimum``: a task's exact optimum, by value iteration on its MDP."""

from __future__ import annotations

import dataclasses
import math
import pathlib
from typing import Annotated

import numpy as np
import tyro

from qjax.analysis._plots import save_figure
from qjax.cli._flags import UsageError, arg, check_int, flag
from qjax.envs import env_adapter, is_registered, registered_envs
from qjax.exact import optimum
from qjax.rendering._policy_map import grid_env_ids, has_policy_map, plot_policy_map


@dataclasses.dataclass(frozen=True)
class OptimumOptions:
    """Print a task's exact optimum: the best expected score any policy reaches.

    Value iteration on the task's finite model (qjax.mdp), undiscounted and
    within the task's time limit unless --discount, --horizon or
    --no-time-limit say otherwise; the score is the task's (the success
    probability for FrozenLake, the return for CliffWalking).
    """

    env_id: Annotated[
        tyro.conf.Positional[str],
        arg("a registered task with a finite model", "ENV_ID"),
    ]
    discount: Annotated[
        float | None, arg("discount in [0, 1] (default: 1, the score itself)", "D")
    ] = None
    horizon: Annotated[
        int | None, arg("steps an episode may last (default: the time limit)", "H")
    ] = None
    no_time_limit: Annotated[
        bool, arg("the infinite horizon, whatever the task's time limit")
    ] = False
    out: Annotated[
        pathlib.Path | None,
        arg("also draw the optimal policy and values to this PNG (grid tasks)", "PNG"),
    ] = None


def parser_class(tokens: list[str]) -> type:
    return OptimumOptions


def _known_ids() -> list[str]:
    return [i for i in registered_envs() if env_adapter(i).model is not None]


def run(args: OptimumOptions, argv: list[str], given: dict[str, list[str]]) -> int:
    # Every check before any work or write.
    if not is_registered(args.env_id) or args.env_id not in _known_ids():
        raise UsageError(
            f"{args.env_id!r} has no known finite model; tasks with one:"
            f" {', '.join(_known_ids())}"
        )
    if args.discount is not None and not (
        math.isfinite(args.discount) and 0.0 <= args.discount <= 1.0
    ):
        raise UsageError(f"{flag('discount')} {args.discount} must be in [0, 1]")
    if args.horizon is not None:
        check_int("horizon", args.horizon, 1)
        if args.no_time_limit:
            raise UsageError(
                f"{flag('horizon')} and {flag('no_time_limit')} cannot be used together"
            )
    # The id is resolved once, here; the task travels as a value from now on.
    task = env_adapter(args.env_id)
    if args.out is not None:
        if not has_policy_map(task):
            raise UsageError(
                f"{flag('out')}: {args.env_id} is not a grid task; grid tasks:"
                f" {', '.join(grid_env_ids())}"
            )
        if args.out.suffix.lower() != ".png":
            raise UsageError(f"{flag('out')} {args.out} must end in .png")
    horizon = "task" if args.horizon is None else args.horizon
    if args.no_time_limit:
        horizon = None
    try:
        best = optimum(task, discount=args.discount, horizon=horizon)
    except ValueError as error:  # a horizon whose tables memory cannot hold
        raise UsageError(f"{flag('horizon')} {args.horizon}: {error}") from None
    model = best.mdp
    what = "success probability" if best.score == "success" else "expected return"
    within = (
        f"within {best.horizon} steps" if best.horizon is not None else "no time limit"
    )
    discounted = (
        "undiscounted" if best.discount == 1.0 else f"discount {best.discount:g}"
    )
    print(
        f"{args.env_id}: exact optimum by value iteration ({model.num_states} states"
        f" x {model.num_actions} actions)"
    )
    print(f"  {what} from the start ({within}, {discounted}): {best.value:.4f}")
    if not bool(best.solution.converged):
        print("  warning: value iteration did not converge (some values are +-inf)")
    if args.out is not None:
        policy = np.asarray(best.solution.policy)
        first = policy[0] if policy.ndim == 2 else policy
        ax = plot_policy_map(
            task,
            values=np.asarray(best.solution.v),
            policy=first,
            title=f"{args.env_id}\noptimal policy and values ({within})",
        )
        save_figure(ax.figure, args.out)
        print(f"  wrote {args.out}")
    return 0

"""Learning curves and solve-time histograms of seed studies, drawn with matplotlib.

The curves summarize seeds the way rliable recommends for few-run studies
(Agarwal et al., 2021): a robust centre (the median over seeds) with its
spread (the interquartile band), never a lone "best seed". Only the Agg canvas
is used (no pyplot, no display), and matplotlib is imported when a function
first needs it, so ``import qjax`` works without it.
"""

from __future__ import annotations

import os
import pathlib
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

from qjax._atomic import atomic_path
from qjax._checks import check_array, check_dtype, check_finite, check_suffix
from qjax._config import Config
from qjax.analysis._stats import solved_array, step_curves
from qjax.envs import EnvAdapter, as_adapter

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

# The default of threshold, score and window: the task's own (its adapter's).
TASK = "task"

_FIGSIZE = (7.0, 4.0)
_DPI = 100
_SUFFIXES = (".png", ".svg", ".pdf")
_SCORES = ("length", "return", "success")
# The most points a curve draws: several per pixel of the figure's width. A
# longer run is drawn at this many of its episodes (steps), evenly spaced:
# matplotlib holds kilobytes per point drawn, and Agg refuses a path of some
# millions of points ("Exceeded cell block limit").
MAX_POINTS = 5_000

# gids of the artists, so that callers and tests can find them on an Axes.
MEDIAN_GID = "median"
BAND_GID = "interquartile"
SEED_GID = "seed"
THRESHOLD_GID = "threshold"
OPTIMUM_GID = "optimum"
UNSOLVED_GID = "unsolved"
MEAN_GID = "mean"
STANDARD_ERROR_GID = "standard_error"


def plot_learning_curve(
    episode_length: Any,
    *,
    num_episodes: ArrayLike | None = None,
    threshold: float | None | str = TASK,
    ax: Axes | None = None,
    per_seed: bool = False,
    label: str | None = None,
    title: str | None = None,
    score: str = TASK,
    window: int | str = TASK,
    env: Config | EnvAdapter | str = "CartPole-v0",
    optimum: float | None = None,
) -> Axes:
    """Episode length per episode: the median over seeds and its 25-75% band.

    With ``score="return"`` the values are episode returns instead (any
    finite number); with ``score="success"`` they are episode returns too, and
    the curve shows each seed's success rate, the share of its last ``window``
    episodes with a return > 0 (an :class:`~qjax.envs.EnvAdapter`'s ``score``
    says which a task wants).

    At each episode the statistics run over the seeds *still training* at that
    episode. Seeds stop once their streak of long episodes is long enough, so
    late episodes are summarized over the slow seeds only, and the curve's
    tail is the slow seeds' story (the x axis ends at the longest run). A run
    of more than 5,000 episodes is drawn at 5,000 of them, evenly spaced,
    first and last included (:func:`drawn_points`): each point is the exact
    statistic at its episode.
    Episodes that a seed never ran hold 0 in a :class:`~qjax.TrainResult`;
    they are masked with ``num_episodes`` when given, else a seed's trailing
    zeros count as not run (an episode that ran lasted at least one step).

    Args:
      episode_length: int ``(num_seeds, max_episodes)`` (a batched
        ``TrainResult.episode_length``) or ``(max_episodes,)`` for one seed; a
        :class:`~qjax.TrainResult` also works and brings its ``num_episodes``.
      num_episodes: episodes each seed ran, ``(num_seeds,)`` (a scalar for one
        seed); None infers them from the trailing zeros.
      threshold: the dashed "solved" line; None draws none; default: the
        task's (its adapter's ``threshold``, 195 for CartPole-v0).
      ax: Axes to draw on; None makes a new figure (``ax.figure``).
      per_seed: also draw each seed's curve as a thin line.
      label: legend label of the median line (to compare studies on one Axes).
      title: Axes title.
      score: ``"length"``, ``"return"`` or ``"success"``: what the values are
        and what is plotted (see above); default: the task's.
      window: episodes per success rate (``score="success"`` only); default:
        the task's solve window.
      env: the task whose defaults apply: a :class:`~qjax.Config` (its
        ``env``), an :class:`~qjax.envs.EnvAdapter`, registered or not, or a
        registered id (CartPole-v0: episode length, 195).
      optimum: the best value the plotted score can have in expectation, e.g.
        the optimal policy's success probability computed exactly by value
        iteration; drawn as a dotted "exact optimum" line. None draws none.

    Returns:
      The Axes. Its artists carry gids: ``"median"`` (the median line),
      ``"interquartile"`` (the band), ``"seed"`` (per-seed lines),
      ``"threshold"`` and ``"optimum"``. The y-limits include both lines.

    Raises:
      ValueError: for input of the wrong shape, negative lengths, bad
        ``num_episodes``, no episode that ran, or an ``optimum`` that is not a
        finite number.

    Example:
      >>> import numpy as np, qjax
      >>> lengths = np.array([[12, 30, 80, 0], [20, 45, 0, 0]])  # 2 seeds of CartPole
      >>> ax = qjax.plot_learning_curve(lengths, num_episodes=[3, 2])
      >>> [line.get_gid() for line in ax.lines], ax.get_ylabel()
      (['median', 'threshold'], 'episode length (steps)')

      A study's result goes in as it is:
      ``qjax.plot_learning_curve(result.episode_length,
      num_episodes=result.num_episodes)``.

      >>> qjax.analysis.save_figure(ax.figure, "learning_curve.png")  # doctest: +SKIP
    """
    where, name = "plot_learning_curve", "episode_length"
    if TASK in (threshold, score, window):
        adapter = as_adapter(env, where)
        threshold = adapter.threshold if threshold == TASK else threshold
        score = adapter.score if score == TASK else score
        window = adapter.window if window == TASK else window
    if hasattr(episode_length, "episode_length"):  # a TrainResult
        result = episode_length
        if result.episode_length is None:
            raise ValueError(
                f"{where}: the TrainResult has no per-episode records (a"
                " summary-only study); run the study without summary_only"
            )
        episode_length = result.episode_length
        if num_episodes is None:
            num_episodes = result.num_episodes
        if score != "length":
            episode_length = result.episode_return
            name = "TrainResult.episode_return"
    if score not in _SCORES:
        raise ValueError(
            f"{where}: score={score!r}; allowed: {', '.join(map(repr, _SCORES))}"
        )
    if not isinstance(window, int | np.integer) or window < 1:
        raise ValueError(f"{where}: window={window!r} must be an integer >= 1")
    if optimum is not None and (
        isinstance(optimum, bool)
        or not isinstance(optimum, int | float | np.integer | np.floating)
        or not np.isfinite(optimum)
    ):
        raise ValueError(
            f"{where}: optimum={optimum!r} must be a finite number (or None)"
        )
    if score != "length" and num_episodes is None:
        raise ValueError(
            f"{where}: score={score!r} needs num_episodes (a return of 0 can be"
            " an episode that ran)"
        )
    lengths = _lengths_2d(episode_length, where, signed=score != "length", name=name)
    ran = _ran_mask(lengths, num_episodes, where)
    if score == "success":
        lengths = _success_rate(lengths > 0, ran, int(window))
    horizon = int(ran.sum(axis=1).max())
    if horizon == 0:
        raise ValueError(f"{where}: no seed ran any episode")
    episodes = drawn_points(horizon)
    lengths, ran = lengths[:, episodes], ran[:, episodes]

    masked = np.where(ran, lengths, np.nan)
    # Every column has at least one running seed: a seed that ran episode e
    # also ran every earlier episode.
    median = np.nanmedian(masked, axis=0)
    q25, q75 = np.nanpercentile(masked, [25.0, 75.0], axis=0)

    ax = ax if ax is not None else _new_axes()
    num_seeds = lengths.shape[0]
    default_label = f"median of {num_seeds} seed{'s' if num_seeds != 1 else ''}"
    (line,) = ax.plot(
        episodes,
        median,
        label=label if label is not None else default_label,
        linewidth=1.8,
        zorder=3,
        gid=MEDIAN_GID,
    )
    color = line.get_color()
    band = ax.fill_between(
        episodes,
        q25,
        q75,
        color=color,
        alpha=0.25,
        linewidth=0,
        label="25-75% of seeds" if label is None else f"{label}: 25-75%",
        zorder=2,
    )
    band.set_gid(BAND_GID)
    if per_seed:
        # Fainter as seeds multiply, so that the median and band stay readable.
        alpha = float(np.clip(3.0 / num_seeds, 0.06, 0.4))
        for seed_lengths, seed_ran in zip(lengths, ran, strict=True):
            count = int(seed_ran.sum())
            ax.plot(
                episodes[:count],
                seed_lengths[:count],
                color=color,
                alpha=alpha,
                linewidth=0.6,
                zorder=1,
                gid=SEED_GID,
                label="_seed",
            )
    if threshold is not None:
        _threshold_line(ax, float(threshold))
    if optimum is not None:
        _optimum_line(ax, float(optimum))

    ax.set_xlabel("episode")
    ax.set_ylabel(
        {
            "length": "episode length (steps)",
            "return": "episode return",
            "success": f"success rate (last {int(window)} episodes)",
        }[score]
    )
    ax.set_xlim(0, max(horizon - 1, 1))
    if score == "length":
        ax.set_ylim(bottom=0)
    elif score == "success":
        ax.set_ylim(0, 1.02)
    _include_reference_lines(ax)
    if title is not None:
        ax.set_title(title)
    ax.grid(True, alpha=0.3)
    ax.legend(loc="lower right", fontsize="small")
    return ax


def plot_solve_histogram(
    solved_episode: Any,
    *,
    ax: Axes | None = None,
    max_episodes: int | None = None,
    bins: int | str = "auto",
    label: str | None = None,
    title: str | None = None,
) -> Axes:
    """The distribution over seeds of Gym's "episodes before solve".

    A histogram of ``solved_episode`` over the seeds that solved, with a dashed
    line at their median. Unsolved seeds (-1) are not given a made-up
    episode: with ``max_episodes`` they appear as a separate hatched bar just
    right of ``max_episodes`` ("unsolved"), otherwise only in the legend count.

    Args:
      solved_episode: int ``(num_seeds,)``, -1 for unsolved seeds, or a
        batched :class:`~qjax.TrainResult`.
      ax: Axes to draw on; None makes a new figure.
      max_episodes: the config's ``max_episodes``, to place the unsolved bar.
      bins: histogram bins, as for ``numpy.histogram``.
      label: legend label of the histogram.
      title: Axes title.

    Returns:
      The Axes; the median line has gid ``"median"``, the unsolved bar
      ``"unsolved"``.

    Raises:
      ValueError: as :func:`~qjax.analysis.episodes_before_solve`, or for a solved
        episode at or beyond ``max_episodes``.

    Example:
      >>> import numpy as np, qjax
      >>> ax = qjax.analysis.plot_solve_histogram(np.array([120, 95, -1, 130]),
      ...                                max_episodes=1000)
    """
    where = "plot_solve_histogram"
    solved = solved_array(solved_episode, where)
    if max_episodes is not None:
        if not isinstance(max_episodes, int | np.integer) or max_episodes < 1:
            raise ValueError(
                f"{where}: max_episodes={max_episodes!r} must be an integer >= 1"
            )
        if solved.max() >= max_episodes:
            raise ValueError(
                f"{where}: a seed solved at episode {int(solved.max())}, beyond"
                f" max_episodes={max_episodes}"
            )
    done = solved[solved >= 0]
    num_unsolved = int(solved.size - done.size)

    ax = ax if ax is not None else _new_axes()
    if done.size:
        counts, edges = np.histogram(done, bins=bins)
        ax.stairs(
            counts,
            edges,
            fill=True,
            alpha=0.7,
            label=label or f"solved: {done.size} of {solved.size} seeds",
        )
        median = float(np.median(done))
        ax.axvline(
            median,
            color="black",
            linestyle="--",
            linewidth=1.2,
            label=f"median {median:g}",
            gid=MEDIAN_GID,
        )
        width = float(np.diff(edges).mean())
    else:
        width = max(1.0, (max_episodes or 1) / 50)
    if num_unsolved:
        unsolved_label = f"unsolved: {num_unsolved} of {solved.size} seeds"
        if max_episodes is not None:
            bars = ax.bar(
                max_episodes + width / 2,
                num_unsolved,
                width=width,
                color="none",
                edgecolor="#c0392b",
                hatch="//",
                label=unsolved_label,
            )
            for patch in bars:
                patch.set_gid(UNSOLVED_GID)
            if not done.size:
                ax.set_xlim(0, max_episodes + 2 * width)
        else:
            ax.plot([], [], " ", label=unsolved_label)
    from matplotlib.ticker import MaxNLocator

    ax.yaxis.set_major_locator(MaxNLocator(integer=True))
    ax.set_xlabel("episodes before solve")
    ax.set_ylabel("seeds")
    if title is not None:
        ax.set_title(title)
    ax.legend(fontsize="small")
    return ax


def save_figure(
    fig: Figure | Axes, path: str | os.PathLike[str], *, dpi: float | None = None
) -> pathlib.Path:
    """Writes a figure to ``path`` atomically (PNG, or SVG/PDF by suffix).

    The file is written under a temporary name in the same directory and moved
    into place with ``os.replace``, so an interrupted write leaves no partial
    file and an existing file is only replaced by a complete one.

    Args:
      fig: a matplotlib Figure (an Axes means its figure).
      path: output file ending in ``.png``, ``.svg`` or ``.pdf``; its directory
        must exist.
      dpi: resolution; None uses the figure's.

    Returns:
      The path written, as a ``pathlib.Path``.

    Raises:
      ValueError: for an unsupported suffix.

    Example:
      >>> import numpy as np, qjax
      >>> ax = qjax.plot_learning_curve(np.array([[10, 20, 30], [15, 25, 0]]))
      >>> qjax.analysis.save_figure(ax.figure, "curve.png")  # doctest: +SKIP
      PosixPath('curve.png')
    """
    path = pathlib.Path(path)
    suffix = check_suffix("save_figure", path, _SUFFIXES)
    figure = fig if _is_figure(fig) else fig.figure
    with atomic_path(path) as tmp:
        figure.savefig(tmp, format=suffix[1:], dpi=dpi or "figure")
    return path


def plot_step_curves(
    result: Any,
    *,
    axes: tuple[Axes, Axes] | None = None,
    label: str | None = None,
    title: str | None = None,
    steps: int | None = None,
) -> tuple[Axes, Axes]:
    """Average reward and % optimal action per step, as Sutton & Barto's
    Figure 2.2 draws them: the mean over seeds (runs) and a band of +-1
    standard error.

    Args:
      result: a :class:`~qjax.TrainResult` with a seed axis and per-step
        records (``Config.record_steps``), or its ``step_reward`` array.
      axes: the two Axes to draw on (reward, % optimal), e.g. to overlay
        several methods; None: a new figure of two panels.
      label: the legend's label of these curves.
      title: the upper panel's title.
      steps: the leading steps to draw; None: all.

    Returns:
      The two Axes (the second is left empty for a task without optimal
      actions).

    Raises:
      ValueError: for a result without per-step records.

    Example:
      >>> import numpy as np, qjax
      >>> top, bottom = qjax.analysis.plot_step_curves(np.ones((3, 10)))
      >>> top.get_ylabel()
      'average reward'
    """
    curves = step_curves(result, steps)
    if axes is None:
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure

        figure = Figure(figsize=(7.0, 6.0), dpi=_DPI, layout="constrained")
        FigureCanvasAgg(figure)
        axes = tuple(figure.subplots(2, 1, sharex=True))
    top, bottom = axes
    # More steps than MAX_POINTS are drawn at MAX_POINTS of them.
    drawn = drawn_points(curves.average_reward.shape[0])
    curves = curves._replace(
        **{k: v[drawn] for k, v in curves._asdict().items() if v is not None}
    )
    x = drawn + 1
    (line,) = top.plot(x, curves.average_reward, label=label, gid=MEDIAN_GID, lw=1)
    top.fill_between(
        x, curves.average_reward - curves.reward_se,
        curves.average_reward + curves.reward_se,
        color=line.get_color(), alpha=0.25, lw=0, gid=BAND_GID,
    )  # fmt: skip
    top.set_ylabel("average reward")
    if curves.optimal_action is not None:
        share, se = 100 * curves.optimal_action, 100 * curves.optimal_se
        bottom.plot(x, share, label=label, color=line.get_color(), lw=1)
        bottom.fill_between(
            x, share - se, share + se, color=line.get_color(), alpha=0.25, lw=0
        )
        bottom.set_ylabel("% optimal action")
        bottom.set_ylim(0, 100)
    bottom.set_xlabel("steps")
    if title is not None:
        top.set_title(title)
    if label is not None:
        top.legend(loc="lower right")
    return top, bottom


# --- helpers -------------------------------------------------------------------------


def _new_axes() -> Axes:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    figure = Figure(figsize=_FIGSIZE, dpi=_DPI, layout="constrained")
    FigureCanvasAgg(figure)
    return figure.add_subplot()


def _is_figure(value: Any) -> bool:
    from matplotlib.figure import Figure

    return isinstance(value, Figure)


def _threshold_line(ax: Axes, threshold: float) -> None:
    """The dashed "solved" line, drawn once per Axes and threshold."""
    for line in ax.lines:
        if line.get_gid() == THRESHOLD_GID and line.get_ydata()[0] == threshold:
            return
    ax.axhline(
        threshold,
        color="#c0392b",
        linestyle="--",
        linewidth=1.0,
        label=f"solved threshold ({threshold:g})",
        gid=THRESHOLD_GID,
        zorder=2.5,
    )


def _optimum_line(ax: Axes, optimum: float) -> None:
    """The dotted "exact optimum" line, drawn once per Axes and value."""
    for line in ax.lines:
        if line.get_gid() == OPTIMUM_GID and line.get_ydata()[0] == optimum:
            return
    ax.axhline(
        optimum,
        color="#2c3e50",
        linestyle=":",
        linewidth=1.4,
        label=f"exact optimum ({optimum:g})",
        gid=OPTIMUM_GID,
        zorder=2.5,
    )


def _include_reference_lines(ax: Axes) -> None:
    """Widens the y-limits, if needed, to show the threshold and optimum lines."""
    levels = [
        float(line.get_ydata()[0])
        for line in ax.lines
        if line.get_gid() in (THRESHOLD_GID, OPTIMUM_GID)
    ]
    if not levels:
        return
    low, high = ax.get_ylim()
    margin = 0.03 * max(high - low, max(levels) - min(levels), 1e-9)
    if min(levels) < low:
        low = min(levels) - margin
    if max(levels) > high:
        high = max(levels) + margin
    ax.set_ylim(low, high)


def drawn_points(count: int) -> np.ndarray:
    """The indices of a curve's points that are drawn, of ``count``.

    All of them up to :data:`MAX_POINTS`, else that many evenly spaced, the
    first and the last among them.

    Example:
      >>> from qjax.analysis._plots import drawn_points
      >>> drawn = drawn_points(10**6)
      >>> drawn_points(4).tolist(), len(drawn), int(drawn[0]), int(drawn[-1])
      ([0, 1, 2, 3], 5000, 0, 999999)
    """
    if count <= MAX_POINTS:
        return np.arange(count)
    return np.unique(np.linspace(0, count - 1, MAX_POINTS).round().astype(np.int64))


def _success_rate(success: np.ndarray, ran: np.ndarray, window: int) -> np.ndarray:
    """Per seed and episode: the share of successes in the last ``window`` run."""
    hits = np.cumsum(np.where(ran, success, False), axis=1, dtype=np.float64)
    before = np.zeros_like(hits)
    before[:, window:] = hits[:, :-window]
    count = np.minimum(np.arange(1, success.shape[1] + 1), window)
    return (hits - before) / count


def _lengths_2d(
    episode_length: ArrayLike,
    where: str,
    *,
    signed: bool = False,
    name: str = "episode_length",
) -> np.ndarray:
    """float ``(num_seeds, max_episodes)``, checked; >= 0 unless ``signed``."""
    expected = "(num_seeds, max_episodes) or (max_episodes,), non-empty"
    lengths = check_array(
        where,
        name,
        episode_length,
        shape=[(None, None), (None,)],
        expected=expected,
        dtype=None,
        finite=False,
    )
    if lengths.size == 0:
        raise ValueError(
            f"{where}: {name} has shape {lengths.shape}, no episode; expected"
            f" {expected}"
        )
    check_dtype(where, name, lengths, np.number, "be numeric")
    lengths = lengths.astype(np.float64)
    check_finite(where, name, lengths)
    if not signed and lengths.min() < 0:
        raise ValueError(
            f"{where}: {name} must hold values >= 0 (0: not run), got {lengths.min():g}"
        )
    return lengths[None] if lengths.ndim == 1 else lengths


def _ran_mask(
    lengths: np.ndarray, num_episodes: ArrayLike | None, where: str
) -> np.ndarray:
    """bool ``(num_seeds, max_episodes)``: episode e of seed s ran."""
    num_seeds, max_episodes = lengths.shape
    if num_episodes is None:
        nonzero = lengths > 0
        # One past the last non-zero entry of each row (0 for an all-zero row).
        count = np.where(
            nonzero.any(axis=1), max_episodes - np.argmax(nonzero[:, ::-1], axis=1), 0
        )
    else:
        count = check_array(
            where, "num_episodes", num_episodes, dtype=None, finite=False
        )
        if count.ndim == 0:
            count = count.reshape(1)
        if count.shape != (num_seeds,):
            raise ValueError(
                f"{where}: num_episodes must have shape ({num_seeds},), one per"
                f" seed of episode_length; got {np.shape(num_episodes)}"
            )
        check_dtype(where, "num_episodes", count, np.integer, "be integers")
        if count.min() < 0 or count.max() > max_episodes:
            raise ValueError(
                f"{where}: num_episodes must lie in [0, {max_episodes}] (the"
                f" recorded episodes), got values in [{int(count.min())},"
                f" {int(count.max())}]"
            )
    return np.arange(max_episodes)[None, :] < np.asarray(count)[:, None]


__all__ = [
    "plot_learning_curve",
    "plot_solve_histogram",
    "save_figure",
]


def plot_value_error(
    value_error: Any,
    *,
    initial: float | None = None,
    ax: Axes | None = None,
    label: str | None = None,
    title: str | None = None,
) -> Axes:
    """The RMS error of learned state values per episode: the mean over
    seeds and its standard-error band, as Sutton & Barto draw it (Figures
    6.2, 7.2, 9.2 and 12.3: the error averaged over 100 runs).

    Args:
      value_error: float ``(num_seeds, max_episodes)`` or ``(max_episodes,)``
        (``TrainResult.value_error``, which ``Config.true_values`` records;
        element ``e`` is the error after ``e + 1`` episodes); a
        :class:`~qjax.TrainResult` also works.
      initial: the error of the initial values, drawn at episode 0 (the
        book's curves start there); None: the curve starts at episode 1.
      ax: Axes to draw on; None makes a new figure (``ax.figure``).
      label: legend label of the mean line.
      title: the Axes' title.

    Returns:
      The Axes.

    Raises:
      ValueError: for a result without value errors or values not finite.

    Example:
      >>> import numpy as np, qjax
      >>> ax = qjax.analysis.plot_value_error(np.full((3, 10), 0.1), initial=0.2)
      >>> ax.get_xlabel()
      'episodes'
    """
    errors = getattr(value_error, "value_error", value_error)
    if errors is None:
        raise ValueError(
            "plot_value_error: the result holds no value errors; train with"
            " Config.true_values (qjax.exact.true_values)"
        )
    errors = np.asarray(errors, np.float64)
    if errors.ndim == 1:
        errors = errors[None]
    errors = check_array(
        "plot_value_error", "value_error", errors, shape=(None, None),
        expected="(num_seeds, max_episodes)",
    )  # fmt: skip
    mean = errors.mean(axis=0)
    se = np.zeros_like(mean)
    if len(errors) > 1:
        se = errors.std(axis=0, ddof=1) / np.sqrt(len(errors))
    # More episodes than MAX_POINTS are drawn at MAX_POINTS of them.
    drawn = drawn_points(errors.shape[1])
    episodes, mean, se = drawn + 1, mean[drawn], se[drawn]
    if initial is not None:
        episodes = np.concatenate([[0], episodes])
        mean = np.concatenate([[initial], mean])
        se = np.concatenate([[0.0], se])
    ax = ax if ax is not None else _new_axes()
    (line,) = ax.plot(episodes, mean, label=label, gid=MEAN_GID)
    ax.fill_between(
        episodes, mean - se, mean + se, alpha=0.25, color=line.get_color(),
        gid=STANDARD_ERROR_GID,
    )  # fmt: skip
    ax.set_xlabel("episodes")
    ax.set_ylabel("RMS error of V, averaged over states")
    if title is not None:
        ax.set_title(title)
    if label is not None:
        ax.legend()
    return ax

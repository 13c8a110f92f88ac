"""Named configurations: the article's setup and settings that learn faster.

Each preset is a plain :class:`~qjax.Config`; how the tuned ones were found
(the sweep, its size, the runner-up settings) is recorded in the notebooks.
"""

from __future__ import annotations

from collections.abc import Callable

from qjax._config import Config

_PRESETS: dict[str, Callable[[], Config]] = {
    # The article, "Balancing CartPole with Machine Learning": Config() itself.
    "article": Config,
    # --- tuned CartPole presets (notebooks/03_sweep.ipynb) ---
    # --- other classic-control tasks (notebooks/05_classic_control.ipynb) ---
}


def preset_names() -> tuple[str, ...]:
    """The names :func:`preset` accepts."""
    return tuple(_PRESETS)


def preset(name: str) -> Config:
    """The :class:`~qjax.Config` called ``name``.

    Args:
      name: one of :func:`preset_names`; ``"article"`` is ``Config()``.

    Returns:
      A validated :class:`~qjax.Config`.

    Raises:
      ValueError: if ``name`` is unknown.

    Example:
      >>> import qjax
      >>> qjax.preset("article") == qjax.Config()
      True
    """
    if name not in _PRESETS:
        raise ValueError(
            f"preset name={name!r} is unknown; allowed: {', '.join(preset_names())}"
        )
    return _PRESETS[name]()

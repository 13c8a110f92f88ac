"""Rendering: pictures and animations of episodes (``_render``), drawn with
matplotlib from feature rows. Each task's :class:`Drawing` lives in its
:class:`~qjax.envs.EnvAdapter`."""

from qjax.rendering._render import (
    Drawing,
    fit_limits,
    frames,
    render_frame,
    save_animation,
)

__all__ = ["Drawing", "fit_limits", "frames", "render_frame", "save_animation"]

"""Writing an episode's frames to a file: a looping GIF or an H.264 MP4.

:func:`write_animation` picks the writer by the path's suffix (one of
:data:`SUFFIXES`) and writes atomically: under a temporary name in the same
directory, moved into place with ``os.replace`` (:func:`qjax._atomic.atomic_path`),
so an interrupted write leaves no partial file and an existing file is only
replaced by a complete one. The frames are pulled one at a time from an
iterator, so a failed write stops the rendering too.

Pillow writes GIFs; MP4 needs ``imageio`` and ``imageio-ffmpeg``. Each is
imported when first needed.
"""

from __future__ import annotations

import itertools
import pathlib
from collections.abc import Iterator

import numpy as np

from qjax._atomic import atomic_path

SUFFIXES = (".gif", ".mp4")


def write_animation(
    path: pathlib.Path, frame_iter: Iterator[np.ndarray], fps: float
) -> None:
    """Writes uint8 ``(height, width, 3)`` frames to ``path`` at ``fps``, atomically.

    Raises:
      RuntimeError: for ``.mp4`` when ``imageio-ffmpeg`` is not installed
        (before any frame is asked for).
    """
    suffix = path.suffix.lower()
    write = _write_gif if suffix == ".gif" else _write_mp4
    if suffix == ".mp4":
        _require_ffmpeg()
    with atomic_path(path) as tmp:
        write(tmp, frame_iter, fps)


def _write_gif(path: pathlib.Path, frame_iter: Iterator[np.ndarray], fps: float):
    from PIL import Image

    # One palette for all frames, from the first: the scene's colours do not
    # change, and Pillow's per-frame adaptive palettes are 6x slower and make
    # static pixels flicker between palette entries.
    first = Image.fromarray(next(frame_iter))
    palette = first.quantize(colors=256, method=Image.Quantize.FASTOCTREE)
    images = [
        Image.fromarray(frame).quantize(palette=palette, dither=Image.Dither.NONE)
        for frame in itertools.chain([np.asarray(first)], frame_iter)
    ]
    # Consecutive frames always differ (the step text changes), so Pillow keeps
    # one GIF frame per image.
    images[0].save(
        path,
        format="GIF",
        save_all=True,
        append_images=images[1:],
        duration=max(10, round(1000 / fps)),
        loop=0,
    )


def _write_mp4(path: pathlib.Path, frame_iter: Iterator[np.ndarray], fps: float):
    import imageio.v2 as imageio

    # macro_block_size=2: libx264's yuv420p needs even sides, no more.
    with imageio.get_writer(
        path, format="FFMPEG", mode="I", fps=fps, codec="libx264", macro_block_size=2
    ) as writer:
        for frame in frame_iter:
            writer.append_data(frame)


def _require_ffmpeg() -> None:
    try:
        import imageio  # noqa: F401
        import imageio_ffmpeg  # noqa: F401
    except ImportError as error:
        raise RuntimeError(
            "save_animation: writing .mp4 needs imageio and imageio-ffmpeg; "
            "install them with `pip install imageio-ffmpeg` (or write a .gif)"
        ) from error

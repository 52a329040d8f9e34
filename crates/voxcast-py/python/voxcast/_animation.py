"""Animated GIF and MP4 output of a sequence of rendered images (optional dependencies)."""

from __future__ import annotations

import os
from typing import Any, Sequence, Union

import numpy as np

from ._image import composite_rgb8


def save_animation(
    frames: Sequence[Any],
    path: Union[str, "os.PathLike[str]"],
    *,
    fps: float = 15.0,
    background: Sequence[float] = (0.0, 0.0, 0.0),
    loop: int = 0,
) -> None:
    """Writes frames ((H, W, 3|4) arrays, e.g. from :meth:`Scene.orbit`) as an animation.

    ``.gif`` needs Pillow; ``.mp4`` needs imageio-ffmpeg (H.264; odd sizes are padded by one
    pixel). Transparent pixels are composited over ``background``. ``loop``: GIF repeat count
    (0 = forever).
    """
    if len(frames) == 0:
        raise ValueError("no frames to write")
    if not fps > 0:
        raise ValueError(f"fps must be positive, got {fps}")
    rgb = [composite_rgb8(f, background) for f in frames]
    shapes = {f.shape for f in rgb}
    if len(shapes) != 1:
        raise ValueError(f"all frames must have the same size, got {sorted(shapes)}")
    p = os.fspath(path)
    suffix = os.path.splitext(p)[1].lower()
    if suffix == ".gif":
        try:
            from PIL import Image as PILImage
        except ImportError:
            raise ImportError("writing GIF needs Pillow: pip install pillow") from None
        images = [PILImage.fromarray(f, "RGB") for f in rgb]
        images[0].save(
            p, save_all=True, append_images=images[1:], duration=max(1, round(1000.0 / fps)), loop=loop, optimize=False
        )
    elif suffix == ".mp4":
        try:
            import imageio_ffmpeg
        except ImportError:
            raise ImportError("writing MP4 needs imageio-ffmpeg: pip install imageio-ffmpeg") from None
        h, w = rgb[0].shape[:2]
        ph, pw = h + h % 2, w + w % 2  # yuv420p needs even sizes
        writer = imageio_ffmpeg.write_frames(p, (pw, ph), fps=fps, codec="libx264", pix_fmt_out="yuv420p", macro_block_size=1)
        writer.send(None)
        for f in rgb:
            if (ph, pw) != (h, w):
                f = np.pad(f, ((0, ph - h), (0, pw - w), (0, 0)), mode="edge")
            writer.send(np.ascontiguousarray(f).tobytes())
        writer.close()
    else:
        raise ValueError(f"unknown animation format '{suffix}' (write .gif or .mp4)")

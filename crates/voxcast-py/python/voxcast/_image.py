"""Rendered images: numpy arrays that display themselves in Jupyter and save as PNG."""

from __future__ import annotations

import os
import tempfile
from typing import Any, Optional, Sequence, Union

import numpy as np

from . import _voxcast as _native

#: Suffixes written through Pillow: (Pillow format, whether it keeps alpha).
_PILLOW_FORMATS = {
    ".jpg": ("JPEG", False), ".jpeg": ("JPEG", False), ".tif": ("TIFF", True), ".tiff": ("TIFF", True),
    ".webp": ("WEBP", True), ".bmp": ("BMP", False),
}


class Image(np.ndarray):
    """A rendered image: an (H, W, 4) RGBA numpy array, row 0 at the top.

    uint8 images hold straight (un-premultiplied) alpha, as PNG stores it; float32 images
    values in 0..1 (straight alpha unless rendered with ``premultiplied=True``). When the scene
    composites over its background (``composite_background``) alpha is 255 (1.0) everywhere and
    :attr:`composited` is True; :meth:`save` then writes an RGB PNG, as ``voxcast render`` does.
    It is an ``ndarray`` in every other respect (``np.asarray(img)`` gives the plain array).
    """

    composited: bool
    premultiplied: bool

    def __array_finalize__(self, obj: Any) -> None:
        self.composited = getattr(obj, "composited", False)
        self.premultiplied = getattr(obj, "premultiplied", False)

    def to_uint8(self) -> np.ndarray:
        """The 8-bit (H, W, C) array a PNG of this image holds (RGB when composited)."""
        a = np.asarray(self)
        if a.ndim != 3 or a.shape[2] not in (1, 2, 3, 4):
            raise ValueError(f"an image is (H, W, C) with C = 1..4, not shape {a.shape}")
        if a.dtype != np.uint8:
            if self.premultiplied and a.shape[2] == 4:
                alpha = np.clip(a[..., 3:4], 0.0, 1.0)
                with np.errstate(divide="ignore", invalid="ignore"):
                    rgb = np.where(alpha > 0, a[..., :3] / alpha, 0.0)
                a = np.concatenate([rgb, alpha], axis=2)
            a = np.floor(np.clip(a, 0.0, 1.0) * 255.0 + 0.5).astype(np.uint8)
        if self.composited and a.shape[2] == 4:
            a = a[..., :3]
        return np.ascontiguousarray(a)

    def png_bytes(self) -> bytes:
        """The image encoded as PNG (the CLI's encoder settings)."""
        return _native.encode_png(self.to_uint8())

    def save(self, path: Union[str, "os.PathLike[str]"], *, background: Sequence[float] = (0.0, 0.0, 0.0)) -> None:
        """Writes the image, in the format its suffix names, atomically (a temporary file, then
        renamed). ``.png`` is written by voxcast (the CLI's encoder); ``.jpg``/``.jpeg``,
        ``.tif``/``.tiff``, ``.webp`` and ``.bmp`` through Pillow (JPEG and BMP hold no alpha:
        the image is put over ``background``, linear RGB 0..1). Any other suffix, or Pillow
        missing, raises ``ValueError`` — never a file whose bytes disagree with its name."""
        target = os.fspath(path)
        suffix = os.path.splitext(target)[1].lower()
        if suffix == ".png":
            _native.write_png(target, self.to_uint8())
            return
        if suffix not in _PILLOW_FORMATS:
            raise ValueError(
                f"{target!r}: cannot tell the image format from {suffix or 'no suffix'!r} "
                f"(voxcast writes .png, and {', '.join(sorted(_PILLOW_FORMATS))} with Pillow)"
            )
        try:
            from PIL import Image as PILImage
        except ImportError:
            raise ValueError(f"{target!r}: writing {suffix} needs Pillow (pip install pillow); .png needs nothing") from None
        fmt, keeps_alpha = _PILLOW_FORMATS[suffix]
        a = self.to_uint8()
        if a.shape[2] == 4 and not keeps_alpha:
            a = composite_rgb8(self, background)
        directory = os.path.dirname(os.path.abspath(target))
        fd, tmp = tempfile.mkstemp(prefix=".voxcast-", suffix=suffix, dir=directory)
        try:
            with os.fdopen(fd, "wb") as out:
                PILImage.fromarray(a.squeeze(2) if a.shape[2] == 1 else a).save(out, format=fmt)
            os.replace(tmp, target)
        except BaseException:
            try:
                os.unlink(tmp)
            except OSError:
                pass
            raise

    def _repr_png_(self) -> Optional[bytes]:
        """Jupyter's display hook: the image as PNG (None for arrays that are no image)."""
        if self.ndim != 3 or self.shape[2] not in (1, 2, 3, 4) or self.size == 0:
            return None
        return self.png_bytes()


def composite_rgb8(image: np.ndarray, background: Sequence[float] = (0.0, 0.0, 0.0)) -> np.ndarray:
    """An (H, W, 3) uint8 array: a straight-alpha RGBA image over an opaque background."""
    img = image if isinstance(image, Image) else np.asarray(image).view(Image)
    a = img.to_uint8()
    if a.shape[2] == 1:
        a = np.repeat(a, 3, axis=2)
    if a.shape[2] == 3:
        return a
    rgb = a[..., :3].astype(np.float32) / 255.0
    alpha = a[..., 3:4].astype(np.float32) / 255.0
    out = rgb * alpha + np.asarray(background, dtype=np.float32) * (1.0 - alpha)
    return np.floor(np.clip(out, 0.0, 1.0) * 255.0 + 0.5).astype(np.uint8)

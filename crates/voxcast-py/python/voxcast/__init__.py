"""voxcast: direct volume rendering of numpy arrays.

    import numpy as np, voxcast
    vol = voxcast.Volume(array_zyx, spacing=(0.5, 0.5, 1.0))     # (x, y, z); no copy for C order
    tf = voxcast.TransferFunction.preset("ct-bone")
    scene = voxcast.Scene(vol, tf, camera=voxcast.Camera.orbit(azimuth=30, elevation=20),
                          mode="composite", interpolation="tricubic", shading=True)
    img = scene.render(width=512, height=512)                     # (H, W, 4) uint8
    scene.save("view.png"); scene.to_json("scene.json", volume_file="vol.npy")

Names follow the scene schema of the CLI (``bench/scenes/SCHEMA.md``, ``docs/scene.md``):
a scene written by :meth:`Scene.to_json` is what ``voxcast render`` reads, and
:meth:`Scene.from_json` reads the CLI's scene files.
"""

from ._voxcast import ENGINE_VERSION as __version__
from ._volume import DTYPES, Volume, load
from ._transfer import TransferFunction, presets
from ._camera import Camera
from ._image import Image
from ._scene import Scene
from ._animation import save_animation
from ._classify import Materials, classify

__all__ = [
    "Volume",
    "load",
    "TransferFunction",
    "presets",
    "Camera",
    "Scene",
    "Image",
    "save_animation",
    "classify",
    "Materials",
    "DTYPES",
    "__version__",
    "Viewer",
]


def __getattr__(name: str):  # type: ignore[no-untyped-def]
    # The notebook widget imports anywidget: loaded when first asked for, so the package works
    # without it.
    if name == "Viewer":
        from ._widget import Viewer

        return Viewer
    raise AttributeError(f"module 'voxcast' has no attribute {name!r}")

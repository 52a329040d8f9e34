"""voxcast's napari plugin (npe2 manifest ``napari.yaml``): a reader for every format voxcast
opens and a dock widget that renders an image layer with voxcast at napari's 3D camera.

Installed with ``pip install 'voxcast[napari]'``; napari finds it through the
``napari.manifest`` entry point. The camera mapping is in :mod:`voxcast.napari._camera`.
"""

from ._camera import CameraMapping, LayerFrame, layer_matrix, map_camera
from ._reader import napari_get_reader, read
from ._render import RenderSettings, render_layer

__all__ = [
    "CameraMapping", "LayerFrame", "RenderSettings", "layer_matrix", "map_camera",
    "napari_get_reader", "read", "render_layer",
]


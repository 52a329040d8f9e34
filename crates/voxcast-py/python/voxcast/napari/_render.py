"""Rendering a napari image layer with voxcast at napari's camera (no Qt: the widget and the
tests call this)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Dict, Optional, Tuple

import numpy as np

from .._image import Image
from .._scene import Scene
from .._transfer import TransferFunction
from .._volume import Volume
from ._camera import CameraMapping, LayerFrame, layer_matrix, map_camera

#: The most voxels a multiscale layer's level may have to be rendered (finer levels are skipped).
MAX_VOXELS = 1 << 27
#: ``transfer_function`` value that means: napari's colormap over the layer's contrast limits.
FROM_LAYER = "napari colormap"


@dataclass
class RenderSettings:
    """What the dock widget sets: voxcast's classification, filters, shading and lighting."""

    transfer_function: str = FROM_LAYER
    #: Peak opacity of the ramp built from the napari colormap (per unit distance).
    opacity: float = 0.3
    mode: str = "composite"
    interpolation: str = "trilinear"
    classification: str = "post"
    step: float = 0.5
    shading: bool = True
    ambient: float = 0.2
    diffuse: float = 0.7
    specular: float = 0.3
    shininess: float = 10.0
    #: "headlight" or "directional" (then ``light_direction``, towards the light, napari world z y x).
    light: str = "headlight"
    light_direction: Tuple[float, float, float] = (-1.0, -1.0, 1.0)
    #: Image pixels per canvas pixel.
    scale: float = 1.0
    background: Tuple[float, float, float] = (0.0, 0.0, 0.0)
    extra: Dict[str, Any] = field(default_factory=dict)


def pick_level(layer: Any, max_voxels: int = MAX_VOXELS) -> int:
    """The finest level of a multiscale layer within ``max_voxels`` (0 for plain layers)."""
    if not getattr(layer, "multiscale", False):
        return 0
    for i, level in enumerate(layer.data):
        if int(np.prod(level.shape)) <= max_voxels:
            return i
    return len(layer.data) - 1


def layer_transfer_function(layer: Any, opacity: float) -> TransferFunction:
    """napari's look as a transfer function: the layer's colormap over its contrast limits, with
    opacity rising linearly from 0 to ``opacity`` across them (data units)."""
    lo, hi = (float(v) for v in layer.contrast_limits)
    if not hi > lo:
        hi = lo + 1.0
    cmap = layer.colormap
    controls = np.asarray(cmap.controls, dtype=float)
    colors = np.asarray(cmap.colors, dtype=float)[:, :3]
    if len(controls) != len(colors):  # "zero" interpolation has one more control than colours
        controls = np.linspace(0.0, 1.0, len(colors))
    color = [(lo + float(c) * (hi - lo), tuple(float(x) for x in rgb)) for c, rgb in zip(controls, colors)]
    return TransferFunction([(lo, 0.0), (hi, float(opacity))], color, space="data")


def render_layer(
    layer: Any,
    napari_camera: Any,
    canvas_size: Tuple[int, int],
    settings: Optional[RenderSettings] = None,
    displayed: Tuple[int, ...] = (0, 1, 2),
) -> Tuple[Image, CameraMapping, Scene]:
    """Renders ``layer`` (a 3-D image layer) with voxcast as napari's camera shows it on a canvas
    of ``canvas_size`` (height, width); returns the RGBA image (already flipped when the mapping
    mirrors), the mapping and the scene (``scene.to_json`` reproduces it in the CLI, mirror aside)."""
    s = settings or RenderSettings()
    if getattr(layer, "rgb", False):
        raise ValueError(f"layer '{layer.name}' is RGB; voxcast renders scalar volumes")
    level = pick_level(layer)
    data = layer.data[level] if getattr(layer, "multiscale", False) else layer.data
    frame = LayerFrame.from_matrix(layer_matrix(layer, level))
    volume = Volume(np.asarray(data), spacing=frame.spacing_xyz, origin=(0.0, 0.0, 0.0))
    mapping = map_camera(napari_camera, frame, volume.bounds, canvas_size, displayed, s.scale)
    if s.transfer_function == FROM_LAYER:
        tf: Any = layer_transfer_function(layer, s.opacity)
    else:
        tf = TransferFunction.preset(s.transfer_function)
    shading: Dict[str, Any] = {
        "enabled": bool(s.shading), "ambient": s.ambient, "diffuse": s.diffuse,
        "specular": s.specular, "shininess": s.shininess, "light": s.light,
    }
    if s.light == "directional":
        shading["light_direction"] = [float(x) for x in frame.vector(s.light_direction)]
    scene = Scene(
        volume, tf, camera=mapping.camera, shading=shading, width=mapping.width, height=mapping.height,
        mode=s.mode, interpolation=s.interpolation, classification=s.classification, step=s.step,
        background=s.background, **s.extra,
    )
    image = scene.render()
    if mapping.mirror:
        image = np.ascontiguousarray(image[:, ::-1]).view(Image)
    return image, mapping, scene

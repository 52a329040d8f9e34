"""napari's 3D camera as a voxcast camera, exactly.

napari (``napari.components.Camera``) describes the view in the *scene* coordinates of the three
displayed dimensions (``viewer.dims.displayed``, napari's (z, y, x) order): ``center`` (the point
at the middle of the canvas), ``zoom`` (canvas pixels per world unit), ``angles`` (Euler angles,
turned into ``view_direction`` and ``up_direction`` by napari itself), ``perspective`` (vispy's
vertical field of view in degrees, 0 = orthographic) and ``orientation`` (which way the axes
point; ``handedness`` says whether it mirrors). What vispy draws from these (napari's
``_vispy/camera.py``, vispy's ``PerspectiveCamera``): the canvas height spans ``height / zoom``
world units at the centre's depth; with ``perspective`` > 0 the eye sits at
``(height / zoom) / (2 tan(perspective / 2))`` from the centre, against ``view_direction``;
the canvas's right is ``view × up`` for a right-handed orientation, ``up × view`` for a mirrored
one.

voxcast renders the layer's own array (no copy) in its grid frame: ``p = (x, y, z)`` = the data
index (z, y, x) reversed times the layer's spacing. A napari layer maps data index ``i`` to world
``w = A i + b`` (``scale``, ``rotate``, ``translate`` and ``affine`` together); with
``A = R diag(s)`` (R orthonormal: rotations and flips; shear is refused) the world point ``w`` is
the voxcast point ``p = P Rᵀ (w − b)``, P reversing the axis order. Every camera point and
direction goes through that map. voxcast's image right is ``forward × up`` in its (x, y, z)
frame; the axis reversal P mirrors, so when napari's right maps to voxcast's left the rendered
image is flipped left–right — exact, since the ray through pixel column ``W − 1 − j`` of the
mirrored camera is the mirror image of the ray through column ``j`` (shading and headlight
included: lighting is invariant under the mirror).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Sequence, Tuple

import numpy as np

from .._camera import Camera

#: Reverses an axis order: napari's (z, y, x) ↔ voxcast's (x, y, z).
_P = np.eye(3)[::-1]


@dataclass(frozen=True)
class LayerFrame:
    """Where a 3-D layer's voxels are in napari's world: ``w = rotation @ (spacing * i) + offset``
    for data index ``i`` (z, y, x), with ``rotation`` orthonormal (det ±1)."""

    rotation: np.ndarray
    spacing_zyx: Tuple[float, float, float]
    offset: np.ndarray

    @classmethod
    def from_matrix(cls, matrix: Any) -> "LayerFrame":
        """From a 4×4 data → world affine (napari's order, z y x); refuses shear and degenerate
        scales, which a voxcast grid cannot hold."""
        m = np.asarray(matrix, dtype=float)
        if m.shape != (4, 4) or not np.all(np.isfinite(m)):
            raise ValueError(f"layer transform: expected a finite 4×4 affine matrix, got shape {m.shape}")
        linear = m[:3, :3]
        spacing = np.linalg.norm(linear, axis=0)
        if not np.all(spacing > 0):
            raise ValueError(f"layer transform: an axis has zero scale ({spacing.tolist()})")
        rotation = linear / spacing
        gram = rotation.T @ rotation
        if not np.allclose(gram, np.eye(3), atol=1e-6):
            raise ValueError(
                "layer transform: the data axes are not perpendicular in the world (the layer has shear); "
                "voxcast renders rectilinear grids only"
            )
        return cls(rotation, tuple(float(s) for s in spacing), m[:3, 3].copy())  # type: ignore[arg-type]

    @property
    def spacing_xyz(self) -> Tuple[float, float, float]:
        """The voxcast volume's spacing (x, y, z)."""
        z, y, x = self.spacing_zyx
        return (x, y, z)

    def point(self, world_zyx: Any) -> np.ndarray:
        """A world point (napari, z y x) in the voxcast volume's frame (x, y, z)."""
        return _P @ self.rotation.T @ (np.asarray(world_zyx, dtype=float) - self.offset)

    def vector(self, world_zyx: Any) -> np.ndarray:
        """A world direction (napari, z y x) in the voxcast volume's frame (x, y, z)."""
        return _P @ self.rotation.T @ np.asarray(world_zyx, dtype=float)


def layer_matrix(layer: Any, level: int = 0) -> np.ndarray:
    """The 4×4 data → world affine of a 3-D napari layer (its ``scale``, ``translate``,
    ``rotate``, ``shear`` and ``affine``; for a multiscale layer, level ``level`` through
    napari's ``downsample_factors``)."""
    from napari.utils.transforms import Affine

    if layer.ndim != 3:
        raise ValueError(f"layer '{layer.name}' has {layer.ndim} dimensions; voxcast renders 3-D image layers")
    physical = Affine(scale=layer.scale, translate=layer.translate, rotate=layer.rotate, shear=layer.shear)
    m = np.asarray(layer.affine.affine_matrix, dtype=float) @ np.asarray(physical.affine_matrix, dtype=float)
    if getattr(layer, "multiscale", False) and level:
        factors = np.asarray(layer.downsample_factors[level], dtype=float)
        m = m @ np.diag([*factors, 1.0])
    return m


@dataclass(frozen=True)
class CameraMapping:
    """A voxcast camera for napari's view, the image size, and whether to flip it left–right."""

    camera: Camera
    width: int
    height: int
    mirror: bool


def scene_to_world(displayed: Sequence[int], ndim: int = 3) -> np.ndarray:
    """The permutation taking napari's scene coordinates (the displayed dims, in display order)
    to world axes (0, 1, 2) of a 3-D world."""
    if sorted(displayed) != list(range(ndim)) or ndim != 3:
        raise ValueError(f"voxcast renders a 3-D world with its three dimensions displayed, got {tuple(displayed)} of {ndim}")
    q = np.zeros((3, 3))
    for i, d in enumerate(displayed):
        q[d, i] = 1.0
    return q


def map_camera(
    napari_camera: Any,
    frame: LayerFrame,
    bounds_xyz: Tuple[Sequence[float], Sequence[float]],
    canvas_size: Tuple[int, int],
    displayed: Sequence[int] = (0, 1, 2),
    scale: float = 1.0,
) -> CameraMapping:
    """The voxcast camera that sees what napari's ``napari_camera`` shows on a canvas of
    ``canvas_size`` (height, width) pixels, for a volume in ``frame`` whose box (voxcast frame) is
    ``bounds_xyz``; the image is ``scale`` × the canvas (same view, more or fewer pixels)."""
    height_px, width_px = (int(canvas_size[0]), int(canvas_size[1]))
    if height_px < 1 or width_px < 1:
        raise ValueError(f"the canvas has no area ({width_px}×{height_px} pixels)")
    zoom = float(napari_camera.zoom)
    if not (zoom > 0 and math.isfinite(zoom)):
        raise ValueError(f"napari camera zoom must be a positive number, got {zoom}")
    q = scene_to_world(displayed)
    center_w = q @ np.asarray(napari_camera.center, dtype=float)[-3:]
    view_w = q @ np.asarray(napari_camera.view_direction, dtype=float)
    up_w = q @ np.asarray(napari_camera.up_direction, dtype=float)
    handed = -1.0 if str(getattr(napari_camera, "handedness", "right")).lower().endswith("left") else 1.0
    # The canvas's right in napari's scene frame (checked against napari's own screenshots in the
    # tests), carried to the world like the other vectors.
    right_s = handed * np.cross(napari_camera.view_direction, napari_camera.up_direction)
    right_w = q @ right_s

    target = frame.point(center_w)
    forward = frame.vector(view_w)
    forward /= np.linalg.norm(forward)
    up = frame.vector(up_w)
    up -= forward * float(forward @ up)
    up /= np.linalg.norm(up)
    right = frame.vector(right_w)
    mirror = bool(np.cross(forward, up) @ right < 0)

    half_height = height_px / zoom / 2.0  # world units at the centre's depth
    fov = float(napari_camera.perspective)
    if fov > 0:
        distance = half_height / math.tan(math.radians(fov) / 2.0)
        projection = "perspective"
    else:
        # Orthographic: voxcast starts rays at the eye plane, so put it outside the box; the window
        # is the perspective one at the target's depth, so the angle sets its size.
        lo, hi = (np.asarray(b, dtype=float) for b in bounds_xyz)
        distance = float(np.linalg.norm(target - (lo + hi) / 2) + np.linalg.norm(hi - lo) + 1.0)
        fov = math.degrees(2.0 * math.atan(half_height / distance))
        projection = "orthographic"
    eye = target - forward * distance
    camera = Camera(
        eye=tuple(eye), target=tuple(target), up=tuple(up), projection=projection, fov_y_deg=fov,
    )
    width = max(1, int(round(width_px * scale)))
    height = max(1, int(round(height_px * scale)))
    return CameraMapping(camera, width, height, mirror)

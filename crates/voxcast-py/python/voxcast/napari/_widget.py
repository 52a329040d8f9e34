"""The dock widget: renders the chosen image layer with voxcast at napari's current 3D camera,
with voxcast's transfer functions, filters, classification, shading and lighting, into a new
layer or a PNG file."""

from __future__ import annotations

from pathlib import Path
from typing import Any, Optional, Tuple

import numpy as np
from qtpy.QtWidgets import (
    QCheckBox, QComboBox, QDoubleSpinBox, QFileDialog, QFormLayout, QHBoxLayout, QLabel,
    QPushButton, QVBoxLayout, QWidget,
)

from .._image import Image, composite_rgb8
from .._transfer import presets
from ._render import FROM_LAYER, RenderSettings, render_layer

MODES = ("composite", "mip", "minip", "average", "isosurface")
INTERPOLATIONS = ("trilinear", "nearest", "tricubic", "catmull-rom", "bspline")
CLASSIFICATIONS = ("post", "pre", "preintegrated")
LIGHTS = ("headlight", "directional")


def canvas_size(viewer: Any) -> Tuple[int, int]:
    """The canvas's (height, width) in pixels, as napari's camera model sees it."""
    canvas = getattr(viewer, "canvas", None)
    size = getattr(canvas, "size", None) if canvas is not None else None
    if size is None:
        size = getattr(viewer, "_canvas_size")
    return (int(size[0]), int(size[1]))


def viewer_camera(viewer: Any) -> Any:
    """napari's camera model (``viewer.scene.camera`` since napari 0.9, ``viewer.camera`` before)."""
    scene = getattr(viewer, "scene", None)
    camera = getattr(scene, "camera", None)
    return camera if camera is not None else viewer.camera


def _spin(value: float, lo: float, hi: float, step: float, decimals: int = 2) -> QDoubleSpinBox:
    box = QDoubleSpinBox()
    box.setRange(lo, hi)
    box.setSingleStep(step)
    box.setDecimals(decimals)
    box.setValue(value)
    return box


def _combo(items: Any, current: str) -> QComboBox:
    box = QComboBox()
    box.addItems(list(items))
    box.setCurrentText(current)
    return box


class VoxcastWidget(QWidget):
    """voxcast's render of the current image layer at napari's 3D camera."""

    def __init__(self, napari_viewer: Any, parent: Optional[QWidget] = None) -> None:
        super().__init__(parent)  # type: ignore[arg-type]
        self.viewer = napari_viewer
        d = RenderSettings()
        self.layer_box = QComboBox()
        self.tf_box = _combo([FROM_LAYER, *presets()], d.transfer_function)
        self.opacity = _spin(d.opacity, 0.0, 1.0, 0.05)
        self.mode = _combo(MODES, d.mode)
        self.interpolation = _combo(INTERPOLATIONS, d.interpolation)
        self.classification = _combo(CLASSIFICATIONS, d.classification)
        self.step = _spin(d.step, 0.05, 4.0, 0.05)
        self.shading = QCheckBox("shading")
        self.shading.setChecked(d.shading)
        self.ambient = _spin(d.ambient, 0.0, 1.0, 0.05)
        self.diffuse = _spin(d.diffuse, 0.0, 1.0, 0.05)
        self.specular = _spin(d.specular, 0.0, 1.0, 0.05)
        self.shininess = _spin(d.shininess, 1.0, 200.0, 1.0, 1)
        self.light = _combo(LIGHTS, d.light)
        self.scale = _spin(d.scale, 0.1, 4.0, 0.25)
        self.render_button = QPushButton("Render as layer")
        self.save_button = QPushButton("Save PNG…")
        self.status = QLabel("")
        self.status.setWordWrap(True)
        self.preview = QLabel("")  # the last render, scaled to the panel's width
        self.preview.setMinimumHeight(0)

        form = QFormLayout()
        form.addRow("layer", self.layer_box)
        form.addRow("transfer function", self.tf_box)
        form.addRow("peak opacity", self.opacity)
        form.addRow("mode", self.mode)
        form.addRow("interpolation", self.interpolation)
        form.addRow("classification", self.classification)
        form.addRow("step (voxels)", self.step)
        form.addRow(self.shading)
        form.addRow("ambient", self.ambient)
        form.addRow("diffuse", self.diffuse)
        form.addRow("specular", self.specular)
        form.addRow("shininess", self.shininess)
        form.addRow("light", self.light)
        form.addRow("pixels per canvas pixel", self.scale)
        buttons = QHBoxLayout()
        buttons.addWidget(self.render_button)
        buttons.addWidget(self.save_button)
        layout = QVBoxLayout(self)
        layout.addLayout(form)
        layout.addLayout(buttons)
        layout.addWidget(self.status)
        layout.addWidget(self.preview)
        layout.addStretch(1)

        self.render_button.clicked.connect(lambda: self.render_to_layer())
        self.save_button.clicked.connect(lambda: self._save_dialog())
        for event in ("inserted", "removed", "reordered"):
            getattr(self.viewer.layers.events, event).connect(self._refresh_layers)
        self.viewer.layers.selection.events.active.connect(self._refresh_layers)
        self._refresh_layers()

    # The layers voxcast can render: 3-D scalar image layers, not its own output.
    def _candidates(self) -> list:
        from napari.layers import Image as ImageLayer

        return [
            layer for layer in self.viewer.layers
            if isinstance(layer, ImageLayer) and not layer.rgb and layer.ndim == 3
        ]

    def _refresh_layers(self, *_: Any) -> None:
        names = [layer.name for layer in self._candidates()]
        active = self.viewer.layers.selection.active
        current = active.name if active is not None and active.name in names else self.layer_box.currentText()
        self.layer_box.blockSignals(True)
        self.layer_box.clear()
        self.layer_box.addItems(names)
        if current in names:
            self.layer_box.setCurrentText(current)
        self.layer_box.blockSignals(False)

    def settings(self) -> RenderSettings:
        """The controls' values."""
        return RenderSettings(
            transfer_function=self.tf_box.currentText(), opacity=self.opacity.value(),
            mode=self.mode.currentText(), interpolation=self.interpolation.currentText(),
            classification=self.classification.currentText(), step=self.step.value(),
            shading=self.shading.isChecked(), ambient=self.ambient.value(), diffuse=self.diffuse.value(),
            specular=self.specular.value(), shininess=self.shininess.value(), light=self.light.currentText(),
            scale=self.scale.value(),
        )

    def layer(self) -> Any:
        """The layer chosen in the widget."""
        name = self.layer_box.currentText()
        for layer in self._candidates():
            if layer.name == name:
                return layer
        raise ValueError("no 3-D image layer to render: open a volume first")

    def render_image(self) -> Image:
        """voxcast's image of the chosen layer at napari's current camera (RGBA uint8)."""
        if self.viewer.dims.ndisplay != 3:
            raise ValueError("napari shows 2D: switch to the 3D view (the voxcast render follows its 3D camera)")
        layer = self.layer()
        image, mapping, _scene = render_layer(
            layer, viewer_camera(self.viewer), canvas_size(self.viewer), self.settings(),
            tuple(self.viewer.dims.displayed),
        )
        self.status.setText(
            f"{mapping.width}×{mapping.height}, {mapping.camera.projection}"
            + (", mirrored to napari's handedness" if mapping.mirror else "")
        )
        self._show_preview(image)
        return image

    def _show_preview(self, image: Image) -> None:
        from qtpy.QtCore import Qt
        from qtpy.QtGui import QImage, QPixmap

        # Over the render's background, as napari's canvas shows a volume over its own.
        rgb = np.ascontiguousarray(composite_rgb8(image, self.settings().background))
        h, w = rgb.shape[:2]
        qimage = QImage(rgb.tobytes(), w, h, 3 * w, QImage.Format.Format_RGB888).copy()
        # Never wider than the panel already is (a wider panel would shrink napari's canvas).
        width = min(320, max(120, self.width() - 24))
        self.preview.setPixmap(QPixmap.fromImage(qimage).scaledToWidth(width, Qt.TransformationMode.SmoothTransformation))

    def render_to_layer(self) -> Any:
        """Renders and adds the picture as an RGBA image layer ("voxcast: NAME")."""
        try:
            image = self.render_image()
        except (ValueError, OSError, RuntimeError) as e:
            self.status.setText(f"error: {e}")
            raise
        name = f"voxcast: {self.layer_box.currentText()}"
        data = np.asarray(image)
        # A picture, not a volume: it covers the area the canvas showed, centred on the camera's
        # centre (seen so in the 2D view), so the world's extent and the 3D view stay as they are.
        pixel = 1.0 / (float(viewer_camera(self.viewer).zoom) * self.scale.value())
        center = np.asarray(viewer_camera(self.viewer).center, dtype=float)[-2:]
        translate = center - pixel * (np.asarray(data.shape[:2], dtype=float) - 1) / 2
        if name in self.viewer.layers:
            existing = self.viewer.layers[name]
            existing.data = data
            existing.scale = (pixel, pixel)
            existing.translate = tuple(translate)
            return existing
        return self.viewer.add_image(data, name=name, rgb=True, scale=(pixel, pixel), translate=tuple(translate))

    def save_png(self, path: Any) -> Path:
        """Renders and writes the picture to ``path`` (PNG, written atomically)."""
        try:
            image = self.render_image()
        except (ValueError, OSError, RuntimeError) as e:
            self.status.setText(f"error: {e}")
            raise
        out = Path(path)
        image.save(out)
        self.status.setText(self.status.text() + f"; saved {out}")
        return out

    def _save_dialog(self) -> None:
        path, _ = QFileDialog.getSaveFileName(self, "Save the voxcast render", "voxcast.png", "PNG (*.png)")
        if path:
            try:
                self.save_png(path)
            except (ValueError, OSError, RuntimeError):
                pass  # the status line says what went wrong

"""Transfer functions: presets, explicit points, matplotlib colormaps."""

from __future__ import annotations

import json
import os
from typing import Any, Dict, List, Optional, Sequence, Tuple, Union

import numpy as np

from . import _voxcast as _native

OpacityPoints = Sequence[Tuple[float, float]]
ColorPoints = Sequence[Tuple[float, Sequence[float]]]


def presets() -> Dict[str, str]:
    """The engine's transfer-function presets: name → what it is for."""
    return dict(_native.presets())


def _opacity_points(name: str, points: Any) -> List[List[float]]:
    try:
        out = [[float(p), float(a)] for p, a in points]
    except (TypeError, ValueError):
        raise ValueError(f"transfer_function.{name}: expected (position, value) pairs, got {points!r}") from None
    return out


def _color_points(points: Any) -> List[List[Any]]:
    out = []
    try:
        for p, c in points:
            rgb = [float(v) for v in c]
            if len(rgb) != 3:
                raise ValueError
            out.append([float(p), rgb])
    except (TypeError, ValueError):
        raise ValueError(f"transfer_function.color: expected (position, (r, g, b)) pairs, got {points!r}") from None
    return out


class TransferFunction:
    """Classification: piecewise-linear colour and opacity over the data values.

    Mirrors the scene's ``transfer_function`` section key for key: ``opacity`` is a list of
    (position, opacity) points, ``color`` of (position, (r, g, b)) points in 0..1, ``space`` is
    ``"normalized"`` (positions in [0, 1] over the volume's min..max) or ``"data"`` (data
    units), ``unit_distance`` the segment length (voxels) the opacities hold for, and
    ``gradient_opacity`` optional (gradient magnitude, factor) points. With ``preset`` the
    named preset is the base and the other keys replace its parts. ``two_d`` is a 2D transfer
    function over (value, gradient magnitude), the scene's ``transfer_function.two_d`` dict
    (``primitives``: box, triangle, gaussian, one-d; see docs/transfer.md); it classifies
    composite rendering instead of the points, which it then does not need. ``materials``
    gives colour and opacity per material (the scene's ``transfer_function.materials``;
    :meth:`voxcast.Materials.transfer_function` makes one from a fit). Checked on
    construction (``ValueError`` naming the key).
    """

    __slots__ = ("_spec", "_resolved")

    def __init__(
        self,
        opacity: Optional[OpacityPoints] = None,
        color: Optional[ColorPoints] = None,
        *,
        space: Optional[str] = None,
        unit_distance: Optional[float] = None,
        gradient_opacity: Optional[OpacityPoints] = None,
        preset: Optional[str] = None,
        two_d: Optional[Dict[str, Any]] = None,
        materials: Optional[Dict[str, Any]] = None,
        preset_file: Optional[Union[str, "os.PathLike[str]"]] = None,
        colormap: Optional[Dict[str, Any]] = None,
    ) -> None:
        spec: Dict[str, Any] = {}
        if preset is not None:
            spec["preset"] = str(preset)
        if preset_file is not None:
            # Absolute: the function (and a scene saved with it) finds the file from anywhere.
            spec["preset_file"] = os.path.abspath(os.fspath(preset_file))
        if colormap is not None:
            if not isinstance(colormap, dict):
                raise ValueError(f"transfer_function.colormap: expected a dict, got {type(colormap).__name__}")
            cm = json.loads(json.dumps(colormap))
            if isinstance(cm.get("file"), str):
                cm["file"] = os.path.abspath(cm["file"])
            spec["colormap"] = cm
        if space is not None:
            spec["space"] = space
        if opacity is not None:
            spec["opacity"] = _opacity_points("opacity", opacity)
        if color is not None:
            spec["color"] = _color_points(color)
        if unit_distance is not None:
            spec["unit_distance"] = float(unit_distance)
        if gradient_opacity is not None:
            spec["gradient_opacity"] = _opacity_points("gradient_opacity", gradient_opacity)
        if two_d is not None:
            if not isinstance(two_d, dict):
                raise ValueError(f"transfer_function.two_d: expected a dict, got {type(two_d).__name__}")
            spec["two_d"] = json.loads(json.dumps(two_d))
        if materials is not None:
            if not isinstance(materials, dict):
                raise ValueError(f"transfer_function.materials: expected a dict, got {type(materials).__name__}")
            spec["materials"] = json.loads(json.dumps(materials))
        self._set(spec)

    def _set(self, spec: Dict[str, Any]) -> None:
        self._resolved = json.loads(_native.resolve_transfer_function(json.dumps(spec)))
        self._spec = spec

    @classmethod
    def preset(cls, name: str, **overrides: Any) -> "TransferFunction":
        """A named preset (see :func:`voxcast.presets`); keyword arguments (``opacity``,
        ``color``, ``space``, ``unit_distance``, ``gradient_opacity``) replace its parts."""
        return cls(preset=name, **overrides)

    @classmethod
    def from_preset_file(cls, path: Union[str, "os.PathLike[str]"], name: str, **overrides: Any) -> "TransferFunction":
        """Entry ``name`` of a 3D Slicer ``presets.xml`` (its scalar and gradient opacity and
        colour transfer), or a ParaView colour-map JSON's map ``name`` as the colours of the
        grayscale ramp (``voxcast presets list FILE`` lists both). The scene keys
        ``preset_file``/``preset`` and ``colormap``; a Slicer preset's shading and
        interpolation are the scene's to set (``shading=``, ``interpolation=``)."""
        path = os.fspath(path)
        names = {e["name"]: e["kind"] for e in _native.preset_file_entries(path)}
        if name not in names:
            raise ValueError(f"{path}: no entry '{name}' (entries: {', '.join(sorted(names)) or 'none'})")
        if names[name] == "colormap":
            base = dict(preset="grayscale")
            base.update(overrides)
            return cls(colormap={"file": path, "name": name}, **base)
        return cls(preset=name, preset_file=path, **overrides)

    @classmethod
    def from_dict(cls, spec: Dict[str, Any]) -> "TransferFunction":
        """From a scene's ``transfer_function`` section (a dict with the schema's keys)."""
        self = cls.__new__(cls)
        self._set(json.loads(json.dumps(spec)))
        return self

    @classmethod
    def from_colormap(
        cls,
        cmap: Any,
        opacity: Union[float, OpacityPoints] = 0.2,
        *,
        samples: int = 32,
        range: Optional[Tuple[float, float]] = None,
        unit_distance: Optional[float] = None,
        gradient_opacity: Optional[OpacityPoints] = None,
    ) -> "TransferFunction":
        """Colours from a matplotlib colormap (a name such as ``"viridis"``, or a Colormap).

        The colormap is sampled at ``samples`` evenly spaced points over the data range (the
        colormap's RGB values are used as they are). ``opacity`` is either a number, the top of
        a linear ramp from 0, or explicit points. Without ``range`` positions are normalized;
        with ``range=(lo, hi)`` the colormap spans those data values (``space="data"``).
        Needs matplotlib, imported only here.
        """
        if samples < 2:
            raise ValueError(f"samples must be at least 2, got {samples}")
        if isinstance(cmap, str):
            try:
                import matplotlib
            except ImportError:
                raise ImportError(
                    "TransferFunction.from_colormap needs matplotlib for colormap names: pip install matplotlib"
                ) from None
            try:
                colormap = matplotlib.colormaps[cmap]
            except KeyError:
                raise ValueError(f"unknown matplotlib colormap '{cmap}'") from None
        elif callable(cmap):
            colormap = cmap
        else:
            raise TypeError(f"cmap must be a colormap name or a matplotlib Colormap, not {type(cmap).__name__}")
        t = np.linspace(0.0, 1.0, samples)
        rgba = np.asarray(colormap(t), dtype=np.float64)
        if rgba.ndim != 2 or rgba.shape[1] < 3:
            raise ValueError(f"the colormap returned an array of shape {rgba.shape}, expected (N, 3 or 4)")
        lo, hi = (0.0, 1.0) if range is None else (float(range[0]), float(range[1]))
        if not hi > lo:
            raise ValueError(f"range must be (lo, hi) with hi > lo, got {range!r}")
        pos = lo + t * (hi - lo)
        color = [(float(p), tuple(np.clip(c[:3], 0.0, 1.0))) for p, c in zip(pos, rgba)]
        if np.isscalar(opacity):
            points: Any = [(lo, 0.0), (hi, float(opacity))]  # type: ignore[arg-type]
        else:
            points = opacity
        return cls(
            points,
            color,
            space="normalized" if range is None else "data",
            unit_distance=unit_distance,
            gradient_opacity=gradient_opacity,
        )

    def to_dict(self) -> Dict[str, Any]:
        """The scene's ``transfer_function`` section: the preset name and the keys given."""
        return json.loads(json.dumps(self._spec))

    def resolved(self) -> Dict[str, Any]:
        """The function the engine renders with (preset and overrides merged)."""
        return json.loads(json.dumps(self._resolved))

    @property
    def preset_name(self) -> Optional[str]:
        """The preset this function starts from, or None."""
        return self._spec.get("preset")

    @property
    def space(self) -> str:
        """``"normalized"`` or ``"data"``."""
        return self._resolved["space"]

    @property
    def opacity(self) -> List[Tuple[float, float]]:
        """The (position, opacity) points."""
        return [tuple(p) for p in self._resolved["opacity"]]  # type: ignore[misc]

    @property
    def color(self) -> List[Tuple[float, Tuple[float, float, float]]]:
        """The (position, (r, g, b)) points."""
        return [(p, tuple(c)) for p, c in self._resolved["color"]]  # type: ignore[misc]

    @property
    def unit_distance(self) -> float:
        """The segment length (voxels) the opacities hold for."""
        return float(self._resolved["unit_distance"])

    @property
    def gradient_opacity(self) -> Optional[List[Tuple[float, float]]]:
        """(gradient magnitude, factor) points, or None."""
        g = self._resolved.get("gradient_opacity")
        return None if g is None else [tuple(p) for p in g]  # type: ignore[misc]

    @property
    def two_d(self) -> Optional[Dict[str, Any]]:
        """The 2D transfer function (the scene's ``transfer_function.two_d``), or None."""
        t = self._spec.get("two_d")
        return None if t is None else json.loads(json.dumps(t))

    def plot(self, volume: Any = None, ax: Any = None) -> Any:
        """Draws the function with matplotlib (on ``ax``, or a new figure): the opacity curve
        filled with the colour map, over ``volume``'s histogram (log scale) when given.
        Returns the axes."""
        from ._plot import plot

        return plot(self, volume, ax)

    def to_png(self, volume: Any = None, size: Tuple[int, int] = (512, 160)) -> bytes:
        """The function as a PNG (no matplotlib needed): ``volume``'s histogram (log counts)
        behind the opacity curve, the colour map and its opacity-weighted version below."""
        from ._plot import transfer_function_png

        return transfer_function_png(self, volume, size)

    def colorbar(self, volume: Any = None, width: int = 256, height: int = 16) -> np.ndarray:
        """A colour bar: an (height, width, 4) uint8 RGBA strip, opacity as alpha, low values
        left (over ``volume``'s range for normalized functions)."""
        from ._plot import colorbar

        return colorbar(self, volume, width, height)

    def _repr_png_(self) -> bytes:
        """Jupyter's display hook: the function drawn (see :meth:`to_png`)."""
        return self.to_png()

    def __eq__(self, other: object) -> bool:
        return isinstance(other, TransferFunction) and self._spec == other._spec

    def __repr__(self) -> str:
        if self.preset_name is not None:
            extra = ", ".join(f"{k}=…" for k in self._spec if k != "preset")
            return f"voxcast.TransferFunction.preset({self.preset_name!r}{', ' + extra if extra else ''})"
        return f"voxcast.TransferFunction({len(self.opacity)} opacity points, {len(self.color)} colour points, space={self.space!r})"

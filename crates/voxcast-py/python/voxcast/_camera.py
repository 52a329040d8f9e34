"""The camera: an orbit around the volume's centre, or an explicit eye and target."""

from __future__ import annotations

import json
from typing import Any, Dict, Optional, Sequence

from . import _voxcast as _native

#: The scene's `camera` keys.
CAMERA_KEYS = ("projection", "fov_y_deg", "direction", "distance_factor", "up", "eye", "target", "azimuth", "elevation", "view")
#: Views in the patient's frame (``view=``), as the CLI's ``--view``: the camera on that side of the
#: patient, from the volume's direction matrix (LPS).
VIEWS = ("anterior", "posterior", "left", "right", "superior", "inferior")
_VECTORS = ("direction", "up", "eye", "target")


def _engine_defaults() -> Dict[str, Any]:
    """Every scene default, taken from the engine (so Python never disagrees with it)."""
    minimal = {"volume": {"source": "<array>"}, "transfer_function": {"preset": "grayscale"}}
    return json.loads(_native.normalize_scene(json.dumps(minimal)))


DEFAULTS = _engine_defaults()


class Camera:
    """The view, with the scene schema's ``camera`` keys.

    Orbit form (the default): the eye sits at ``distance_factor`` × the volume's diagonal from
    its centre, along ``direction`` (grid axes x, y, z) turned by ``azimuth`` degrees about
    ``up`` and then ``elevation`` degrees towards it. Explicit form: ``eye`` (world units) and
    optional ``target`` (default: the volume's centre). ``projection`` is ``"perspective"`` or
    ``"orthographic"``; ``fov_y_deg`` the vertical field of view. Keys not given take the
    engine's defaults (``Camera().direction`` shows them).

    Anatomical form: ``view`` (``"anterior"``, ``"posterior"``, ``"left"``, ``"right"``,
    ``"superior"``, ``"inferior"``) puts the camera on that side of the patient using the
    volume's orientation (its direction matrix: files carry one, numpy volumes get it from
    :meth:`Volume.from_affine` & co.; identity otherwise), replacing ``direction`` and ``up``;
    ``azimuth``/``elevation`` still turn from there. The same as ``voxcast render --view``.
    """

    __slots__ = ("_spec",)

    def __init__(
        self,
        *,
        projection: Optional[str] = None,
        fov_y_deg: Optional[float] = None,
        direction: Optional[Sequence[float]] = None,
        distance_factor: Optional[float] = None,
        up: Optional[Sequence[float]] = None,
        eye: Optional[Sequence[float]] = None,
        target: Optional[Sequence[float]] = None,
        azimuth: Optional[float] = None,
        elevation: Optional[float] = None,
        view: Optional[str] = None,
    ) -> None:
        given = dict(
            projection=projection, fov_y_deg=fov_y_deg, direction=direction, distance_factor=distance_factor,
            up=up, eye=eye, target=target, azimuth=azimuth, elevation=elevation, view=view,
        )
        self._spec = _clean({k: v for k, v in given.items() if v is not None})

    @classmethod
    def orbit(
        cls,
        azimuth: float = 0.0,
        elevation: float = 0.0,
        *,
        distance_factor: Optional[float] = None,
        direction: Optional[Sequence[float]] = None,
        up: Optional[Sequence[float]] = None,
        target: Optional[Sequence[float]] = None,
        projection: Optional[str] = None,
        fov_y_deg: Optional[float] = None,
    ) -> "Camera":
        """Orbit the volume: ``azimuth`` degrees about ``up``, then ``elevation`` towards it,
        starting from ``direction`` (default: the engine's oblique view)."""
        return cls(
            azimuth=azimuth, elevation=elevation, distance_factor=distance_factor, direction=direction, up=up,
            target=target, projection=projection, fov_y_deg=fov_y_deg,
        )

    @classmethod
    def look_at(
        cls,
        eye: Sequence[float],
        target: Optional[Sequence[float]] = None,
        *,
        up: Optional[Sequence[float]] = None,
        projection: Optional[str] = None,
        fov_y_deg: Optional[float] = None,
    ) -> "Camera":
        """An explicit eye (world units) looking at ``target`` (default: the volume's centre)."""
        return cls(eye=eye, target=target, up=up, projection=projection, fov_y_deg=fov_y_deg)

    @classmethod
    def from_dict(cls, spec: Dict[str, Any]) -> "Camera":
        """From a scene's ``camera`` section."""
        unknown = set(spec) - set(CAMERA_KEYS)
        if unknown:
            raise ValueError(f"camera: unknown key(s) {sorted(unknown)} (known: {', '.join(CAMERA_KEYS)})")
        self = cls.__new__(cls)
        self._spec = _clean(spec)
        return self

    def to_dict(self) -> Dict[str, Any]:
        """The keys given (the rest are the engine's defaults)."""
        return json.loads(json.dumps(self._spec))

    def replace(self, **changes: Any) -> "Camera":
        """A copy with some keys changed (``None`` removes a key, restoring its default)."""
        spec = dict(self._spec)
        for k, v in changes.items():
            if k not in CAMERA_KEYS:
                raise ValueError(f"camera: unknown key '{k}' (known: {', '.join(CAMERA_KEYS)})")
            if v is None:
                spec.pop(k, None)
            else:
                spec[k] = v
        return Camera.from_dict(spec)

    def _get(self, key: str) -> Any:
        return self._spec.get(key, DEFAULTS["camera"].get(key))

    projection = property(lambda self: self._get("projection"), doc="perspective | orthographic.")
    fov_y_deg = property(lambda self: self._get("fov_y_deg"), doc="Vertical field of view, degrees.")
    direction = property(lambda self: self._get("direction"), doc="From the centre towards the eye (x, y, z).")
    distance_factor = property(lambda self: self._get("distance_factor"), doc="Eye distance in volume diagonals.")
    up = property(lambda self: self._get("up"), doc="The image's up direction (x, y, z).")
    eye = property(lambda self: self._get("eye"), doc="Explicit eye position (world), or None.")
    target = property(lambda self: self._get("target"), doc="Explicit target (world), or None (the centre).")
    azimuth = property(lambda self: self._get("azimuth"), doc="Orbit angle about up, degrees.")
    elevation = property(lambda self: self._get("elevation"), doc="Orbit angle towards up, degrees.")
    view = property(lambda self: self._get("view"), doc="Anatomical view (anterior, …), or None.")

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Camera) and self._spec == other._spec

    def __repr__(self) -> str:
        args = ", ".join(f"{k}={v!r}" for k, v in self._spec.items())
        return f"voxcast.Camera({args})"


def _clean(spec: Dict[str, Any]) -> Dict[str, Any]:
    """JSON-ready values: vectors as float lists, numbers as floats."""
    out: Dict[str, Any] = {}
    for k, v in spec.items():
        if v is None:
            continue
        if k in _VECTORS:
            try:
                vec = [float(x) for x in v]
            except (TypeError, ValueError):
                raise ValueError(f"camera.{k}: expected three numbers (x, y, z), got {v!r}") from None
            if len(vec) != 3:
                raise ValueError(f"camera.{k}: expected three numbers (x, y, z), got {v!r}")
            out[k] = vec
        elif k == "projection":
            out[k] = str(v)
        elif k == "view":
            if v not in VIEWS:
                raise ValueError(f"camera.view: expected one of {', '.join(VIEWS)}, got {v!r}")
            out[k] = v
        else:
            try:
                out[k] = float(v)
            except (TypeError, ValueError):
                raise ValueError(f"camera.{k}: expected a number, got {v!r}") from None
    return out

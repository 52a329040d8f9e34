"""The napari reader: every format voxcast opens, as napari image layers.

Files and DICOM folders go through ``voxcast.load`` (voxcast's own readers): the array is the
volume's voxels [z, y, x], ``scale`` its spacing and ``translate`` its origin, both reversed to
napari's (z, y, x) order. A direction matrix other than the identity (oblique or flipped
acquisitions) becomes the layer's ``rotate`` — the matrix ``P D P`` with ``D``'s columns the
grid axes' LPS unit vectors and ``P`` the (x, y, z) ↔ (z, y, x) reversal — so a voxel lands
where voxcast puts it: ``world = rotate @ (scale * index) + translate``, in LPS millimetres
listed (S, P, L). When that rotation swaps axes (a sagittal or coronal series: a grid axis
closest to another world axis), napari cannot slice it in 2D (its displayed sub-matrix is
singular), so the array's axes are reordered (a transposed view, no copy) to the world axes
they are closest to, with ``scale`` and ``rotate``'s columns reordered alike;
``metadata["voxcast"]["axes"]`` says which loader axis each layer axis is. OME-Zarr and Zarr stores become one multiscale layer: a lazy array per level,
read box by box by voxcast's store reader when napari slices it.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any, Callable, Dict, List, Optional, Tuple

import numpy as np

from .. import _voxcast as _native
from .._volume import Volume, load

LayerData = Tuple[Any, Dict[str, Any], str]

#: File name endings the reader takes (folders: DICOM series and Zarr stores).
SUFFIXES = (
    ".nii.gz", ".nii", ".hdr", ".img", ".nrrd", ".nhdr", ".mha", ".mhd", ".vti", ".vtk",
    ".tif", ".tiff", ".mrc", ".map", ".ccp4", ".dcm", ".raw", ".npy", ".zarr",
)


def napari_get_reader(path: Any) -> Optional[Callable[[Any], List[LayerData]]]:
    """npe2 reader hook: :func:`read` for one path voxcast opens (a file with a known suffix, a
    Zarr store, a folder of DICOM files), else None so napari asks other readers."""
    if isinstance(path, (list, tuple)):
        if len(path) != 1:
            return None
        path = path[0]
    p = Path(os.fspath(path))
    name = p.name.lower()
    if p.is_dir():
        return read if (_native.is_zarr_store(str(p)) or _has_files(p)) else None
    return read if name.endswith(SUFFIXES) else None


def _has_files(folder: Path) -> bool:
    """A folder worth handing to the DICOM series reader: it holds at least one file."""
    try:
        return any(e.is_file() for e in os.scandir(folder))
    except OSError:
        return False


def read(path: Any) -> List[LayerData]:
    """The layer data for one path: a single image layer (multiscale for a store)."""
    if isinstance(path, (list, tuple)):
        path = path[0]
    p = Path(os.fspath(path))
    if p.is_dir() and _native.is_zarr_store(str(p)):
        return [store_layer(p)]
    return [volume_layer(load(p), _layer_name(p))]


def _layer_name(p: Path) -> str:
    name = p.name
    for s in (".nii.gz", ".ome.zarr"):
        if name.lower().endswith(s):
            return name[: -len(s)]
    return p.stem if p.suffix else name


def volume_geometry(volume: Volume) -> Tuple[Tuple[int, int, int], Dict[str, Any]]:
    """The layer's axis order (loader axis of each layer axis, (z, y, x) = (0, 1, 2)) and its
    napari ``scale``, ``translate`` and (oblique or flipped grids) ``rotate``."""
    scale = np.asarray(volume.spacing[::-1], dtype=float)
    geometry: Dict[str, Any] = {"translate": tuple(volume.origin[::-1])}
    p = np.eye(3)[::-1]
    rotate = p @ np.asarray(volume.direction, dtype=float).T @ p  # column a: array axis a's direction
    axes = (0, 1, 2)
    nearest = tuple(int(a) for a in np.argmax(np.abs(rotate), axis=1))  # per world axis
    if sorted(nearest) == [0, 1, 2]:
        axes = nearest  # type: ignore[assignment]
        rotate = rotate[:, list(axes)]
        scale = scale[list(axes)]
    geometry["scale"] = tuple(float(x) for x in scale)
    if not np.allclose(rotate, np.eye(3), atol=1e-12):
        geometry["rotate"] = rotate
    return axes, geometry


def volume_layer(volume: Volume, name: str) -> LayerData:
    """One image layer holding a voxcast volume's voxels where voxcast puts them."""
    axes, geometry = volume_geometry(volume)
    meta: Dict[str, Any] = {"name": name, **geometry}
    meta["metadata"] = {
        "voxcast": {
            "source": (volume.source or {}).get("source"),
            "spacing": volume.spacing,
            "origin": volume.origin,
            "direction": volume.direction,
            "axes": axes,
        }
    }
    lo, hi = volume.range
    if hi > lo:
        meta["contrast_limits"] = (lo, hi)
    data = volume.to_numpy()
    return (data if axes == (0, 1, 2) else data.transpose(axes), meta, "image")


class StoreLevel:
    """One level of a Zarr store as a read-only array napari can slice: ``shape``, ``dtype``,
    ``ndim`` and ``__getitem__`` (integers and step-1 slices; other steps are taken from the
    box read), decoded chunk by chunk by voxcast's store reader."""

    def __init__(self, store: Any, level: int) -> None:
        self._store = store
        self._level = level
        _path, dims, _spacing, _origin, dtype = store.levels[level]
        self.shape: Tuple[int, int, int] = (int(dims[2]), int(dims[1]), int(dims[0]))
        self.dtype = np.dtype(dtype)
        self.ndim = 3
        self.size = int(np.prod(self.shape))

    def __len__(self) -> int:
        return self.shape[0]

    def __getitem__(self, key: Any) -> np.ndarray:
        if not isinstance(key, tuple):
            key = (key,)
        if any(k is Ellipsis for k in key):
            i = next(n for n, k in enumerate(key) if k is Ellipsis)
            key = key[:i] + (slice(None),) * (3 - len(key) + 1) + key[i + 1 :]
        key = key + (slice(None),) * (3 - len(key))
        if len(key) != 3:
            raise IndexError(f"too many indices for a 3-D array: {key!r}")
        lo: List[int] = []
        hi: List[int] = []
        post: List[Any] = []
        for k, n in zip(key, self.shape):
            if isinstance(k, (int, np.integer)):
                i = int(k) + n if k < 0 else int(k)
                if not 0 <= i < n:
                    raise IndexError(f"index {k} is out of bounds for an axis of size {n}")
                lo.append(i)
                hi.append(i + 1)
                post.append(0)
            elif isinstance(k, slice):
                start, stop, step = k.indices(n)
                if step > 0 and stop > start:
                    lo.append(start)
                    hi.append(stop)
                    post.append(slice(None, None, step))
                else:  # empty or reversed: read the axis, let numpy apply the slice
                    lo.append(0)
                    hi.append(n)
                    post.append(k)
            else:
                return np.asarray(self)[key]
        # voxcast boxes are (x, y, z); the array comes back [z, y, x].
        box = self._store.read_region(self._level, tuple(lo[::-1]), tuple(hi[::-1]))
        return box[tuple(post)]

    def __array__(self, dtype: Any = None, copy: Any = None) -> np.ndarray:
        a = self[:, :, :]
        return a.astype(dtype) if dtype is not None else a

    def __repr__(self) -> str:
        return f"voxcast.napari.StoreLevel(level={self._level}, shape={self.shape}, dtype={self.dtype})"


def store_layer(path: Path) -> LayerData:
    """A multiscale image layer of an OME-Zarr / Zarr store: every level, finest first; scale
    and translate those of level 0 (napari places the coarser levels by their shapes)."""
    store = _native.NativeStore.open(str(path))
    levels = [StoreLevel(store, i) for i in range(len(store.levels))]
    _p, _dims, spacing, origin, _dtype = store.levels[0]
    meta: Dict[str, Any] = {
        "name": store.name or _layer_name(path),
        "scale": tuple(spacing[::-1]),
        "translate": tuple(origin[::-1]),
        "multiscale": len(levels) > 1,
        "metadata": {"voxcast": {"source": str(path.resolve()), "kind": store.kind, "unit": store.unit, "warnings": store.warnings}},
    }
    data: Any = levels if len(levels) > 1 else levels[0]
    return (data, meta, "image")

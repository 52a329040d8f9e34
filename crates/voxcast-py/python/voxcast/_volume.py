"""Volumes: numpy arrays viewed without a copy where their layout allows, synthetic fields, files."""

from __future__ import annotations

import errno
import os
import warnings
from pathlib import Path
from typing import Any, Dict, Optional, Sequence, Tuple, Union

import numpy as np

from . import _voxcast as _native

#: The voxel types the engine stores (numpy names).
DTYPES = ("uint8", "int8", "uint16", "int16", "uint32", "int32", "float32", "float64")

Triple = Tuple[float, float, float]
PathLike = Union[str, "os.PathLike[str]"]

# File suffixes and the format names used in messages about files.
_FORMATS = (
    (".nii.gz", "NIfTI"), (".nii", "NIfTI"), (".hdr", "NIfTI/Analyze"), (".img", "NIfTI/Analyze"),
    (".nrrd", "NRRD"), (".nhdr", "NRRD"), (".mha", "MetaImage"), (".mhd", "MetaImage"),
    (".vti", "VTK XML image data"), (".vtk", "legacy VTK"), (".tif", "TIFF"), (".tiff", "TIFF"),
    (".mrc", "MRC/CCP4"), (".map", "MRC/CCP4"), (".ccp4", "MRC/CCP4"), (".dcm", "DICOM"),
    (".raw", "raw"),
)


def _triple(name: str, value: Any) -> Triple:
    """Three finite floats (x, y, z) from a sequence, or a scalar repeated."""
    if np.isscalar(value):
        t = (float(value),) * 3
    else:
        try:
            t = tuple(float(v) for v in value)
        except (TypeError, ValueError):
            raise ValueError(f"{name} must be three numbers (x, y, z), got {value!r}") from None
    if len(t) != 3:
        raise ValueError(f"{name} must be three numbers (x, y, z), got {value!r}")
    return t  # type: ignore[return-value]


def _voxel_dtype(a: np.ndarray) -> np.dtype:
    """The engine type an array's values are stored as (native byte order)."""
    dt = a.dtype
    if dt.kind == "b":
        return np.dtype(np.uint8)
    if dt.kind == "f" and dt.itemsize == 2:
        return np.dtype(np.float32)
    if dt.kind in "iu" and dt.itemsize == 8:
        narrow = np.dtype(np.int32 if dt.kind == "i" else np.uint32)
        info = np.iinfo(narrow)
        lo, hi = a.min(), a.max()
        return narrow if info.min <= lo and hi <= info.max else np.dtype(np.float64)
    native = dt.newbyteorder("=")
    if dt.kind in "iuf" and native.name in DTYPES:
        return native
    raise ValueError(
        f"volume: dtype {dt} is not a voxel type voxcast renders "
        f"({', '.join(DTYPES)}; bool, float16 and 64-bit integers are converted with a copy)"
    )


def _prepare(array: Any) -> Tuple[np.ndarray, bool]:
    """The C-contiguous, aligned, native array voxcast reads, and whether it is the caller's."""
    a = np.asarray(array)
    if a.ndim != 3:
        raise ValueError(f"volume: expected a 3-D array indexed [z, y, x], got a {a.ndim}-D array of shape {a.shape}")
    if a.size == 0:
        raise ValueError(f"volume: the array is empty (shape {a.shape}); every axis needs at least one grid point")
    target = _voxel_dtype(a)
    if a.dtype == target and a.flags.c_contiguous and a.flags.aligned:
        # Keep the caller's object itself (an np.memmap stays one).
        return (array, True) if isinstance(array, np.ndarray) else (a, False)
    return np.ascontiguousarray(a, dtype=target), False


class Volume:
    """A 3-D scalar volume: a regular grid of voxels with spacing and origin.

    ``Volume(array, spacing=(sx, sy, sz), origin=(ox, oy, oz))`` wraps a 3-D numpy array
    indexed ``[z, y, x]`` (x fastest in memory, as numpy's C order stores ``[z, y, x]``).
    ``spacing`` and ``origin`` are given along (x, y, z), like the scene schema's keys.

    A C-contiguous, aligned, native-endian array of uint8, int8, uint16, int16, uint32, int32,
    float32 or float64 is *not copied*: the engine reads the array's own memory
    (:attr:`is_view` is True) and keeps the array alive. Other layouts (Fortran order, strided
    views, byte-swapped) and the types bool, float16, int64/uint64 are copied once into a
    C-contiguous array of a supported type. The value range (used by ``normalized`` transfer
    functions) is computed here: make a new ``Volume`` after changing the array's values.
    """

    __slots__ = ("_native", "_array", "_is_view", "_source")

    def __init__(self, array: Any, spacing: Any = (1.0, 1.0, 1.0), origin: Any = (0.0, 0.0, 0.0)) -> None:
        a, is_view = _prepare(array)
        self._native = _native.NativeVolume.from_array(a, _triple("spacing", spacing), _triple("origin", origin))
        self._array: Optional[np.ndarray] = a
        self._is_view = is_view
        self._source: Optional[Dict[str, Any]] = None
        _warn_non_finite(self, "the array")

    @classmethod
    def _wrap(cls, native: Any, array: Optional[np.ndarray], is_view: bool, source: Optional[Dict[str, Any]]) -> "Volume":
        self = cls.__new__(cls)
        self._native = native
        self._array = array
        self._is_view = is_view
        self._source = source
        return self

    @classmethod
    def from_channels(
        cls, channels: Any, spacing: Any = (1.0, 1.0, 1.0), origin: Any = (0.0, 0.0, 0.0)
    ) -> "Volume":
        """A multi-channel volume (a fluorescence stack: one channel per stain), rendered with
        one transfer function per channel (``Scene(volume, channels=[...])``).

        ``channels``: a 4-D array indexed ``[c, z, y, x]`` or a sequence of 3-D arrays
        ``[z, y, x]``, 1 to 4 channels of one shape and dtype. Each channel is wrapped as
        :class:`Volume` wraps an array (C-contiguous ones, and the channels of a C-contiguous 4-D
        array, without a copy).
        """
        a = channels if isinstance(channels, np.ndarray) else None
        if a is not None and a.ndim == 4:
            arrays = [a[i] for i in range(a.shape[0])]
        elif a is not None:
            raise ValueError(f"channels: expected a 4-D array indexed [c, z, y, x], got a {a.ndim}-D array of shape {a.shape}")
        else:
            arrays = [np.asarray(c) for c in channels]
        if not 1 <= len(arrays) <= 4:
            raise ValueError(f"channels: {len(arrays)} given; voxcast renders 1 to 4")
        volumes = [cls(c, spacing, origin) for c in arrays]
        native = volumes[0]._native.with_channels([v._native for v in volumes[1:]])
        return cls._wrap(native, volumes[0]._array, all(v._is_view for v in volumes), None)

    @property
    def channel_count(self) -> int:
        """How many channels the volume has (1 for a scalar volume)."""
        return int(self._native.channel_count)

    def channel(self, index: int) -> "Volume":
        """Channel ``index`` (from 0) as a single-channel :class:`Volume`, its voxels shared."""
        native = self._native.channel(int(index))
        return Volume._wrap(native, self._array if index == 0 else None, self._is_view, None)

    @classmethod
    def synthetic(
        cls,
        name: str = "marschner-lobb",
        size: Sequence[int] = (41, 41, 41),
        dtype: str = "float32",
        spacing: Optional[Any] = None,
    ) -> "Volume":
        """A synthetic volume built by the engine, as a scene's ``volume.source`` names it.

        ``name``: marschner-lobb | sphere | box | ramp; ``size``: grid points (x, y, z);
        ``dtype``: float32 | uint8 | uint16. The grid spans [-1, 1]³ unless ``spacing`` is given.
        """
        spec: Dict[str, Any] = {"source": name, "size": [int(n) for n in size], "dtype": str(np.dtype(dtype))}
        if spacing is not None:
            spec["spacing"] = list(_triple("spacing", spacing))
        return cls._from_spec(spec)

    @classmethod
    def _from_spec(cls, spec: Dict[str, Any]) -> "Volume":
        """The synthetic volume of a scene's ``volume`` section."""
        import json

        native = _native.synthetic_volume(json.dumps(spec))
        return cls._wrap(native, None, False, dict(spec))

    @property
    def shape(self) -> Tuple[int, int, int]:
        """The array shape, (z, y, x)."""
        x, y, z = self._native.dims
        return (z, y, x)

    @property
    def dims(self) -> Tuple[int, int, int]:
        """Grid points per axis, (x, y, z)."""
        return tuple(self._native.dims)  # type: ignore[return-value]

    @property
    def spacing(self) -> Triple:
        """Distance between neighbouring grid points, (x, y, z)."""
        return tuple(self._native.spacing)  # type: ignore[return-value]

    @property
    def origin(self) -> Triple:
        """World position of voxel [0, 0, 0], (x, y, z)."""
        return tuple(self._native.origin)  # type: ignore[return-value]

    @property
    def bounds(self) -> Tuple[Triple, Triple]:
        """The world box from the first grid point to the last, ((x0, y0, z0), (x1, y1, z1))."""
        lo = self.origin
        hi = tuple(o + (n - 1) * s for o, n, s in zip(lo, self.dims, self.spacing))
        return lo, hi  # type: ignore[return-value]

    @property
    def center(self) -> Triple:
        """The centre of :attr:`bounds` (the default camera target)."""
        lo, hi = self.bounds
        return tuple((a + b) / 2 for a, b in zip(lo, hi))  # type: ignore[return-value]

    @property
    def dtype(self) -> np.dtype:
        """The stored voxel type."""
        return np.dtype(self._native.dtype)

    @property
    def range(self) -> Tuple[float, float]:
        """(min, max) of the finite voxel values, computed when the volume was made."""
        return tuple(self._native.range)  # type: ignore[return-value]

    @property
    def non_finite_count(self) -> int:
        """How many voxels are NaN or infinite (they render as the range's minimum)."""
        return int(self._native.non_finite_count)

    @property
    def nbytes(self) -> int:
        """Bytes of voxel storage."""
        return int(self._native.nbytes)

    @property
    def is_view(self) -> bool:
        """True when the engine reads the caller's numpy array in place (no copy was made)."""
        return self._is_view

    @property
    def source(self) -> Optional[Dict[str, Any]]:
        """The scene ``volume`` section this volume came from (generator or file), or None for
        a numpy array."""
        return dict(self._source) if self._source is not None else None

    @property
    def _data_ptr(self) -> int:
        """Debug: the address of the first voxel the engine reads."""
        return int(self._native.data_ptr)

    def to_numpy(self) -> np.ndarray:
        """The voxels as a numpy array [z, y, x]: the wrapped array itself (no copy) for
        numpy-backed volumes, a new copy for synthetic ones."""
        if self._array is not None:
            return self._array
        return self._native.to_numpy()

    def __array__(self, dtype: Any = None, copy: Any = None) -> np.ndarray:
        """numpy conversion: ``np.asarray(volume)``."""
        a = self.to_numpy()
        if dtype is not None and np.dtype(dtype) != a.dtype:
            return a.astype(dtype)
        return a.copy() if copy else a

    def with_spacing(self, spacing: Optional[Any] = None, origin: Optional[Any] = None) -> "Volume":
        """The same voxels (shared, not copied) with another spacing and/or origin (x, y, z)."""
        sp = _triple("spacing", spacing) if spacing is not None else self.spacing
        org = _triple("origin", origin) if origin is not None else self.origin
        source = dict(self._source) if self._source is not None else None
        if source is not None and spacing is not None:
            source["spacing"] = list(sp)
        return Volume._wrap(self._native.with_geometry(sp, org), self._array, self._is_view, source)

    @property
    def direction(self) -> Tuple[Triple, Triple, Triple]:
        """``direction[a]``: the world (LPS) unit vector of grid axis a (x, y, z) — from the file,
        from :meth:`from_affine` & co., identity for plain arrays. Used by anatomical views."""
        return tuple(tuple(r) for r in self._native.direction)  # type: ignore[return-value]

    def _with_direction(self, direction: Sequence[Sequence[float]]) -> "Volume":
        d = tuple(tuple(float(x) for x in r) for r in direction)
        return Volume._wrap(self._native.with_geometry(self.spacing, self.origin, d), self._array, self._is_view, self._source)

    @classmethod
    def from_affine(cls, array: Any, affine: Any, *, space: str = "RAS", axes: str = "ijk") -> "Volume":
        """A volume whose orientation comes from a 4×4 index → world ``affine``.

        ``space``: "RAS" (nibabel, NIfTI, the default) or "LPS" (DICOM, ITK); column a of the
        affine is one step along array axis a. ``axes``: "ijk" when ``array[i, j, k]`` follows
        the affine's columns (nibabel's ``get_fdata()``/``dataobj``; the array is transposed
        to voxcast's ``[k, j, i]`` as a view), "kji" when it is already ``[k, j, i]``. Spacing
        is the columns' lengths, direction their unit vectors, origin the translation (all
        kept in LPS, as voxcast's file readers do)."""
        from ._orientation import from_affine

        return from_affine(cls, array, affine, space=space, axes=axes)

    @classmethod
    def from_nibabel(cls, image: Any) -> "Volume":
        """A nibabel image (NIfTI, MGH, …) with its affine: the same grid ``voxcast.load`` reads
        from the file (scaled values as ``np.asanyarray(image.dataobj)`` gives them)."""
        from ._orientation import from_nibabel

        return from_nibabel(cls, image)

    @classmethod
    def from_sitk(cls, image: Any) -> "Volume":
        """A SimpleITK image with its spacing, origin and direction (LPS, as ITK keeps them)."""
        from ._orientation import from_sitk

        return from_sitk(cls, image)

    @classmethod
    def from_pydicom_series(cls, datasets: Any) -> "Volume":
        """One DICOM series from pydicom datasets (any order): sorted along the slice normal,
        rescaled to modality units (float32 when a slope/intercept applies), spacing from
        PixelSpacing and the slice positions, direction from ImageOrientationPatient."""
        from ._orientation import from_pydicom_series

        return from_pydicom_series(cls, datasets)

    def slices_png(self, height: int = 200) -> bytes:
        """The three middle slices (across z, y and x), windowed to the 1st–99th percentile, at
        their physical aspect ratio, side by side, as a PNG."""
        from ._plot import slices_png

        return slices_png(self, height)

    def _repr_png_(self) -> bytes:
        """Jupyter's display hook: the three middle slices (see :meth:`slices_png`)."""
        return self.slices_png()

    def __repr__(self) -> str:
        if self._is_view:
            kind = "a view of the caller's array"
        elif self._array is not None:
            kind = "numpy-backed (read from a file)" if self._source else "numpy-backed (a copy)"
        else:
            kind = "engine-owned"
        src = f", source={self._source['source']!r}" if self._source else ""
        channels = f", channels={self.channel_count}" if self.channel_count > 1 else ""
        return (
            f"voxcast.Volume(shape={self.shape} [z, y, x], dtype={self.dtype.name}, spacing={self.spacing}, "
            f"origin={self.origin}, range={self.range}{channels}, {kind}{src})"
        )


def load(path: PathLike, *, spacing: Optional[Any] = None, mmap: bool = True) -> Volume:
    """Reads a volume file.

    ``.npy`` is read here with numpy (memory-mapped when ``mmap``: the engine then reads the
    file's pages directly, no copy). Every other format goes to the engine's file readers
    (``voxcast-io``: NRRD, NIfTI, MetaImage, DICOM folders, VTK, TIFF stacks, MRC), and an
    OME-Zarr / Zarr store gives its full-resolution level (``voxcast-zarr``); a broken
    file raises ``OSError`` naming the file and the fault. ``spacing`` (x, y, z) overrides the
    file's own (``.npy`` has none: 1, 1, 1).
    """
    p = Path(os.fspath(path))
    if not p.exists():
        raise FileNotFoundError(errno.ENOENT, "no such file or directory", str(p))
    name = p.name.lower()
    if p.is_dir() and _native.is_zarr_store(str(p)):
        # An OME-Zarr / Zarr store: its full-resolution level, as `voxcast render STORE` reads it
        # (within three quarters of the RAM).
        budget = os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE") // 4 * 3
        volume = Volume._wrap(_native.NativeStore.open(str(p)).read_level(0, budget), None, False, None)
        if spacing is not None:
            volume = volume.with_spacing(spacing)
    elif name.endswith(".npy") and p.is_file():
        try:
            array = np.load(p, mmap_mode="r" if mmap else None, allow_pickle=False)
        except ValueError as e:
            raise OSError(f"{p}: not a NumPy .npy file voxcast can read: {e}") from e
        volume = Volume(array, spacing=spacing if spacing is not None else (1.0, 1.0, 1.0))
        volume._is_view = False  # it views the file's pages, not a caller's array
    else:
        fmt = "DICOM" if p.is_dir() else next((f for s, f in _FORMATS if name.endswith(s)), f"'{p.suffix or p.name}'")
        volume = Volume._wrap(_native.read_volume(str(p), fmt), None, False, None)
        if spacing is not None:
            volume = volume.with_spacing(spacing)
    if not name.endswith(".npy"):
        _warn_non_finite(volume, str(p))
    volume._source = {"source": str(p.resolve())}
    if spacing is not None:
        volume._source["spacing"] = list(_triple("spacing", spacing))
    return volume


def _warn_non_finite(volume: "Volume", what: str) -> None:
    """Warns, with the count, when NaN/inf voxels will render as the value range's minimum."""
    n = volume.non_finite_count
    if n:
        total = int(np.prod(volume.dims))
        warnings.warn(
            f"voxcast: {what} has {n} NaN or infinite voxel(s) of {total} ({100 * n / total:.3g} %); "
            f"they render as the finite minimum {volume.range[0]:g}",
            RuntimeWarning,
            stacklevel=3,
        )

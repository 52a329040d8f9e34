"""Volumes with their orientation: numpy arrays from nibabel, SimpleITK, pydicom or an affine.

A bare numpy array carries no orientation, and an (x, y, z)-indexed nibabel array passed
without ``.T`` renders transposed — silently. These constructors take the orientation with
the array, so the grid's axes, spacing, origin and direction (LPS, as the file readers keep
them) are right and ``Camera(view="anterior")`` looks from the patient's front.
"""

from __future__ import annotations

from typing import Any, Iterable, Sequence, Tuple

import numpy as np

#: Flips RAS (nibabel, NIfTI) to LPS (DICOM, ITK, voxcast) and back.
_RAS_TO_LPS = np.diag([-1.0, -1.0, 1.0])


def geometry_from_affine(affine: Any, space: str = "RAS") -> Tuple[Tuple[float, ...], Tuple[float, ...], Tuple[Tuple[float, ...], ...]]:
    """(spacing, origin, direction) in LPS of a 4×4 (or 3×4) index → world ``affine`` in
    ``space`` ("RAS" or "LPS"); column a of the affine is one step along array axis a."""
    a = np.asarray(affine, dtype=np.float64)
    if a.shape not in ((4, 4), (3, 4)) or not np.all(np.isfinite(a)):
        raise ValueError(f"affine: expected a finite 4x4 (or 3x4) matrix, got shape {a.shape}")
    space = space.upper()
    if space not in ("RAS", "LPS"):
        raise ValueError(f"space must be 'RAS' (nibabel, NIfTI) or 'LPS' (DICOM, ITK), not {space!r}")
    m, t = a[:3, :3], a[:3, 3]
    if space == "RAS":
        m, t = _RAS_TO_LPS @ m, _RAS_TO_LPS @ t
    spacing = np.linalg.norm(m, axis=0)
    if not np.all(spacing > 0):
        raise ValueError(f"affine: axis lengths {spacing.tolist()} — every axis must be a non-zero step")
    direction = (m / spacing).T  # direction[a] = unit vector of axis a
    return tuple(spacing.tolist()), tuple(t.tolist()), tuple(tuple(r) for r in direction.tolist())


def from_affine(cls: Any, array: Any, affine: Any, *, space: str = "RAS", axes: str = "ijk") -> Any:
    """See :meth:`voxcast.Volume.from_affine`."""
    a = np.asanyarray(array)
    if a.ndim != 3:
        raise ValueError(f"from_affine: expected a 3-D array, got shape {a.shape}")
    if axes == "ijk":
        a = a.transpose(2, 1, 0)  # voxcast indexes [k, j, i]; a view (C order for Fortran input)
    elif axes != "kji":
        raise ValueError(f"axes must be 'ijk' (array[i, j, k], as nibabel) or 'kji' (array[k, j, i]), not {axes!r}")
    spacing, origin, direction = geometry_from_affine(affine, space)
    volume = cls(a, spacing=spacing, origin=origin)
    return volume._with_direction(direction)


def from_nibabel(cls: Any, image: Any) -> Any:
    """See :meth:`voxcast.Volume.from_nibabel`."""
    if not (hasattr(image, "dataobj") and hasattr(image, "affine")):
        raise TypeError(f"from_nibabel: expected a nibabel image (with .dataobj and .affine), got {type(image).__name__}")
    data = np.asanyarray(image.dataobj)
    if data.ndim == 4 and data.shape[3] == 1:
        data = data[..., 0]
    return from_affine(cls, data, image.affine, space="RAS", axes="ijk")


def from_sitk(cls: Any, image: Any) -> Any:
    """See :meth:`voxcast.Volume.from_sitk`."""
    try:
        import SimpleITK as sitk
    except ImportError:
        raise ImportError("from_sitk needs SimpleITK (pip install SimpleITK)") from None
    if image.GetDimension() != 3 or image.GetNumberOfComponentsPerPixel() != 1:
        raise ValueError(
            f"from_sitk: expected a 3-D scalar image, got {image.GetDimension()}-D with "
            f"{image.GetNumberOfComponentsPerPixel()} components"
        )
    array = sitk.GetArrayFromImage(image)  # [z, y, x]
    d = np.asarray(image.GetDirection(), dtype=np.float64).reshape(3, 3)  # columns: axes
    volume = cls(array, spacing=image.GetSpacing(), origin=image.GetOrigin())
    return volume._with_direction(tuple(tuple(c) for c in d.T.tolist()))


def from_pydicom_series(cls: Any, datasets: Iterable[Any]) -> Any:
    """See :meth:`voxcast.Volume.from_pydicom_series`."""
    slices = list(datasets)
    if not slices:
        raise ValueError("from_pydicom_series: no datasets")
    for i, ds in enumerate(slices):
        for key in ("ImagePositionPatient", "ImageOrientationPatient", "PixelSpacing"):
            if key not in ds:
                raise ValueError(f"from_pydicom_series: dataset {i} has no {key}; an image series needs it")
    iop = np.asarray(slices[0].ImageOrientationPatient, dtype=np.float64)
    row, col = iop[:3], iop[3:]  # along a row (x) and down a column (y)
    normal = np.cross(row, col)
    positions = [np.asarray(ds.ImagePositionPatient, dtype=np.float64) for ds in slices]
    order = np.argsort([float(p @ normal) for p in positions], kind="stable")
    slices = [slices[i] for i in order]
    positions = [positions[i] for i in order]
    depth = np.array([p @ normal for p in positions])
    if len(slices) > 1:
        gaps = np.diff(depth)
        if np.any(gaps <= 0):
            raise ValueError("from_pydicom_series: two slices share a position; pass one series")
        if np.ptp(gaps) > 1e-3 * max(abs(float(np.median(gaps))), 1e-9) + 1e-4:
            raise ValueError(f"from_pydicom_series: the slice gaps differ ({gaps.min():.4g}..{gaps.max():.4g} mm); voxcast grids are regular")
        dz = float(np.median(gaps))
    else:
        dz = float(getattr(slices[0], "SliceThickness", 1.0) or 1.0)
    planes = []
    for ds in slices:
        px = ds.pixel_array.astype(np.float32 if _rescaled(ds) else ds.pixel_array.dtype)
        if _rescaled(ds):
            px = px * float(getattr(ds, "RescaleSlope", 1.0)) + float(getattr(ds, "RescaleIntercept", 0.0))
        planes.append(px)
    array = np.stack(planes)  # [z, y, x]
    row_spacing, col_spacing = (float(v) for v in slices[0].PixelSpacing)  # between rows, between columns
    volume = cls(array, spacing=(col_spacing, row_spacing, dz), origin=tuple(positions[0].tolist()))
    return volume._with_direction((tuple(row.tolist()), tuple(col.tolist()), tuple(normal.tolist())))


def _rescaled(ds: Any) -> bool:
    return float(getattr(ds, "RescaleSlope", 1.0)) != 1.0 or float(getattr(ds, "RescaleIntercept", 0.0)) != 0.0


def lps_direction_words(direction: Sequence[Sequence[float]]) -> str:
    """The axes' patient directions as a code such as "LPS" (the largest component of each)."""
    pos, neg = "LPS", "RAI"
    out = ""
    for axis in direction:
        m = int(np.argmax(np.abs(axis)))
        out += pos[m] if axis[m] >= 0 else neg[m]
    return out

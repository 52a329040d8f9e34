"""Material classification (the paper's §2.3, docs/materials.md): a volume's materials fitted
from its histogram, pure materials and two-material mixtures, and each voxel's fractions."""

from __future__ import annotations

import json
from typing import Any, Dict, List, Optional, Sequence

import numpy as np

from . import _voxcast as _native
from ._transfer import TransferFunction
from ._volume import Volume

#: How :func:`classify` reads fractions off the model (the CLI's ``--method``).
METHODS = ("model", "value-only", "gmm", "threshold")


class Materials:
    """The result of :func:`classify`: the fitted model and every voxel's fractions.

    ``fractions`` is float32 ``[z, y, x, K]`` (each voxel's K fractions sum to 1);
    ``materials`` lists per material (by increasing mean) its ``mean`` and ``sigma`` (data
    units), ``share`` (voxels purely of it) and ``volume_share`` (its share of the volume,
    mixtures included); ``mixture_shares`` the K − 1 neighbour mixtures' shares.
    """

    __slots__ = ("fractions", "materials", "mixture_shares", "_volume")

    def __init__(self, volume: Volume, report: Dict[str, Any], fractions: np.ndarray) -> None:
        self._volume = volume
        self.fractions: np.ndarray = fractions
        self.materials: List[Dict[str, float]] = report["materials"]
        self.mixture_shares: List[float] = report["mixture_shares"]

    @property
    def k(self) -> int:
        """The number of materials."""
        return len(self.materials)

    def labels(self) -> np.ndarray:
        """The most likely material per voxel (uint8 ``[z, y, x]``, 0..K−1; ties to the
        lower index), as ``voxcast classify --labels`` writes it."""
        return np.argmax(self.fractions, axis=-1).astype(np.uint8)

    def volumes(self) -> np.ndarray:
        """Each material's volume in voxels: the sum of its fractions."""
        return self.fractions.sum(axis=(0, 1, 2), dtype=np.float64)

    def transfer_function(
        self,
        colors: Sequence[Sequence[float]],
        opacities: Sequence[float],
        names: Optional[Sequence[str]] = None,
    ) -> TransferFunction:
        """A transfer function per material (the scene's ``transfer_function.materials``): a
        sample's colour and opacity are the fraction-weighted mix under this model,
        opacity-weighted. One colour (linear RGB 0..1) and one opacity per material."""
        if len(colors) != self.k or len(opacities) != self.k:
            raise ValueError(
                f"transfer_function.materials: {self.k} materials need {self.k} colours and "
                f"opacities, got {len(colors)} and {len(opacities)}")
        if names is not None and len(names) != self.k:
            raise ValueError(f"transfer_function.materials: {self.k} names needed, got {len(names)}")
        styles = []
        for i, m in enumerate(self.materials):
            style: Dict[str, Any] = {"mean": m["mean"], "sigma": m["sigma"], "share": m["share"],
                                     "color": [float(c) for c in colors[i]],
                                     "opacity": float(opacities[i])}
            if names is not None:
                style["name"] = str(names[i])
            styles.append(style)
        return TransferFunction.from_dict(
            {"materials": {"materials": styles, "mixture_shares": list(self.mixture_shares)}})

    def to_png(self, size: Sequence[int] = (900, 360)) -> bytes:
        """PNG of the volume's histogram with the fitted model over it (pure materials'
        Gaussians, the mixtures' plateaus, the total)."""
        model = {"materials": [{"mean": m["mean"], "sigma": m["sigma"], "share": m["share"]}
                               for m in self.materials],
                 "mixture_shares": self.mixture_shares}
        return bytes(_native.plot_materials(self._volume._native, json.dumps(model),
                                            int(size[0]), int(size[1])))

    def _repr_png_(self) -> bytes:
        return self.to_png()

    def __repr__(self) -> str:
        means = ", ".join(f"{m['mean']:.4g}" for m in self.materials)
        return f"Materials(k={self.k}, means=[{means}], fractions={self.fractions.shape})"


def classify(volume: Volume, materials: int, *, init: str = "auto", method: str = "model") -> Materials:
    """Fits ``materials`` pure materials and their neighbour mixtures to ``volume``'s
    histogram [Laidlaw, Fleischer & Barr 1998] and classifies every voxel, as
    ``voxcast classify`` does. ``init``: ``"auto"`` (the histogram's peaks) or ``"ct"``
    (Hounsfield units of air, lung, fat, soft tissue, bone; K ≤ 5). ``method``: ``"model"``
    (the default: mixtures gated by each voxel's 3×3×3 neighbourhood), ``"value-only"``, or
    the baselines ``"gmm"`` (a plain Gaussian mixture's posterior) and ``"threshold"``.
    Memory: K × 4 bytes per voxel for the fractions."""
    if not isinstance(volume, Volume):
        raise TypeError(f"classify: expected a voxcast.Volume, got {type(volume).__name__}")
    if isinstance(materials, bool) or not isinstance(materials, (int, np.integer)):
        raise TypeError(f"materials: expected an int, got {materials!r}")
    if method not in METHODS:
        raise ValueError(f"method: unknown method {method!r} ({', '.join(METHODS)})")
    report, fractions = _native.classify_materials(volume._native, int(materials), init, method)
    return Materials(volume, json.loads(report), fractions)

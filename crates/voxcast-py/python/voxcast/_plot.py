"""Pictures of what is set: a transfer function over its volume's histogram, a volume's three
orthogonal slices, a colour bar — drawn with numpy alone (Jupyter shows them without
matplotlib); :meth:`TransferFunction.plot` draws the same with matplotlib."""

from __future__ import annotations

from typing import Any, Optional, Tuple

import numpy as np

from . import _voxcast as _native

#: Size of the transfer-function picture (pixels): curve area above a colour strip.
TF_SIZE = (512, 160)
_STRIP = 20


def evaluate(tf: Any, xs: np.ndarray, value_range: Optional[Tuple[float, float]]) -> Tuple[np.ndarray, np.ndarray]:
    """(opacity, rgb) of ``tf`` at data values ``xs`` (the engine's piecewise-linear rule;
    normalized positions map over ``value_range``)."""
    def positions(points: Any) -> np.ndarray:
        p = np.array([pt[0] for pt in points], dtype=np.float64)
        if tf.space == "normalized":
            lo, hi = value_range if value_range is not None else (0.0, 1.0)
            p = lo + p * (hi - lo)
        return p

    op = tf.opacity
    alpha = np.interp(xs, positions(op), [pt[1] for pt in op])
    col = tf.color
    cp = positions(col)
    rgb = np.stack([np.interp(xs, cp, [c[1][i] for c in col]) for i in range(3)], axis=-1)
    return np.clip(alpha, 0, 1), np.clip(rgb, 0, 1)


def axis_range(tf: Any, value_range: Optional[Tuple[float, float]]) -> Tuple[float, float]:
    """The value axis a plot spans: the volume's range, or the function's own points."""
    if value_range is not None:
        return value_range
    if tf.space == "normalized":
        return (0.0, 1.0)
    pts = [p[0] for p in tf.opacity] + [c[0] for c in tf.color]
    lo, hi = min(pts), max(pts)
    return (lo, hi if hi > lo else lo + 1.0)


def histogram(volume: Any, bins: int, lo: float, hi: float) -> np.ndarray:
    """Counts of the volume's finite values in ``bins`` bins over [lo, hi] (a strided sample of
    at most ~4 M voxels, so large volumes stay quick)."""
    a = np.asarray(volume.to_numpy())
    step = max(1, int(round((a.size / 4e6) ** (1 / 3))))
    sample = a[::step, ::step, ::step].astype(np.float64, copy=False).ravel()
    sample = sample[np.isfinite(sample)]
    counts, _ = np.histogram(sample, bins=bins, range=(lo, hi))
    return counts


def transfer_function_png(tf: Any, volume: Any = None, size: Tuple[int, int] = TF_SIZE) -> bytes:
    """The function as a PNG: the volume's histogram (log counts, grey) behind the opacity
    curve (white), the colour map as a strip below (colour × 1, and premultiplied by opacity)."""
    w, h = size
    curve_h = h - 2 * _STRIP
    value_range = tuple(volume.range) if volume is not None else None
    lo, hi = axis_range(tf, value_range)
    xs = lo + (np.arange(w) + 0.5) / w * (hi - lo)
    alpha, rgb = evaluate(tf, xs, value_range)
    img = np.zeros((h, w, 3), dtype=np.float64)
    img[:curve_h] = 0.12
    if volume is not None:
        counts = histogram(volume, w, lo, hi)
        logc = np.log1p(counts.astype(np.float64))
        tops = (logc / max(logc.max(), 1e-9) * (curve_h - 1)).astype(int)
        rows = np.arange(curve_h)[:, None]
        img[:curve_h][(curve_h - 1 - rows) < tops[None, :]] = 0.35
    ys = np.clip(((1.0 - alpha) * (curve_h - 1)).round().astype(int), 0, curve_h - 1)
    for x in range(w):  # a connected curve: fill between neighbouring columns' heights
        a, b = ys[x], ys[x - 1] if x > 0 else ys[x]
        img[min(a, b) : max(a, b) + 1, x] = 1.0
    img[curve_h : curve_h + _STRIP] = rgb[None, :, :]
    img[curve_h + _STRIP :] = (rgb * alpha[:, None])[None, :, :]
    return _native.encode_png(np.ascontiguousarray((img * 255 + 0.5).astype(np.uint8)))


def colorbar(tf: Any, volume: Any = None, width: int = 256, height: int = 16) -> np.ndarray:
    """An (height, width, 4) uint8 strip of the colour map, opacity as alpha, low values left."""
    value_range = tuple(volume.range) if volume is not None else None
    lo, hi = axis_range(tf, value_range)
    xs = lo + (np.arange(width) + 0.5) / width * (hi - lo)
    alpha, rgb = evaluate(tf, xs, value_range)
    row = np.concatenate([rgb, alpha[:, None]], axis=1)
    return np.ascontiguousarray(np.repeat((row * 255 + 0.5).astype(np.uint8)[None], height, axis=0))


def slices_png(volume: Any, height: int = 200) -> bytes:
    """The volume's three middle slices (across k, j and i), windowed to its 1st–99th
    percentile, each resampled to its physical aspect ratio, side by side."""
    a = np.asarray(volume.to_numpy())
    nz, ny, nx = a.shape
    sx, sy, sz = volume.spacing
    planes = [  # (2-D array rows × cols, row spacing, col spacing)
        (a[nz // 2], sy, sx),
        (a[:, ny // 2, :][::-1], sz, sx),
        (a[:, :, nx // 2][::-1], sz, sy),
    ]
    sample = a[:: max(1, nz // 32), :: max(1, ny // 64), :: max(1, nx // 64)].astype(np.float64).ravel()
    sample = sample[np.isfinite(sample)]
    lo, hi = (np.percentile(sample, [1, 99]) if sample.size else (0.0, 1.0))
    if not hi > lo:
        lo, hi = float(np.min(sample, initial=0.0)), float(np.max(sample, initial=1.0))
        hi = hi if hi > lo else lo + 1.0
    tiles = []
    for plane, row_sp, col_sp in planes:
        rows, cols = plane.shape
        phys_h, phys_w = rows * row_sp, cols * col_sp
        out_w = max(1, int(round(height * phys_w / phys_h)))
        ri = np.minimum((np.arange(height) + 0.5) * rows / height, rows - 1).astype(int)
        ci = np.minimum((np.arange(out_w) + 0.5) * cols / out_w, cols - 1).astype(int)
        t = plane[ri][:, ci].astype(np.float64)
        t = np.nan_to_num((t - lo) / (hi - lo), nan=0.0)
        tiles.append(np.clip(t, 0, 1))
        tiles.append(np.zeros((height, 4)))
    img = np.concatenate(tiles[:-1], axis=1)
    g = (img * 255 + 0.5).astype(np.uint8)
    return _native.encode_png(np.ascontiguousarray(np.repeat(g[:, :, None], 3, axis=2)))


def plot(tf: Any, volume: Any = None, ax: Any = None) -> Any:
    """The function drawn with matplotlib on ``ax`` (a new figure's axes when None): the
    histogram (log scale) behind the opacity curve, the colour map as the curve's fill."""
    try:
        import matplotlib.pyplot as plt
    except ImportError:
        raise ImportError("TransferFunction.plot needs matplotlib (pip install matplotlib)") from None
    if ax is None:
        _, ax = plt.subplots(figsize=(6, 2.5))
    value_range = tuple(volume.range) if volume is not None else None
    lo, hi = axis_range(tf, value_range)
    xs = np.linspace(lo, hi, 512)
    alpha, rgb = evaluate(tf, xs, value_range)
    if volume is not None:
        counts = histogram(volume, 256, lo, hi)
        hist_ax = ax.twinx()
        edges = np.linspace(lo, hi, 257)
        hist_ax.stairs(np.maximum(counts, 0.5), edges, fill=True, color="0.85", zorder=0)
        hist_ax.set_yscale("log")
        hist_ax.set_ylabel("voxels")
        ax.set_zorder(hist_ax.get_zorder() + 1)
        ax.patch.set_visible(False)
    for i in range(len(xs) - 1):
        ax.fill_between(xs[i : i + 2], 0, alpha[i : i + 2], color=rgb[i], linewidth=0)
    ax.plot(xs, alpha, color="black", linewidth=1)
    ax.set_xlim(lo, hi)
    ax.set_ylim(0, 1.02)
    ax.set_xlabel("value" + (" (normalized)" if tf.space == "normalized" and volume is None else ""))
    ax.set_ylabel("opacity")
    return ax

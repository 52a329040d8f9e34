#!/usr/bin/env python3
"""VTK's own interactive behaviour, measured the way `bench/viewer.py` measures voxcast's:
vtkFixedPointVolumeRayCastMapper with AutoAdjustSampleDistances on and the render window's
desired update rate at 20 frames per second (what an interactor asks for while the mouse
moves), the camera turned 0.8° per frame as a drag does. Each interactive frame is compared
(PSNR) with the still frame of the same camera (desired update rate 0.0001, VTK's still
rate), and the line printed is

    vtk-interactive frame_p50_ms=… p95_ms=… fps=… psnr_median_db=… psnr_min_db=… still_ms=…

It builds the pipeline with the peer harness (`vtk_render.py`, the scene mapping used by every
VTK figure in docs/benchmarks.md), so it needs that harness and its venv:

    ~/.cache/voxcast-peers/venv/bin/python bench/vtk_interactive.py \\
        --peers ../shared/peers bench/scenes/ml256-shaded.json bench/scenes/ct-chest-bone.json
"""

from __future__ import annotations

import argparse
import statistics
import sys
from pathlib import Path

import numpy as np


def grab(vtk, numpy_support, rw) -> np.ndarray:
    """The window's RGB pixels as floats (what the user sees, upscaled by VTK itself)."""
    w2i = vtk.vtkWindowToImageFilter()
    w2i.SetInput(rw)
    w2i.SetInputBufferTypeToRGB()
    w2i.ReadFrontBufferOff()
    w2i.ShouldRerenderOff()
    w2i.Update()
    out = w2i.GetOutput()
    w, h, _ = out.GetDimensions()
    return numpy_support.vtk_to_numpy(out.GetPointData().GetScalars()).reshape(h, w, 3).astype(np.float64)


def psnr(a: np.ndarray, b: np.ndarray) -> float:
    mse = float(np.mean((a - b) ** 2))
    return float("inf") if mse == 0 else 10 * np.log10(255.0**2 / mse)


def pct(xs, p):
    xs = sorted(xs)
    return xs[min(len(xs) - 1, int(round(p / 100 * (len(xs) - 1))))]


def run(vr, scene_path: str, frames: int, threads: int) -> None:
    vtk, numpy_support = vr.vtk, vr.numpy_support

    scene = vr.load_scene(scene_path)
    img, _, to_stored = vr.load_volume(scene_path, scene["volume"])
    srange = img.GetPointData().GetScalars().GetRange()
    h = min(img.GetSpacing())
    otf, ctf, pos, _ = vr.build_tf(scene["transfer_function"], srange, to_stored)
    ctx = {"otf": otf, "ctf": ctf, "pos": pos, "h": h,
           "unit_world": float(scene["transfer_function"].get("unit_distance", 1.0)) * h}
    args = argparse.Namespace(threads=threads, substitute_trilinear=True)
    r = vr.MapperRun("fixedpoint", img, scene, ctx, args)
    m, rw = r.mapper, r.rw
    step = m.GetSampleDistance()
    # VTK's interactive defaults: the mapper may raise the image sample distance up to 10 px
    # and uses twice the sample distance while interacting; the still frame keeps the scene's.
    m.SetAutoAdjustSampleDistances(1)
    m.SetInteractiveSampleDistance(2 * step)
    m.SetMaximumImageSampleDistance(10.0)
    cam = r.ren.GetActiveCamera()
    # The drag first, uninterrupted (a still frame between two interactive ones would reset
    # what the mapper learnt), then the still frame of every camera it passed through.
    rw.SetDesiredUpdateRate(20.0)
    for _ in range(5):  # the mapper learns its frame times over the first frames
        cam.Azimuth(0.8)
        r.frame()
    times, shown, cameras = [], [], []
    for _ in range(frames):
        cam.Azimuth(0.8)
        times.append(r.frame())
        shown.append(grab(vtk, numpy_support, rw).astype(np.uint8))
        cameras.append((cam.GetPosition(), cam.GetFocalPoint(), cam.GetViewUp()))
    isd = m.GetImageSampleDistance()
    rw.SetDesiredUpdateRate(0.0001)
    r.frame()
    still_ms, psnrs = [], []
    for moving, (position, focal, up) in zip(shown, cameras):
        cam.SetPosition(position)
        cam.SetFocalPoint(focal)
        cam.SetViewUp(up)
        still_ms.append(r.frame())
        psnrs.append(psnr(grab(vtk, numpy_support, rw), moving.astype(np.float64)))
    total_s = sum(times) / 1e3
    print(f"# {scene_path} (fixed-point, {threads} threads, {frames} interactive frames; "
          f"image sample distance at the end of the drag {isd:.2f})")
    print(f"vtk-interactive frame_p50_ms={pct(times, 50):.0f} p95_ms={pct(times, 95):.0f} "
          f"fps={frames / total_s:.1f} psnr_median_db={statistics.median(psnrs):.1f} "
          f"psnr_min_db={min(psnrs):.1f} still_ms={statistics.median(still_ms):.0f}")
    sys.stdout.flush()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("scenes", nargs="+")
    ap.add_argument("--peers", default=str(Path(__file__).resolve().parents[2] / "shared" / "peers"),
                    help="the folder holding vtk_render.py")
    ap.add_argument("--frames", type=int, default=40)
    ap.add_argument("--threads", type=int, default=2)
    a = ap.parse_args()
    sys.path.insert(0, a.peers)
    import vtk_render as vr  # noqa: E402

    for s in a.scenes:
        run(vr, s, a.frames, a.threads)


if __name__ == "__main__":
    main()

#!/usr/bin/env python3
"""Times Scene.render() against `voxcast bench` (and VTK from Python) on one scene, in one run.

    python crates/voxcast-py/bench/compare.py [SCENE.json] [--rounds 4] [--frames 5]
        [--threads 0] [--cli target/release/voxcast] [--vtk-site DIR]

Rounds alternate A B A B …: A = `voxcast bench SCENE --frames N --warmup 1` (its median_ms,
a subprocess that also generates the volume, not timed), B = the same scene from Python, N
frames of Scene.render() after one warm-up, median. Optionally C = VTK's
vtkFixedPointVolumeRayCastMapper on the *same numpy array* (the generator's voxels, handed to
VTK as pyvista would: vtkImageData from numpy), set up exactly as /work/shared/peers/vtk_render.py
sets it up; `--vtk-site` names the site-packages holding vtk (default: the peers venv's).
Prints one line per renderer with the median of the round medians and the ratio to the CLI.
"""

import argparse
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[3]


def cli_median(cli, scene, frames, threads):
    r = subprocess.run([cli, "bench", str(scene), "--frames", str(frames), "--warmup", "1", "--threads", str(threads)],
                       capture_output=True, text=True, check=True)
    out = r.stdout + r.stderr
    line = [ln for ln in out.splitlines() if ln.startswith("voxcast median_ms=")]
    if not line:
        raise RuntimeError(f"no bench line in: {out}")
    return float(line[-1].split()[1].split("=")[1])


def py_median(scene, frames, threads):
    scene.render(threads=threads)  # warm-up (builds the renderer once)
    times = []
    for _ in range(frames):
        t = time.perf_counter()
        scene.render(threads=threads)
        times.append((time.perf_counter() - t) * 1e3)
    return statistics.median(times)


def vtk_runner(scene_path, array, spacing, origin, threads, site):
    """A callable timing one VTK frame (ms) of the scene on `array`, or None without vtk."""
    os.environ.setdefault("VTK_DEFAULT_OPENGL_WINDOW", "vtkEGLRenderWindow")
    if threads > 0:
        os.environ["LP_NUM_THREADS"] = str(threads)
    if site and site not in sys.path:
        sys.path.append(site)  # after our own numpy
    sys.path.insert(0, "/work/shared/peers")
    try:
        import vtk_render as vr
    except ImportError as e:
        print(f"# no VTK ({e}); skipping it", file=sys.stderr)
        return None
    import json
    from types import SimpleNamespace

    sc = json.loads(Path(scene_path).read_text())
    img = vr.image_from_numpy(array, spacing, origin)
    srange = (float(array.min()), float(array.max()))
    otf, ctf, pos, _ = vr.build_tf(sc["transfer_function"], srange, lambda v: v)
    h = min(spacing)
    ctx = {"h": h, "otf": otf, "ctf": ctf, "pos": pos,
           "unit_world": float(sc["transfer_function"].get("unit_distance", 1.0)) * h}
    run = vr.MapperRun("fixedpoint", img, sc, ctx, SimpleNamespace(threads=threads, substitute_trilinear=False))
    run.frame()  # warm-up: gradients, tables
    return run


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("scene", nargs="?", default=str(ROOT / "bench" / "scenes" / "ml256-shaded.json"))
    p.add_argument("--rounds", type=int, default=4)
    p.add_argument("--frames", type=int, default=5)
    p.add_argument("--threads", type=int, default=0)
    p.add_argument("--cli", default=os.environ.get("VOXCAST_CLI", str(Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target")) / "release" / "voxcast")))
    p.add_argument("--vtk-site", default=str(Path.home() / ".cache/voxcast-peers/venv/lib/python3.11/site-packages"))
    p.add_argument("--no-vtk", action="store_true")
    a = p.parse_args()

    import numpy as np
    import voxcast

    scene = voxcast.Scene.from_json(a.scene)
    # B renders the generator's voxels as a plain numpy array: the zero-copy path.
    array = np.ascontiguousarray(scene.volume.to_numpy())
    vol = voxcast.Volume(array, spacing=scene.volume.spacing, origin=scene.volume.origin)
    scene.volume = vol
    vtk_run = None if a.no_vtk else vtk_runner(a.scene, array, vol.spacing, vol.origin, a.threads, a.vtk_site)

    cli_ms, py_ms, vtk_ms = [], [], []
    for r in range(a.rounds):
        cli_ms.append(cli_median(a.cli, a.scene, a.frames, a.threads))
        py_ms.append(py_median(scene, a.frames, a.threads))
        if vtk_run is not None:
            vtk_ms.append(statistics.median(vtk_run.frame() for _ in range(a.frames)))
        print(f"# round {r + 1}: cli {cli_ms[-1]:.1f} ms, python {py_ms[-1]:.1f} ms"
              + (f", vtk-fixedpoint {vtk_ms[-1]:.1f} ms" if vtk_ms else ""), file=sys.stderr)
    c = statistics.median(cli_ms)
    print(f"scene={Path(a.scene).name} threads={a.threads or os.cpu_count()} rounds={a.rounds} frames={a.frames}")
    print(f"voxcast-cli      median_ms={c:.1f}")
    pm = statistics.median(py_ms)
    print(f"voxcast-python   median_ms={pm:.1f} ratio_to_cli={pm / c:.3f}")
    if vtk_ms:
        vm = statistics.median(vtk_ms)
        print(f"vtk-fixedpoint   median_ms={vm:.1f} ratio_to_cli={vm / c:.3f} (vtk {vtk_run.settings['mapper_class']}, same numpy array)")


if __name__ == "__main__":
    main()

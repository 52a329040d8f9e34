#!/usr/bin/env python3
"""Render volumes from Python with voxcast: a numpy array, the built-in Marschner–Lobb signal,
and a real data set (the chest CT of `scripts/fetch-data ct-chest`, or any VOLUME file).

    python examples/python_render.py [VOLUME] [--out DIR]

Writes into DIR (default ./out): array.png (a numpy-made volume, MIP), ml.png (Marschner–Lobb,
shaded shells), ml-turntable.gif (with Pillow), and file.png + file.json for the real volume:
VOLUME (any format voxcast reads: NIfTI, NRRD, DICOM folder, .npy, ...) or, when none is given,
the fetched ct-chest CT ($VOXCAST_DATA/ct-chest/example_ct.nii.gz).
"""

import argparse
from pathlib import Path

import numpy as np

import voxcast


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("volume", nargs="?", help="a volume file (NIfTI, NRRD, DICOM folder, .npy [z, y, x], ...)")
    p.add_argument("--out", default="out")
    a = p.parse_args()
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)

    # 1. A numpy array: two blurry blobs on a 96×80×64 grid, anisotropic spacing (x, y, z).
    z, y, x = np.mgrid[0:64, 0:80, 0:96].astype(np.float32)
    blobs = np.exp(-((x - 35) ** 2 + (y - 40) ** 2 + (z - 30) ** 2) / 200) + 0.6 * np.exp(
        -((x - 65) ** 2 + (y - 45) ** 2 + (z - 36) ** 2) / 90
    )
    vol = voxcast.Volume(blobs, spacing=(1.0, 1.0, 1.5))  # wraps the array, no copy
    print(vol)
    tf = voxcast.TransferFunction([(0, 0), (1, 1)], [(0, (0, 0, 0)), (1, (1, 0.9, 0.6))])
    scene = voxcast.Scene(vol, tf, camera=voxcast.Camera.orbit(azimuth=30, elevation=20), mode="mip",
                          width=320, height=240)
    img = scene.render()  # (240, 320, 4) uint8, a numpy array
    print("array.png", img.shape, img.dtype)
    img.save(out / "array.png")

    # 2. The built-in Marschner–Lobb test signal, the CLI's scene schema names throughout.
    ml = voxcast.Volume.synthetic("marschner-lobb", size=(128, 128, 128))
    scene = voxcast.Scene(ml, "marschner-lobb", interpolation="tricubic", shading=True,
                          composite_background=True, background=(0.02, 0.02, 0.05), width=320, height=320)
    scene.save(out / "ml.png")  # the bytes `voxcast render` would write for scene.to_json()
    scene.to_json(out / "ml.json")
    try:
        scene.orbit(24, path=out / "ml-turntable.gif", width=160, height=160)
        print("ml-turntable.gif")
    except ImportError as e:
        print("no GIF:", e)

    # 3. A real data set: a file of any supported format, by default the fetched chest CT.
    import os

    data_dir = Path(os.environ.get("VOXCAST_DATA", Path.home() / ".cache" / "voxcast" / "data"))
    path = a.volume or data_dir / "ct-chest" / "example_ct.nii.gz"
    if Path(path).exists():
        data = voxcast.load(path)
        lo, hi = data.range
        tf = voxcast.TransferFunction.preset("ct-bone") if lo < -500 else "grayscale"
        # The CT is viewed from the front (anterior is −y in its grid), head up (+z).
        camera = voxcast.Camera.orbit(direction=(0.3, -1.0, 0.35), distance_factor=1.6)
        scene = voxcast.Scene(data, tf, camera=camera, shading=True, width=512, height=512)
        scene.save(out / "file.png")
        scene.to_json(out / "file.json")
        print("file.png", data)
    else:
        print(f"no real volume: {path} is missing (run scripts/fetch-data ct-chest)")


if __name__ == "__main__":
    main()

#!/usr/bin/env python3
"""Loading speed: voxcast-io against nibabel / SimpleITK / pynrrd on the same files, A B A B.

    compare_readers.py READ_BENCH_BINARY [--rounds N] [--data DIR] [--tmp DIR] [--only WORD]

Files: ct-chest (NIfTI gzip), the ct-chest DICOM series (JPEG 2000), and a generated
512x512x300 int16 NRRD, raw and gzip (written by pynrrd). Each round times one read with every
reader in turn (voxcast: one read inside `read_bench PATH 1`, process start excluded, including
its value-range pass over every voxel; the others only read into an array); the
first round is a warm-up (page cache). Prints the median per reader and file, in ms.
--only WORD keeps the files whose name contains WORD (e.g. --only DICOM); --also NAME=BINARY
times another read_bench build in the same rounds (e.g. an older commit's).
Needs numpy, nibabel, SimpleITK, pynrrd (and pylibjpeg + pylibjpeg-openjpeg unused here).
"""
import argparse, os, statistics, subprocess, sys, time
import numpy as np

def vox(binary, path):
    out = subprocess.run([binary, path, "1"], capture_output=True, text=True, check=True).stdout
    return float(out.strip().split("ms=")[1])

def timed(fn):
    t = time.perf_counter(); fn(); return (time.perf_counter() - t) * 1e3

def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("binary"); ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--data", default=os.environ.get("VOXCAST_DATA", os.path.expanduser("~/.cache/voxcast/data")))
    ap.add_argument("--tmp", default="/tmp/voxcast-bench")
    ap.add_argument("--only", default="", help="only the files whose name contains this")
    ap.add_argument("--also", action="append", default=[], help="NAME=BINARY: another read_bench")
    a = ap.parse_args()
    import nibabel as nib, SimpleITK as sitk, nrrd
    os.makedirs(a.tmp, exist_ok=True)
    raw, gz = os.path.join(a.tmp, "big-raw.nrrd"), os.path.join(a.tmp, "big-gzip.nrrd")
    if not (os.path.exists(raw) and os.path.exists(gz)):
        rng = np.random.default_rng(1)
        z, y, x = np.meshgrid(np.linspace(-1, 1, 300), np.linspace(-1, 1, 512), np.linspace(-1, 1, 512), indexing="ij")
        vol = (1000 * np.exp(-4 * (x * x + y * y + z * z)) - 1000 + rng.normal(0, 20, x.shape)).astype(np.int16)
        arr = np.ascontiguousarray(vol.transpose(2, 1, 0))  # pynrrd: index order x, y, z
        hdr = {"space": "left-posterior-superior", "space directions": np.eye(3) * 0.7, "space origin": np.zeros(3)}
        nrrd.write(raw, arr, dict(hdr, encoding="raw"))
        nrrd.write(gz, arr, dict(hdr, encoding="gzip"))
    ct = os.path.join(a.data, "ct-chest", "example_ct.nii.gz")
    dcm = os.path.join(a.data, "ct-chest", "example_ct_dicom")
    def sitk_series(d):
        r = sitk.ImageSeriesReader(); r.SetFileNames(r.GetGDCMSeriesFileNames(d))
        return sitk.GetArrayViewFromImage(r.Execute())
    cases = [
        ("ct-chest NIfTI gzip", ct, {"nibabel": lambda: np.asanyarray(nib.load(ct).dataobj),
                                     "SimpleITK": lambda: sitk.GetArrayViewFromImage(sitk.ReadImage(ct))}),
        ("ct-chest DICOM (20 x J2K)", dcm, {"SimpleITK": lambda: sitk_series(dcm)}),
        ("512x512x300 int16 NRRD raw", raw, {"SimpleITK": lambda: sitk.GetArrayViewFromImage(sitk.ReadImage(raw)),
                                              "pynrrd": lambda: nrrd.read(raw)[0]}),
        ("512x512x300 int16 NRRD gzip", gz, {"SimpleITK": lambda: sitk.GetArrayViewFromImage(sitk.ReadImage(gz)),
                                               "pynrrd": lambda: nrrd.read(gz)[0]}),
    ]
    sitk.ProcessObject.SetGlobalDefaultNumberOfThreads(os.cpu_count())
    for name, path, others in [c for c in cases if a.only in c[0]]:
        also = dict(x.split("=", 1) for x in a.also)
        times = {"voxcast": []} | {k: [] for k in also} | {k: [] for k in others}
        for r in range(a.rounds + 1):
            t = {"voxcast": vox(a.binary, path)} | {k: vox(b, path) for k, b in also.items()}
            t |= {k: timed(f) for k, f in others.items()}
            if r > 0:
                for k, v in t.items(): times[k].append(v)
        med = {k: statistics.median(v) for k, v in times.items()}
        print(f"{name:30} " + "  ".join(f"{k} {v:8.1f} ms" for k, v in med.items()))
        sys.stdout.flush()

if __name__ == "__main__":
    main()

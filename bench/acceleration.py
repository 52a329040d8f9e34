#!/usr/bin/env python3
"""The acceleration report: every technique on every bench scene, against the plain ray caster.

For each scene and acceleration list this runs
    target/release/voxcast bench SCENE --threads 2 --frames N --warmup 1 --accel LIST
        [--presence-threshold ..] [--homogeneity-threshold ..] [--beta-threshold ..]
        --json RESULT --out IMAGE
(`--out` writes the last timed frame, composited over the background: the image `voxcast render
... --accel LIST` writes with `--opaque`, without loading and preparing the scene twice), then
compares each image with the `--accel none` one (max abs difference and PSNR, 8-bit), and writes
docs/acceleration.md plus docs/img/acceleration-speedup.png and docs/img/acceleration-error.png.

Rounds are interleaved (every configuration once per round, in turn), so that a change in the
machine's load hits all of them alike; each figure is the median over the rounds of the per-run
median frame time.

    python3 -m venv /tmp/accelvenv && /tmp/accelvenv/bin/pip install matplotlib numpy pillow
    cargo build --release -p voxcast-cli
    VOXCAST_DATA=~/.cache/voxcast/data /tmp/accelvenv/bin/python bench/acceleration.py
"""

from __future__ import annotations

import argparse
import json
import math
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
from PIL import Image

ROOT = Path(__file__).resolve().parent.parent
BIN = ROOT / "target" / "release" / "voxcast"

# The lossy thresholds (the scene defaults, given explicitly so that the report records them).
THRESHOLDS = {"presence": 0.01, "homogeneity": 0.01, "beta": 0.1}

# (label, --accel list). Lossy techniques and roulette run on top of the lossless default.
CONFIGS = [
    ("none", "none"),
    ("ert", "ert"),
    ("ess", "ess"),
    ("ert+ess", "ert,ess"),
    ("default (ert+ess+proximity)", "default"),
    ("default+parc", "default,parc"),
    ("ert+parc", "ert,parc"),
    ("default+rr", "default,rr"),
    ("default+presence", "default,presence"),
    ("default+homogeneity", "default,homogeneity"),
    ("default+beta", "default,beta"),
    ("default+homogeneity+beta", "default,homogeneity,beta"),
]

SCENES = ["ml256-composite", "ml256-shaded", "ml256-mip", "sparse-blob", "ct-chest-bone"]


def data_present(scene: Path) -> bool:
    s = json.loads(scene.read_text())
    fetch = s["volume"].get("fetch")
    if not fetch:
        return True
    base = Path(os.environ.get("VOXCAST_DATA", Path.home() / ".cache" / "voxcast" / "data"))
    return (base / fetch / s["volume"]["source"]).exists()


def run(scene: Path, accel: str, frames: int, out: Path) -> dict:
    result = out.with_suffix(".json")
    cmd = [str(BIN), "bench", str(scene), "--threads", "2", "--frames", str(frames),
           "--warmup", "1", "--accel", accel, "--json", str(result), "--out", str(out),
           "--presence-threshold", str(THRESHOLDS["presence"]),
           "--homogeneity-threshold", str(THRESHOLDS["homogeneity"]),
           "--beta-threshold", str(THRESHOLDS["beta"])]
    p = subprocess.run(cmd, capture_output=True, text=True)
    if p.returncode != 0:
        sys.exit(f"{' '.join(cmd)} failed:\n{p.stderr}")
    return json.loads(result.read_text())


def compare(a: Path, b: Path) -> tuple[int, float]:
    x = np.asarray(Image.open(a).convert("RGBA"), dtype=np.float64)
    y = np.asarray(Image.open(b).convert("RGBA"), dtype=np.float64)
    diff = np.abs(x - y)
    mse = float(np.mean(diff ** 2))
    psnr = math.inf if mse == 0 else 10 * math.log10(255.0 ** 2 / mse)
    return int(diff.max()), psnr


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=5)
    ap.add_argument("--rounds", type=int, default=1)
    ap.add_argument("--scenes", nargs="*", default=SCENES)
    ap.add_argument("--doc", default=str(ROOT / "docs" / "acceleration.md"))
    args = ap.parse_args()
    work = Path(tempfile.mkdtemp(prefix="voxcast-accel-"))
    results: dict[str, dict] = {}
    for name in args.scenes:
        scene = ROOT / "bench" / "scenes" / f"{name}.json"
        if not data_present(scene):
            print(f"{name}: data not present, skipped", file=sys.stderr)
            continue
        runs: dict[str, list[dict]] = {label: [] for label, _ in CONFIGS}
        for r in range(args.rounds):
            for i, (label, accel) in enumerate(CONFIGS):
                out = work / f"{name}-{i}-{r}.png"
                rep = run(scene, accel, args.frames, out)
                rep["image"] = out
                runs[label].append(rep)
                print(f"{name} round {r} {label}: {rep['median_ms']:.1f} ms "
                      f"{rep['samples_per_frame']} samples", file=sys.stderr)
        reference = runs["none"][0]["image"]
        base_ms = statistics.median(x["median_ms"] for x in runs["none"])
        rows = []
        for label, accel in CONFIGS:
            reps = runs[label]
            ms = statistics.median(x["median_ms"] for x in reps)
            worst, psnr = compare(reference, reps[0]["image"])
            rows.append({
                "label": label, "accel": accel, "ms": ms,
                "samples": reps[0]["samples_per_frame"], "speedup": base_ms / ms,
                "max_diff": worst, "psnr": psnr, "memory": reps[0]["memory"],
                "parc_ms": reps[0].get("parc_ms"), "volume_bytes": reps[0]["volume_bytes"],
            })
        results[name] = {"rows": rows, "size": f"{runs['none'][0]['width']}x{runs['none'][0]['height']}"}
    write_doc(results, args)
    plot(results)


def fmt_psnr(p: float) -> str:
    return "identical" if math.isinf(p) else f"{p:.1f} dB"


def mib(b: int) -> str:
    return f"{b / 2**20:.2f} MiB"


def write_doc(results: dict, args) -> None:
    lines = [HEADER.format(frames=args.frames, rounds=args.rounds, **THRESHOLDS)]
    for name, res in results.items():
        lines.append(f"### {name} ({res['size']})\n")
        lines.append("| `--accel` | ms/frame (median) | samples/frame | speedup vs none | max abs diff (8-bit) | PSNR vs none |")
        lines.append("|---|---|---|---|---|---|")
        for r in res["rows"]:
            lines.append(f"| `{r['accel']}` | {r['ms']:.1f} | {r['samples'] / 1e6:.2f} M | "
                         f"{r['speedup']:.2f}× | {r['max_diff']} | {fmt_psnr(r['psnr'])} |")
        parc = [r for r in res["rows"] if r["parc_ms"] is not None]
        if parc:
            lines.append("")
            lines.append("PARC's per-frame depth-bound pass alone: " + ", ".join(
                f"{r['parc_ms']:.1f} ms (`{r['accel']}`)" for r in parc) + ".")
        lines.append("")
    lines.append(MEMORY_HEAD)
    lines.append("| scene | volume | macrocells | occupancy | distances | PARC boxes | PARC buffers | lossless total (% of volume) | pyramids | pyramid classes | tables |")
    lines.append("|---|---|---|---|---|---|---|---|---|---|---|")
    for name, res in results.items():
        rows = {r["accel"]: r for r in res["rows"]}
        src = rows.get("default,parc", res["rows"][0])["memory"]
        lossy = rows.get("default,homogeneity,beta", res["rows"][0])["memory"]
        vol = res["rows"][0]["volume_bytes"]
        lossless = sum(src.get(k, 0) for k in ("macrocells", "occupancy", "distances", "parc_boxes", "parc_buffers"))
        lines.append(
            f"| {name} | {mib(vol)} | {mib(src.get('macrocells', 0))} | {mib(src.get('occupancy', 0))} | "
            f"{mib(src.get('distances', 0))} | {mib(src.get('parc_boxes', 0))} | {mib(src.get('parc_buffers', 0))} | "
            f"{mib(lossless)} ({100 * lossless / vol:.1f}%) | {mib(lossy.get('pyramid', 0))} | "
            f"{mib(lossy.get('pyramid_class', 0))} | {mib(src.get('tables', 0))} |")
    lines.append(FOOTER)
    # Hand-written notes on a run live below the marker and survive regeneration.
    doc = Path(args.doc)
    notes = ""
    if doc.exists() and NOTES in doc.read_text():
        notes = doc.read_text().split(NOTES, 1)[1]
    doc.write_text("\n".join(lines) + "\n" + NOTES + notes)


def plot(results: dict) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    img = ROOT / "docs" / "img"
    img.mkdir(parents=True, exist_ok=True)
    labels = [label for label, _ in CONFIGS]
    scenes = list(results)
    width = 0.8 / max(len(scenes), 1)
    for kind, key, ylabel, fname in [
        ("speedup", "speedup", "speedup over --accel none (×, log)", "acceleration-speedup.png"),
        ("error", "psnr", "PSNR against --accel none (dB; identical drawn at 99)", "acceleration-error.png"),
    ]:
        fig, ax = plt.subplots(figsize=(12, 5))
        for si, name in enumerate(scenes):
            vals = []
            for r in results[name]["rows"]:
                v = r[key]
                vals.append(99.0 if math.isinf(v) else v)
            xs = [i + si * width for i in range(len(labels))]
            ax.bar(xs, vals, width=width, label=name)
        ax.set_xticks([i + 0.4 - width / 2 for i in range(len(labels))])
        ax.set_xticklabels(labels, rotation=30, ha="right", fontsize=8)
        ax.set_ylabel(ylabel)
        if kind == "speedup":
            ax.set_yscale("log")
        ax.legend(fontsize=8)
        ax.set_title(f"voxcast acceleration: {kind} (512², 2 threads)")
        fig.tight_layout()
        fig.savefig(img / fname, dpi=90)
        plt.close(fig)


HEADER = """# Acceleration

What each acceleration technique buys on the bench scenes, and what it costs in image error
and memory. Generated by `bench/acceleration.py` (rerun it to refresh this page): every scene at
512², 2 threads, `voxcast bench --frames {frames} --warmup 1`, {rounds} interleaved round(s);
the image of each run is the last timed frame (`bench --out`, composited over the background)
and is compared with the `--accel none` image (8-bit, all four channels). Lossy thresholds:
`presence_threshold` {presence}, `homogeneity_threshold` {homogeneity}, `beta_threshold` {beta}
(the scene defaults). The machine is shared (two cores, other builds beside), so frame times
are noisy: compare ratios within one table.

## On by default

`render.acceleration` defaults to `"default"` = `ert`, `ess`, `proximity`: the lossless ones.
ESS and proximity clouds change no pixel (zero-opacity samples add exactly nothing); early ray
termination at `early_termination` 0.99 leaves at most 1% of the light, within a few 8-bit levels.
PARC is lossless too but off by default: it is per-frame work that pays for itself only where the
DDA still walks a lot of empty blocks before and after the data (see the tables), and its depth
buffers cost 4 bytes per pixel (two 16-bit fractions of each ray's length, rounded outward). Russian roulette is unbiased but noisy per frame, and the pyramid
techniques are lossy: all opt-in.

## The techniques

- `ert`: early ray termination once accumulated opacity reaches `render.early_termination`.
- `ess`: content-based empty-space skipping [KW03]: 8³-voxel macrocells store min/max over the
  filter's footprint; a block whose range maps to zero opacity is skipped by a 3D DDA. Inside a
  partly visible block, its eight 4³ sub-blocks (bounds coded onto 16 bits, rounded outward)
  are skipped the same way: a second level, lossless too. Where rays go eight at a time (the
  packets: post-classified front-to-back compositing, shaded or not, trilinear, AVX2 — the
  bench scenes), the DDA only finds each ray's first and last occupied block, and a bit map of
  the visible sub-blocks (the cell mask, 1 bit per 64 cells) drops every step at which none of
  the eight rays' samples is visible; one ray at a time, the DDA hands out the stretches.
  For MIP and MinIP, `ess` skips by value instead of opacity (CPU backend): per 4³ sub-block, the
  running maximum (minimum) past which none of its values can change the table entry shown
  (`accel/extremes.rs`: exact thresholds under the display table's runs of equal entries); each
  ray samples its most promising sub-block first, then the others in order, passing over those
  at their threshold, and stops once its extreme is in the table's last (first) run. Lossless:
  bit-identical to `--accel none`.
- `proximity`: proximity clouds [CS94]: a Chebyshev distance map over the macrocells lets the DDA
  jump the whole empty cube around a block.
- `parc`: PARC [SA95]: per frame, the surface blocks (visible blocks with an empty face neighbour)
  are projected to pixel rectangles and each covered pixel's ray is intersected with them exactly,
  giving the first and last non-empty depth per pixel (two depth buffers); rays start and stop
  there (widened by one step). Composes with `ess` (the DDA then starts at the clipped entry).
- `rr`: Russian roulette [DH92] past `roulette_threshold` (survivors reweighted; unbiased).
- `presence`: presence acceleration [DH92]: where the max-α of a pyramid cell (over the cell's
  value bounds, per unit distance) is below `presence_threshold`, one sample of that level's mean
  stands for all the lattice segments inside the cell, its opacity corrected for their length.
- `homogeneity`: homogeneity acceleration [DH92]: the same where the cell's RGBα range (largest
  channel's max − min) is below `homogeneity_threshold`.
- `beta`: β-acceleration [DH92]: once transmittance falls below `beta_threshold`, rays sample mean
  level 1 with twice the step, one level (and a doubled step) more at each halving of the
  transmittance; opacity corrected for the length covered.

Pyramids: mean, min and max of the data over 2ˡ-voxel cells, levels 1–5 by 2× reduction (level 0
is the data, not copied), f32; per transfer function the max-α and RGBα range per cell through a
range-min/max (sparse) table over the classification table, O(1) per cell. Coarse samples are
post-classified means (also under pre- or pre-integrated classification), shaded with the coarse
level's gradient. Every coarse sample still covers whole segments of the ray's fixed lattice, and
fine samples stay where they were, so thresholds of 0 give the plain image bit for bit (tested).

## Results
"""

MEMORY_HEAD = """## Memory per structure

From `Renderer::memory()` (printed by `voxcast bench` as its `memory_bytes` line). The lossless
structures (macrocells, occupancy, distance map, PARC) must stay within 15% of the volume's bytes;
the PARC buffers (4 bytes per pixel) dominate them at 512² for small volumes.
"""

FOOTER = """
The pyramids are large by construction: three f32 per cell over levels 1–5 is ≈ 1.71 bytes per
voxel (43% of a float32 volume, 171% of a uint8 one) plus ≈ 1.14 bytes per voxel of per-transfer-
function classes; they are built only when a lossy technique is on.
"""

NOTES = "<!-- notes: hand-written below, kept by bench/acceleration.py -->\n"

if __name__ == "__main__":
    main()

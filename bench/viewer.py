#!/usr/bin/env python3
"""The viewer's interactive figures: drives the real page of `voxcast view` in headless
Chromium (Debian's `chromium`, Playwright from pip), scripts a 2 s drag, a transfer-function
edit and a stop, and prints one line per scene:

    viewer input_to_frame_p50_ms=… p95_ms=… fps_during_drag=… psnr_during_drag_db=… refine_to_full_ms=… bytes_per_frame=…

then a second line with the distribution and the other bars (`detail`): the PSNR of every
interactive frame against the full-quality frame of the same camera (min / p10 / median),
the first frame after a transfer-function edit, the full-quality frame's render time, and
the coarse passes' step factors and scales.

input_to_frame: from sending a request to the first frame of it arriving (drawn frames only;
requests overtaken by newer input are cancelled by design and have no frame).
fps_during_drag: frames drawn during the drag / its duration. refine_to_full: from the last
input to the full-quality frame. bytes_per_frame: mean size of the frames sent while moving.

    python3 -m venv /tmp/viewvenv && /tmp/viewvenv/bin/pip install playwright numpy pillow
    cargo build --release -p voxcast-cli
    /tmp/viewvenv/bin/python bench/viewer.py bench/scenes/ml256-shaded.json bench/scenes/ct-chest-bone.json
"""

from __future__ import annotations

import argparse
import io
import os
import statistics
import subprocess
import sys
from pathlib import Path

import numpy as np
from PIL import Image
from playwright.sync_api import sync_playwright

ROOT = Path(__file__).resolve().parent.parent
BIN = Path(os.environ.get("VOXCAST_CLI", ROOT / "target" / "release" / "voxcast"))


def decode(data: bytes, background) -> np.ndarray:
    """RGB floats 0..255; an RGBA PNG composited over the background as the page shows it."""
    img = Image.open(io.BytesIO(data))
    a = np.asarray(img.convert("RGBA") if img.mode == "RGBA" else img.convert("RGB"), dtype=np.float64)
    if a.shape[2] == 4:
        alpha = a[..., 3:4] / 255.0
        bg = np.array(background) * 255.0
        a = a[..., :3] * alpha + bg * (1.0 - alpha)
    return a


def psnr(a: np.ndarray, b: np.ndarray) -> float:
    if a.shape != b.shape:
        # A half-resolution frame is shown upscaled: compare it as the page draws it.
        b = np.asarray(
            Image.fromarray(b.astype(np.uint8)).resize((a.shape[1], a.shape[0]), Image.BILINEAR),
            dtype=np.float64,
        )
    mse = np.mean((a - b) ** 2)
    return float("inf") if mse == 0 else 10 * np.log10(255.0**2 / mse)


def pct(xs, p):
    xs = sorted(xs)
    return xs[min(len(xs) - 1, int(round(p / 100 * (len(xs) - 1))))]


def run(scene: str, size: int, threads: int, browser, screenshot: str | None = None) -> None:
    proc = subprocess.Popen(
        [str(BIN), "view", scene, "--size", str(size), "--threads", str(threads)],
        stdout=subprocess.PIPE,
        stderr=subprocess.DEVNULL,
        text=True,
    )
    try:
        url = proc.stdout.readline().strip()
        page = browser.new_page(viewport={"width": max(size + 560, 1060), "height": max(size + 420, 940)})
        page.goto(url)
        idle = """() => { const v = window.voxcast; return v.lastFinal && v.idle()
            && JSON.stringify(v.lastFinal.view) === JSON.stringify(v.state()); }"""
        page.wait_for_function(idle, timeout=120_000)
        if screenshot:
            page.wait_for_function("() => Object.keys(window.voxcast.slices).length === 3")
            box = page.locator("#slice-axial").bounding_box()
            page.mouse.move(box["x"] + box["width"] * 0.45, box["y"] + box["height"] * 0.55)
            page.wait_for_function("() => window.voxcast.probe !== null")
            page.wait_for_timeout(300)
            page.screenshot(path=screenshot)
            print(f"wrote {screenshot}")
            return
        # Warm full-quality frames only (as `voxcast bench` times frames after a warm-up): the
        # refinement after the drag and the full frames rendered for the PSNR below.
        full_ms = []
        background = page.evaluate("window.voxcast.state().image.background")
        box = page.locator("#view").bounding_box()
        x0, y0 = box["x"] + box["width"] * 0.3, box["y"] + box["height"] / 2
        # A warm-up drag teaches the frame budget, as the first second of use does.
        page.mouse.move(x0, y0)
        page.mouse.down()
        for i in range(30):
            page.mouse.move(x0 + i, y0)
            page.wait_for_timeout(16)
        page.mouse.up()
        page.wait_for_function(idle, timeout=120_000)
        # The measured drag: 2 s of mouse moves at 60 Hz, 0.4°/px turntable.
        page.evaluate("window.voxcast.record = true; window.voxcast.recorded = []")
        t_start = page.evaluate("performance.now()")
        page.mouse.down()
        steps = 120
        for i in range(steps):
            page.mouse.move(x0 + 30 + i * 2, y0 + 20 * np.sin(i / 20))
            page.wait_for_timeout(1000 / 60)
        t_stop = page.evaluate("performance.now()")
        page.mouse.up()
        page.wait_for_function(idle, timeout=120_000)
        rec = page.evaluate(
            "window.voxcast.recorded.map(r => ({h: r.header, view: r.view, b: Array.from(r.bytes)}))"
        )
        page.evaluate("window.voxcast.record = false")
        drag = [r for r in rec if r["h"]["received_ms"] <= t_stop + 1 and not r["h"]["final"]]
        moving = [r for r in rec if not r["h"]["final"]]
        latency = [r["h"]["input_to_frame_ms"] for r in rec if r["h"].get("input_to_frame_ms") is not None]
        fps = len(drag) / ((t_stop - t_start) / 1000)
        finals = [r for r in rec if r["h"]["final"]]
        last = finals[-1]
        refine = last["h"]["received_ms"] - t_stop
        full_ms.append(last["h"]["render_ms"])
        # PSNR of (up to 12, evenly spaced) interactive frames against the full frame of the
        # same camera, rendered afterwards through the same page.
        sample = moving[:: max(1, len(moving) // 12)][:12]
        psnrs = []
        for r in sample:
            full = bytes(page.evaluate("(v) => window.voxcast.renderFull(v).then(b => Array.from(b))", r["view"]))
            full_ms.append(page.evaluate("window.voxcast.lastHidden.render_ms"))
            psnrs.append(psnr(decode(full, background), decode(bytes(r["b"]), background)))
        # A transfer-function edit (opacity of every point × 0.8): its first frame.
        t0 = page.evaluate(
            """() => { const tf = window.voxcast.state().transfer_function;
                tf.opacity = tf.opacity.map(([p, a]) => [p, a * 0.8]);
                window.voxcast.record = true; window.voxcast.recorded = [];
                const t = performance.now(); window.voxcast.setTf(tf); return t; }"""
        )
        page.wait_for_function("() => window.voxcast.recorded.length > 0", timeout=60_000)
        tf_first = page.evaluate("window.voxcast.recorded[0].header.received_ms") - t0
        bytes_per = statistics.mean(len(r["b"]) for r in moving) if moving else float("nan")
        passes = sorted({(r["h"]["step_factor"], r["h"]["scale"]) for r in moving})
        print(f"# {scene} ({size}², --threads {threads}, {len(drag)} frames in the drag, {len(latency)} timed requests)")
        print(
            f"viewer input_to_frame_p50_ms={pct(latency, 50):.0f} p95_ms={pct(latency, 95):.0f} "
            f"fps_during_drag={fps:.1f} psnr_during_drag_db={statistics.median(psnrs):.1f} "
            f"refine_to_full_ms={refine:.0f} bytes_per_frame={bytes_per:.0f}"
        )
        print(
            f"detail psnr_min_db={min(psnrs):.1f} psnr_p10_db={pct(psnrs, 10):.1f} "
            f"psnr_median_db={statistics.median(psnrs):.1f} tf_edit_first_frame_ms={tf_first:.0f} "
            f"full_render_ms={statistics.median(full_ms):.0f} coarse_passes={passes}"
        )
        sys.stdout.flush()
        page.close()
    finally:
        proc.terminate()
        proc.wait(10)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("scenes", nargs="+")
    ap.add_argument("--size", type=int, default=512)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--chromium", default=os.environ.get("CHROMIUM", "/usr/bin/chromium"))
    ap.add_argument("--screenshot", metavar="PNG", help="save a screenshot of the first scene's page instead")
    a = ap.parse_args()
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=a.chromium, args=["--no-sandbox"])
        for s in a.scenes:
            run(s, a.size, a.threads, browser, a.screenshot)
            if a.screenshot:
                break
        browser.close()


if __name__ == "__main__":
    main()

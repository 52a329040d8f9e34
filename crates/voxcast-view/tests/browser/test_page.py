"""The viewer's page in headless Chromium (Debian's `chromium`, driven by Playwright): it
loads and shows a frame, a drag turns the view and its final frame is the CLI's render of
the downloaded scene, a transfer-function point dragged and a preset change the image, the
slices and probe read a known voxel, and a wrong token is refused.

Run by scripts/test-viewer (VOXCAST_CLI: the voxcast binary; CHROMIUM: the browser)."""

import io
import json
import os
import subprocess
import sys
import tempfile
import time

import numpy as np
import pytest
from PIL import Image
from playwright.sync_api import sync_playwright

CLI = os.environ.get("VOXCAST_CLI", "target/release/voxcast")
CHROMIUM = os.environ.get("CHROMIUM", "/usr/bin/chromium")


class Server:
    """`voxcast view ARGS` on a free port; `url` is the printed URL."""

    def __init__(self, *args):
        self.proc = subprocess.Popen(
            [CLI, "view", "--threads", "2", *args],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        self.url = self.proc.stdout.readline().strip()
        if not self.url.startswith("http://127.0.0.1:"):
            self.proc.kill()
            raise RuntimeError(f"voxcast view printed {self.url!r}: {self.proc.stderr.read()}")

    def close(self):
        self.proc.terminate()
        self.proc.wait(10)


@pytest.fixture(scope="module")
def browser():
    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=CHROMIUM, args=["--no-sandbox"])
        yield b
        b.close()


@pytest.fixture(scope="module")
def demo():
    s = Server("--demo", "--size", "256")
    yield s
    s.close()


def open_page(browser, url):
    page = browser.new_page(viewport={"width": 1300, "height": 900}, accept_downloads=True)
    page.goto(url)
    wait_final(page, 0)
    return page


def wait_final(page, after_id, timeout=60_000):
    """Waits until the page is idle and shows a full-quality frame of its current state
    newer than `after_id`; returns that frame's id."""
    page.wait_for_function(
        """(after) => { const v = window.voxcast; return v.lastFinal && v.lastFinal.id > after
            && v.idle() && JSON.stringify(v.lastFinal.view) === JSON.stringify(v.state()); }""",
        arg=after_id,
        timeout=timeout,
    )
    return page.evaluate("window.voxcast.lastFinal.id")


def final_png(page):
    return bytes(page.evaluate("Array.from(window.voxcast.lastFinal.png)"))


def pixels(png):
    return np.asarray(Image.open(io.BytesIO(png)))


def test_the_page_shows_a_frame(browser, demo):
    page = open_page(browser, demo.url)
    img = pixels(final_png(page))
    assert img.shape[:2] == (256, 256)
    assert img.reshape(-1, img.shape[2]).std(axis=0).max() > 10, "not a blank frame"
    assert "full quality" in page.inner_text("#status")
    page.close()


def test_a_wrong_token_is_refused(browser, demo):
    page = browser.new_page()
    bad = demo.url[:-4] + ("0000" if not demo.url.endswith("0000") else "1111")
    r = page.goto(bad)
    assert r.status == 403
    assert "token" in page.inner_text("body")
    page.close()


def test_a_drag_turns_the_view_and_the_saved_scene_renders_the_final_frame(browser, demo, tmp_path):
    page = open_page(browser, demo.url)
    first_id = page.evaluate("window.voxcast.lastFinal.id")
    before = final_png(page)
    box = page.locator("#view").bounding_box()
    x, y = box["x"] + box["width"] / 2, box["y"] + box["height"] / 2
    page.mouse.move(x, y)
    page.mouse.down()
    for i in range(1, 16):
        page.mouse.move(x + 6 * i, y + 2 * i)
        page.wait_for_timeout(16)
    page.mouse.up()
    wait_final(page, first_id)
    after = final_png(page)
    assert after != before, "the drag changed the view"
    assert page.evaluate("window.voxcast.state().camera.azimuth") != 0
    with page.expect_download() as d:
        page.click("#save")
    scene = tmp_path / "saved.json"
    d.value.save_as(scene)
    out = tmp_path / "cli.png"
    subprocess.run([CLI, "render", str(scene), "-o", str(out)], check=True, capture_output=True)
    cli = out.read_bytes()
    assert np.array_equal(pixels(cli), pixels(after)), "the CLI renders the viewer's final frame"
    assert cli == after, "byte for byte, even"
    page.close()


def test_a_tf_point_dragged_changes_the_image(browser, demo):
    page = open_page(browser, demo.url)
    first_id = page.evaluate("window.voxcast.lastFinal.id")
    before = final_png(page)
    # The demo's third opacity point is the first shell's peak (0.5, 0.7): pull it down.
    p = page.evaluate("window.voxcast.tfPoint(2)")
    page.mouse.move(p["x"], p["y"])
    page.mouse.down()
    for i in range(1, 10):
        page.mouse.move(p["x"], p["y"] + 5 * i)
        page.wait_for_timeout(16)
    page.mouse.up()
    wait_final(page, first_id)
    opacity = page.evaluate("window.voxcast.state().transfer_function.opacity")
    assert opacity[2][1] < 0.5
    assert final_png(page) != before
    page.close()


def test_a_preset_applies(browser, demo):
    page = open_page(browser, demo.url)
    first_id = page.evaluate("window.voxcast.lastFinal.id")
    before = final_png(page)
    page.select_option("#preset", "grayscale")
    wait_final(page, first_id)
    tf = page.evaluate("window.voxcast.state().transfer_function")
    preset = page.evaluate("window.voxcast.hello.presets.find(p => p.name === 'grayscale').tf")
    assert tf["opacity"] == preset["opacity"] and tf["color"] == preset["color"]
    assert final_png(page) != before
    page.close()


def test_a_screenshot_saves_the_frame_or_a_larger_render(browser, demo, tmp_path):
    page = open_page(browser, demo.url)
    with page.expect_download() as d:
        page.click("#screenshot")
    d.value.save_as(tmp_path / "shot.png")
    assert (tmp_path / "shot.png").read_bytes() == final_png(page), "the final frame itself"
    page.select_option("#shot-size", "2")
    with page.expect_download(timeout=60_000) as d:
        page.click("#screenshot")
    d.value.save_as(tmp_path / "shot2.png")
    assert pixels((tmp_path / "shot2.png").read_bytes()).shape[:2] == (512, 512)
    page.close()


def test_slices_and_probe_read_a_known_voxel(browser, tmp_path):
    # v = i + 40 j + 1200 k on 40 × 30 × 20 voxels.
    i, j, k = np.meshgrid(np.arange(40), np.arange(30), np.arange(20), indexing="ij")
    vol = (i + 40 * j + 1200 * k).astype(np.uint16)
    # voxcast reads .npy in C order as (z, y, x).
    np.save(tmp_path / "ramp.npy", np.ascontiguousarray(vol.transpose(2, 1, 0)))
    scene = {
        "volume": {"source": "ramp.npy"},
        "transfer_function": {"preset": "grayscale"},
        "image": {"width": 128, "height": 128},
    }
    (tmp_path / "ramp.json").write_text(json.dumps(scene))
    s = Server(str(tmp_path / "ramp.json"))
    try:
        page = open_page(browser, s.url)
        page.wait_for_function("() => Object.keys(window.voxcast.slices).length === 3")
        assert page.evaluate("window.voxcast.slices.axial.axis") == 2
        # The axial slice (i across, j down) fills 200 × 150 of its 200² canvas (1 mm
        # voxels), 25 px from the top; its crosshair starts at k = 10.
        box = page.locator("#slice-axial").bounding_box()
        page.mouse.click(box["x"] + 102.5, box["y"] + 25 + 77.5)
        page.wait_for_function("() => window.voxcast.probe && window.voxcast.probe.index[0] === 20")
        probe = page.evaluate("window.voxcast.probe")
        assert probe["index"] == [20, 15, 10]
        assert probe["value"] == 20 + 40 * 15 + 1200 * 10
        assert probe["lps"] == [20.0, 15.0, 10.0]
        assert "12620" in page.inner_text("#probe")
        page.close()
    finally:
        s.close()


if __name__ == "__main__":
    sys.exit(pytest.main([__file__, "-v"]))

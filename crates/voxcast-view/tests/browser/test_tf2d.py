"""The 2D transfer-function editor: the joint histogram arrives from the server, ticking the
editor classifies by a triangle primitive (the scene's `transfer_function.two_d`), dragging
its handles moves and widens it, and each edit changes the image; the saved scene renders in
the CLI as the page's final frame.

Run by scripts/test-viewer (VOXCAST_CLI: the voxcast binary; CHROMIUM: the browser)."""

import json
import subprocess

from test_page import CLI, final_png, open_page, wait_final, browser, demo  # noqa: F401 (fixtures)


def drag(page, start, dx, dy, steps=10):
    page.mouse.move(start["x"], start["y"])
    page.mouse.down()
    for i in range(1, steps + 1):
        page.mouse.move(start["x"] + dx * i / steps, start["y"] + dy * i / steps)
        page.wait_for_timeout(16)
    page.mouse.up()


def test_the_2d_editor_classifies_by_its_primitives(browser, demo, tmp_path):
    page = open_page(browser, demo.url)
    one_d = final_png(page)
    last = page.evaluate("window.voxcast.lastFinal.id")
    page.click("#tf2d-panel summary")
    page.locator("#tf2d").scroll_into_view_if_needed()
    page.check("#tf2d-on")
    last = wait_final(page, last)
    page.wait_for_function("() => window.voxcast.jointHistogram !== undefined")
    h = page.evaluate("window.voxcast.jointHistogram")
    assert h["width"] == 256 and h["height"] == 128 and h["max_gradient"] > 0
    two_d = page.evaluate("window.voxcast.state().transfer_function.two_d")
    assert [p["kind"] for p in two_d["primitives"]] == ["triangle"]
    tri = final_png(page)
    assert tri != one_d, "the triangle classifies, not the 1D function"

    value0 = two_d["primitives"][0]["value"]
    drag(page, page.evaluate("window.voxcast.tf2dHandle(0, 'move')"), 40, 0)
    last = wait_final(page, last)
    p = page.evaluate("window.voxcast.state().transfer_function.two_d.primitives[0]")
    assert p["value"] > value0, (value0, p)
    moved = final_png(page)
    assert moved != tri

    width0 = p["width"]
    drag(page, page.evaluate("window.voxcast.tf2dHandle(0, 'size')"), 25, -10)
    last = wait_final(page, last)
    p = page.evaluate("window.voxcast.state().transfer_function.two_d.primitives[0]")
    assert p["width"] > width0
    page.click("#tf2d-box")
    last = wait_final(page, last)
    kinds = page.evaluate("window.voxcast.state().transfer_function.two_d.primitives.map(p => p.kind)")
    assert kinds == ["triangle", "box"]
    assert not page.evaluate("window.voxcast.errors"), "no server errors"

    # The saved scene renders in the CLI as the page's final frame, byte for byte.
    with page.expect_download() as d:
        page.click("#save")
    scene = tmp_path / "scene.json"
    d.value.save_as(scene)
    assert "two_d" in json.loads(scene.read_text())["transfer_function"]
    out = tmp_path / "cli.png"
    subprocess.run([CLI, "render", str(scene), "-o", str(out)], check=True, capture_output=True)
    assert out.read_bytes() == final_png(page)
    page.close()

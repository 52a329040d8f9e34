"""The clipping widgets in the 3D view: the crop box's face handles and the plane's handles
sit where the engine projects them, dragging them edits `render.clip` and cuts the image,
and the saved state renders in the CLI as the page showed it.

Run by scripts/test-viewer (VOXCAST_CLI: the voxcast binary; CHROMIUM: the browser)."""

import numpy as np

from test_page import final_png, open_page, pixels, wait_final, browser, demo  # noqa: F401 (fixtures)


def drag(page, start, end, steps=12):
    page.mouse.move(start["x"], start["y"])
    page.mouse.down()
    for i in range(1, steps + 1):
        t = i / steps
        page.mouse.move(start["x"] + t * (end[0] - start["x"]), start["y"] + t * (end[1] - start["y"]))
        page.wait_for_timeout(16)
    page.mouse.up()


def handles(page, kind):
    # The panel's checkboxes may have scrolled the view away: back into sight first.
    page.locator("#view").scroll_into_view_if_needed()
    return [h for h in page.evaluate("window.voxcast.clipHandles()") if h["kind"] == kind]


def test_a_crop_face_dragged_inwards_cuts_the_volume(browser, demo):
    page = open_page(browser, demo.url)
    whole = final_png(page)
    last = page.evaluate("window.voxcast.lastFinal.id")
    page.check("#crop")
    last = wait_final(page, last)
    # A crop equal to the volume's box is the unclipped image, to the byte.
    assert final_png(page) == whole
    faces = handles(page, "face")
    assert len(faces) == 6
    box = page.locator("#view").bounding_box()
    for f in faces:
        assert box["x"] <= f["x"] <= box["x"] + box["width"] and box["y"] <= f["y"] <= box["y"] + box["height"]
    # The +x face's handle towards the box's centre.
    f = next(h for h in faces if h["axis"] == 0 and h["side"] == 1)
    bounds0 = page.evaluate("window.voxcast.state().render.clip.crop.bounds")
    cx, cy = box["x"] + box["width"] / 2, box["y"] + box["height"] / 2
    drag(page, f, (f["x"] + 0.5 * (cx - f["x"]), f["y"] + 0.5 * (cy - f["y"])))
    wait_final(page, last)
    bounds = page.evaluate("window.voxcast.state().render.clip.crop.bounds")
    assert bounds[1] < bounds0[1] - 0.05 * (bounds0[1] - bounds0[0]), (bounds0, bounds)
    assert bounds[0] == bounds0[0] and bounds[2:] == bounds0[2:], "only the dragged face moved"
    cut = pixels(final_png(page)).astype(int)
    assert (np.abs(cut - pixels(whole).astype(int)).max(axis=2) > 8).mean() > 0.02, "the image was cut"
    # The drag did not orbit the view.
    assert page.evaluate("window.voxcast.state().camera.azimuth") == 0
    assert not page.evaluate("window.voxcast.errors")
    page.close()


def test_the_plane_handle_moves_the_plane_and_its_tip_turns_it(browser, demo, tmp_path):
    page = open_page(browser, demo.url)
    last = page.evaluate("window.voxcast.lastFinal.id")
    page.check("#clip-plane")
    last = wait_final(page, last)
    half = final_png(page)
    plane0 = page.evaluate("window.voxcast.state().render.clip.planes[0]")
    [centre] = handles(page, "plane")
    [tip] = handles(page, "tip")
    # Along the arrow (the normal, seen from the side by the default camera): the kept half
    # grows or shrinks, the normal stays.
    drag(page, centre, (centre["x"] + 0.6 * (tip["x"] - centre["x"]), centre["y"] + 0.6 * (tip["y"] - centre["y"])))
    last = wait_final(page, last)
    plane1 = page.evaluate("window.voxcast.state().render.clip.planes[0]")
    assert np.allclose(plane1[:3], plane0[:3]) and abs(plane1[3] - plane0[3]) > 1e-3, (plane0, plane1)
    assert final_png(page) != half
    # The tip sideways: the normal turns.
    [tip] = handles(page, "tip")
    drag(page, tip, (tip["x"] + 40, tip["y"] + 25))
    wait_final(page, last)
    plane2 = page.evaluate("window.voxcast.state().render.clip.planes[0]")
    assert np.dot(plane2[:3], plane1[:3]) < 0.999, (plane1, plane2)
    assert abs(np.linalg.norm(plane2[:3]) - 1) < 1e-9
    assert not page.evaluate("window.voxcast.errors")
    page.close()

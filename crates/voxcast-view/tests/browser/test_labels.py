"""The label panel (`voxcast view IMAGE --labels SEG`): the ids present are listed with their
colours, and hiding, recolouring and the label mode change the image as the scene's `labels`
key says — the page restyles, the label file stays the server's.

The files are two boxes written here as NRRD: label 1 on the left, label 2 on the right.

Run by scripts/test-viewer (VOXCAST_CLI: the voxcast binary; CHROMIUM: the browser)."""

import numpy as np
import pytest

from test_page import Server, final_png, open_page, pixels, wait_final, browser  # noqa: F401 (fixture)

N = 32


def write_nrrd(path, array):
    """`array` (z, y, x) as a raw little-endian NRRD, unit spacing."""
    kind = {np.dtype("uint8"): "uint8", np.dtype("uint16"): "uint16"}[array.dtype]
    z, y, x = array.shape
    header = (f"NRRD0004\ntype: {kind}\ndimension: 3\nsizes: {x} {y} {z}\n"
              "spacings: 1 1 1\nencoding: raw\nendian: little\n\n")
    path.write_bytes(header.encode() + array.astype(array.dtype.newbyteorder("<")).tobytes())


@pytest.fixture(scope="module")
def boxes(tmp_path_factory):
    d = tmp_path_factory.mktemp("labels")
    image = np.zeros((N, N, N), np.uint8)
    seg = np.zeros((N, N, N), np.uint8)
    image[8:24, 8:24, 3:14] = 200
    seg[8:24, 8:24, 3:14] = 1
    image[8:24, 8:24, 18:29] = 120
    seg[8:24, 8:24, 18:29] = 2
    write_nrrd(d / "image.nrrd", image)
    write_nrrd(d / "seg.nrrd", seg)
    s = Server(str(d / "image.nrrd"), "--labels", str(d / "seg.nrrd"), "--label-mode", "labels",
               "--size", "128")
    yield s
    s.close()


def labels_panel(page):
    return page.evaluate("""() => Array.from(document.querySelectorAll('#label-list .label-row'))
        .map(r => ({id: +r.dataset.id, visible: r.querySelector('.label-visible').checked,
                    color: r.querySelector('.label-color').value}))""")


def background_only(png):
    img = pixels(png)
    img = img.reshape(-1, img.shape[2]).astype(int)
    return (np.abs(img - img[0]).max(axis=1) <= 1).all()


def test_the_panel_lists_the_ids_present(browser, boxes):
    page = open_page(browser, boxes.url)
    assert page.is_visible("#labels-panel")
    rows = labels_panel(page)
    assert [r["id"] for r in rows] == [0, 1, 2]
    assert [r["visible"] for r in rows] == [False, True, True], "label 0 hidden by default"
    assert rows[1]["color"] != rows[2]["color"], "palette colours differ"
    assert page.evaluate("window.voxcast.state().labels.mode") == "labels"
    assert not background_only(final_png(page)), "both boxes drawn"
    page.close()


def test_hiding_and_recolouring_labels_changes_the_image(browser, boxes):
    page = open_page(browser, boxes.url)
    both = final_png(page)
    last = page.evaluate("window.voxcast.lastFinal.id")
    page.locator('.label-row[data-id="2"] .label-visible').uncheck()
    last = wait_final(page, last)
    one = final_png(page)
    assert one != both, "hiding label 2 removed it"
    state = page.evaluate("window.voxcast.state().labels")
    assert state["entries"]["2"]["visible"] is False
    assert "source" in state and state["source"].endswith("seg.nrrd"), "the file stays the server's"
    # Label 1 alone: its box is on the left half, nothing is drawn on the right.
    img = pixels(one).astype(int)
    bg = img[0, 0]
    drawn = np.abs(img - bg).max(axis=2) > 8
    cols = np.nonzero(drawn.any(axis=0))[0]
    assert cols.size and cols.max() < img.shape[1] * 0.6, "only the left box remains"

    page.locator('.label-row[data-id="1"] .label-color').fill("#ff0000")
    last = wait_final(page, last)
    red = pixels(final_png(page)).astype(int)
    hit = drawn & (np.abs(red - bg).max(axis=2) > 8)
    r, g, b = red[hit][:, 0], red[hit][:, 1], red[hit][:, 2]
    assert (r >= g).all() and (r >= b).all() and r.mean() > g.mean() + 40, "label 1 drawn red"

    page.locator('.label-row[data-id="1"] .label-visible').uncheck()
    wait_final(page, last)
    assert background_only(final_png(page)), "every label hidden: nothing drawn"
    assert not page.evaluate("window.voxcast.errors"), "no server errors"
    page.close()


def test_the_label_mode_follows_the_select(browser, boxes):
    page = open_page(browser, boxes.url)
    before = final_png(page)
    last = page.evaluate("window.voxcast.lastFinal.id")
    page.select_option("#label-mode", "outline")
    last = wait_final(page, last)
    assert page.evaluate("window.voxcast.state().labels.mode") == "outline"
    assert final_png(page) != before
    page.select_option("#label-interpolation", "nearest")
    wait_final(page, last)
    assert page.evaluate("window.voxcast.state().labels.interpolation") == "nearest"
    assert not page.evaluate("window.voxcast.errors")
    page.close()

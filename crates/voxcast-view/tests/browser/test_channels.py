"""The channel list (`voxcast view CELLS.nrrd` with a channel axis): each channel is listed
with its visibility, the editor edits the selected channel's transfer function over its own
histogram, hiding a channel removes it, and the saved scene renders in the CLI as the page's
final frame — the page restyles, the channels' files stay the server's.

The file is two balls written here as one two-channel NRRD: channel 0 on the left, channel 1
on the right.

Run by scripts/test-viewer (VOXCAST_CLI: the voxcast binary; CHROMIUM: the browser)."""

import json
import subprocess

import numpy as np
import pytest

from test_page import CLI, Server, final_png, open_page, pixels, wait_final, browser  # noqa: F401 (fixture)

N = 32


@pytest.fixture(scope="module")
def cells(tmp_path_factory):
    d = tmp_path_factory.mktemp("channels")
    z, y, x = np.mgrid[0:N, 0:N, 0:N]
    ball = lambda cx: (((x - cx) ** 2 + (y - 16) ** 2 + (z - 16) ** 2) <= 36) * 180 + 10
    stack = np.stack([ball(9), ball(23)], axis=-1).astype(np.uint8)  # [z, y, x, c]: c fastest
    header = (f"NRRD0004\ntype: uint8\ndimension: 4\nsizes: 2 {N} {N} {N}\n"
              "kinds: vector domain domain domain\nspacings: nan 1 1 1\nencoding: raw\n\n")
    path = d / "cells.nrrd"
    path.write_bytes(header.encode() + stack.tobytes())
    s = Server(str(path), "--size", "128")
    yield s, d
    s.close()


def channel_rows(page):
    return page.evaluate("""() => Array.from(document.querySelectorAll('#channel-list .channel-row'))
        .map(r => ({channel: +r.dataset.channel, visible: r.querySelector('.channel-visible').checked,
                    name: r.querySelector('.channel-edit').textContent}))""")


def hues(png):
    """How many pixels are clearly green (channel 0's colour) and clearly magenta (channel 1's)."""
    img = pixels(png).astype(int)
    r, g = img[..., 0], img[..., 1]
    return int(((g > r + 30) & (g > 40)).sum()), int(((r > g + 30) & (r > 40)).sum())


def test_the_list_shows_each_channel_and_hiding_one_removes_it(browser, cells):
    server, _ = cells
    page = open_page(browser, server.url)
    assert page.is_visible("#channel-list")
    rows = channel_rows(page)
    assert [r["channel"] for r in rows] == [0, 1] and all(r["visible"] for r in rows)
    assert page.evaluate("window.voxcast.editedChannel()") == 0
    both = final_png(page)
    green, magenta = hues(both)
    assert green > 20 and magenta > 20, (green, magenta)
    last = page.evaluate("window.voxcast.lastFinal.id")
    page.locator('.channel-row[data-channel="1"] .channel-visible').uncheck()
    wait_final(page, last)
    one = final_png(page)
    green1, magenta1 = hues(one)
    assert green1 > 20 and magenta1 == 0, (green1, magenta1)
    assert page.evaluate("window.voxcast.state().channels[1].visible") is False
    assert not page.evaluate("window.voxcast.errors"), "no server errors"
    page.close()


def test_the_editor_edits_the_selected_channel_and_the_scene_renders_in_the_cli(browser, cells, tmp_path):
    server, _ = cells
    page = open_page(browser, server.url)
    before = final_png(page)
    tf0 = page.evaluate("window.voxcast.state().channels[0].transfer_function")
    last = page.evaluate("window.voxcast.lastFinal.id")
    page.click('.channel-row[data-channel="1"] .channel-edit')
    assert page.evaluate("window.voxcast.editedChannel()") == 1
    page.select_option("#colormap", "hot")
    last = wait_final(page, last)
    assert final_png(page) != before, "channel 1 recoloured"
    state = page.evaluate("window.voxcast.state()")
    assert state["channels"][0]["transfer_function"] == tf0, "channel 0 untouched"
    assert len(state["channels"][1]["transfer_function"]["color"]) > 2, "the hot map's stops"
    with page.expect_download() as d:
        page.click("#save")
    scene = tmp_path / "scene.json"
    d.value.save_as(scene)
    saved = json.loads(scene.read_text())
    assert len(saved["channels"]) == 2 and saved["transfer_function"] == {}
    out = tmp_path / "cli.png"
    subprocess.run([CLI, "render", str(scene), "-o", str(out)], check=True, capture_output=True)
    assert out.read_bytes() == final_png(page)
    assert not page.evaluate("window.voxcast.errors")
    page.close()

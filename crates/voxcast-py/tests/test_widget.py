"""The notebook widget's kernel side (voxcast.Viewer): page messages in, frames out, the
scene and the page in step both ways, bad messages answered with errors; and a notebook
executed and exported to HTML by nbconvert shows the last frame as an image.

No front end here: what the widget would send to the page is captured from `send`."""

import base64
import io
import json
import os
import re
import subprocess
import sys
import time

import numpy as np
import pytest

import voxcast

anywidget = pytest.importorskip("anywidget", reason="the widget tests need anywidget (pip install 'voxcast[jupyter]')")

from voxcast._widget import KERNEL_IDS, Viewer, _scoped_css, split_binary  # noqa: E402


def decode(png):
    from PIL import Image as PILImage

    with PILImage.open(io.BytesIO(png)) as im:
        return np.asarray(im.convert("RGB")).astype(int)


def small_demo(size=96):
    s = voxcast.Scene.demo()
    s.width = size
    s.height = size
    return s


class Captured:
    """What the widget sends the page: (content, buffers) pairs, read from the pump thread."""

    def __init__(self, viewer):
        self.sent = []
        viewer.send = lambda content, buffers=None: self.sent.append((content, buffers))

    def frames(self, request_id):
        out = []
        for content, buffers in list(self.sent):
            if content.get("kind") == "binary":
                header, payload = split_binary(bytes(buffers[0]))
                if header.get("type") == "frame" and header["id"] == request_id:
                    out.append((header, payload))
        return out

    def slices(self, request_id):
        out = []
        for content, buffers in list(self.sent):
            if content.get("kind") == "binary":
                header, _ = split_binary(bytes(buffers[0]))
                if header.get("type") == "slice" and header["id"] == request_id:
                    out.append(header)
        return out

    def wait_final(self, request_id, timeout=60):
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            finals = [f for f in self.frames(request_id) if f[0]["final"]]
            if finals:
                return finals[-1]
            time.sleep(0.02)
        pytest.fail(f"no final frame for request {request_id} in {timeout} s")


@pytest.fixture
def viewer():
    v = Viewer(small_demo())
    yield v
    v.close()


def test_the_viewer_starts_with_a_still_of_the_scene_and_the_page_assets(viewer):
    hello = json.loads(viewer._hello)
    assert hello["type"] == "hello"
    assert hello["volume"]["dims"] == [128, 128, 128]
    # The still: the scene's own full-quality render, as `voxcast render` writes it.
    assert viewer.last_png is not None
    still = decode(viewer.last_png)
    assert still.shape == (96, 96, 3)
    expected = viewer.scene.render()[..., :3].astype(int)
    assert np.abs(still - expected).max() <= 1
    bundle, _ = viewer._repr_mimebundle_()
    assert base64.b64decode(bundle["image/png"]) == viewer.last_png
    assert bundle["application/vnd.jupyter.widget-view+json"]["model_id"] == viewer.model_id
    # The front end gets the viewer page's own script and a stylesheet confined to the widget.
    assets = voxcast._voxcast.viewer_assets()
    assert assets["script"] in viewer._esm and "function mountViewer(root, host)" in viewer._esm
    assert "export default" in viewer._esm and 'id=\\"view\\"' in viewer._esm
    for rule in viewer._css.splitlines():
        assert rule.startswith(".voxcast-viewer"), rule


def test_css_scoping_puts_page_wide_rules_on_the_widget():
    css = _scoped_css(":root { --a: 1; }\nbody { margin: 0; }\n#tf, #tf-colors { x: y; }\n* { b: c; }")
    assert css.splitlines() == [
        ".voxcast-viewer { --a: 1; }",
        ".voxcast-viewer { margin: 0; }",
        ".voxcast-viewer #tf, .voxcast-viewer #tf-colors { x: y; }",
        ".voxcast-viewer * { b: c; }",
    ]


def test_a_page_render_request_gets_its_frames_and_the_final_one_is_the_scene_render(viewer):
    cap = Captured(viewer)
    view = json.loads(json.dumps(viewer.view))
    view["camera"]["azimuth"] = 35.0
    assert viewer.receive({"type": "render", "id": 7, "interactive": False, "view": view}) is None
    header, png = cap.wait_final(7)
    assert (header["width"], header["height"], header["format"]) == (96, 96, "png")
    expected = viewer.scene.replace(camera=voxcast.Camera.from_dict(view["camera"])).render()
    assert np.abs(decode(png) - expected[..., :3].astype(int)).max() <= 1
    # Kernel-side requests (the notebook's still) never reach the page.
    for content, buffers in cap.sent:
        if content.get("kind") == "binary":
            assert split_binary(bytes(buffers[0]))[0]["id"] < KERNEL_IDS


def test_slices_and_probe_answer_as_in_the_page(viewer):
    cap = Captured(viewer)
    probe = viewer.receive({"type": "probe", "id": 3, "point": [64, 64, 64]})
    assert probe["type"] == "probe" and probe["index"] == [64, 64, 64]
    assert viewer.receive({"type": "slices", "id": 4, "point": [64, 64, 64], "window": [0.0, 1.0]}) is None
    end = time.monotonic() + 30
    while len(cap.slices(4)) < 3 and time.monotonic() < end:
        time.sleep(0.02)
    assert sorted(h["plane"] for h in cap.slices(4)) == ["axial", "coronal", "sagittal"]


def test_bad_messages_get_errors_not_exceptions_and_the_session_goes_on(viewer):
    cap = Captured(viewer)
    assert "bad message" in viewer.receive("not json")["message"]
    assert "unknown variant" in viewer.receive({"type": "format-disk"})["message"]
    view = json.loads(json.dumps(viewer.view))
    view["render"]["step"] = 0.001
    e = viewer.receive({"type": "render", "id": 9, "view": view})
    assert e["type"] == "error" and "render.step" in e["message"]
    view["render"]["step"] = 0.5
    view["transfer_function"] = {"preset_file": "/etc/passwd"}
    assert "not files" in viewer.receive({"type": "render", "id": 10, "view": view})["message"]
    # Errors are forwarded to the page too, and the session still renders.
    assert sum(c.get("kind") == "text" and '"error"' in c["text"] for c, _ in cap.sent) == 4
    good = json.loads(json.dumps(viewer.view))
    viewer.receive({"type": "render", "id": 11, "interactive": False, "view": good})
    cap.wait_final(11)


def test_a_settled_view_from_the_page_moves_the_scene_and_its_json_reproduces_it(viewer):
    view = json.loads(json.dumps(viewer.view))
    view["camera"]["azimuth"] = -50.0
    view["camera"]["elevation"] = 20.0
    view["render"]["mode"] = "mip"
    # As the front end does: the `view` trait set from the page.
    viewer.set_state({"view": view})
    cam = viewer.scene.camera.to_dict()
    assert (cam["azimuth"], cam["elevation"]) == (-50.0, 20.0)
    assert viewer.scene.mode == "mip"
    # The scene's JSON is the page's view: it renders the page's final frame.
    again = voxcast.Scene.from_json(viewer.scene.to_json())
    cap = Captured(viewer)
    viewer.receive({"type": "render", "id": 12, "interactive": False, "view": view})
    _, png = cap.wait_final(12)
    assert np.abs(decode(png) - again.render()[..., :3].astype(int)).max() <= 1


def test_changing_the_scene_in_a_cell_moves_the_page_and_renders_a_new_still(viewer):
    before = viewer.last_png
    viewer.scene.camera = voxcast.Camera.orbit(azimuth=70, elevation=-10)
    assert viewer.view["camera"]["azimuth"] == 70 and viewer.view["camera"]["elevation"] == -10
    # The cell waited for the still of the new view.
    assert viewer.last_png != before
    expected = viewer.scene.render()[..., :3].astype(int)
    assert np.abs(decode(viewer.last_png) - expected).max() <= 1
    viewer.scene.transfer_function = "ct-bone"
    assert viewer.view["transfer_function"]["preset"] == "ct-bone"


def test_a_scene_with_another_volume_starts_a_new_session():
    v = Viewer(small_demo(64))
    try:
        hello = v._hello
        other = voxcast.Scene(np.linspace(0, 1, 32 * 24 * 16, dtype=np.float32).reshape(16, 24, 32), width=64, height=64)
        v.scene = other
        assert v._hello != hello
        assert json.loads(v._hello)["volume"]["dims"] == [32, 24, 16]
        assert decode(v.last_png).shape == (64, 64, 3)
        assert v.scene is other
    finally:
        v.close()


def test_show_returns_the_viewer_and_close_ends_the_session():
    s = small_demo(48)
    v = s.show()
    assert isinstance(v, voxcast.Viewer) and v.scene is s
    v.close()
    assert not v._pump_thread.is_alive()
    # A closed viewer no longer follows the scene.
    view = v.view
    s.camera = voxcast.Camera.orbit(azimuth=10)
    assert v.view == view


def test_without_anywidget_the_error_says_how_to_install_it(monkeypatch):
    monkeypatch.setitem(sys.modules, "anywidget", None)
    monkeypatch.delitem(sys.modules, "voxcast._widget")
    with pytest.raises(ImportError, match=r"pip install 'voxcast\[jupyter\]'"):
        small_demo(32).show()


NOTEBOOK_CELLS = [
    "import voxcast\nscene = voxcast.Scene.demo()\nscene.width = scene.height = 80\nviewer = scene.show()\nviewer",
    "viewer.scene.camera = voxcast.Camera.orbit(azimuth=60, elevation=15)",
]


def test_an_exported_notebook_shows_the_last_frame_as_an_image(tmp_path):
    nbformat = pytest.importorskip("nbformat")
    pytest.importorskip("nbconvert")
    nb = nbformat.v4.new_notebook()
    nb.cells = [nbformat.v4.new_code_cell(c) for c in NOTEBOOK_CELLS]
    path = tmp_path / "widget.ipynb"
    nbformat.write(nb, path)
    # Without the widget state in the file (as a notebook saved from JupyterLab by default),
    # nbconvert falls back from the widget to the output's next richest type, the PNG.
    r = subprocess.run(
        [sys.executable, "-m", "jupyter", "nbconvert", "--execute", "--to", "html",
         "--ExecutePreprocessor.store_widget_state=False", "--ExecutePreprocessor.timeout=120", str(path)],
        capture_output=True, text=True, cwd=tmp_path, timeout=300,
    )
    assert r.returncode == 0, r.stderr
    html = (tmp_path / "widget.html").read_text()
    images = re.findall(r'<img [^>]*src="data:image/png;base64,([^"]+)"', html)
    assert len(images) == 1, f"{len(images)} PNG images in the export"
    # The image is the view after the last cell: the demo turned to azimuth 60.
    scene = voxcast.Scene.demo()
    scene.width = scene.height = 80
    scene.camera = voxcast.Camera.orbit(azimuth=60, elevation=15)
    expected = scene.render()[..., :3].astype(int)
    assert np.abs(decode(base64.b64decode(images[0])) - expected).max() <= 1
